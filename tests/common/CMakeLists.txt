wheelleg_add_test(test_common SOURCES test_config_section.cpp DEPS wheelleg::common)
