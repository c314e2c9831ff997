wheelleg_add_test(test_robot SOURCES test_robot_config.cpp DEPS wheelleg::robot)
