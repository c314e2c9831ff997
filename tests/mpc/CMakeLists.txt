wheelleg_add_test(test_mpc
  SOURCES test_transcription.cpp test_mpc_controller.cpp test_closed_loop.cpp
  DEPS wheelleg::mpc wheelleg::robot)
