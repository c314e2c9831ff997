wheelleg_add_module(robot
  SOURCES src/robot_config.cpp src/robot_check.cpp src/control_config.cpp
  PUBLIC_DEPS wheelleg::kinematics wheelleg::dynamics wheelleg::lqr wheelleg::drivers
              wheelleg::common)
