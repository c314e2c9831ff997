#include "wheelleg/sim/sil_bridge.hpp"

#include <climits>
#include <cmath>
#include <stdexcept>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/drivers/joint_units.hpp"
#include "wheelleg/drivers/motor_bus.hpp"

namespace wheelleg::sim {
namespace {

const char* SlotName(JointSlot s) {
  switch (s) {
    case JointSlot::kRearHip:
      return "rear_hip";
    case JointSlot::kFrontHip:
      return "front_hip";
    case JointSlot::kWheel:
      return "wheel";
  }
  return "?";
}

double& TorqueOf(JointTorques& t, int side, JointSlot slot) {
  switch (slot) {
    case JointSlot::kRearHip:
      return t[side].hip_rear_nm;
    case JointSlot::kFrontHip:
      return t[side].hip_front_nm;
    case JointSlot::kWheel:
      break;
  }
  return t[side].wheel_nm;
}

// The joint-sense torque an emulated motor applies (drivers' convention, joint_units.hpp).
double JointTorqueOf(const drivers::MotorEmulator& e) noexcept {
  return drivers::OutputToJoint(e.config(), {0.0, 0.0, e.applied_torque_nm()}).torque_nm;
}

}  // namespace

MotorJointMap MotorJointMapOf(const robot::RobotConfig& robot) {
  MotorJointMap map;
  const kinematics::LegSide sides[2] = {kinematics::LegSide::kLeft, kinematics::LegSide::kRight};
  for (int s = 0; s < 2; ++s) {
    const robot::LegMotors& leg = robot.leg(sides[s]);
    map[s] = {leg.names[static_cast<std::size_t>(robot::LegJoint::kJoint1)],
              leg.names[static_cast<std::size_t>(robot::LegJoint::kJoint4)],
              leg.names[static_cast<std::size_t>(robot::LegJoint::kWheel)]};
  }
  return map;
}

SilBridge::SilBridge(MujocoPlant* plant, drivers::CanConfig can, const MotorJointMap& map,
                     const SilBridgeOptions& options)
    : plant_(plant), can_(std::move(can)), imu_(options.imu) {
  if (plant_ == nullptr) throw std::invalid_argument("SilBridge: null plant");
  // Plant step and CAN cycle.
  const double dt = plant_->timestep_s();
  step_ns_ = std::llround(dt * 1e9);
  if (!(can_.loop_rate_hz > 0.0)) {
    throw common::ConfigError("SilBridge: can.loop_rate_hz = " + std::to_string(can_.loop_rate_hz) +
                              ": must be > 0");
  }
  const double ratio = 1.0 / (can_.loop_rate_hz * dt);
  const long steps = std::lround(ratio);
  if (steps < 1 || std::abs(ratio - static_cast<double>(steps)) > 1e-9 * ratio) {
    throw common::ConfigError("SilBridge: can.loop_rate_hz = " + std::to_string(can_.loop_rate_hz) +
                              " is not the plant rate " + std::to_string(1.0 / dt) +
                              " Hz divided by a whole number of steps");
  }
  steps_per_cycle_ = static_cast<std::uint64_t>(steps);

  // Buses, emulators, host ports.
  for (const auto& b : can_.buses) network_.AddBus(b.name, b.bitrate_bps, options.bus_seed);
  emulators_ = drivers::MakeEmulators(can_, &network_, options.emulator);
  for (const auto& b : can_.buses) {
    drivers::VirtualCanPort& port = network_.Find(b.name)->AddPort("sil_host");
    port.SetFilters(drivers::MotorBus::FeedbackIds(can_.MotorsOnBus(b.name)));
    ports_.push_back(&port);
  }

  // The joint map: every name once, every configured motor mapped.
  std::vector<bool> used(emulators_.size(), false);
  for (int side = 0; side < 2; ++side) {
    const std::array<std::pair<const std::string*, JointSlot>, 3> joints = {{
        {&map[side].rear_hip, JointSlot::kRearHip},
        {&map[side].front_hip, JointSlot::kFrontHip},
        {&map[side].wheel, JointSlot::kWheel},
    }};
    for (const auto& [name, slot] : joints) {
      const std::string where = std::string("SilBridge motor map ") +
                                (side == kLeft ? "left" : "right") + "." + SlotName(slot) + " = '" +
                                *name + "'";
      std::size_t found = emulators_.size();
      for (std::size_t i = 0; i < emulators_.size(); ++i) {
        if (emulators_[i]->config().name == *name) found = i;
      }
      if (found == emulators_.size()) {
        throw common::ConfigError(where + ": no such motor in the can: section");
      }
      if (used[found]) throw common::ConfigError(where + ": motor mapped twice");
      used[found] = true;
      const drivers::MotorConfig& m = emulators_[found]->config();
      if (std::abs(std::abs(m.direction) - 1.0) > 1e-12) {
        throw common::ConfigError(where + ": direction must be +1 or -1");
      }
      links_.push_back({emulators_[found].get(), side, slot});
    }
  }
  for (std::size_t i = 0; i < emulators_.size(); ++i) {
    if (!used[i]) {
      throw common::ConfigError("SilBridge motor map: configured motor '" +
                                emulators_[i]->config().name + "' drives no joint");
    }
  }
}

SilBridge::~SilBridge() = default;

drivers::VirtualCanPort& SilBridge::port(std::string_view bus_name) {
  for (std::size_t i = 0; i < can_.buses.size(); ++i) {
    if (can_.buses[i].name == bus_name) return *ports_[i];
  }
  throw std::out_of_range("SilBridge: no bus named '" + std::string(bus_name) + "'");
}

drivers::VirtualBus* SilBridge::bus(std::string_view bus_name) noexcept {
  for (std::size_t i = 0; i < network_.size(); ++i) {
    if (network_.bus(i).name() == bus_name) return &network_.bus(i);
  }
  return nullptr;
}

drivers::MotorEmulator* SilBridge::emulator(std::string_view motor_name) noexcept {
  for (auto& e : emulators_) {
    if (e->config().name == motor_name) return e.get();
  }
  return nullptr;
}

bool SilBridge::SilenceMotor(std::string_view motor_name, bool silent) noexcept {
  drivers::MotorEmulator* e = emulator(motor_name);
  if (e == nullptr) return false;
  e->SetSilent(silent);
  return true;
}

bool SilBridge::InjectMotorStatus(std::string_view motor_name, drivers::DmStatus status) noexcept {
  drivers::MotorEmulator* e = emulator(motor_name);
  if (e == nullptr || e->config().protocol != drivers::Protocol::kDmMit) return false;
  static_cast<drivers::DmMotorEmulator*>(e)->InjectStatus(status);
  return true;
}

SimStatus SilBridge::BeginStep() noexcept {
  const std::int64_t t = now_ns();
  // (1) events strictly before t_k see the previous shaft state.
  if (t > 0) network_.AdvanceTo(t - 1);
  // (2) kinematics and sensors of t_k.
  const SimStatus s = plant_->Step1();
  if (s != SimStatus::kOk) return s;
  plant_->ReadSensors(&sensors_);
  // (3) shafts and IMU at t_k.
  for (const Link& l : links_) {
    const LegJointReadings& leg = sensors_.legs[l.side];
    double q = 0.0, dq = 0.0;
    switch (l.slot) {
      case JointSlot::kRearHip:
        q = leg.phi1_rad;
        dq = leg.phi1_rate_radps;
        break;
      case JointSlot::kFrontHip:
        q = leg.phi4_rad;
        dq = leg.phi4_rate_radps;
        break;
      case JointSlot::kWheel:
        q = leg.wheel_angle_rad;
        dq = leg.wheel_rate_radps;
        break;
    }
    const drivers::MotorConfig& m = l.emulator->config();
    const drivers::JointValues shaft = drivers::JointToOutput(m, {q, dq, 0.0});
    l.emulator->SetShaftState(shaft.position_rad, shaft.velocity_radps);
  }
  imu_.Push(sensors_, t);
  // (4) the emulators' output torques, held over the step.
  for (const Link& l : links_) {
    TorqueOf(emulator_torques_, l.side, l.slot) = JointTorqueOf(*l.emulator);
  }
  return plant_->SetJointTorques(emulator_torques_, &applied_torques_);
}

SimStatus SilBridge::EndStep() noexcept {
  // Commands that arrived in the first half of the step act in this step (nearest step).
  const std::int64_t t = now_ns();
  const std::int64_t half = t + step_ns_ / 2;
  network_.AdvanceTo(half - 1);
  bool changed = false;
  for (const Link& l : links_) {
    // The emulator's own record: a listener on the bus would also time an LK motor's reply,
    // which shares the command identifier and (behind the DM replies) lands in the second half
    // of the step, so the command would act one step late.
    const std::int64_t a = l.emulator->command_arrival_ns();
    if (a >= t && a < half) {
      TorqueOf(emulator_torques_, l.side, l.slot) = JointTorqueOf(*l.emulator);
      changed = true;
    }
  }
  if (changed) {
    const SimStatus st = plant_->SetJointTorques(emulator_torques_, &applied_torques_);
    if (st != SimStatus::kOk) return st;
  }
  const SimStatus s = plant_->Step2();
  if (s == SimStatus::kOk) ++step_;
  return s;
}

}  // namespace wheelleg::sim
