wheelleg_add_module(estimation
  SOURCES src/attitude.cpp src/leg_estimate.cpp src/body_velocity_filter.cpp
    src/support_force.cpp src/config_check.cpp
  PUBLIC_DEPS wheelleg::common wheelleg::kinematics Eigen3::Eigen)
