wheelleg_add_test(test_robot SOURCES test_robot_config.cpp test_robot_check.cpp test_leg_signs.cpp
  DEPS wheelleg::robot wheelleg::drivers)
target_include_directories(test_robot PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../drivers)
