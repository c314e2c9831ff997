# Nonlinear MPC: collocation transcription, Ipopt adapter, receding-horizon controller,
# closed-loop harness. Ipopt (coinor-libipopt-dev) and UMFPACK (libsuitesparse-dev) are PRIVATE.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_path(UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(UMFPACK_LIBRARY umfpack REQUIRED)
find_library(SUITESPARSE_AMD_LIBRARY amd REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)

wheelleg_add_module(mpc
  SOURCES src/transcription.cpp src/feedback_law.cpp src/mpc_controller.cpp src/closed_loop.cpp
  PUBLIC_DEPS wheelleg::dynamics wheelleg::lqr Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::IPOPT ${UMFPACK_LIBRARY} ${SUITESPARSE_AMD_LIBRARY}
    ${SUITESPARSE_CONFIG_LIBRARY})
target_include_directories(wheelleg_mpc PRIVATE ${UMFPACK_INCLUDE_DIR})
