#pragma once
// Heights (and a few depths) of the body landmarks that hair length classes and bangs are defined
// against: eyes, brow, chin, shoulders… Both the synthesiser (to cut a "chin length" bob) and the
// attribute measurement (to call a hairstyle "chin length") read them from here, so the two agree by
// construction.
#include "haar/geometry/head.h"

namespace haar {

// Metres, in the head's frame (y up, face toward +z).
struct HeadLandmarks {
  float skull_top_y;       // highest scalp point
  float front_hairline_y;  // hairline at the forehead centre
  float brow_y;            // brow ridge: bangs that stop above the eyes end above this
  float eye_y;
  float ear_lobe_y;
  float mouth_y;
  float chin_y;
  float neck_mid_y;
  float shoulder_y;    // top of the shoulders beside the neck
  float armpit_y;
  float mid_back_y;    // below the shipped bust, which is cut at y = 1.30
  float face_front_z;  // z of the forehead surface at brow height
  float head_half_width;  // x half-width of the cranium
};

// Landmarks of the shipped default head (haar/geometry/head_builder.cpp places the features there).
HeadLandmarks default_head_landmarks();

// Landmarks for any head: the default head's, scaled about the skull top by the ratio of the scalp's
// width to the default scalp's, and shifted to the head's skull top. Exact for the default head; an
// approximation for others (documented in docs/coordinates.md).
HeadLandmarks head_landmarks(const Head& head);

}  // namespace haar
