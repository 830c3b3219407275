#pragma once
// Strict YAML configuration reading: every value is checked against its allowed
// range when read, and finish() rejects any key nobody asked for. Errors name the
// file, the dotted key and what was expected. Not real-time safe (set-up only).

#include <array>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace YAML {
class Node;
}

namespace vvs {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ConfigSection;

// Owns the parsed document and the record of which keys were read.
class ConfigFile {
 public:
  // Throws ConfigError if the file is missing, unreadable or not a YAML mapping.
  static ConfigFile load(const std::filesystem::path& file);
  // For tests and tools: parse text as if it came from `name`.
  static ConfigFile parse(std::string_view yaml_text, const std::filesystem::path& name);

  ConfigSection root();
  // Throws ConfigError naming the first key that no reader consumed.
  void finish() const;

  const std::filesystem::path& path() const;

 private:
  struct State;
  static ConfigFile from_document(const YAML::Node& doc, const std::filesystem::path& name);
  static ConfigFile from_documents(const std::vector<YAML::Node>& docs,
                                   const std::filesystem::path& name);
  explicit ConfigFile(std::shared_ptr<State> state) : state_(std::move(state)) {}
  std::shared_ptr<State> state_;
  friend class ConfigSection;
};

// One YAML mapping inside a ConfigFile. Cheap to copy; refers to the file's state.
class ConfigSection {
 public:
  ConfigSection section(std::string_view key);  // required nested mapping
  std::optional<ConfigSection> optional_section(std::string_view key);
  // A required list of mappings ("key[i]" in messages); `min_items`..`max_items` long.
  std::vector<ConfigSection> sections(std::string_view key, std::size_t min_items,
                                      std::size_t max_items);
  bool has(std::string_view key) const;

  double number(std::string_view key, double min, double max);
  double number(std::string_view key, double min, double max, double fallback);
  std::int64_t integer(std::string_view key, std::int64_t min, std::int64_t max);
  std::int64_t integer(std::string_view key, std::int64_t min, std::int64_t max,
                       std::int64_t fallback);
  // A list of 1..max_items integers, each in [min, max] (base 10).
  std::vector<std::int64_t> integers(std::string_view key, std::int64_t min, std::int64_t max,
                                     std::size_t max_items);
  // A list of exactly N numbers, each in [min, max].
  template <std::size_t N>
  std::array<double, N> numbers(std::string_view key, double min, double max) {
    std::array<double, N> out{};
    read_numbers(key, min, max, out.data(), N);
    return out;
  }
  // A list of 0..max_items non-empty strings.
  std::vector<std::string> texts(std::string_view key, std::size_t max_items);
  bool boolean(std::string_view key);
  bool boolean(std::string_view key, bool fallback);
  std::string text(std::string_view key);
  std::string text(std::string_view key, std::string_view fallback);
  // One of `allowed`; the error lists them.
  std::string choice(std::string_view key, std::initializer_list<std::string_view> allowed);
  std::string choice(std::string_view key, std::initializer_list<std::string_view> allowed,
                     std::string_view fallback);
  // A path; relative paths are taken relative to the config file's folder.
  std::filesystem::path path(std::string_view key);

  // Throws ConfigError "<file>: <dotted.key>: <what>" for checks done by callers.
  [[noreturn]] void fail(std::string_view key, std::string_view what) const;
  std::string dotted(std::string_view key) const;

 private:
  ConfigSection(std::shared_ptr<ConfigFile::State> state, std::size_t index)
      : state_(std::move(state)), index_(index) {}
  YAML::Node take(std::string_view key);  // marks the key read; throws if absent
  void read_numbers(std::string_view key, double min, double max, double* out, std::size_t n);
  std::shared_ptr<ConfigFile::State> state_;
  std::size_t index_;
  friend class ConfigFile;
};

}  // namespace vvs
