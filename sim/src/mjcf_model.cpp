#include "wheelleg/sim/mjcf_model.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/five_bar.hpp"

namespace wheelleg::sim {
namespace {

void Fail(const std::string& field, double value, const std::string& range) {
  std::ostringstream os;
  os << "sim model options: " << field << " = " << value << ": must be " << range;
  throw common::ConfigError(os.str());
}

/// A 3-vector in the base frame (x forward, y left, z up).
struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
Vec3 operator-(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 Mid(const Vec3& a, const Vec3& b) {
  return {0.5 * (a.x + b.x), 0.5 * (a.y + b.y), 0.5 * (a.z + b.z)};
}
double Norm(const Vec3& a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }

/// Writes numbers with round-trip precision.
class Xml {
 public:
  Xml() { os_.precision(std::numeric_limits<double>::max_digits10); }
  std::ostringstream& os() { return os_; }
  std::string V(const Vec3& v) {
    std::ostringstream s;
    s.precision(std::numeric_limits<double>::max_digits10);
    s << v.x << ' ' << v.y << ' ' << v.z;
    return s.str();
  }

 private:
  std::ostringstream os_;
};

std::string Num(double v) {
  std::ostringstream s;
  s.precision(std::numeric_limits<double>::max_digits10);
  s << v;
  return s.str();
}

/// Inertia of a uniform rod of mass m from p to q (body frame, in the xz plane) with radius
/// r = 0.1 |q - p| about its centre: axial m r^2 / 2, transverse m (3 r^2 + len^2) / 12.
/// Returns the MJCF `<inertial>` element.
std::string RodInertial(double mass_kg, const Vec3& p, const Vec3& q) {
  const Vec3 d = q - p;
  const double len = Norm(d);
  const double r = 0.1 * len;
  const double axial = mass_kg * r * r / 2.0;
  const double transverse = mass_kg * (3.0 * r * r + len * len) / 12.0;
  const double ux = d.x / len, uz = d.z / len;  // d.y == 0: the leg is planar
  // I = axial u u^T + transverse (Id - u u^T)
  const double ixx = axial * ux * ux + transverse * (1.0 - ux * ux);
  const double iyy = transverse;
  const double izz = axial * uz * uz + transverse * (1.0 - uz * uz);
  const double ixz = (axial - transverse) * ux * uz;
  Xml x;
  x.os() << "<inertial pos=\"" << x.V(Mid(p, q)) << "\" mass=\"" << Num(mass_kg)
         << "\" fullinertia=\"" << Num(ixx) << ' ' << Num(iyy) << ' ' << Num(izz) << " 0 "
         << Num(ixz) << " 0\"/>";
  return x.os().str();
}

}  // namespace

void SimModelOptions::Validate() const {
  if (!(timestep_s > 0.0 && timestep_s <= 0.01)) Fail("timestep_s", timestep_s, "in (0, 0.01]");
  if (!(half_track_m >= 0.0 && half_track_m <= 2.0)) {
    Fail("half_track_m", half_track_m, "0 (derived) or in (0, 2]");
  }
  if (!(wheel_width_m >= 0.0 && wheel_width_m <= 1.0)) {
    Fail("wheel_width_m", wheel_width_m, "0 (derived) or in (0, 1]");
  }
  if (!(reference_leg_length_m >= 0.0 && reference_leg_length_m <= 2.0)) {
    Fail("reference_leg_length_m", reference_leg_length_m, "0 (mid-range) or in (0, 2]");
  }
  if (!(ground_friction > 0.0 && ground_friction <= 10.0)) {
    Fail("ground_friction", ground_friction, "in (0, 10]");
  }
  const std::pair<const char*, double> non_negative[] = {{"hip_armature_kgm2", hip_armature_kgm2},
                                                         {"hip_damping_nms", hip_damping_nms},
                                                         {"knee_damping_nms", knee_damping_nms},
                                                         {"wheel_damping_nms", wheel_damping_nms}};
  for (const auto& [name, value] : non_negative) {
    if (!(value >= 0.0 && std::isfinite(value))) Fail(name, value, ">= 0 and finite");
  }
  if (offscreen_width_px < 16 || offscreen_width_px > 4096) {
    Fail("offscreen_width_px", offscreen_width_px, "in [16, 4096]");
  }
  if (offscreen_height_px < 16 || offscreen_height_px > 4096) {
    Fail("offscreen_height_px", offscreen_height_px, "in [16, 4096]");
  }
}

std::string GenerateMjcf(const robot::RobotConfig& robot, const SimModelOptions& options) {
  options.Validate();
  const dynamics::WheelLegParams& dyn = robot.dynamics;
  const kinematics::FiveBarParams& fb = robot.five_bar.params;
  const kinematics::FiveBarGeometry& g = fb.geometry;
  const double radius = dyn.wheel_radius_m;
  const double half_track = options.half_track_m > 0.0 ? options.half_track_m : 3.0 * radius;
  const double wheel_width = options.wheel_width_m > 0.0 ? options.wheel_width_m : 0.5 * radius;
  // The leg plane sits inside the wheel, with a gap of a fifth of the tyre width.
  const double leg_offset = half_track - 0.7 * wheel_width;
  if (!(leg_offset > 0.0)) {
    Fail("half_track_m", half_track, "larger than 0.7 * wheel_width_m (legs inside the wheels)");
  }
  const double l_ref = options.reference_leg_length_m > 0.0
                           ? options.reference_leg_length_m
                           : 0.5 * (dyn.leg_length_min_m + dyn.leg_length_max_m);

  // Reference pose (qpos0): the leg vertical at l_ref, every body frame parallel to the base, so
  // all joint angles are 0 there and the loop is closed at compile time (mujoco-notes 3.3).
  const kinematics::FiveBar five_bar(fb);
  kinematics::JointVector q_ref;
  const kinematics::FiveBarStatus ik = five_bar.Inverse(l_ref, std::numbers::pi / 2.0, &q_ref);
  if (!kinematics::HasResult(ik)) {
    Fail("reference_leg_length_m", l_ref,
         "reachable with the leg vertical (five-bar IK: " + std::string(ToString(ik)) + ")");
  }
  kinematics::FiveBarPose pose;
  if (!kinematics::HasResult(five_bar.Forward(q_ref, &pose))) {
    Fail("reference_leg_length_m", l_ref, "a valid five-bar pose");
  }
  auto to_base = [&](const Eigen::Vector2d& p, double y) {
    return Vec3{p.x() - 0.5 * g.l5_m, y, -p.y()};
  };

  // Masses (docs/sim.md): each side gets half of the lumped wheel and leg; the leg's half is
  // spread over the four links in proportion to their lengths (uniform rods).
  const double wheel_mass = 0.5 * dyn.wheel_mass_kg;
  const double wheel_iyy = 0.5 * dyn.wheel_inertia_kgm2;
  const double wheel_idiam = 0.5 * wheel_iyy;  // thin disk: diametral = axial / 2
  const double link_total = g.l1_m + g.l2_m + g.l3_m + g.l4_m;
  const double leg_density = 0.5 * dyn.leg_mass_kg / link_total;  // kg/m per side
  // Body: pitch inertia IM from the robot file; roll/yaw from a box of width w between the legs,
  // sharing IM's length and height terms equally (they are not given separately).
  const double body_width = 2.0 * (leg_offset - 0.1 * wheel_width);
  const double roll_yaw =
      dyn.body_mass_kg * body_width * body_width / 12.0 + 0.5 * dyn.body_inertia_kgm2;
  const double box_half_x = std::max(0.75 * g.l5_m, 1.5 * radius);
  const double box_half_z = 0.5 * radius;
  const double body_height = l_ref + radius;
  const double view = 3.5 * (dyn.leg_length_max_m + radius);

  const double hip_limit = fb.joint_torque_max_nm;
  const double wheel_limit = 0.5 * robot.limits.wheel_torque_max_nm;

  Xml x;
  auto& o = x.os();
  o << "<mujoco model=\"wheelleg_" << robot.name << "\">\n";
  o << "  <!-- Generated by wheelleg::sim::GenerateMjcf from " << robot.file
    << "; conventions: sim/include/wheelleg/sim/mjcf_model.hpp, docs/sim.md -->\n";
  o << "  <compiler angle=\"radian\" autolimits=\"true\" inertiafromgeom=\"false\"/>\n";
  o << "  <option timestep=\"" << Num(options.timestep_s) << "\" gravity=\"0 0 "
    << Num(-dyn.gravity_mps2)
    << "\" integrator=\"Euler\" solver=\"Newton\" iterations=\"50\" tolerance=\"1e-10\""
       " cone=\"elliptic\" impratio=\"10\"/>\n";
  o << "  <size nconmax=\"100\" njmax=\"400\"/>\n";
  o << "  <visual>\n    <global offwidth=\"" << options.offscreen_width_px << "\" offheight=\""
    << options.offscreen_height_px << "\"/>\n    <quality shadowsize=\"0\" offsamples=\"0\"/>\n"
    << "  </visual>\n";
  o << "  <asset>\n"
       "    <texture name=\"grid\" type=\"2d\" builtin=\"checker\" rgb1=\"0.25 0.3 0.35\""
       " rgb2=\"0.45 0.5 0.55\" width=\"256\" height=\"256\"/>\n"
       "    <material name=\"grid\" texture=\"grid\" texrepeat=\"1 1\" texuniform=\"true\"/>\n"
       "  </asset>\n";
  o << "  <worldbody>\n";
  o << "    <light name=\"sun\" directional=\"true\" pos=\"0 -1 3\" dir=\"0 0.3 -1\"/>\n";
  o << "    <geom name=\"floor\" type=\"plane\" size=\"50 50 0.1\" material=\"grid\" contype=\"0\""
       " conaffinity=\"1\" friction=\""
    << Num(options.ground_friction) << " 0.005 0.0001\" condim=\"3\"/>\n";
  o << "    <body name=\"base\" pos=\"0 0 " << Num(body_height) << "\">\n";
  o << "      <freejoint name=\"root\"/>\n";
  o << "      <inertial pos=\"0 0 " << Num(dyn.body_com_offset_m) << "\" mass=\""
    << Num(dyn.body_mass_kg) << "\" diaginertia=\"" << Num(roll_yaw) << ' '
    << Num(dyn.body_inertia_kgm2) << ' ' << Num(roll_yaw) << "\"/>\n";
  o << "      <geom name=\"body\" type=\"box\" pos=\"0 0 " << Num(dyn.body_com_offset_m)
    << "\" size=\"" << Num(box_half_x) << ' ' << Num(0.5 * body_width) << ' ' << Num(box_half_z)
    << "\" rgba=\"0.8 0.5 0.2 1\" contype=\"1\" conaffinity=\"0\"/>\n";
  o << "      <site name=\"imu\" pos=\"0 0 " << Num(dyn.body_com_offset_m)
    << "\" size=\"0.005\"/>\n";
  // Side camera on the robot's right, looking along +y and 0.12 rad down at the hip midpoint.
  const double tilt = 0.12;
  o << "      <camera name=\"side\" mode=\"trackcom\" pos=\"0 " << Num(-view) << ' '
    << Num(view * std::tan(tilt)) << "\" xyaxes=\"1 0 0 0 " << Num(std::sin(tilt)) << ' '
    << Num(std::cos(tilt)) << "\"/>\n";

  for (int s = 0; s < 2; ++s) {
    const std::string side(kSideNames[s]);
    const double y = s == kLeft ? leg_offset : -leg_offset;
    const double y_wheel = (s == kLeft ? 1.0 : -1.0) * (half_track - leg_offset);
    const Vec3 a = to_base(Eigen::Vector2d(0.0, 0.0), y);
    const Vec3 e = to_base(Eigen::Vector2d(g.l5_m, 0.0), y);
    const Vec3 b = to_base(pose.b_m, y);
    const Vec3 c = to_base(pose.c_m, y);
    const Vec3 d = to_base(pose.d_m, y);
    const Vec3 zero{};
    const std::string hip_range_1 =
        Num(fb.limits.phi1_min_rad - q_ref[0]) + " " + Num(fb.limits.phi1_max_rad - q_ref[0]);
    const std::string hip_range_4 =
        Num(fb.limits.phi4_min_rad - q_ref[1]) + " " + Num(fb.limits.phi4_max_rad - q_ref[1]);
    const std::string link_geom =
        "type=\"capsule\" size=\"" + Num(0.08 * radius) + "\" contype=\"0\" conaffinity=\"0\"";
    // Rear chain A -> B -> C (+ wheel).
    o << "      <body name=\"thigh_rear_" << side << "\" pos=\"" << x.V(a) << "\">\n";
    o << "        <joint name=\"hip_rear_" << side << "\" type=\"hinge\" axis=\"0 1 0\" range=\""
      << hip_range_1 << "\" armature=\"" << Num(options.hip_armature_kgm2) << "\" damping=\""
      << Num(options.hip_damping_nms) << "\"/>\n";
    o << "        " << RodInertial(leg_density * g.l1_m, zero, b - a) << "\n";
    o << "        <geom " << link_geom << " fromto=\"0 0 0 " << x.V(b - a)
      << "\" rgba=\"0.3 0.3 0.8 1\"/>\n";
    o << "        <body name=\"shank_rear_" << side << "\" pos=\"" << x.V(b - a) << "\">\n";
    o << "          <joint name=\"knee_rear_" << side << "\" type=\"hinge\" axis=\"0 1 0\""
      << " damping=\"" << Num(options.knee_damping_nms) << "\"/>\n";
    o << "          " << RodInertial(leg_density * g.l2_m, zero, c - b) << "\n";
    o << "          <geom " << link_geom << " fromto=\"0 0 0 " << x.V(c - b)
      << "\" rgba=\"0.3 0.3 0.8 1\"/>\n";
    o << "          <site name=\"c_rear_" << side << "\" pos=\"" << x.V(c - b)
      << "\" size=\"0.004\"/>\n";
    o << "          <body name=\"wheel_" << side << "\" pos=\"" << x.V(c - b + Vec3{0, y_wheel, 0})
      << "\">\n";
    o << "            <joint name=\"wheel_" << side << "\" type=\"hinge\" axis=\"0 1 0\""
      << " damping=\"" << Num(options.wheel_damping_nms) << "\"/>\n";
    o << "            <inertial pos=\"0 0 0\" mass=\"" << Num(wheel_mass) << "\" diaginertia=\""
      << Num(wheel_idiam) << ' ' << Num(wheel_iyy) << ' ' << Num(wheel_idiam) << "\"/>\n";
    o << "            <geom name=\"tyre_" << side << "\" type=\"cylinder\" size=\"" << Num(radius)
      << ' ' << Num(0.5 * wheel_width)
      << "\" quat=\"0.70710678118654757 0.70710678118654757 0 0\" rgba=\"0.15 0.15 0.15 1\""
         " contype=\"1\" conaffinity=\"0\" friction=\""
      << Num(options.ground_friction) << " 0.005 0.0001\" condim=\"3\"/>\n";
    o << "            <geom name=\"spoke_" << side << "\" type=\"box\" size=\"" << Num(0.9 * radius)
      << ' ' << Num(0.55 * wheel_width) << ' ' << Num(0.1 * radius)
      << "\" rgba=\"0.9 0.9 0.9 1\" contype=\"0\" conaffinity=\"0\"/>\n";
    o << "          </body>\n";
    o << "        </body>\n";
    o << "      </body>\n";
    // Front chain E -> D -> C.
    o << "      <body name=\"thigh_front_" << side << "\" pos=\"" << x.V(e) << "\">\n";
    o << "        <joint name=\"hip_front_" << side << "\" type=\"hinge\" axis=\"0 1 0\" range=\""
      << hip_range_4 << "\" armature=\"" << Num(options.hip_armature_kgm2) << "\" damping=\""
      << Num(options.hip_damping_nms) << "\"/>\n";
    o << "        " << RodInertial(leg_density * g.l4_m, zero, d - e) << "\n";
    o << "        <geom " << link_geom << " fromto=\"0 0 0 " << x.V(d - e)
      << "\" rgba=\"0.3 0.6 0.3 1\"/>\n";
    o << "        <body name=\"shank_front_" << side << "\" pos=\"" << x.V(d - e) << "\">\n";
    o << "          <joint name=\"knee_front_" << side << "\" type=\"hinge\" axis=\"0 1 0\""
      << " damping=\"" << Num(options.knee_damping_nms) << "\"/>\n";
    o << "          " << RodInertial(leg_density * g.l3_m, zero, c - d) << "\n";
    o << "          <geom " << link_geom << " fromto=\"0 0 0 " << x.V(c - d)
      << "\" rgba=\"0.3 0.6 0.3 1\"/>\n";
    o << "          <site name=\"c_front_" << side << "\" pos=\"" << x.V(c - d)
      << "\" size=\"0.004\"/>\n";
    o << "        </body>\n";
    o << "      </body>\n";
  }
  o << "    </body>\n";
  o << "  </worldbody>\n";

  // Loop closure at C, stiffest time constant refsafe allows (2 dt, mujoco-notes 4.1).
  o << "  <equality>\n";
  for (int s = 0; s < 2; ++s) {
    const std::string side(kSideNames[s]);
    const double y = s == kLeft ? leg_offset : -leg_offset;
    const Vec3 c_minus_b = to_base(pose.c_m, y) - to_base(pose.b_m, y);
    o << "    <connect name=\"loop_" << side << "\" body1=\"shank_rear_" << side
      << "\" body2=\"shank_front_" << side << "\" anchor=\"" << x.V(c_minus_b) << "\" solref=\""
      << Num(2.0 * options.timestep_s) << " 1\" solimp=\"0.99 0.999 0.001\"/>\n";
  }
  o << "  </equality>\n";
  // The links of one leg touch each other at B, C, D: no contacts (collision is off anyway).
  o << "  <actuator>\n";
  for (int s = 0; s < 2; ++s) {
    const std::string side(kSideNames[s]);
    for (const char* j : {"hip_rear_", "hip_front_"}) {
      o << "    <motor name=\"" << j << side << "\" joint=\"" << j << side << "\" gear=\"1\""
        << " ctrlrange=\"" << Num(-hip_limit) << ' ' << Num(hip_limit) << "\"/>\n";
    }
    o << "    <motor name=\"wheel_" << side << "\" joint=\"wheel_" << side << "\" gear=\"1\""
      << " ctrlrange=\"" << Num(-wheel_limit) << ' ' << Num(wheel_limit) << "\"/>\n";
  }
  o << "  </actuator>\n";
  o << "  <sensor>\n";
  o << "    <framequat name=\"imu_quat\" objtype=\"site\" objname=\"imu\"/>\n";
  o << "    <gyro name=\"imu_gyro\" site=\"imu\"/>\n";
  o << "    <accelerometer name=\"imu_accel\" site=\"imu\"/>\n";
  for (int s = 0; s < 2; ++s) {
    const std::string side(kSideNames[s]);
    for (const char* j : {"hip_rear_", "hip_front_", "wheel_"}) {
      o << "    <jointpos name=\"q_" << j << side << "\" joint=\"" << j << side << "\"/>\n";
      o << "    <jointvel name=\"dq_" << j << side << "\" joint=\"" << j << side << "\"/>\n";
    }
  }
  o << "  </sensor>\n";
  o << "</mujoco>\n";
  return o.str();
}

}  // namespace wheelleg::sim
