// SimImu: the drivers::Imu of the SIL bridge: frame and attitude convention, noise statistics,
// bias, delay, sample period, NaN / freeze / extra-delay faults, option validation.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "wheelleg/sim/sim_imu.hpp"

namespace wheelleg::sim {
namespace {

constexpr std::int64_t kStepNs = 1'000'000;

SensorReadings Reading(double roll, double pitch, double yaw, const Eigen::Vector3d& gyro,
                       const Eigen::Vector3d& accel) {
  SensorReadings s;
  s.imu_orientation_WI = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                         Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  s.imu_gyro_radps_I = gyro;
  s.imu_accel_mps2_I = accel;
  return s;
}

// The WIT convention (drivers/imu.hpp): roll about x, pitch about y, yaw about z, Z-Y-X; in
// REP-103 (y left) a nose-up body is a NEGATIVE pitch. Hand: a rotation of -0.2 rad about +y
// turns the x axis (nose) up by 0.2 rad.
TEST(SimImu, AttitudeIsZyxEulerWithNoseUpNegativePitch) {
  const Eigen::Quaterniond nose_up(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()));
  EXPECT_GT((nose_up * Eigen::Vector3d::UnitX()).z(), 0.19);  // the nose is up
  const auto rpy = SimImu::RollPitchYaw(nose_up);
  EXPECT_NEAR(rpy[0], 0.0, 1e-12);
  EXPECT_NEAR(rpy[1], -0.2, 1e-12);
  EXPECT_NEAR(rpy[2], 0.0, 1e-12);
  // A compound rotation built yaw * pitch * roll comes back as its three angles.
  const SensorReadings s =
      Reading(0.3, -0.4, 2.5, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const auto back = SimImu::RollPitchYaw(s.imu_orientation_WI);
  EXPECT_NEAR(back[0], 0.3, 1e-12);
  EXPECT_NEAR(back[1], -0.4, 1e-12);
  EXPECT_NEAR(back[2], 2.5, 1e-12);
}

// White noise and bias: over N samples the mean error is the bias within 5 standard errors and
// the standard deviation the configured one within 3 % (its own standard error is 1/sqrt(2N) =
// 0.35 % at N = 40000, so the bound is ~8 of them).
TEST(SimImu, NoiseHasTheConfiguredBiasAndStandardDeviation) {
  SimImuOptions o;
  o.gyro_noise_std_radps = 0.02;
  o.accel_noise_std_mps2 = 0.3;
  o.attitude_noise_std_rad = 0.004;
  o.gyro_bias_radps = {0.01, -0.02, 0.005};
  o.accel_bias_mps2 = {0.1, 0.0, -0.2};
  o.attitude_bias_rad = {0.0, 0.003, -0.01};
  o.seed = 7;
  SimImu imu(o);
  const Eigen::Vector3d gyro(0.1, -0.3, 0.2), accel(0.5, -0.2, 9.81);
  const double roll = 0.05, pitch = -0.1, yaw = 0.7;
  const SensorReadings truth = Reading(roll, pitch, yaw, gyro, accel);
  const std::array<double, 3> att{roll, pitch, yaw};
  constexpr int kN = 40000;
  std::array<double, 9> sum{}, sum2{};
  for (int n = 0; n < kN; ++n) {
    imu.Push(truth, n * kStepNs);
    ASSERT_EQ(imu.Poll(0), drivers::ImuPollStatus::kNewSample);
    const drivers::ImuSample& s = imu.sample();
    for (int i = 0; i < 3; ++i) {
      const double e[3] = {s.angular_rate_radps[i] - gyro[i], s.acceleration_mps2[i] - accel[i],
                           s.attitude_rad[i] - att[i]};
      for (int j = 0; j < 3; ++j) {
        sum[3 * j + i] += e[j];
        sum2[3 * j + i] += e[j] * e[j];
      }
    }
  }
  const double stds[3] = {o.gyro_noise_std_radps, o.accel_noise_std_mps2, o.attitude_noise_std_rad};
  const std::array<double, 3>* biases[3] = {&o.gyro_bias_radps, &o.accel_bias_mps2,
                                            &o.attitude_bias_rad};
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      const double mean = sum[3 * j + i] / kN;
      const double var = sum2[3 * j + i] / kN - mean * mean;
      SCOPED_TRACE("sensor " + std::to_string(j) + " axis " + std::to_string(i));
      EXPECT_NEAR(mean, (*biases[j])[i], 5.0 * stds[j] / std::sqrt(double{kN}));
      EXPECT_NEAR(std::sqrt(var), stds[j], 0.03 * stds[j]);
    }
  }
  // Deterministic: the same seed gives the same first sample.
  SimImu a(o), b(o);
  a.Push(truth, 0);
  b.Push(truth, 0);
  EXPECT_EQ(a.sample().angular_rate_radps[1], b.sample().angular_rate_radps[1]);
}

// Delay of exactly k pushes, nothing before the first delayed sample, host-side timestamps.
TEST(SimImu, DelayIsExactlyTheConfiguredNumberOfSteps) {
  for (int k : {0, 1, 3, 10}) {
    SCOPED_TRACE("delay " + std::to_string(k));
    SimImuOptions o;
    o.delay_steps = k;
    SimImu imu(o);
    for (int n = 0; n < 50; ++n) {
      // The truth of push n carries n in its gyro x.
      imu.Push(Reading(0, 0, 0, Eigen::Vector3d(n, 0, 0), Eigen::Vector3d::Zero()), n * kStepNs);
      if (n < k) {
        EXPECT_EQ(imu.Poll(0), drivers::ImuPollStatus::kNoNewSample);
        EXPECT_EQ(imu.sample().status, drivers::ImuStatus::kNoData);
        continue;
      }
      ASSERT_EQ(imu.Poll(0), drivers::ImuPollStatus::kNewSample);
      EXPECT_EQ(imu.sample().angular_rate_radps[0], static_cast<double>(n - k));
      EXPECT_EQ(imu.sample().timestamp_ns, n * kStepNs);
      EXPECT_EQ(imu.Poll(0), drivers::ImuPollStatus::kNoNewSample);  // consumed
    }
  }
}

TEST(SimImu, SamplePeriodDeliversEveryPthPush) {
  SimImuOptions o;
  o.sample_period_steps = 5;  // 200 Hz at a 1 ms plant step
  o.delay_steps = 2;
  SimImu imu(o);
  int delivered = 0;
  for (int n = 0; n < 100; ++n) {
    imu.Push(Reading(0, 0, 0, Eigen::Vector3d(n, 0, 0), Eigen::Vector3d::Zero()), n * kStepNs);
    if (imu.Poll(0) == drivers::ImuPollStatus::kNewSample) {
      ++delivered;
      EXPECT_EQ(n % 5, 0) << n;
      EXPECT_EQ(imu.sample().angular_rate_radps[0], n - 2.0);
    }
  }
  EXPECT_EQ(delivered, 19);  // n = 5, 10, ..., 95: n = 0 is inside the 2-step delay
}

// Faults: NaN samples (status ok: a corrupt sample), freeze -> stale once after stale_after_s with
// NaN values, recovery, extra delay within the ring only.
TEST(SimImu, NaNFreezeAndExtraDelayFaults) {
  SimImuOptions o;
  o.stale_after_s = 0.01;
  o.max_delay_steps = 8;
  o.delay_steps = 2;
  SimImu imu(o);
  int n = 0;
  auto push = [&] {
    imu.Push(Reading(0, 0, 0, Eigen::Vector3d(n, 0, 0), Eigen::Vector3d(0, 0, 9.8)), n * kStepNs);
    ++n;
    return imu.Poll(0);
  };
  for (int i = 0; i < 5; ++i) (void)push();
  imu.SetFault(SimImuFault::kNaN);
  ASSERT_EQ(push(), drivers::ImuPollStatus::kNewSample);
  EXPECT_EQ(imu.sample().status, drivers::ImuStatus::kOk);
  EXPECT_TRUE(std::isnan(imu.sample().attitude_rad[1]));
  EXPECT_TRUE(std::isnan(imu.sample().angular_rate_radps[0]));
  EXPECT_TRUE(std::isnan(imu.sample().acceleration_mps2[2]));
  imu.SetFault(SimImuFault::kFreeze);
  const std::int64_t last = imu.sample().timestamp_ns;
  int stale_polls = 0;
  for (int i = 0; i < 30; ++i) {
    const drivers::ImuPollStatus p = push();
    EXPECT_NE(p, drivers::ImuPollStatus::kNewSample);
    if (p == drivers::ImuPollStatus::kStale) {
      ++stale_polls;
      // Hand: stale once more than 10 ms passed since the last sample.
      EXPECT_EQ((n - 1) * kStepNs - last, 11 * kStepNs);
    }
  }
  EXPECT_EQ(stale_polls, 1);
  EXPECT_EQ(imu.stats().stale_events, 1U);
  EXPECT_EQ(imu.sample().status, drivers::ImuStatus::kStale);
  EXPECT_TRUE(std::isnan(imu.sample().angular_rate_radps[0]));
  imu.SetFault(SimImuFault::kNone);
  ASSERT_EQ(push(), drivers::ImuPollStatus::kNewSample);
  EXPECT_EQ(imu.sample().status, drivers::ImuStatus::kOk);
  EXPECT_EQ(imu.sample().angular_rate_radps[0], n - 1 - 2.0);
  // Extra delay: total 2 + 4 = 6 steps; beyond the ring (8) it is refused.
  ASSERT_TRUE(imu.SetExtraDelaySteps(4));
  EXPECT_EQ(imu.delay_steps(), 6);
  ASSERT_EQ(push(), drivers::ImuPollStatus::kNewSample);
  EXPECT_EQ(imu.sample().angular_rate_radps[0], n - 1 - 6.0);
  EXPECT_FALSE(imu.SetExtraDelaySteps(7));
  EXPECT_FALSE(imu.SetExtraDelaySteps(-1));
  EXPECT_EQ(imu.delay_steps(), 6);
  // Push/Poll allocate nothing.
  wheelleg::testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) (void)push();
  EXPECT_EQ(scope.count(), 0U);
}

TEST(SimImu, BadOptionsAreRejectedNamingTheOption) {
  auto expect_error = [](SimImuOptions o, const std::string& needle) {
    try {
      SimImu imu(o);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  SimImuOptions o;
  o.gyro_noise_std_radps = -1.0;
  expect_error(o, "gyro_noise_std_radps");
  o = {};
  o.accel_bias_mps2[2] = std::nan("");
  expect_error(o, "accel_bias_mps2[2]");
  o = {};
  o.delay_steps = 40;  // > max_delay_steps 32
  expect_error(o, "delay_steps = 40");
  o = {};
  o.sample_period_steps = 0;
  expect_error(o, "sample_period_steps");
  o = {};
  o.stale_after_s = 0.0;
  expect_error(o, "stale_after_s");
}

}  // namespace
}  // namespace wheelleg::sim
