#pragma once
// Rotation-minimising (parallel-transported) frames along a polyline, the reference that curls and
// frizz displace points in. The first normal is the tangent's component of a fixed reference direction,
// so neighbouring strands with similar shapes get similar frames and curl in phase (ringlets).
#include <Eigen/Core>

#include <vector>

namespace haar {

struct StrandFrame {
  Eigen::Vector3f t, n, b;  // tangent, normal, binormal (orthonormal)
};

void strand_frames(const float* xyz, int n, std::vector<StrandFrame>& frames);

}  // namespace haar
