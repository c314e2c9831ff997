// Every shipped scenario closed around the onboard runtime (runtime::Runtime) on the MuJoCo plant
// over emulated CAN, with the LQR and with the MPC (served in simulated time), on both presets:
// each run must meet its scenario's success criteria (scenarios/*.yaml), keep the five-bar loop
// closed below 1 mm and raise no MuJoCo warning (issue 10, "Tests that must hold").
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "sim_test_util.hpp"
#include "wheelleg/sim/scenario_runtime.hpp"

namespace wheelleg::sim {
namespace {

using Param = std::tuple<std::string, std::string, std::string>;  // preset, law, scenario

class ScenarioSil : public ::testing::TestWithParam<Param> {};

TEST_P(ScenarioSil, MeetsItsSuccessCriteria) {
  const auto& [preset, law, name] = GetParam();
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/" + preset + ".yaml");
  const Scenario sc = LoadScenario(FindScenarioFile(name, {"scenarios"}), robot);
  ScenarioRunOptions o;
  const bool mpc = law == "mpc";
  if (mpc) o.mpc = SimulatedMpc(robot);
  const ScenarioResult r = RunScenario(
      robot, sc, RuntimeControllerFactory(mpc ? robot::BalanceLaw::kMpc : robot::BalanceLaw::kLqr),
      o);
  for (const auto& c : r.criteria) {
    EXPECT_TRUE(c.pass) << c.name << ": " << c.detail;
  }
  EXPECT_TRUE(r.success) << r.failure;
  EXPECT_LT(r.loop_closure_max_m, 0.001);
  EXPECT_EQ(r.sim_status, SimStatus::kOk) << r.sim_message;
  if (mpc) {
    EXPECT_GT(r.mpc_solves, 0U);
    EXPECT_GT(r.mpc_cycles, 0U);  // the MPC did balance
  } else {
    EXPECT_EQ(r.mpc_solves, 0U);
  }
  RecordProperty("max_abs_pitch_rad", std::to_string(r.max_abs_pitch_rad));
  RecordProperty("sim_realtime_factor", std::to_string(r.sim_realtime_factor));
  std::printf(
      "%s %s %s: success %d, max |pitch| %.4f rad, settle %.3f s, travel %.3f m, "
      "loop %.4f mm, fallbacks %llu, mpc cycles %llu, %.1fx real time\n",
      preset.c_str(), law.c_str(), name.c_str(), r.success ? 1 : 0, r.max_abs_pitch_rad,
      r.settle_time_s, r.travel_m, r.loop_closure_max_m * 1e3,
      static_cast<unsigned long long>(r.fallbacks), static_cast<unsigned long long>(r.mpc_cycles),
      r.sim_realtime_factor);
}

std::string Name(const ::testing::TestParamInfo<Param>& info) {
  return std::get<0>(info.param) + "_" + std::get<1>(info.param) + "_" + std::get<2>(info.param);
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, ScenarioSil,
                         ::testing::Combine(::testing::Values("dm_balance", "rm_infantry"),
                                            ::testing::Values("lqr", "mpc"),
                                            ::testing::ValuesIn(DefaultScenarioNames())),
                         Name);

// The recover scenarios (scenarios/recover_*.yaml, docs/runtime.md section 18), LQR: those that
// meet their criteria. rm_infantry front / back do not self-right (recover stops with "no
// progress", tests/sim/test_recover_sil.cpp asserts that outcome).
INSTANTIATE_TEST_SUITE_P(Recover, ScenarioSil,
                         ::testing::Values(Param{"dm_balance", "lqr", "recover_front"},
                                           Param{"dm_balance", "lqr", "recover_back"},
                                           Param{"dm_balance", "lqr", "recover_side"},
                                           Param{"rm_infantry", "lqr", "recover_side"}),
                         Name);

}  // namespace
}  // namespace wheelleg::sim
