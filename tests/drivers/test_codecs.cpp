// Codec tests: golden frames from shared/reference/motor-can-protocols.md section 7 (the
// reference's independently computed vectors), hand calculations written out, full-range round
// trips at fixed-seed samples, clamping, wrap-around and saturation, bad frames, no allocation.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "wheelleg/drivers/dji_codec.hpp"
#include "wheelleg/drivers/dm_codec.hpp"
#include "wheelleg/drivers/lk_codec.hpp"

namespace wheelleg::drivers {
namespace {

using Bytes = std::array<std::uint8_t, 8>;

CanFrame Frame(std::uint32_t id, Bytes data, std::uint8_t dlc = 8) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  f.data = data;
  return f;
}

const DmLimits kJ4310{12.5, 30.0, 10.0};  // reference 1.3: official damiao.h DM4310 {12.5, 30, 10}

// ---------------------------------------------------------------------------- DM --

TEST(DmCodec, GoldenAllZeroMitCommand) {
  // Reference section 7: "DM MIT all-zero (slave ID 0x01) 0x001 7F FF 7F F0 00 00 07 FF".
  CanFrame f;
  EXPECT_EQ(EncodeDmMit(0x001, kJ4310, DmMitCommand{}, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x001u);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data, (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF}));
}

TEST(DmCodec, GoldenMitCommandWithGains) {
  // Reference section 7: p = 1 rad, v = 0, kp = 20, kd = 1, t = 0.5 N*m -> 8A 3C 7F F0 A3 33 38 65.
  // Hand derivation (reference): p (1+12.5)/25*65535 = 35388.9 -> 0x8A3C; v 2047 = 0x7FF;
  // kp 20/500*4095 = 163.8 -> 0x0A3; kd 1/5*4095 = 819 = 0x333; t 10.5/20*4095 = 2149.9 -> 0x865.
  CanFrame f;
  const DmMitCommand cmd{1.0, 0.0, 20.0, 1.0, 0.5};
  EXPECT_EQ(EncodeDmMit(0x001, kJ4310, cmd, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data, (Bytes{0x8A, 0x3C, 0x7F, 0xF0, 0xA3, 0x33, 0x38, 0x65}));
}

TEST(DmCodec, GoldenSpecialFrames) {
  // Reference 0.1 / section 7: enable FF FF FF FF FF FF FF FC; disable FD; zero FE; clear FB.
  CanFrame f;
  EXPECT_EQ(EncodeDmSpecial(0x001, DmSpecial::kEnable, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data, (Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC}));
  EXPECT_EQ(EncodeDmSpecial(0x002, DmSpecial::kDisable, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x002u);
  EXPECT_EQ(f.data[7], 0xFD);
  EXPECT_EQ(EncodeDmSpecial(0x002, DmSpecial::kSaveZero, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data[7], 0xFE);
  EXPECT_EQ(EncodeDmSpecial(0x002, DmSpecial::kClearError, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data[7], 0xFB);
  EXPECT_EQ(EncodeDmSpecial(0x7FF, DmSpecial::kEnable, &f), EncodeStatus::kInvalidId);
  EXPECT_EQ(EncodeDmSpecial(0x800, DmSpecial::kEnable, &f), EncodeStatus::kInvalidId);
}

TEST(DmCodec, SpecialFramesAreExactlyFourCodes) {
  // FF x 8 is a legal MIT command: p, v, kp, kd and t all at their maxima (every field's
  // 2^bits - 1 code, reference 0.1 packing). Only FF x 7 + FB/FC/FD/FE are special.
  DmMitCommand max{12.5, 30.0, kDmKpMax, kDmKdMax, 10.0};
  CanFrame f;
  ASSERT_EQ(EncodeDmMit(0x001, kJ4310, max, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data, (Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}));
  DmSpecial code = DmSpecial::kEnable;
  EXPECT_FALSE(IsDmSpecial(f, &code));
  for (int last : {0x00, 0xFA, 0xFF}) {
    f.data[7] = static_cast<std::uint8_t>(last);
    EXPECT_FALSE(IsDmSpecial(f, &code)) << last;
  }
  const std::pair<std::uint8_t, DmSpecial> kCodes[] = {{0xFB, DmSpecial::kClearError},
                                                       {0xFC, DmSpecial::kEnable},
                                                       {0xFD, DmSpecial::kDisable},
                                                       {0xFE, DmSpecial::kSaveZero}};
  for (const auto& [last, expected] : kCodes) {
    f.data[7] = last;
    ASSERT_TRUE(IsDmSpecial(f, &code)) << int{last};
    EXPECT_EQ(code, expected);
  }
}

TEST(DmCodec, MitEncoderNeverSpellsASpecialFrame) {
  // t code 0xFFE with everything else at its maximum would read FF x 7 + FE ("save zero").
  // t = 0xFFE * 20 / 4095 - 10 (DmUintToFloat by hand) = 9.99511..., plus half an LSB so
  // truncation lands on 0xFFE.
  const double t = 0xFFE * 20.0 / 4095.0 - 10.0 + 0.5 * 20.0 / 4095.0;
  CanFrame f;
  const EncodeStatus s = EncodeDmMit(0x001, kJ4310, {12.5, 30.0, kDmKpMax, kDmKdMax, t}, &f);
  EXPECT_EQ(s, EncodeStatus::kClamped);
  DmSpecial code{};
  EXPECT_FALSE(IsDmSpecial(f, &code));
  // One position LSB lower (0xFFFE), everything else as commanded.
  EXPECT_EQ(f.data, (Bytes{0xFF, 0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFE}));
}

TEST(DmCodec, GoldenFeedbackDecode) {
  // Reference section 7: [11 80 00 80 08 00 1E 20] -> id 1, err 0x1, pos 0.00019 rad,
  // vel 0.0073 rad/s, tau 0.0024 N*m, T_MOS 30 degC, T_rotor 32 degC.
  // Hand: p = 32768*25/65535 - 12.5 = 1.9074e-4; v = 2048*60/4095 - 30 = 7.326e-3;
  // t = 2048*20/4095 - 10 = 2.442e-3.
  DmFeedback fb;
  ASSERT_EQ(
      DecodeDmFeedback(Frame(0x11, {0x11, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20}), kJ4310, &fb),
      DecodeStatus::kOk);
  EXPECT_EQ(fb.id_low_nibble, 1);
  EXPECT_EQ(fb.status, DmStatus::kEnabled);
  EXPECT_NEAR(fb.position_rad, 1.9074e-4, 1e-8);
  EXPECT_NEAR(fb.velocity_radps, 7.326e-3, 1e-6);
  EXPECT_NEAR(fb.torque_nm, 2.442e-3, 1e-6);
  EXPECT_EQ(fb.mos_temperature_c, 30.0);
  EXPECT_EQ(fb.rotor_temperature_c, 32.0);
}

TEST(DmCodec, ZeroCommandDecodesToReferenceTruncationBias) {
  // Reference section 7: the zero command decodes back to pos -0.000191, vel -0.00733,
  // tau -0.00244 (truncation bias). The command layout differs from the feedback layout, so
  // decode the fields with the mapping: p 0x7FFF, v 0x7FF, t 0x7FF.
  EXPECT_NEAR(DmUintToFloat(0x7FFF, -12.5, 12.5, 16), -0.000191, 1e-6);
  EXPECT_NEAR(DmUintToFloat(0x7FF, -30, 30, 12), -0.00733, 1e-5);
  EXPECT_NEAR(DmUintToFloat(0x7FF, -10, 10, 12), -0.00244, 1e-5);
}

TEST(DmCodec, LsbSizesMatchReference) {
  // Reference section 7: pos 0.000381 rad, vel 0.01465 rad/s, tau 0.00488 N*m, kp 0.1221,
  // kd 0.001221 per LSB.
  EXPECT_NEAR(DmUintToFloat(1, -12.5, 12.5, 16) - DmUintToFloat(0, -12.5, 12.5, 16), 0.000381,
              1e-6);
  EXPECT_NEAR(DmUintToFloat(1, -30, 30, 12) - DmUintToFloat(0, -30, 30, 12), 0.01465, 1e-5);
  EXPECT_NEAR(DmUintToFloat(1, -10, 10, 12) - DmUintToFloat(0, -10, 10, 12), 0.00488, 1e-5);
  EXPECT_NEAR(DmUintToFloat(1, 0, kDmKpMax, 12), 0.1221, 1e-4);
  EXPECT_NEAR(DmUintToFloat(1, 0, kDmKdMax, 12), 0.001221, 1e-6);
}

// Builds the feedback frame a DM motor would send for raw fields (test-side packer, written
// from the byte table in reference 1.4, independent of the decoder).
CanFrame DmFeedbackFrame(std::uint8_t status, std::uint8_t id, std::uint16_t p, std::uint16_t v,
                         std::uint16_t t) {
  return Frame(0x11,
               {static_cast<std::uint8_t>(status << 4 | id), static_cast<std::uint8_t>(p >> 8),
                static_cast<std::uint8_t>(p & 0xFF), static_cast<std::uint8_t>(v >> 4),
                static_cast<std::uint8_t>((v & 0xF) << 4 | t >> 8),
                static_cast<std::uint8_t>(t & 0xFF), 40, 41});
}

TEST(DmCodec, RoundTripOverFullRangeWithinOneLsb) {
  std::mt19937_64 rng(20240501);
  std::uniform_real_distribution<double> up(-12.5, 12.5), uv(-30, 30), ut(-10, 10);
  const double lsb_p = 25.0 / 65535, lsb_v = 60.0 / 4095, lsb_t = 20.0 / 4095;
  for (int i = 0; i < 2000; ++i) {
    const double p = up(rng), v = uv(rng), t = ut(rng);
    CanFrame cmd;
    ASSERT_EQ(EncodeDmMit(1, kJ4310, {p, v, 0, 0, t}, &cmd), EncodeStatus::kOk);
    // Move the packed command fields into a feedback frame and decode them.
    const std::uint16_t pu = static_cast<std::uint16_t>(cmd.data[0] << 8 | cmd.data[1]);
    const std::uint16_t vu = static_cast<std::uint16_t>(cmd.data[2] << 4 | cmd.data[3] >> 4);
    const std::uint16_t tu = static_cast<std::uint16_t>((cmd.data[6] & 0xF) << 8 | cmd.data[7]);
    DmFeedback fb;
    ASSERT_EQ(DecodeDmFeedback(DmFeedbackFrame(1, 1, pu, vu, tu), kJ4310, &fb), DecodeStatus::kOk);
    // Truncation: decoded value is at most one LSB below the input, never above.
    EXPECT_LE(fb.position_rad, p + 1e-12);
    EXPECT_GT(fb.position_rad, p - lsb_p - 1e-12);
    EXPECT_LE(fb.velocity_radps, v + 1e-12);
    EXPECT_GT(fb.velocity_radps, v - lsb_v - 1e-12);
    EXPECT_LE(fb.torque_nm, t + 1e-12);
    EXPECT_GT(fb.torque_nm, t - lsb_t - 1e-12);
  }
}

TEST(DmCodec, ClampsAtLimitsInsteadOfWrapping) {
  CanFrame f;
  // 11 N*m > TMAX 10: clamped to 0xFFF (an unclamped cast would wrap and invert the torque).
  EXPECT_EQ(EncodeDmMit(1, kJ4310, {0, 0, 0, 0, 11.0}, &f), EncodeStatus::kClamped);
  EXPECT_EQ((f.data[6] & 0xF) << 8 | f.data[7], 0xFFF);
  EXPECT_EQ(EncodeDmMit(1, kJ4310, {0, 0, 0, 0, -1e9}, &f), EncodeStatus::kClamped);
  EXPECT_EQ((f.data[6] & 0xF) << 8 | f.data[7], 0x000);
  EXPECT_EQ(EncodeDmMit(1, kJ4310, {20.0, -40.0, 600.0, 9.0, 0}, &f), EncodeStatus::kClamped);
  EXPECT_EQ(f.data[0] << 8 | f.data[1], 0xFFFF);         // p = +PMAX
  EXPECT_EQ(f.data[2] << 4 | f.data[3] >> 4, 0x000);     // v = -VMAX
  EXPECT_EQ((f.data[3] & 0xF) << 8 | f.data[4], 0xFFF);  // kp = 500
  EXPECT_EQ(f.data[5] << 4 | f.data[6] >> 4, 0xFFF);     // kd = 5
  // Exactly at the limit is not "clamped".
  EXPECT_EQ(EncodeDmMit(1, kJ4310, {12.5, 30, 500, 5, 10}, &f), EncodeStatus::kOk);
}

TEST(DmCodec, NonFiniteCommandGoesLimp) {
  CanFrame f;
  EXPECT_EQ(EncodeDmMit(1, kJ4310, {1.0, 0, 50, 1, std::nan("")}, &f), EncodeStatus::kNonFinite);
  // Everything zero: same bytes as the all-zero golden frame.
  EXPECT_EQ(f.data, (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF}));
}

TEST(DmCodec, StatusNibbleNamesEveryDocumentedCode) {
  // Reference 1.5 table: 0 disabled, 1 enabled, 8..E faults.
  const std::pair<std::uint8_t, DmStatus> table[] = {{0x0, DmStatus::kDisabled},
                                                     {0x1, DmStatus::kEnabled},
                                                     {0x8, DmStatus::kOverVoltage},
                                                     {0x9, DmStatus::kUnderVoltage},
                                                     {0xA, DmStatus::kOverCurrent},
                                                     {0xB, DmStatus::kMosOverTemperature},
                                                     {0xC, DmStatus::kCoilOverTemperature},
                                                     {0xD, DmStatus::kCommunicationLost},
                                                     {0xE, DmStatus::kOverload}};
  for (const auto& [nibble, status] : table) {
    DmFeedback fb;
    ASSERT_EQ(DecodeDmFeedback(DmFeedbackFrame(nibble, 1, 0x8000, 0x800, 0x800), kJ4310, &fb),
              DecodeStatus::kOk);
    EXPECT_EQ(fb.status, status);
    EXPECT_EQ(IsFault(status), nibble >= 8);
  }
  EXPECT_EQ(ToString(DmStatus::kOverCurrent), "over_current");
  for (const std::uint8_t bad :
       {std::uint8_t{0x2}, std::uint8_t{0x3}, std::uint8_t{0x7}, std::uint8_t{0xF}}) {
    DmFeedback fb;
    fb.position_rad = 123.0;
    EXPECT_EQ(DecodeDmFeedback(DmFeedbackFrame(bad, 1, 0, 0, 0), kJ4310, &fb),
              DecodeStatus::kUnknownStatus);
    EXPECT_EQ(fb.position_rad, 123.0) << "output must be untouched on a bad frame";
  }
}

TEST(DmCodec, BadFramesAreRejected) {
  DmFeedback fb;
  EXPECT_EQ(DecodeDmFeedback(Frame(0x11, {0x11, 0, 0, 0, 0, 0, 0, 0}, 7), kJ4310, &fb),
            DecodeStatus::kWrongLength);
  CanFrame remote = Frame(0x11, {}, 8);
  remote.remote = true;
  EXPECT_EQ(DecodeDmFeedback(remote, kJ4310, &fb), DecodeStatus::kRemoteOrExtended);
  DmRegisterReply r;
  EXPECT_EQ(DecodeDmRegisterReply(Frame(0x11, {0x01, 0x00, 0x44, 21, 0, 0, 0, 0}), &r),
            DecodeStatus::kWrongKind);
}

TEST(DmCodec, RegisterFrames) {
  // Reference 1.7: read = id_lo id_hi 33 RID 00 00 00 00 on 0x7FF; write = id_lo id_hi 55 RID
  // v0..v3.
  CanFrame f;
  ASSERT_EQ(EncodeDmRegisterRead(0x001, 21, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x7FFu);
  EXPECT_EQ(f.data, (Bytes{0x01, 0x00, 0x33, 21, 0, 0, 0, 0}));
  // TIMEOUT (RID 9, uint32): 0.1 s in 50 us units = 2000 = 0x07D0 (Seeed wiki: 2000 -> 100 ms).
  EXPECT_EQ(DmTimeoutRaw(0.1), 2000u);
  ASSERT_EQ(EncodeDmRegisterWrite(0x102, 9, DmTimeoutRaw(0.1), &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data, (Bytes{0x02, 0x01, 0x55, 9, 0xD0, 0x07, 0x00, 0x00}));
  // PMAX (RID 21, float32): 12.5f = 0x41480000, little-endian 00 00 48 41.
  ASSERT_EQ(EncodeDmRegisterWrite(0x001, 21, 12.5, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data, (Bytes{0x01, 0x00, 0x55, 21, 0x00, 0x00, 0x48, 0x41}));
  ASSERT_EQ(EncodeDmRefresh(0x003, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data, (Bytes{0x03, 0x00, 0xCC, 0, 0, 0, 0, 0}));
  ASSERT_EQ(EncodeDmSaveParameters(0x003, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.data, (Bytes{0x03, 0x00, 0xAA, 0x01, 0, 0, 0, 0}));
  EXPECT_EQ(EncodeDmRegisterRead(0, 21, &f), EncodeStatus::kInvalidId);

  DmRegisterReply r;
  // Reply to a PMAX read: TMAX 54.0f = 0x42580000 (DM8009).
  ASSERT_EQ(DecodeDmRegisterReply(Frame(0x11, {0x01, 0x00, 0x33, 23, 0x00, 0x00, 0x58, 0x42}), &r),
            DecodeStatus::kOk);
  EXPECT_EQ(r.can_id, 1);
  EXPECT_FALSE(r.is_write);
  EXPECT_EQ(r.rid, 23);
  EXPECT_DOUBLE_EQ(r.value, 54.0);
  ASSERT_EQ(DecodeDmRegisterReply(Frame(0x11, {0x01, 0x00, 0x55, 9, 0xD0, 0x07, 0, 0}), &r),
            DecodeStatus::kOk);
  EXPECT_TRUE(r.is_write);
  EXPECT_DOUBLE_EQ(r.value, 2000.0);
  EXPECT_TRUE(LooksLikeDmRegisterReply(Frame(0x11, {0x01, 0x00, 0x33, 23, 0, 0, 0, 0}), 0x01));
  EXPECT_FALSE(LooksLikeDmRegisterReply(
      Frame(0x11, {0x11, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20}), 0x01));
}

// --------------------------------------------------------------------------- DJI --

TEST(DjiCodec, GoldenGroupCommand) {
  // Reference section 7: 0x200 with +10 A, -1 A, 0, +20 A -> 20 00 FC CD 00 00 40 00.
  // Hand: 10 A * 16384/20 = 8192 = 0x2000; -1 A -> round(-819.2) = -819 = 0xFCCD; 20 A = 0x4000.
  std::array<std::int16_t, 4> raw{};
  const double amps[4] = {10.0, -1.0, 0.0, 20.0};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(C620CurrentToRaw(amps[i], &raw[i]), EncodeStatus::kOk);
  CanFrame f;
  ASSERT_EQ(EncodeC620Group(0x200, raw, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x200u);
  EXPECT_EQ(f.data, (Bytes{0x20, 0x00, 0xFC, 0xCD, 0x00, 0x00, 0x40, 0x00}));
  for (int slot = 0; slot < 4; ++slot) EXPECT_EQ(C620GroupSlot(f, slot), raw[slot]);
  EXPECT_EQ(EncodeC620Group(0x201, raw, &f), EncodeStatus::kInvalidId);
}

TEST(DjiCodec, GoldenFeedbackDecode) {
  // Reference section 7: [1F FF 01 F4 FC 18 28 00] -> ecd 8191, rpm 500, iq_raw -1000
  // (-1.221 A), temp 40 degC.
  C620Feedback fb;
  ASSERT_EQ(DecodeC620Feedback(Frame(0x201, {0x1F, 0xFF, 0x01, 0xF4, 0xFC, 0x18, 0x28, 0x00}), &fb),
            DecodeStatus::kOk);
  EXPECT_EQ(fb.esc_id, 1);
  EXPECT_EQ(fb.angle_raw, 8191);
  EXPECT_EQ(fb.speed_rpm, 500);
  EXPECT_EQ(fb.current_raw, -1000);
  EXPECT_NEAR(fb.current_a, -1.221, 1e-3);
  EXPECT_EQ(fb.temperature_c, 40);
}

TEST(DjiCodec, TemperatureIsSigned) {
  // Reference 2.2 (taproot dji_motor.cpp): D6 is an int8, so 0xFB is -5 degC, not 251 degC.
  C620Feedback fb;
  ASSERT_EQ(DecodeC620Feedback(Frame(0x201, {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xFB, 0x00}), &fb),
            DecodeStatus::kOk);
  EXPECT_EQ(fb.temperature_c, -5);
  ASSERT_EQ(DecodeC620Feedback(Frame(0x201, {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x7F, 0x00}), &fb),
            DecodeStatus::kOk);
  EXPECT_EQ(fb.temperature_c, 127);
}

TEST(DjiCodec, IdsAndSlots) {
  EXPECT_EQ(DjiCommandId(1), 0x200u);
  EXPECT_EQ(DjiCommandId(4), 0x200u);
  EXPECT_EQ(DjiCommandId(5), 0x1FFu);
  EXPECT_EQ(DjiCommandId(8), 0x1FFu);
  EXPECT_EQ(DjiCommandId(9), 0u);
  EXPECT_EQ(DjiCommandSlot(1), 0);
  EXPECT_EQ(DjiCommandSlot(6), 1);
  EXPECT_EQ(DjiFeedbackId(3), 0x203u);
}

TEST(DjiCodec, GearAndTorqueConstant) {
  // Reference section 7: output 0.3 N*m/A; rotor side 0.3 / (3591/187) = 0.0156224 N*m/A.
  EXPECT_NEAR(kM3508TorqueConstantNmPerA / kM3508GearRatio, 0.0156224, 1e-7);
  EXPECT_NEAR(kM3508GearRatio, 19.2032, 1e-4);
}

TEST(DjiCodec, CurrentSaturatesAtInt16Scale) {
  std::int16_t raw = 0;
  EXPECT_EQ(C620CurrentToRaw(25.0, &raw), EncodeStatus::kClamped);
  EXPECT_EQ(raw, 16384);
  EXPECT_EQ(C620CurrentToRaw(-1e6, &raw), EncodeStatus::kClamped);
  EXPECT_EQ(raw, -16384);
  EXPECT_EQ(C620CurrentToRaw(std::nan(""), &raw), EncodeStatus::kNonFinite);
  EXPECT_EQ(raw, 0);
  EXPECT_EQ(C620CurrentToRaw(20.0, &raw), EncodeStatus::kOk);
  EXPECT_EQ(raw, 16384);
}

TEST(DjiCodec, CurrentRoundTripWithinHalfLsb) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ua(-20.0, 20.0);
  for (int i = 0; i < 2000; ++i) {
    const double a = ua(rng);
    std::int16_t raw = 0;
    ASSERT_EQ(C620CurrentToRaw(a, &raw), EncodeStatus::kOk);
    EXPECT_LE(std::abs(C620RawToCurrentA(raw) - a), 0.5 * 20.0 / 16384 + 1e-12);
  }
}

TEST(DjiCodec, EncoderWrapCountsForward) {
  EncoderUnwrapper u(8192);
  EXPECT_EQ(u.Update(8100), 8100);
  EXPECT_EQ(u.Update(8191), 8191);
  EXPECT_EQ(u.Update(0), 8192);  // 8191 -> 0 is +1 count, not -8191
  EXPECT_EQ(u.Update(100), 8292);
  EXPECT_EQ(u.Update(8000), 8000);  // backwards through the wrap: 100 -> 8000 = -292
  EXPECT_EQ(u.Update(4000), 4000);  // -4000 counts is still within half a turn
}

TEST(DjiCodec, BadFeedbackFrames) {
  C620Feedback fb;
  EXPECT_EQ(DecodeC620Feedback(Frame(0x201, {0x20, 0x00, 0, 0, 0, 0, 0, 0}), &fb),
            DecodeStatus::kOutOfRange);  // 8192
  EXPECT_EQ(DecodeC620Feedback(Frame(0x201, {}, 6), &fb), DecodeStatus::kWrongLength);
  EXPECT_EQ(DecodeC620Feedback(Frame(0x209, {}), &fb), DecodeStatus::kWrongId);
  EXPECT_EQ(DecodeC620Feedback(Frame(0x200, {}), &fb), DecodeStatus::kWrongId);
}

// ---------------------------------------------------------------------------- LK --

TEST(LkCodec, GoldenTorqueCommand) {
  // Reference section 7: "LK 0xA1 iq = 100 (motor ID 1) 0x141 A1 00 00 00 64 00 00 00".
  CanFrame f;
  ASSERT_EQ(EncodeLkTorque(1, 100, kLkIqMaxRawV23, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x141u);
  EXPECT_EQ(f.data, (Bytes{0xA1, 0x00, 0x00, 0x00, 0x64, 0x00, 0x00, 0x00}));
  // -100 = 0xFF9C little-endian: 9C FF.
  ASSERT_EQ(EncodeLkTorque(2, -100, kLkIqMaxRawV23, &f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x142u);
  EXPECT_EQ(f.data[4], 0x9C);
  EXPECT_EQ(f.data[5], 0xFF);
}

TEST(LkCodec, ClampsToConfiguredLimit) {
  CanFrame f;
  EXPECT_EQ(EncodeLkTorque(1, 3000, kLkIqMaxRawV23, &f), EncodeStatus::kClamped);
  EXPECT_EQ(static_cast<std::int16_t>(f.data[4] | f.data[5] << 8), 2000);
  EXPECT_EQ(EncodeLkTorque(1, -70000, kLkIqMaxRawV235, &f), EncodeStatus::kClamped);
  EXPECT_EQ(static_cast<std::int16_t>(f.data[4] | f.data[5] << 8), -2048);
  EXPECT_EQ(EncodeLkTorque(0, 1, 2000, &f), EncodeStatus::kInvalidId);
  EXPECT_EQ(EncodeLkTorque(33, 1, 2000, &f), EncodeStatus::kInvalidId);
}

TEST(LkCodec, ReplyDecode) {
  // Reference section 3 table: A1, temp int8, iq int16 LE, speed int16 LE (dps), encoder u16 LE.
  // A1 28 64 00 68 01 00 80: 40 degC, iq 100, 360 dps, encoder 32768.
  LkFeedback fb;
  ASSERT_EQ(
      DecodeLkFeedback(Frame(0x141, {0xA1, 0x28, 0x64, 0x00, 0x68, 0x01, 0x00, 0x80}), 0xA1, &fb),
      DecodeStatus::kOk);
  EXPECT_EQ(fb.motor_id, 1);
  EXPECT_EQ(fb.temperature_c, 40);
  EXPECT_EQ(fb.iq_raw, 100);
  EXPECT_EQ(fb.speed_dps, 360);
  EXPECT_EQ(fb.encoder_raw, 32768);
  // Negative temperature and iq.
  ASSERT_EQ(DecodeLkFeedback(Frame(0x141, {0x9C, 0xF6, 0x9C, 0xFF, 0, 0, 0, 0}), 0, &fb),
            DecodeStatus::kOk);
  EXPECT_EQ(fb.temperature_c, -10);
  EXPECT_EQ(fb.iq_raw, -100);
  // Wrong mode reply: a 0x9C reply where 0xA1 is expected.
  EXPECT_EQ(DecodeLkFeedback(Frame(0x141, {0x9C, 0, 0, 0, 0, 0, 0, 0}), 0xA1, &fb),
            DecodeStatus::kWrongCommandEcho);
  EXPECT_EQ(DecodeLkFeedback(Frame(0x141, {0x88, 0, 0, 0, 0, 0, 0, 0}), 0, &fb),
            DecodeStatus::kWrongCommandEcho);
  EXPECT_EQ(DecodeLkFeedback(Frame(0x141, {0xA1}, 4), 0, &fb), DecodeStatus::kWrongLength);
  EXPECT_EQ(DecodeLkFeedback(Frame(0x161, {0xA1}), 0, &fb), DecodeStatus::kWrongId);
}

// ------------------------------------------------------------------- allocations --

TEST(Codecs, EncodeAndDecodeAllocateNothing) {
  CanFrame f;
  DmFeedback dm;
  C620Feedback dji;
  LkFeedback lk;
  DmRegisterReply reg;
  std::array<std::int16_t, 4> raw{1, 2, 3, 4};
  const CanFrame dm_fb = Frame(0x11, {0x11, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20});
  const CanFrame dji_fb = Frame(0x201, {0x1F, 0xFF, 0x01, 0xF4, 0xFC, 0x18, 0x28, 0x00});
  const CanFrame lk_fb = Frame(0x141, {0xA1, 0x28, 0x64, 0x00, 0x68, 0x01, 0x00, 0x80});
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    (void)EncodeDmMit(1, kJ4310, {1.0, 0.5, 10, 1, 0.25 * i}, &f);
    (void)EncodeDmSpecial(1, DmSpecial::kEnable, &f);
    (void)EncodeDmRegisterRead(1, 21, &f);
    (void)DecodeDmFeedback(dm_fb, kJ4310, &dm);
    (void)DecodeDmRegisterReply(f, &reg);
    (void)EncodeC620Group(0x200, raw, &f);
    (void)DecodeC620Feedback(dji_fb, &dji);
    (void)EncodeLkTorque(1, i, 2000, &f);
    (void)DecodeLkFeedback(lk_fb, 0, &lk);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(dm.status, DmStatus::kEnabled);  // the loop really decoded
}

}  // namespace
}  // namespace wheelleg::drivers
