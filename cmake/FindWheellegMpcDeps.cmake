# Finds the PRIVATE dependencies of wheelleg::mpc and defines two imported targets:
#   wheelleg_deps::ipopt    Ipopt through pkg-config (Debian: coinor-libipopt-dev)
#   wheelleg_deps::umfpack  UMFPACK with AMD and SuiteSparse_config (Debian: libsuitesparse-dev,
#                           which ships no CMake package in Debian 12), include dir suitesparse/
#   wheelleg_deps::ldl      LDL with CAMD and AMD (libsuitesparse-dev), for wheelleg::linsolve
# Used by mpc/CMakeLists.txt and, installed beside wheellegConfig.cmake, by find_package(wheelleg):
# the exported wheelleg::mpc names only these targets, never a path of the build machine.
include(FindPackageHandleStandardArgs)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(WHEELLEG_DEPS_IPOPT QUIET IMPORTED_TARGET ipopt)
endif()
find_path(WheellegMpcDeps_UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse)
find_library(WheellegMpcDeps_UMFPACK_LIBRARY umfpack)
find_library(WheellegMpcDeps_AMD_LIBRARY amd)
find_library(WheellegMpcDeps_SUITESPARSECONFIG_LIBRARY suitesparseconfig)
find_library(WheellegMpcDeps_LDL_LIBRARY ldl)
find_library(WheellegMpcDeps_CAMD_LIBRARY camd)
find_package_handle_standard_args(WheellegMpcDeps
  REQUIRED_VARS WHEELLEG_DEPS_IPOPT_FOUND WheellegMpcDeps_UMFPACK_INCLUDE_DIR
    WheellegMpcDeps_UMFPACK_LIBRARY WheellegMpcDeps_AMD_LIBRARY
    WheellegMpcDeps_SUITESPARSECONFIG_LIBRARY WheellegMpcDeps_LDL_LIBRARY
    WheellegMpcDeps_CAMD_LIBRARY
  REASON_FAILURE_MESSAGE "install the Debian packages coinor-libipopt-dev and libsuitesparse-dev")
if(WheellegMpcDeps_FOUND AND NOT TARGET wheelleg_deps::ipopt)
  add_library(wheelleg_deps::ipopt INTERFACE IMPORTED)
  target_link_libraries(wheelleg_deps::ipopt INTERFACE PkgConfig::WHEELLEG_DEPS_IPOPT)
  add_library(wheelleg_deps::umfpack INTERFACE IMPORTED)
  target_include_directories(wheelleg_deps::umfpack INTERFACE
    ${WheellegMpcDeps_UMFPACK_INCLUDE_DIR})
  target_link_libraries(wheelleg_deps::umfpack INTERFACE ${WheellegMpcDeps_UMFPACK_LIBRARY}
    ${WheellegMpcDeps_AMD_LIBRARY} ${WheellegMpcDeps_SUITESPARSECONFIG_LIBRARY})
  add_library(wheelleg_deps::ldl INTERFACE IMPORTED)
  target_include_directories(wheelleg_deps::ldl INTERFACE ${WheellegMpcDeps_UMFPACK_INCLUDE_DIR})
  target_link_libraries(wheelleg_deps::ldl INTERFACE ${WheellegMpcDeps_LDL_LIBRARY}
    ${WheellegMpcDeps_CAMD_LIBRARY} ${WheellegMpcDeps_AMD_LIBRARY}
    ${WheellegMpcDeps_SUITESPARSECONFIG_LIBRARY})
endif()
mark_as_advanced(WheellegMpcDeps_UMFPACK_INCLUDE_DIR WheellegMpcDeps_UMFPACK_LIBRARY
  WheellegMpcDeps_AMD_LIBRARY WheellegMpcDeps_SUITESPARSECONFIG_LIBRARY
  WheellegMpcDeps_LDL_LIBRARY WheellegMpcDeps_CAMD_LIBRARY)
