// MuJoCo plant speed (issue 10): simulated seconds per wall-clock second (counter
// `realtime_factor`) of the plant alone and of the plant with the tests' lumped-LQR balance
// controller (tests/sim/balance_controller.hpp) in the loop, 1 ms steps; and one rendered frame.
// Target: the full SIL must reach 20x real time with the LQR.
#include <benchmark/benchmark.h>

#include "balance_controller.hpp"
#include "sim_test_util.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"
#include "wheelleg/sim/scenario_runtime.hpp"
#ifdef WHEELLEG_BENCH_RENDER
#include "wheelleg/sim/render.hpp"
#endif

namespace {

using namespace wheelleg;

const robot::RobotConfig& Robot(int preset) {
  static const robot::RobotConfig dm =
      robot::LoadRobotConfig(WHEELLEG_SOURCE_DIR "/config/dm_balance.yaml");
  static const robot::RobotConfig rm =
      robot::LoadRobotConfig(WHEELLEG_SOURCE_DIR "/config/rm_infantry.yaml");
  return preset == 0 ? dm : rm;
}

// Plant alone: the standing robot under constant torques (it tips over and lies on the floor);
// reset every 2 s of simulated time so that every batch sees the same mix of phases.
void BM_PlantStep(benchmark::State& st) {
  const robot::RobotConfig& robot = Robot(static_cast<int>(st.range(0)));
  sim::MujocoPlant plant = sim::MujocoPlant::Generated(robot);
  const double l0 = sim::testing::StandingLegLength(robot);
  (void)plant.Reset(sim::InitialPose{l0, 0.02, 0.0});
  sim::JointTorques hold{};
  for (auto& leg : hold) {
    leg.hip_rear_nm = -0.1 * plant.torque_limits()[0].hip_rear_nm;
    leg.hip_front_nm = 0.1 * plant.torque_limits()[0].hip_front_nm;
  }
  (void)plant.SetJointTorques(hold);
  std::int64_t steps = 0;
  for ([[maybe_unused]] auto _ : st) {
    if (plant.Step() != sim::SimStatus::kOk || plant.time_s() >= 2.0) {
      (void)plant.Reset(sim::InitialPose{l0, 0.02, 0.0});
      (void)plant.SetJointTorques(hold);
    }
    ++steps;
  }
  st.counters["realtime_factor"] = benchmark::Counter(
      static_cast<double>(steps) * plant.timestep_s(), benchmark::Counter::kIsRate);
  st.SetLabel(robot.name);
}
BENCHMARK(BM_PlantStep)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Plant + lumped LQR balance every 1 ms step (sensors -> kinematics -> LQR -> VMC -> torques),
// from a 0.05 rad tilt; reset every 5 s of simulated time.
void BM_PlantWithLqrBalance(benchmark::State& st) {
  const robot::RobotConfig& robot = Robot(static_cast<int>(st.range(0)));
  sim::MujocoPlant plant = sim::MujocoPlant::Generated(robot);
  const double l0 = sim::testing::StandingLegLength(robot);
  sim::testing::BalanceController c(plant, sim::testing::LqrGain(robot, l0), l0, true);
  (void)plant.Reset(sim::InitialPose{l0, 0.05, 0.0});
  std::int64_t steps = 0;
  bool ok = true;
  for ([[maybe_unused]] auto _ : st) {
    ok = plant.Step1() == sim::SimStatus::kOk && c.Update(&plant) &&
         plant.Step2() == sim::SimStatus::kOk;
    if (!ok || plant.time_s() >= 5.0) (void)plant.Reset(sim::InitialPose{l0, 0.05, 0.0});
    ++steps;
  }
  st.counters["realtime_factor"] = benchmark::Counter(
      static_cast<double>(steps) * plant.timestep_s(), benchmark::Counter::kIsRate);
  st.SetLabel(robot.name + (ok ? "" : " (a step failed)"));
}
BENCHMARK(BM_PlantWithLqrBalance)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

#ifdef WHEELLEG_BENCH_RENDER
// One 320 x 240 side-view frame (EGL surfaceless, Mesa llvmpipe), context set-up excluded.
void BM_RenderSideView(benchmark::State& st) {
  const robot::RobotConfig& robot = Robot(1);
  sim::MujocoPlant plant = sim::MujocoPlant::Generated(robot);
  std::string error;
  auto renderer = sim::OffscreenRenderer::Create(plant, 320, 240, &error);
  if (renderer == nullptr) {
    st.SkipWithError(error.c_str());
    return;
  }
  sim::Image image;
  for ([[maybe_unused]] auto _ : st) {
    const sim::RenderResult r = renderer->RenderSideView(plant, &image);
    if (!r.ok) {
      st.SkipWithError(r.message.c_str());
      break;
    }
    (void)plant.Step();
  }
}
BENCHMARK(BM_RenderSideView)->Unit(benchmark::kMillisecond)->Iterations(30);
#endif

// The full SIL of `wheelleg sim`: the balance scenario (scenarios/balance.yaml, 5 s) with the
// onboard runtime over emulated CAN + SimImu + the cycle log off, LQR (arg 1 = 0) or MPC served
// in simulated time (arg 1 = 1; one MpcWorker per run, warmed up outside the timing), preset
// arg 0. Counters: sim_realtime_factor = simulated s / wall s of the run loop (the runner's own
// measure, what `wheelleg sim --json` reports) and cpu_realtime_factor = simulated s per CPU s.
// Target: >= 20x with the LQR.
void BM_ScenarioBalance(benchmark::State& st) {
  const robot::RobotConfig& robot = Robot(static_cast<int>(st.range(0)));
  const bool mpc = st.range(1) == 1;
  const sim::Scenario sc = sim::LoadScenario(WHEELLEG_SOURCE_DIR "/scenarios/balance.yaml", robot);
  double simulated = 0.0, wall = 0.0;
  bool ok = true;
  for ([[maybe_unused]] auto _ : st) {
    st.PauseTiming();
    sim::ScenarioRunOptions o;
    if (mpc) o.mpc = sim::SimulatedMpc(robot);
    st.ResumeTiming();
    const sim::ScenarioResult r = sim::RunScenario(
        robot, sc,
        sim::RuntimeControllerFactory(mpc ? robot::BalanceLaw::kMpc : robot::BalanceLaw::kLqr), o);
    simulated += r.simulated_s;
    wall += r.wall_s;
    ok = ok && r.success;
  }
  if (!ok) st.SkipWithError("the balance scenario failed its criteria");
  st.counters["sim_realtime_factor"] = wall > 0.0 ? simulated / wall : 0.0;
  st.counters["cpu_realtime_factor"] =
      benchmark::Counter(simulated / static_cast<double>(st.iterations()),
                         benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_ScenarioBalance)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

}  // namespace
