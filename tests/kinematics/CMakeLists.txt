wheelleg_add_test(test_kinematics
  SOURCES test_five_bar.cpp
  DEPS wheelleg::kinematics)
