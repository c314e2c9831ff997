#pragma once
/// @file range.hpp
/// An allowed interval for a configuration value or a CLI flag, with a printable form, so every
/// error message can state the allowed range it was checked against.

#include <limits>
#include <string>

namespace wheelleg::common {

/// Closed or half-open interval [min, max] with optional exclusive ends.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;
  bool max_exclusive = false;

  /// (0, max]: a strictly positive physical quantity with a sanity upper bound.
  static Range Positive(double max_value = std::numeric_limits<double>::infinity());
  /// [0, max].
  static Range NonNegative(double max_value = std::numeric_limits<double>::infinity());
  /// [lo, hi].
  static Range Closed(double lo, double hi);
  /// Any finite value.
  static Range Finite();

  /// True for a finite value inside the interval.
  [[nodiscard]] bool Contains(double value) const;
  /// "(0, 1000]" style text.
  [[nodiscard]] std::string ToString() const;
};

/// Shortest round-trip text of a double (for error messages and JSON-like output).
std::string FormatNumber(double value);

}  // namespace wheelleg::common
