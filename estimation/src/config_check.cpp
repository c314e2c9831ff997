#include "config_check.hpp"

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::estimation::internal {

void CheckField(const std::string& section, const std::string& field, double value,
                const common::Range& range) {
  if (range.Contains(value)) return;
  throw common::ConfigError(section + "." + field + " = " + common::FormatNumber(value) +
                            ": must be in " + range.ToString());
}

}  // namespace wheelleg::estimation::internal
