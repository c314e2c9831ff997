wheelleg_add_test(test_runtime
  SOURCES test_spsc_queue.cpp test_mode_machine.cpp test_operator_command.cpp test_gamepad.cpp
    test_cycle_log.cpp test_operator_to_mode.cpp test_joint_stop.cpp
  DEPS wheelleg::runtime)

# `wheelleg log csv|plot` run as a process.
wheelleg_add_test(test_log_cli SOURCES test_log_cli.cpp DEPS wheelleg::runtime)
target_include_directories(test_log_cli PRIVATE ${PROJECT_SOURCE_DIR}/tests/apps)
target_compile_definitions(test_log_cli PRIVATE WHEELLEG_CLI="$<TARGET_FILE:wheelleg>")
add_dependencies(test_log_cli wheelleg)

# The loop thread and the MPC thread (runtime/realtime_loop.hpp, runtime/mpc_worker.hpp).
wheelleg_add_test(test_runtime_threads SOURCES test_realtime_loop.cpp test_mpc_worker.cpp
  DEPS wheelleg::runtime wheelleg::robot)

# The runtime's control cycle: delay margins of the loop as built, control: config, construction.
wheelleg_add_test(test_runtime_core
  SOURCES test_runtime_latency.cpp test_runtime_config.cpp test_recover.cpp
  DEPS wheelleg::runtime)

# The jump executor (runtime/jump_executor.hpp) on synthetic support-force sequences.
wheelleg_add_test(test_jump_executor SOURCES test_jump_executor.cpp
  DEPS wheelleg::runtime wheelleg::planner wheelleg::robot)
