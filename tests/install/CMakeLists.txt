# The installed package: `cmake --install` into a temporary prefix, then a separate project
# (consumer/) finds it with find_package(wheelleg) and links wheelleg::mpc, ::drivers, ::robot.
# Not under the sanitizers (the installed static libraries would need them in the consumer too).
add_test(NAME install_consumer
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_install_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(install_consumer PROPERTIES LABELS "install;no_sanitizer" TIMEOUT 600
  ENVIRONMENT "CMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}")
