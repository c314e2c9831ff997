wheelleg_add_test(test_dynamics
  SOURCES test_wheel_leg_model.cpp test_cart_pole_model.cpp test_two_wheel_model.cpp test_dual.cpp
  DEPS wheelleg::dynamics)
