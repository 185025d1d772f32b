#pragma once
// Guide growth: a strand stepped out from its root along a combing direction, bent by gravity, kept at a
// clearance outside the head (and shoulders) and, where it lies on the head, sliding only downhill
// against friction. The drape rates are per metre of arc, so the shape does not depend on the step.
#include <Eigen/Core>

namespace haar {

class HeadSdf;

// An axis-aligned region in front of the face that hair (other than bangs) is pushed out of sideways,
// so that side hair frames the face instead of covering it.
struct FaceGuard {
  float half_width = 0.f;  // |x| below this is the face
  float y_min = 0.f, y_max = 0.f;
  float z_min = 0.f;  // in front of this plane
};

struct GrowParams {
  float step = 0.005f;          // segment length (m)
  int points = 100;
  float gravity = 52.f;         // bending toward the pull per metre of arc at the tip
  float root_stiffness = 0.77f; // share of the bending withheld at the root, fading linearly to the tip
  float friction = 0.35f;       // share of the downhill pull not held back where the strand lies on the head
  float clearance = 0.008f;     // distance kept from the head surface (m)
  float hug = 0.008f;           // within this of the clearance shell the strand lies along the head (m)
  Eigen::Vector3f pull{0, -1, 0};  // gravity direction plus any per-strand wobble (not normalised)
  // Combing: while the strand lies on the head above comb_min_y, its direction is steered toward the
  // tangential part of `comb` at a rate per metre that fades to zero over comb_length of arc, as a
  // brush holds the hair near the roots only (zero rate: no combing).
  Eigen::Vector3f comb = Eigen::Vector3f::Zero();
  float comb_rate = 0.f;
  float comb_length = 0.12f;
  float comb_min_y = 0.f;
  const FaceGuard* face = nullptr;
};

// Writes params.points points (xyz) to out, root first.
void grow_strand(const HeadSdf& sdf, const Eigen::Vector3f& root, Eigen::Vector3f dir, const GrowParams& params,
                 float* out);

// Bending rate at fraction t (0 root .. 1 tip) of the strand.
inline float bending_rate(float t, const GrowParams& p) { return p.gravity * (1.f - p.root_stiffness * (1.f - t)); }

}  // namespace haar
