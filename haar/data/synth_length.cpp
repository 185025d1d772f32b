#include "haar/data/synth_length.h"

#include <limits>

namespace haar {

float length_cut_y(LengthClass c, const HeadLandmarks& l) {
  switch (c) {
    case LengthClass::Buzz: return l.skull_top_y;
    case LengthClass::Pixie: return l.ear_lobe_y + 0.01f;  // the sides end above the ears, the nape stays short
    case LengthClass::Ear: return l.mouth_y;  // sides past the lobes, the nape a little lower
    case LengthClass::Chin: return l.chin_y - 0.005f;
    case LengthClass::Neck: return l.neck_mid_y;
    case LengthClass::Shoulder: return l.shoulder_y - 0.015f;
    case LengthClass::Armpit: return l.armpit_y;
    case LengthClass::MidBack: return l.mid_back_y;
  }
  return l.skull_top_y;
}

Eigen::Vector3f afro_centre(const HeadLandmarks& l) { return {0.f, l.skull_top_y - 0.09f, -0.02f}; }

float afro_radius(LengthClass c, const HeadLandmarks& l) { return afro_centre(l).y() - length_cut_y(c, l); }

HeightBand length_band(LengthClass c, const HeadLandmarks& l) {
  const auto mid = [&](LengthClass a, LengthClass b) { return 0.5f * (length_cut_y(a, l) + length_cut_y(b, l)); };
  constexpr float kInf = std::numeric_limits<float>::infinity();
  switch (c) {
    case LengthClass::Buzz:
    case LengthClass::Pixie: return {mid(LengthClass::Pixie, LengthClass::Ear), kInf};
    case LengthClass::Ear: return {mid(LengthClass::Ear, LengthClass::Chin), mid(LengthClass::Pixie, LengthClass::Ear)};
    case LengthClass::Chin: return {mid(LengthClass::Chin, LengthClass::Neck), mid(LengthClass::Ear, LengthClass::Chin)};
    case LengthClass::Neck: return {mid(LengthClass::Neck, LengthClass::Shoulder), mid(LengthClass::Chin, LengthClass::Neck)};
    case LengthClass::Shoulder: return {mid(LengthClass::Shoulder, LengthClass::Armpit), mid(LengthClass::Neck, LengthClass::Shoulder)};
    case LengthClass::Armpit: return {mid(LengthClass::Armpit, LengthClass::MidBack), mid(LengthClass::Shoulder, LengthClass::Armpit)};
    case LengthClass::MidBack: return {-kInf, mid(LengthClass::Armpit, LengthClass::MidBack)};
  }
  return {-kInf, kInf};
}

}  // namespace haar
