// Virtual bus: timing, filters, broadcast, fault injection, bus-off, several buses.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "wheelleg/drivers/virtual_bus.hpp"

namespace wheelleg::drivers {
namespace {

CanFrame Data(std::uint32_t id, std::uint8_t first = 0) {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data[0] = first;
  return f;
}

TEST(VirtualBus, DeliversAfterWireTimeToOthersOnly) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  ASSERT_EQ(tx.Send(Data(0x123, 7)), SendStatus::kOk);
  CanFrame f;
  // An 8-byte standard frame is 111 bits (47 + 64, reference 5.9): 111 us at 1 Mbit/s.
  EXPECT_EQ(rx.Receive(110'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(bus.now_ns(), 110'000);
  ASSERT_EQ(rx.Receive(200'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.data[0], 7);
  EXPECT_EQ(f.timestamp_ns, 111'000);
  // The sender does not receive its own frame.
  EXPECT_EQ(tx.Receive(300'000, &f), ReceiveStatus::kTimeout);
  // Back-to-back frames queue on the wire: second arrives one frame time later.
  ASSERT_EQ(tx.Send(Data(0x1)), SendStatus::kOk);
  ASSERT_EQ(tx.Send(Data(0x2)), SendStatus::kOk);
  ASSERT_EQ(rx.Receive(1'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.timestamp_ns, 300'000 + 111'000);
  ASSERT_EQ(rx.Receive(1'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.timestamp_ns, 300'000 + 222'000);
  EXPECT_EQ(tx.stats().tx_frames, 3u);
  EXPECT_EQ(rx.stats().rx_frames, 3u);
}

TEST(VirtualBus, ExactFiltersDropOtherIds) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  rx.SetFilters({0x11, 0x201});
  for (std::uint32_t id : {0x10u, 0x11u, 0x12u, 0x201u, 0x202u})
    ASSERT_EQ(tx.Send(Data(id)), SendStatus::kOk);
  CanFrame f;
  ASSERT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x11u);
  ASSERT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x201u);
  EXPECT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kTimeout);
}

TEST(VirtualBus, TargetedDropAndCorruption) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  bus.DropNext(0x11, 1);
  bus.CorruptNext(0x12, 1);
  for (std::uint32_t id : {0x11u, 0x11u, 0x12u, 0x12u})
    ASSERT_EQ(tx.Send(Data(id)), SendStatus::kOk);
  CanFrame f;
  ASSERT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x11u);  // the second 0x11; the first was dropped
  ASSERT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x12u);
  EXPECT_EQ(f.dlc, 7);  // corrupted: one byte short
  ASSERT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(bus.stats().dropped, 1u);
  EXPECT_EQ(bus.stats().corrupted, 1u);
}

TEST(VirtualBus, RandomFaultsAreDeterministicPerSeed) {
  auto run = [](std::uint64_t seed) {
    VirtualBus bus("a", 1e6, seed);
    VirtualCanPort& tx = bus.AddPort("tx");
    VirtualCanPort& rx = bus.AddPort("rx");
    bus.SetFaults({0.2, 0.1, 0.1, 0});
    std::vector<std::uint32_t> got;
    for (std::uint32_t i = 0; i < 400; i += 2) {  // two frames per step so reordering can happen
      (void)tx.Send(Data(i % 0x700, static_cast<std::uint8_t>(i)));
      (void)tx.Send(Data((i + 1) % 0x700, static_cast<std::uint8_t>(i + 1)));
      CanFrame f;
      while (rx.Receive(bus.now_ns() + 300'000, &f) == ReceiveStatus::kFrame)
        got.push_back(f.data[0] | f.dlc << 8);
    }
    return std::make_pair(got, bus.stats());
  };
  const auto [a, sa] = run(42);
  const auto [b, sb] = run(42);
  const auto [c, sc] = run(43);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // Roughly 20 % lost; corrupted and reordered happen too.
  EXPECT_GT(sa.dropped, 40u);
  EXPECT_LT(sa.dropped, 120u);
  EXPECT_GT(sa.corrupted, 0u);
  EXPECT_GT(sa.reordered, 0u);
  EXPECT_EQ(a.size(), 400u - sa.dropped);
}

TEST(VirtualBus, ReorderSwapsDeliveryOrder) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  ASSERT_EQ(tx.Send(Data(0x1)), SendStatus::kOk);
  bus.SetFaults({0, 0, 1.0, 0});
  ASSERT_EQ(tx.Send(Data(0x2)), SendStatus::kOk);
  CanFrame f;
  ASSERT_EQ(rx.Receive(1'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x2u);
  ASSERT_EQ(rx.Receive(1'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x1u);
}

TEST(VirtualBus, ExtraLatency) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  bus.SetFaults({0, 0, 0, 500'000});
  ASSERT_EQ(tx.Send(Data(0x1)), SendStatus::kOk);
  CanFrame f;
  ASSERT_EQ(rx.Receive(10'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.timestamp_ns, 611'000);
}

TEST(VirtualBus, BusOffIsReportedAndRecovered) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  ASSERT_EQ(tx.Send(Data(0x1)), SendStatus::kOk);
  bus.SetBusOff(true);
  EXPECT_EQ(tx.bus_state(), BusState::kBusOff);
  EXPECT_EQ(rx.bus_state(), BusState::kBusOff);
  EXPECT_EQ(rx.stats().bus_off_events, 1u);
  EXPECT_EQ(tx.Send(Data(0x2)), SendStatus::kBusOff);
  EXPECT_EQ(tx.stats().tx_errors, 1u);
  CanFrame f;
  EXPECT_EQ(rx.Receive(1'000'000, &f), ReceiveStatus::kTimeout);  // frame in flight was lost
  bus.SetBusOff(false);
  EXPECT_EQ(rx.bus_state(), BusState::kErrorActive);
  EXPECT_EQ(rx.stats().restarted_events, 1u);
  EXPECT_EQ(tx.Send(Data(0x3)), SendStatus::kOk);
  ASSERT_EQ(rx.Receive(2'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x3u);
}

TEST(VirtualBus, ControllerErrorFramesUpdateState) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& rx = bus.AddPort("rx");
  bus.InjectErrorFrame(can_error::kController, can_error::kCtrlRxWarning);
  EXPECT_EQ(rx.bus_state(), BusState::kErrorWarning);
  bus.InjectErrorFrame(can_error::kController,
                       can_error::kCtrlTxPassive | can_error::kCtrlRxOverflow);
  EXPECT_EQ(rx.bus_state(), BusState::kErrorPassive);
  bus.InjectErrorFrame(can_error::kAck | can_error::kTxTimeout);
  EXPECT_EQ(rx.stats().error_frames, 3u);
  EXPECT_EQ(rx.stats().controller_errors, 2u);
  EXPECT_EQ(rx.stats().controller_overflows, 1u);
  EXPECT_EQ(rx.stats().ack_errors, 1u);
  EXPECT_EQ(rx.stats().tx_timeouts, 1u);
  EXPECT_EQ(rx.stats().rx_frames, 0u);  // error frames are not data
}

TEST(VirtualBus, ErrorPassiveReturnsToActiveOnCrtlActive) {
  // Linux can_change_state() reports the way back with CAN_ERR_CRTL_ACTIVE (data[1] 0x40).
  VirtualBus bus("a", 1e6);
  VirtualCanPort& rx = bus.AddPort("rx");
  bus.InjectErrorFrame(can_error::kController, can_error::kCtrlRxPassive);
  ASSERT_EQ(rx.bus_state(), BusState::kErrorPassive);
  bus.InjectErrorFrame(can_error::kController, can_error::kCtrlActive);
  EXPECT_EQ(rx.bus_state(), BusState::kErrorActive);
  bus.InjectErrorFrame(can_error::kBusOff);
  ASSERT_EQ(rx.bus_state(), BusState::kBusOff);
  bus.InjectErrorFrame(can_error::kController, can_error::kCtrlActive);
  EXPECT_EQ(rx.bus_state(), BusState::kErrorActive);
  EXPECT_EQ(rx.stats().recoveries, 1u);
}

TEST(VirtualBus, ReceiveReturnsAtTheDeadlineWithFramesQueued) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  for (int i = 0; i < 10; ++i) ASSERT_EQ(tx.Send(Data(0x1)), SendStatus::kOk);
  bus.AdvanceTo(10'000'000);
  ASSERT_EQ(rx.rx_pending(), 10u);
  CanFrame f;
  EXPECT_EQ(rx.Receive(bus.now_ns(), &f), ReceiveStatus::kTimeout) << "deadline already reached";
  EXPECT_EQ(rx.rx_pending(), 10u);
  EXPECT_EQ(rx.Receive(bus.now_ns() + 1, &f), ReceiveStatus::kFrame);
}

TEST(VirtualBus, RxOverflowIsCounted) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(tx.Send(Data(0x5)), SendStatus::kOk);
    bus.AdvanceTo(bus.now_ns() + 200'000);
  }
  EXPECT_EQ(rx.rx_pending(), VirtualCanPort::kRxCapacity);
  EXPECT_EQ(rx.stats().rx_overflow_drops, 300u - VirtualCanPort::kRxCapacity);
}

TEST(VirtualBus, InvalidFramesRejected) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  CanFrame f = Data(0x800);
  EXPECT_EQ(tx.Send(f), SendStatus::kInvalidFrame);
  f = Data(0x1);
  f.dlc = 9;
  EXPECT_EQ(tx.Send(f), SendStatus::kInvalidFrame);
}

TEST(VirtualCanNetwork, BusesAreIndependent) {
  VirtualCanNetwork net;
  VirtualBus& a = net.AddBus("left", 1e6);
  VirtualBus& b = net.AddBus("right", 1e6);
  EXPECT_THROW(net.AddBus("left", 1e6), std::invalid_argument);
  VirtualCanPort& ta = a.AddPort("t");
  VirtualCanPort& ra = a.AddPort("r");
  VirtualCanPort& rb = b.AddPort("r");
  ASSERT_EQ(ta.Send(Data(0x1)), SendStatus::kOk);
  net.AdvanceTo(1'000'000);
  EXPECT_EQ(ra.rx_pending(), 1u);
  EXPECT_EQ(rb.rx_pending(), 0u);
  EXPECT_EQ(a.now_ns(), 1'000'000);
  EXPECT_EQ(b.now_ns(), 1'000'000);
  a.SetBusOff(true);
  EXPECT_EQ(rb.bus_state(), BusState::kErrorActive);
}

TEST(VirtualBus, SendAndReceiveAllocateNothing) {
  VirtualBus bus("a", 1e6);
  VirtualCanPort& tx = bus.AddPort("tx");
  VirtualCanPort& rx = bus.AddPort("rx");
  rx.SetFilters({0x1, 0x2});
  CanFrame f;
  std::size_t received = 0;
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    (void)tx.Send(Data(0x1));
    (void)tx.Send(Data(0x2));
    while (rx.Receive(bus.now_ns() + 500'000, &f) == ReceiveStatus::kFrame) ++received;
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(received, 200u);
}

}  // namespace
}  // namespace wheelleg::drivers
