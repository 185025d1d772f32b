#pragma once
// Trim: where a strand is cut, and its remaining part resampled to the output point count. A cut is the
// first place (after a minimum length) where the strand drops below a cutting line y(x) = plane_y +
// slope_x·x + slope_abs_x·|x| (straight, tilted for side-swept or V-shaped for curtain bangs), leaves an
// ellipsoid (an afro's rounded shape) or reaches a maximum length, whichever comes first.
#include <Eigen/Core>

#include <limits>

namespace haar {

struct Cut {
  float min_length = 0.f;
  float max_length = std::numeric_limits<float>::infinity();
  float plane_y = -std::numeric_limits<float>::infinity();
  float slope_x = 0.f, slope_abs_x = 0.f;
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();  // ellipsoid: |(p − centre) ⊙ scale| ≤ radius
  Eigen::Vector3f scale = Eigen::Vector3f::Ones();
  float radius = std::numeric_limits<float>::infinity();
};

// Arc length at which `cut` ends the polyline of n points (at most its whole length).
float cut_length(const float* xyz, int n, const Cut& cut);

// Resamples the first `length` of the polyline by arc length into m points (root and cut end exact).
void resample_prefix(const float* xyz, int n, float length, int m, float* out);

}  // namespace haar
