wheelleg_add_module(kinematics
  SOURCES src/five_bar.cpp src/leg_state.cpp src/five_bar_config.cpp
  PUBLIC_DEPS wheelleg::common Eigen3::Eigen)
