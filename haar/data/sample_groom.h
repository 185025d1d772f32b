#pragma once
// A small procedural groom: strands rooted uniformly on the scalp, combed away from a parting, draped by
// gravity and kept outside the head. It makes the sample hairstyle of the demo and the test fixtures;
// the full attribute-driven synthesis builds on the same growth step.
#include <cstdint>

#include "haar/geometry/strands.h"

namespace haar {

struct Head;
class HeadSdf;

struct SampleGroomOptions {
  int strands = 30000;
  int points = 100;
  float length = 0.30f;         // mean strand length (m)
  float length_jitter = 0.15f;  // relative per-strand jitter
  float wave_amplitude = 0.003f;  // m; 0 = straight
  float wave_period = 0.05f;      // m along the strand
  float parting_v = 0.25f;        // UV v of the side parting (0 = centre)
  float bangs_length = 0.045f;   // strands rooted near the front hairline stop after this length (m)
  float clearance = 0.008f;     // minimum distance kept from the head surface (m)
  std::uint64_t seed = 0;
};

Strands sample_groom(const Head& head, const HeadSdf& sdf, const SampleGroomOptions& options = {});

}  // namespace haar
