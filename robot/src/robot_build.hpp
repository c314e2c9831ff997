#pragma once
// Internal: the one validation pass shared by LoadRobotConfig (stop at the first problem) and
// CheckRobotFile (collect every problem).
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::robot::internal {

/// Where problems go: thrown (problems == nullptr) or collected.
class ProblemSink {
 public:
  explicit ProblemSink(std::vector<std::string>* problems) : problems_(problems) {}
  [[nodiscard]] bool collecting() const { return problems_ != nullptr; }
  /// Records (or throws) one complete message; a multi-line message is one problem per line.
  void Add(const std::string& message);
  /// Runs `f`; a ConfigError it throws is recorded. Returns false if it threw or recorded a
  /// problem (collecting mode: the section's values are then placeholders, never to be used).
  template <class F>
  bool Stage(F&& f) {
    if (!collecting()) {
      f();
      return true;
    }
    const std::size_t before = problems_->size();
    try {
      f();
    } catch (const common::ConfigError& e) {
      Add(e.what());
    }
    return problems_->size() == before;
  }

 private:
  std::vector<std::string>* problems_;
};

/// Validates the whole file; returns the config when every section parsed (cross-section
/// problems are reported to the sink but still return the config). With `check_bus_load` (and
/// not collecting: the checker reports every bus itself) the bus-load limit is validated.
std::optional<RobotConfig> Build(const common::ConfigSection& root, ProblemSink* sink,
                                 bool check_bus_load = true);

}  // namespace wheelleg::robot::internal
