wheelleg_add_module(dynamics
  SOURCES src/wheel_leg_model.cpp src/cart_pole_model.cpp src/two_wheel_model.cpp
  PUBLIC_DEPS wheelleg::common Eigen3::Eigen)
