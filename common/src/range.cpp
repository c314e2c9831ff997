#include "wheelleg/common/range.hpp"

#include <charconv>
#include <cmath>

namespace wheelleg::common {

Range Range::Positive(double max_value) { return Range{0.0, max_value, true, false}; }
Range Range::NonNegative(double max_value) { return Range{0.0, max_value, false, false}; }
Range Range::Closed(double lo, double hi) { return Range{lo, hi, false, false}; }
Range Range::Finite() { return Range{}; }

bool Range::Contains(double value) const {
  if (!std::isfinite(value)) return false;
  if (min_exclusive ? !(value > min) : !(value >= min)) return false;
  if (max_exclusive ? !(value < max) : !(value <= max)) return false;
  return true;
}

std::string Range::ToString() const {
  std::string s = min_exclusive ? "(" : "[";
  s += std::isinf(min) ? "-inf" : FormatNumber(min);
  s += ", ";
  s += std::isinf(max) ? "inf" : FormatNumber(max);
  s += max_exclusive ? ")" : "]";
  if (std::isinf(min) && std::isinf(max)) s += " (finite)";
  return s;
}

std::string FormatNumber(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  if (ec != std::errc()) return "?";
  return std::string(buf, end);
}

}  // namespace wheelleg::common
