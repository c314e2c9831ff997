// SocketCAN integration tests. They need vcan0: in CI they run inside the can-vm.sh VM
// (ctest test drivers_socketcan_vm). Without CAN support or without vcan0 every test skips
// with the reason; with CANVM=1 or WHEELLEG_REQUIRE_VCAN=1 in the environment (set inside the
// VM) a missing vcan0 is a failure instead, so the VM run can never pass by skipping.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "alloc_counter.hpp"
#include "drivers_test_rig.hpp"
#include "wheelleg/drivers/candump_log.hpp"
#include "wheelleg/drivers/socketcan.hpp"

namespace wheelleg::drivers {
namespace {

// Inside the VM the working directory is the binary's; can-vm passes the source root.
std::string SourcePath(const std::string& rel) {
  const char* root = std::getenv("WHEELLEG_SOURCE_DIR");
  return root != nullptr ? std::string(root) + "/" + rel : rel;
}

bool VcanRequired() {
  return std::getenv("WHEELLEG_REQUIRE_VCAN") != nullptr || std::getenv("CANVM") != nullptr;
}

class SocketCan : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string reason = SocketCanTransport::ProbeSupport();
    if (reason.empty()) {
      try {
        (void)SocketCanTransport::Open("vcan0");
      } catch (const SocketCanError& e) {
        reason = e.what();
      }
    }
    if (!reason.empty()) {
      if (VcanRequired()) FAIL() << "vcan0 required but not usable: " << reason;
      GTEST_SKIP() << "no SocketCAN vcan0 here (" << reason
                   << "); run through ctest -R drivers_socketcan_vm";
    }
  }
  static std::unique_ptr<SocketCanTransport> Open(const SocketCanOptions& o = {}) {
    return SocketCanTransport::Open("vcan0", o);
  }
};

CanFrame Data(std::uint32_t id, std::uint8_t b0 = 0, std::uint8_t dlc = 8) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  f.data[0] = b0;
  return f;
}

std::int64_t RealtimeNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

TEST_F(SocketCan, SendReceiveWithKernelTimestamp) {
  auto a = Open();
  auto b = Open();
  const std::int64_t before = RealtimeNowNs();
  ASSERT_EQ(a->Send(Data(0x123, 0xAB, 4)), SendStatus::kOk);
  CanFrame f;
  ASSERT_EQ(b->Receive(MonotonicNowNs() + 2'000'000'000, &f), ReceiveStatus::kFrame);
  const std::int64_t after = RealtimeNowNs();
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.dlc, 4);
  EXPECT_EQ(f.data[0], 0xAB);
  EXPECT_FALSE(f.extended);
  EXPECT_GE(f.timestamp_ns, before);
  EXPECT_LE(f.timestamp_ns, after);
  EXPECT_EQ(a->stats().tx_frames, 1u);
  EXPECT_EQ(b->stats().rx_frames, 1u);
  // Own frames are not received back (default CAN_RAW_RECV_OWN_MSGS = 0).
  const std::int64_t deadline = MonotonicNowNs() + 50'000'000;
  EXPECT_EQ(a->Receive(deadline, &f), ReceiveStatus::kTimeout);
  EXPECT_GE(MonotonicNowNs(), deadline) << "timeout returned before the deadline";
  // Extended frames keep their 29-bit ID.
  CanFrame ext = Data(0x017FFF7F);
  ext.extended = true;
  ASSERT_EQ(a->Send(ext), SendStatus::kOk);
  ASSERT_EQ(b->Receive(MonotonicNowNs() + 2'000'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x017FFF7Fu);
  EXPECT_EQ(a->Send(Data(0x800)), SendStatus::kInvalidFrame);
}

TEST_F(SocketCan, ExactFiltersPassOnlyConfiguredIds) {
  auto a = Open();
  auto b = Open({.filter_ids = {0x11, 0x201}});
  for (std::uint32_t id : {0x10u, 0x11u, 0x12u, 0x200u, 0x201u})
    ASSERT_EQ(a->Send(Data(id)), SendStatus::kOk);
  CanFrame rtr = Data(0x11);
  rtr.remote = true;
  rtr.dlc = 0;
  ASSERT_EQ(a->Send(rtr), SendStatus::kOk);
  CanFrame ext = Data(0x11);
  ext.extended = true;
  ASSERT_EQ(a->Send(ext), SendStatus::kOk);
  std::vector<std::uint32_t> got;
  CanFrame f;
  while (b->Receive(MonotonicNowNs() + 300'000'000, &f) == ReceiveStatus::kFrame) {
    EXPECT_FALSE(f.remote);
    EXPECT_FALSE(f.extended);
    got.push_back(f.id);
  }
  EXPECT_EQ(got, (std::vector<std::uint32_t>{0x11, 0x201}));
}

void WriteErrorFrame(std::uint32_t cls, std::uint8_t controller_detail = 0,
                     const char* interface = "vcan0") {
  // What a controller driver (or can-utils canerrsim) emits: CAN_ERR_FLAG | class. vcan
  // passes raw error frames on to every socket that subscribed to the class.
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  ASSERT_GE(fd, 0);
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", interface);
  ASSERT_EQ(::ioctl(fd, SIOCGIFINDEX, &ifr), 0);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  can_frame f{};
  f.can_id = CAN_ERR_FLAG | cls;
  f.len = CAN_ERR_DLC;
  f.data[1] = controller_detail;
  ASSERT_EQ(::write(fd, &f, sizeof f), static_cast<ssize_t>(sizeof f));
  ::close(fd);
}

TEST_F(SocketCan, ErrorFramesSubscribedBusOffDetectedAndRestartRecovers) {
  auto watcher = Open({.filter_ids = {0x11}});
  auto deaf = Open({.filter_ids = {0x11}, .error_mask = 0});
  WriteErrorFrame(CAN_ERR_BUSOFF);
  CanFrame f;
  EXPECT_EQ(watcher->Receive(MonotonicNowNs() + 300'000'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(watcher->bus_state(), BusState::kBusOff);
  EXPECT_EQ(watcher->stats().bus_off_events, 1u);
  // Written anyway: a real controller in bus-off drops it in the kernel; refusing here locked
  // the bus out for good when the restart frame never came.
  EXPECT_EQ(watcher->Send(Data(0x1)), SendStatus::kOk);
  EXPECT_EQ(deaf->Receive(MonotonicNowNs() + 100'000'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(deaf->stats().error_frames, 0u) << "error frames only when subscribed";
  WriteErrorFrame(CAN_ERR_ACK | CAN_ERR_TX_TIMEOUT);
  WriteErrorFrame(CAN_ERR_RESTARTED);  // `ip link set vcan0 type can restart` / restart-ms
  EXPECT_EQ(watcher->Receive(MonotonicNowNs() + 300'000'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(watcher->bus_state(), BusState::kErrorActive);
  EXPECT_EQ(watcher->stats().restarted_events, 1u);
  EXPECT_EQ(watcher->stats().ack_errors, 1u);
  EXPECT_EQ(watcher->stats().tx_timeouts, 1u);
  EXPECT_EQ(watcher->stats().error_frames, 3u);
  EXPECT_EQ(watcher->Send(Data(0x1)), SendStatus::kOk);
}

// `ip ...` inside the VM; the result is checked by the caller.
int Ip(const std::string& args) { return std::system(("ip " + args + " 2>&1").c_str()); }

TEST_F(SocketCan, BusOffWithoutRestartFrameRecoversWhenAMotorReplies) {
  // Motors that only answer commands: after a bus-off nothing arrives unless the host sends.
  auto host = Open({.filter_ids = {0x11}});
  auto motor = Open({.filter_ids = {0x01}});
  WriteErrorFrame(CAN_ERR_BUSOFF);
  CanFrame f;
  EXPECT_EQ(host->Receive(MonotonicNowNs() + 200'000'000, &f), ReceiveStatus::kTimeout);
  ASSERT_EQ(host->bus_state(), BusState::kBusOff);
  // The controller came back (restart-ms) but its CAN_ERR_RESTARTED frame was lost.
  testing::AllocationScope scope;
  const SendStatus sent = host->Send(Data(0x01));
  ASSERT_EQ(sent, SendStatus::kOk);
  ASSERT_EQ(motor->Receive(MonotonicNowNs() + 2'000'000'000, &f), ReceiveStatus::kFrame);
  ASSERT_EQ(motor->Send(Data(0x11, 0x01)), SendStatus::kOk);
  ASSERT_EQ(host->Receive(MonotonicNowNs() + 2'000'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(host->bus_state(), BusState::kErrorActive);
  EXPECT_EQ(host->stats().recoveries, 1u);
  EXPECT_EQ(host->stats().restarted_events, 0u);
}

TEST_F(SocketCan, ErrorPassiveReturnsToActiveOnCrtlActive) {
  auto t = Open({.filter_ids = {0x11}});
  CanFrame f;
  WriteErrorFrame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE);
  EXPECT_EQ(t->Receive(MonotonicNowNs() + 200'000'000, &f), ReceiveStatus::kTimeout);
  ASSERT_EQ(t->bus_state(), BusState::kErrorPassive);
  WriteErrorFrame(CAN_ERR_CRTL, can_error::kCtrlActive);  // CAN_ERR_CRTL_ACTIVE (0x40)
  EXPECT_EQ(t->Receive(MonotonicNowNs() + 200'000'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(t->bus_state(), BusState::kErrorActive);
  EXPECT_EQ(t->stats().controller_errors, 2u);
}

TEST_F(SocketCan, LinkDownUpRecoversWithoutAnErrorFrame) {
  auto host = Open({.filter_ids = {0x11}});
  WriteErrorFrame(CAN_ERR_BUSOFF);
  CanFrame f;
  EXPECT_EQ(host->Receive(MonotonicNowNs() + 200'000'000, &f), ReceiveStatus::kTimeout);
  ASSERT_EQ(host->bus_state(), BusState::kBusOff);
  // Recovery by hand: `ip link set can0 down; ip link set can0 up` (no error frame at all).
  ASSERT_EQ(Ip("link set vcan0 down"), 0);
  testing::AllocationScope scope;
  EXPECT_EQ(host->Receive(MonotonicNowNs() + 50'000'000, &f), ReceiveStatus::kTimeout);
  const BusState while_down = host->bus_state();
  const SendStatus send_down = host->Send(Data(0x01));
  const std::size_t allocations_down = scope.count();
  ASSERT_EQ(Ip("link set vcan0 up"), 0);
  const std::size_t allocations_ip = scope.count();
  EXPECT_EQ(host->Receive(MonotonicNowNs() + 50'000'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(scope.count(), allocations_ip);  // std::system allocates; the transport does not
  EXPECT_EQ(allocations_down, 0u);
  EXPECT_EQ(while_down, BusState::kDown);
  EXPECT_EQ(send_down, SendStatus::kDown);
  EXPECT_EQ(host->bus_state(), BusState::kErrorActive);
  EXPECT_EQ(host->stats().link_down_events, 1u);
  EXPECT_EQ(host->stats().recoveries, 1u);
  auto peer = Open();
  ASSERT_EQ(host->Send(Data(0x22)), SendStatus::kOk);
  ASSERT_EQ(peer->Receive(MonotonicNowNs() + 2'000'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x22u);
}

TEST_F(SocketCan, DeletedAndRecreatedInterfaceIsReopened) {
  // A USB adapter re-plugged: the interface disappears and comes back under the same name.
  auto host = SocketCanTransport::Open("vcan1", {.filter_ids = {0x11}});
  ASSERT_EQ(Ip("link del vcan1"), 0);
  CanFrame f;
  testing::AllocationScope scope;
  EXPECT_EQ(host->Receive(MonotonicNowNs() + 50'000'000, &f), ReceiveStatus::kTimeout);
  const BusState gone = host->bus_state();
  const int gone_fd = host->fd();
  const SendStatus send_gone = host->Send(Data(0x01));
  EXPECT_EQ(scope.count(), 0u);
  const int recreated = Ip("link add dev vcan1 type vcan") + Ip("link set vcan1 up");
  ASSERT_EQ(recreated, 0) << "vcan1 could not be re-created: later tests may fail";
  const std::size_t before_reopen = scope.count();
  EXPECT_EQ(host->Receive(MonotonicNowNs() + 50'000'000, &f), ReceiveStatus::kTimeout);
  EXPECT_EQ(scope.count(), before_reopen) << "re-open allocates nothing";
  EXPECT_EQ(gone, BusState::kDown);
  EXPECT_EQ(gone_fd, -1);
  EXPECT_EQ(send_gone, SendStatus::kDown);
  EXPECT_EQ(host->stats().reopen_events, 1u);
  EXPECT_EQ(host->bus_state(), BusState::kErrorActive);
  EXPECT_GE(host->fd(), 0);
  // The filters came back with the new socket: 0x12 is filtered out, 0x11 arrives.
  auto peer = SocketCanTransport::Open("vcan1");
  ASSERT_EQ(peer->Send(Data(0x12)), SendStatus::kOk);
  ASSERT_EQ(peer->Send(Data(0x11, 0x5A)), SendStatus::kOk);
  ASSERT_EQ(host->Receive(MonotonicNowNs() + 2'000'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x11u);
  EXPECT_EQ(f.data[0], 0x5A);
  ASSERT_EQ(host->Send(Data(0x01)), SendStatus::kOk);
}

TEST_F(SocketCan, ReceiveStopsAtTheDeadlineWithFramesQueued) {
  auto a = Open();
  auto b = Open();
  for (int i = 0; i < 50; ++i) ASSERT_EQ(a->Send(Data(0x100)), SendStatus::kOk);
  usleep(100'000);  // all 50 are in b's socket queue
  CanFrame f;
  EXPECT_EQ(b->Receive(MonotonicNowNs() - 1, &f), ReceiveStatus::kTimeout)
      << "the deadline has passed: no reading on";
  EXPECT_EQ(b->stats().rx_frames, 0u);
  int got = 0;
  while (b->Receive(MonotonicNowNs() + 200'000'000, &f) == ReceiveStatus::kFrame) ++got;
  EXPECT_EQ(got, 50);
}

TEST_F(SocketCan, CycleUnderAFeedbackFloodEndsNearItsDeadline) {
  // Measurement, not a timer: a flooding node sends frames on a feedback ID as fast as vcan
  // takes them while the host runs Cycle(now + 1 ms); the overrun past the deadline is printed
  // (before the fix the review measured 28-34 ms). What is asserted: the flood reached the
  // bus and every cycle returned.
  const CanConfig config = test::LoadCanConfig(SourcePath("config/dm_balance.yaml"));
  const auto motors = config.MotorsOnBus("left");
  auto socket = Open({.filter_ids = MotorBus::FeedbackIds(motors)});
  MotorBus bus("left", motors, socket.get());
  bus.ConfigureAll();
  const int cycles = 50;
  // Overruns past the deadline of `cycles` cycles: {median, worst} in ns, and frames received.
  auto measure = [&](std::int64_t* frames) {
    std::vector<std::int64_t> over;
    for (int k = 0; k < cycles; ++k) {
      const std::int64_t deadline = MonotonicNowNs() + 1'000'000;
      const CycleReport r = bus.Cycle(deadline);
      over.push_back(MonotonicNowNs() - deadline);
      *frames += r.frames_received;
    }
    std::sort(over.begin(), over.end());
    return std::pair{over[over.size() / 2], over.back()};
  };
  std::int64_t quiet_frames = 0;
  const auto quiet = measure(&quiet_frames);
  std::atomic<bool> stop{false};
  std::thread flooder([&] {
    auto tx = Open();
    CanFrame junk = Data(0x11, 0x71);  // status nibble 7: a bad frame on left_hip_front's MST_ID
    while (!stop) {
      if (tx->Send(junk) != SendStatus::kOk) std::this_thread::yield();
    }
  });
  usleep(50'000);
  std::int64_t frames = 0;
  const auto flood = measure(&frames);
  stop = true;
  flooder.join();
  std::printf(
      "Cycle(now + 1 ms) x %d: quiet overrun median %.3f ms worst %.3f ms; flood (%.0f "
      "frames/cycle) overrun median %.3f ms worst %.3f ms\n",
      cycles, static_cast<double>(quiet.first) / 1e6, static_cast<double>(quiet.second) / 1e6,
      static_cast<double>(frames) / cycles, static_cast<double>(flood.first) / 1e6,
      static_cast<double>(flood.second) / 1e6);
  RecordProperty("flood_median_overrun_us", static_cast<int>(flood.first / 1000));
  RecordProperty("flood_worst_overrun_us", static_cast<int>(flood.second / 1000));
  EXPECT_GT(frames, cycles) << "no flood reached the host";
}

TEST_F(SocketCan, RxOverflowIsCountedNotHidden) {
  auto a = Open();
  auto b = Open({.filter_ids = {},
                 .error_mask = can_error::kSubscribedMask,
                 .receive_own_frames = false,
                 .receive_buffer_bytes = 4096});
  std::uint64_t sent = 0;
  for (int i = 0; i < 3000; ++i) {
    const SendStatus s = a->Send(Data(0x100, static_cast<std::uint8_t>(i)));
    if (s == SendStatus::kOk) ++sent;
    if (s == SendStatus::kQueueFull) usleep(100);  // counted by the transport; back off
  }
  CanFrame f;
  std::uint64_t received = 0;
  while (b->Receive(MonotonicNowNs() + 300'000'000, &f) == ReceiveStatus::kFrame) ++received;
  // The kernel stamps its cumulative drop counter on each frame it queues (SO_RXQ_OVFL), so
  // drops after the last queued frame show up with the next frame: send one more.
  ASSERT_EQ(a->Send(Data(0x100)), SendStatus::kOk);
  ++sent;
  while (b->Receive(MonotonicNowNs() + 300'000'000, &f) == ReceiveStatus::kFrame) ++received;
  EXPECT_GT(sent, 1u);
  EXPECT_GT(b->stats().rx_overflow_drops, 0u)
      << "a 4 KiB receive buffer cannot hold " << sent << " frames";
  EXPECT_EQ(received + b->stats().rx_overflow_drops, sent);
}

// Puts a virtual bus with emulators behind vcan0: frames from vcan0 enter the virtual bus,
// emulator frames leave through vcan0. Runs in its own thread with bus time = wall time.
class VcanBridge : public VirtualBusNode {
 public:
  explicit VcanBridge(const CanConfig& config, const std::string& bus_name)
      : socket_(SocketCanTransport::Open("vcan0")) {
    emulators_ = MakeEmulators(config, &network_);
    for (std::size_t i = 0; i < emulators_.size();) {
      if (emulators_[i]->config().bus != bus_name) {
        emulators_.erase(emulators_.begin() + static_cast<long>(i));
      } else {
        ++i;
      }
    }
    bus_ = network_.Find(bus_name);
    bus_->Attach(this);
    t0_ = MonotonicNowNs();
    thread_ = std::thread([this] { Run(); });
  }
  ~VcanBridge() override {
    Stop();
    bus_->Detach(this);
  }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  void OnFrame(const CanFrame& frame, std::int64_t) noexcept override {
    if (!frame.error) (void)socket_->Send(frame);
  }
  MotorEmulator& Emulator(const std::string& name) {
    for (auto& e : emulators_) {
      if (e->config().name == name) return *e;
    }
    throw std::runtime_error(name);
  }

 private:
  void Run() {
    CanFrame f;
    while (!stop_) {
      while (socket_->Receive(MonotonicNowNs() + 100'000, &f) == ReceiveStatus::kFrame) {
        bus_->AdvanceTo(MonotonicNowNs() - t0_);
        (void)bus_->Transmit(f, this);
      }
      bus_->AdvanceTo(MonotonicNowNs() - t0_);
    }
  }
  std::unique_ptr<SocketCanTransport> socket_;
  VirtualCanNetwork network_;
  std::vector<std::unique_ptr<MotorEmulator>> emulators_;
  VirtualBus* bus_ = nullptr;
  std::int64_t t0_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST_F(SocketCan, EmulatorsInTheLoopOverVcan) {
  // rm_infantry_c620's left bus (2 DM8009 + 1 C620) emulated behind vcan0; the unchanged MotorBus
  // drives it over a real SocketCAN socket at 500 Hz.
  const CanConfig config =
      test::LoadCanConfig(SourcePath("tests/drivers/data/rm_infantry_c620.yaml"));
  VcanBridge bridge(config, "left");
  // The TCG guest on a shared host stalls for up to ~25 ms (the flood test prints it), more
  // than the presets' 10 ms watchdog and 8 ms command timeout, which the host tests check
  // exactly: here both get 50 ms, so a stall is not mistaken for a dead motor.
  auto motors = config.MotorsOnBus("left");
  for (auto& m : motors) {
    m.watchdog_s = 0.05;
    m.command_timeout_s = 0.05;
  }
  auto socket = Open({.filter_ids = MotorBus::FeedbackIds(motors)});
  MotorBus bus("left", motors, socket.get());
  bus.ConfigureAll();
  std::vector<std::pair<std::size_t, double>> torques;  // re-sent every cycle, as a controller
  // A TCG guest on a loaded host stalls for up to tens of ms (measured in the flood test), more
  // than the 10 ms watchdog: the newest fresh reading is kept instead of the last instant's.
  double last_fresh_hip_torque_nm = MotorState::kNaN;
  auto run_cycles = [&](int n) {
    std::int64_t next = MonotonicNowNs();
    for (int k = 0; k < n; ++k) {
      for (const auto& [i, t] : torques) (void)bus.SetTorque(i, t);
      next += 2'000'000;
      (void)bus.Cycle(next - 400'000);
      if (bus.state(0).freshness == Freshness::kFresh) {
        last_fresh_hip_torque_nm = bus.state(0).torque_nm;
      }
      timespec ts{static_cast<time_t>(next / 1'000'000'000),
                  static_cast<long>(next % 1'000'000'000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    }
  };
  // Under emulation (TCG) replies can be late: allow up to 1 s for registers and feedback;
  // ActivateAll() needs every motor fresh at that instant, so it is retried (it skips motors
  // already active).
  LifecycleStatus activated = LifecycleStatus::kNotVerified;
  for (int k = 0; k < 50 && activated != LifecycleStatus::kOk; ++k) {
    run_cycles(5);
    if (bus.limits_verified(0) && bus.limits_verified(1)) activated = bus.ActivateAll();
  }
  ASSERT_TRUE(bus.limits_verified(0));
  ASSERT_TRUE(bus.limits_verified(1));
  ASSERT_EQ(activated, LifecycleStatus::kOk);
  // A guest stall longer than the 50 ms enable window ends in enable_timeout (seen under TCG
  // on a loaded host): clear and re-activate, as a supervisor would, a few times at most.
  for (int attempt = 0; attempt < 5; ++attempt) {
    run_cycles(30);  // 60 ms: past the enable window
    bool all_active = true;
    for (std::size_t i = 0; i < bus.size(); ++i) {
      if (bus.state(i).lifecycle == Lifecycle::kActive) continue;
      all_active = false;
      if (bus.state(i).lifecycle == Lifecycle::kError) (void)bus.ClearError(i);
    }
    if (all_active) break;
    run_cycles(10);
    (void)bus.ActivateAll();
  }
  const auto hip = *bus.Find("left_hip_front");
  const auto wheel = *bus.Find("left_wheel");
  EXPECT_EQ(bus.SetTorque(hip, 12.0), CommandStatus::kOk);
  EXPECT_EQ(bus.SetTorque(wheel, 3.0), CommandStatus::kOk);
  torques = {{hip, 12.0}, {wheel, 3.0}};
  run_cycles(50);
  EXPECT_FALSE(bus.state(hip).command_timed_out);
  EXPECT_EQ(bus.state(hip).lifecycle, Lifecycle::kActive) << ToString(bus.state(hip).fault);
  EXPECT_EQ(bus.state(wheel).lifecycle, Lifecycle::kActive) << ToString(bus.state(wheel).fault);
  bridge.Stop();
  // DM8009 torque LSB 108 / 4095 = 0.026 N*m.
  EXPECT_NEAR(bridge.Emulator("left_hip_front").applied_torque_nm(), 12.0, 108.0 / 4095.0);
  // 3 N*m / 0.3 N*m/A = 10 A = 8192 raw.
  EXPECT_EQ(static_cast<C620Emulator&>(bridge.Emulator("left_wheel")).current_raw(), 8192);
  ASSERT_EQ(hip, 0u);
  EXPECT_NEAR(last_fresh_hip_torque_nm, 12.0, 2 * 108.0 / 4095.0)
      << bus.state(hip).feedback_frames << " feedback frames, " << bus.state(hip).command_timeouts
      << " command timeouts, " << bus.state(hip).stale_events << " stale events";
  EXPECT_GT(bus.state(wheel).feedback_frames, 50u) << "C620 streams at 1 kHz";
  EXPECT_EQ(bus.stats().unknown_id_frames, 0u);
}

bool HaveTool(const char* tool) {
  return std::system((std::string("command -v ") + tool + " >/dev/null 2>&1").c_str()) == 0;
}

int CanReceiverCount() {
  int n = 0;
  for (const char* f : {"/proc/net/can/rcvlist_all", "/proc/net/can/rcvlist_fil",
                        "/proc/net/can/rcvlist_sff"}) {  // NOLINT
    std::ifstream in(f);
    std::string line;
    // Entry lines look like "   vcan0     001    000007ff ..."; an empty list shows "(vcan0: no
    // entry)".
    while (std::getline(in, line)) {
      n += (line.find(" vcan0 ") != std::string::npos && line.find("no entry") == std::string::npos)
               ? 1
               : 0;
    }
  }
  return n;
}

TEST_F(SocketCan, InteropWithCanUtils) {
  if (!HaveTool("cansend") || !HaveTool("candump")) {
    if (VcanRequired()) FAIL() << "can-utils (cansend, candump) not on PATH";
    GTEST_SKIP() << "can-utils not installed";
  }
  auto t = Open({.filter_ids = {0x011}});
  // cansend -> our transport: the reference's DM feedback vector.
  ASSERT_EQ(std::system("cansend vcan0 011#1180008008001E20"), 0);
  CanFrame f;
  ASSERT_EQ(t->Receive(MonotonicNowNs() + 2'000'000'000, &f), ReceiveStatus::kFrame);
  EXPECT_EQ(f.id, 0x011u);
  EXPECT_EQ(f.data, (std::array<std::uint8_t, 8>{0x11, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20}));
  // our transport -> candump -L, parsed back with the candump-log parser.
  const std::string log = "/tmp/wheelleg_candump_interop.log";
  const int receivers = CanReceiverCount();
  ASSERT_EQ(std::system(("candump -L -n 1 -T 10000 vcan0,001:7FF > " + log + " &").c_str()), 0);
  for (int i = 0; i < 200 && CanReceiverCount() <= receivers; ++i) usleep(25'000);
  CanFrame cmd;
  cmd.id = 0x001;
  cmd.dlc = 8;
  cmd.data = {0x8A, 0x3C, 0x7F, 0xF0, 0xA3, 0x33, 0x38, 0x65};  // reference section 7 MIT vector
  ASSERT_EQ(t->Send(cmd), SendStatus::kOk);
  std::string line;
  for (int i = 0; i < 400 && line.empty(); ++i) {
    usleep(25'000);
    std::ifstream in(log);
    std::getline(in, line);
  }
  ASSERT_FALSE(line.empty()) << "candump printed nothing";
  std::string err;
  const auto parsed = ParseCandumpLine(line, &err);
  ASSERT_TRUE(parsed) << err << ": " << line;
  EXPECT_EQ(parsed->interface, "vcan0");
  EXPECT_EQ(parsed->frame.id, 0x001u);
  EXPECT_EQ(parsed->frame.data, cmd.data);
  std::remove(log.c_str());
}

nlohmann::json RunCli(const std::string& args, int* rc) {
  const std::string out = "/tmp/wheelleg_cli_out.json";
  const char* cli = std::getenv("WHEELLEG_CLI");
  if (cli == nullptr) {  // the callers skip without it; never build a command from null
    *rc = -1;
    return {};
  }
  const int status = std::system((std::string(cli) + " " + args + " > " + out).c_str());
  *rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  std::remove(out.c_str());
  return nlohmann::json::parse(text.str(), nullptr, false);
}

TEST_F(SocketCan, BringUpToolsAgainstAnEmulatedDamiaoMotor) {
  if (std::getenv("WHEELLEG_CLI") == nullptr) {
    if (VcanRequired()) FAIL() << "WHEELLEG_CLI (path of the wheelleg binary) not set";
    GTEST_SKIP() << "WHEELLEG_CLI not set";
  }
  // dm_balance's left_hip_front (CAN_ID 1, MST_ID 0x11, DM4310) emulated behind vcan0.
  const CanConfig config = test::LoadCanConfig(SourcePath("config/dm_balance.yaml"));
  VcanBridge bridge(config, "left");
  auto& dm = static_cast<DmMotorEmulator&>(bridge.Emulator("left_hip_front"));
  int rc = -1;
  nlohmann::json j = RunCli(
      "can read-limits --bus vcan0 --motor dm:1 --master-id 0x11 --json --timeout-ms 2000", &rc);
  EXPECT_EQ(rc, 0);
  ASSERT_TRUE(j.is_object()) << j;
  EXPECT_DOUBLE_EQ(j["position_max_rad"].get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(j["velocity_max_radps"].get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(j["torque_max_nm"].get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(j["control_mode"].get<double>(), 1.0);
  j = RunCli("can enable --bus vcan0 --motor dm:1 --master-id 0x11 --json --timeout-ms 2000", &rc);
  EXPECT_EQ(rc, 0);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["status"], "enabled");
  EXPECT_EQ(dm.status(), DmStatus::kEnabled);
  j = RunCli("can disable --bus vcan0 --motor dm:1 --master-id 0x11 --json --timeout-ms 2000", &rc);
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(j["status"], "disabled");
  EXPECT_EQ(dm.status(), DmStatus::kDisabled);
  // A motor that is not there: clear error, exit 1.
  j = RunCli("can enable --bus vcan0 --motor dm:9 --master-id 0x19 --json --timeout-ms 200", &rc);
  EXPECT_EQ(rc, 1);
  EXPECT_TRUE(j.is_object() && j["reply"].is_null());
}

}  // namespace
}  // namespace wheelleg::drivers
