wheelleg_add_test(test_cli SOURCES test_cli.cpp DEPS wheelleg::lqr nlohmann_json::nlohmann_json)
target_include_directories(test_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../dynamics)
target_compile_definitions(test_cli PRIVATE WHEELLEG_CLI="$<TARGET_FILE:wheelleg>")
add_dependencies(test_cli wheelleg)

wheelleg_add_test(test_cli_json_errors SOURCES test_cli_json_errors.cpp
  DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(test_cli_json_errors PRIVATE WHEELLEG_CLI="$<TARGET_FILE:wheelleg>")
add_dependencies(test_cli_json_errors wheelleg)
