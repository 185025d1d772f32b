#pragma once
// Curl: each point is displaced about the strand's own axis, along an ellipse in its transported frame
// that turns once per `pitch` of arc: a helix (curly, coily) when round, a planar wave (wavy) when
// flat. The radius ramps in over the first centimetres so roots stay on the scalp; kinky hair adds a
// fast zig-zag on top.
#include <cstdint>

namespace haar {

struct CurlParams {
  float radius = 0.f;        // m
  float pitch = 0.03f;       // arc length per turn (m)
  float roundness = 1.f;     // minor/major axis of the ellipse: 1 helix, 0 planar wave
  float phase = 0.f;         // radians
  float ramp = 0.02f;        // arc length over which the radius grows from 0 (m)
  float zigzag = 0.f;        // kinky zig-zag amplitude (m)
  float zigzag_period = 0.006f;  // m of arc
  std::uint64_t noise_seed = 0;  // per-strand irregularity of the zig-zag
};

// Offset of the displacement at arc length s, in the (normal, binormal) plane, as (a, b).
void curl_offset(float s, const CurlParams& p, float& a, float& b);

// Curls the polyline of n points in place (the root point does not move).
void curl_strand(float* xyz, int n, const CurlParams& p);

}  // namespace haar
