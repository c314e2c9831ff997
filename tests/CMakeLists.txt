# Shared test helpers (finite-difference checker, allocation counter).
add_library(wheelleg_test_support STATIC support/finite_difference.cpp support/alloc_counter.cpp)
target_include_directories(wheelleg_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(wheelleg_test_support PUBLIC Eigen3::Eigen GTest::gtest)
wheelleg_set_warnings(wheelleg_test_support)

add_subdirectory(common)
add_subdirectory(dynamics)
add_subdirectory(drivers)
add_subdirectory(kinematics)
add_subdirectory(lqr)
add_subdirectory(mpc)
add_subdirectory(robot)
add_subdirectory(apps)
