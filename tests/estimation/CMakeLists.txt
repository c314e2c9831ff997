wheelleg_add_test(test_estimation
  SOURCES test_attitude.cpp test_leg_estimate.cpp test_body_velocity_filter.cpp
    test_support_force.cpp test_estimation_chain.cpp
  DEPS wheelleg::estimation)
