wheelleg_add_test(test_planner SOURCES test_planar_model.cpp test_vertical_jump.cpp DEPS wheelleg::planner wheelleg::robot)
