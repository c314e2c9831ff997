# The optimisation layer: the sparse NLP interface (sparse_nlp.hpp) and the one Ipopt adapter
# (ipopt_solver.hpp), used by mpc/ and planner/. Ipopt (coinor-libipopt-dev) is PRIVATE: no Ipopt
# type in the public headers.
find_package(WheellegMpcDeps REQUIRED)  # cmake/FindWheellegMpcDeps.cmake (also installed)

wheelleg_add_module(optim
  SOURCES src/ipopt_solver.cpp src/linear_solver_choice.cpp
  PRIVATE_DEPS wheelleg::linsolve wheelleg_deps::ipopt)
