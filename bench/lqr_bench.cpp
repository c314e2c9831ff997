// LQR design cost: one CARE / DARE solve of the wheel-leg model and a whole gain schedule.
#include <benchmark/benchmark.h>

#include "bench_robot.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"

namespace {

using namespace wheelleg;

const robot::RobotConfig& Config() { return wheelleg::bench::DmBalance(); }

void BM_CareWheelLeg(benchmark::State& st) {
  const dynamics::WheelLegModel model(Config().dynamics);
  for ([[maybe_unused]] auto _ : st)
    benchmark::DoNotOptimize(lqr::DesignWheelLegLqr(model, 0.12, Config().lqr));
}
BENCHMARK(BM_CareWheelLeg)->Unit(benchmark::kMicrosecond);

void BM_DareWheelLeg1ms(benchmark::State& st) {
  const dynamics::WheelLegModel model(Config().dynamics);
  for ([[maybe_unused]] auto _ : st)
    benchmark::DoNotOptimize(lqr::DesignWheelLegLqr(model, 0.12, Config().lqr, 0.001));
}
BENCHMARK(BM_DareWheelLeg1ms)->Unit(benchmark::kMicrosecond);

void BM_GainScheduleCubic(benchmark::State& st) {
  const dynamics::WheelLegModel model(Config().dynamics);
  for ([[maybe_unused]] auto _ : st) {
    benchmark::DoNotOptimize(lqr::ComputeGainSchedule(model, Config().lqr, {0.005, 3, 0.0}));
  }
}
BENCHMARK(BM_GainScheduleCubic)->Unit(benchmark::kMillisecond);

void BM_GainScheduleEvaluate(benchmark::State& st) {
  const dynamics::WheelLegModel model(Config().dynamics);
  const lqr::GainSchedule s =
      lqr::ComputeGainSchedule(model, Config().lqr, {0.005, 3, 0.0}).schedule;
  double l0 = 0.1;
  for ([[maybe_unused]] auto _ : st) {
    benchmark::DoNotOptimize(s.Evaluate(l0));
    l0 = l0 > 0.17 ? 0.07 : l0 + 1e-4;
  }
}
BENCHMARK(BM_GainScheduleEvaluate);

}  // namespace
