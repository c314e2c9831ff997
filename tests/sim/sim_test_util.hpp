#pragma once
/// @file sim_test_util.hpp
/// Shared helpers of the sim tests: the two presets, the standing leg length, the LQR gain, the
/// peak floor force over a few plant steps.

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim::testing {

/// The robot files, relative to the source tree (tests run there).
inline const char* const kPresets[] = {"config/dm_balance.yaml", "config/rm_infantry.yaml"};

/// The standing leg length used by the tests: the middle of the robot file's range (the plant's
/// NamedPose::kStanding).
inline double StandingLegLength(const robot::RobotConfig& robot) {
  return 0.5 * (robot.dynamics.leg_length_min_m + robot.dynamics.leg_length_max_m);
}

/// Continuous LQR of lqr/ at leg length L0 (the robot file's weights).
inline lqr::WheelLegGain LqrGain(const robot::RobotConfig& robot, double leg_length_m) {
  const dynamics::WheelLegModel model(robot.dynamics);
  const lqr::RiccatiResult r = lqr::DesignWheelLegLqr(model, leg_length_m, robot.lqr);
  lqr::WheelLegGain k = lqr::WheelLegGain::Zero();
  if (r.ok()) k = r.K;
  return k;
}

/// The largest FloorNormalForce() [N] (every terrain geom) over the next `steps` plant steps;
/// a failing step is a test failure naming the plant's status and ends the count.
inline double PeakFloorForce(MujocoPlant& plant, int steps) {
  double force = 0.0;
  for (int k = 0; k < steps; ++k) {
    if (plant.Step1() != SimStatus::kOk || plant.Step2() != SimStatus::kOk) {
      ADD_FAILURE() << "plant step " << k << ": " << plant.status_message();
      break;
    }
    force = std::max(force, plant.FloorNormalForce());
  }
  return force;
}

}  // namespace wheelleg::sim::testing
