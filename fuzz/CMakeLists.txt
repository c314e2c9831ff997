# libFuzzer targets (clang, -DWHEELLEG_FUZZ=ON; see fuzz/README.md): one per byte-level decoder
# and file reader. The libraries they fuzz get coverage + ASan + UBSan in the top-level file.
function(wheelleg_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(fuzz_${name} PRIVATE ${WHEELLEG_FUZZ_FLAGS} -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  wheelleg_set_warnings(fuzz_${name})
endfunction()

wheelleg_add_fuzzer(dm_codec DEPS wheelleg::drivers)
wheelleg_add_fuzzer(dji_codec DEPS wheelleg::drivers)
wheelleg_add_fuzzer(lk_codec DEPS wheelleg::drivers)
wheelleg_add_fuzzer(candump DEPS wheelleg::drivers)
target_compile_definitions(fuzz_candump PRIVATE WHEELLEG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
wheelleg_add_fuzzer(wit_imu DEPS wheelleg::drivers)
wheelleg_add_fuzzer(robot_config DEPS wheelleg::robot wheelleg::drivers)
