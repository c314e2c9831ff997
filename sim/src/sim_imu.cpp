#include "wheelleg/sim/sim_imu.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace wheelleg::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void CheckStd(double v, const char* name) {
  if (!std::isfinite(v) || v < 0.0) {
    throw std::invalid_argument(std::string("SimImuOptions.") + name + " = " + std::to_string(v) +
                                ": must be finite and >= 0");
  }
}

void CheckBias(const std::array<double, 3>& b, const char* name) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(b[i])) {
      throw std::invalid_argument(std::string("SimImuOptions.") + name + "[" + std::to_string(i) +
                                  "] is not finite");
    }
  }
}

const SimImuOptions& Validated(const SimImuOptions& o) {
  CheckStd(o.gyro_noise_std_radps, "gyro_noise_std_radps");
  CheckStd(o.accel_noise_std_mps2, "accel_noise_std_mps2");
  CheckStd(o.attitude_noise_std_rad, "attitude_noise_std_rad");
  CheckBias(o.gyro_bias_radps, "gyro_bias_radps");
  CheckBias(o.accel_bias_mps2, "accel_bias_mps2");
  CheckBias(o.attitude_bias_rad, "attitude_bias_rad");
  if (o.max_delay_steps < 0 || o.max_delay_steps > 100000) {
    throw std::invalid_argument("SimImuOptions.max_delay_steps = " +
                                std::to_string(o.max_delay_steps) + ": must be in [0, 100000]");
  }
  if (o.delay_steps < 0 || o.delay_steps > o.max_delay_steps) {
    throw std::invalid_argument(
        "SimImuOptions.delay_steps = " + std::to_string(o.delay_steps) +
        ": must be in [0, max_delay_steps = " + std::to_string(o.max_delay_steps) + "]");
  }
  if (o.sample_period_steps < 1) {
    throw std::invalid_argument("SimImuOptions.sample_period_steps = " +
                                std::to_string(o.sample_period_steps) + ": must be >= 1");
  }
  if (!std::isfinite(o.stale_after_s) || o.stale_after_s <= 0.0) {
    throw std::invalid_argument("SimImuOptions.stale_after_s = " + std::to_string(o.stale_after_s) +
                                ": must be finite and > 0");
  }
  return o;
}

}  // namespace

SimImu::SimImu(const SimImuOptions& options)
    : options_(Validated(options)),
      ring_(static_cast<std::size_t>(options.max_delay_steps) + 1),
      rng_(options.seed) {}

std::array<double, 3> SimImu::RollPitchYaw(const Eigen::Quaterniond& q_WI) noexcept {
  const Eigen::Quaterniond q = q_WI.normalized();
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  const double roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  const double s = std::clamp(2.0 * (w * y - z * x), -1.0, 1.0);
  const double pitch = std::asin(s);
  const double yaw = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  return {roll, pitch, yaw};
}

bool SimImu::SetExtraDelaySteps(int steps) noexcept {
  if (steps < 0 || options_.delay_steps + steps > options_.max_delay_steps) return false;
  extra_delay_ = steps;
  return true;
}

void SimImu::Push(const SensorReadings& truth, std::int64_t now_ns) noexcept {
  if (pushes_ == 0) first_push_ns_ = now_ns;
  Truth& slot = ring_[pushes_ % ring_.size()];
  slot.attitude_rad = RollPitchYaw(truth.imu_orientation_WI);
  for (int i = 0; i < 3; ++i) {
    slot.rate_radps[i] = truth.imu_gyro_radps_I[i];
    slot.accel_mps2[i] = truth.imu_accel_mps2_I[i];
  }
  const std::uint64_t n = pushes_++;
  const auto delay = static_cast<std::uint64_t>(delay_steps());
  const bool due = n % static_cast<std::uint64_t>(options_.sample_period_steps) == 0;
  if (due && n >= delay && fault_ != SimImuFault::kFreeze) {
    Deliver(ring_[(n - delay) % ring_.size()], now_ns);
    return;
  }
  // No sample this step: stale once the last one (or the start) is too old.
  const std::int64_t last = stats_.samples == 0 ? first_push_ns_ : last_sample_ns_;
  if (sample_.status != drivers::ImuStatus::kStale &&
      static_cast<double>(now_ns - last) > options_.stale_after_s * 1e9) {
    ++stats_.stale_events;
    sample_.attitude_rad = {kNaN, kNaN, kNaN};
    sample_.angular_rate_radps = {kNaN, kNaN, kNaN};
    sample_.acceleration_mps2 = {kNaN, kNaN, kNaN};
    sample_.temperature_c = kNaN;
    sample_.status = drivers::ImuStatus::kStale;
    stale_reported_ = false;
  }
}

void SimImu::Deliver(const Truth& truth, std::int64_t now_ns) noexcept {
  const bool nan = fault_ == SimImuFault::kNaN;
  for (int i = 0; i < 3; ++i) {
    const double att = truth.attitude_rad[i] + options_.attitude_bias_rad[i] +
                       options_.attitude_noise_std_rad * normal_(rng_);
    const double rate = truth.rate_radps[i] + options_.gyro_bias_radps[i] +
                        options_.gyro_noise_std_radps * normal_(rng_);
    const double acc = truth.accel_mps2[i] + options_.accel_bias_mps2[i] +
                       options_.accel_noise_std_mps2 * normal_(rng_);
    sample_.attitude_rad[i] = nan ? kNaN : att;
    sample_.angular_rate_radps[i] = nan ? kNaN : rate;
    sample_.acceleration_mps2[i] = nan ? kNaN : acc;
  }
  sample_.temperature_c = nan ? kNaN : options_.temperature_c;
  sample_.timestamp_ns = now_ns;
  sample_.status = drivers::ImuStatus::kOk;
  last_sample_ns_ = now_ns;
  ++stats_.samples;
  ++stats_.frames_ok;
  new_sample_ = true;
}

drivers::ImuPollStatus SimImu::Poll(std::int64_t /*deadline_ns*/) noexcept {
  if (new_sample_) {
    new_sample_ = false;
    return drivers::ImuPollStatus::kNewSample;
  }
  if (sample_.status == drivers::ImuStatus::kStale && !stale_reported_) {
    stale_reported_ = true;
    return drivers::ImuPollStatus::kStale;
  }
  return drivers::ImuPollStatus::kNoNewSample;
}

}  // namespace wheelleg::sim
