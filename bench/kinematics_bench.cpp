// Per-call cost of the five-bar real-time path (kinematics/): FK + J + VMC, IK, and the
// measured-torque inverse. The zero-allocation proof is the test
// FiveBarRealTime.EveryPerCallEntryPointAllocatesNothing (tests/kinematics/test_five_bar.cpp).
#include <benchmark/benchmark.h>

#include <numbers>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/five_bar_config.hpp"

namespace {

using wheelleg::kinematics::FiveBar;
using wheelleg::kinematics::FiveBarConfig;
using wheelleg::kinematics::FiveBarPose;
using wheelleg::kinematics::JointVector;

FiveBar Leg() {
  // The DM-balanceV1 preset's geometry, written out so the benchmark runs from any directory.
  const auto yaml = wheelleg::common::ConfigSection::FromString(
      "l1_m: 0.075\nl2_m: 0.14\nl3_m: 0.14\nl4_m: 0.075\nl5_m: 0.08\n"
      "assembly_mode: knees_out\nphi1_limits_rad: [1.40, 3.70]\n"
      "phi4_limits_rad: [-0.558407346, 1.741592654]\njoint_torque_max_nm: 3.0\n",
      "bench");
  return FiveBar(FiveBarConfig::FromConfig(yaml).params);
}

void BM_ForwardJacobianVmc(benchmark::State& state) {
  const FiveBar leg = Leg();
  JointVector q(2.3, 0.84);
  FiveBarPose pose;
  Eigen::Vector2d t;
  for ([[maybe_unused]] auto _ : state) {
    benchmark::DoNotOptimize(q);
    const auto fk = leg.Forward(q, &pose);
    const auto vmc = leg.VirtualToJoint(pose, 10.0, 0.2, &t);
    benchmark::DoNotOptimize(fk);
    benchmark::DoNotOptimize(vmc);
    benchmark::DoNotOptimize(t);
    q[0] += 1e-9;  // a fresh configuration each call
  }
}
BENCHMARK(BM_ForwardJacobianVmc);

void BM_Inverse(benchmark::State& state) {
  const FiveBar leg = Leg();
  double length = 0.15;
  JointVector q;
  for ([[maybe_unused]] auto _ : state) {
    benchmark::DoNotOptimize(length);
    const auto st = leg.Inverse(length, std::numbers::pi / 2.0, &q);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(q);
    length += 1e-12;
  }
}
BENCHMARK(BM_Inverse);

void BM_JointToVirtual(benchmark::State& state) {
  const FiveBar leg = Leg();
  FiveBarPose pose;
  if (leg.Forward(JointVector(2.3, 0.84), &pose) != wheelleg::kinematics::FiveBarStatus::kOk) {
    state.SkipWithError("FK failed");
    return;
  }
  Eigen::Vector2d t(0.3, -0.4);
  double f = 0.0, tp = 0.0;
  for ([[maybe_unused]] auto _ : state) {
    benchmark::DoNotOptimize(t);
    const auto st = leg.JointToVirtual(pose, t, &f, &tp);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(f);
    benchmark::DoNotOptimize(tp);
  }
}
BENCHMARK(BM_JointToVirtual);

}  // namespace
