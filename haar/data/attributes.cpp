#include "haar/data/attributes.h"

#include <algorithm>
#include <cctype>

#include "haar/core/error.h"

namespace haar {
namespace {

template <class E>
struct Names;
template <>
struct Names<LengthClass> {
  static constexpr const char* kind = "length class";
  static constexpr const char* names[] = {"buzz", "pixie", "ear", "chin", "neck", "shoulder", "armpit", "mid_back"};
};
template <>
struct Names<Texture> {
  static constexpr const char* kind = "texture";
  static constexpr const char* names[] = {"straight", "wavy", "curly", "kinky"};
};
template <>
struct Names<Bangs> {
  static constexpr const char* kind = "bangs";
  static constexpr const char* names[] = {"none", "blunt", "side_swept", "curtain", "choppy"};
};
template <>
struct Names<Parting> {
  static constexpr const char* kind = "parting";
  static constexpr const char* names[] = {"none", "left", "right", "centre"};
};
template <>
struct Names<Volume> {
  static constexpr const char* kind = "volume";
  static constexpr const char* names[] = {"flat", "normal", "voluminous"};
};

template <class E>
std::string name_of(E v) {
  return Names<E>::names[static_cast<int>(v)];
}

template <class E>
E parse(const std::string& s) {
  std::string lower(s);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  std::string valid;
  int i = 0;
  for (const char* n : Names<E>::names) {
    if (lower == n) return static_cast<E>(i);
    valid += (i++ ? ", " : "") + std::string(n);
  }
  throw ConfigError("unknown " + std::string(Names<E>::kind) + " '" + s + "' (valid: " + valid + ")");
}

template <class E>
const std::vector<E>& all_of() {
  static const std::vector<E> values = [] {
    std::vector<E> v;
    for (std::size_t i = 0; i < std::size(Names<E>::names); ++i) v.push_back(static_cast<E>(i));
    return v;
  }();
  return values;
}

}  // namespace

std::string to_string(LengthClass v) { return name_of(v); }
std::string to_string(Texture v) { return name_of(v); }
std::string to_string(Bangs v) { return name_of(v); }
std::string to_string(Parting v) { return name_of(v); }
std::string to_string(Volume v) { return name_of(v); }
LengthClass length_class_from_string(const std::string& s) { return parse<LengthClass>(s); }
Texture texture_from_string(const std::string& s) { return parse<Texture>(s); }
Bangs bangs_from_string(const std::string& s) { return parse<Bangs>(s); }
Parting parting_from_string(const std::string& s) { return parse<Parting>(s); }
Volume volume_from_string(const std::string& s) { return parse<Volume>(s); }
const std::vector<LengthClass>& all_length_classes() { return all_of<LengthClass>(); }
const std::vector<Texture>& all_textures() { return all_of<Texture>(); }
const std::vector<Bangs>& all_bangs() { return all_of<Bangs>(); }
const std::vector<Parting>& all_partings() { return all_of<Parting>(); }
const std::vector<Volume>& all_volumes() { return all_of<Volume>(); }

std::string named_style(const HairAttributes& a) {
  if (a.afro) return "afro";
  switch (a.length) {
    case LengthClass::Buzz: return "buzz cut";
    case LengthClass::Pixie: return "pixie cut";
    case LengthClass::Ear:
    case LengthClass::Chin:
      if (a.bangs == Bangs::Choppy || a.bangs == Bangs::Curtain) return a.texture == Texture::Straight ? "bob" : "shag";
      return "bob";
    case LengthClass::Neck:
      return a.bangs == Bangs::Choppy ? "shag" : "lob";
    case LengthClass::Shoulder:
      return a.bangs == Bangs::Choppy || a.bangs == Bangs::Curtain ? "shag" : "";
    case LengthClass::Armpit:
    case LengthClass::MidBack:
      return a.volume == Volume::Voluminous ? "long layered" : "";
  }
  return "";
}

std::string describe(const HairAttributes& a) {
  return to_string(a.length) + " " + to_string(a.texture) + (a.afro ? " afro" : "") + " | bangs " + to_string(a.bangs) + " | part " +
         to_string(a.parting) + " | " + to_string(a.volume);
}

bool operator==(const HairAttributes& a, const HairAttributes& b) {
  return a.length == b.length && a.texture == b.texture && a.curl_radius == b.curl_radius && a.bangs == b.bangs &&
         a.parting == b.parting && a.volume == b.volume && a.afro == b.afro;
}

}  // namespace haar
