wheelleg_add_test(test_runtime
  SOURCES test_spsc_queue.cpp test_mode_machine.cpp test_operator_command.cpp test_gamepad.cpp
    test_cycle_log.cpp
  DEPS wheelleg::runtime)
