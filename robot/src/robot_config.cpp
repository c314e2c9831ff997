#include "wheelleg/robot/robot_config.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "robot_build.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/drivers/joint_units.hpp"
#include "wheelleg/kinematics/five_bar.hpp"

namespace wheelleg::robot {

using common::ConfigSection;
using common::FormatNumber;
using kinematics::LegSide;

std::string_view KeyOf(LegJoint joint) noexcept {
  switch (joint) {
    case LegJoint::kJoint1:
      return "joint1_motor";
    case LegJoint::kJoint4:
      return "joint4_motor";
    case LegJoint::kWheel:
      return "wheel_motor";
  }
  return "?";
}

double JointAngleFromMotor(const drivers::MotorConfig& m, double motor_rad) noexcept {
  return drivers::DmToJoint(m, motor_rad, 0.0, 0.0).position_rad;
}

double MotorAngleFromJoint(const drivers::MotorConfig& m, double joint_rad) noexcept {
  // The drivers' map is affine with slope direction = +-1, so its inverse has the same slope.
  const double offset = JointAngleFromMotor(m, 0.0);
  const double slope = JointAngleFromMotor(m, 1.0) - offset;
  return (joint_rad - offset) / slope;
}

double MotorTorqueFromJoint(const drivers::MotorConfig& m, double joint_nm) noexcept {
  return joint_nm / drivers::DmToJoint(m, 0.0, 0.0, 1.0).torque_nm;
}

namespace internal {

void ProblemSink::Add(const std::string& message) {
  if (!collecting()) throw common::ConfigError(message);
  std::istringstream lines(message);
  std::string line;
  while (std::getline(lines, line)) {
    if (!line.empty()) problems_->push_back(line);
  }
}

namespace {

constexpr std::array<LegJoint, 3> kJoints = {LegJoint::kJoint1, LegJoint::kJoint4,
                                             LegJoint::kWheel};
constexpr std::array<const char*, 2> kSides = {"left", "right"};

std::string Pair(double a, double b) {
  std::string text = "[";  // appended piecewise (GCC 12 -Wrestrict false positive on "[" + s)
  text += FormatNumber(a);
  text += ", ";
  text += FormatNumber(b);
  text += "]";
  return text;
}

/// `legs:` names, without resolving them.
std::array<LegMotors, 2> ReadLegNames(const ConfigSection& legs) {
  std::array<LegMotors, 2> out;
  for (std::size_t s = 0; s < 2; ++s) {
    const ConfigSection side = legs.Section(kSides[s]);
    for (LegJoint j : kJoints) {
      const std::string key(KeyOf(j));
      std::string name = side.String(key);
      if (name.empty()) side.Fail(key, "(empty)", "must name a motor of can.motors");
      out[s].names[static_cast<std::size_t>(j)] = std::move(name);
    }
    side.Finish();
  }
  legs.Finish();
  return out;
}

std::string KnownMotors(const drivers::CanConfig& can) {
  std::string list;
  for (const auto& m : can.motors) list += (list.empty() ? "" : ", ") + m.name;
  return list;
}

/// Resolves the names against can.motors: each exists, drives one joint, every motor is used.
/// Returns false (problems reported) if a name does not resolve.
bool ResolveLegs(const std::string& file, const drivers::CanConfig& can,
                 std::array<LegMotors, 2>* legs, ProblemSink* sink) {
  bool ok = true;
  std::map<std::string, std::string> used;  // motor -> legs key
  for (std::size_t s = 0; s < 2; ++s) {
    for (LegJoint j : kJoints) {
      const std::string key = std::string("legs.") + kSides[s] + "." + std::string(KeyOf(j));
      const std::string& name = (*legs)[s].name(j);
      const auto it = std::find_if(can.motors.begin(), can.motors.end(),
                                   [&](const drivers::MotorConfig& m) { return m.name == name; });
      if (it == can.motors.end()) {
        sink->Add(file + ": " + key + " = " + name + ": no such motor in can.motors (" +
                  KnownMotors(can) + ")");
        ok = false;
        continue;
      }
      (*legs)[s].indices[static_cast<std::size_t>(j)] =
          static_cast<std::size_t>(it - can.motors.begin());
      const auto [prev, inserted] = used.emplace(name, key);
      if (!inserted) {
        sink->Add(file + ": " + key + " = " + name + ": motor already drives " + prev->second +
                  " (each motor drives one joint)");
        ok = false;
      }
    }
  }
  for (const auto& m : can.motors) {
    if (!used.count(m.name)) {
      sink->Add(file + ": can.motors." + m.name +
                ": drives no joint: name it as a joint1_motor, joint4_motor or wheel_motor in "
                "legs:");
    }
  }
  return ok;
}

/// Max over both hips of a leg of |J^T (F, Tp)| with the worst sign of Tp, over the range.
struct HipLoad {
  double joint_torque_nm = 0.0;
  double leg_length_m = 0.0;
  bool reachable = true;
};

HipLoad WorstHipLoad(const kinematics::FiveBarParams& params, double l_min, double l_max,
                     double force_n, double tp_per_leg_nm) {
  const kinematics::FiveBar leg(params);
  HipLoad worst;
  constexpr int kSamples = 200;
  for (int i = 0; i <= kSamples; ++i) {
    const double l0 = l_min + (l_max - l_min) * i / kSamples;
    kinematics::JointVector q;
    kinematics::FiveBarPose pose;
    const auto st = leg.Inverse(l0, std::numbers::pi / 2.0, &q);
    if (!kinematics::HasResult(st) || !kinematics::HasResult(leg.Forward(q, &pose))) {
      worst.reachable = false;  // reported by the reach check
      continue;
    }
    const Eigen::Matrix2d& jac = pose.jacobian;
    for (int c = 0; c < 2; ++c) {
      const double t = std::abs(jac(0, c) * force_n) + std::abs(jac(1, c) * tp_per_leg_nm);
      if (t > worst.joint_torque_nm) {
        worst.joint_torque_nm = t;
        worst.leg_length_m = l0;
      }
    }
  }
  return worst;
}

void CrossChecks(const RobotConfig& c, ProblemSink* sink) {
  const std::string& file = c.file;
  const double joint_max = c.five_bar.params.joint_torque_max_nm;
  const auto& lim = c.five_bar.params.limits;
  for (std::size_t s = 0; s < 2; ++s) {
    const LegSide side = s == 0 ? LegSide::kLeft : LegSide::kRight;
    for (LegJoint j : {LegJoint::kJoint1, LegJoint::kJoint4}) {
      const drivers::MotorConfig& m = c.motor(side, j);
      const std::string motor_key = "can.motors." + m.name;
      if (m.torque_limit_nm < joint_max) {
        sink->Add(file + ": " + motor_key +
                  ".torque_limit_nm = " + FormatNumber(m.torque_limit_nm) +
                  ": below five_bar.joint_torque_max_nm = " + FormatNumber(joint_max) +
                  ": the driver would clip one joint of a VMC command the five-bar allows and "
                  "turn the leg's force (raise torque_limit_nm or lower joint_torque_max_nm)");
      }
      if (m.protocol == drivers::Protocol::kDmMit) {
        const bool j1 = j == LegJoint::kJoint1;
        const double lo = j1 ? lim.phi1_min_rad : lim.phi4_min_rad;
        const double hi = j1 ? lim.phi1_max_rad : lim.phi4_max_rad;
        const double a = MotorAngleFromJoint(m, lo);
        const double b = MotorAngleFromJoint(m, hi);
        const double pmax = m.dm_limits.position_max_rad;
        if (std::max(std::abs(a), std::abs(b)) > pmax) {
          sink->Add(file + ": " + motor_key + ".position_max_rad = " + FormatNumber(pmax) +
                    ": the joint limits five_bar." + (j1 ? "phi1" : "phi4") + "_limits_rad " +
                    Pair(lo, hi) + " are motor angles " + Pair(std::min(a, b), std::max(a, b)) +
                    " rad (direction, zero_offset_rad), outside the MIT position range +-" +
                    FormatNumber(pmax) + " rad");
        }
      }
    }
    const drivers::MotorConfig& w = c.motor(side, LegJoint::kWheel);
    const double per_wheel = c.limits.wheel_torque_max_nm / 2.0;
    if (per_wheel > w.torque_limit_nm * (1.0 + 1e-12)) {
      sink->Add(file +
                ": limits.wheel_torque_max_nm = " + FormatNumber(c.limits.wheel_torque_max_nm) +
                ": the lumped wheel torque is shared equally by the two wheels, " +
                FormatNumber(per_wheel) + " N*m each, above can.motors." + w.name +
                ".torque_limit_nm = " + FormatNumber(w.torque_limit_nm));
    }
  }
  // Hips: each leg carries half the static weight above the axles and half the lumped Tp.
  const auto& d = c.dynamics;
  const double force_n = (d.body_mass_kg + d.leg_mass_kg) * d.gravity_mps2 / 2.0;
  const double tp_per_leg = c.limits.hip_torque_max_nm / 2.0;
  const HipLoad load =
      WorstHipLoad(c.five_bar.params, d.leg_length_min_m, d.leg_length_max_m, force_n, tp_per_leg);
  if (load.joint_torque_nm > joint_max * (1.0 + 1e-12)) {
    std::ostringstream msg;
    msg << std::setprecision(4) << file
        << ": limits.hip_torque_max_nm = " << FormatNumber(c.limits.hip_torque_max_nm)
        << ": half of it per leg (" << tp_per_leg
        << " N*m) with the static support force (body + legs) g / 2 = " << force_n << " N needs "
        << load.joint_torque_nm << " N*m at a hip joint (J^T, leg "
        << "vertical, L0 = " << load.leg_length_m
        << " m), above five_bar.joint_torque_max_nm = " << FormatNumber(joint_max);
    sink->Add(msg.str());
  }
}

/// The optional `control:` section (control_config.cpp), defaults resolved.
ControlConfig ReadControlSection(const ConfigSection& root, const dynamics::WheelLegParams& d) {
  ControlConfig control;
  if (const auto section = root.OptionalSection("control")) {
    control = ControlConfigFromSection(*section, d);
  }
  ResolveControlDefaults(d, &control);
  return control;
}

}  // namespace

std::optional<RobotConfig> Build(const ConfigSection& root, ProblemSink* sink,
                                 bool check_bus_load) {
  RobotConfig c;
  c.file = root.file();
  bool ok = true;
  ok &= sink->Stage([&] {
    c.name = root.String("name");
    if (c.name.empty()) root.Fail("name", "(empty)", "must be a non-empty robot name");
  });
  const bool five_bar_ok = sink->Stage(
      [&] { c.five_bar = kinematics::FiveBarConfig::FromConfig(root.Section("five_bar")); });
  bool dynamics_ok = sink->Stage([&] {
    const ConfigSection dynamics_section = root.Section("dynamics");
    c.dynamics = dynamics::WheelLegParams::FromConfig(dynamics_section);
    // The range is valid by itself here; now it must also be reachable by the legs.
    if (five_bar_ok) kinematics::CheckLegRangeReachable(c.five_bar, dynamics_section);
  });
  const bool limits_ok =
      sink->Stage([&] { c.limits = dynamics::WheelLegLimits::FromConfig(root.Section("limits")); });
  ok &= sink->Stage([&] { c.lqr = lqr::LqrDesign::FromConfig(root.Section("lqr")); });
  bool can_ok = sink->Stage([&] {
    // Collecting: parse without the load limit and report every overloaded bus (robot_check).
    c.can = sink->collecting() || !check_bus_load
                ? drivers::CanConfig::FromConfigUnchecked(root.Section("can"))
                : drivers::CanConfig::FromConfig(root.Section("can"));
  });
  std::array<LegMotors, 2> legs;
  bool legs_ok = sink->Stage([&] { legs = ReadLegNames(root.Section("legs")); });
  if (legs_ok && can_ok) {
    legs_ok = ResolveLegs(c.file, c.can, &legs, sink);
  } else if (legs_ok && sink->collecting()) {
    // can: did not parse: still check the names against the motors the file lists.
    drivers::CanConfig names;
    try {
      for (const auto& n : root.Section("can").Section("motors").Keys()) {
        drivers::MotorConfig m;
        m.name = n;
        names.motors.push_back(m);
      }
    } catch (const common::ConfigError&) {
      names.motors.clear();  // no motor list at all: reported by the can: stage
    }
    if (!names.motors.empty()) (void)ResolveLegs(c.file, names, &legs, sink);
  }
  c.legs = legs;
  if (dynamics_ok) ok &= sink->Stage([&] { c.control = ReadControlSection(root, c.dynamics); });
  // Unknown top-level keys, all of them (once each, also when duplicated).
  static const std::set<std::string> kKnown = {"name",   "five_bar", "legs", "dynamics",
                                               "limits", "lqr",      "can",  "control"};
  std::set<std::string> reported;
  for (const auto& key : root.Keys()) {
    if (!kKnown.count(key) && reported.insert(key).second) {
      sink->Add(c.file + ": " + key + ": unknown key (misspelled, or not used by this section)");
    }
  }
  ok = ok && five_bar_ok && dynamics_ok && limits_ok && can_ok && legs_ok;
  if (!ok) return std::nullopt;
  CrossChecks(c, sink);
  return c;
}

}  // namespace internal

RobotConfig LoadRobotConfigFromString(const std::string& yaml_text, const std::string& source_name,
                                      const LoadOptions& options) {
  internal::ProblemSink sink(nullptr);
  return *internal::Build(ConfigSection::FromString(yaml_text, source_name), &sink,
                          options.check_bus_load);
}

RobotConfig LoadRobotConfig(const std::string& path, const LoadOptions& options) {
  internal::ProblemSink sink(nullptr);
  return *internal::Build(ConfigSection::LoadFile(path), &sink, options.check_bus_load);
}

}  // namespace wheelleg::robot
