cmake_minimum_required(VERSION 3.25)
project(wheelleg VERSION 0.1.0 LANGUAGES CXX)

# Options (all prefixed WHEELLEG_).
option(WHEELLEG_BUILD_TESTS "Build the GoogleTest suites" ON)
option(WHEELLEG_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(WHEELLEG_WERROR "Treat warnings as errors" OFF)
option(WHEELLEG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(WHEELLEG_FUZZ
  "Build only the libFuzzer targets (fuzz/) and the libraries they need, instrumented; clang only" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(WHEELLEG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WHEELLEG_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(WHEELLEG_SANITIZE)
    message(FATAL_ERROR "WHEELLEG_FUZZ already builds with ASan + UBSan: leave WHEELLEG_SANITIZE off")
  endif()
  # No tests, benchmarks, apps or mpc. Coverage + ASan + UBSan go on the libraries that hold the
  # decoders and readers (the foreach below); kinematics, dynamics and lqr (math: Eigen-heavy,
  # slow to compile instrumented, and the five-bar checks of a robot file scan grids) are plain.
  set(WHEELLEG_BUILD_TESTS OFF)
  set(WHEELLEG_BUILD_BENCH OFF)
  set(WHEELLEG_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(WheellegTargets)

# Dependencies: Debian packages only, found through their CMake / pkg-config targets.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)   # libeigen3-dev
find_package(yaml-cpp REQUIRED)               # libyaml-cpp-dev
find_package(nlohmann_json 3 REQUIRED)        # nlohmann-json3-dev
find_package(Threads REQUIRED)
find_package(MuJoCo 2.2)                      # libmujoco-dev (cmake/FindMuJoCo.cmake); optional: sim/

# Modules, in dependency order (dependencies point one way).
add_subdirectory(common)
add_subdirectory(dynamics)
add_subdirectory(drivers)
add_subdirectory(kinematics)
add_subdirectory(lqr)
add_subdirectory(robot)
if(WHEELLEG_FUZZ)
  foreach(t wheelleg_common wheelleg_drivers wheelleg_robot)
    target_compile_options(${t} PRIVATE ${WHEELLEG_FUZZ_FLAGS})
  endforeach()
  add_subdirectory(fuzz)
else()
  add_subdirectory(linsolve)
  add_subdirectory(optim)
  add_subdirectory(mpc)
  add_subdirectory(planner)
  add_subdirectory(estimation)
  add_subdirectory(runtime)
  if(MuJoCo_FOUND)
    add_subdirectory(sim)
  else()
    message(STATUS "MuJoCo not found (libmujoco-dev): sim/, its tests and benchmark are not built")
  endif()
  add_subdirectory(apps)  # after sim/: `wheelleg sim` is built when wheelleg::sim_scenario exists
endif()

if(WHEELLEG_BUILD_TESTS)
  find_package(GTest REQUIRED)                # libgtest-dev, libgmock-dev
  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(WHEELLEG_BUILD_BENCH)
  find_package(benchmark REQUIRED)            # libbenchmark-dev
  add_subdirectory(bench)
endif()

# Robot presets, so installed tools and consumers have the seed's robot files.
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wheelleg/config)


include(CMakePackageConfigHelpers)
install(EXPORT wheellegTargets NAMESPACE wheelleg:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wheelleg)
set(WHEELLEG_INSTALL_CONFIGDIR ${CMAKE_INSTALL_DATADIR}/wheelleg/config)
configure_package_config_file(cmake/wheellegConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/wheellegConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wheelleg
  PATH_VARS WHEELLEG_INSTALL_CONFIGDIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/wheellegConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/wheellegConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/wheellegConfigVersion.cmake cmake/FindWheellegMpcDeps.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wheelleg)
