#include "wheelleg/drivers/joint_units.hpp"

#include <numbers>

#include "wheelleg/drivers/dji_codec.hpp"

namespace wheelleg::drivers {
namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
}

JointValues OutputToJoint(const MotorConfig& m, const JointValues& output) noexcept {
  return {m.direction * output.position_rad + m.zero_offset_rad,
          m.direction * output.velocity_radps, m.direction * output.torque_nm};
}

JointValues JointToOutput(const MotorConfig& m, const JointValues& joint) noexcept {
  // direction is +1 or -1 (validated by CanConfig): dividing by it is multiplying by it.
  return {m.direction * (joint.position_rad - m.zero_offset_rad),
          m.direction * joint.velocity_radps, m.direction * joint.torque_nm};
}

JointValues DmToJoint(const MotorConfig& m, double position_rad, double velocity_radps,
                      double torque_nm) noexcept {
  return OutputToJoint(m, {position_rad, velocity_radps, torque_nm});
}

JointValues DjiToJoint(const MotorConfig& m, std::int64_t rotor_counts,
                       std::int16_t rotor_speed_rpm, double current_a) noexcept {
  const double output_rad =
      static_cast<double>(rotor_counts) * kTwoPi / kDjiEncoderCounts / m.gear_ratio;
  const double output_radps = rotor_speed_rpm * kTwoPi / 60.0 / m.gear_ratio;
  return DmToJoint(m, output_rad, output_radps, current_a * m.torque_constant_nm_per_a);
}

JointValues LkToJoint(const MotorConfig& m, std::int64_t encoder_counts, std::int16_t speed_dps,
                      std::int16_t iq_raw) noexcept {
  const double output_rad = static_cast<double>(encoder_counts) * kTwoPi / kLkEncoderCounts;
  const double output_radps = speed_dps * std::numbers::pi / 180.0;
  return DmToJoint(m, output_rad, output_radps,
                   iq_raw * m.amps_per_lsb * m.torque_constant_nm_per_a);
}

}  // namespace wheelleg::drivers
