#pragma once
// Length classes against the head's landmarks. A class (other than buzz) is the height band its
// hairstyle's lowest point falls in; the synthesiser cuts at the band's cut height, and the attribute
// measurement reads the band back, so both use these functions. Buzz cuts are told by strand length.
#include <Eigen/Core>

#include "haar/data/attributes.h"
#include "haar/geometry/landmarks.h"

namespace haar {

constexpr float kBuzzLength = 0.012f;     // hair length of a buzz cut (m)
constexpr float kBuzzMaxLength = 0.025f;  // hairstyles whose longest strand is shorter are buzz cuts
constexpr float kPixieMaxLength = 0.08f;  // a pixie's longest strands (on top) (m)

// Height (y, m) of the horizontal cut that makes the class; for buzz, the skull top (not a height cut).
float length_cut_y(LengthClass c, const HeadLandmarks& l);

// [lo, hi) of the lowest point's height for the class: bounded by the midpoints to the neighbouring
// classes' cut heights (pixie is open upward; buzz reports pixie's band, being told apart by length).
struct HeightBand {
  float lo, hi;
};
HeightBand length_band(LengthClass c, const HeadLandmarks& l);

// An afro is a rounded mass rather than hair that hangs: its length class is its size, the ellipsoid
// about the cranium's centre (z stretched by kAfroDepthScale) that would reach down to the class's cut
// height. The synthesiser cuts afros on it; the measurement reads the class back from the tips' extent.
constexpr float kAfroDepthScale = 1.3f;
Eigen::Vector3f afro_centre(const HeadLandmarks& l);
float afro_radius(LengthClass c, const HeadLandmarks& l);

}  // namespace haar
