# Offline jump planner: the planar jump model (planar_model.hpp) and the multi-phase collocation
# problems on the optimisation layer (optim/). Derivation: docs/models/planar_jump.md.
wheelleg_add_module(planner
  SOURCES src/planar_model.cpp src/jump_planner.cpp src/clearance.cpp src/joint_loads.cpp src/joint_constraints.cpp
    src/tracking.cpp
  PUBLIC_DEPS wheelleg::dynamics wheelleg::kinematics wheelleg::optim wheelleg::lqr wheelleg::common
    Eigen3::Eigen)
