wheelleg_add_module(runtime
  SOURCES src/mode_machine.cpp src/operator_command.cpp src/gamepad.cpp src/cycle_log.cpp src/runtime.cpp src/latency.cpp
    src/realtime_loop.cpp src/mpc_worker.cpp src/jump_executor.cpp src/recover.cpp src/runtime_jump.cpp
    src/joint_stop.cpp
  PUBLIC_DEPS wheelleg::common wheelleg::mpc wheelleg::robot wheelleg::estimation
    wheelleg::drivers wheelleg::kinematics wheelleg::lqr wheelleg::planner Threads::Threads)
