// evdev gamepad decoding on recorded event streams (tests/runtime/data/*.bin, written by
// data/make_gamepad_fixtures.py), and the non-blocking reader on a pipe. Expected values are
// hand-computed from the mapping in gamepad.hpp with the test pad's -1000..1000 axes.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/runtime/gamepad.hpp"

namespace wheelleg::runtime {
namespace {

GamepadConfig TestPad() {
  GamepadConfig c;
  for (AxisMapping* a : {&c.forward, &c.yaw, &c.leg}) {
    a->raw_min = -1000;
    a->raw_max = 1000;
  }
  return c;  // deadzone 0.1 (forward, yaw), 0 (leg); 1 m/s, 3 rad/s, legs 0.1..0.3 m
}

std::vector<std::uint8_t> ReadBytes(const std::string& name) {
  std::ifstream in("tests/runtime/data/" + name, std::ios::binary);
  EXPECT_TRUE(in.good()) << name;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<input_event> ReadFixture(const std::string& name) {
  std::vector<input_event> ev;
  EXPECT_TRUE(EventsFromBytes(ReadBytes(name), &ev)) << name;
  return ev;
}

// One Take() after each SYN_REPORT.
std::vector<OperatorCommand> DecodeFrames(GamepadDecoder* d, const std::vector<input_event>& ev) {
  std::vector<OperatorCommand> frames;
  for (const input_event& e : ev) {
    if (d->Feed(e)) frames.push_back(d->Take());
  }
  return frames;
}

TEST(GamepadDecoder, RecordedDriveStream) {
  GamepadDecoder d(TestPad());
  const auto f = DecodeFrames(&d, ReadFixture("gamepad_drive.bin"));
  ASSERT_EQ(f.size(), 7u);
  // 1: deadman pressed, sticks centred: no motion, legs at mid-range (0.1 + 0.3) / 2.
  EXPECT_TRUE(f[0].deadman);
  EXPECT_DOUBLE_EQ(f[0].forward_speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(f[0].leg_length_m, 0.2);
  EXPECT_DOUBLE_EQ(f[0].stamp_s, 10.0);
  // 2: ABS_Y -550 -> n = -0.55, inverted 0.55, deadzone (0.55 - 0.1) / 0.9 = 0.5 -> 0.5 m/s;
  //    ABS_RX 1000 -> n = 1, inverted -1 -> -3 rad/s (turn right).
  EXPECT_NEAR(f[1].forward_speed_mps, 0.5, 1e-12);
  EXPECT_NEAR(f[1].yaw_rate_radps, -3.0, 1e-12);
  EXPECT_EQ(f[1].request, ModeRequest::kNone);
  // 3: BTN_START pressed -> one stand-up request edge.
  EXPECT_EQ(f[2].request, ModeRequest::kStandUp);
  // 4: autorepeat (value 2) is ignored.
  EXPECT_EQ(f[3].request, ModeRequest::kNone);
  // 5: release is not a request; ABS_RY -1000 -> inverted +1 -> leg 0.1 + 1 * 0.2 = 0.3 m.
  EXPECT_EQ(f[4].request, ModeRequest::kNone);
  EXPECT_NEAR(f[4].leg_length_m, 0.3, 1e-12);
  // 6: ABS_Y 50 -> |n| = 0.05 inside the deadzone -> 0.
  EXPECT_EQ(f[5].forward_speed_mps, 0.0);
  EXPECT_EQ(f[5].yaw_rate_radps, 0.0);
  EXPECT_TRUE(f[5].deadman);
  // 7: deadman released.
  EXPECT_FALSE(f[6].deadman);
  EXPECT_NEAR(f[6].stamp_s, 10.05, 1e-9);
  EXPECT_EQ(d.frames(), 7u);
  EXPECT_GT(f[6].sequence, f[0].sequence);
}

TEST(GamepadDecoder, EstopIsLatchedUntilRead) {
  GamepadDecoder d(TestPad());
  for (const input_event& e : ReadFixture("gamepad_estop.bin")) d.Feed(e);
  const OperatorCommand c = d.Take();  // pressed and released before this poll
  EXPECT_TRUE(c.estop);
  EXPECT_TRUE(c.deadman);
  EXPECT_FALSE(d.Take().estop);  // latched once
}

TEST(GamepadDecoder, SynDroppedCentresTheSticksAndNeedsAFreshDeadmanPress) {
  GamepadDecoder d(TestPad());
  const auto f = DecodeFrames(&d, ReadFixture("gamepad_dropped.bin"));
  ASSERT_EQ(f.size(), 4u);
  EXPECT_TRUE(f[0].deadman);
  EXPECT_NEAR(f[0].forward_speed_mps, 1.0, 1e-12);  // ABS_Y -1000: full forward
  EXPECT_EQ(f[1].forward_speed_mps, 0.0);           // lost events: centred
  EXPECT_FALSE(f[1].deadman);
  EXPECT_NEAR(f[2].forward_speed_mps, 1.0, 1e-12);  // the stick moves again...
  EXPECT_FALSE(f[2].deadman);                       // ...but the deadman state is unknown
  EXPECT_TRUE(f[3].deadman);                        // until it is pressed again
  EXPECT_EQ(d.dropped_syncs(), 1u);
}

TEST(GamepadDecoder, TruncatedStreamAndBadConfig) {
  auto bytes = ReadBytes("gamepad_drive.bin");
  bytes.pop_back();
  std::vector<input_event> ev;
  EXPECT_FALSE(EventsFromBytes(bytes, &ev));
  EXPECT_TRUE(ev.empty());
  GamepadConfig c = TestPad();
  c.jump_button = c.deadman_button;
  try {
    GamepadDecoder d(c);
    FAIL() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(
        std::string(e.what()).find("gamepad.jump_button = 310: already used by deadman_button"),
        std::string::npos)
        << e.what();
  }
  c = TestPad();
  c.forward.deadzone = 1.0;
  EXPECT_THROW(GamepadDecoder{c}, common::ConfigError);
}

struct Pipe {
  int fds[2] = {-1, -1};
  Pipe() { EXPECT_EQ(::pipe2(fds, O_NONBLOCK | O_CLOEXEC), 0); }
  ~Pipe() {
    if (fds[1] >= 0) ::close(fds[1]);
  }
  void Write(const std::uint8_t* p, std::size_t n) const {
    EXPECT_EQ(::write(fds[1], p, n), static_cast<ssize_t>(n));
  }
  void CloseWriter() {
    ::close(fds[1]);
    fds[1] = -1;
  }
};

TEST(EvdevGamepad, PollsWithoutBlockingAndHandlesDisconnect) {
  Pipe pipe;
  EvdevGamepad pad(pipe.fds[0], TestPad());
  OperatorCommand cmd;
  EXPECT_FALSE(pad.Poll(1.0, &cmd));   // nothing there: returns at once
  EXPECT_DOUBLE_EQ(cmd.stamp_s, 1.0);  // but the device is alive
  const auto bytes = ReadBytes("gamepad_drive.bin");
  pipe.Write(bytes.data(), 78);  // the first frame (3 events) and 6 bytes of the next
  EXPECT_TRUE(pad.Poll(2.0, &cmd));
  EXPECT_EQ(pad.decoder().frames(), 1u);  // MSC, KEY, SYN = the first frame
  pipe.Write(bytes.data() + 78, bytes.size() - 78);
  EXPECT_TRUE(pad.Poll(3.0, &cmd));
  EXPECT_EQ(pad.decoder().frames(), 7u);
  EXPECT_EQ(cmd.request, ModeRequest::kStandUp);  // the edge survived the coalescing
  EXPECT_FALSE(cmd.deadman);                      // the stream ends released
  EXPECT_NEAR(cmd.leg_length_m, 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(cmd.stamp_s, 3.0);
  (void)pad.Poll(4.0, &cmd);
  EXPECT_EQ(cmd.request, ModeRequest::kNone);  // delivered once
  EXPECT_DOUBLE_EQ(cmd.stamp_s, 4.0);
  pipe.CloseWriter();  // unplugged
  EXPECT_TRUE(pad.Poll(5.0, &cmd));
  EXPECT_FALSE(pad.connected());
  EXPECT_FALSE(cmd.deadman);
  EXPECT_DOUBLE_EQ(cmd.stamp_s, 4.0);  // stops advancing: the loop's stale check fires
  (void)pad.Poll(6.0, &cmd);
  EXPECT_DOUBLE_EQ(cmd.stamp_s, 4.0);
}

TEST(EvdevGamepad, OpenNamesThePathAndTheError) {
  try {
    auto pad = EvdevGamepad::Open("/dev/input/event-does-not-exist", TestPad());
    FAIL() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "gamepad device /dev/input/event-does-not-exist: cannot open: No such file"),
              std::string::npos)
        << e.what();
  }
}

TEST(EvdevGamepad, OpenReadsARecordedStreamFromAFile) {
  auto pad = EvdevGamepad::Open("tests/runtime/data/gamepad_drive.bin", TestPad());
  OperatorCommand cmd;
  EXPECT_TRUE(pad->Poll(1.0, &cmd));
  EXPECT_EQ(pad->decoder().frames(), 7u);
  EXPECT_FALSE(pad->connected());  // end of file
}

TEST(EvdevGamepad, DecodeAndPollAllocateNothing) {
  const auto events = ReadFixture("gamepad_drive.bin");
  const auto bytes = ReadBytes("gamepad_drive.bin");
  GamepadDecoder d(TestPad());
  Pipe pipe;
  EvdevGamepad pad(pipe.fds[0], TestPad());
  OperatorCommand cmd;
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    for (const input_event& e : events) (void)d.Feed(e);
    (void)d.Take();
    if (i % 10 == 0) pipe.Write(bytes.data(), bytes.size());
    (void)pad.Poll(i * 1e-3, &cmd);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::runtime
