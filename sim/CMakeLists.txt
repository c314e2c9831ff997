# wheelleg::sim: the MuJoCo plant (issue 10), built only when MuJoCo was found (top level).
wheelleg_add_module(sim
  SOURCES src/mjcf_model.cpp src/mujoco_plant.cpp
  PUBLIC_DEPS wheelleg::robot wheelleg::kinematics wheelleg::dynamics MuJoCo::MuJoCo Eigen3::Eigen)
