#pragma once
// Configuration-time checks shared by the estimation configs (throw common::ConfigError).
#include <string>

#include "wheelleg/common/range.hpp"

namespace wheelleg::estimation::internal {

/// Throws common::ConfigError "<section>.<field> = <value>: must be in <range>" unless the value
/// is finite and inside `range`.
void CheckField(const std::string& section, const std::string& field, double value,
                const common::Range& range);

}  // namespace wheelleg::estimation::internal
