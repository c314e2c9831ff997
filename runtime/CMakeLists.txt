wheelleg_add_module(runtime
  SOURCES src/mode_machine.cpp src/operator_command.cpp src/gamepad.cpp src/cycle_log.cpp src/runtime.cpp src/latency.cpp
  PUBLIC_DEPS wheelleg::common wheelleg::mpc wheelleg::robot wheelleg::estimation
    wheelleg::drivers wheelleg::kinematics wheelleg::lqr Threads::Threads)
