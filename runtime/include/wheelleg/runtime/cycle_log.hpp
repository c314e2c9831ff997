#pragma once
/// @file cycle_log.hpp
/// The binary cycle log (docs/runtime.md section 6): the loop hands one CycleRecord per cycle to
/// a LogWriter through an SPSC queue (never blocks; a full queue drops and counts the record);
/// a background thread writes them to a file. The format is self-describing:
///
///   header  "WLEGLOG1" (8 bytes), u32 version (1), u32 field_count, u32 record_size,
///           u32 header_size (bytes from the file start to the first record), then per field:
///           u8 type ('f' IEEE-754 double, 'u' uint64), u8 name length, name, u8 unit length,
///           unit. All integers little-endian.
///   records record_size bytes each: u32 sync 0x43455257 ("WREC"), u32 CRC-32 (IEEE) of the
///           field bytes, then field_count 8-byte values in header order.
///
/// The reader (ParseLog) works on a byte span, never reads out of bounds, and reports a
/// truncated or corrupt file as an error naming the byte offset.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "wheelleg/runtime/spsc_queue.hpp"

namespace wheelleg::runtime {

// X(name, unit, type): the fields of one control cycle, in file order. Types: f (double),
// u (uint64). Names carry their unit; "1" marks a dimensionless or enum value.
#define WHEELLEG_CYCLE_FIELDS(X)     \
  X(cycle, "1", u)                   \
  X(time_s, "s", f)                  \
  X(cycle_dt_s, "s", f)              \
  X(mode, "1", u)                    \
  X(mode_reason, "1", u)             \
  X(imu_roll_rad, "rad", f)          \
  X(imu_pitch_rad, "rad", f)         \
  X(imu_yaw_rad, "rad", f)           \
  X(imu_gyro_x_radps, "rad/s", f)    \
  X(imu_gyro_y_radps, "rad/s", f)    \
  X(imu_gyro_z_radps, "rad/s", f)    \
  X(imu_accel_x_mps2, "m/s^2", f)    \
  X(imu_accel_y_mps2, "m/s^2", f)    \
  X(imu_accel_z_mps2, "m/s^2", f)    \
  X(left_phi1_rad, "rad", f)         \
  X(left_phi4_rad, "rad", f)         \
  X(left_dphi1_radps, "rad/s", f)    \
  X(left_dphi4_radps, "rad/s", f)    \
  X(left_t1_nm, "N*m", f)            \
  X(left_t2_nm, "N*m", f)            \
  X(left_wheel_radps, "rad/s", f)    \
  X(left_wheel_nm, "N*m", f)         \
  X(right_phi1_rad, "rad", f)        \
  X(right_phi4_rad, "rad", f)        \
  X(right_dphi1_radps, "rad/s", f)   \
  X(right_dphi4_radps, "rad/s", f)   \
  X(right_t1_nm, "N*m", f)           \
  X(right_t2_nm, "N*m", f)           \
  X(right_wheel_radps, "rad/s", f)   \
  X(right_wheel_nm, "N*m", f)        \
  X(est_theta_rad, "rad", f)         \
  X(est_dtheta_radps, "rad/s", f)    \
  X(est_x_m, "m", f)                 \
  X(est_dx_mps, "m/s", f)            \
  X(est_phi_rad, "rad", f)           \
  X(est_dphi_radps, "rad/s", f)      \
  X(est_left_l0_m, "m", f)           \
  X(est_right_l0_m, "m", f)          \
  X(est_left_normal_n, "N", f)       \
  X(est_right_normal_n, "N", f)      \
  X(est_left_on_ground, "1", u)      \
  X(est_right_on_ground, "1", u)     \
  X(est_accel_bias_mps2, "m/s^2", f) \
  X(est_filter_status, "1", u)       \
  X(cmd_forward_speed_mps, "m/s", f) \
  X(cmd_yaw_rate_radps, "rad/s", f)  \
  X(cmd_leg_length_m, "m", f)        \
  X(cmd_deadman, "1", u)             \
  X(cmd_estop, "1", u)               \
  X(out_left_wheel_nm, "N*m", f)     \
  X(out_right_wheel_nm, "N*m", f)    \
  X(out_left_t1_nm, "N*m", f)        \
  X(out_left_t2_nm, "N*m", f)        \
  X(out_right_t1_nm, "N*m", f)       \
  X(out_right_t2_nm, "N*m", f)       \
  X(mpc_status, "1", u)              \
  X(mpc_solve_time_s, "s", f)        \
  X(mpc_solution_age_s, "s", f)      \
  X(mpc_fallbacks, "1", u)           \
  X(mode_policy, "1", u)             \
  X(mode_fault, "1", u)              \
  X(ctrl_source, "1", u)             \
  X(ctrl_blend, "1", f)              \
  X(ctrl_t_nm, "N*m", f)             \
  X(ctrl_tp_nm, "N*m", f)            \
  X(ref_position_m, "m", f)          \
  X(ref_speed_mps, "m/s", f)         \
  X(ref_leg_length_m, "m", f)        \
  X(pred_theta_rad, "rad", f)        \
  X(pred_dx_mps, "m/s", f)           \
  X(pred_phi_rad, "rad", f)          \
  X(recover_pose, "1", u)            \
  X(recover_phase, "1", u)           \
  X(jump_phase, "1", u)

#define WHEELLEG_FIELD_TYPE_f double
#define WHEELLEG_FIELD_TYPE_u std::uint64_t
#define WHEELLEG_DECLARE_FIELD(name, unit, type) WHEELLEG_FIELD_TYPE_##type name{};

/// One control cycle, as logged. Trivially copyable; every field 8 bytes.
struct CycleRecord {
  WHEELLEG_CYCLE_FIELDS(WHEELLEG_DECLARE_FIELD)
};
#undef WHEELLEG_DECLARE_FIELD

/// Type of one logged field.
enum class LogFieldType : std::uint8_t { kFloat64 = 'f', kUint64 = 'u' };

struct LogField {
  std::string name;
  std::string unit;
  LogFieldType type = LogFieldType::kFloat64;
};

/// The fields of CycleRecord, in order.
const std::vector<LogField>& CycleRecordFields();

inline constexpr char kLogMagic[8] = {'W', 'L', 'E', 'G', 'L', 'O', 'G', '1'};
inline constexpr std::uint32_t kLogVersion = 1;
inline constexpr std::uint32_t kRecordSync = 0x43455257u;  // "WREC" little-endian

/// CRC-32 (IEEE 802.3, reflected, init/xor 0xFFFFFFFF; "123456789" -> 0xCBF43926).
std::uint32_t Crc32(std::span<const std::uint8_t> bytes) noexcept;

/// The file header for `fields`.
std::vector<std::uint8_t> EncodeLogHeader(const std::vector<LogField>& fields);
/// One record: sync, CRC and the 8-byte values (`values` has fields.size() * 8 bytes).
void EncodeLogRecord(std::span<const std::uint8_t> values, std::vector<std::uint8_t>* out);

/// A parsed log. Values are kept as raw 8-byte words; Value() converts by the field type.
struct ParsedLog {
  std::vector<LogField> fields;
  std::uint32_t record_size = 0;
  std::size_t record_count = 0;
  std::vector<std::uint64_t> words;  ///< record_count * fields.size(), row-major
  /// Field value of record i as a double (uint64 converted).
  [[nodiscard]] double Value(std::size_t record, std::size_t field) const;
  /// Index of a field by name, or -1.
  [[nodiscard]] int FieldIndex(std::string_view name) const;
};

struct LogParseResult {
  bool ok = false;
  std::string error;  ///< e.g. "record 3 at offset 1208: checksum mismatch"
  std::size_t error_offset = 0;
  ParsedLog log;
};

/// Parses a whole log from memory (fuzz-friendly: any byte string gives ok or an error).
LogParseResult ParseLog(std::span<const std::uint8_t> bytes);
/// Reads a file and parses it; a file that cannot be read is an error naming the path.
LogParseResult ReadLogFile(const std::string& path);

/// The background log writer of CycleRecords.
class LogWriter {
 public:
  static constexpr std::size_t kQueueSize = 4096;  ///< ~4 s at 1 kHz of buffering

  /// Creates `path` and writes the header (configuration time; throws common::ConfigError
  /// naming the path and the OS error). Starts the writer thread.
  explicit LogWriter(const std::string& path);
  /// Stops the thread after writing every queued record, and closes the file.
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  /// Real-time side: queues one record; false (and counted in dropped()) when the queue is
  /// full. Never blocks, never allocates.
  bool Push(const CycleRecord& record) noexcept;
  /// Writes everything queued and stops the thread (idempotent).
  void Close();

  [[nodiscard]] std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t written() const { return written_.load(std::memory_order_relaxed); }
  /// Records waiting for the writer thread (approximate).
  [[nodiscard]] std::size_t queued() const { return queue_->SizeApprox(); }
  /// True once a write to the file failed (the writer keeps draining and counting).
  [[nodiscard]] bool write_failed() const { return write_failed_.load(std::memory_order_relaxed); }

 private:
  void Run();
  void Drain(std::vector<std::uint8_t>* buffer);

  std::FILE* file_ = nullptr;
  std::unique_ptr<SpscQueue<CycleRecord, kQueueSize>> queue_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> written_{0};
  std::atomic<bool> write_failed_{false};
  std::thread thread_;
};

}  // namespace wheelleg::runtime
