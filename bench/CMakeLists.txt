# Google Benchmark programs (not tests: run them by hand or with scripts/wheelleg bench).
function(wheelleg_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main)
  wheelleg_set_warnings(${name})
endfunction()

# One line per module's benchmark program:
wheelleg_add_bench(bench_dynamics SOURCES dynamics_bench.cpp DEPS wheelleg::dynamics wheelleg::robot)
wheelleg_add_bench(bench_lqr SOURCES lqr_bench.cpp DEPS wheelleg::lqr wheelleg::robot)
target_compile_definitions(bench_dynamics PRIVATE WHEELLEG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_definitions(bench_lqr PRIVATE WHEELLEG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
wheelleg_add_bench(kinematics_bench SOURCES kinematics_bench.cpp DEPS wheelleg::kinematics)
wheelleg_add_bench(drivers_bench SOURCES drivers_bench.cpp DEPS wheelleg::drivers)
target_include_directories(drivers_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/drivers)  # test rig
wheelleg_add_bench(bench_mpc SOURCES mpc_bench.cpp DEPS wheelleg::mpc wheelleg::robot)
target_compile_definitions(bench_mpc PRIVATE WHEELLEG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
wheelleg_add_bench(runtime_bench SOURCES runtime_bench.cpp DEPS wheelleg::estimation wheelleg::runtime)
