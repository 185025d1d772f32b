#pragma once
// The procedural default head: a closed, exactly left/right symmetric bust (cranium, face with modest
// brow/nose/mouth/chin relief, neck, shoulders, a flat cut at y = 1.30 m) placed where the
// USC-HairSalon / Neural Haircut head sits (metres, y up, face toward +z, skull top at y ≈ 1.888), so
// hairstyles in that frame fit it without a transform. The scalp is everything above a natural
// hairline and carries the UV convention documented in head.h.
#include "haar/geometry/head.h"

namespace haar {

struct HeadBuildOptions {
  int azimuth_segments = 96;     // vertices per ring; even, so that the mesh mirrors exactly in x
  double scalp_spacing = 0.007;  // target distance between rings along the scalp (m)
  double face_spacing = 0.007;   // same over the face and neck
  double body_spacing = 0.015;   // same over the shoulders and chest
  // The hairline maps to |u|^q + |v|^q = 1: q = 2 is a disc, larger fills more of the square; 6 gives
  // the coverage of Neural Haircut's UV map (about 87 % of a 32x32 texel grid, 92 % of 64x64).
  double uv_squareness = 6.0;
};

// Throws ShapeError for invalid options.
Head build_default_head(const HeadBuildOptions& options = {});

}  // namespace haar
