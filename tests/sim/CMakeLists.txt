# MuJoCo plant tests (issue 10). Labelled no_sanitizer: see docs/sim.md (ASan/UBSan).
wheelleg_add_test(test_sim
  SOURCES test_sim_model.cpp test_sim_plant.cpp test_sim_agreement.cpp
  DEPS wheelleg::sim wheelleg::lqr
  LABELS "sim")
if(TARGET wheelleg::sim_render)
  find_package(PNG REQUIRED)                   # libpng-dev: the independent decoder of the test
  wheelleg_add_test(test_sim_render
    SOURCES test_sim_render.cpp
    DEPS wheelleg::sim_render PNG::PNG
    LABELS "sim")
endif()
