#include "wheelleg/sim/scenario_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iomanip>
#include <numbers>
#include <sstream>

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::sim {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw common::ConfigError(path + ": cannot read the model file");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

MujocoPlant MakePlant(const robot::RobotConfig& robot, const Scenario& sc,
                      const ScenarioRunOptions& o) {
  if (o.model_path.empty()) {
    if (sc.bumps.empty()) return MujocoPlant::Generated(robot, o.model);
    return MujocoPlant::FromXml(AddTerrain(GenerateMjcf(robot, o.model), sc.bumps, "generated"),
                                robot, "generated model of " + robot.file);
  }
  if (sc.bumps.empty()) return MujocoPlant::LoadExternal(o.model_path, robot);
  return MujocoPlant::FromXml(AddTerrain(ReadFile(o.model_path), sc.bumps, o.model_path), robot,
                              o.model_path);
}

}  // namespace

void SilController::Prepare(const Scenario& scenario) {
  if (scenario.planner) {
    throw common::ConfigError(scenario.file +
                              ": planner: this controller cannot execute a planned jump (the "
                              "onboard runtime can)");
  }
}

ScenarioOperatorSource::ScenarioOperatorSource(const Scenario& scenario, double start_leg_length_m,
                                               double heartbeat_s)
    : sc_(&scenario),
      heartbeat_s_(heartbeat_s > 0.0 ? heartbeat_s : 0.05),
      fired_s_(scenario.commands.size(), std::numeric_limits<double>::quiet_NaN()) {
  current_.leg_length_m = start_leg_length_m;
  current_.deadman = true;
}

void ScenarioOperatorSource::Apply(const ScenarioCommand& c, double stamp_s) noexcept {
  if (c.forward_speed_mps) current_.forward_speed_mps = *c.forward_speed_mps;
  if (c.yaw_rate_radps) current_.yaw_rate_radps = *c.yaw_rate_radps;
  if (c.leg_length_m) current_.leg_length_m = *c.leg_length_m;
  if (c.deadman) current_.deadman = *c.deadman;
  if (c.request != runtime::ModeRequest::kNone) request_ = c.request;
  estop_ = estop_ || c.estop;
  current_.stamp_s = stamp_s;
  any_ = true;
}

void ScenarioOperatorSource::Observe(double now_s, double axle_x_m) noexcept {
  for (std::size_t i = 0; i < sc_->commands.size(); ++i) {
    const ScenarioCommand& c = sc_->commands[i];
    if (c.at_x_m && std::isnan(fired_s_[i]) && axle_x_m >= *c.at_x_m) {
      fired_s_[i] = now_s;
      Apply(c, now_s);
    }
  }
}

bool ScenarioOperatorSource::Poll(double now_s, runtime::OperatorCommand* command) noexcept {
  if (command == nullptr) return false;
  const auto& cmds = sc_->commands;
  while (next_time_ < cmds.size() && !cmds[next_time_].at_x_m &&
         cmds[next_time_].at_s <= now_s + 1e-12) {
    Apply(cmds[next_time_], cmds[next_time_].at_s);
    ++next_time_;
  }
  if (next_beat_s_ <= now_s + 1e-12) {
    while (next_beat_s_ <= now_s + 1e-12) next_beat_s_ += heartbeat_s_;
    current_.stamp_s = std::max(current_.stamp_s, next_beat_s_ - heartbeat_s_);
    any_ = true;
  }
  if (!any_) {
    command->request = runtime::ModeRequest::kNone;  // an edge is delivered once
    return false;
  }
  *command = current_;
  command->request = request_;
  command->estop = estop_;
  command->sequence = ++sequence_;
  request_ = runtime::ModeRequest::kNone;
  estop_ = false;
  any_ = false;
  return true;
}

ScenarioResult RunScenario(const robot::RobotConfig& robot, const Scenario& sc,
                           const ControllerFactory& make_controller, const ScenarioRunOptions& o) {
  MujocoPlant plant = MakePlant(robot, sc, o);
  InitialPose pose = plant.NamedInitialPose(sc.start.pose);
  pose.phi_rad += sc.start.pitch_rad;
  pose.theta_rad += sc.start.theta_rad;
  pose.clearance_m += sc.start.ground_height_m;  // a ledge task's platform (scenario.hpp)
  const SimStatus placed =
      IsLying(sc.start.pose) ? plant.Reset(sc.start.pose) : plant.Reset(pose);  // lying: settled
  if (placed != SimStatus::kOk) {
    throw common::ConfigError(sc.file + ": start: pose not reachable on " + robot.file + ": " +
                              plant.status_message());
  }
  const int bar_geom = plant.GeomId("bump_task_bar");  // -1: no bar task
  SilBridge bridge(&plant, robot.can, MotorJointMapOf(robot), o.bridge);
  std::vector<std::unique_ptr<drivers::MotorBus>> buses;
  SilIo io;
  for (const auto& b : robot.can.buses) {
    buses.push_back(std::make_unique<drivers::MotorBus>(b.name, robot.can.MotorsOnBus(b.name),
                                                        &bridge.port(b.name)));
    io.buses.push_back(buses.back().get());
  }
  // Preflight: configure, wait for the DM register replies, enable, wait for the enables.
  std::string bring_up_failure;
  if (o.bring_up) {
    for (auto* b : io.buses) b->ConfigureAll();
    for (int k = 0; k < 50; ++k) {
      if (k == 40) {
        for (auto* b : io.buses) {
          if (b->ActivateAll() != drivers::LifecycleStatus::kOk && bring_up_failure.empty()) {
            bring_up_failure = "bus " + b->name() + ": activation refused";
          }
        }
      }
      if (bridge.BeginStep() != SimStatus::kOk) break;
      if (bridge.IsCycleStep()) {
        for (auto* b : io.buses) (void)b->Cycle(bridge.CycleDeadlineNs());
      }
      if (bridge.EndStep() != SimStatus::kOk) break;
    }
    for (auto* b : io.buses) {
      for (std::size_t i = 0; i < b->size() && bring_up_failure.empty(); ++i) {
        if (b->state(i).lifecycle != drivers::Lifecycle::kActive ||
            b->state(i).freshness != drivers::Freshness::kFresh) {
          bring_up_failure = "motor " + b->config(i).name + " did not come up (" +
                             std::string(drivers::ToString(b->state(i).lifecycle)) + ", " +
                             std::string(drivers::ToString(b->state(i).freshness)) + ")";
        }
      }
    }
  }
  ScenarioOperatorSource source(sc, pose.leg_length_m, o.heartbeat_s);
  std::unique_ptr<runtime::LogWriter> log;
  if (!o.log_path.empty()) log = std::make_unique<runtime::LogWriter>(o.log_path);
  io.imu = &bridge.imu();
  io.operator_source = &source;
  io.log = log.get();
  std::unique_ptr<SilController> controller = make_controller(robot, io);
  controller->Prepare(sc);

  std::ofstream truth;
  if (!o.truth_csv_path.empty()) {
    truth.open(o.truth_csv_path);
    if (!truth) throw common::ConfigError(o.truth_csv_path + ": cannot write the truth CSV");
    truth << "time_s,x_m,dx_mps,theta_rad,dtheta_radps,phi_rad,dphi_radps,yaw_rad,"
             "left_l0_m,right_l0_m,left_theta_rad,right_theta_rad,base_height_m,loop_error_m,"
             "cmd_speed_mps,cmd_yaw_rate_radps,cmd_leg_length_m,mode,"
             "left_t1_nm,left_t2_nm,left_wheel_nm,right_t1_nm,right_t2_nm,right_wheel_nm,"
             "push_ns\n"
          << std::setprecision(9);
  }

  const double dt_s = plant.timestep_s();
  const auto steps = static_cast<std::uint64_t>(std::llround(sc.duration_s / dt_s));
  const double cycle_s = dt_s * bridge.steps_per_cycle();
  std::vector<ScenarioSample> samples;
  samples.reserve(static_cast<std::size_t>(steps / bridge.steps_per_cycle() + 2));
  std::size_t next_push = 0;
  double push_in_cycle_ns = 0.0;

  // MPC in simulated time.
  struct PendingPlan {
    std::int64_t deliver_ns;
    runtime::MpcPlan plan;
  };
  std::deque<PendingPlan> pending;
  const auto mpc_period_ns = static_cast<std::int64_t>(std::llround(o.mpc.period_s * 1e9));
  const auto mpc_latency_ns = static_cast<std::int64_t>(std::llround(o.mpc.latency_s * 1e9));
  std::int64_t next_solve_ns = 0;
  auto* requests = controller->mpc_requests();
  auto* plans = controller->mpc_plans();
  const bool serve_mpc = o.mpc.solve && requests != nullptr && plans != nullptr;

  ScenarioResult timing;
  double step_wall_sum = 0.0, solve_wall_sum = 0.0, frame_wall = 0.0;
  double yaw_unwrapped = 0.0, yaw_prev = 0.0;
  bool first_truth = true;
  double next_frame_s = 0.0;
  double next_progress_s = 1.0;
  SimStatus status = SimStatus::kOk;
  GroundTruth gt;
  const Clock::time_point t0 = Clock::now();

  bool set_upright_pending = sc.set_upright_at_s.has_value();
  for (std::uint64_t k = bridge.step(); k < steps; ++k) {
    const double t_s = static_cast<double>(k) * dt_s;
    if (set_upright_pending && *sc.set_upright_at_s <= t_s + 0.5 * dt_s) {
      set_upright_pending = false;
      if (plant.PlaceUpright() != SimStatus::kOk) {
        throw common::ConfigError(sc.file + ": set_upright_at_s: " + plant.status_message());
      }
    }
    while (next_push < sc.pushes.size() && sc.pushes[next_push].at_s <= t_s + 0.5 * dt_s) {
      const ScenarioPush& p = sc.pushes[next_push++];
      plant.GetGroundTruth(&gt);
      const double h =
          p.height_m ? *p.height_m
                     : gt.base_height_m + robot.dynamics.body_com_offset_m * std::cos(gt.state[4]);
      (void)plant.ApplyImpulse(Eigen::Vector3d(p.impulse_ns, p.lateral_impulse_ns, 0.0), h);
      push_in_cycle_ns += p.impulse_ns;
    }
    status = bridge.BeginStep();
    if (status != SimStatus::kOk) break;
    if (o.on_frame && o.frame_period_s > 0.0 && t_s + 0.5 * dt_s >= next_frame_s) {
      const Clock::time_point f0 = Clock::now();
      o.on_frame(plant, t_s);
      frame_wall += Seconds(Clock::now() - f0);
      next_frame_s += o.frame_period_s;
    }
    if (bridge.IsCycleStep()) {
      const std::int64_t now_ns = bridge.now_ns();
      if (serve_mpc) {
        while (!pending.empty() && pending.front().deliver_ns <= now_ns) {
          plans->Publish(pending.front().plan);
          pending.pop_front();
        }
      }
      plant.GetGroundTruth(&gt);
      source.Observe(t_s, gt.state[2]);  // position-triggered commands (axle x, truth)
      const Clock::time_point s0 = Clock::now();
      const runtime::CycleRecord& rec = controller->Step(now_ns, bridge.CycleDeadlineNs());
      const double step_wall = Seconds(Clock::now() - s0);
      step_wall_sum += step_wall;
      timing.step_wall_max_s = std::max(timing.step_wall_max_s, step_wall);
      if (step_wall > cycle_s) ++timing.overruns;
      const auto mode = static_cast<runtime::Mode>(rec.mode);
      if (serve_mpc && now_ns >= next_solve_ns) {
        next_solve_ns += mpc_period_ns;
        runtime::MpcRequest req;
        if (requests->TakeLatest(&req)) {
          const Clock::time_point m0 = Clock::now();
          runtime::MpcPlan plan = o.mpc.solve(req, now_ns);
          const double w = Seconds(Clock::now() - m0);
          solve_wall_sum += w;
          timing.mpc_solve_wall_max_s = std::max(timing.mpc_solve_wall_max_s, w);
          ++timing.mpc_solves;
          if (!plan.usable) ++timing.fallbacks;
          pending.push_back({req.stamp_ns + mpc_latency_ns, plan});
        }
      }

      plant.GetGroundTruth(&gt);
      if (first_truth) {
        yaw_prev = gt.yaw_rad;
        yaw_unwrapped = gt.yaw_rad;
        first_truth = false;
      }
      yaw_unwrapped += std::remainder(gt.yaw_rad - yaw_prev, 2.0 * std::numbers::pi);
      yaw_prev = gt.yaw_rad;
      const runtime::OperatorCommand& cmd = source.values();
      ScenarioSample s;
      s.t_s = t_s;
      s.pitch_rad = gt.state[4];
      s.x_m = gt.state[2];
      s.dx_mps = gt.state[3];
      s.yaw_rad = yaw_unwrapped;
      s.leg_length_m = 0.5 * (gt.legs[0].leg_length_m + gt.legs[1].leg_length_m);
      s.cmd_speed_mps = cmd.forward_speed_mps;
      s.cmd_leg_length_m = cmd.leg_length_m;
      s.mode = mode;
      s.com_height_m = gt.com_height_m;
      s.floor_force_n = plant.FloorNormalForce();
      s.axle_height_m = gt.axle_height_m;
      s.bar_force_n = plant.GeomNormalForce(bar_geom);
      const JointTorques& tq = bridge.applied_torques();
      for (const auto& leg : tq) {
        for (double v : {leg.hip_rear_nm, leg.hip_front_nm, leg.wheel_nm}) {
          s.torque_abs_max_nm = std::max(s.torque_abs_max_nm, std::abs(v));
          s.torque_sq_sum_nm2 += v * v;
        }
      }
      samples.push_back(s);
      if (truth.is_open()) {
        truth << t_s << ',' << gt.state[2] << ',' << gt.state[3] << ',' << gt.state[0] << ','
              << gt.state[1] << ',' << gt.state[4] << ',' << gt.state[5] << ',' << yaw_unwrapped
              << ',' << gt.legs[0].leg_length_m << ',' << gt.legs[1].leg_length_m << ','
              << gt.legs[0].theta_rad << ',' << gt.legs[1].theta_rad << ',' << gt.base_height_m
              << ',' << std::max(gt.legs[0].loop_error_m, gt.legs[1].loop_error_m) << ','
              << cmd.forward_speed_mps << ',' << cmd.yaw_rate_radps << ',' << cmd.leg_length_m
              << ',' << static_cast<int>(mode) << ',' << tq[0].hip_rear_nm << ','
              << tq[0].hip_front_nm << ',' << tq[0].wheel_nm << ',' << tq[1].hip_rear_nm << ','
              << tq[1].hip_front_nm << ',' << tq[1].wheel_nm << ',' << push_in_cycle_ns << '\n';
      }
      push_in_cycle_ns = 0.0;
      if (o.progress != nullptr && t_s + 1e-9 >= next_progress_s) {
        next_progress_s += 1.0;
        const double wall = Seconds(Clock::now() - t0) - frame_wall;
        char line[256];
        std::snprintf(line, sizeof line,
                      "%s t = %4.1f / %.1f s  mode %-9s pitch %+7.4f rad  x %+6.2f m  "
                      "dx %+5.2f m/s  %5.1fx real time\n",
                      o.progress_label.c_str(), t_s, sc.duration_s,
                      std::string(runtime::ToString(mode)).c_str(), s.pitch_rad, s.x_m, s.dx_mps,
                      wall > 0 ? t_s / wall : 0.0);
        *o.progress << line << std::flush;
      }
    }
    status = bridge.EndStep();
    if (status != SimStatus::kOk) break;
  }
  const double wall_s = Seconds(Clock::now() - t0) - frame_wall;
  if (log) {
    log->Close();
    timing.log_records = log->written();
    timing.log_dropped = log->dropped();
  }
  ScenarioResult r = EvaluateScenario(sc, samples, plant.max_loop_error_m(), status,
                                      status == SimStatus::kOk ? "" : plant.status_message(),
                                      controller->Planned());
  r.simulated_s = samples.empty() ? 0.0 : samples.back().t_s + cycle_s - samples.front().t_s;
  r.wall_s = wall_s;
  r.sim_realtime_factor = wall_s > 0.0 ? r.simulated_s / wall_s : 0.0;
  r.cycles = samples.size();
  r.overruns = timing.overruns;
  r.step_wall_max_s = timing.step_wall_max_s;
  r.step_wall_mean_s = samples.empty() ? 0.0 : step_wall_sum / static_cast<double>(samples.size());
  r.mpc_solves = timing.mpc_solves;
  r.fallbacks = timing.fallbacks;
  r.mpc_solve_wall_max_s = timing.mpc_solve_wall_max_s;
  r.mpc_solve_wall_mean_s =
      timing.mpc_solves ? solve_wall_sum / static_cast<double>(timing.mpc_solves) : 0.0;
  r.log_records = timing.log_records;
  r.log_dropped = timing.log_dropped;
  controller->Report(&r);
  if (!bring_up_failure.empty()) {
    r.criteria.insert(r.criteria.begin(), {"bring_up", 1.0, 0.0, false, bring_up_failure});
    r.failure = "bring_up: " + bring_up_failure;
    r.success = false;
  }
  if (r.log_dropped > 0) {
    r.criteria.push_back({"log_dropped", static_cast<double>(r.log_dropped), 0.0, false,
                          std::to_string(r.log_dropped) + " cycle records dropped by the log"});
    if (r.success) r.failure = "log_dropped: " + r.criteria.back().detail;
    r.success = false;
  }
  return r;
}

}  // namespace wheelleg::sim
