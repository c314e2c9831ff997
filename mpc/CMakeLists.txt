# Nonlinear MPC: collocation transcription, Ipopt adapter, receding-horizon controller,
# closed-loop harness. Ipopt (coinor-libipopt-dev) and UMFPACK (libsuitesparse-dev) are PRIVATE.
find_package(WheellegMpcDeps REQUIRED)  # cmake/FindWheellegMpcDeps.cmake (also installed)

wheelleg_add_module(mpc
  SOURCES src/transcription.cpp src/feedback_law.cpp src/mpc_controller.cpp src/closed_loop.cpp
  PUBLIC_DEPS wheelleg::dynamics wheelleg::lqr wheelleg::linsolve Eigen3::Eigen
  PRIVATE_DEPS wheelleg_deps::ipopt wheelleg_deps::umfpack)
