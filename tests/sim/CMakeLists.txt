# MuJoCo plant tests (issue 10). Labelled no_sanitizer: see docs/sim.md (ASan/UBSan).
wheelleg_add_test(test_sim
  SOURCES test_sim_model.cpp test_sim_plant.cpp test_sim_agreement.cpp
  DEPS wheelleg::sim wheelleg::lqr
  LABELS "sim")
