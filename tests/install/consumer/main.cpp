// Consumer of an installed wheelleg: loads a robot file, runs one MPC solve (Ipopt + UMFPACK
// behind wheelleg::mpc), decodes a Damiao feedback frame (wheelleg::drivers). Prints one line per
// check and exits non-zero if a check fails.
#include <cmath>
#include <cstdio>
#include <exception>

#include "wheelleg/drivers/dm_codec.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace {

int failures = 0;

void Check(bool ok, const char* what) {
  std::printf("%s: %s\n", ok ? "ok" : "FAILED", what);
  if (!ok) ++failures;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer ROBOT_YAML\n");
    return 2;
  }
  try {
    using namespace wheelleg;
    const robot::RobotConfig cfg = robot::LoadRobotConfig(argv[1]);
    Check(cfg.name == "dm_balance", "robot file loaded (name dm_balance)");

    const dynamics::WheelLegModel model(cfg.dynamics);
    mpc::MpcOptions options;
    options.deadline_s = INFINITY;
    mpc::MpcController controller(model, cfg.limits, cfg.lqr, options);
    mpc::State x = mpc::State::Zero();
    x(0) = 0.1;  // leg tilted 0.1 rad forward
    const double leg_m = 0.5 * (cfg.dynamics.leg_length_min_m + cfg.dynamics.leg_length_max_m);
    const mpc::MpcSolution& s = controller.Solve(x, {}, leg_m);
    std::printf("mpc: status %s, %d iterations, u0 = [%g, %g], sensitivity %d\n",
                mpc::ToString(s.status), s.iterations, s.u0(0), s.u0(1), s.has_sensitivity);
    Check(!s.fallback && s.has_sensitivity && std::isfinite(s.u0(0)) && std::isfinite(s.u0(1)),
          "MPC solve converged with du0/dx0 (Ipopt and UMFPACK linked)");

    // Golden vector, shared/reference/motor-can-protocols.md section 7:
    // DM feedback 11 80 00 80 08 00 1E 20 -> id 1, enabled, T_MOS 30 degC, T_rotor 32 degC.
    drivers::CanFrame frame;
    frame.id = 0x11;
    frame.dlc = 8;
    frame.data = {0x11, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20};
    drivers::DmFeedback fb;
    const drivers::DecodeStatus st = drivers::DecodeDmFeedback(frame, drivers::DmLimits{}, &fb);
    Check(st == drivers::DecodeStatus::kOk && fb.id_low_nibble == 1 &&
              fb.status == drivers::DmStatus::kEnabled && fb.mos_temperature_c == 30.0 &&
              fb.rotor_temperature_c == 32.0,
          "DM feedback golden frame decoded");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
  return failures == 0 ? 0 : 1;
}
