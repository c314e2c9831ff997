wheelleg_add_test(test_cli SOURCES test_cli.cpp DEPS wheelleg::lqr nlohmann_json::nlohmann_json)
target_include_directories(test_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../dynamics)
target_compile_definitions(test_cli PRIVATE WHEELLEG_CLI="$<TARGET_FILE:wheelleg>")
add_dependencies(test_cli wheelleg)
