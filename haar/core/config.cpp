#include "haar/core/config.h"

#include <algorithm>
#include <fstream>
#include <cmath>
#include <limits>
#include <sstream>
#include <type_traits>

namespace haar {
namespace {

template <class T>
constexpr const char* type_name() {
  if constexpr (std::is_same_v<T, bool>) return "a boolean (true/false)";
  else if constexpr (std::is_integral_v<T>) return "an integer";
  else if constexpr (std::is_floating_point_v<T>) return "a number";
  else if constexpr (std::is_same_v<T, std::string>) return "a string";
  else return "a list";
}

template <class T>
std::string to_text(const T& v) {
  std::ostringstream os;
  if constexpr (std::is_same_v<T, bool>) os << (v ? "true" : "false");
  else os << v;
  return os.str();
}

// Throws for the first mapping key that appears twice (yaml-cpp keeps both and lookups see only the first,
// so the second would be ignored without a word).
void reject_duplicate_keys(const YAML::Node& node, const std::string& source, const std::string& prefix) {
  if (node.IsSequence()) {
    for (const auto& item : node) reject_duplicate_keys(item, source, prefix);
    return;
  }
  if (!node.IsMap()) return;
  std::vector<std::pair<std::string, int>> seen;
  for (const auto& kv : node) {
    const std::string key = kv.first.Scalar();
    const int line = kv.first.Mark().line + 1;
    for (const auto& [k, first] : seen)
      if (k == key)
        throw ConfigError(source + ":" + std::to_string(line) + ": " + prefix + key + ": duplicate key (first given on line " +
                          std::to_string(first) + "); keep one of them");
    seen.emplace_back(key, line);
    reject_duplicate_keys(kv.second, source, prefix + key + ".");
  }
}

}  // namespace

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string closest_match(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  // A suggestion further than a third of the word away is noise, not a typo...
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  if (best_d <= limit) return best;
  // ...unless one word extends the other ("sideways" for "side"), a common slip in enum values.
  for (const auto& c : candidates) {
    const std::size_t n = std::min(c.size(), word.size());
    if (n >= 3 && c.compare(0, n, word, 0, n) == 0) return c;
  }
  return std::string();
}

ConfigReader::ConfigReader(YAML::Node node, std::shared_ptr<State> state, std::string prefix, YAML::Node resolved)
    : node_(std::move(node)),
      state_(std::move(state)),
      prefix_(std::move(prefix)),
      resolved_(std::move(resolved)),
      used_(std::make_shared<std::vector<std::string>>()) {}

ConfigReader ConfigReader::from_string(const std::string& yaml, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw ConfigError(source_name + ":1: the top level must be a mapping of keys to values");
  reject_duplicate_keys(root, source_name, "");
  auto state = std::make_shared<State>();
  state->source = source_name;
  state->resolved = YAML::Node(YAML::NodeType::Map);
  return ConfigReader(root, state, "", state->resolved);
}

ConfigReader ConfigReader::from_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path.string() + ": cannot open config file (check the path)");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_string(ss.str(), path.string());
}

ConfigReader ConfigReader::empty(const std::string& source_name) { return from_string("{}", source_name); }

bool ConfigReader::has(const std::string& key) const { return node_.IsMap() && node_[key].IsDefined(); }

void ConfigReader::retired(const std::string& key, const std::string& kept, const std::string& why) {
  const YAML::Node n = lookup(key);
  if (!n.IsDefined()) return;
  if (!n.IsScalar() || n.Scalar() != kept) fail(key, why);
}

YAML::Node ConfigReader::lookup(const std::string& key) const {
  used_->push_back(key);
  if (!node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node n = node_[key];
  return n;
}

std::string ConfigReader::where(const std::string& key) const {
  int line = 0;
  if (node_.IsMap()) {
    // Report the line of the key itself when present, else the line of the enclosing mapping.
    for (const auto& kv : node_)
      if (kv.first.as<std::string>() == key) line = kv.first.Mark().line + 1;
    if (line == 0 && node_.Mark().line >= 0) line = node_.Mark().line + 1;
  }
  return state_->source + ":" + std::to_string(std::max(line, 1)) + ": " + prefix_ + key;
}

void ConfigReader::fail(const std::string& key, const std::string& message) const {
  throw ConfigError(where(key) + ": " + message);
}

template <class T>
T ConfigReader::convert(const std::string& key, const YAML::Node& n) const {
  if constexpr (std::is_same_v<T, std::vector<double>> || std::is_same_v<T, std::vector<int>> ||
                std::is_same_v<T, std::vector<std::string>>) {
    if (!n.IsSequence()) fail(key, std::string("expected a list, got '") + YAML::Dump(n) + "'");
    T out;
    for (const auto& item : n) out.push_back(convert<typename T::value_type>(key, item));
    return out;
  } else {
    if (!n.IsScalar()) fail(key, std::string("expected ") + type_name<T>() + ", got a " + (n.IsMap() ? "mapping" : "list"));
    const std::string text = n.Scalar();
    if constexpr (std::is_same_v<T, std::string>) {
      return text;
    } else if constexpr (std::is_same_v<T, bool>) {
      if (text == "true" || text == "True" || text == "yes") return true;
      if (text == "false" || text == "False" || text == "no") return false;
      fail(key, "expected " + std::string(type_name<T>()) + ", got '" + text + "'");
    } else {
      // Parse strictly: "12abc" and "1.5" for an integer are errors, not silently truncated.
      std::istringstream is(text);
      T v{};
      if constexpr (std::is_integral_v<T>) {
        long long tmp = 0;
        is >> tmp;
        if (!is.fail() && is.eof() && tmp >= static_cast<long long>(std::numeric_limits<T>::lowest()) &&
            tmp <= static_cast<long long>(std::numeric_limits<T>::max()))
          return static_cast<T>(tmp);
      } else {
        is >> v;
        if (!is.fail() && is.eof() && std::isfinite(v)) return v;
      }
      fail(key, "expected " + std::string(type_name<T>()) + ", got '" + text + "'");
    }
  }
}

template <class T>
T ConfigReader::get(const std::string& key) {
  const YAML::Node n = lookup(key);
  if (!n.IsDefined()) fail(key, "missing required key");
  if (n.IsNull()) fail(key, "has no value (~ or nothing after the colon); give one");
  T v = convert<T>(key, n);
  resolved_[key] = v;
  return v;
}

template <class T>
T ConfigReader::get(const std::string& key, const T& fallback) {
  const YAML::Node n = lookup(key);
  // `key: ~` or `key:` alone is not the default: it would silently run something other than what the file
  // appears to say.
  if (n.IsDefined() && n.IsNull()) fail(key, "has no value (~ or nothing after the colon); give one, or delete the line for the default");
  T v = n.IsDefined() ? convert<T>(key, n) : fallback;
  resolved_[key] = v;
  return v;
}

template <class T>
T ConfigReader::get_in_range(const std::string& key, const T& fallback, const T& lo, const T& hi) {
  const T v = get<T>(key, fallback);
  if (v < lo || v > hi)
    fail(key, "value " + to_text(v) + " is out of range [" + to_text(lo) + ", " + to_text(hi) + "]");
  return v;
}

std::string ConfigReader::get_choice(const std::string& key, const std::string& fallback,
                                     const std::vector<std::string>& choices) {
  const std::string v = get<std::string>(key, fallback);
  if (std::find(choices.begin(), choices.end(), v) != choices.end()) return v;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  const std::string hint = closest_match(v, choices);
  fail(key, "'" + v + "' is not one of {" + list + "}" + (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
}

ConfigReader ConfigReader::section(const std::string& key, bool required) {
  const YAML::Node n = lookup(key);
  if (!n.IsDefined() || n.IsNull()) {
    if (required) fail(key, "missing required section");
    resolved_[key] = YAML::Node(YAML::NodeType::Map);
    return ConfigReader(YAML::Node(YAML::NodeType::Map), state_, prefix_ + key + ".", resolved_[key]);
  }
  if (!n.IsMap()) fail(key, "expected a mapping (indented 'key: value' lines)");
  resolved_[key] = YAML::Node(YAML::NodeType::Map);
  return ConfigReader(n, state_, prefix_ + key + ".", resolved_[key]);
}

void ConfigReader::finish() const {
  if (!node_.IsMap()) return;
  const std::vector<std::string>& used = *used_;
  for (const auto& kv : node_) {
    const std::string k = kv.first.as<std::string>();
    if (std::find(used.begin(), used.end(), k) != used.end()) continue;
    const std::string hint = closest_match(k, used);
    throw ConfigError(state_->source + ":" + std::to_string(kv.first.Mark().line + 1) + ": " + prefix_ + k +
                      ": unknown key" + (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
  }
}

std::string ConfigReader::resolved_yaml() const {
  YAML::Emitter out;
  out << state_->resolved;
  return out.c_str();
}

#define HAAR_CONFIG_INSTANTIATE(T)                                                \
  template T ConfigReader::get<T>(const std::string&);                            \
  template T ConfigReader::get<T>(const std::string&, const T&);
HAAR_CONFIG_INSTANTIATE(bool)
HAAR_CONFIG_INSTANTIATE(int)
HAAR_CONFIG_INSTANTIATE(std::int64_t)
HAAR_CONFIG_INSTANTIATE(std::uint64_t)
HAAR_CONFIG_INSTANTIATE(float)
HAAR_CONFIG_INSTANTIATE(double)
HAAR_CONFIG_INSTANTIATE(std::string)
HAAR_CONFIG_INSTANTIATE(std::vector<double>)
HAAR_CONFIG_INSTANTIATE(std::vector<int>)
HAAR_CONFIG_INSTANTIATE(std::vector<std::string>)
#undef HAAR_CONFIG_INSTANTIATE
template int ConfigReader::get_in_range<int>(const std::string&, const int&, const int&, const int&);
template std::int64_t ConfigReader::get_in_range<std::int64_t>(const std::string&, const std::int64_t&,
                                                               const std::int64_t&, const std::int64_t&);
template float ConfigReader::get_in_range<float>(const std::string&, const float&, const float&, const float&);
template double ConfigReader::get_in_range<double>(const std::string&, const double&, const double&, const double&);

}  // namespace haar
