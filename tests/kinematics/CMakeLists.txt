wheelleg_add_test(test_kinematics
  SOURCES test_five_bar.cpp test_leg_state.cpp test_five_bar_config.cpp
  DEPS wheelleg::kinematics)

# The `wheelleg leg` command line, run as the user runs it (exit codes and messages).
function(wheelleg_leg_cli_test name regex)
  add_test(NAME ${name} COMMAND $<TARGET_FILE:wheelleg> leg ${ARGN}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}")
endfunction()
function(wheelleg_leg_cli_exit_test name code)
  string(JOIN " " args ${ARGN})
  add_test(NAME ${name}
    COMMAND sh -c "\"$<TARGET_FILE:wheelleg>\" leg ${args} >/dev/null 2>&1; test $? -eq ${code}"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endfunction()
# Hand-computed in docs/kinematics.md: the DM leg at phi1 = 1.40, phi4 = pi - 1.40 is vertical
# with L0 = 0.075 sin 1.4 + sqrt(0.14^2 - (0.04 - 0.075 cos 1.4)^2) = 0.21123 m.
wheelleg_leg_cli_test(leg_cli_fk_json "\"L0\": 0\\.21123[0-9]*,.*\"status\": \"ok\""
  fk --robot config/dm_balance.yaml --phi1 1.4 --phi4 1.7415926536 --json)
wheelleg_leg_cli_test(leg_cli_ik "phi1 = 1\\.400[0-9]* rad, phi4 = 1\\.741[0-9]* rad"
  ik --robot config/dm_balance.yaml --length 0.2112306 --angle 1.5707963268)
wheelleg_leg_cli_test(leg_cli_ik_unreachable "\"status\": \"unreachable\""
  ik --robot config/dm_balance.yaml --length 0.5 --angle 1.57 --json)
wheelleg_leg_cli_exit_test(leg_cli_ik_unreachable_exit 1
  ik --robot config/dm_balance.yaml --length 0.5 --angle 1.57)
wheelleg_leg_cli_test(leg_cli_vmc "\"T1\":.*\"T2\":.*\"status\": \"ok\""
  vmc --robot config/rm_infantry.yaml --phi1 2.3 --phi4 0.84 --force 50 --torque 1 --json)
wheelleg_leg_cli_test(leg_cli_vmc_limited "\"status\": \"torque_limited\""
  vmc --robot config/dm_balance.yaml --phi1 2.3 --phi4 0.84 --force 500 --torque 1 --json)
wheelleg_leg_cli_test(leg_cli_workspace "\"L0_vertical_range\""
  workspace --robot config/rm_infantry.yaml --grid 31 --json)
wheelleg_leg_cli_test(leg_cli_bad_range
  "tests/kinematics/data/dm_unreachable_range.yaml: dynamics.leg_length_range_m = \\[0\\.03, 0\\.18\\]: not reachable"
  fk --robot tests/kinematics/data/dm_unreachable_range.yaml --phi1 2.3 --phi4 0.84)
wheelleg_leg_cli_exit_test(leg_cli_bad_range_exit 1
  fk --robot tests/kinematics/data/dm_unreachable_range.yaml --phi1 2.3 --phi4 0.84)
wheelleg_leg_cli_test(leg_cli_unknown_flag "unknown flag --phi5"
  fk --robot config/dm_balance.yaml --phi1 2.3 --phi5 0.84)
wheelleg_leg_cli_exit_test(leg_cli_unknown_flag_exit 2
  fk --robot config/dm_balance.yaml --phi1 2.3 --phi5 0.84)
wheelleg_leg_cli_test(leg_cli_bad_number "--force = 'ten': not a number"
  vmc --robot config/dm_balance.yaml --phi1 2.3 --phi4 0.84 --force ten --torque 1)
wheelleg_leg_cli_test(leg_cli_unknown_action "unknown action 'jump'" jump)
wheelleg_leg_cli_test(leg_cli_motor_needs_side "--motor needs --side"
  fk --robot config/dm_balance.yaml --phi1 2.3 --phi4 0.84 --motor)
