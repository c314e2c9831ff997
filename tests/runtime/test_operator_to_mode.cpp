// The operator path composed: gamepad events through EvdevGamepad (a pipe) -> OperatorCommand ->
// ModeMachine inputs, as the loop will wire them (docs/runtime.md section 1). A released deadman
// and an unplugged pad each end in safe stop with their reason.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include "wheelleg/runtime/gamepad.hpp"
#include "wheelleg/runtime/mode_machine.hpp"

namespace wheelleg::runtime {
namespace {

input_event Ev(std::uint16_t type, std::uint16_t code, std::int32_t value) {
  input_event e{};
  e.type = type;
  e.code = code;
  e.value = value;
  return e;
}

struct Loop {
  int fds[2] = {-1, -1};
  std::unique_ptr<EvdevGamepad> pad;
  ModeMachine mode{ModeConfig{}};
  OperatorCommand cmd;
  double t = 0.0;

  Loop() {
    EXPECT_EQ(::pipe2(fds, O_NONBLOCK | O_CLOEXEC), 0);
    pad = std::make_unique<EvdevGamepad>(fds[0], GamepadConfig{});
  }
  ~Loop() {
    if (fds[1] >= 0) ::close(fds[1]);
  }
  void Send(std::initializer_list<input_event> frame) const {
    for (const input_event& e : frame) {
      EXPECT_EQ(::write(fds[1], &e, sizeof e), static_cast<ssize_t>(sizeof e));
    }
    const input_event syn = Ev(EV_SYN, SYN_REPORT, 0);
    EXPECT_EQ(::write(fds[1], &syn, sizeof syn), static_cast<ssize_t>(sizeof syn));
  }
  // One loop cycle of `dt`: poll the pad, step the modes with an otherwise healthy robot.
  void Cycle(double dt = 1e-3, bool stand_up_done = false) {
    t += dt;
    (void)pad->Poll(t, &cmd);
    ModeInputs in;
    in.now_s = t;
    in.request = cmd.request;
    in.estop = cmd.estop;
    in.deadman_held = cmd.deadman;
    in.operator_age_s = OperatorAge(cmd, t);
    in.stand_up_done = stand_up_done;
    (void)mode.Step(in);
  }
  void Balance() {
    Send({Ev(EV_KEY, BTN_TL, 1)});
    Cycle();
    Send({Ev(EV_KEY, BTN_START, 1)});
    Cycle();
    ASSERT_EQ(mode.mode(), Mode::kStandUp);
    Cycle(1e-3, true);
    ASSERT_EQ(mode.mode(), Mode::kBalance);
  }
};

TEST(OperatorToMode, DeadmanReleaseSafeStops) {
  Loop loop;
  loop.Balance();
  for (int i = 0; i < 500; ++i) loop.Cycle();  // a still pad sends nothing: not stale
  EXPECT_EQ(loop.mode.mode(), Mode::kBalance);
  loop.Send({Ev(EV_KEY, BTN_TL, 0)});
  loop.Cycle();
  EXPECT_EQ(loop.mode.mode(), Mode::kSafeStop);
  EXPECT_EQ(loop.mode.safe_stop_reason(), ModeReason::kDeadmanReleased);
}

TEST(OperatorToMode, EstopPressedAndReleasedBetweenCyclesSafeStops) {
  Loop loop;
  loop.Balance();
  loop.Send({Ev(EV_KEY, BTN_EAST, 1)});
  loop.Send({Ev(EV_KEY, BTN_EAST, 0)});
  loop.Cycle();
  EXPECT_EQ(loop.mode.mode(), Mode::kSafeStop);
  EXPECT_EQ(loop.mode.safe_stop_reason(), ModeReason::kEstop);
}

TEST(OperatorToMode, UnpluggedPadSafeStops) {
  Loop loop;
  loop.Balance();
  ::close(loop.fds[1]);  // the pad goes away
  loop.fds[1] = -1;
  loop.Cycle();
  EXPECT_EQ(loop.mode.mode(), Mode::kSafeStop);
  EXPECT_EQ(loop.mode.safe_stop_reason(), ModeReason::kDeadmanReleased);
  EXPECT_FALSE(loop.pad->connected());
  // Its commands also go stale, so the loop cannot leave safe stop until a pad is back.
  for (int i = 0; i < 300; ++i) loop.Cycle();
  EXPECT_GT(OperatorAge(loop.cmd, loop.t), ModeConfig{}.operator_max_age_s);
}

}  // namespace
}  // namespace wheelleg::runtime
