// Actuators on the virtual bus against the protocol emulators, configured from the robot
// presets: lifecycle, limit verification, torque path, watchdog, faults, bus-off, bad frames,
// zero allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "alloc_counter.hpp"
#include "drivers_test_rig.hpp"
#include "wheelleg/drivers/dm_codec.hpp"

namespace wheelleg::drivers {
namespace {

using test::LoadCanConfig;
using test::Rig;

const char* kAll[] = {"left_hip_front",  "left_hip_back",  "left_wheel",
                      "right_hip_front", "right_hip_back", "right_wheel"};

TEST(MotorBus, ValuesAreNaNUntilFirstFeedback) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  for (const char* name : kAll) {
    const MotorState& s = rig.State(name);
    EXPECT_TRUE(std::isnan(s.position_rad)) << name;
    EXPECT_TRUE(std::isnan(s.velocity_radps));
    EXPECT_TRUE(std::isnan(s.torque_nm));
    EXPECT_TRUE(std::isnan(s.temperature_c));
    EXPECT_EQ(s.freshness, Freshness::kNoData);
    EXPECT_EQ(s.lifecycle, Lifecycle::kUnconfigured);
  }
  // Unconfigured motors get no frames at all.
  rig.Cycle();
  EXPECT_EQ(rig.last_reports[0].frames_sent, 0);
  EXPECT_EQ(rig.Emulator("left_hip_front").frames_received(), 0u);
}

TEST(MotorBus, BringUpVerifiesRegistersThenActivates) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  auto [bus, i] = rig.Motor("left_hip_front");
  ASSERT_EQ(bus->Configure(i), LifecycleStatus::kOk);
  EXPECT_EQ(bus->Configure(i), LifecycleStatus::kWrongState);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kInactive);
  // No feedback yet: activation refused.
  EXPECT_EQ(bus->Activate(i), LifecycleStatus::kNoFeedback);
  rig.Cycle();  // TIMEOUT write
  EXPECT_FALSE(bus->limits_verified(i));
  auto& dm = static_cast<DmMotorEmulator&>(rig.Emulator("left_hip_front"));
  // comm_timeout_s 0.1 -> 2000 x 50 us written to the motor's TIMEOUT register.
  EXPECT_EQ(dm.timeout_raw(), 2000u);
  rig.CycleN(3);  // PMAX, VMAX, TMAX reads
  EXPECT_TRUE(bus->limits_verified(i));
  rig.Cycle();  // refresh -> state frame
  EXPECT_EQ(bus->state(i).freshness, Freshness::kFresh);
  EXPECT_EQ(dm.status(), DmStatus::kDisabled) << "configuring must not enable the motor";
  ASSERT_EQ(bus->Activate(i), LifecycleStatus::kOk);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kActive);
  rig.Cycle();  // the enable frame reaches the motor
  EXPECT_EQ(dm.status(), DmStatus::kEnabled);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kActive);
}

TEST(MotorBus, TorqueReachesEmulatorsWithDirectionAndClamp) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  for (const char* name : kAll) ASSERT_EQ(rig.State(name).lifecycle, Lifecycle::kActive) << name;
  auto [lb, li] = rig.Motor("left_hip_front");
  auto [rb, ri] = rig.Motor("right_hip_front");
  auto [wb, wi] = rig.Motor("left_wheel");
  EXPECT_EQ(lb->SetTorque(li, 2.0), CommandStatus::kOk);
  EXPECT_EQ(rb->SetTorque(ri, 2.0), CommandStatus::kOk);
  EXPECT_EQ(wb->SetTorque(wi, 5.0), CommandStatus::kClamped);  // torque_limit_nm 1.0
  rig.Cycle();
  // MIT torque LSB over +-10 N*m is 20/4095 = 0.00488 N*m; truncation loses < 1 LSB.
  const double lsb = 20.0 / 4095.0;
  EXPECT_NEAR(rig.Emulator("left_hip_front").applied_torque_nm(), 2.0, lsb);
  EXPECT_NEAR(rig.Emulator("right_hip_front").applied_torque_nm(), -2.0, lsb) << "direction -1";
  EXPECT_NEAR(rig.Emulator("left_wheel").applied_torque_nm(), 1.0, lsb);
  // The measured torque comes back through the feedback, direction applied again.
  EXPECT_NEAR(rig.State("right_hip_front").torque_nm, 2.0, 2 * lsb);
  // NaN command: zero torque, reported.
  EXPECT_EQ(lb->SetTorque(li, std::nan("")), CommandStatus::kNonFinite);
  rig.Cycle();
  EXPECT_NEAR(rig.Emulator("left_hip_front").applied_torque_nm(), 0.0, lsb);
}

TEST(MotorBus, PositionAndVelocityInJointFrame) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  rig.Emulator("left_hip_back").SetShaftState(0.75, -3.0);
  rig.Emulator("right_hip_back").SetShaftState(0.75, -3.0);
  rig.Cycle();
  const double lsb_p = 25.0 / 65535, lsb_v = 60.0 / 4095;
  EXPECT_NEAR(rig.State("left_hip_back").position_rad, 0.75, lsb_p);
  EXPECT_NEAR(rig.State("left_hip_back").velocity_radps, -3.0, lsb_v);
  EXPECT_NEAR(rig.State("right_hip_back").position_rad, -0.75, lsb_p);  // mirrored
  EXPECT_NEAR(rig.State("right_hip_back").velocity_radps, 3.0, lsb_v);
  EXPECT_EQ(rig.State("left_hip_back").temperature_c, 37.0);  // emulator rotor = 35 + 2 degC
}

TEST(MotorBus, DroppedFeedbackMakesOnlyThatMotorStaleWithinWatchdog) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  // watchdog_s 0.01 at 500 Hz = 5 cycles. Drop every reply of left_hip_back (MST_ID 0x12).
  VirtualBus* left = rig.network.Find("left");
  left->DropNext(0x12, 100);
  int cycles_to_stale = 0;
  while (rig.State("left_hip_back").freshness == Freshness::kFresh && cycles_to_stale < 50) {
    rig.Cycle();
    ++cycles_to_stale;
  }
  const MotorState& s = rig.State("left_hip_back");
  EXPECT_EQ(s.freshness, Freshness::kStale);
  // Last good reply arrived in the cycle before the drops; stale once older than 10 ms:
  // within ceil(10 ms / 2 ms) + 1 = 6 cycles.
  EXPECT_LE(cycles_to_stale, 6);
  EXPECT_GE(cycles_to_stale, 5);
  EXPECT_TRUE(std::isnan(s.position_rad)) << "a stale motor reports no old value";
  EXPECT_TRUE(std::isnan(s.torque_nm));
  EXPECT_EQ(s.stale_events, 1u);
  for (const char* name : kAll) {
    if (std::string(name) == "left_hip_back") continue;
    EXPECT_EQ(rig.State(name).freshness, Freshness::kFresh) << name;
    EXPECT_EQ(rig.State(name).lifecycle, Lifecycle::kActive) << name;
  }
  // The remaining drops run out within 100 cycles: replies resume -> fresh again.
  rig.CycleN(100);
  EXPECT_EQ(rig.State("left_hip_back").freshness, Freshness::kFresh);
  EXPECT_FALSE(std::isnan(rig.State("left_hip_back").position_rad));
}

TEST(MotorBus, ErrorNibbleMovesOnlyThatMotorToErrorAndClearPolicy) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  auto& dm = static_cast<DmMotorEmulator&>(rig.Emulator("left_wheel"));
  dm.InjectStatus(DmStatus::kOverCurrent);
  rig.Cycle();
  auto [bus, i] = rig.Motor("left_wheel");
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kError);
  EXPECT_EQ(bus->state(i).fault, MotorFault::kOverCurrent);
  EXPECT_EQ(ToString(bus->state(i).fault), "over_current");
  for (const char* name : kAll) {
    if (std::string(name) == "left_wheel") continue;
    EXPECT_EQ(rig.State(name).lifecycle, Lifecycle::kActive) << name;
  }
  // In error: no torque, no re-enable.
  EXPECT_EQ(bus->SetTorque(i, 0.5), CommandStatus::kNotActive);
  EXPECT_EQ(bus->Activate(i), LifecycleStatus::kWrongState);
  rig.CycleN(3);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kError) << "no automatic recovery";
  EXPECT_EQ(bus->state(i).freshness, Freshness::kFresh) << "still polled while in error";
  // Explicit clear (0xFB) -> inactive, then explicit Activate.
  ASSERT_EQ(bus->ClearError(i), LifecycleStatus::kOk);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kInactive);
  rig.Cycle();
  EXPECT_EQ(dm.status(), DmStatus::kDisabled) << "0xFB cleared the motor's fault";
  ASSERT_EQ(bus->Activate(i), LifecycleStatus::kOk);
  rig.CycleN(2);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kActive);
  EXPECT_EQ(dm.status(), DmStatus::kEnabled);
}

TEST(MotorBus, MotorSideTimeoutIsReportedAsCommunicationLost) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  // The host stalls for 150 ms (> TIMEOUT 100 ms): the motor disables itself with 0xD.
  rig.network.AdvanceTo(rig.network.bus(0).now_ns() + 150'000'000);
  EXPECT_EQ(static_cast<DmMotorEmulator&>(rig.Emulator("left_hip_front")).status(),
            DmStatus::kCommunicationLost);
  rig.Cycle();
  EXPECT_EQ(rig.State("left_hip_front").lifecycle, Lifecycle::kError);
  EXPECT_EQ(rig.State("left_hip_front").fault, MotorFault::kCommunicationLost);
}

TEST(MotorBus, UnexpectedDisableIsAnError) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  // The motor resets (power glitch): it answers "disabled" although it should be active.
  static_cast<DmMotorEmulator&>(rig.Emulator("right_hip_back")).InjectStatus(DmStatus::kDisabled);
  rig.CycleN(2);  // the enable was confirmed during BringUp(): the first "disabled" is a fault
  EXPECT_EQ(rig.State("right_hip_back").lifecycle, Lifecycle::kError);
  EXPECT_EQ(rig.State("right_hip_back").fault, MotorFault::kUnexpectedDisable);
  EXPECT_EQ(rig.State("right_hip_front").lifecycle, Lifecycle::kActive);
}

TEST(MotorBus, LostEnableFrameEndsInEnableTimeout) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.ConfigureAndVerify();
  rig.network.Find("left")->DropNext(0x02, 1);  // the enable of left_hip_back never arrives
  for (auto& b : rig.buses) ASSERT_EQ(b->ActivateAll(), LifecycleStatus::kOk);
  // 50 ms = 25 cycles of 2 ms: still active (not confirmed) before, error after.
  rig.CycleN(24);
  EXPECT_EQ(rig.State("left_hip_back").lifecycle, Lifecycle::kActive);
  rig.CycleN(2);
  EXPECT_EQ(rig.State("left_hip_back").lifecycle, Lifecycle::kError);
  EXPECT_EQ(rig.State("left_hip_back").fault, MotorFault::kEnableTimeout);
  EXPECT_EQ(rig.State("left_hip_front").lifecycle, Lifecycle::kActive);
}

TEST(MotorBus, LateEnableReplyIsNotAFault) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.ConfigureAndVerify();
  // 5 ms extra latency on the left bus: replies to commands sent before the enable arrive
  // after it and still say "disabled".
  rig.network.Find("left")->SetFaults({0, 0, 0, 5'000'000});
  for (auto& b : rig.buses) ASSERT_EQ(b->ActivateAll(), LifecycleStatus::kOk);
  rig.CycleN(20);
  for (const char* name : kAll) EXPECT_EQ(rig.State(name).lifecycle, Lifecycle::kActive) << name;
}

TEST(MotorBus, LimitRegisterMismatchBlocksActivation) {
  EmulatorOptions options;
  options.override_limits = true;
  options.register_limits = {3.14159, 30.0, 10.0};  // a motor flashed with PMAX = pi
  Rig rig(LoadCanConfig("config/dm_balance.yaml"), options);
  rig.ConfigureAndVerify();
  EXPECT_EQ(rig.State("left_hip_front").lifecycle, Lifecycle::kError);
  EXPECT_EQ(rig.State("left_hip_front").fault, MotorFault::kLimitMismatch);
  auto [bus, i] = rig.Motor("left_hip_front");
  EXPECT_FALSE(bus->limits_verified(i)) << "a mismatch is not a verification";
  EXPECT_EQ(bus->ClearError(i), LifecycleStatus::kWrongState) << "fix the configuration instead";
  EXPECT_EQ(bus->Activate(i), LifecycleStatus::kWrongState);
  EXPECT_EQ(static_cast<DmMotorEmulator&>(rig.Emulator("left_hip_front")).status(),
            DmStatus::kDisabled);
}

TEST(MotorBus, BusOffIsReported) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  rig.network.Find("left")->SetBusOff(true);
  rig.Cycle();
  EXPECT_EQ(rig.last_reports[0].status, CycleStatus::kBusOff);
  EXPECT_EQ(rig.last_reports[0].frames_sent, 0) << "nothing is sent while bus-off";
  EXPECT_EQ(rig.last_reports[1].status, CycleStatus::kOk) << "the other bus is unaffected";
  rig.CycleN(6);
  EXPECT_EQ(rig.State("left_hip_front").freshness, Freshness::kStale);
  EXPECT_EQ(rig.State("right_hip_front").freshness, Freshness::kFresh);
  rig.network.Find("left")->SetBusOff(false);  // restart-ms recovery -> CAN_ERR_RESTARTED
  rig.CycleN(2);
  EXPECT_EQ(rig.last_reports[0].status, CycleStatus::kOk);
  EXPECT_EQ(rig.State("left_hip_front").freshness, Freshness::kFresh);
  EXPECT_EQ(rig.ports[0]->stats().bus_off_events, 1u);
}

TEST(MotorBus, BadAndUnknownFramesAreCountedAndChangeNothingElse) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  rig.Emulator("left_hip_front").SetShaftState(0.5, 0.0);
  rig.Cycle();
  const double before = rig.State("left_hip_front").position_rad;
  VirtualBus* left = rig.network.Find("left");
  // A foreign node sends garbage: unknown ID, a wrong-length frame and an unknown status on
  // left_hip_front's MST_ID, and a frame that claims to be motor 5 on that ID.
  auto inject = [&](std::uint32_t id, std::array<std::uint8_t, 8> data, std::uint8_t dlc) {
    CanFrame f;
    f.id = id;
    f.dlc = dlc;
    f.data = data;
    ASSERT_EQ(left->Transmit(f, nullptr), SendStatus::kOk);
  };
  rig.ports[0]->SetFilters({});  // receive everything, so unknown IDs reach the driver
  inject(0x555, {1, 2, 3}, 8);
  inject(0x11, {0x11, 0xFF, 0xFF}, 3);
  inject(0x11, {0x71, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0, 0}, 8);
  inject(0x11, {0x15, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0, 0}, 8);
  const auto [bus, i] = rig.Motor("left_hip_front");
  const std::uint64_t bad_before = bus->state(i).bad_frames;
  rig.Emulator("left_hip_front").SetSilent(true);  // only the garbage arrives on 0x11
  rig.Cycle();
  EXPECT_EQ(rig.last_reports[0].unknown_id_frames, 1);
  EXPECT_EQ(bus->state(i).bad_frames, bad_before + 3);
  EXPECT_EQ(bus->stats().unknown_id_frames, 1u);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kActive);
  EXPECT_EQ(bus->state(i).position_rad, before) << "no bad frame overwrote the state";
  for (const char* name : kAll) EXPECT_EQ(rig.State(name).lifecycle, Lifecycle::kActive) << name;
}

TEST(MotorBus, CorruptedReplyCountedNotDecoded) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  rig.network.Find("right")->CorruptNext(0x14, 1);
  rig.Cycle();
  EXPECT_EQ(rig.State("right_hip_front").bad_frames, 1u);
  EXPECT_EQ(rig.State("right_hip_front").last_bad_frame, DecodeStatus::kWrongLength);
  EXPECT_EQ(rig.last_reports[1].bad_frames, 1);
}

TEST(MotorBus, DeactivateDisablesTheMotor) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  auto [bus, i] = rig.Motor("left_hip_front");
  ASSERT_EQ(bus->Deactivate(i), LifecycleStatus::kOk);
  rig.Cycle();
  EXPECT_EQ(static_cast<DmMotorEmulator&>(rig.Emulator("left_hip_front")).status(),
            DmStatus::kDisabled);
  EXPECT_EQ(bus->state(i).lifecycle, Lifecycle::kInactive);
  EXPECT_EQ(bus->SetTorque(i, 1.0), CommandStatus::kNotActive);
}

TEST(MotorBus, DjiWheelsOfRmInfantry) {
  Rig rig(LoadCanConfig("tests/drivers/data/rm_infantry_c620.yaml"));
  rig.BringUp();
  auto [lb, li] = rig.Motor("left_wheel");
  auto [rb, ri] = rig.Motor("right_wheel");
  ASSERT_EQ(lb->state(li).lifecycle, Lifecycle::kActive);
  EXPECT_EQ(lb->SetTorque(li, 4.0), CommandStatus::kOk);
  EXPECT_EQ(rb->SetTorque(ri, 4.0), CommandStatus::kOk);
  rig.Cycle();
  // Hand: 4 N*m / 0.3 N*m/A = 13.333 A -> round(13.333 * 16384 / 20) = round(10922.67) = 10923.
  EXPECT_EQ(static_cast<C620Emulator&>(rig.Emulator("left_wheel")).current_raw(), 10923);
  EXPECT_EQ(static_cast<C620Emulator&>(rig.Emulator("right_wheel")).current_raw(), -10923);
  // Clamp: torque_limit_nm 5 -> 16.667 A -> 13653.
  EXPECT_EQ(lb->SetTorque(li, 50.0), CommandStatus::kClamped);
  rig.Cycle();
  EXPECT_EQ(static_cast<C620Emulator&>(rig.Emulator("left_wheel")).current_raw(), 13653);
  // C620 streams at 1 kHz: 2 ms cycle -> 2 feedback frames per cycle.
  const std::uint64_t before = lb->state(li).feedback_frames;
  rig.CycleN(10);
  EXPECT_EQ(lb->state(li).feedback_frames - before, 20u);
}

TEST(MotorBus, DjiMultiTurnUnwrappingAcrossRotorWrap) {
  Rig rig(LoadCanConfig("tests/drivers/data/rm_infantry_c620.yaml"));
  rig.BringUp();
  // Turn the wheel forward by 2 output turns in small steps (each < half a rotor turn per
  // sample): the unwrapped output position follows, through ~38 rotor wraps.
  auto& emu = rig.Emulator("left_wheel");
  const double start = rig.State("left_wheel").position_rad;
  const double total = 2.0 * 2.0 * std::numbers::pi;
  const int steps = 400;
  for (int k = 1; k <= steps; ++k) {
    emu.SetShaftState(total * k / steps, 0.0);
    rig.Cycle();
  }
  // One rotor count at the output: 2 pi / 8192 / 19.2032 = 4.0e-5 rad.
  EXPECT_NEAR(rig.State("left_wheel").position_rad - start, total,
              2 * 2 * std::numbers::pi / 8192 / 19.2032);
}

// DM MIT feedback positions live in [-PMAX, PMAX] (16 bits over +-PMAX) and the firmware wraps
// them there (reference 1.3: teams set PMAX = pi to make multi-turn counting easy). A DM wheel
// (dm_balance: DM-H6215 hub wheels, PMAX 12.5 rad) passes +-PMAX after two turns: MotorBus counts
// the wraps (a jump by more than PMAX between two samples is one wrap of 2 PMAX). The frames are
// made here by hand (the emulator is silenced): the shaft turns 6 turns forward, then back.
TEST(MotorBus, DmPositionIsUnwrappedAcrossPlusMinusPmax) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  auto [bus, i] = rig.Motor("left_wheel");
  ASSERT_EQ(bus->state(i).lifecycle, Lifecycle::kActive);
  const MotorConfig& m = bus->config(i);
  const double pmax = m.dm_limits.position_max_rad;
  ASSERT_EQ(pmax, 12.5);
  rig.Emulator("left_wheel").SetSilent(true);
  VirtualBus* vbus = rig.network.Find(m.bus);
  const double lsb = 2.0 * pmax / 65535.0;
  auto feed = [&](double shaft_rad) {
    // Firmware: wrapped into [-PMAX, PMAX) (hand), then 16 bits over +-PMAX.
    const double wrapped = shaft_rad - 2.0 * pmax * std::floor((shaft_rad + pmax) / (2.0 * pmax));
    CanFrame f;
    ASSERT_EQ(EncodeDmFeedback(m.feedback_id, m.command_id, DmStatus::kEnabled, m.dm_limits,
                               wrapped, 0.0, 0.0, 30.0, 30.0, &f),
              EncodeStatus::kOk);
    ASSERT_EQ(vbus->Transmit(f, nullptr), SendStatus::kOk);
    rig.Cycle();
  };
  const double turns6 = 6.0 * 2.0 * std::numbers::pi;  // 37.7 rad: three wraps of 25 rad
  const int steps = 300;                               // 0.126 rad per sample
  double worst = 0.0;
  for (int k = 0; k <= 2 * steps; ++k) {
    const double shaft = k <= steps ? turns6 * k / steps : turns6 * (2 * steps - k) / steps;
    feed(shaft);
    ASSERT_EQ(bus->state(i).freshness, Freshness::kFresh);
    // Joint = direction * motor + zero offset (MotorConfig).
    const double expected = m.direction * shaft + m.zero_offset_rad;
    worst = std::max(worst, std::abs(bus->state(i).position_rad - expected));
  }
  EXPECT_LT(worst, 1.01 * lsb);  // truncation: within one LSB everywhere, 6 turns out and back
}

// The emulated DM motor wraps its feedback position at +-PMAX as the firmware does (it saturated
// before): a shaft at PMAX + 0.5 rad reads -PMAX + 0.5 rad.
TEST(MotorEmulator, DmFeedbackPositionWrapsAtPmax) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  auto [bus, i] = rig.Motor("left_wheel");
  const MotorConfig& m = bus->config(i);
  const double pmax = m.dm_limits.position_max_rad;
  const double lsb = 2.0 * pmax / 65535.0;
  CanFrame f;
  struct Grab final : VirtualBusNode {
    void OnFrame(const CanFrame& frame, std::int64_t) noexcept override {
      if (frame.id == id) last = frame;
    }
    std::uint32_t id = 0;
    CanFrame last;
  } grab;
  grab.id = m.feedback_id;
  VirtualBus* vbus = rig.network.Find(m.bus);
  vbus->Attach(&grab);
  rig.Emulator("left_wheel").SetShaftState(pmax + 0.5, 0.0);
  rig.Cycle();
  DmFeedback fb;
  ASSERT_EQ(DecodeDmFeedback(grab.last, m.dm_limits, &fb), DecodeStatus::kOk);
  EXPECT_NEAR(fb.position_rad, -pmax + 0.5, lsb);
  vbus->Detach(&grab);
}

TEST(MotorBus, LkMotorTorqueAndReply) {
  Rig rig(test::CanConfigFromYaml(R"(
can:
  loop_rate_hz: 500
  buses: {a: {interface: can0, bitrate_bps: 1000000}}
  motors:
    wheel: {protocol: lk_tech, model: MF9025, bus: a, motor_id: 1, direction: -1,
            torque_constant_nm_per_a: 1.0, amps_per_lsb: 0.008056640625, iq_limit_raw: 2000,
            torque_limit_nm: 10, watchdog_s: 0.01}
)"));
  rig.BringUp();
  auto [bus, i] = rig.Motor("wheel");
  ASSERT_EQ(bus->state(i).lifecycle, Lifecycle::kActive);
  auto& lk = static_cast<LkMotorEmulator&>(rig.Emulator("wheel"));
  EXPECT_TRUE(lk.running());
  EXPECT_EQ(bus->SetTorque(i, 1.0), CommandStatus::kOk);
  rig.Cycle();
  // Hand: 1 N*m / 1 N*m/A / (33/4096 A/LSB) = 124.12 -> 124 LSB; direction -1.
  EXPECT_NEAR(lk.applied_torque_nm(), -124 * 33.0 / 4096.0, 1e-12);
  EXPECT_NEAR(bus->state(i).torque_nm, 124 * 33.0 / 4096.0, 1e-12);
  lk.SetShaftState(1.0, 2.0);
  rig.Cycle();
  EXPECT_NEAR(bus->state(i).velocity_radps, -2.0, std::numbers::pi / 180.0);
  ASSERT_EQ(bus->Deactivate(i), LifecycleStatus::kOk);
  rig.Cycle();
  EXPECT_FALSE(lk.running());
}

// The emulator's command arrival time is that of the host's command frame only: an LK motor's
// reply shares the command identifier 0x140 + ID and reaches every other node (here a listener)
// later, but it is never the command (the SIL bridge times the torque from this stamp).
TEST(MotorEmulator, CommandArrivalIsTheCommandsNotTheReplyOnTheSameId) {
  Rig rig(test::CanConfigFromYaml(R"(
can:
  loop_rate_hz: 500
  buses: {a: {interface: can0, bitrate_bps: 1000000}}
  motors:
    wheel: {protocol: lk_tech, model: MF9025, bus: a, motor_id: 1, direction: 1,
            torque_constant_nm_per_a: 1.0, amps_per_lsb: 0.008056640625, iq_limit_raw: 2000,
            torque_limit_nm: 10, watchdog_s: 0.01}
)"));
  struct Listener final : VirtualBusNode {
    void OnFrame(const CanFrame& f, std::int64_t now_ns) noexcept override {
      if (f.id == 0x141) last_ns = now_ns;
    }
    std::int64_t last_ns = INT64_MIN;
  } listener;
  VirtualBus* bus = rig.network.Find("a");
  bus->Attach(&listener);
  auto& lk = rig.Emulator("wheel");
  EXPECT_EQ(lk.command_arrival_ns(), INT64_MIN);
  rig.BringUp();
  auto [motor_bus, i] = rig.Motor("wheel");
  ASSERT_EQ(motor_bus->state(i).lifecycle, Lifecycle::kActive);
  bus->AdvanceTo(bus->now_ns() + 1'000'000);  // idle wire
  const std::int64_t sent_ns = bus->now_ns();
  ASSERT_EQ(motor_bus->SetTorque(i, 1.0), CommandStatus::kOk);
  (void)motor_bus->Cycle(sent_ns + 1'000'000);  // command out, reply in
  // Hand: one 8-byte standard frame on an idle 1 Mbit/s wire, then the 50 us reply latency and a
  // second frame time for the reply.
  const std::int64_t frame_ns = FrameBitsNominal(8) * 1000;
  EXPECT_EQ(lk.command_arrival_ns(), sent_ns + frame_ns);
  EXPECT_EQ(listener.last_ns, sent_ns + frame_ns + 50'000 + frame_ns);  // the reply, 0x141 too
  EXPECT_EQ(motor_bus->state(i).last_feedback_ns, listener.last_ns);
  bus->Detach(&listener);
}

TEST(MotorBus, CycleAndSetTorqueAllocateNothing) {
  Rig rig(LoadCanConfig("tests/drivers/data/rm_infantry_c620.yaml"));
  rig.BringUp();
  std::vector<std::pair<MotorBus*, std::size_t>> motors;
  for (const char* name : kAll) motors.push_back(rig.Motor(name));
  std::uint64_t frames = 0;
  testing::AllocationScope scope;
  for (int k = 0; k < 50; ++k) {
    for (auto& [b, i] : motors) (void)b->SetTorque(i, 0.01 * k);
    for (std::size_t b = 0; b < rig.buses.size(); ++b) {
      const std::int64_t start = rig.ports[b]->NowNs();
      const CycleReport r = rig.buses[b]->Cycle(start + 1'600'000);
      frames += static_cast<std::uint64_t>(r.frames_received);
      rig.network.bus(b).AdvanceTo(start + 2'000'000);
    }
  }
  // The command-timeout path (no SetTorque for 10 cycles: limp frames) and stamped commands.
  for (int k = 0; k < 10; ++k) rig.Cycle();
  for (auto& [b, i] : motors) (void)b->SetTorque(i, 0.1, 0);
  rig.Cycle();
  EXPECT_EQ(scope.count(), 0u);
  // Per cycle and bus: 2 DM replies + 2 C620 frames.
  EXPECT_EQ(frames, 50u * 2u * 4u);
  EXPECT_TRUE(rig.State("left_hip_front").command_timed_out);
}

TEST(MotorBus, LateRegisterRepliesAreNeverMotorState) {
  // Replies arrive after the Cycle() deadline (1.6 ms of 2 ms): each register read is re-sent
  // before its reply is seen, so it is answered twice; the duplicate of the last read (TMAX
  // 10.0f = 00 00 20 41 -> D1..D2 = 00 33) would decode as a disabled motor 1 at
  // 51 * 25 / 65535 - 12.5 = -12.48 rad. The shafts are at 0.
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  for (const char* bus : {"left", "right"}) rig.network.Find(bus)->SetFaults({0, 0, 0, 1'700'000});
  for (auto& b : rig.buses) b->ConfigureAll();
  for (int k = 0; k < 30; ++k) {
    rig.Cycle();
    for (const char* name : kAll) {
      const MotorState& s = rig.State(name);
      if (s.freshness != Freshness::kFresh) continue;
      EXPECT_NEAR(s.position_rad, 0.0, 0.01) << name << " cycle " << k;
      EXPECT_NEAR(s.velocity_radps, 0.0, 0.05) << name << " cycle " << k;
      EXPECT_NEAR(s.torque_nm, 0.0, 0.01) << name << " cycle " << k;
    }
  }
  for (const char* name : kAll) {
    auto [b, i] = rig.Motor(name);
    EXPECT_TRUE(b->limits_verified(i)) << name;
    EXPECT_EQ(b->state(i).freshness, Freshness::kFresh) << name;
  }
  EXPECT_GT(rig.buses[0]->stats().unsolicited_register_replies, 0u)
      << "the scenario must produce duplicate replies";
}

TEST(MotorBus, CommandTimeoutMakesTheMotorsLimp) {
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  ASSERT_DOUBLE_EQ(rig.config.command_timeout_s, 0.008) << "default: 4 periods of 500 Hz";
  rig.BringUp();
  auto [lb, li] = rig.Motor("left_hip_front");
  auto [wb, wi] = rig.Motor("left_wheel");
  auto& hip = rig.Emulator("left_hip_front");
  const double lsb = 20.0 / 4095.0;  // MIT torque LSB over +-10 N*m
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(lb->SetTorque(li, 2.0), CommandStatus::kOk);
    ASSERT_EQ(wb->SetTorque(wi, 0.5), CommandStatus::kOk);
    rig.Cycle();
  }
  EXPECT_NEAR(hip.applied_torque_nm(), 2.0, lsb);
  EXPECT_FALSE(lb->state(li).command_timed_out);
  // The controller stalls: the last command ages. 8 ms = 4 periods: still sent at the 4th
  // cycle after it (age exactly 8 ms at send time), zero torque from the 5th.
  int cycles = 0;
  // Zero torque reads -0.0024 N*m: the MIT truncation bias of half an LSB (reference 7).
  while (std::abs(hip.applied_torque_nm()) > lsb && cycles < 20) {
    rig.Cycle();
    ++cycles;
  }
  EXPECT_EQ(cycles, 5);
  EXPECT_NEAR(rig.Emulator("left_wheel").applied_torque_nm(), 0.0, lsb);
  EXPECT_TRUE(lb->state(li).command_timed_out);
  EXPECT_EQ(lb->state(li).command_timeouts, 1u);
  EXPECT_EQ(lb->state(li).lifecycle, Lifecycle::kActive) << "limp, not disabled";
  EXPECT_EQ(lb->state(li).freshness, Freshness::kFresh);
  // A fresh command brings the torque back at once.
  ASSERT_EQ(lb->SetTorque(li, 2.0), CommandStatus::kOk);
  rig.Cycle();
  EXPECT_NEAR(hip.applied_torque_nm(), 2.0, lsb);
  EXPECT_FALSE(lb->state(li).command_timed_out);
  // A command stamped by the controller 20 ms ago is already too old when handed over.
  ASSERT_EQ(lb->SetTorque(li, 2.0, rig.ports[0]->NowNs() - 20'000'000), CommandStatus::kOk);
  rig.Cycle();
  EXPECT_NEAR(hip.applied_torque_nm(), 0.0, lsb);
  EXPECT_EQ(lb->state(li).command_timeouts, 2u);
}

TEST(MotorBus, DjiAndLkCommandsTimeOutToo) {
  {
    // C620 wheels: the former rm_infantry layout (config/rm_infantry.yaml now drives MF9025s; the
    // cast below was undefined behaviour on an LK emulator since that change).
    Rig rig(LoadCanConfig("tests/drivers/data/rm_infantry_c620.yaml"));
    rig.BringUp();
    auto [wb, wi] = rig.Motor("left_wheel");
    ASSERT_EQ(wb->SetTorque(wi, 3.0), CommandStatus::kOk);
    rig.Cycle();
    auto& c620 = static_cast<C620Emulator&>(rig.Emulator("left_wheel"));
    ASSERT_EQ(c620.config().protocol, Protocol::kDjiC620);
    EXPECT_EQ(c620.current_raw(), 8192);  // 3 N*m / 0.3 N*m/A = 10 A = 8192 raw
    rig.CycleN(6);
    EXPECT_EQ(c620.current_raw(), 0);
    EXPECT_TRUE(wb->state(wi).command_timed_out);
  }
  {
    Rig rig(LoadCanConfig("config/rm_infantry.yaml"));  // MF9025 wheels (LK)
    rig.BringUp();
    auto [wb, wi] = rig.Motor("left_wheel");
    ASSERT_EQ(wb->SetTorque(wi, 3.0), CommandStatus::kOk);
    rig.Cycle();
    MotorEmulator& lk = rig.Emulator("left_wheel");
    ASSERT_EQ(lk.config().protocol, Protocol::kLkTech);
    // Hand: 3 N*m / 0.635 N*m/A / (33/4096 A) = 586.4 -> 586 raw -> 2.998 N*m.
    EXPECT_NEAR(lk.applied_torque_nm(), 586 * 33.0 / 4096.0 * 0.635, 1e-12);
    rig.CycleN(6);
    EXPECT_EQ(lk.applied_torque_nm(), 0.0);
    EXPECT_TRUE(wb->state(wi).command_timed_out);
  }
}

// A transport that always has another frame (a babbling node, a feedback flood) and whose
// clock moves 10 us per call; it ignores the deadline, as the SocketCAN transport once did.
class FloodTransport final : public CanTransport {
 public:
  SendStatus Send(const CanFrame&) noexcept override { return SendStatus::kOk; }
  ReceiveStatus Receive(std::int64_t, CanFrame* frame) noexcept override {
    return TryReceive(frame);
  }
  ReceiveStatus TryReceive(CanFrame* frame) noexcept override {
    now_ns_ += 10'000;
    if (++calls_ > 100'000) return ReceiveStatus::kTimeout;  // a bound for the failing case
    *frame = CanFrame{};
    frame->id = 0x555;
    frame->dlc = 8;
    return ReceiveStatus::kFrame;
  }
  [[nodiscard]] std::int64_t NowNs() const noexcept override { return now_ns_; }
  [[nodiscard]] const TransportStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] BusState bus_state() const noexcept override { return BusState::kErrorActive; }
  [[nodiscard]] std::string_view name() const noexcept override { return "flood"; }
  std::int64_t now_ns_ = 0;
  int calls_ = 0;
  TransportStats stats_;
};

TEST(MotorBus, CycleEndsAtItsDeadlineUnderAFlood) {
  const CanConfig c = LoadCanConfig("config/dm_balance.yaml");
  FloodTransport flood;
  MotorBus bus("left", c.MotorsOnBus("left"), &flood);
  bus.ConfigureAll();
  testing::AllocationScope scope;
  const CycleReport r = bus.Cycle(1'000'000);  // 1 ms from t = 0
  EXPECT_EQ(scope.count(), 0u);
  // 10 us per frame: at most 100 frames fit before the 1 ms deadline.
  EXPECT_LE(r.frames_received, 100);
  EXPECT_GE(r.frames_received, 99);
  EXPECT_LE(flood.now_ns_, 1'010'000);
  // Called late (deadline already passed): a bounded drain, 4 per motor + 8 = 20 frames.
  const CycleReport late = bus.Cycle(0);
  EXPECT_EQ(late.frames_received, 20);
}

TEST(MotorBus, LateCycleStillDecodesWhatHasArrived) {
  // An overrun loop calls Cycle() with a deadline already passed: the replies queued since the
  // last cycle are decoded (bounded), instead of being left to go stale and overflow the queue.
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  const std::uint64_t before = rig.State("left_hip_front").feedback_frames;
  VirtualBus* left = rig.network.Find("left");
  (void)rig.buses[0]->Cycle(left->now_ns());    // sends, receives nothing yet: deadline = now
  left->AdvanceTo(left->now_ns() + 1'000'000);  // the three replies arrive and are queued
  ASSERT_EQ(rig.ports[0]->rx_pending(), 3u);
  const CycleReport r = rig.buses[0]->Cycle(left->now_ns() - 1);
  EXPECT_EQ(r.frames_received, 3);
  EXPECT_EQ(rig.State("left_hip_front").feedback_frames, before + 1);
  EXPECT_EQ(rig.State("left_hip_front").freshness, Freshness::kFresh);
}

TEST(MotorBus, EmulatorTakesFfx8ForAnMitCommand) {
  // FF x 8 = p, v, kp, kd, t at their maxima (a legal MIT command); it is not FF x 7 + code.
  Rig rig(LoadCanConfig("config/dm_balance.yaml"));
  rig.BringUp();
  auto& dm = static_cast<DmMotorEmulator&>(rig.Emulator("left_hip_front"));
  ASSERT_EQ(dm.status(), DmStatus::kEnabled);
  CanFrame f;
  f.id = 0x01;
  f.dlc = 8;
  f.data.fill(0xFF);
  VirtualBus* left = rig.network.Find("left");
  ASSERT_EQ(left->Transmit(f, nullptr), SendStatus::kOk);
  left->AdvanceTo(left->now_ns() + 1'000'000);
  EXPECT_EQ(dm.status(), DmStatus::kEnabled);
  // Code 4095 of 4095 decodes to exactly the maximum (DmUintToFloat: 4095 * 20 / 4095 - 10).
  EXPECT_DOUBLE_EQ(dm.last_command().torque_nm, 10.0);
  EXPECT_DOUBLE_EQ(dm.last_command().kp_nm_per_rad, kDmKpMax);
  EXPECT_DOUBLE_EQ(dm.last_command().position_rad, 12.5);
}

TEST(MotorBus, RejectsMotorOfAnotherBus) {
  const CanConfig c = LoadCanConfig("config/dm_balance.yaml");
  VirtualBus bus("left", 1e6);
  VirtualCanPort& port = bus.AddPort("p");
  EXPECT_THROW(MotorBus("left", c.motors, &port), std::invalid_argument);
  EXPECT_THROW(MotorBus("left", c.MotorsOnBus("left"), nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace wheelleg::drivers
