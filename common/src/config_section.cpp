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

struct ConfigSection::Impl {
  YAML::Node node;
  std::string file;
  std::string path;
  // Shared so copies of a section (and re-fetched sub-sections) see the same bookkeeping.
  std::shared_ptr<std::set<std::string>> read_keys = std::make_shared<std::set<std::string>>();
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

bool ConfigSection::Has(std::string_view key) const {
  return static_cast<bool>(impl_->node[std::string(key)]);
}

void ConfigSection::MarkRead(std::string_view key) const {
  impl_->read_keys->insert(std::string(key));
}

YAML::Node ConfigSection::Get(std::string_view key) const {
  MarkRead(key);
  YAML::Node n = impl_->node[std::string(key)];
  if (!n) {
    throw ConfigError(impl_->file + ": " + KeyPath(key) + ": missing required key");
  }
  return n;
}

ConfigSection ConfigSection::Section(std::string_view key) const {
  YAML::Node n = Get(key);
  if (!n.IsMap()) Fail(key, NodeText(n), "must be a mapping of keys");
  auto impl = std::make_unique<Impl>();
  impl->node = n;
  impl->file = impl_->file;
  impl->path = KeyPath(key);
  return ConfigSection(std::move(impl));
}

std::optional<ConfigSection> ConfigSection::OptionalSection(std::string_view key) const {
  if (!Has(key)) return std::nullopt;
  return Section(key);
}

double ConfigSection::Number(std::string_view key, const Range& range) const {
  YAML::Node n = Get(key);
  double v = 0.0;
  if (!ParseDouble(n, &v)) Fail(key, NodeText(n), "must be a number");
  if (!std::isfinite(v))
    Fail(key, NodeText(n), "must be finite, allowed range " + range.ToString());
  if (!range.Contains(v)) Fail(key, NodeText(n), "out of range, allowed " + range.ToString());
  return v;
}

double ConfigSection::NumberOr(std::string_view key, double default_value,
                               const Range& range) const {
  MarkRead(key);
  if (!Has(key)) return default_value;
  return Number(key, range);
}

long ConfigSection::Integer(std::string_view key, long min_value, long max_value) const {
  YAML::Node n = Get(key);
  double v = 0.0;
  const Range range = Range::Closed(static_cast<double>(min_value), static_cast<double>(max_value));
  if (!ParseDouble(n, &v) || std::floor(v) != v) Fail(key, NodeText(n), "must be an integer");
  if (!range.Contains(v)) Fail(key, NodeText(n), "out of range, allowed " + range.ToString());
  return static_cast<long>(v);
}

std::vector<double> ConfigSection::Numbers(std::string_view key, std::size_t count,
                                           const Range& range) const {
  YAML::Node n = Get(key);
  if (!n.IsSequence()) Fail(key, NodeText(n), "must be a list of numbers");
  if ((count != 0 && n.size() != count) || n.size() == 0) {
    Fail(key, "(a list of " + std::to_string(n.size()) + ")",
         "must have " + (count ? std::to_string(count) : std::string("at least 1")) + " entries");
  }
  std::vector<double> out;
  out.reserve(n.size());
  for (std::size_t i = 0; i < n.size(); ++i) {
    double v = 0.0;
    const std::string item_key = std::string(key) + "[" + std::to_string(i) + "]";
    if (!ParseDouble(n[i], &v)) Fail(item_key, NodeText(n[i]), "must be a number");
    if (!range.Contains(v))
      Fail(item_key, NodeText(n[i]), "out of range, allowed " + range.ToString());
    out.push_back(v);
  }
  return out;
}

std::string ConfigSection::String(std::string_view key,
                                  const std::vector<std::string>& allowed) const {
  YAML::Node n = Get(key);
  if (!n.IsScalar()) Fail(key, NodeText(n), "must be a string");
  std::string v = n.Scalar();
  if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    Fail(key, v, "must be one of: " + list);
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
  YAML::Node n = Get(key);
  if (n.IsScalar()) {
    const std::string& s = n.Scalar();
    if (s == "true") return true;
    if (s == "false") return false;
  }
  Fail(key, NodeText(n), "must be true or false");
}

bool ConfigSection::BoolOr(std::string_view key, bool default_value) const {
  MarkRead(key);
  if (!Has(key)) return default_value;
  return Bool(key);
}

std::vector<std::string> ConfigSection::Keys() const {
  std::vector<std::string> keys;
  for (const auto& kv : impl_->node) keys.push_back(KeyText(kv.first));
  return keys;
}

void ConfigSection::Finish() const {
  for (const auto& kv : impl_->node) {
    const std::string key = KeyText(kv.first);
    if (!impl_->read_keys->count(key)) {
      throw ConfigError(impl_->file + ": " + KeyPath(key) +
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
