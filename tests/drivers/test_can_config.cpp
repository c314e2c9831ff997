// The can: section: presets load, bus loads by hand calculation, bad values rejected with
// messages naming file, key, value and problem.
#include <gtest/gtest.h>

#include <string>

#include "drivers_test_rig.hpp"

namespace wheelleg::drivers {
namespace {

using test::CanConfigFromYaml;
using test::LoadCanConfig;

TEST(CanConfig, PresetsLoad) {
  const CanConfig dm = LoadCanConfig("config/dm_balance.yaml");
  EXPECT_EQ(dm.loop_rate_hz, 500.0);
  ASSERT_EQ(dm.buses.size(), 2u);
  ASSERT_EQ(dm.motors.size(), 6u);
  const MotorConfig* m = dm.FindMotor("left_hip_front");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->protocol, Protocol::kDmMit);
  EXPECT_EQ(m->command_id, 0x01u);
  EXPECT_EQ(m->feedback_id, 0x11u);
  EXPECT_EQ(m->dm_limits.torque_max_nm, 10.0);
  EXPECT_EQ(dm.FindMotor("right_wheel")->direction, -1.0);
  const CanConfig rm = LoadCanConfig("tests/drivers/data/rm_infantry_c620.yaml");
  const MotorConfig* w = rm.FindMotor("left_wheel");
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->protocol, Protocol::kDjiC620);
  EXPECT_EQ(w->command_id, 0x200u);
  EXPECT_EQ(w->feedback_id, 0x201u);
  EXPECT_NEAR(w->gear_ratio, 3591.0 / 187.0, 1e-12);
}

TEST(CanConfig, PresetBusLoadsByHand) {
  // dm_balance, per bus: 3 DM motors x (command + reply) x 500 Hz = 3000 frames/s;
  // nominal 3000 x 111 bit / 1 Mbit/s = 33.3 %, worst case 3000 x 135 / 1e6 = 40.5 %.
  for (const auto& l : LoadCanConfig("config/dm_balance.yaml").ComputeBusLoads()) {
    EXPECT_DOUBLE_EQ(l.frames_per_s, 3000.0);
    EXPECT_NEAR(l.load_nominal, 0.333, 1e-12);
    EXPECT_NEAR(l.load_worst_case, 0.405, 1e-12);
  }
  // rm_infantry_c620 (the former rm_infantry bus), per bus: 2 DM x 2 x 500 = 2000, one 0x200 group
  // frame x 500, C620 feedback 1000/s: 3500 frames/s -> 38.85 % nominal, 47.25 % worst case.
  for (const auto& l :
       LoadCanConfig("tests/drivers/data/rm_infantry_c620.yaml").ComputeBusLoads()) {
    EXPECT_DOUBLE_EQ(l.frames_per_s, 3500.0);
    EXPECT_DOUBLE_EQ(l.tx_frames_per_s, 1500.0);
    EXPECT_NEAR(l.load_nominal, 0.3885, 1e-12);
    EXPECT_NEAR(l.load_worst_case, 0.4725, 1e-12);
  }
}

TEST(CanConfig, FrameBitsMatchReference) {
  // Reference 5.9: 8-byte standard frame ~111 bits incl. IFS, up to ~135 with worst-case stuffing.
  EXPECT_EQ(FrameBitsNominal(8), 111);
  EXPECT_EQ(FrameBitsWorstCase(8), 135);
}

std::string FourDmOneBus(double rate_hz) {
  std::string y = "can:\n  loop_rate_hz: " + std::to_string(rate_hz) +
                  "\n  buses: {a: {interface: can0, bitrate_bps: 1000000}}\n  motors:\n";
  for (int i = 1; i <= 4; ++i) {
    y += "    m" + std::to_string(i) +
         ": {protocol: dm_mit, model: DM-J4310-2EC, bus: a, can_id: " + std::to_string(i) +
         ", master_id: " + std::to_string(0x10 + i) +
         ", direction: 1, torque_limit_nm: 3, watchdog_s: 0.01, comm_timeout_s: 0.1, "
         "position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}\n";
  }
  return y;
}

TEST(CanConfig, FourDmJointsAt1kHzOnOneBusAreRejected) {
  // Reference 5.9: 4 DM joints at 1 kHz = 8 frames/ms = 89..108 % of a 1 Mbit/s bus.
  try {
    (void)CanConfigFromYaml(FourDmOneBus(1000));
    FAIL() << "overloaded bus accepted";
  } catch (const common::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("test.yaml"), std::string::npos) << msg;
    EXPECT_NE(msg.find("can.loop_rate_hz"), std::string::npos) << msg;
    EXPECT_NE(msg.find("bus 'a'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("8000 frames/s"), std::string::npos) << msg;
    EXPECT_NE(msg.find("108 %"), std::string::npos) << msg;
    EXPECT_NE(msg.find("80 %"), std::string::npos) << msg;
  }
  // 500 Hz: 4000 frames/s = 54 % worst case: accepted.
  EXPECT_NO_THROW((void)CanConfigFromYaml(FourDmOneBus(500)));
  // The unchecked parse (for `can budget`) reports instead of throwing.
  const CanConfig c = CanConfig::FromConfigUnchecked(
      common::ConfigSection::FromString(FourDmOneBus(1000), "t").Section("can"));
  EXPECT_NEAR(c.ComputeBusLoads()[0].load_worst_case, 1.08, 1e-12);
}

// Replaces `from` with `to` in the 4-motor config and expects a ConfigError mentioning all of
// `needles`.
void ExpectRejected(const std::string& from, const std::string& to,
                    const std::vector<std::string>& needles) {
  std::string y = FourDmOneBus(500);
  const auto pos = y.find(from);
  ASSERT_NE(pos, std::string::npos) << from;
  y.replace(pos, from.size(), to);
  try {
    (void)CanConfigFromYaml(y);
    ADD_FAILURE() << "accepted: " << to;
  } catch (const common::ConfigError& e) {
    for (const auto& n : needles)
      EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << e.what();
  }
}

TEST(CanConfig, BadValuesNameKeyAndProblem) {
  ExpectRejected("direction: 1", "direction: 0.5", {"can.motors.m1.direction", "0.5", "1 or -1"});
  ExpectRejected("protocol: dm_mit", "protocol: canopen", {"can.motors.m1.protocol", "canopen"});
  ExpectRejected("bus: a,", "bus: b,", {"can.motors.m1.bus", "no such bus"});
  ExpectRejected("master_id: 17", "master_id: 1", {"can.motors.m1.master_id", "differ"});
  ExpectRejected("master_id: 18", "master_id: 17",
                 {"can.motors.m2.master_id", "already used by motor 'm1'"});
  ExpectRejected("can_id: 2,", "can_id: 17,", {"can.motors.m2.can_id", "already used"});
  ExpectRejected("torque_limit_nm: 3,", "torque_limit_nm: 30,",
                 {"can.motors.m1.torque_limit_nm", "30"});
  ExpectRejected("watchdog_s: 0.01,", "watchdog_s: 0,", {"can.motors.m1.watchdog_s"});
  ExpectRejected("model: DM-J4310-2EC", "model: DM-X", {"can.motors.m1.model", "DM-X"});
  ExpectRejected("comm_timeout_s: 0.1,", "comm_timeout_s: 0.1, colour: red,",
                 {"can.motors.m1.colour"});
  ExpectRejected("bitrate_bps: 1000000", "bitrate_bps: 2000000",
                 {"can.buses.a.bitrate_bps", "2000000"});
  ExpectRejected("can_id: 1,", "can_id: 2047,", {"can.motors.m1.can_id"});
}

TEST(CanConfig, TimeoutsMustSpanTwoLoopPeriods) {
  // 500 Hz: one period 2 ms, two 4 ms. A 3 ms watchdog would trip after a single late reply;
  // the 1 ms of the review would never see a motor fresh.
  ExpectRejected("watchdog_s: 0.01,", "watchdog_s: 0.001,",
                 {"can.motors.m1.watchdog_s", "0.001", "2 periods of loop_rate_hz", "0.004 s"});
  ExpectRejected("watchdog_s: 0.01,", "watchdog_s: 0.003,", {"can.motors.m1.watchdog_s"});
  ExpectRejected("comm_timeout_s: 0.1,", "comm_timeout_s: 0.001,",
                 {"can.motors.m1.comm_timeout_s", "0.004 s"});
  ExpectRejected("loop_rate_hz: 500.000000", "loop_rate_hz: 500\n  command_timeout_s: 0.002",
                 {"can.command_timeout_s", "0.002", "0.004 s"});
  std::string y = FourDmOneBus(500);
  EXPECT_NO_THROW((void)CanConfigFromYaml(y));
  y.replace(y.find("comm_timeout_s: 0.1,"), 20, "comm_timeout_s: 0,");  // 0 = motor watchdog off
  EXPECT_NO_THROW((void)CanConfigFromYaml(y));
  const std::string rate = "loop_rate_hz: 500.000000";  // FourDmOneBus uses std::to_string
  y.replace(y.find(rate), rate.size(), "loop_rate_hz: 500\n  command_timeout_s: 0.05");
  const CanConfig c = CanConfigFromYaml(y);
  EXPECT_DOUBLE_EQ(c.command_timeout_s, 0.05);
  for (const auto& m : c.motors) EXPECT_DOUBLE_EQ(m.command_timeout_s, 0.05) << m.name;
  // Default: 4 loop periods.
  EXPECT_DOUBLE_EQ(CanConfigFromYaml(FourDmOneBus(500)).motors[0].command_timeout_s, 0.008);
}

TEST(CanConfig, DjiEscIdsMustBeUniquePerBus) {
  const std::string y = R"(
can:
  loop_rate_hz: 500
  buses: {a: {interface: can0, bitrate_bps: 1000000}}
  motors:
    w1: {protocol: dji_c620, model: M3508, bus: a, esc_id: 1, direction: 1, gear_ratio: 19.2,
         torque_constant_nm_per_a: 0.3, torque_limit_nm: 5, watchdog_s: 0.01}
    w2: {protocol: dji_c620, model: M3508, bus: a, esc_id: 1, direction: 1, gear_ratio: 19.2,
         torque_constant_nm_per_a: 0.3, torque_limit_nm: 5, watchdog_s: 0.01}
)";
  EXPECT_THROW((void)CanConfigFromYaml(y), common::ConfigError);
  std::string ok = y;
  ok.replace(ok.rfind("esc_id: 1"), 9, "esc_id: 2");
  const CanConfig c = CanConfigFromYaml(ok);
  // Two ESCs in one group frame: 1 x 500 group frames + 2 x 1000 feedback = 2500 frames/s.
  EXPECT_DOUBLE_EQ(c.ComputeBusLoads()[0].frames_per_s, 2500.0);
}

TEST(CanConfig, DmFeedbackIdCollidingWithDjiFeedbackIsRejected) {
  const std::string y = R"(
can:
  loop_rate_hz: 500
  buses: {a: {interface: can0, bitrate_bps: 1000000}}
  motors:
    w1: {protocol: dji_c620, model: M3508, bus: a, esc_id: 1, direction: 1, gear_ratio: 19.2,
         torque_constant_nm_per_a: 0.3, torque_limit_nm: 5, watchdog_s: 0.01}
    h1: {protocol: dm_mit, model: DM-J8009-2EC, bus: a, can_id: 1, master_id: 0x201, direction: 1,
         torque_limit_nm: 20, watchdog_s: 0.01, comm_timeout_s: 0.1, position_max_rad: 12.5,
         velocity_max_radps: 45, torque_max_nm: 54}
)";
  try {
    (void)CanConfigFromYaml(y);
    FAIL();
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("0x201"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("w1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wheelleg::drivers
