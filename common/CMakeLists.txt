wheelleg_add_module(common
  SOURCES src/config_section.cpp src/range.cpp
  PUBLIC_DEPS yaml-cpp)
