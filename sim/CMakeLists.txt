# wheelleg::sim: the MuJoCo plant (issue 10), built only when MuJoCo was found (top level).
wheelleg_add_module(sim
  SOURCES src/mjcf_model.cpp src/mujoco_plant.cpp src/sim_imu.cpp src/sil_bridge.cpp
  PUBLIC_DEPS wheelleg::robot wheelleg::kinematics wheelleg::dynamics wheelleg::drivers
              MuJoCo::MuJoCo Eigen3::Eigen)

# Headless rendering (EGL surfaceless on Mesa llvmpipe) and the PNG writer: optional.
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(EGL IMPORTED_TARGET egl)   # libegl-dev (+ libegl-mesa0, libgl1-mesa-dri)
endif()
find_package(ZLIB)                             # zlib1g-dev
if(EGL_FOUND AND ZLIB_FOUND)
  wheelleg_add_module(sim_render
    SOURCES src/render.cpp src/png_writer.cpp
    PUBLIC_DEPS wheelleg::sim
    PRIVATE_DEPS PkgConfig::EGL ZLIB::ZLIB)
else()
  message(STATUS "EGL or zlib not found: wheelleg::sim_render (headless rendering) not built")
endif()

# Scenarios (scenarios/*.yaml) and their runner: plant + bridge + MotorBus + the controller under
# test (the onboard runtime) + cycle log, with the success criteria (docs/sim.md "Scenarios").
wheelleg_add_module(sim_scenario
  SOURCES src/scenario.cpp src/scenario_eval.cpp src/scenario_runner.cpp src/scenario_runtime.cpp
          src/plan_file.cpp
  PUBLIC_DEPS wheelleg::sim wheelleg::runtime wheelleg::common
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
