#include "wheelleg/common/config_section.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>

namespace wheelleg::common {

namespace {

// Collecting mode: where problems go, and the dotted paths that have one (shared by every
// section of the document taken after CollectProblems).
struct Collector {
  std::vector<std::string>* problems = nullptr;
  std::set<std::string> bad_paths;
};

}  // namespace

struct ConfigSection::Impl {
  YAML::Node node;
  std::string file;
  std::string path;
  // Shared so copies of a section (and re-fetched sub-sections) see the same bookkeeping.
  std::shared_ptr<std::set<std::string>> read_keys = std::make_shared<std::set<std::string>>();
  std::shared_ptr<Collector> collector;  // null: normal mode (problems throw)
  // Collecting mode: a sub-section that could not be read (missing, not a mapping, or inside
  // such a one). Its problem is recorded; reading it gives placeholders and records nothing.
  bool placeholder = false;
};

namespace {

std::string NodeText(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "(empty)";
  if (node.IsScalar()) return node.Scalar();
  if (node.IsSequence()) return "(a list)";
  if (node.IsMap()) return "(a mapping)";
  return "(?)";
}

// YAML scalars are text; parse numbers ourselves so that ".nan", "nan", "inf" are all caught
// and "1.5x" is an error instead of a silent truncation.
bool ParseDouble(const YAML::Node& node, double* out) {
  if (!node.IsScalar()) return false;
  const std::string& s = node.Scalar();
  std::string lower = s;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == ".nan" || lower == "nan") {
    *out = std::nan("");
    return true;
  }
  if (lower == ".inf" || lower == "+.inf" || lower == "inf") {
    *out = INFINITY;
    return true;
  }
  if (lower == "-.inf" || lower == "-inf") {
    *out = -std::numeric_limits<double>::infinity();
    return true;
  }
  try {
    std::size_t used = 0;
    *out = std::stod(s, &used);
    return used == s.size();
  } catch (...) {
    return false;
  }
}

// Collecting mode: a value inside `range` standing for a bad one (never used as configuration).
double PlaceholderIn(const Range& range) {
  const bool lo = std::isfinite(range.min);
  const bool hi = std::isfinite(range.max);
  if (lo && hi) return 0.5 * (range.min + range.max);
  if (lo) return range.min + 1.0;
  if (hi) return range.max - 1.0;
  return 0.0;
}

// True if `inner` is `outer` or a key path inside it ("a.b" and "a.b[2]" are inside "a").
bool Within(const std::string& inner, const std::string& outer) {
  if (outer.empty()) return true;
  if (inner.size() < outer.size() || inner.compare(0, outer.size(), outer) != 0) return false;
  return inner.size() == outer.size() || inner[outer.size()] == '.' || inner[outer.size()] == '[';
}

}  // namespace

ConfigSection::ConfigSection(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigSection::ConfigSection(const ConfigSection& other)
    : impl_(std::make_unique<Impl>(*other.impl_)) {}
ConfigSection& ConfigSection::operator=(const ConfigSection& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
ConfigSection::ConfigSection(ConfigSection&&) noexcept = default;
ConfigSection& ConfigSection::operator=(ConfigSection&&) noexcept = default;
ConfigSection::~ConfigSection() = default;

namespace {

// Limits of the structure check: a robot file is a few hundred nodes; anything far beyond that
// (an alias bomb, absurd nesting) is rejected before it is walked.
constexpr int kMaxDepth = 64;
constexpr long kMaxNodes = 200000;

std::string KeyText(const YAML::Node& key) {
  if (key.IsScalar()) return key.Scalar();
  return NodeText(key);
}

// Walks the whole document: every mapping key must be a non-empty scalar and appear once.
// Problems are appended as complete messages ("<source>: <path>: <problem>").
void CheckTree(const YAML::Node& node, const std::string& source, const std::string& path,
               int depth, long* visited, std::vector<std::string>* problems) {
  if (++*visited > kMaxNodes) {
    if (*visited == kMaxNodes + 1) {
      problems->push_back(source + ": the document has more than " + std::to_string(kMaxNodes) +
                          " nodes (alias expansion?): not a robot file");
    }
    return;
  }
  if (depth > kMaxDepth) {
    problems->push_back(source + ": " + (path.empty() ? std::string("(top level)") : path) +
                        ": nested more than " + std::to_string(kMaxDepth) + " levels deep");
    return;
  }
  auto child_path = [&](const std::string& key) { return path.empty() ? key : path + "." + key; };
  if (node.IsMap()) {
    std::map<std::string, int> first_line;
    for (const auto& kv : node) {
      const YAML::Node& key = kv.first;
      if (!key.IsScalar() || key.Scalar().empty()) {
        problems->push_back(source + ": " + child_path(KeyText(key)) + " (line " +
                            std::to_string(key.Mark().line + 1) +
                            "): a key must be a plain non-empty name, not " + NodeText(key));
        continue;
      }
      const std::string& name = key.Scalar();
      const int line = key.Mark().line + 1;
      const auto [it, inserted] = first_line.emplace(name, line);
      if (!inserted) {
        problems->push_back(source + ": " + child_path(name) + ": duplicate key (lines " +
                            std::to_string(it->second) + " and " + std::to_string(line) +
                            "): each key may appear once");
        continue;
      }
      CheckTree(kv.second, source, child_path(name), depth + 1, visited, problems);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      CheckTree(node[i], source, path + "[" + std::to_string(i) + "]", depth + 1, visited,
                problems);
    }
  }
}

std::string JoinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& l : lines) text += (text.empty() ? "" : "\n") + l;
  return text;
}

}  // namespace

ConfigSection ConfigSection::LoadFile(const std::string& file_path,
                                      std::vector<std::string>* structure_problems) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file_path, ec)) {
    throw ConfigError(file_path + ": cannot open the configuration file");
  }
  std::ifstream file(file_path, std::ios::binary);
  if (!file) throw ConfigError(file_path + ": cannot open the configuration file");
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) throw ConfigError(file_path + ": cannot read the configuration file");
  return FromString(text.str(), file_path, structure_problems);
}

ConfigSection ConfigSection::FromString(const std::string& yaml_text,
                                        const std::string& source_name,
                                        std::vector<std::string>* structure_problems) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name + ": YAML parse error at line " +
                      std::to_string(e.mark.line + 1) + ": " + e.msg);
  } catch (const std::exception& e) {  // yaml-cpp may also throw std:: exceptions
    throw ConfigError(source_name + ": YAML parse error: " + e.what());
  }
  if (!root.IsMap()) throw ConfigError(source_name + ": the text must be a YAML mapping of keys");
  std::vector<std::string> problems;
  long visited = 0;
  CheckTree(root, source_name, "", 0, &visited, &problems);
  if (!problems.empty()) {
    if (structure_problems == nullptr || visited > kMaxNodes)
      throw ConfigError(JoinLines(problems));
    structure_problems->insert(structure_problems->end(), problems.begin(), problems.end());
  }
  auto impl = std::make_unique<Impl>();
  impl->node = root;
  impl->file = source_name;
  return ConfigSection(std::move(impl));
}

const std::string& ConfigSection::path() const { return impl_->path; }
const std::string& ConfigSection::file() const { return impl_->file; }

std::string ConfigSection::KeyPath(std::string_view key) const {
  return impl_->path.empty() ? std::string(key) : impl_->path + "." + std::string(key);
}

void ConfigSection::Fail(std::string_view key, const std::string& value_text,
                         const std::string& problem) const {
  throw ConfigError(impl_->file + ": " + KeyPath(key) + " = " + value_text + ": " + problem);
}

void ConfigSection::Reject(std::string_view key, const std::string& value_text,
                           const std::string& problem) const {
  Record(key, impl_->file + ": " + KeyPath(key) + " = " + value_text + ": " + problem);
}

void ConfigSection::Record(std::string_view key, const std::string& message) const {
  if (!impl_->collector) throw ConfigError(message);
  const std::string key_path = KeyPath(key);
  if (BadPath(key_path)) return;  // only the first problem of a key (or of what encloses it)
  impl_->collector->bad_paths.insert(key_path);
  if (impl_->collector->problems != nullptr) impl_->collector->problems->push_back(message);
}

void ConfigSection::CollectProblems(std::vector<std::string>* problems) {
  if (problems == nullptr) {
    impl_->collector.reset();
    return;
  }
  impl_->collector = std::make_shared<Collector>();
  impl_->collector->problems = problems;
}

bool ConfigSection::collecting() const { return impl_->collector != nullptr; }

bool ConfigSection::BadPath(const std::string& path) const {
  if (!impl_->collector) return false;
  for (const auto& bad : impl_->collector->bad_paths) {
    if (Within(path, bad) || Within(bad, path)) return true;
  }
  return false;
}

bool ConfigSection::Bad(std::string_view key) const { return BadPath(KeyPath(key)); }

bool ConfigSection::Clean() const { return !impl_->placeholder && !BadPath(impl_->path); }

void ConfigSection::MarkAllRead() const {
  if (impl_->placeholder) return;
  for (const auto& kv : impl_->node) MarkRead(KeyText(kv.first));
}

bool ConfigSection::Has(std::string_view key) const {
  if (impl_->placeholder) return false;
  return static_cast<bool>(impl_->node[std::string(key)]);
}

void ConfigSection::MarkRead(std::string_view key) const {
  impl_->read_keys->insert(std::string(key));
}

bool ConfigSection::Lookup(std::string_view key, YAML::Node* out) const {
  MarkRead(key);
  if (impl_->placeholder) return false;  // its problem is already recorded
  YAML::Node n = impl_->node[std::string(key)];
  if (!n) {
    Record(key, impl_->file + ": " + KeyPath(key) + ": missing required key");
    return false;
  }
  *out = n;
  return true;
}

ConfigSection ConfigSection::Section(std::string_view key) const {
  YAML::Node n;
  bool readable = Lookup(key, &n);
  if (readable && !n.IsMap()) {
    Reject(key, NodeText(n), "must be a mapping of keys");
    readable = false;
  }
  auto impl = std::make_unique<Impl>();
  if (readable) impl->node = n;
  impl->placeholder = !readable;
  impl->file = impl_->file;
  impl->path = KeyPath(key);
  impl->collector = impl_->collector;
  return ConfigSection(std::move(impl));
}

std::optional<ConfigSection> ConfigSection::OptionalSection(std::string_view key) const {
  if (!Has(key)) return std::nullopt;
  return Section(key);
}

double ConfigSection::Number(std::string_view key, const Range& range) const {
  YAML::Node n;
  if (!Lookup(key, &n)) return PlaceholderIn(range);
  double v = 0.0;
  if (!ParseDouble(n, &v)) {
    Reject(key, NodeText(n), "must be a number");
    return PlaceholderIn(range);
  }
  if (!std::isfinite(v)) {
    Reject(key, NodeText(n), "must be finite, allowed range " + range.ToString());
    return PlaceholderIn(range);
  }
  if (!range.Contains(v)) {
    Reject(key, NodeText(n), "out of range, allowed " + range.ToString());
    return PlaceholderIn(range);
  }
  return v;
}

double ConfigSection::NumberOr(std::string_view key, double default_value,
                               const Range& range) const {
  MarkRead(key);
  if (!Has(key)) return default_value;
  return Number(key, range);
}

long ConfigSection::Integer(std::string_view key, long min_value, long max_value) const {
  const long placeholder = min_value + (max_value - min_value) / 2;
  YAML::Node n;
  if (!Lookup(key, &n)) return placeholder;
  double v = 0.0;
  const Range range = Range::Closed(static_cast<double>(min_value), static_cast<double>(max_value));
  if (!ParseDouble(n, &v) || std::floor(v) != v) {
    Reject(key, NodeText(n), "must be an integer");
    return placeholder;
  }
  if (!range.Contains(v)) {
    Reject(key, NodeText(n), "out of range, allowed " + range.ToString());
    return placeholder;
  }
  return static_cast<long>(v);
}

std::vector<double> ConfigSection::Numbers(std::string_view key, std::size_t count,
                                           const Range& range) const {
  std::vector<double> placeholder(count != 0 ? count : 1, PlaceholderIn(range));
  YAML::Node n;
  if (!Lookup(key, &n)) return placeholder;
  if (!n.IsSequence()) {
    Reject(key, NodeText(n), "must be a list of numbers");
    return placeholder;
  }
  if ((count != 0 && n.size() != count) || n.size() == 0) {
    Reject(key, "(a list of " + std::to_string(n.size()) + ")",
           "must have " + (count ? std::to_string(count) : std::string("at least 1")) + " entries");
    return placeholder;
  }
  std::vector<double> out;
  out.reserve(n.size());
  for (std::size_t i = 0; i < n.size(); ++i) {
    double v = 0.0;
    const std::string item_key = std::string(key) + "[" + std::to_string(i) + "]";
    if (!ParseDouble(n[i], &v)) {
      Reject(item_key, NodeText(n[i]), "must be a number");  // collecting: every bad entry
      v = PlaceholderIn(range);
    } else if (!range.Contains(v)) {
      Reject(item_key, NodeText(n[i]), "out of range, allowed " + range.ToString());
      v = PlaceholderIn(range);
    }
    out.push_back(v);
  }
  return out;
}

std::string ConfigSection::String(std::string_view key,
                                  const std::vector<std::string>& allowed) const {
  std::string placeholder = allowed.empty() ? std::string() : allowed.front();
  YAML::Node n;
  if (!Lookup(key, &n)) return placeholder;
  if (!n.IsScalar()) {
    Reject(key, NodeText(n), "must be a string");
    return placeholder;
  }
  std::string v = n.Scalar();
  if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    Reject(key, v, "must be one of: " + list);
    return placeholder;
  }
  return v;
}

std::string ConfigSection::StringOr(std::string_view key, const std::string& default_value,
                                    const std::vector<std::string>& allowed) const {
  MarkRead(key);
  if (!Has(key)) return default_value;
  return String(key, allowed);
}

bool ConfigSection::Bool(std::string_view key) const {
  YAML::Node n;
  if (!Lookup(key, &n)) return false;
  if (n.IsScalar()) {
    const std::string& s = n.Scalar();
    if (s == "true") return true;
    if (s == "false") return false;
  }
  Reject(key, NodeText(n), "must be true or false");
  return false;
}

bool ConfigSection::BoolOr(std::string_view key, bool default_value) const {
  MarkRead(key);
  if (!Has(key)) return default_value;
  return Bool(key);
}

std::vector<std::string> ConfigSection::Keys() const {
  std::vector<std::string> keys;
  if (impl_->placeholder) return keys;
  for (const auto& kv : impl_->node) keys.push_back(KeyText(kv.first));
  return keys;
}

void ConfigSection::Finish() const {
  if (impl_->placeholder) return;
  for (const auto& kv : impl_->node) {
    const std::string key = KeyText(kv.first);
    if (!impl_->read_keys->count(key)) {  // normal mode: the first throws; collecting: all
      Record(key, impl_->file + ": " + KeyPath(key) +
                      ": unknown key (misspelled, or not used by this section)");
    }
  }
}

void RequireInRange(const std::string& source, const std::string& name, double value,
                    const Range& range) {
  if (!range.Contains(value)) {
    throw ConfigError(source + ": " + name + " = " + FormatNumber(value) +
                      ": out of range, allowed " + range.ToString());
  }
}

}  // namespace wheelleg::common
