#pragma once
/// @file sim_imu.hpp
/// A simulated IMU behind the hardware interface drivers::Imu, fed from the plant's `imu` site
/// (SensorReadings of mujoco_plant.hpp) once per plant step.
///
/// Output, as the WIT driver reports it (drivers/imu.hpp): frame x forward, y left, z up
/// (REP-103, the plant's `imu` site); attitude_rad = (roll, pitch, yaw), Z-Y-X Euler angles of the
/// sensor in the world (yaw about z, then pitch about the new y, then roll about x), right-handed,
/// so NOSE-UP IS A NEGATIVE PITCH (dynamics phi = -pitch); angular_rate_radps = body rate in the
/// sensor frame; acceleration_mps2 = specific force including gravity (+9.81 on z at rest);
/// temperature_c = the configured constant. timestamp_ns = the time the sample reaches the host
/// (after the delay), in the caller's clock (the bridge: bus time), as WitImu stamps on receipt.
///
/// Errors model: value = truth(n - delay) + bias + white noise (Gaussian, per axis, fixed-seed
/// std::mt19937_64, drawn when the sample is delivered). The accelerometer truth is the plant's
/// accelerometer, which is one plant step old between Step1 and Step2 (mujoco_plant.hpp).
///
/// Delay: whole plant steps through a ring buffer allocated at construction (capacity
/// max_delay_steps + 1); the sample delivered at push n is the truth pushed at n - delay. With a
/// sample period of p steps a sample is delivered at pushes n = 0, p, 2p, ... (once the delay is
/// filled). Faults (for the soak suite): SetFault(kNaN) delivers samples whose values are NaN
/// (status kOk: a corrupt sample a controller must reject); SetFault(kFreeze) delivers nothing,
/// so after stale_after_s without a sample Poll() returns kStale once and the sample becomes
/// NaN with status kStale (as WitImu); SetExtraDelaySteps() adds delay on top of delay_steps.
///
/// Real time: Push, Poll, sample, SetFault, SetExtraDelaySteps allocate nothing and never throw.
/// Not thread-safe (one thread pushes and polls, as the bridge does).

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "wheelleg/drivers/imu.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim {

struct SimImuOptions {
  double gyro_noise_std_radps = 0.0;    ///< white noise standard deviation, every axis
  double accel_noise_std_mps2 = 0.0;    ///< every axis
  double attitude_noise_std_rad = 0.0;  ///< on each of roll, pitch, yaw
  std::array<double, 3> gyro_bias_radps{};
  std::array<double, 3> accel_bias_mps2{};
  std::array<double, 3> attitude_bias_rad{};
  int delay_steps = 0;          ///< pushes between the truth and its delivery (>= 0)
  int max_delay_steps = 32;     ///< ring capacity - 1: bound of delay_steps + extra delay
  int sample_period_steps = 1;  ///< a sample every this many pushes (1 = plant rate) (>= 1)
  double stale_after_s = 0.05;  ///< kStale after this long without a sample (> 0)
  double temperature_c = 35.0;
  std::uint64_t seed = 1;  ///< noise generator seed (deterministic runs)
};

enum class SimImuFault {
  kNone,
  kNaN,     ///< samples keep coming, every value NaN, status kOk
  kFreeze,  ///< no more samples: the IMU goes stale after stale_after_s
};

class SimImu final : public drivers::Imu {
 public:
  /// Throws std::invalid_argument naming the option if a standard deviation or stale_after_s is
  /// negative/zero/non-finite, a bias is non-finite, delay_steps < 0, delay_steps >
  /// max_delay_steps, max_delay_steps > 100000 or sample_period_steps < 1.
  explicit SimImu(const SimImuOptions& options);

  /// One plant step: the truth at time `now_ns` (caller's clock). Delivers a sample if one is
  /// due. Allocation-free.
  void Push(const SensorReadings& truth, std::int64_t now_ns) noexcept;

  /// Returns kNewSample if a sample was delivered since the last Poll, else kStale once when the
  /// IMU has just gone stale, else kNoNewSample. Never waits (simulated time moves only with
  /// Push), `deadline_ns` is ignored.
  drivers::ImuPollStatus Poll(std::int64_t deadline_ns) noexcept override;
  [[nodiscard]] const drivers::ImuSample& sample() const noexcept override { return sample_; }
  [[nodiscard]] const drivers::ImuStats& stats() const noexcept override { return stats_; }

  void SetFault(SimImuFault fault) noexcept { fault_ = fault; }
  [[nodiscard]] SimImuFault fault() const noexcept { return fault_; }
  /// Extra delay on top of delay_steps; false (nothing changed) if the total would exceed
  /// max_delay_steps or `steps` < 0. An increase re-delivers older samples (time runs back).
  bool SetExtraDelaySteps(int steps) noexcept;
  [[nodiscard]] int delay_steps() const noexcept { return options_.delay_steps + extra_delay_; }
  [[nodiscard]] const SimImuOptions& options() const noexcept { return options_; }

  /// Z-Y-X Euler angles (roll, pitch, yaw) of a rotation, as the WIT sensor reports them.
  static std::array<double, 3> RollPitchYaw(const Eigen::Quaterniond& q_WI) noexcept;

 private:
  struct Truth {
    std::array<double, 3> attitude_rad{};
    std::array<double, 3> rate_radps{};
    std::array<double, 3> accel_mps2{};
  };
  void Deliver(const Truth& truth, std::int64_t now_ns) noexcept;

  SimImuOptions options_;
  std::vector<Truth> ring_;  // sized at construction
  std::uint64_t pushes_ = 0;
  int extra_delay_ = 0;
  SimImuFault fault_ = SimImuFault::kNone;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  drivers::ImuSample sample_;
  drivers::ImuStats stats_;
  bool new_sample_ = false;
  bool stale_reported_ = false;
  std::int64_t first_push_ns_ = 0;
  std::int64_t last_sample_ns_ = 0;
};

}  // namespace wheelleg::sim
