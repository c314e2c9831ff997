# Shared test helpers (finite-difference checker, allocation counter).
add_library(wheelleg_test_support STATIC support/finite_difference.cpp support/alloc_counter.cpp)
target_include_directories(wheelleg_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(wheelleg_test_support PUBLIC Eigen3::Eigen GTest::gtest)
wheelleg_set_warnings(wheelleg_test_support)

# A `wheelleg` command line run as the user runs it, from the source root: passes when its output
# matches `regex` (wheelleg_cli_test) or when it exits with `code` (wheelleg_cli_exit_test).
function(wheelleg_cli_test name regex)
  add_test(NAME ${name} COMMAND $<TARGET_FILE:wheelleg> ${ARGN}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}")
endfunction()
function(wheelleg_cli_exit_test name code)
  string(JOIN " " args ${ARGN})
  add_test(NAME ${name}
    COMMAND sh -c "\"$<TARGET_FILE:wheelleg>\" ${args} >/dev/null 2>&1; test $? -eq ${code}"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endfunction()

add_subdirectory(common)
add_subdirectory(dynamics)
add_subdirectory(drivers)
add_subdirectory(kinematics)
add_subdirectory(lqr)
add_subdirectory(linsolve)
add_subdirectory(optim)
add_subdirectory(mpc)
add_subdirectory(planner)
add_subdirectory(robot)
add_subdirectory(apps)
if(TARGET wheelleg::sim)
  add_subdirectory(sim)
endif()
add_subdirectory(estimation)
add_subdirectory(runtime)
add_subdirectory(install)
