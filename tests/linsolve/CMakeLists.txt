wheelleg_add_test(test_linsolve
  SOURCES test_sparse_ldl.cpp
  DEPS wheelleg::linsolve Eigen3::Eigen)
