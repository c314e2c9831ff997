#include "wheelleg/runtime/gamepad.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/common/range.hpp"

namespace wheelleg::runtime {
namespace {

void Fail(const std::string& field, double value, const std::string& rule) {
  throw common::ConfigError("gamepad." + field + " = " + common::FormatNumber(value) + ": " + rule);
}

void CheckAxis(const std::string& name, const AxisMapping& a) {
  if (a.code > ABS_MAX) Fail(name + ".code", a.code, "must be an ABS_* code <= ABS_MAX");
  if (a.raw_max <= a.raw_min) Fail(name + ".raw_max", a.raw_max, "must exceed raw_min");
  if (!(a.deadzone >= 0.0 && a.deadzone < 1.0))
    Fail(name + ".deadzone", a.deadzone, "must be in [0, 1)");
}

std::int32_t Centre(const AxisMapping& a) {
  return static_cast<std::int32_t>((static_cast<std::int64_t>(a.raw_min) + a.raw_max) / 2);
}

}  // namespace

void GamepadConfig::Validate() const {
  CheckAxis("forward", forward);
  CheckAxis("yaw", yaw);
  CheckAxis("leg", leg);
  if (!(max_forward_speed_mps > 0.0 && max_forward_speed_mps <= 10.0)) {
    Fail("max_forward_speed_mps", max_forward_speed_mps, "must be in (0, 10]");
  }
  if (!(max_yaw_rate_radps > 0.0 && max_yaw_rate_radps <= 20.0)) {
    Fail("max_yaw_rate_radps", max_yaw_rate_radps, "must be in (0, 20]");
  }
  if (!(leg_length_min_m > 0.0 && leg_length_min_m < 2.0)) {
    Fail("leg_length_min_m", leg_length_min_m, "must be in (0, 2)");
  }
  if (!(leg_length_max_m > leg_length_min_m && leg_length_max_m < 2.0)) {
    Fail("leg_length_max_m", leg_length_max_m, "must be in (leg_length_min_m, 2)");
  }
  const std::uint16_t buttons[] = {deadman_button, estop_button, idle_button,   stand_up_button,
                                   balance_button, jump_button,  recover_button};
  const char* names[] = {"deadman_button", "estop_button", "idle_button",   "stand_up_button",
                         "balance_button", "jump_button",  "recover_button"};
  for (int i = 0; i < 7; ++i) {
    if (buttons[i] > KEY_MAX) Fail(names[i], buttons[i], "must be a KEY_/BTN_ code <= KEY_MAX");
    for (int k = 0; k < i; ++k) {
      if (buttons[i] == buttons[k]) {
        Fail(names[i], buttons[i], std::string("already used by ") + names[k]);
      }
    }
  }
}

GamepadDecoder::GamepadDecoder(const GamepadConfig& config) : config_(config) {
  config_.Validate();
  Centre();
  frame_forward_ = forward_raw_;
  frame_yaw_ = yaw_raw_;
  frame_leg_ = leg_raw_;
  command_.leg_length_m = 0.5 * (config_.leg_length_min_m + config_.leg_length_max_m);
}

void GamepadDecoder::Centre() noexcept {
  forward_raw_ = runtime::Centre(config_.forward);
  yaw_raw_ = runtime::Centre(config_.yaw);
  leg_raw_ = runtime::Centre(config_.leg);
}

double GamepadDecoder::Normalize(const AxisMapping& a, std::int32_t raw) noexcept {
  const double c = 0.5 * (static_cast<double>(a.raw_min) + static_cast<double>(a.raw_max));
  const double h = 0.5 * (static_cast<double>(a.raw_max) - static_cast<double>(a.raw_min));
  double n = (static_cast<double>(raw) - c) / h;
  n = std::fmax(-1.0, std::fmin(1.0, n));
  if (a.invert) n = -n;
  const double mag = std::fmax(0.0, std::abs(n) - a.deadzone) / (1.0 - a.deadzone);
  return n < 0.0 ? -mag : mag;
}

void GamepadDecoder::ApplyButton(std::uint16_t code, bool pressed) noexcept {
  const GamepadConfig& c = config_;
  if (code == c.deadman_button) {
    deadman_ = pressed;
    if (pressed) deadman_needs_press_ = false;
    return;
  }
  if (code == c.estop_button) {
    if (pressed) estop_latched_ = true;
    return;
  }
  if (!pressed) return;
  if (code == c.idle_button) pending_request_ = ModeRequest::kIdle;
  if (code == c.stand_up_button) pending_request_ = ModeRequest::kStandUp;
  if (code == c.balance_button) pending_request_ = ModeRequest::kBalance;
  if (code == c.jump_button) pending_request_ = ModeRequest::kJump;
  if (code == c.recover_button) pending_request_ = ModeRequest::kRecover;
}

void GamepadDecoder::CommitFrame(double stamp_s) noexcept {
  forward_raw_ = frame_forward_;
  yaw_raw_ = frame_yaw_;
  leg_raw_ = frame_leg_;
  for (int i = 0; i < frame_button_count_; ++i) {
    ApplyButton(frame_buttons_[i].code, frame_buttons_[i].pressed);
  }
  frame_button_count_ = 0;
  const GamepadConfig& c = config_;
  command_.stamp_s = stamp_s;
  command_.forward_speed_mps = Normalize(c.forward, forward_raw_) * c.max_forward_speed_mps;
  command_.yaw_rate_radps = Normalize(c.yaw, yaw_raw_) * c.max_yaw_rate_radps;
  command_.leg_length_m = c.leg_length_min_m + 0.5 * (Normalize(c.leg, leg_raw_) + 1.0) *
                                                   (c.leg_length_max_m - c.leg_length_min_m);
  command_.deadman = deadman_ && !deadman_needs_press_;
  ++command_.sequence;
  ++frames_;
}

bool GamepadDecoder::Feed(const input_event& e) noexcept {
  const double stamp_s =
      static_cast<double>(e.input_event_sec) + 1e-6 * static_cast<double>(e.input_event_usec);
  if (e.type == EV_SYN) {
    if (e.code == SYN_DROPPED) {
      // Everything up to the next SYN_REPORT is lost; the button states are unknown.
      dropping_ = true;
      ++dropped_;
      frame_button_count_ = 0;
      return false;
    }
    if (e.code != SYN_REPORT) return false;
    if (dropping_) {
      dropping_ = false;
      Centre();
      frame_forward_ = forward_raw_;
      frame_yaw_ = yaw_raw_;
      frame_leg_ = leg_raw_;
      deadman_ = false;
      deadman_needs_press_ = true;
      frame_button_count_ = 0;
    }
    CommitFrame(stamp_s);
    return true;
  }
  if (dropping_) return false;
  if (e.type == EV_ABS) {
    if (e.code == config_.forward.code) frame_forward_ = e.value;
    if (e.code == config_.yaw.code) frame_yaw_ = e.value;
    if (e.code == config_.leg.code) frame_leg_ = e.value;
  } else if (e.type == EV_KEY && (e.value == 0 || e.value == 1)) {
    if (frame_button_count_ < kMaxButtonsPerFrame) {
      frame_buttons_[frame_button_count_++] = {e.code, e.value == 1};
    } else {
      ApplyButton(e.code, e.value == 1);  // an overfull frame: apply at once, never lose it
    }
  }
  return false;
}

OperatorCommand GamepadDecoder::Take() noexcept {
  OperatorCommand c = command_;
  c.request = pending_request_;
  c.estop = estop_latched_;
  pending_request_ = ModeRequest::kNone;
  estop_latched_ = false;
  return c;
}

void GamepadDecoder::Disconnect() noexcept {
  deadman_ = false;
  frame_button_count_ = 0;
  dropping_ = false;
  Centre();
  frame_forward_ = forward_raw_;
  frame_yaw_ = yaw_raw_;
  frame_leg_ = leg_raw_;
  command_.forward_speed_mps = 0.0;
  command_.yaw_rate_radps = 0.0;
  command_.deadman = false;
  pending_request_ = ModeRequest::kNone;
}

bool EventsFromBytes(std::span<const std::uint8_t> bytes, std::vector<input_event>* events) {
  if (events == nullptr || bytes.size() % sizeof(input_event) != 0) return false;
  events->resize(bytes.size() / sizeof(input_event));
  if (!bytes.empty()) std::memcpy(events->data(), bytes.data(), bytes.size());
  return true;
}

std::unique_ptr<EvdevGamepad> EvdevGamepad::Open(const std::string& path,
                                                 const GamepadConfig& config) {
  config.Validate();
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    throw common::ConfigError("gamepad device " + path + ": cannot open: " + std::strerror(errno));
  }
  GamepadConfig c = config;
  int clock = CLOCK_MONOTONIC;
  (void)::ioctl(fd, EVIOCSCLOCKID, &clock);  // not a device (e.g. a FIFO): stamps as written
  for (AxisMapping* a : {&c.forward, &c.yaw, &c.leg}) {
    input_absinfo info{};
    if (::ioctl(fd, EVIOCGABS(a->code), &info) == 0 && info.maximum > info.minimum) {
      a->raw_min = info.minimum;
      a->raw_max = info.maximum;
    }
  }
  return std::make_unique<EvdevGamepad>(fd, c);
}

EvdevGamepad::EvdevGamepad(int fd, const GamepadConfig& config) : fd_(fd), decoder_(config) {}

EvdevGamepad::~EvdevGamepad() {
  if (fd_ >= 0) ::close(fd_);
}

void EvdevGamepad::Close(int err) noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  disconnect_errno_ = err;
  decoder_.Disconnect();
}

bool EvdevGamepad::Poll(double now_s, OperatorCommand* command) noexcept {
  if (command == nullptr) return false;
  bool any = false;
  for (int i = 0; i < kMaxReadsPerPoll && fd_ >= 0; ++i) {
    input_event buf[32];
    auto* bytes = reinterpret_cast<std::uint8_t*>(buf);
    std::size_t have = 0;
    if (partial_bytes_ > 0) {
      std::memcpy(bytes, &partial_, partial_bytes_);
      have = partial_bytes_;
      partial_bytes_ = 0;
    }
    const ssize_t n = ::read(fd_, bytes + have, sizeof(buf) - have);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) {
        if (have > 0) {  // keep the partial event
          std::memcpy(&partial_, bytes, have);
          partial_bytes_ = have;
        }
        last_alive_s_ = now_s;
        break;
      }
      Close(errno);  // ENODEV: unplugged
      any = true;
      break;
    }
    if (n == 0) {  // end of file (a pipe whose writer closed, a replayed file)
      Close(0);
      any = true;
      break;
    }
    have += static_cast<std::size_t>(n);
    const std::size_t whole = have / sizeof(input_event);
    for (std::size_t k = 0; k < whole; ++k) decoder_.Feed(buf[k]);
    partial_bytes_ = have - whole * sizeof(input_event);
    if (partial_bytes_ > 0)
      std::memcpy(&partial_, bytes + whole * sizeof(input_event), partial_bytes_);
    last_alive_s_ = now_s;
    any = true;
  }
  const std::uint32_t seq = command->sequence;
  *command = decoder_.Take();
  command->stamp_s = last_alive_s_;
  return any || command->sequence != seq;
}

}  // namespace wheelleg::runtime
