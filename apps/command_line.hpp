#pragma once
/// @file command_line.hpp
/// Strict flag parsing for the `wheelleg` subcommands. An unknown flag, a missing value or a
/// malformed number throws UsageError naming the flag; `main` prints it and exits with 2.

#include <functional>
#include <map>
#include <ostream>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "wheelleg/common/range.hpp"

namespace wheelleg::apps {

/// A CLI usage mistake (unknown flag, missing or malformed value). Exit code 2.
class UsageError : public std::runtime_error {
 public:
  explicit UsageError(const std::string& message) : std::runtime_error(message) {}
};

/// One flag of a subcommand. `takes_value` false makes a boolean switch (--json).
struct FlagSpec {
  std::string name;          ///< without the leading "--"
  std::string value_name;    ///< e.g. "FILE", "L_M"; empty for a switch
  std::string help;
  std::string default_text;  ///< shown in --help; empty: required or no default
  bool required = false;
};

/// Parsed flags of one subcommand.
class CommandLine {
 public:
  /// `usage` is the first help line, e.g. "wheelleg lqr [flags]".
  CommandLine(std::string usage, std::string description, std::vector<FlagSpec> flags);

  /// Parses `args` (everything after the subcommand). Throws UsageError. Returns false if
  /// --help was given (help has then been written to `out`).
  bool Parse(std::span<const std::string> args, std::ostream& out);

  [[nodiscard]] bool Has(const std::string& name) const;
  /// Value of a flag; throws UsageError if absent.
  [[nodiscard]] std::string Get(const std::string& name) const;
  [[nodiscard]] std::string GetOr(const std::string& name, const std::string& fallback) const;
  /// Finite number within `range`; throws UsageError naming the flag otherwise.
  [[nodiscard]] double Number(const std::string& name, const common::Range& range) const;
  [[nodiscard]] double NumberOr(const std::string& name, double fallback,
                                const common::Range& range) const;
  [[nodiscard]] long Integer(const std::string& name, long min_value, long max_value) const;
  [[nodiscard]] long IntegerOr(const std::string& name, long fallback, long min_value,
                               long max_value) const;
  /// Comma-separated numbers ("1,0.07,10"); `count` 0 means any.
  [[nodiscard]] std::vector<double> Numbers(const std::string& name, std::size_t count,
                                            const common::Range& range) const;
  /// Value that must be one of `allowed`.
  [[nodiscard]] std::string Choice(const std::string& name, const std::vector<std::string>& allowed,
                                   const std::string& fallback) const;

  [[nodiscard]] std::string Help() const;

 private:
  std::string usage_;
  std::string description_;
  std::vector<FlagSpec> flags_;
  std::map<std::string, std::string> values_;
};

/// Parses a number with nothing left over; throws UsageError naming `what`.
double ParseNumber(const std::string& text, const std::string& what, const common::Range& range);

/// A subcommand: `run` gets the arguments after the subcommand word and returns the exit code.
struct Subcommand {
  std::string name;
  std::string summary;
  std::function<int(std::span<const std::string>, std::ostream&, std::ostream&)> run;
};

}  // namespace wheelleg::apps
