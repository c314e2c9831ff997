#pragma once
/// @file config_section.hpp
/// Strict, validated reading of YAML configuration files.
///
/// Every value is read through a ConfigSection, which knows the file it came from and the dotted
/// key path ("dynamics.wheel.mass_kg"). A bad value throws ConfigError with a message of the form
///
///     config/dm_balance.yaml: dynamics.wheel.mass_kg = -0.6: must be in (0, 100] (allowed range)
///
/// naming the file, the key, the value and the allowed range. Keys that are present but never
/// read are rejected by Finish() ("unknown key"), so a typo never silently falls back to a
/// default. Configuration time only: this throws, and is never used on the real-time path.
///
/// Collecting mode (`wheelleg check`, robot/robot_check.hpp): after CollectProblems(&list) on a
/// section, that section and every section taken from it record each problem in `list` (with
/// the message the normal mode throws) instead of throwing, and go on:
///   - a getter that finds a missing or bad value records it and returns a PLACEHOLDER: a
///     number inside the allowed range (its midpoint), the first allowed string (else ""),
///     false; a sequence keeps its good entries and records every bad one;
///   - a missing or non-mapping sub-section is one problem; reading it gives placeholders
///     without recording anything more (so one missing section is not a problem per key);
///   - Finish() records every unknown key, not only the first;
///   - Reject() is the record-or-throw of the FromConfig functions' own checks (cross-field,
///     uniqueness); a key records only its first problem, so a check applied to a placeholder
///     (its key already has a problem) adds nothing.
/// The result of a FromConfig run in collecting mode is therefore meaningless wherever a problem
/// was recorded: the caller must use it only to list problems, never as a configuration (Clean()
/// tells whether any problem was recorded in a section). A check of one value against another
/// skips or widens its bound when the other one is Bad(). Normal mode (the default) behaves
/// exactly as without this: the first problem throws ConfigError.

#include <cstddef>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "wheelleg/common/range.hpp"

namespace YAML {
class Node;
}

namespace wheelleg::common {

/// A configuration value, key or file that is wrong. what() names file, key, value and range.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& message) : std::runtime_error(message) {}
};

/// A view of one YAML mapping with the keys read from it tracked.
class ConfigSection {
 public:
  /// Parses a YAML file; throws ConfigError if it cannot be read or parsed, or is not a mapping.
  /// The whole document is checked first: every mapping key must be a plain scalar and appear
  /// only once (YAML parsers silently keep the first of duplicate keys; we reject them), nesting
  /// is limited to 64 levels and the document to 200000 nodes. With `structure_problems` null
  /// such a problem throws (one ConfigError, one line per problem); otherwise the problems are
  /// appended there and the section is returned (first occurrence of a duplicate key wins), so a
  /// checker can go on and report everything else too. Never lets a yaml-cpp exception escape.
  static ConfigSection LoadFile(const std::string& file_path,
                                std::vector<std::string>* structure_problems = nullptr);
  /// Parses YAML text as LoadFile; `source_name` is used in error messages in place of a file.
  static ConfigSection FromString(const std::string& yaml_text, const std::string& source_name,
                                  std::vector<std::string>* structure_problems = nullptr);

  ConfigSection(const ConfigSection&);
  ConfigSection& operator=(const ConfigSection&);
  ConfigSection(ConfigSection&&) noexcept;
  ConfigSection& operator=(ConfigSection&&) noexcept;
  ~ConfigSection();

  [[nodiscard]] bool Has(std::string_view key) const;

  /// Required sub-mapping.
  [[nodiscard]] ConfigSection Section(std::string_view key) const;
  /// Optional sub-mapping.
  [[nodiscard]] std::optional<ConfigSection> OptionalSection(std::string_view key) const;

  /// Required finite number within `range`.
  [[nodiscard]] double Number(std::string_view key, const Range& range) const;
  /// Optional number (default when absent); validated when present.
  [[nodiscard]] double NumberOr(std::string_view key, double default_value,
                                const Range& range) const;
  /// Required integer in [min_value, max_value].
  [[nodiscard]] long Integer(std::string_view key, long min_value, long max_value) const;
  /// Required sequence of numbers, each within `range`; `count` 0 means any non-zero length.
  [[nodiscard]] std::vector<double> Numbers(std::string_view key, std::size_t count,
                                            const Range& range) const;
  /// Required string; if `allowed` is non-empty the value must be one of them.
  [[nodiscard]] std::string String(std::string_view key,
                                   const std::vector<std::string>& allowed = {}) const;
  /// Optional string.
  [[nodiscard]] std::string StringOr(std::string_view key, const std::string& default_value,
                                     const std::vector<std::string>& allowed = {}) const;
  /// Required boolean.
  [[nodiscard]] bool Bool(std::string_view key) const;
  /// Optional boolean.
  [[nodiscard]] bool BoolOr(std::string_view key, bool default_value) const;

  /// Keys of this mapping, in file order (for sections keyed by name, e.g. motors).
  [[nodiscard]] std::vector<std::string> Keys() const;
  /// Marks a key as consumed without reading it through this class.
  void MarkRead(std::string_view key) const;

  /// Throws ConfigError for the first key present but never read ("unknown key").
  void Finish() const;

  /// Throws ConfigError "<file>: <path.key> = <value_text>: <problem>" (cross-field checks),
  /// also in collecting mode (for a problem after which this section cannot be read on).
  [[noreturn]] void Fail(std::string_view key, const std::string& value_text,
                         const std::string& problem) const;
  /// Record-or-throw: in normal mode exactly Fail(); in collecting mode records the same message
  /// (unless `key` already has a problem: only a key's first problem is listed) and returns.
  void Reject(std::string_view key, const std::string& value_text,
              const std::string& problem) const;

  /// Switches this section, and every section taken from it from now on, to collecting mode:
  /// problems are appended to `problems` (which must outlive them) instead of thrown.
  void CollectProblems(std::vector<std::string>* problems);
  /// True in collecting mode.
  [[nodiscard]] bool collecting() const;
  /// Collecting mode: true if a problem was recorded at `key` of this section, inside it, or at
  /// an enclosing section (its value is then a placeholder). Always false in normal mode.
  [[nodiscard]] bool Bad(std::string_view key) const;
  /// Collecting mode: true if no problem was recorded in this section (or inside it, or at an
  /// enclosing section). Always true in normal mode (a problem throws).
  [[nodiscard]] bool Clean() const;
  /// Marks every key of this section as read: Finish() then reports none. For a FromConfig
  /// whose selector key (e.g. `protocol`, `model`) is Bad(): the keys it would select are unknown.
  void MarkAllRead() const;

  /// Dotted key path of this section ("" at the top level).
  [[nodiscard]] const std::string& path() const;
  /// File (or source name) this section came from.
  [[nodiscard]] const std::string& file() const;
  /// Dotted path of a key inside this section.
  [[nodiscard]] std::string KeyPath(std::string_view key) const;

 private:
  struct Impl;
  explicit ConfigSection(std::unique_ptr<Impl> impl);
  // Required value: false (recorded, or silently in a placeholder section) when it cannot be
  // read; throws in normal mode.
  [[nodiscard]] bool Lookup(std::string_view key, YAML::Node* out) const;
  // Record-or-throw of a complete message about `key`.
  void Record(std::string_view key, const std::string& message) const;
  [[nodiscard]] bool BadPath(const std::string& path) const;
  std::unique_ptr<Impl> impl_;
};

/// Throws ConfigError "<source>: <name> = <value>: out of range, allowed <range>" unless `value`
/// is inside `range` (for validating parameter structs built in code rather than read from YAML).
void RequireInRange(const std::string& source, const std::string& name, double value,
                    const Range& range);

}  // namespace wheelleg::common
