#include "wheelleg/common/config_section.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>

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
    *out = -INFINITY;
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

ConfigSection ConfigSection::LoadFile(const std::string& file_path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(file_path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(file_path + ": cannot open the configuration file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(file_path + ": YAML parse error at line " + std::to_string(e.mark.line + 1) +
                      ": " + e.msg);
  }
  if (!root.IsMap()) throw ConfigError(file_path + ": the file must be a YAML mapping of keys");
  auto impl = std::make_unique<Impl>();
  impl->node = root;
  impl->file = file_path;
  return ConfigSection(std::move(impl));
}

ConfigSection ConfigSection::FromString(const std::string& yaml_text,
                                        const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name + ": YAML parse error at line " +
                      std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) throw ConfigError(source_name + ": the text must be a YAML mapping of keys");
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
  if (!std::isfinite(v)) Fail(key, NodeText(n), "must be finite, allowed range " + range.ToString());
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
    if (!range.Contains(v)) Fail(item_key, NodeText(n[i]), "out of range, allowed " + range.ToString());
    out.push_back(v);
  }
  return out;
}

std::string ConfigSection::String(std::string_view key,
                                  const std::vector<std::string>& allowed) const {
  YAML::Node n = Get(key);
  if (!n.IsScalar()) Fail(key, NodeText(n), "must be a string");
  const std::string v = n.Scalar();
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
  for (const auto& kv : impl_->node) keys.push_back(kv.first.as<std::string>());
  return keys;
}

void ConfigSection::Finish() const {
  for (const auto& kv : impl_->node) {
    const std::string key = kv.first.as<std::string>();
    if (!impl_->read_keys->count(key)) {
      throw ConfigError(impl_->file + ": " + KeyPath(key) +
                        ": unknown key (misspelled, or not used by this section)");
    }
  }
}

void RequireInRange(const std::string& source, const std::string& name, double value,
                    const Range& range) {
  if (!range.Contains(value)) {
    throw ConfigError(source + ": " + name + " = " + FormatNumber(value) + ": out of range, allowed " +
                      range.ToString());
  }
}

}  // namespace wheelleg::common
