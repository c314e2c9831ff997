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
#include <string_view>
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
  std::string name;        ///< without the leading "--"
  std::string value_name;  ///< e.g. "FILE", "L_M"; empty for a switch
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

/// What went wrong, for the JSON error object: a CLI mistake (exit 2), a bad configuration file
/// (common::ConfigError, exit 1) or a failure while running (any other exception, or a
/// subcommand returning a non-zero code itself).
enum class ErrorKind { kUsage, kConfig, kRuntime };

/// "usage", "config", "runtime".
[[nodiscard]] std::string_view ToString(ErrorKind kind) noexcept;

/// True if `args` contains the switch --json.
[[nodiscard]] bool WantsJson(std::span<const std::string> args);

/// The error object printed on stdout with --json:
/// {"error": {"kind": "usage|config|runtime", "message": "...", "exit_code": N}}.
[[nodiscard]] std::string ErrorJson(ErrorKind kind, const std::string& message, int exit_code);

/// Runs `command` on `args` (the arguments after the subcommand word) with the error policy of
/// every subcommand:
/// - UsageError: "wheelleg NAME: message" on `err`, exit 2; common::ConfigError: "wheelleg NAME:
///   configuration error: message", exit 1; any other exception: "wheelleg NAME: error: message",
///   exit 1; a non-zero code returned by the subcommand is kept (its message is what it wrote on
///   `err`).
/// - With --json, the subcommand's stdout is held back until it ends. On success it is written
///   unchanged. On failure stdout carries {"kind": "usage|config|runtime", "message": ...,
///   "exit_code": N} under the key "error": if the subcommand had written exactly one JSON
///   object (a result with a failed status), "error" is added to that object (same layout, stdout
///   stays one JSON document); otherwise (nothing, one object per line, text) its output is kept
///   and the line {"error": {...}} follows as the last line. For an error returned by the
///   subcommand (no exception), the message is what it wrote on `err`.
int RunSubcommand(const Subcommand& command, std::span<const std::string> args, std::ostream& out,
                  std::ostream& err);

}  // namespace wheelleg::apps
