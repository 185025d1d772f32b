#pragma once
// Typed, validated YAML configuration. A ConfigReader wraps one YAML mapping and remembers which keys
// were read; finish() rejects the rest with a "did you mean" hint. Every error is one line naming the
// file, the line and the dotted key path, e.g.
//   configs/render.yaml:7: render.sise: unknown key; did you mean 'size'?
// Values read (including defaults) are recorded into resolved(), which apps print and store with their
// outputs so a run can be reproduced from its own directory.
#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "haar/core/error.h"

namespace haar {

class ConfigReader {
 public:
  static ConfigReader from_file(const std::filesystem::path& path);
  static ConfigReader from_string(const std::string& yaml, const std::string& source_name = "<string>");
  // An empty mapping: every read returns its default (used when no config file is given).
  static ConfigReader empty(const std::string& source_name = "<defaults>");

  // Required key.
  template <class T>
  T get(const std::string& key);
  // Optional key with default.
  template <class T>
  T get(const std::string& key, const T& fallback);
  // Optional numeric key with default and inclusive range.
  template <class T>
  T get_in_range(const std::string& key, const T& fallback, const T& lo, const T& hi);
  // Optional string key that must be one of `choices`.
  std::string get_choice(const std::string& key, const std::string& fallback, const std::vector<std::string>& choices);

  bool has(const std::string& key) const;
  // A key that a later version removed: accepted and ignored when its value is `kept` (the behaviour
  // that remains, which files written before the removal spell out), refused with `why` otherwise.
  void retired(const std::string& key, const std::string& kept, const std::string& why);
  // Sub-mapping; a missing optional section reads as empty (all defaults).
  ConfigReader section(const std::string& key, bool required = false);

  // Throws ConfigError for the first key of this mapping that no get()/section() asked for.
  // Sections check their own keys when their finish() is called; call finish() on each.
  void finish() const;

  // Resolved values of this reader's tree (shared by sections), as YAML text.
  std::string resolved_yaml() const;
  const std::string& source() const { return state_->source; }

  // Formats "file:line: path.key: message" for errors raised after reading (e.g. cross-field checks).
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;

 private:
  struct State {
    std::string source;
    YAML::Node resolved;
  };
  ConfigReader(YAML::Node node, std::shared_ptr<State> state, std::string prefix, YAML::Node resolved);

  YAML::Node lookup(const std::string& key) const;
  std::string where(const std::string& key) const;
  template <class T>
  T convert(const std::string& key, const YAML::Node& n) const;

  YAML::Node node_;
  std::shared_ptr<State> state_;
  std::string prefix_;
  YAML::Node resolved_;
  std::shared_ptr<std::vector<std::string>> used_;
};

// Levenshtein distance, for "did you mean" suggestions.
std::size_t edit_distance(const std::string& a, const std::string& b);
// Closest candidate within a small distance, or empty.
std::string closest_match(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace haar
