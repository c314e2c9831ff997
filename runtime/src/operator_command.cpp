#include "wheelleg/runtime/operator_command.hpp"

#include <cmath>
#include <string>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/common/range.hpp"

namespace wheelleg::runtime {

ScriptedOperatorSource::ScriptedOperatorSource(std::vector<OperatorCommand> script)
    : script_(std::move(script)) {
  for (std::size_t i = 0; i < script_.size(); ++i) {
    const double t = script_[i].stamp_s;
    if (!std::isfinite(t) || (i > 0 && t < script_[i - 1].stamp_s)) {
      throw common::ConfigError("operator script entry " + std::to_string(i) +
                                ": stamp_s = " + common::FormatNumber(t) +
                                ": must be finite and not before the previous entry");
    }
  }
}

bool ScriptedOperatorSource::Poll(double now_s, OperatorCommand* command) noexcept {
  if (command == nullptr) return false;
  bool any = false;
  ModeRequest request = ModeRequest::kNone;
  bool estop = false;
  while (next_ < script_.size() && script_[next_].stamp_s <= now_s) {
    *command = script_[next_++];
    if (command->request != ModeRequest::kNone) request = command->request;
    estop = estop || command->estop;
    any = true;
  }
  if (!any) {
    command->request = ModeRequest::kNone;  // an edge is delivered once
    return false;
  }
  command->request = request;
  command->estop = estop;
  command->sequence = ++sequence_;
  return true;
}

}  // namespace wheelleg::runtime
