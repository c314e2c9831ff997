#pragma once
// A robot's CAN configuration running on the virtual bus with its motor emulators: one
// MotorBus per configured bus. Used by the motor-bus tests and the benchmark.
#include <memory>
#include <string>
#include <vector>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/motor_bus.hpp"
#include "wheelleg/drivers/motor_emulator.hpp"
#include "wheelleg/drivers/virtual_bus.hpp"

namespace wheelleg::drivers::test {

inline CanConfig LoadCanConfig(const std::string& path) {
  const auto root = common::ConfigSection::LoadFile(path);
  for (const auto& k : root.Keys()) {
    if (k != "can") root.MarkRead(k);
  }
  return CanConfig::FromConfig(root.Section("can"));
}

inline CanConfig CanConfigFromYaml(const std::string& yaml) {
  return CanConfig::FromConfig(common::ConfigSection::FromString(yaml, "test.yaml").Section("can"));
}

struct Rig {
  explicit Rig(CanConfig c, EmulatorOptions options = {}) : config(std::move(c)) {
    emulators = MakeEmulators(config, &network, options);
    for (const auto& b : config.buses) {
      VirtualBus* bus = network.Find(b.name);
      VirtualCanPort& port = bus->AddPort("host");
      const auto motors = config.MotorsOnBus(b.name);
      port.SetFilters(MotorBus::FeedbackIds(motors));
      ports.push_back(&port);
      buses.push_back(std::make_unique<MotorBus>(b.name, motors, &port));
    }
    period_ns = static_cast<std::int64_t>(1e9 / config.loop_rate_hz);
  }
  /// One control period on every bus: cycle until 80 % of the period, then idle to its end.
  void Cycle() {
    for (std::size_t i = 0; i < buses.size(); ++i) {
      const std::int64_t start = ports[i]->NowNs();
      last_reports.resize(buses.size());
      last_reports[i] = buses[i]->Cycle(start + period_ns * 8 / 10);
      network.Find(config.buses[i].name)->AdvanceTo(start + period_ns);
    }
  }
  void CycleN(int n) {
    for (int i = 0; i < n; ++i) Cycle();
  }
  /// Configure everything and cycle until the DM registers are verified (6 cycles: TIMEOUT
  /// write, PMAX/VMAX/TMAX reads, a refresh, one spare).
  void ConfigureAndVerify() {
    for (auto& b : buses) b->ConfigureAll();
    CycleN(6);
  }
  /// ConfigureAndVerify(), then activate everything.
  void BringUp() {
    ConfigureAndVerify();
    for (auto& b : buses) (void)b->ActivateAll();
    CycleN(2);
  }
  MotorEmulator& Emulator(const std::string& name) {
    for (auto& e : emulators) {
      if (e->config().name == name) return *e;
    }
    throw std::runtime_error("no emulator " + name);
  }
  /// (bus index, motor index) of a motor.
  std::pair<MotorBus*, std::size_t> Motor(const std::string& name) {
    for (auto& b : buses) {
      if (auto i = b->Find(name)) return {b.get(), *i};
    }
    throw std::runtime_error("no motor " + name);
  }
  const MotorState& State(const std::string& name) {
    auto [b, i] = Motor(name);
    return b->state(i);
  }

  CanConfig config;
  VirtualCanNetwork network;
  std::vector<std::unique_ptr<MotorEmulator>> emulators;
  std::vector<VirtualCanPort*> ports;
  std::vector<std::unique_ptr<MotorBus>> buses;
  std::vector<CycleReport> last_reports;
  std::int64_t period_ns = 0;
};

}  // namespace wheelleg::drivers::test
