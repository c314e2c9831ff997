wheelleg_add_test(test_kinematics
  SOURCES test_five_bar.cpp test_leg_state.cpp test_five_bar_config.cpp
  DEPS wheelleg::kinematics)
