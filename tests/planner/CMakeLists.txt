wheelleg_add_test(test_planner SOURCES test_planar_model.cpp test_vertical_jump.cpp
  test_joint_constraints.cpp test_joint_angle_rows.cpp test_jump_tasks.cpp test_clearance.cpp DEPS wheelleg::planner wheelleg::robot)

# wheelleg plan, as the user runs it (from the source root).
wheelleg_cli_test(plan_cli_vertical_jump_json
  "\"status\": \"optimal\",.*\"apex_height_m\": 0\\.[0-9]+,.*\"max_defect\": [0-9.e-]+" plan
  --robot config/rm_infantry.yaml --task config/tasks/vertical_jump_rm_infantry.yaml --json
  --time-limit-s 3600)
# The dense clearance keys (planner/clearance.hpp): every part clear of the step, no collision.
wheelleg_cli_test(plan_cli_step_up_clearance_json
  "\"clearance_m\": 0\\.[0-9]+,.*\"clearance_wheel_m\": 0\\.[0-9]+,.*\"clearance_leg_m\": 0\\.[0-9]+,.*\"clearance_body_m\": 0\\.[0-9]+,.*\"collision\": null"
  plan --robot config/dm_balance.yaml --task config/tasks/step_up_dm_balance.yaml --json
  --time-limit-s 3600)
wheelleg_cli_exit_test(plan_cli_missing_task_exits_2 2 plan --robot config/rm_infantry.yaml)
wheelleg_cli_test(plan_cli_bad_task_names_the_key "nonexistent_task.yaml" plan
  --robot config/rm_infantry.yaml --task nonexistent_task.yaml)

# Time-varying LQR along a plan (planner/tracking.hpp).
wheelleg_add_test(test_planner_tracking SOURCES test_tracking.cpp DEPS wheelleg::planner wheelleg::lqr wheelleg::robot)
# plan.json carries the tracking gains (apps/plan_gains.cpp).
wheelleg_add_test(test_plan_gains_cli SOURCES test_plan_gains_cli.cpp DEPS nlohmann_json::nlohmann_json)
target_include_directories(test_plan_gains_cli PRIVATE ${PROJECT_SOURCE_DIR}/tests/apps)
target_compile_definitions(test_plan_gains_cli PRIVATE WHEELLEG_CLI="$<TARGET_FILE:wheelleg>")
add_dependencies(test_plan_gains_cli wheelleg)
