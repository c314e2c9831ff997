find_package(WheellegMpcDeps REQUIRED)  # wheelleg_deps::ipopt for the TNLP of the Ipopt tests

wheelleg_add_test(test_linsolve
  SOURCES test_sparse_ldl.cpp
  DEPS wheelleg::linsolve Eigen3::Eigen)

# The MA27-contract routines driven directly and inside Ipopt (against MUMPS) on the MPC.
wheelleg_add_test(test_linsolve_ipopt
  SOURCES test_ipopt_ma27.cpp
  DEPS wheelleg::linsolve wheelleg::mpc wheelleg::robot wheelleg_deps::ipopt Eigen3::Eigen)
