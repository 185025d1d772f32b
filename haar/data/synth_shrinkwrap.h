#pragma once
// Shrinkwrap: the last operator, which pushes every point that curls, frizz or interpolation moved into
// (or too near) the head back out along the SDF gradient. Points outside the head's padded bounding
// box are skipped without an SDF lookup.
#include <Eigen/Geometry>

#include <cstddef>

namespace haar {

class HeadSdf;

// Pushes points of the xyz buffer (n points) with sdf < clearance out to the clearance; returns how
// many moved. `region`: the box outside which no point can be nearer than `clearance`.
std::size_t shrinkwrap(float* xyz, std::size_t n, const HeadSdf& sdf, float clearance, const Eigen::AlignedBox3f& region);

}  // namespace haar
