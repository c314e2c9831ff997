// can_emulator ROBOT_YAML [--silent MOTOR]... [--wrong-limits]: the motors of a robot file's can:
// section, emulated behind the SocketCAN interfaces the file names (e.g. dm_balance: can0 and can1,
// created as vcan inside the can-vm.sh VM). Frames received on an interface enter the virtual bus
// of that name, emulator replies leave through the interface. Prints "ready" on stdout once every
// interface is open and runs until SIGTERM / SIGINT. A test tool: the README's CAN commands run
// against it (tests/apps/readme_commands.sh), and so does `wheelleg run`
// (tests/apps/run_command_vm.sh). Faults: --silent MOTOR (repeatable) makes that motor never
// answer; --wrong-limits gives every DM motor the PMAX/VMAX/TMAX registers {pi, 30, 10} (a motor
// flashed with PMAX = pi).
#include <csignal>
#include <cstdio>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/motor_emulator.hpp"
#include "wheelleg/drivers/socketcan.hpp"
#include "wheelleg/drivers/virtual_bus.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

using wheelleg::drivers::CanFrame;

// Forwards the virtual bus's frames (the emulators' replies) to the SocketCAN interface.
class Bridge : public wheelleg::drivers::VirtualBusNode {
 public:
  Bridge(std::unique_ptr<wheelleg::drivers::SocketCanTransport> socket,
         wheelleg::drivers::VirtualBus* bus)
      : socket_(std::move(socket)), bus_(bus) {
    bus_->Attach(this);
  }
  ~Bridge() override { bus_->Detach(this); }
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;
  void OnFrame(const CanFrame& frame, std::int64_t) noexcept override {
    if (!frame.error) (void)socket_->Send(frame);
  }
  // Moves what the interface received onto the virtual bus; waits at most `wait_ns`.
  void Pump(std::int64_t t0_ns, std::int64_t wait_ns) {
    CanFrame f;
    using wheelleg::drivers::MonotonicNowNs;
    while (socket_->Receive(MonotonicNowNs() + wait_ns, &f) ==
           wheelleg::drivers::ReceiveStatus::kFrame) {
      bus_->AdvanceTo(MonotonicNowNs() - t0_ns);
      (void)bus_->Transmit(f, this);
      wait_ns = 0;
    }
    bus_->AdvanceTo(MonotonicNowNs() - t0_ns);
  }

 private:
  std::unique_ptr<wheelleg::drivers::SocketCanTransport> socket_;
  wheelleg::drivers::VirtualBus* bus_;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> silent;
  bool wrong_limits = false, usage = argc < 2;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--silent" && i + 1 < argc) {
      silent.emplace_back(argv[++i]);
    } else if (a == "--wrong-limits") {
      wrong_limits = true;
    } else {
      usage = true;
    }
  }
  if (usage) {
    std::fprintf(stderr, "usage: can_emulator ROBOT_YAML [--silent MOTOR]... [--wrong-limits]\n");
    return 2;
  }
  try {
    namespace d = wheelleg::drivers;
    const auto root = wheelleg::common::ConfigSection::LoadFile(argv[1]);
    for (const auto& k : root.Keys()) {
      if (k != "can") root.MarkRead(k);
    }
    const d::CanConfig config = d::CanConfig::FromConfig(root.Section("can"));
    d::VirtualCanNetwork network;
    d::EmulatorOptions options;
    if (wrong_limits) {
      options.override_limits = true;
      options.register_limits = {3.14159265, 30.0, 10.0};
    }
    const auto emulators = d::MakeEmulators(config, &network, options);
    for (const auto& name : silent) {
      bool found = false;
      for (const auto& e : emulators) {
        if (e->config().name == name) {
          e->SetSilent(true);
          found = true;
        }
      }
      if (!found) {
        std::fprintf(stderr, "can_emulator: --silent %s: no such motor\n", name.c_str());
        return 2;
      }
    }
    std::vector<std::unique_ptr<Bridge>> bridges;
    for (const auto& bus : config.buses) {
      bridges.push_back(std::make_unique<Bridge>(d::SocketCanTransport::Open(bus.interface),
                                                 network.Find(bus.name)));
    }
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGINT, OnSignal);
    std::printf("ready: %zu motors on %zu interfaces\n", emulators.size(), bridges.size());
    std::fflush(stdout);
    const std::int64_t t0 = d::MonotonicNowNs();
    while (g_stop == 0) {
      for (auto& b : bridges) b->Pump(t0, 200'000);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "can_emulator: %s\n", e.what());
    return 1;
  }
  return 0;
}
