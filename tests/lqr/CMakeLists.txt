wheelleg_add_test(test_lqr
  SOURCES test_riccati.cpp test_wheel_leg_lqr.cpp test_sampled_loop.cpp
  DEPS wheelleg::lqr wheelleg::robot)
target_include_directories(test_lqr PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../dynamics)
