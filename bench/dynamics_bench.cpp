// Model evaluation cost: f, its Jacobians and its second derivatives (per call).
#include <benchmark/benchmark.h>

#include "bench_robot.hpp"
#include "wheelleg/dynamics/cart_pole_model.hpp"
#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace {

using namespace wheelleg;

const dynamics::WheelLegModel& Model() {
  static const dynamics::WheelLegModel model(wheelleg::bench::DmBalance().dynamics);
  return model;
}

dynamics::WheelLegState State() {
  dynamics::WheelLegState x;
  x << 0.1, -0.3, 0.2, 0.5, -0.05, 0.4;
  return x;
}

void BM_WheelLegDynamics(benchmark::State& st) {
  const auto& m = Model();
  dynamics::WheelLegState x = State(), f;
  const dynamics::WheelLegInput u(0.3, -0.5);
  for ([[maybe_unused]] auto _ : st) {
    m.Dynamics(x, u, 0.12, &f);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_WheelLegDynamics);

void BM_WheelLegJacobians(benchmark::State& st) {
  const auto& m = Model();
  dynamics::WheelLegState x = State(), f;
  const dynamics::WheelLegInput u(0.3, -0.5);
  dynamics::WheelLegStateMatrix fx;
  dynamics::WheelLegInputMatrix fu;
  for ([[maybe_unused]] auto _ : st) {
    m.Jacobians(x, u, 0.12, &f, &fx, &fu);
    benchmark::DoNotOptimize(fx);
  }
}
BENCHMARK(BM_WheelLegJacobians);

void BM_WheelLegHessians(benchmark::State& st) {
  const auto& m = Model();
  const dynamics::WheelLegState x = State();
  const dynamics::WheelLegInput u(0.3, -0.5);
  std::array<dynamics::WheelLegZMatrix, 6> h;
  for ([[maybe_unused]] auto _ : st) {
    m.Hessians(x, u, 0.12, &h);
    benchmark::DoNotOptimize(h);
  }
}
BENCHMARK(BM_WheelLegHessians);

void BM_WheelLegWeightedHessian(benchmark::State& st) {
  const auto& m = Model();
  const dynamics::WheelLegState x = State(), w = dynamics::WheelLegState::Ones();
  const dynamics::WheelLegInput u(0.3, -0.5);
  dynamics::WheelLegZMatrix h;
  for ([[maybe_unused]] auto _ : st) {
    m.WeightedHessian(x, u, 0.12, w, &h);
    benchmark::DoNotOptimize(h);
  }
}
BENCHMARK(BM_WheelLegWeightedHessian);

}  // namespace
