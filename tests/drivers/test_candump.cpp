// candump log parsing and the config-aware frame decoder behind `wheelleg can decode`.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "drivers_test_rig.hpp"
#include "wheelleg/drivers/candump_log.hpp"
#include "wheelleg/drivers/dm_codec.hpp"

namespace wheelleg::drivers {
namespace {

double Field(const DecodedFrame& d, const std::string& key) {
  for (const auto& [k, v] : d.fields) {
    if (k == key) return v;
  }
  ADD_FAILURE() << "no field " << key << " in kind " << d.kind;
  return 0;
}

TEST(CandumpLog, ParsesTheIssueExample) {
  std::string err;
  const auto f = ParseCandumpLine("(1700000000.000000) can0 201#1FFF03E800002800", &err);
  ASSERT_TRUE(f) << err;
  EXPECT_DOUBLE_EQ(f->time_s, 1700000000.0);
  EXPECT_EQ(f->interface, "can0");
  EXPECT_EQ(f->frame.id, 0x201u);
  EXPECT_EQ(f->frame.dlc, 8);
  EXPECT_EQ(f->frame.data[2], 0x03);
  EXPECT_EQ(f->frame.data[3], 0xE8);
  // candump -L appends nothing; candump -l of newer can-utils may append " R"/" T": ignored.
  ASSERT_TRUE(ParseCandumpLine("(1.5) vcan1 7FF#0100332100000000 T", &err)) << err;
  const auto ext = ParseCandumpLine("(2.0) can0 017FFF7F#0011", &err);
  ASSERT_TRUE(ext) << err;
  EXPECT_TRUE(ext->frame.extended);
  EXPECT_EQ(ext->frame.id, 0x017FFF7Fu);
  EXPECT_EQ(ext->frame.dlc, 2);
  const auto rtr = ParseCandumpLine("(2.0) can0 123#R", &err);
  ASSERT_TRUE(rtr) << err;
  EXPECT_TRUE(rtr->frame.remote);
  const auto errf = ParseCandumpLine("(2.0) can0 20000040#0000000000000000", &err);
  ASSERT_TRUE(errf) << err;
  EXPECT_TRUE(errf->frame.error);
  EXPECT_EQ(errf->frame.id, 0x40u);
}

TEST(CandumpLog, MalformedLinesSayWhatIsWrong) {
  const std::pair<const char*, const char*> cases[] = {
      {"can0 201#00", "(seconds.micros)"},
      {"(abc) can0 201#00", "not a number"},
      {"(1.0) can0 201-00", "no '#'"},
      {"(1.0) can0 2011#00", "3 (standard) or 8 (extended)"},
      {"(1.0) can0 801#00", "above 0x7FF"},
      {"(1.0) can0 201#0", "odd number"},
      {"(1.0) can0 201#001122334455667788", "longer than 8 bytes"},
      {"(1.0) can0 201#zz", "not hex"},
      {"(1.0) can0 201##0112233", "CAN FD"},
      {"(1.0)", "missing interface"},
      // Text after the frame was once ignored (anything after the first blank).
      {"(1.0) can0 201#00 garbage", "unexpected text 'garbage'"},
      {"(1.0) can0 201#00 R T", "unexpected text 'R T'"},
  };
  for (const auto& [line, needle] : cases) {
    std::string err;
    EXPECT_FALSE(ParseCandumpLine(line, &err)) << line;
    EXPECT_NE(err.find(needle), std::string::npos) << line << " -> " << err;
  }
}

TEST(FrameDecoder, ErrorFrameKeepsEveryClass) {
  // Bus-off + controller (tx passive): both must survive (a JSON object keeps one value per key).
  FrameDecoder decoder(test::LoadCanConfig("config/dm_balance.yaml"));
  CanFrame f;
  f.error = true;
  f.id = can_error::kBusOff | can_error::kController | can_error::kRestarted;
  f.dlc = 8;
  f.data[1] = can_error::kCtrlTxPassive;
  const DecodedFrame d = decoder.Decode("can0", f);
  EXPECT_EQ(d.kind, "error_frame");
  ASSERT_EQ(d.labels.size(), 2u);
  EXPECT_EQ(d.labels[0],
            (std::pair<std::string, std::string>{"error", "controller,bus_off,restarted"}));
  EXPECT_EQ(d.labels[1], (std::pair<std::string, std::string>{"controller", "tx_passive"}));
}

TEST(FrameDecoder, DecodesConfiguredMotorsInSiUnits) {
  FrameDecoder dec(test::LoadCanConfig("tests/drivers/data/rm_infantry_c620.yaml"));
  CanFrame f;
  f.id = 0x201;
  f.dlc = 8;
  f.data = {0x1F, 0xFF, 0x01, 0xF4, 0xFC, 0x18, 0x28, 0x00};  // reference section 7 DJI vector
  DecodedFrame d = dec.Decode("can0", f);
  EXPECT_EQ(d.bus, "left");
  EXPECT_EQ(d.motor, "left_wheel");
  EXPECT_EQ(d.kind, "dji_feedback");
  // 500 rpm rotor -> 500 * 2 pi / 60 / (3591/187) = 2.7266 rad/s at the output.
  EXPECT_NEAR(Field(d, "velocity_radps"), 2.72662, 1e-5);
  // -1000 raw = -1.2207 A -> x 0.3 N*m/A = -0.36621 N*m.
  EXPECT_NEAR(Field(d, "torque_nm"), -0.366211, 1e-6);
  EXPECT_EQ(Field(d, "temperature_c"), 40.0);
  // Same frame on the right bus: mirrored motor.
  d = dec.Decode("can1", f);
  EXPECT_EQ(d.motor, "right_wheel");
  EXPECT_NEAR(Field(d, "velocity_radps"), -2.72662, 1e-5);

  // DM feedback of the reference (id 1, MST_ID 0x11) with DM8009 limits {12.5, 45, 54}:
  // t = 2048 * 108 / 4095 - 54 = 0.013187 N*m.
  f.id = 0x11;
  f.data = {0x11, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20};
  d = dec.Decode("can0", f);
  EXPECT_EQ(d.kind, "dm_feedback");
  EXPECT_EQ(d.motor, "left_hip_front");
  EXPECT_NEAR(Field(d, "torque_nm"), 0.013187, 1e-6);
  ASSERT_EQ(d.labels.size(), 1u);
  EXPECT_EQ(d.labels[0].second, "enabled");

  // DJI group command 0x200: left_wheel in slot 0 (+10 A -> 3 N*m).
  f.id = 0x200;
  f.data = {0x20, 0x00, 0xFC, 0xCD, 0x00, 0x00, 0x40, 0x00};
  d = dec.Decode("can0", f);
  EXPECT_EQ(d.kind, "dji_command");
  EXPECT_NEAR(Field(d, "left_wheel.torque_nm"), 3.0, 1e-12);

  f.id = 0x001;
  f.data = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC};
  EXPECT_EQ(dec.Decode("can0", f).kind, "dm_enable");
  EXPECT_EQ(dec.bad_frames(), 0u);
}

// `can decode` shows DM positions as MotorBus sees them: multi-turn, unwrapped per motor (the
// firmware wraps the feedback position into [-PMAX, PMAX]). Two dm_balance hub wheels (PMAX
// 12.5 rad, right one mirrored) turn 6 turns out and back, their frames interleaved; the
// decoded joint positions follow the shaft (hand model: direction * shaft + zero offset).
TEST(FrameDecoder, DmFeedbackPositionsAreUnwrappedPerMotorAsMotorBusDoes) {
  const CanConfig can = test::LoadCanConfig("config/dm_balance.yaml");
  FrameDecoder dec(can);
  const MotorConfig& left = *can.FindMotor("left_wheel");
  const MotorConfig& right = *can.FindMotor("right_wheel");
  const double pmax = left.dm_limits.position_max_rad;
  ASSERT_EQ(pmax, 12.5);
  ASSERT_EQ(right.direction, -1.0);
  const double lsb = 2.0 * pmax / 65535.0;
  auto decode = [&](const MotorConfig& m, const char* interface, double shaft_rad) {
    // Firmware: wrapped into [-PMAX, PMAX) (hand), then 16 bits over +-PMAX.
    const double wrapped = shaft_rad - 2.0 * pmax * std::floor((shaft_rad + pmax) / (2.0 * pmax));
    CanFrame f;
    EXPECT_EQ(EncodeDmFeedback(m.feedback_id, m.command_id, DmStatus::kEnabled, m.dm_limits,
                               wrapped, 0.0, 0.0, 30.0, 30.0, &f),
              EncodeStatus::kOk);
    const DecodedFrame d = dec.Decode(interface, f);
    EXPECT_EQ(d.kind, "dm_feedback");
    EXPECT_EQ(d.motor, m.name);
    return Field(d, "position_rad");
  };
  const double turns6 = 6.0 * 2.0 * std::numbers::pi;  // 37.7 rad: three wraps of 25 rad
  const int steps = 300;                               // 0.126 rad per sample
  double worst = 0.0;
  for (int k = 0; k <= 2 * steps; ++k) {
    const double shaft = k <= steps ? turns6 * k / steps : turns6 * (2 * steps - k) / steps;
    const double l = decode(left, "can0", shaft);
    const double r = decode(right, "can1", -0.5 * shaft);  // the other wheel, its own wraps
    worst = std::max(worst, std::abs(l - (left.direction * shaft + left.zero_offset_rad)));
    worst = std::max(worst, std::abs(r - (right.direction * -0.5 * shaft + right.zero_offset_rad)));
  }
  EXPECT_LT(worst, 1.01 * lsb);  // within one LSB everywhere, 6 turns out and back
}

TEST(FrameDecoder, UnknownAndBadFramesAreCounted) {
  FrameDecoder dec(test::LoadCanConfig("config/dm_balance.yaml"));
  CanFrame f;
  f.id = 0x555;
  f.dlc = 8;
  DecodedFrame d = dec.Decode("can0", f);
  EXPECT_EQ(d.kind, "unknown_id");
  EXPECT_NE(d.problem.find("0x555"), std::string::npos);
  f.id = 0x11;
  f.dlc = 5;
  d = dec.Decode("can0", f);
  EXPECT_EQ(d.kind, "invalid");
  EXPECT_EQ(d.problem, "wrong_length");
  d = dec.Decode("can7", f);
  EXPECT_EQ(d.kind, "unknown_bus");
  f.dlc = 8;
  f.data = {0x15, 0, 0, 0, 0, 0, 0, 0};  // nibble says motor 5 on motor 1's MST_ID
  d = dec.Decode("can0", f);
  EXPECT_EQ(d.kind, "invalid");
  EXPECT_NE(d.problem.find("id nibble 5"), std::string::npos) << d.problem;
  EXPECT_EQ(dec.bad_frames(), 4u);
}

}  // namespace
}  // namespace wheelleg::drivers
