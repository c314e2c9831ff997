# Sparse symmetric indefinite linear algebra (SuiteSparse LDL' with AMD/CAMD) and its MA27-contract
# shim for Ipopt (docs/linsolve.md), with MUMPS (linked by Ipopt's pkg-config) as its fallback.
# Ipopt, MUMPS and SuiteSparse are PRIVATE; wheelleg::linsolve's headers include neither.
find_package(WheellegMpcDeps REQUIRED)  # cmake/FindWheellegMpcDeps.cmake: wheelleg_deps::ldl, ::ipopt

wheelleg_add_module(linsolve
  SOURCES src/sparse_ldl.cpp src/ipopt_linear_solver.cpp src/mumps_fallback.cpp
  PRIVATE_DEPS wheelleg_deps::ldl wheelleg_deps::ipopt)
