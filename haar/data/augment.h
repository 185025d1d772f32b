#pragma once
// Offline geometric augmentations of HAAR (haar-python-reference §8.1): stretch/squeeze, rotation,
// curliness and cut, applied to root-relative strands in a common patch frame G of the scalp, K seeded
// variants per hairstyle, with the attributes they change (length class, texture) updated.
//
// Fixes against the reference (§10): G is the rotation nearest to the mean of the face frames (polar
// decomposition), not the raw mean, so going back to world is Gᵀ and strand shapes are not sheared; the
// curl's binormal is defined on straight strands and its normal is made orthogonal to it, so the added
// displacement never exceeds the drawn radius; every draw comes from (seed, purpose, variant) streams,
// so switching one augmentation on or off leaves the others' draws unchanged.
#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "haar/data/attributes.h"
#include "haar/geometry/landmarks.h"
#include "haar/geometry/strands.h"

namespace haar {

class ConfigReader;
struct Head;
struct TriMesh;

struct AugmentConfig {
  struct Stretch {
    bool enabled = true;
    float sigma = 0.15f;               // per-axis factor a = 1 + sigma·|N(0,1)|
    float squeeze_probability = 0.3f;  // per axis: use 1/a instead
  } stretch;
  struct Rotation {
    bool enabled = false;
    float max_angle = 6.2831853f;  // θ ~ U(0, max_angle) about G's third (normal) axis, radians
  } rotation;
  struct Curl {
    bool enabled = false;
    float max_radius = 0.0025f;  // metres; drawn radius R = U·max_radius
    float max_curls = 8.f;       // phase runs over U·max_curls half turns along the strand
    int root_points = 20;        // the radius ramps in over these points, so the root stays fixed
    int smooth_window = 32;      // trailing moving average of the strand's frame
  } curl;
  struct Cut {
    bool enabled = true;
    float probability = 0.3f;
    int min_keep = 50;  // keep L ~ U{min_keep … P−1} points of every strand
  } cut;
};

// Reads (and finishes) an `augment:` section (configs/data/augment.yaml).
AugmentConfig read_augment_config(ConfigReader section);

// The rotation nearest to `m` in the Frobenius norm (polar factor via SVD, det forced to +1).
Eigen::Matrix3f nearest_rotation(const Eigen::Matrix3f& m);

// G: nearest rotation to the UV-area-weighted mean of the scalp's face frames R_f. The reference
// averages over the in-mask texels of a 256² raster, which is the same weighting sampled.
Eigen::Matrix3f patch_frame(const TriMesh& scalp);

// The random choices of one variant (identity values when an augmentation is off or not drawn).
struct AugmentDraw {
  Eigen::Vector3f scale = Eigen::Vector3f::Ones();
  float angle = 0.f;
  float curl_radius = 0.f, curl_half_turns = 0.f;
  int keep = 0;  // 0 = no cut
};

// Single operations on root-relative strands (root at the origin, patch-frame coordinates).
void stretch_strands(Strands& q, const Eigen::Vector3f& scale);
void rotate_strands(Strands& q, float angle);  // about the z axis
// Adds a helix of radius R·w_p around each strand's smoothed centre line (w ramps 0 → 1 over
// `root_points`), with phase 0 … half_turns·π from root to tip. |displacement| ≤ R.
void curl_strands(Strands& q, float radius, float half_turns, int root_points, int smooth_window);
// Keeps the first `keep` points of every strand and linearly resamples them (index space, end points
// included) back to the strand's point count. Requires uniform strands and 2 ≤ keep ≤ points.
Strands cut_strands(const Strands& q, int keep);

// Length class of a hairstyle from its geometry: buzz and pixie by the 90th-percentile strand length
// (< 3 cm, < 9 cm), the others by the landmark nearest to the height the longest 10 % of strands reach.
LengthClass measure_length_class(const Strands& strands, const HeadLandmarks& landmarks);

class Augmenter {
 public:
  Augmenter(const Head& head, AugmentConfig config);

  struct Variant {
    Strands strands;
    std::optional<HairAttributes> attributes;
    AugmentDraw draw;
  };

  // What variant `variant` of `seed` draws; deterministic.
  AugmentDraw draw(std::uint64_t seed, std::uint64_t variant, std::size_t points) const;
  // Variant `variant` of a uniform hairstyle (world coordinates). Attributes, when known, are updated: the
  // length class moves by as many classes as the measured class moved, curls raise the texture.
  Variant apply(const Strands& strands, const std::optional<HairAttributes>& attributes, std::uint64_t seed,
                std::uint64_t variant) const;

  const Eigen::Matrix3f& frame() const { return frame_; }
  const AugmentConfig& config() const { return config_; }

 private:
  AugmentConfig config_;
  Eigen::Matrix3f frame_;
  HeadLandmarks landmarks_;
};

}  // namespace haar
