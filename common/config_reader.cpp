#include "common/config_reader.hpp"

#include <charconv>
#include <cmath>
#include <set>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace vvs {

struct ConfigFile::State {
  std::filesystem::path file;
  struct Mapping {
    std::string path;  // dotted path of this mapping ("" for the root)
    YAML::Node node;
    std::set<std::string> read;
  };
  std::vector<Mapping> mappings;
};

namespace {

// A quoted scalar ("20") is a string, never a number or a boolean.
bool plain_scalar(const YAML::Node& node) {
  return node.IsScalar() && node.Tag() != "!";
}

std::string describe(const YAML::Node& node) {
  if (node.IsScalar() && !plain_scalar(node)) return "the quoted string \"" + node.Scalar() + "\"";
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a mapping";
  return "nothing";
}

std::string format_number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// yaml-cpp keeps the first of two equal keys silently; a strict reader refuses.
void reject_duplicate_keys(const YAML::Node& node, const std::string& path,
                           const std::filesystem::path& file) {
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      reject_duplicate_keys(node[i], path + "[" + std::to_string(i) + "]", file);
    }
  }
  if (!node.IsMap()) return;
  std::set<std::string> seen;
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    const auto full = path.empty() ? key : path + "." + key;
    if (!seen.insert(key).second)
      throw ConfigError(file.string() + ": " + full + ": duplicate key");
    reject_duplicate_keys(kv.second, full, file);
  }
}

}  // namespace

ConfigFile ConfigFile::from_document(const YAML::Node& doc, const std::filesystem::path& name) {
  if (!doc.IsMap()) {
    throw ConfigError(name.string() + ": expected a YAML mapping at the top level, got " +
                      describe(doc));
  }
  reject_duplicate_keys(doc, "", name);
  auto state = std::make_shared<State>();
  state->file = name;
  state->mappings.push_back({"", doc, {}});
  return ConfigFile(std::move(state));
}

ConfigFile ConfigFile::from_documents(const std::vector<YAML::Node>& docs,
                                      const std::filesystem::path& name) {
  // A second document after "---" would otherwise be ignored without a word.
  if (docs.size() != 1) {
    throw ConfigError(name.string() + ": expected one YAML document, found " +
                      std::to_string(docs.size()));
  }
  return from_document(docs.front(), name);
}

ConfigFile ConfigFile::parse(std::string_view yaml_text, const std::filesystem::path& name) {
  try {
    return from_documents(YAML::LoadAll(std::string(yaml_text)), name);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name.string() + ": not valid YAML: " + e.what());
  }
}

ConfigFile ConfigFile::load(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw ConfigError(file.string() + ": no such config file");
  }
  try {
    return from_documents(YAML::LoadAllFromFile(file.string()), file);
  } catch (const YAML::BadFile&) {
    throw ConfigError(file.string() + ": cannot read config file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": not valid YAML: " + e.what());
  }
}

ConfigSection ConfigFile::root() {
  return ConfigSection(state_, 0);
}

const std::filesystem::path& ConfigFile::path() const {
  return state_->file;
}

void ConfigFile::finish() const {
  for (const auto& m : state_->mappings) {
    for (const auto& kv : m.node) {
      const auto key = kv.first.as<std::string>();
      if (!m.read.contains(key)) {
        const auto full = m.path.empty() ? key : m.path + "." + key;
        throw ConfigError(state_->file.string() + ": " + full + ": unknown key");
      }
    }
  }
}

std::string ConfigSection::dotted(std::string_view key) const {
  const auto& base = state_->mappings[index_].path;
  return base.empty() ? std::string(key) : base + "." + std::string(key);
}

void ConfigSection::fail(std::string_view key, std::string_view what) const {
  throw ConfigError(state_->file.string() + ": " + dotted(key) + ": " + std::string(what));
}

bool ConfigSection::has(std::string_view key) const {
  return static_cast<bool>(state_->mappings[index_].node[std::string(key)]);
}

YAML::Node ConfigSection::take(std::string_view key) {
  auto& m = state_->mappings[index_];
  const std::string k(key);
  YAML::Node value = m.node[k];
  if (!value) fail(key, "missing required key");
  m.read.insert(k);
  return value;
}

ConfigSection ConfigSection::section(std::string_view key) {
  YAML::Node value = take(key);
  if (!value.IsMap()) fail(key, "expected a mapping, got " + describe(value));
  const std::string path = dotted(key);
  state_->mappings.push_back({path, value, {}});
  return ConfigSection(state_, state_->mappings.size() - 1);
}

std::vector<ConfigSection> ConfigSection::sections(std::string_view key, std::size_t min_items,
                                                   std::size_t max_items) {
  YAML::Node value = take(key);
  const std::string count = min_items == max_items
                                ? std::to_string(min_items)
                                : std::to_string(min_items) + " to " + std::to_string(max_items);
  if (!value.IsSequence() || value.size() < min_items || value.size() > max_items) {
    fail(key, "expected a list of " + count + " mappings, got " +
                  (value.IsSequence() ? std::to_string(value.size()) + " items" : describe(value)));
  }
  std::vector<ConfigSection> out;
  for (std::size_t i = 0; i < value.size(); ++i) {
    const std::string path = dotted(key) + "[" + std::to_string(i) + "]";
    if (!value[i].IsMap()) {
      throw ConfigError(state_->file.string() + ": " + path + ": expected a mapping, got " +
                        describe(value[i]));
    }
    state_->mappings.push_back({path, value[i], {}});
    out.push_back(ConfigSection(state_, state_->mappings.size() - 1));
  }
  return out;
}

std::optional<ConfigSection> ConfigSection::optional_section(std::string_view key) {
  if (!has(key)) return std::nullopt;
  return section(key);
}

double ConfigSection::number(std::string_view key, double min, double max) {
  const YAML::Node value = take(key);
  const std::string range = "[" + format_number(min) + ", " + format_number(max) + "]";
  double v = 0.0;
  if (!plain_scalar(value) || !YAML::convert<double>::decode(value, v) || !std::isfinite(v)) {
    fail(key, "expected a number in " + range + ", got " + describe(value));
  }
  if (v < min || v > max) fail(key, "expected a number in " + range + ", got " + value.Scalar());
  return v;
}

double ConfigSection::number(std::string_view key, double min, double max, double fallback) {
  return has(key) ? number(key, min, max) : fallback;
}

namespace {
// Base 10 only: yaml-cpp would read 0700 as octal and 0x10 as hex.
std::optional<std::int64_t> plain_integer(const YAML::Node& value) {
  if (!plain_scalar(value)) return std::nullopt;
  std::int64_t v = 0;
  const std::string& t = value.Scalar();
  const char* first = t.data() + (t.size() > 1 && t[0] == '+' ? 1 : 0);
  const auto [end, ec] = std::from_chars(first, t.data() + t.size(), v);
  if (t.empty() || ec != std::errc() || end != t.data() + t.size()) return std::nullopt;
  return v;
}
}  // namespace

std::int64_t ConfigSection::integer(std::string_view key, std::int64_t min, std::int64_t max) {
  const YAML::Node value = take(key);
  const std::string range = "[" + std::to_string(min) + ", " + std::to_string(max) + "]";
  const auto v = plain_integer(value);
  if (!v) fail(key, "expected an integer in " + range + ", got " + describe(value));
  if (*v < min || *v > max)
    fail(key, "expected an integer in " + range + ", got " + value.Scalar());
  return *v;
}

std::vector<std::int64_t> ConfigSection::integers(std::string_view key, std::int64_t min,
                                                  std::int64_t max, std::size_t max_items) {
  const YAML::Node value = take(key);
  const std::string what = "expected a list of 1 to " + std::to_string(max_items) +
                           " integers in [" + std::to_string(min) + ", " + std::to_string(max) +
                           "]";
  if (!value.IsSequence() || value.size() == 0 || value.size() > max_items)
    fail(key, what + ", got " + describe(value));
  std::vector<std::int64_t> out;
  for (std::size_t i = 0; i < value.size(); ++i) {
    const auto v = plain_integer(value[i]);
    if (!v || *v < min || *v > max)
      fail(key, what + ", element " + std::to_string(i) + " is " + describe(value[i]));
    out.push_back(*v);
  }
  return out;
}

std::int64_t ConfigSection::integer(std::string_view key, std::int64_t min, std::int64_t max,
                                    std::int64_t fallback) {
  return has(key) ? integer(key, min, max) : fallback;
}

void ConfigSection::read_numbers(std::string_view key, double min, double max, double* out,
                                 std::size_t n) {
  const YAML::Node value = take(key);
  const std::string what = "expected a list of " + std::to_string(n) + " numbers in [" +
                           format_number(min) + ", " + format_number(max) + "]";
  if (!value.IsSequence() || value.size() != n) fail(key, what + ", got " + describe(value));
  for (std::size_t i = 0; i < n; ++i) {
    double v = 0.0;
    if (!plain_scalar(value[i]) || !YAML::convert<double>::decode(value[i], v) ||
        !std::isfinite(v) || v < min || v > max) {
      fail(key, what + ", element " + std::to_string(i) + " is " + describe(value[i]));
    }
    out[i] = v;
  }
}

bool ConfigSection::boolean(std::string_view key) {
  const YAML::Node value = take(key);
  bool v = false;
  if (!plain_scalar(value) || !YAML::convert<bool>::decode(value, v)) {
    fail(key, "expected true or false, got " + describe(value));
  }
  return v;
}

bool ConfigSection::boolean(std::string_view key, bool fallback) {
  return has(key) ? boolean(key) : fallback;
}

std::string ConfigSection::text(std::string_view key) {
  const YAML::Node value = take(key);
  if (!value.IsScalar() || value.Scalar().empty()) {
    fail(key, "expected a non-empty string, got " + describe(value));
  }
  return value.Scalar();
}

std::vector<std::string> ConfigSection::texts(std::string_view key, std::size_t max_items) {
  const YAML::Node value = take(key);
  const std::string what = "expected a list of at most " + std::to_string(max_items) + " strings";
  if (!value.IsSequence() || value.size() > max_items) fail(key, what + ", got " + describe(value));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (!value[i].IsScalar() || value[i].Scalar().empty())
      fail(key, what + ", element " + std::to_string(i) + " is " + describe(value[i]));
    out.push_back(value[i].Scalar());
  }
  return out;
}

std::string ConfigSection::text(std::string_view key, std::string_view fallback) {
  return has(key) ? text(key) : std::string(fallback);
}

std::string ConfigSection::choice(std::string_view key,
                                  std::initializer_list<std::string_view> allowed) {
  const YAML::Node value = take(key);
  std::string list;
  for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
  if (value.IsScalar()) {
    for (auto a : allowed) {
      if (value.Scalar() == a) return value.Scalar();
    }
  }
  fail(key, "expected one of {" + list + "}, got " + describe(value));
}

std::string ConfigSection::choice(std::string_view key,
                                  std::initializer_list<std::string_view> allowed,
                                  std::string_view fallback) {
  return has(key) ? choice(key, allowed) : std::string(fallback);
}

std::filesystem::path ConfigSection::path(std::string_view key) {
  std::filesystem::path p = text(key);
  if (p.is_relative()) p = state_->file.parent_path() / p;
  return p.lexically_normal();
}

}  // namespace vvs
