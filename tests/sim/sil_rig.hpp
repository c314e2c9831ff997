#pragma once
/// @file sil_rig.hpp
/// Test rig of the SIL bridge: a preset's plant, the bridge, and one drivers::MotorBus per bus on
/// the bridge's ports, i.e. the onboard runtime's view (issue 9) reduced to what the tests need.

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/motor_bus.hpp"
#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/sim/sil_bridge.hpp"

namespace wheelleg::sim::testing {

/// Where a joint's motor lives: bus index and motor index on that MotorBus.
struct MotorRef {
  std::size_t bus = 0;
  std::size_t motor = 0;
};

struct SilRig {
  /// `loop_rate_hz` > 0 replaces the robot file's can.loop_rate_hz.
  explicit SilRig(const std::string& preset, const SilBridgeOptions& options = {},
                  double loop_rate_hz = 0.0)
      : SilRig(robot::LoadRobotConfig(preset), loop_rate_hz, options) {}
  /// The preset's plant with another `can:` section.
  SilRig(const std::string& preset, drivers::CanConfig can_config,
         const SilBridgeOptions& options = {})
      : SilRig(robot::LoadRobotConfig(preset), std::move(can_config), options) {}
  /// The robot file's own `can:` section (the one loader's), at another rate if `loop_rate_hz` > 0.
  SilRig(const robot::RobotConfig& robot_config, double loop_rate_hz,
         const SilBridgeOptions& options)
      : SilRig(robot_config, WithRate(robot_config.can, loop_rate_hz), options) {}
  SilRig(robot::RobotConfig robot_config, drivers::CanConfig can_config,
         const SilBridgeOptions& options)
      : robot(std::move(robot_config)),
        can(std::move(can_config)),
        plant(MujocoPlant::Generated(robot)),
        bridge(&plant, can, MotorJointMapOf(robot), options) {
    for (const auto& b : can.buses) {
      buses.push_back(std::make_unique<drivers::MotorBus>(b.name, can.MotorsOnBus(b.name),
                                                          &bridge.port(b.name)));
    }
    const MotorJointMap map = MotorJointMapOf(robot);
    for (int side = 0; side < 2; ++side) {
      refs[side][0] = Ref(map[side].rear_hip);
      refs[side][1] = Ref(map[side].front_hip);
      refs[side][2] = Ref(map[side].wheel);
    }
  }

  static drivers::CanConfig WithRate(drivers::CanConfig c, double loop_rate_hz) {
    if (loop_rate_hz > 0.0) c.loop_rate_hz = loop_rate_hz;
    return c;
  }
  MotorRef Ref(const std::string& name) const {
    for (std::size_t b = 0; b < buses.size(); ++b) {
      if (auto i = buses[b]->Find(name)) return {b, *i};
    }
    ADD_FAILURE() << "no motor " << name;
    return {};
  }
  drivers::MotorBus& Bus(const MotorRef& r) { return *buses[r.bus]; }
  const drivers::MotorState& State(int side, int slot) {
    const MotorRef& r = refs[side][slot];
    return buses[r.bus]->state(r.motor);
  }
  const drivers::MotorConfig& Config(int side, int slot) {
    const MotorRef& r = refs[side][slot];
    return buses[r.bus]->config(r.motor);
  }

  /// One plant step; in a cycle step `control` runs first, then every bus cycles.
  template <typename Control>
  bool Step(Control&& control) {
    if (bridge.BeginStep() != SimStatus::kOk) return false;
    if (bridge.IsCycleStep()) {
      control();
      for (auto& b : buses) last_report = b->Cycle(bridge.CycleDeadlineNs());
    }
    return bridge.EndStep() == SimStatus::kOk;
  }
  bool Step() {
    return Step([] {});
  }

  /// Configure, verify the DM registers, activate, wait for the enables: returns true when every
  /// motor is active with fresh feedback.
  bool BringUp() {
    for (auto& b : buses) b->ConfigureAll();
    for (int i = 0; i < 40; ++i) {
      if (!Step()) return false;
    }
    for (auto& b : buses) {
      if (b->ActivateAll() != drivers::LifecycleStatus::kOk) return false;
    }
    for (int i = 0; i < 10; ++i) {
      if (!Step()) return false;
    }
    for (auto& b : buses) {
      for (std::size_t i = 0; i < b->size(); ++i) {
        if (b->state(i).lifecycle != drivers::Lifecycle::kActive ||
            b->state(i).freshness != drivers::Freshness::kFresh) {
          ADD_FAILURE() << b->config(i).name << " is " << drivers::ToString(b->state(i).lifecycle)
                        << " / " << drivers::ToString(b->state(i).freshness);
          return false;
        }
      }
    }
    return true;
  }

  robot::RobotConfig robot;
  drivers::CanConfig can;
  MujocoPlant plant;
  SilBridge bridge;
  std::vector<std::unique_ptr<drivers::MotorBus>> buses;
  std::array<std::array<MotorRef, 3>, 2> refs{};  // [side][rear hip, front hip, wheel]
  drivers::CycleReport last_report;
};

/// The plant's joint value of a slot (0 rear hip, 1 front hip, 2 wheel).
inline double JointPosition(const SensorReadings& s, int side, int slot) {
  const LegJointReadings& l = s.legs[side];
  return slot == 0 ? l.phi1_rad : slot == 1 ? l.phi4_rad : l.wheel_angle_rad;
}
inline double JointRate(const SensorReadings& s, int side, int slot) {
  const LegJointReadings& l = s.legs[side];
  return slot == 0 ? l.phi1_rate_radps : slot == 1 ? l.phi4_rate_radps : l.wheel_rate_radps;
}
inline double JointTorque(const JointTorques& t, int side, int slot) {
  return slot == 0 ? t[side].hip_rear_nm : slot == 1 ? t[side].hip_front_nm : t[side].wheel_nm;
}
inline double& JointTorqueRef(JointTorques& t, int side, int slot) {
  return slot == 0 ? t[side].hip_rear_nm : slot == 1 ? t[side].hip_front_nm : t[side].wheel_nm;
}

}  // namespace wheelleg::sim::testing
