wheelleg_add_test(test_mpc
  SOURCES test_transcription.cpp
  DEPS wheelleg::mpc wheelleg::robot)
