#include "wheelleg/drivers/can_transport.hpp"

#include <ctime>

namespace wheelleg::drivers {

std::string_view ToString(BusState v) noexcept {
  switch (v) {
    case BusState::kErrorActive:
      return "error_active";
    case BusState::kErrorWarning:
      return "error_warning";
    case BusState::kErrorPassive:
      return "error_passive";
    case BusState::kBusOff:
      return "bus_off";
    case BusState::kDown:
      return "down";
  }
  return "unknown";
}

void ApplyErrorFrame(const CanFrame& frame, TransportStats* stats, BusState* state) noexcept {
  ++stats->error_frames;
  auto to_active = [&] {
    if (*state == BusState::kBusOff || *state == BusState::kDown) ++stats->recoveries;
    *state = BusState::kErrorActive;
  };
  const std::uint32_t cls = frame.id;
  if (cls & can_error::kTxTimeout) ++stats->tx_timeouts;
  if (cls & can_error::kAck) ++stats->ack_errors;
  if (cls & can_error::kController) {
    ++stats->controller_errors;
    const std::uint8_t detail = frame.dlc > 1 ? frame.data[1] : 0;
    if (detail & (can_error::kCtrlRxOverflow | can_error::kCtrlTxOverflow)) {
      ++stats->controller_overflows;
    }
    if (detail & can_error::kCtrlActive) {
      to_active();  // the controller's error counters fell back below 96/128
    } else if (*state != BusState::kBusOff && *state != BusState::kDown) {
      if (detail & (can_error::kCtrlRxPassive | can_error::kCtrlTxPassive)) {
        *state = BusState::kErrorPassive;
      } else if (detail & (can_error::kCtrlRxWarning | can_error::kCtrlTxWarning)) {
        *state = BusState::kErrorWarning;
      }
    }
  }
  if (cls & can_error::kBusOff) {
    ++stats->bus_off_events;
    *state = BusState::kBusOff;
  }
  if (cls & can_error::kRestarted) {
    ++stats->restarted_events;
    to_active();
  }
}

int FrameBitsNominal(int dlc) noexcept { return 47 + 8 * dlc; }

int FrameBitsWorstCase(int dlc) noexcept { return 47 + 8 * dlc + (34 + 8 * dlc - 1) / 4; }

std::int64_t MonotonicNowNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace wheelleg::drivers
