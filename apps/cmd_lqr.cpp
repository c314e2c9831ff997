// `wheelleg lqr`: the LQR design of one model at one operating point.
#include <iostream>

#include "command_line.hpp"
#include "commands.hpp"
#include "json_output.hpp"
#include "wheelleg/dynamics/cart_pole_model.hpp"
#include "wheelleg/dynamics/two_wheel_model.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::apps {

namespace {
// diag(--name values) if given, else diag(fallback).
Eigen::MatrixXd DiagonalFlag(const CommandLine& cl, const std::string& name, Eigen::Index n,
                             const Eigen::VectorXd& fallback, const common::Range& range) {
  if (!cl.Has(name)) return fallback.asDiagonal();
  const std::vector<double> v = cl.Numbers(name, static_cast<std::size_t>(n), range);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), n).asDiagonal();
}
}  // namespace

int RunLqr(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl(
      "wheelleg lqr (--model cart-pole|two-wheel | --robot FILE --leg-length L) [flags]",
      "LQR gain u = -K x of a seed model: the cart-pole (seed 001 section 1.3), the\n"
      "two-wheel robot (seed 001 section 2.1 script numbers, balance + yaw, 6 states), or\n"
      "the wheel-leg robot of a robot file linearized at one leg length. Prints A, B, K, the\n"
      "Riccati solution P and the closed-loop eigenvalues.",
      {{"model", "NAME", "cart-pole or two-wheel (instead of --robot)", "", false},
       {"robot", "FILE", "robot file, e.g. config/dm_balance.yaml", "", false},
       {"leg-length", "L_M", "virtual leg length L0 in metres (with --robot)", "", false},
       {"q", "Q1,...", "diagonal of Q", "the seed's / the robot file's", false},
       {"r", "R1,...", "diagonal of R", "the seed's / the robot file's", false},
       {"dt", "S", "discrete-time design at this sample time (ZOH)", "continuous", false},
       {"json", "", "machine-readable result on stdout", "", false}});
  if (!cl.Parse(args, out)) return 0;
  if (cl.Has("model") == cl.Has("robot"))
    throw UsageError("give exactly one of --model and --robot");
  const double dt = cl.NumberOr("dt", 0.0, common::Range::Positive(1.0));
  Eigen::MatrixXd a, b, q, r;
  std::string title;
  auto weights = [&](Eigen::Index n, Eigen::Index m, const Eigen::VectorXd& q0,
                     const Eigen::VectorXd& r0) {
    q = DiagonalFlag(cl, "q", n, q0, common::Range::NonNegative());
    r = DiagonalFlag(cl, "r", m, r0, common::Range::Positive());
  };
  if (cl.Has("model")) {
    if (cl.Has("leg-length")) throw UsageError("--leg-length goes with --robot, not --model");
    const std::string model = cl.Choice("model", {"cart-pole", "two-wheel"}, "");
    if (model == "cart-pole") {
      const dynamics::CartPoleModel m(dynamics::CartPoleParams::Seed001());
      Eigen::Matrix4d a4;
      Eigen::Matrix<double, 4, 1> b4;
      m.Linearize(&a4, &b4);
      a = a4;
      b = b4;
      weights(4, 1, Eigen::Vector4d(100, 100, 10, 10), Eigen::VectorXd::Ones(1));
      title = "cart-pole (seed 001 section 1.3), X = [x theta dx dtheta], u = F";
    } else {
      const dynamics::TwoWheelModel m(dynamics::TwoWheelParams::Seed001());
      Eigen::Matrix<double, 6, 6> a6;
      Eigen::Matrix<double, 6, 2> b6;
      m.Linearize(&a6, &b6);
      a = a6;
      b = b6;
      weights(6, 2, Eigen::VectorXd::Ones(6), Eigen::VectorXd::Ones(2));
      title = "two-wheel (seed 001 section 2.1), X = [x dx psi dpsi phi dphi], u = [T_L T_R]";
    }
  } else {
    const robot::RobotConfig cfg = robot::LoadRobotConfig(cl.Get("robot"));
    const double l0 = cl.Number("leg-length", common::Range::Positive(5.0));
    if (l0 < cfg.dynamics.leg_length_min_m || l0 > cfg.dynamics.leg_length_max_m) {
      throw UsageError("--leg-length = " + common::FormatNumber(l0) +
                       ": outside the robot's leg range [" +
                       common::FormatNumber(cfg.dynamics.leg_length_min_m) + ", " +
                       common::FormatNumber(cfg.dynamics.leg_length_max_m) + "] m");
    }
    const dynamics::WheelLegModel m(cfg.dynamics);
    dynamics::WheelLegStateMatrix a6;
    dynamics::WheelLegInputMatrix b6;
    m.Linearize(l0, &a6, &b6);
    a = a6;
    b = b6;
    weights(6, 2, cfg.lqr.q_diag, cfg.lqr.r_diag);
    title = "wheel-leg '" + cfg.name + "' at L0 = " + common::FormatNumber(l0) +
            " m, X = [theta dtheta x dx phi dphi], u = [T Tp]";
  }
  lqr::RiccatiResult res;
  Eigen::MatrixXd ad, bd;
  if (dt > 0.0) {
    lqr::DiscretizeZoh(a, b, dt, &ad, &bd);
    res = lqr::SolveDare(ad, bd, q, r);
  } else {
    res = lqr::SolveCare(a, b, q, r);
  }
  if (cl.Has("json")) {
    nlohmann::ordered_json j;
    j["status"] = lqr::ToString(res.status);
    if (!res.ok()) j["message"] = res.message;
    j["time"] = dt > 0 ? "discrete" : "continuous";
    j["dt_s"] = dt;
    j["A"] = ToJson(a);
    j["B"] = ToJson(b);
    if (dt > 0) {
      j["Ad"] = ToJson(ad);
      j["Bd"] = ToJson(bd);
    }
    j["Q"] = ToJson(q);
    j["R"] = ToJson(r);
    if (res.ok()) {
      j["K"] = ToJson(res.K);
      j["P"] = ToJson(res.P);
      j["eig"] = ToJson(res.closed_loop_eigenvalues);
      j["relative_residual"] = res.relative_residual;
    }
    out << j.dump(2) << "\n";
  } else {
    out << title << "\n"
        << (dt > 0 ? "discrete-time LQR, dt = " + common::FormatNumber(dt) + " s"
                   : "continuous-time LQR")
        << "\n";
    PrintMatrix(out, "A", a);
    PrintMatrix(out, "B", b);
    if (dt > 0) {
      PrintMatrix(out, "Ad", ad, 6);
      PrintMatrix(out, "Bd", bd, 6);
    }
    if (res.ok()) {
      PrintMatrix(out, "K", res.K);
      PrintMatrix(out, "P", res.P);
      PrintComplex(out, "closed-loop eigenvalues", res.closed_loop_eigenvalues);
      out << "relative Riccati residual = " << res.relative_residual << "\n";
    }
  }
  if (!res.ok()) {
    err << "wheelleg lqr: " << lqr::ToString(res.status) << ": " << res.message << "\n";
    return 1;
  }
  return 0;
}

}  // namespace wheelleg::apps
