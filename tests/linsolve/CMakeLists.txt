find_package(WheellegMpcDeps REQUIRED)  # wheelleg_deps::ipopt for the TNLP of the Ipopt tests

wheelleg_add_test(test_linsolve
  SOURCES test_sparse_ldl.cpp test_ma27_contract.cpp
  DEPS wheelleg::linsolve Eigen3::Eigen)

# Inside Ipopt, against MUMPS, on the MPC.
wheelleg_add_test(test_linsolve_ipopt
  SOURCES test_ipopt_mpc.cpp
  DEPS wheelleg::linsolve wheelleg::mpc wheelleg::robot wheelleg_deps::ipopt Eigen3::Eigen)
