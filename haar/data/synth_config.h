#pragma once
// Parameters of the procedural hairstyle synthesiser (haar/data/synth.h): how many strands, how the
// attributes are drawn, and the knobs of each grooming operator. Read from the `synth:` section of
// configs/data/synth.yaml; every default here is the shipped value.
#include <array>
#include <cstddef>

namespace haar {

// Relative weights of the values of one attribute (need not sum to 1; a zero removes the value).
template <std::size_t N>
using Weights = std::array<float, N>;

struct SynthConfig {
  int min_strands = 10000, max_strands = 30000;  // strands per hairstyle, drawn uniformly in this range
  int points = 100;                              // points per strand
  int guides = 900;                              // guide strands grown with collision, then interpolated
  float guide_step = 0.006f;                     // guide segment length (m)

  // Attribute distribution.
  Weights<8> length_weights{1, 1, 1, 1.2f, 1.2f, 1.4f, 1.2f, 1};  // buzz pixie ear chin neck shoulder armpit mid_back
  Weights<4> texture_weights{1.4f, 1, 1, 0.7f};                   // straight wavy curly kinky
  Weights<5> bangs_weights{2, 1, 1, 1, 1};                        // none blunt side_swept curtain choppy
  Weights<4> parting_weights{1, 1, 1, 1};                         // none left right centre
  Weights<3> volume_weights{1, 2, 1};                             // flat normal voluminous
  float afro_probability = 0.06f;  // chance of an afro (forces kinky/curly, voluminous, no bangs)

  // Growth (guides).
  float gravity = 30.f;        // bending toward -y per metre of arc, at the tip (per metre, point-count free)
  float root_stiffness = 0.5f; // share of the gravity withheld at the root, fading to 0 at the tip
  float friction = 0.35f;      // share of the downhill pull that still acts where hair lies on the head
  float comb_rate = 40.f;      // how hard the combing field steers hair lying on the head, per metre
  // Per volume (flat, normal, voluminous): the hair shell's offset from the head.
  struct VolumeParams {
    float clearance;  // nearest guide offset from the head (m)
    float thickness;  // guides spread their offsets over this much more (m)
    float root_lift;  // outward share of the direction a root leaves the scalp in
  };
  std::array<VolumeParams, 3> volume{{{0.002f, 0.003f, 0.05f}, {0.006f, 0.012f, 0.3f}, {0.012f, 0.028f, 0.8f}}};

  // Per texture with curls (wavy, curly, kinky): curl radius range; the pitch (arc per turn) grows
  // with the radius from pitch_min at radius_min to pitch_max at radius_max.
  struct CurlRange {
    float radius_min, radius_max, pitch_min, pitch_max;
  };
  std::array<CurlRange, 3> curl{{{0.006f, 0.012f, 0.07f, 0.11f}, {0.007f, 0.013f, 0.03f, 0.05f}, {0.003f, 0.006f, 0.012f, 0.02f}}};

  // Interpolation, clumping, curl, frizz, trim, shrinkwrap.
  int interpolation_neighbours = 3;  // guides blended per strand
  float clump_size = 40.f;           // mean strands per clump
  float clump_factor = 0.35f;        // pull toward the clump centre at the tip (0..1), straight hair
  float curly_clump_factor = 0.7f;   // the same for curly and kinky hair (ringlets)
  // Where a curl starts its turn. Clump: a random phase per clump, so neighbouring locks curl
  // independently and a texel's curl phase is a fresh draw in every hairstyle (texture then only
  // shows in the latents' second moments). Root: every strand starts in the same direction of its
  // root frame and a clump shares one pitch, so locks curl together and the texture word moves the
  // latents' mean. Clump is what datasets written before the key existed were grown with.
  enum class CurlPhase { Clump, Root };
  CurlPhase curl_phase = CurlPhase::Clump;
  float tip_spread = 0.3f;           // share of the pull released again at the very tip
  float frizz = 0.0015f;             // amplitude of the smooth per-strand noise at the tip (m)
  float kinky_frizz = 0.0025f;       // extra zig-zag amplitude of kinky hair (m)
  float flyaway_fraction = 0.01f;    // share of strands that stray from the hair
  float flyaway_amplitude = 0.02f;   // how far a flyaway's tip strays (m)
  float length_jitter = 0.35f;       // upward jitter of the cut, as a share of the gap to the next shorter class
  float shrinkwrap_clearance = 0.0008f;  // points nearer the head than this are pushed out to it (m)
};

}  // namespace haar
