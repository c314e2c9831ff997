#include "wheelleg/drivers/can_transport.hpp"

#include <ctime>

namespace wheelleg::drivers {

void ApplyErrorFrame(const CanFrame& frame, TransportStats* stats, BusState* state) noexcept {
  ++stats->error_frames;
  const std::uint32_t cls = frame.id;
  if (cls & can_error::kTxTimeout) ++stats->tx_timeouts;
  if (cls & can_error::kAck) ++stats->ack_errors;
  if (cls & can_error::kController) {
    ++stats->controller_errors;
    const std::uint8_t detail = frame.dlc > 1 ? frame.data[1] : 0;
    if (detail & (can_error::kCtrlRxOverflow | can_error::kCtrlTxOverflow)) {
      ++stats->controller_overflows;
    }
    if (*state != BusState::kBusOff) {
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
    *state = BusState::kErrorActive;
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
