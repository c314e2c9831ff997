# Nonlinear MPC: collocation transcription, Ipopt adapter, receding-horizon controller,
# closed-loop harness; a client of optim/ (the one Ipopt adapter). UMFPACK (libsuitesparse-dev) is
# PRIVATE (the KKT refinement).
find_package(WheellegMpcDeps REQUIRED)  # cmake/FindWheellegMpcDeps.cmake (also installed)

wheelleg_add_module(mpc
  SOURCES src/transcription.cpp src/feedback_law.cpp src/mpc_controller.cpp src/closed_loop.cpp
  PUBLIC_DEPS wheelleg::dynamics wheelleg::lqr wheelleg::optim Eigen3::Eigen
  PRIVATE_DEPS wheelleg_deps::umfpack)
