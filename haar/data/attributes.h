#pragma once
// The hairstyle attribute vocabulary, after the annotation questions of the HAAR paper (supplementary,
// "List of prompts"): what the synthesiser draws, what captions describe and what the attribute
// measurement recovers from geometry.
#include <string>
#include <vector>

namespace haar {

// Ordered from shortest to longest: "within one class" compares indices.
enum class LengthClass { Buzz, Pixie, Ear, Chin, Neck, Shoulder, Armpit, MidBack };
enum class Texture { Straight, Wavy, Curly, Kinky };
enum class Bangs { None, Blunt, SideSwept, Curtain, Choppy };
enum class Parting { None, Left, Right, Centre };  // left/right: the subject's own side
enum class Volume { Flat, Normal, Voluminous };

struct HairAttributes {
  LengthClass length = LengthClass::Shoulder;
  Texture texture = Texture::Straight;
  float curl_radius = 0.f;  // metres; 0 for straight hair
  Bangs bangs = Bangs::None;
  Parting parting = Parting::Centre;
  Volume volume = Volume::Normal;
  bool afro = false;
};

// Canonical snake_case names ("mid_back", "side_swept", "centre") and their parsers. Parsers accept the
// canonical names case-insensitively and throw ConfigError listing the valid names.
std::string to_string(LengthClass v);
std::string to_string(Texture v);
std::string to_string(Bangs v);
std::string to_string(Parting v);
std::string to_string(Volume v);
LengthClass length_class_from_string(const std::string& s);
Texture texture_from_string(const std::string& s);
Bangs bangs_from_string(const std::string& s);
Parting parting_from_string(const std::string& s);
Volume volume_from_string(const std::string& s);

// All values of each enum, in order.
const std::vector<LengthClass>& all_length_classes();
const std::vector<Texture>& all_textures();
const std::vector<Bangs>& all_bangs();
const std::vector<Parting>& all_partings();
const std::vector<Volume>& all_volumes();

// A named style where the attributes make one (bob, pixie cut, buzz cut, afro, shag, long layered …),
// else empty.
std::string named_style(const HairAttributes& a);

// One line for logs and contact sheets: "chin curly afro | bangs none | part none | voluminous".
std::string describe(const HairAttributes& a);

bool operator==(const HairAttributes& a, const HairAttributes& b);

}  // namespace haar
