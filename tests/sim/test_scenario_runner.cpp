// The scenario runner's mechanics with a scripted stand-in controller (not the runtime): the
// cycle schedule, the operator script the controller polls, the MPC served in simulated time
// with its stated latency, the cycle log, the truth CSV, the pushes and the progress lines. The
// closed-loop scenarios with the onboard runtime are in test_scenario_sil.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "sim_test_util.hpp"
#include "wheelleg/sim/scenario_runner.hpp"

namespace wheelleg::sim {
namespace {

using testing::kPresets;

/// Records what it sees; zero torque on every motor (the robot slumps); requests an MPC solve in
/// every cycle with its cycle number and time.
class RecordingController final : public SilController {
 public:
  explicit RecordingController(const SilIo& io) : io_(io) {}
  const runtime::CycleRecord& Step(std::int64_t now_ns,
                                   std::int64_t deadline_ns) noexcept override {
    const double now_s = static_cast<double>(now_ns) * 1e-9;
    if (cycle_ == 0) {
      first_step_s = now_s;
      for (auto* b : io_.buses) {
        for (std::size_t i = 0; i < b->size(); ++i) {
          all_active_at_first_step = all_active_at_first_step &&
                                     b->state(i).lifecycle == drivers::Lifecycle::kActive &&
                                     b->state(i).freshness == drivers::Freshness::kFresh;
        }
      }
    }
    (void)io_.operator_source->Poll(now_s, &cmd_);
    max_command_age_s = std::max(max_command_age_s, runtime::OperatorAge(cmd_, now_s));
    if (cmd_.request != runtime::ModeRequest::kNone) request_times_s.push_back(now_s);
    speed_at_[now_ns] = cmd_.forward_speed_mps;
    runtime::MpcPlan plan;
    while (plans_.TakeLatest(&plan)) {
      plan_arrivals.push_back({now_ns, plan.request_stamp_ns, plan.request_cycle});
    }
    requests_.Publish(runtime::MakeMpcRequest(cycle_, now_ns, mpc::State::Zero(), {}, 0.1));
    for (auto* b : io_.buses) (void)b->Cycle(deadline_ns);
    record_.cycle = cycle_++;
    record_.time_s = now_s;
    record_.mode = static_cast<std::uint64_t>(runtime::Mode::kIdle);
    record_.cmd_forward_speed_mps = cmd_.forward_speed_mps;
    if (io_.log != nullptr) (void)io_.log->Push(record_);
    return record_;
  }
  runtime::Mailbox<runtime::MpcRequest>* mpc_requests() noexcept override { return &requests_; }
  runtime::Mailbox<runtime::MpcPlan>* mpc_plans() noexcept override { return &plans_; }

  struct Arrival {
    std::int64_t at_ns, stamp_ns;
    std::uint64_t cycle;
  };
  std::vector<Arrival> plan_arrivals;
  std::vector<double> request_times_s;
  double max_command_age_s = 0.0;
  double first_step_s = -1.0;
  bool all_active_at_first_step = true;
  std::map<std::int64_t, double> speed_at_;

 private:
  SilIo io_;
  runtime::OperatorCommand cmd_;
  runtime::CycleRecord record_{};
  std::uint64_t cycle_ = 0;
  runtime::Mailbox<runtime::MpcRequest> requests_;
  runtime::Mailbox<runtime::MpcPlan> plans_;
};

/// Forwards to a RecordingController that outlives the run (the runner owns what the factory
/// makes and destroys it at the end).
class Forward final : public SilController {
 public:
  explicit Forward(RecordingController* c) : c_(c) {}
  const runtime::CycleRecord& Step(std::int64_t now_ns,
                                   std::int64_t deadline_ns) noexcept override {
    return c_->Step(now_ns, deadline_ns);
  }
  runtime::Mailbox<runtime::MpcRequest>* mpc_requests() noexcept override {
    return c_->mpc_requests();
  }
  runtime::Mailbox<runtime::MpcPlan>* mpc_plans() noexcept override { return c_->mpc_plans(); }

 private:
  RecordingController* c_;
};

struct RecordedRun {
  ScenarioResult result;
  std::unique_ptr<RecordingController> controller;
  std::vector<std::int64_t> solve_times_ns;
};

RecordedRun RunRecording(const std::string& preset, const std::string& yaml, ScenarioRunOptions o,
                         bool bring_up = false) {
  o.bring_up = bring_up;  // false: the controller starts at t = 0 with inactive motors
  const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
  const Scenario sc = ParseScenario(yaml, "runner.yaml", robot);
  RecordedRun run;
  auto factory = [&](const robot::RobotConfig&, const SilIo& io) {
    run.controller = std::make_unique<RecordingController>(io);
    return std::unique_ptr<SilController>(std::make_unique<Forward>(run.controller.get()));
  };
  // The stand-in solver answers at once; the runner delays the plan by the stated latency.
  o.mpc.solve = [&](const runtime::MpcRequest& req, std::int64_t now_ns) {
    run.solve_times_ns.push_back(now_ns);
    runtime::MpcPlan p;
    p.request_cycle = req.cycle;
    p.request_stamp_ns = req.stamp_ns;
    p.usable = req.cycle % 2 == 0;  // every other plan a fallback
    return p;
  };
  run.result = RunScenario(robot, sc, factory, o);
  return run;
}

const char* kYaml =
    "duration_s: 2.5\n"
    "commands:\n"
    "  s: {at_s: 0.0, request: stand_up}\n"
    "  d: {at_s: 0.7, forward_speed_mps: 0.3}\n"
    "pushes:\n"
    "  p: {at_s: 1.0, impulse_ns: 0.5}\n"
    "success: {}\n";

TEST(ScenarioRunner, CyclesCommandsMpcScheduleLogAndTruthAsStated) {
  const std::string dir = ::testing::TempDir() + "scenario_runner";
  std::filesystem::create_directories(dir);
  ScenarioRunOptions o;
  o.log_path = dir + "/cycle.wlog";
  o.truth_csv_path = dir + "/truth.csv";
  o.mpc.period_s = 0.01;
  o.mpc.latency_s = 0.006;
  std::ostringstream progress;
  o.progress = &progress;
  o.progress_label = "[t]";
  const RecordedRun run = RunRecording(kPresets[0], kYaml, o);
  const ScenarioResult& r = run.result;
  const RecordingController& c = *run.controller;

  // 2.5 s at the 500 Hz CAN cycle (config/dm_balance.yaml can.loop_rate_hz) = 1250 cycles.
  EXPECT_EQ(r.cycles, 1250U);
  EXPECT_NEAR(r.simulated_s, 2.5, 1e-9);
  EXPECT_GT(r.sim_realtime_factor, 0.0);
  EXPECT_EQ(r.sim_status, SimStatus::kOk) << r.sim_message;

  // Operator script: the request edge once, at t = 0; the speed from 0.7 s; never older than the
  // heartbeat (0.05 s) + one cycle.
  ASSERT_EQ(c.request_times_s.size(), 1U);
  EXPECT_EQ(c.request_times_s[0], 0.0);
  EXPECT_EQ(c.speed_at_.at(698'000'000), 0.0);
  EXPECT_EQ(c.speed_at_.at(700'000'000), 0.3);
  EXPECT_LE(c.max_command_age_s, 0.05 + 0.002 + 1e-9);

  // MPC: a solve every 10 ms of simulated time, at 0, 10, 20 ms ...; each plan reaches the
  // controller in the first cycle at or after its request's stamp + 6 ms, i.e. 6 ms later
  // (cycles every 2 ms).
  ASSERT_EQ(run.solve_times_ns.size(), 250U);
  for (std::size_t i = 0; i < run.solve_times_ns.size(); ++i) {
    EXPECT_EQ(run.solve_times_ns[i], static_cast<std::int64_t>(i) * 10'000'000);
  }
  ASSERT_GE(c.plan_arrivals.size(), 249U);
  for (const auto& a : c.plan_arrivals) EXPECT_EQ(a.at_ns - a.stamp_ns, 6'000'000);
  EXPECT_EQ(r.mpc_solves, 250U);
  EXPECT_EQ(r.fallbacks, 125U);  // every odd request cycle: solves at cycles 0, 5, 10, ...

  // Log: every cycle written, parseable, in order.
  EXPECT_EQ(r.log_records, 1250U);
  EXPECT_EQ(r.log_dropped, 0U);
  const runtime::LogParseResult log = runtime::ReadLogFile(o.log_path);
  ASSERT_TRUE(log.ok) << log.error;
  ASSERT_EQ(log.log.record_count, 1250U);
  EXPECT_EQ(log.log.Value(1249, static_cast<std::size_t>(log.log.FieldIndex("cycle"))), 1249.0);

  // Truth CSV: a header and a line per cycle; the push is in the cycle of t = 1.0 s.
  std::ifstream truth(o.truth_csv_path);
  std::string line;
  int lines = 0;
  double push_t = -1.0, push_ns = 0.0;
  std::getline(truth, line);
  EXPECT_EQ(line.rfind("time_s,x_m,dx_mps", 0), 0U);
  while (std::getline(truth, line)) {
    ++lines;
    const double p = std::stod(line.substr(line.rfind(',') + 1));
    if (p != 0.0) {
      push_t = std::stod(line.substr(0, line.find(',')));
      push_ns = p;
    }
  }
  EXPECT_EQ(lines, 1250);
  EXPECT_DOUBLE_EQ(push_t, 1.0);
  EXPECT_DOUBLE_EQ(push_ns, 0.5);

  // Progress: a line per simulated second (t = 1, 2), labelled.
  const std::string p = progress.str();
  EXPECT_EQ(std::count(p.begin(), p.end(), '\n'), 2) << p;
  EXPECT_NE(p.find("[t] t =  1.0 / 2.5 s"), std::string::npos) << p;
}

TEST(ScenarioRunner, APushChangesTheRobotsMomentumByItsImpulse) {
  // Two runs with zero torque that differ only by a push at 0.1 s: identical before it; after it
  // the axle moves forward, by less than the whole robot's J / M (the push at the body's centre
  // of mass also pitches the body about the axle). The impulse's value is the plant's test
  // (ImpulseChangesTheMomentumByItsValue).
  const char* base =
      "duration_s: 0.3\nstart: {pose: standing}\ncommands: {s: {at_s: 0, request: stand_up}}\n";
  ScenarioRunOptions o;
  const std::string dir = ::testing::TempDir();
  o.truth_csv_path = dir + "/nopush.csv";
  (void)RunRecording(kPresets[0], std::string(base) + "success: {}\n", o);
  o.truth_csv_path = dir + "/push.csv";
  (void)RunRecording(
      kPresets[0],
      std::string(base) + "pushes: {p: {at_s: 0.1, impulse_ns: 0.2085}}\nsuccess: {}\n", o);
  auto dx_at = [](const std::string& path, double t) {
    std::ifstream f(path);
    std::string line;
    std::getline(f, line);
    while (std::getline(f, line)) {
      std::stringstream ss(line);
      std::string a, b, c;
      std::getline(ss, a, ',');
      std::getline(ss, b, ',');
      std::getline(ss, c, ',');
      if (std::abs(std::stod(a) - t) < 1e-9) return std::stod(c);
    }
    return std::nan("");
  };
  const double dv = dx_at(dir + "/push.csv", 0.11) - dx_at(dir + "/nopush.csv", 0.11);
  // Forward, and at most the whole robot's J / M = 0.2085 N*s / 2.085 kg = 0.1 m/s.
  EXPECT_GT(dv, 0.01);
  EXPECT_LT(dv, 0.1);
  EXPECT_NEAR(dx_at(dir + "/push.csv", 0.098), dx_at(dir + "/nopush.csv", 0.098), 1e-12);
}

TEST(ScenarioRunner, BringUpEnablesEveryMotorBeforeTheControllersFirstStep) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const RecordedRun run = RunRecording(preset, "duration_s: 0.2\n", {}, true);
    EXPECT_DOUBLE_EQ(run.controller->first_step_s, 0.05);  // 50 plant steps of 1 ms
    EXPECT_TRUE(run.controller->all_active_at_first_step);
    EXPECT_EQ(run.result.cycles, 75U);  // (0.2 - 0.05) s at 500 Hz
    EXPECT_TRUE(run.result.success) << run.result.failure;
  }
}

TEST(ScenarioRunner, BadStartOrModelIsAConfigErrorNamingIt) {
  const robot::RobotConfig robot = robot::LoadRobotConfig(kPresets[0]);
  const Scenario sc = ParseScenario("duration_s: 0.1\nsuccess: {}\n", "bad.yaml", robot);
  auto factory = [](const robot::RobotConfig&, const SilIo& io) {
    return std::unique_ptr<SilController>(std::make_unique<RecordingController>(io));
  };
  ScenarioRunOptions o;
  o.model_path = "no/such/model.xml";
  try {
    (void)RunScenario(robot, sc, factory, o);
    ADD_FAILURE() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/model.xml"), std::string::npos) << e.what();
  }
  o.model_path.clear();
  o.log_path = "/nonexistent-dir/x.wlog";
  EXPECT_THROW((void)RunScenario(robot, sc, factory, o), common::ConfigError);
}

}  // namespace
}  // namespace wheelleg::sim
