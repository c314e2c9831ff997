// Damiao MIT protocol decoders (drivers/include/wheelleg/drivers/dm_codec.hpp) on arbitrary
// frames: state feedback, register replies, MIT commands, special frames. Properties: no crash or
// sanitizer report; an ok feedback / command lies within the limits it was decoded with.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "wheelleg/drivers/dm_codec.hpp"

namespace {

using namespace wheelleg::drivers;

bool Within(double v, double max_abs) {
  return std::isfinite(v) && std::fabs(v) <= max_abs * (1 + 1e-12);
}

void CheckFrame(const CanFrame& f, const DmLimits& limits) {
  using wheelleg::fuzz::Require;
  DmFeedback fb;
  if (DecodeDmFeedback(f, limits, &fb) == DecodeStatus::kOk) {
    Require(Within(fb.position_rad, limits.position_max_rad), "dm feedback position in +-P_MAX");
    Require(Within(fb.velocity_radps, limits.velocity_max_radps),
            "dm feedback velocity in +-V_MAX");
    Require(Within(fb.torque_nm, limits.torque_max_nm), "dm feedback torque in +-T_MAX");
    Require(std::isfinite(fb.mos_temperature_c) && std::isfinite(fb.rotor_temperature_c),
            "dm feedback temperatures finite");
    Require(fb.id_low_nibble <= 0xF, "dm feedback id nibble");
    (void)ToString(fb.status);
    (void)IsFault(fb.status);
  }
  DmRegisterReply reply;
  if (DecodeDmRegisterReply(f, &reply) == DecodeStatus::kOk) {
    Require(!DmRegisterIsInteger(reply.rid) || reply.value == static_cast<double>(reply.value_raw),
            "dm integer register value equals its raw value");
  }
  DmMitCommand cmd;
  if (DecodeDmMit(f, limits, &cmd) == DecodeStatus::kOk) {
    Require(Within(cmd.position_rad, limits.position_max_rad), "dm command position in limits");
    Require(Within(cmd.velocity_radps, limits.velocity_max_radps), "dm command velocity in limits");
    Require(Within(cmd.torque_nm, limits.torque_max_nm), "dm command torque in limits");
    Require(cmd.kp_nm_per_rad >= 0 && cmd.kp_nm_per_rad <= kDmKpMax * (1 + 1e-12), "dm kp range");
    Require(cmd.kd_nms_per_rad >= 0 && cmd.kd_nms_per_rad <= kDmKdMax * (1 + 1e-12), "dm kd range");
  }
  DmSpecial code;
  (void)IsDmSpecial(f, &code);
  (void)LooksLikeDmRegisterReply(f, f.id & 0x7FF);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  CanFrame f;
  const std::size_t used = wheelleg::fuzz::FrameFromBytes(data, size, &f);
  // The three motor models of the presets (DM-J4310-2EC, DM-J8009-2EC, DM-H6215).
  CheckFrame(f, DmLimits{12.5, 30.0, 10.0});
  CheckFrame(f, DmLimits{12.5, 45.0, 54.0});
  CheckFrame(f, DmLimits{12.5, 45.0, 10.0});
  // Then whatever limits the remaining bytes spell (positive, finite), as register reads give.
  if (size >= used + 3) {
    const DmLimits limits{0.1 + data[used], 0.1 + data[used + 1], 0.1 + data[used + 2]};
    CheckFrame(f, limits);
  }
  return 0;
}
