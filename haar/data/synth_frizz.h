#pragma once
// Frizz and flyaways: the per-strand irregularity that keeps dense hair from looking combed by machine.
// Frizz is a smooth random displacement (two sine octaves per frame axis, random frequencies and
// phases) growing toward the tip; a flyaway is a strand whose end strays from the hair, bending away
// quadratically along its length.
#include <Eigen/Core>

#include "haar/core/rng.h"

namespace haar {

struct FrizzParams {
  float amplitude = 0.f;     // displacement at the tip (m)
  float wavelength = 0.04f;  // of the coarser octave (m of arc)
};

// Displaces points of the polyline (n points) in place; the root does not move.
void frizz_strand(float* xyz, int n, const FrizzParams& p, Rng& rng);

// Bends the strand so that its tip moves by `amplitude` along `direction` (unit), by t² along it.
void flyaway_strand(float* xyz, int n, const Eigen::Vector3f& direction, float amplitude);

}  // namespace haar
