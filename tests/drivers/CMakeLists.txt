# Drivers tests. The SocketCAN suite needs vcan: on a host without CAN it skips with the
# reason; the `drivers_socketcan_vm` test runs it inside the can-vm.sh VM (label vm).
wheelleg_add_test(test_drivers
  SOURCES test_codecs.cpp test_virtual_bus.cpp test_motor_bus.cpp test_can_config.cpp
          test_candump.cpp test_imu.cpp
  DEPS wheelleg::drivers)
target_link_libraries(test_drivers PRIVATE util)  # openpty

wheelleg_add_test(test_drivers_socketcan SOURCES test_socketcan.cpp
  DEPS wheelleg::drivers nlohmann_json::nlohmann_json)

add_test(NAME drivers_socketcan_vm
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vm_tests.sh $<TARGET_FILE:test_drivers_socketcan>
          $<TARGET_FILE:wheelleg>
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(drivers_socketcan_vm PROPERTIES
  LABELS "vm;no_sanitizer" SKIP_RETURN_CODE 77 TIMEOUT 400)

# The `wheelleg can` subcommand through the real binary.
wheelleg_add_test(test_drivers_cli SOURCES test_can_cli.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(test_drivers_cli PRIVATE WHEELLEG_CLI_PATH="$<TARGET_FILE:wheelleg>")
add_dependencies(test_drivers_cli wheelleg)

# run_vm_tests.sh itself: a VM that cannot run skips outside CI and fails with CI=true.
add_test(NAME drivers_run_vm_tests_ci COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_run_vm_tests.sh)
set_tests_properties(drivers_run_vm_tests_ci PROPERTIES LABELS "no_sanitizer")
