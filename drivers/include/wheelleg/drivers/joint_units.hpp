#pragma once
/// @file joint_units.hpp
/// Raw motor feedback -> SI values at the joint (output shaft), one place for the conversions
/// and sign conventions used by MotorBus and the bring-up decoder:
///   joint_position_rad = direction * output_position_rad + zero_offset_rad
///   joint_velocity_radps = direction * output_velocity_radps,  joint_torque_nm likewise.
/// DJI: rotor counts (8192 per rotor turn) and rotor rpm are divided by gear_ratio; torque =
/// current_a * torque_constant_nm_per_a (output side). LK MF9025: 65536 counts per turn,
/// speed in deg/s, torque = iq_raw * amps_per_lsb * torque_constant_nm_per_a.

#include <cstdint>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/dm_codec.hpp"

namespace wheelleg::drivers {

inline constexpr int kLkEncoderCounts = 65536;  ///< MF9025: 16-bit encoder (reference section 3)

struct JointValues {
  double position_rad = 0.0;
  double velocity_radps = 0.0;
  double torque_nm = 0.0;
};

/// Output-shaft values in the motor's own sense -> joint values: THE place where `direction` and
/// `zero_offset_rad` are applied (every conversion below goes through it).
[[nodiscard]] JointValues OutputToJoint(const MotorConfig& m, const JointValues& output) noexcept;
/// The inverse: the output-shaft values (motor sense) that give these joint values; used for
/// torque commands (MotorBus) and by a simulator feeding an emulated motor (sim/).
[[nodiscard]] JointValues JointToOutput(const MotorConfig& m, const JointValues& joint) noexcept;

/// DM values are already output-side (position, velocity, torque of a state frame or command).
[[nodiscard]] JointValues DmToJoint(const MotorConfig& m, double position_rad,
                                    double velocity_radps, double torque_nm) noexcept;
/// `rotor_counts`: unwrapped rotor encoder count.
[[nodiscard]] JointValues DjiToJoint(const MotorConfig& m, std::int64_t rotor_counts,
                                     std::int16_t rotor_speed_rpm, double current_a) noexcept;
/// `encoder_counts`: unwrapped encoder count.
[[nodiscard]] JointValues LkToJoint(const MotorConfig& m, std::int64_t encoder_counts,
                                    std::int16_t speed_dps, std::int16_t iq_raw) noexcept;

}  // namespace wheelleg::drivers
