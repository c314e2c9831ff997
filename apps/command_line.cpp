#include "command_line.hpp"

#include <cmath>
#include <exception>
#include <nlohmann/json.hpp>
#include <sstream>
#include <streambuf>

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::apps {

CommandLine::CommandLine(std::string usage, std::string description, std::vector<FlagSpec> flags)
    : usage_(std::move(usage)), description_(std::move(description)), flags_(std::move(flags)) {}

bool CommandLine::Parse(std::span<const std::string> args, std::ostream& out) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      out << Help();
      return false;
    }
    if (a.rfind("--", 0) != 0)
      throw UsageError("unexpected argument '" + a + "' (flags start with --)");
    std::string name = a.substr(2);
    std::string value;
    bool has_inline_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_inline_value = true;
    }
    const FlagSpec* spec = nullptr;
    for (const auto& f : flags_) {
      if (f.name == name) spec = &f;
    }
    if (!spec) throw UsageError("unknown flag --" + name + " (see --help)");
    if (values_.count(name)) throw UsageError("flag --" + name + " given twice");
    if (spec->value_name.empty()) {
      if (has_inline_value) throw UsageError("flag --" + name + " takes no value");
      values_[name] = "true";
      continue;
    }
    if (!has_inline_value) {
      if (i + 1 >= args.size())
        throw UsageError("flag --" + name + " needs a value " + spec->value_name);
      value = args[++i];
    }
    values_[name] = value;
  }
  for (const auto& f : flags_) {
    if (f.required && !values_.count(f.name)) throw UsageError("missing required flag --" + f.name);
  }
  return true;
}

bool CommandLine::Has(const std::string& name) const { return values_.count(name) > 0; }

std::string CommandLine::Get(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw UsageError("missing required flag --" + name);
  return it->second;
}

std::string CommandLine::GetOr(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

double ParseNumber(const std::string& text, const std::string& what, const common::Range& range) {
  double v = 0.0;
  std::size_t used = 0;
  try {
    v = std::stod(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != text.size()) throw UsageError(what + " = '" + text + "': not a number");
  if (!range.Contains(v)) {
    throw UsageError(what + " = " + text + ": out of range, allowed " + range.ToString());
  }
  return v;
}

double CommandLine::Number(const std::string& name, const common::Range& range) const {
  return ParseNumber(Get(name), "--" + name, range);
}

double CommandLine::NumberOr(const std::string& name, double fallback,
                             const common::Range& range) const {
  return Has(name) ? Number(name, range) : fallback;
}

long CommandLine::Integer(const std::string& name, long min_value, long max_value) const {
  const double v = ParseNumber(
      Get(name), "--" + name,
      common::Range::Closed(static_cast<double>(min_value), static_cast<double>(max_value)));
  if (std::floor(v) != v)
    throw UsageError("--" + name + " = " + Get(name) + ": must be an integer");
  return static_cast<long>(v);
}

long CommandLine::IntegerOr(const std::string& name, long fallback, long min_value,
                            long max_value) const {
  return Has(name) ? Integer(name, min_value, max_value) : fallback;
}

std::vector<double> CommandLine::Numbers(const std::string& name, std::size_t count,
                                         const common::Range& range) const {
  const std::string text = Get(name);
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    out.push_back(
        ParseNumber(item, "--" + name + " item " + std::to_string(out.size() + 1), range));
  }
  if (out.empty() || (count != 0 && out.size() != count)) {
    throw UsageError("--" + name + " = '" + text + "': expected " +
                     (count ? std::to_string(count) : std::string("at least 1")) +
                     " comma-separated numbers, got " + std::to_string(out.size()));
  }
  return out;
}

std::string CommandLine::Choice(const std::string& name, const std::vector<std::string>& allowed,
                                const std::string& fallback) const {
  std::string v = GetOr(name, fallback);
  for (const auto& a : allowed) {
    if (a == v) return v;
  }
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : "|") + a;
  throw UsageError("--" + name + " = '" + v + "': must be one of " + list);
}

std::string CommandLine::Help() const {
  std::ostringstream os;
  os << "usage: " << usage_ << "\n\n" << description_ << "\n\nflags:\n";
  for (const auto& f : flags_) {
    std::string left = "  --" + f.name + (f.value_name.empty() ? "" : " " + f.value_name);
    os << left;
    for (std::size_t i = left.size(); i < 30; ++i) os << ' ';
    os << ' ' << f.help;
    if (f.required) os << " (required)";
    if (!f.default_text.empty()) os << " [default: " << f.default_text << "]";
    os << "\n";
  }
  os << "  --help                        this text\n";
  return os.str();
}

std::string_view ToString(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::kUsage:
      return "usage";
    case ErrorKind::kConfig:
      return "config";
    case ErrorKind::kRuntime:
      return "runtime";
  }
  return "runtime";
}

bool WantsJson(std::span<const std::string> args) {
  for (const auto& a : args) {
    if (a == "--json") return true;
  }
  return false;
}

namespace {

nlohmann::ordered_json ErrorObject(ErrorKind kind, const std::string& message, int exit_code) {
  nlohmann::ordered_json e;
  e["kind"] = std::string(ToString(kind));
  e["message"] = message;
  e["exit_code"] = exit_code;
  return e;
}

// Writes everything to two stream buffers (the real stderr and a copy kept for the JSON error).
class TeeBuf : public std::streambuf {
 public:
  TeeBuf(std::streambuf* a, std::streambuf* b) : a_(a), b_(b) {}

 protected:
  int overflow(int c) override {
    if (c == traits_type::eof()) return traits_type::not_eof(c);
    const char ch = traits_type::to_char_type(c);
    a_->sputc(ch);
    b_->sputc(ch);
    return c;
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    a_->sputn(s, n);
    b_->sputn(s, n);
    return n;
  }
  int sync() override { return a_->pubsync() | b_->pubsync(); }

 private:
  std::streambuf* a_;
  std::streambuf* b_;
};

std::string Trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

std::string ErrorJson(ErrorKind kind, const std::string& message, int exit_code) {
  nlohmann::ordered_json j;
  j["error"] = ErrorObject(kind, message, exit_code);
  return j.dump();
}

int RunSubcommand(const Subcommand& command, std::span<const std::string> args, std::ostream& out,
                  std::ostream& err) {
  const bool json = WantsJson(args);
  std::ostringstream held_out;
  std::ostringstream err_copy;
  TeeBuf tee(err.rdbuf(), err_copy.rdbuf());
  std::ostream tee_err(&tee);
  std::ostream& run_out = json ? static_cast<std::ostream&>(held_out) : out;
  std::ostream& run_err = json ? tee_err : err;

  const std::string prefix = "wheelleg " + command.name + ": ";
  int code = 0;
  ErrorKind kind = ErrorKind::kRuntime;
  std::string message;
  try {
    code = command.run(args, run_out, run_err);
    if (code != 0) {
      kind = code == 2 ? ErrorKind::kUsage : ErrorKind::kRuntime;
      message = Trimmed(err_copy.str());
      if (message.empty()) message = "failed with exit code " + std::to_string(code);
    }
  } catch (const UsageError& e) {
    err << prefix << e.what() << "\n";
    code = 2;
    kind = ErrorKind::kUsage;
    message = e.what();
  } catch (const common::ConfigError& e) {
    err << prefix << "configuration error: " << e.what() << "\n";
    code = 1;
    kind = ErrorKind::kConfig;
    message = e.what();
  } catch (const std::exception& e) {
    err << prefix << "error: " << e.what() << "\n";
    code = 1;
    kind = ErrorKind::kRuntime;
    message = e.what();
  } catch (...) {
    err << prefix << "error: unknown exception\n";
    code = 1;
    kind = ErrorKind::kRuntime;
    message = "unknown exception";
  }
  run_err.flush();
  if (!json) return code;
  const std::string text = held_out.str();
  if (code == 0) {
    out << text;
    return code;
  }
  // One JSON object (a result with a failed status): "error" is added to it.
  // Anything else (nothing, one object per line, text): the error object follows on its own line.
  nlohmann::ordered_json whole;
  bool single_object = false;
  try {
    whole = nlohmann::ordered_json::parse(text);
    single_object = whole.is_object();
  } catch (const nlohmann::json::exception&) {
    single_object = false;
  }
  if (single_object) {
    nlohmann::ordered_json e;
    e["kind"] = std::string(ToString(kind));
    e["message"] = message;
    e["exit_code"] = code;
    whole["error"] = e;
    // Keep the subcommand's layout (indented if it was printed over several lines).
    const bool indented = text.find('\n') + 1 < text.size();
    out << (indented ? whole.dump(2) : whole.dump()) << "\n";
  } else {
    out << text;
    if (!text.empty() && text.back() != '\n') out << "\n";
    out << ErrorJson(kind, message, code) << "\n";
  }
  return code;
}

}  // namespace wheelleg::apps
