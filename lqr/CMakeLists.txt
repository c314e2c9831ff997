wheelleg_add_module(lqr
  SOURCES src/riccati.cpp src/wheel_leg_lqr.cpp src/sampled_loop.cpp
  PUBLIC_DEPS wheelleg::dynamics Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
