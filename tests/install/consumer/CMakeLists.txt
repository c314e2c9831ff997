# A project outside the wheelleg tree that uses an installed wheelleg through find_package only
# (tests/install/run_install_test.sh installs into a temporary prefix and builds this).
cmake_minimum_required(VERSION 3.25)
project(wheelleg_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(wheelleg 0.1 REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE wheelleg::mpc wheelleg::drivers wheelleg::robot)
