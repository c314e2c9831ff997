#pragma once
/// @file dm_codec.hpp
/// Damiao DM-J4310-2EC / DM-J8009-2EC / DM-H6215 MIT-mode protocol, pure bytes <-> SI units
/// at the motor's output shaft (the Damiao drives report output-side values).
/// Spec: shared/reference/motor-can-protocols.md sections 0.1 and 1 (official dmBots code).
///
/// - Command frames go to the motor's CAN_ID (ESC_ID, register 8); feedback comes on its
///   MST_ID (register 7), one reply per received command (no streaming).
/// - MIT packing: u = (x - x_min) * (2^bits - 1) / (x_max - x_min), truncated toward zero,
///   after clamping x to [x_min, x_max]; p 16 bit over +-P_MAX, v 12 bit over +-V_MAX,
///   kp 12 bit over 0..500, kd 12 bit over 0..5, t 12 bit over +-T_MAX.
/// - Signs are the motor's own (positive = the motor's positive direction); the Actuator layer
///   applies the configured direction.

#include <cstdint>

#include "wheelleg/drivers/can_transport.hpp"
#include "wheelleg/drivers/codec_status.hpp"

namespace wheelleg::drivers {

/// Per-model symmetric maxima; must equal the motor's PMAX/VMAX/TMAX registers (21/22/23).
struct DmLimits {
  double position_max_rad = 12.5;
  double velocity_max_radps = 30.0;
  double torque_max_nm = 10.0;
};

inline constexpr double kDmKpMax = 500.0;  ///< N*m/rad, fixed by the firmware
inline constexpr double kDmKdMax = 5.0;    ///< N*m*s/rad, fixed by the firmware
inline constexpr std::uint32_t kDmRegisterId = 0x7FF;

/// MIT setpoint: T = kp (p_des - p) + kd (v_des - v) + t_ff at the output shaft.
struct DmMitCommand {
  double position_rad = 0.0;
  double velocity_radps = 0.0;
  double kp_nm_per_rad = 0.0;
  double kd_nms_per_rad = 0.0;
  double torque_nm = 0.0;
};

/// The special frames FF*7 + code on the command ID.
enum class DmSpecial : std::uint8_t {
  kEnable = 0xFC,
  kDisable = 0xFD,
  kSaveZero = 0xFE,
  kClearError = 0xFB,
};

/// High nibble of feedback D0 (official damiao.h / basic_framework table).
enum class DmStatus : std::uint8_t {
  kDisabled = 0x0,
  kEnabled = 0x1,
  kOverVoltage = 0x8,
  kUnderVoltage = 0x9,
  kOverCurrent = 0xA,
  kMosOverTemperature = 0xB,
  kCoilOverTemperature = 0xC,
  kCommunicationLost = 0xD,
  kOverload = 0xE,
};

[[nodiscard]] std::string_view ToString(DmStatus status) noexcept;
/// True for 0x8..0xE (faults).
[[nodiscard]] bool IsFault(DmStatus status) noexcept;

/// Decoded state frame.
struct DmFeedback {
  std::uint8_t id_low_nibble = 0;  ///< low 4 bits of the motor's CAN_ID (routing uses MST_ID)
  DmStatus status = DmStatus::kDisabled;
  std::uint16_t position_raw = 0;
  std::uint16_t velocity_raw = 0;
  std::uint16_t torque_raw = 0;
  double position_rad = 0.0;
  double velocity_radps = 0.0;
  double torque_nm = 0.0;
  double mos_temperature_c = 0.0;
  double rotor_temperature_c = 0.0;
};

/// Registers used by the driver (all on 0x7FF; value types per official is_in_ranges()).
enum class DmRegister : std::uint8_t {
  kMasterId = 7,      ///< uint32
  kEscId = 8,         ///< uint32
  kTimeout = 9,       ///< uint32, units of 50 us (unverified unit, reference section 8)
  kControlMode = 10,  ///< uint32, 1 = MIT
  kPositionMax = 21,  ///< float32, rad
  kVelocityMax = 22,  ///< float32, rad/s
  kTorqueMax = 23,    ///< float32, N*m
};

/// True when the register holds a uint32 (RID 7-10, 13-16, 35-36), else float32.
[[nodiscard]] bool DmRegisterIsInteger(std::uint8_t rid) noexcept;

/// Decoded register read/write reply (same MST_ID as state frames).
struct DmRegisterReply {
  std::uint16_t can_id = 0;  ///< data[0..1] LE
  bool is_write = false;     ///< 0x55 (write echo) vs 0x33 (read)
  std::uint8_t rid = 0;
  std::uint32_t value_raw = 0;  ///< data[4..7] LE
  double value = 0.0;           ///< as uint32 or float32 depending on the register
};

/// FF FF FF FF FF FF FF code on `can_id`.
[[nodiscard]] EncodeStatus EncodeDmSpecial(std::uint32_t can_id, DmSpecial code,
                                           CanFrame* frame) noexcept;
/// MIT command; clamps every field; NaN/inf fields become 0 (kp = kd = 0, zero torque).
/// Never produces a special frame: the one MIT bit pattern that would read FF x 7 + FB..FE
/// (p, v, kp, kd at their maxima, t within 4 LSB of +T_MAX) gets its position one LSB lower
/// and returns kClamped.
[[nodiscard]] EncodeStatus EncodeDmMit(std::uint32_t can_id, const DmLimits& limits,
                                       const DmMitCommand& command, CanFrame* frame) noexcept;
/// Register read on 0x7FF: id_lo id_hi 33 RID 00 00 00 00.
[[nodiscard]] EncodeStatus EncodeDmRegisterRead(std::uint32_t can_id, std::uint8_t rid,
                                                CanFrame* frame) noexcept;
/// Register write on 0x7FF: id_lo id_hi 55 RID v0..v3 (LE uint32 or float32 by RID).
[[nodiscard]] EncodeStatus EncodeDmRegisterWrite(std::uint32_t can_id, std::uint8_t rid,
                                                 double value, CanFrame* frame) noexcept;
/// Status refresh on 0x7FF: id_lo id_hi CC 00 ...; the motor answers with a state frame.
[[nodiscard]] EncodeStatus EncodeDmRefresh(std::uint32_t can_id, CanFrame* frame) noexcept;
/// Save parameters to flash on 0x7FF: id_lo id_hi AA 01 ... (motor must be disabled).
[[nodiscard]] EncodeStatus EncodeDmSaveParameters(std::uint32_t can_id, CanFrame* frame) noexcept;

/// TIMEOUT register value for a motor-side watchdog of `timeout_s` (50 us units).
[[nodiscard]] std::uint32_t DmTimeoutRaw(double timeout_s) noexcept;

/// True if the frame has the register-reply shape for motor `can_id`: DLC 8, data[0..1] ==
/// can_id LE, data[2] in {0x33, 0x55}. A state frame can look alike only for a disabled
/// motor near -P_MAX, so callers that know a reply is pending should prefer that knowledge.
[[nodiscard]] bool LooksLikeDmRegisterReply(const CanFrame& frame, std::uint32_t can_id) noexcept;

/// True (and *code set) for exactly the special frames FF x 7 + FB/FC/FD/FE (clear/enable/
/// disable/zero). FF x 8 and FF x 7 + FF are MIT commands, not special frames.
[[nodiscard]] bool IsDmSpecial(const CanFrame& frame, DmSpecial* code) noexcept;
/// Decodes an MIT command frame (what the motor does on receiving it; emulators and tools).
DecodeStatus DecodeDmMit(const CanFrame& frame, const DmLimits& limits,
                         DmMitCommand* command) noexcept;
/// Builds the state frame a motor sends (emulators): values clamped into the limits.
[[nodiscard]] EncodeStatus EncodeDmFeedback(std::uint32_t master_id, std::uint32_t can_id,
                                            DmStatus status, const DmLimits& limits,
                                            double position_rad, double velocity_radps,
                                            double torque_nm, double mos_temperature_c,
                                            double rotor_temperature_c, CanFrame* frame) noexcept;

/// Decodes a state frame (no ID check: routing by MST_ID is the caller's).
DecodeStatus DecodeDmFeedback(const CanFrame& frame, const DmLimits& limits,
                              DmFeedback* feedback) noexcept;
DecodeStatus DecodeDmRegisterReply(const CanFrame& frame, DmRegisterReply* reply) noexcept;

/// Multi-turn unwrapping of DM MIT feedback positions, the one used by MotorBus and by
/// `wheelleg can decode` (FrameDecoder): the firmware wraps the output position into
/// [-PMAX, PMAX] (span 2 PMAX), so a jump by more than PMAX between two samples of one motor is
/// one wrap. Positions are in the motor's own frame (before DmToJoint). Real-time safe.
class DmPositionUnwrapper {
 public:
  /// The unwrapped position [rad] for a decoded feedback position (the first sample: itself).
  double Update(double position_rad, double position_max_rad) noexcept {
    if (seen_) {
      const double jump = position_rad - last_rad_;
      if (jump > position_max_rad) {
        wrap_offset_rad_ -= 2.0 * position_max_rad;
      } else if (jump < -position_max_rad) {
        wrap_offset_rad_ += 2.0 * position_max_rad;
      }
    }
    seen_ = true;
    last_rad_ = position_rad;
    return position_rad + wrap_offset_rad_;
  }

 private:
  bool seen_ = false;
  double last_rad_ = 0.0;         // last raw feedback position (motor frame)
  double wrap_offset_rad_ = 0.0;  // whole wraps of 2 PMAX counted so far
};

/// Float <-> unsigned mapping of the MIT protocol (exposed for tests).
[[nodiscard]] std::uint32_t DmFloatToUint(double x, double x_min, double x_max, int bits) noexcept;
[[nodiscard]] double DmUintToFloat(std::uint32_t u, double x_min, double x_max, int bits) noexcept;

}  // namespace wheelleg::drivers
