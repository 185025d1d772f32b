#pragma once
// The combing field: which way hair leaves each root. Hair is combed away from the parting across the
// front of the head, falls radially (with a slight swirl) away from the crown whorl behind it, and the
// fringe patch over the forehead is combed forward by the bangs' style. Strands are also put into
// groups that interpolation and clumping must not mix (the two sides of a parting, the fringe), so a
// parting stays a clean line.
#include <Eigen/Core>

#include "haar/data/attributes.h"
#include "haar/data/synth_roots.h"

namespace haar {

struct CombField {
  Parting parting = Parting::Centre;
  Bangs bangs = Bangs::None;
  bool afro = false;
  float parting_v = 0.f;            // UV v of the parting line
  Eigen::Vector2f whorl{0.35f, 0.f};  // UV of the crown whorl
  Eigen::Vector3f whorl_p{0.f, 1.85f, -0.07f};  // its position on the scalp
  float swirl = 0.4f;               // tangential share of the whorl's radial fall (sign = handedness)
  float sweep = 1.f;                // +1/-1: the side (sign of x) side-swept bangs go to
  float fringe_u = -0.5f;           // the fringe patch: u below this …
  float fringe_half_v = 0.75f;      // … and |v| below this
};

// UV v of a parting (the subject's left is +x, where v is negative).
float parting_v(Parting p);

bool in_fringe(const CombField& f, const Eigen::Vector2f& uv);

struct CombSample {
  Eigen::Vector3f dir;  // unit, in the scalp's tangent plane
  int group = 0;        // 0/1: sides of the parting (or of curtain bangs), +2 in the fringe
  bool fringe = false;
};

CombSample comb(const CombField& f, const ScalpRoot& root);

}  // namespace haar
