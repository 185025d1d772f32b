#include "haar/geometry/hair_map.h"

#include <algorithm>
#include <limits>
#include <string>

#include "haar/core/error.h"
#include "haar/geometry/point_cloud.h"

namespace haar {
namespace {

// K = 1 result set that breaks distance ties towards the lowest index, so the answer does not depend
// on the tree layout. worstDist() is widened slightly because nanoflann prunes with an incrementally
// accumulated (rounded) bound and only visits points strictly closer than worstDist().
class NearestLowestIndex {
 public:
  bool addPoint(float dist, std::uint32_t index) {
    if (dist < best_ || (dist == best_ && index < index_)) {
      best_ = dist;
      index_ = index;
    }
    return true;
  }
  float worstDist() const { return best_ + best_ * 1e-5f; }
  bool full() const { return index_ != kNone; }
  std::uint32_t index() const { return index_; }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  float best_ = std::numeric_limits<float>::infinity();
  std::uint32_t index_ = kNone;
};

// Portable U{0 … n−1}: std::uniform_int_distribution differs between standard libraries, but the
// mt19937_64 stream does not, so rejection sampling on it keeps jitter identical everywhere.
std::uint64_t uniform_below(Rng& rng, std::uint64_t n) {
  const std::uint64_t threshold = (0 - n) % n;  // 2^64 mod n: the biased low tail
  std::uint64_t r;
  do r = rng();
  while (r < threshold);
  return r % n;
}

std::size_t require_uniform(const Strands& strands, const char* who) {
  const std::size_t n = strands.uniform_size();
  if (n == 0)
    throw ShapeError(std::string(who) + ": strands must be non-empty with one shared point count (got " +
                     std::to_string(strands.num_strands()) +
                     (strands.empty() ? " strands" : " strands of varying length") +
                     "); resample with resample_arclength");
  return n;
}

int cell_size(int T, int P) {
  if (P < 1 || P > T || T % P != 0)
    throw ShapeError("texel subsampling: patch size " + std::to_string(P) + " must divide the map resolution " +
                     std::to_string(T));
  return T / P;
}

// Checks the texels against both maps and returns the uniform point count.
std::size_t check_texels(const HairMap& hair, const ScalpMap& scalp, const Strands& strands,
                         const std::vector<std::int32_t>& texels) {
  const std::size_t n = require_uniform(strands, "hair map strands");
  if (hair.T != scalp.T || hair.texel_strand.size() != scalp.face.size())
    throw ShapeError("hair map of resolution " + std::to_string(hair.T) + " used with a scalp map of resolution " +
                     std::to_string(scalp.T));
  const auto texel_count = static_cast<std::int32_t>(scalp.face.size());
  for (std::int32_t t : texels) {
    if (t < 0 || t >= texel_count || !scalp.valid(t) || !hair.valid(t))
      throw ShapeError("hair map: texel " + std::to_string(t) + " is not an on-scalp texel of the " +
                       std::to_string(scalp.T) + "² map");
    if (static_cast<std::size_t>(hair.texel_strand[static_cast<std::size_t>(t)]) >= strands.num_strands())
      throw ShapeError("hair map: texel " + std::to_string(t) + " refers to strand " +
                       std::to_string(hair.texel_strand[static_cast<std::size_t>(t)]) + " of only " +
                       std::to_string(strands.num_strands()) + "; was the map built from these strands?");
  }
  return n;
}

}  // namespace

int HairMap::num_valid() const {
  return static_cast<int>(
      std::count_if(texel_strand.begin(), texel_strand.end(), [](std::int32_t s) { return s >= 0; }));
}

HairMap build_hair_map(const ScalpMap& scalp, const Strands& strands) {
  require_uniform(strands, "build_hair_map");
  if (strands.num_strands() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw ShapeError("build_hair_map: too many strands (" + std::to_string(strands.num_strands()) + ")");
  std::vector<float> roots(3 * strands.num_strands());
  for (std::size_t s = 0; s < strands.num_strands(); ++s) {
    const auto root = strands.strand(s).row(0);
    for (int d = 0; d < 3; ++d) roots[3 * s + static_cast<std::size_t>(d)] = root(d);
  }
  const XyzCloud cloud{roots.data(), strands.num_strands()};
  const XyzTree tree(3, cloud);

  HairMap hair;
  hair.T = scalp.T;
  hair.texel_strand.assign(scalp.face.size(), -1);
  for (std::size_t t = 0; t < scalp.face.size(); ++t) {
    if (scalp.face[t] < 0) continue;
    const Eigen::RowVector3f O = scalp.roots.row(static_cast<Eigen::Index>(t));
    NearestLowestIndex nearest;
    tree.findNeighbors(nearest, O.data(), nanoflann::SearchParams());
    hair.texel_strand[t] = static_cast<std::int32_t>(nearest.index());
  }
  return hair;
}

Strands hair_strands_world(const HairMap& hair, const ScalpMap& scalp, const Strands& strands,
                           const std::vector<std::int32_t>& texels) {
  const std::size_t n = check_texels(hair, scalp, strands, texels);
  std::vector<float> xyz(texels.size() * n * 3);
  StrandViewMut out(xyz.data(), static_cast<Eigen::Index>(texels.size() * n), 3);
  for (std::size_t i = 0; i < texels.size(); ++i) {
    const auto t = static_cast<std::size_t>(texels[i]);
    const StrandView S = strands.strand(static_cast<std::size_t>(hair.texel_strand[t]));
    // H[p] = S[p] + (O − S[0]): a rigid translation snapping the root onto the texel.
    const Eigen::RowVector3f shift = scalp.roots.row(static_cast<Eigen::Index>(t)) - S.row(0);
    out.middleRows(static_cast<Eigen::Index>(i * n), static_cast<Eigen::Index>(n)) = S.rowwise() + shift;
    out.row(static_cast<Eigen::Index>(i * n)) = scalp.roots.row(static_cast<Eigen::Index>(t));  // exact, no rounding
  }
  return Strands::from_uniform(std::move(xyz), n);
}

Strands hair_strands_local(const HairMap& hair, const ScalpMap& scalp, const Strands& strands,
                           const std::vector<std::int32_t>& texels) {
  const std::size_t n = check_texels(hair, scalp, strands, texels);
  std::vector<float> xyz(texels.size() * n * 3);
  StrandViewMut out(xyz.data(), static_cast<Eigen::Index>(texels.size() * n), 3);
  for (std::size_t i = 0; i < texels.size(); ++i) {
    const auto t = static_cast<std::size_t>(texels[i]);
    const StrandView S = strands.strand(static_cast<std::size_t>(hair.texel_strand[t]));
    const Eigen::Matrix3f& R = scalp.frame_at(texels[i]);
    const Eigen::RowVector3f root = S.row(0);
    // L[p] = R_f (H[p] − O) = R_f (S[p] − S[0]); the right-hand form keeps L[0] exactly 0 and avoids
    // cancelling the ~metre root offset in float. Row form: (R x)ᵀ = xᵀ Rᵀ; fixed-size, so no temporaries.
    for (std::size_t p = 0; p < n; ++p)
      out.row(static_cast<Eigen::Index>(i * n + p)) = (S.row(static_cast<Eigen::Index>(p)) - root) * R.transpose();
  }
  return Strands::from_uniform(std::move(xyz), n);
}

std::vector<std::int32_t> TexelSubsample::valid_texels() const {
  std::vector<std::int32_t> out;
  for (std::size_t i = 0; i < texel.size(); ++i)
    if (mask[i]) out.push_back(texel[i]);
  return out;
}

TexelSubsample jitter_subsample(const ScalpMap& scalp, int P, Rng& rng) {
  const int k = cell_size(scalp.T, P);
  TexelSubsample sub;
  sub.T = scalp.T;
  sub.P = P;
  sub.texel.resize(static_cast<std::size_t>(P) * static_cast<std::size_t>(P));
  sub.mask.resize(sub.texel.size());
  for (int a = 0; a < P; ++a)
    for (int c = 0; c < P; ++c) {
      const int o = static_cast<int>(uniform_below(rng, static_cast<std::uint64_t>(k) * static_cast<std::uint64_t>(k)));
      const int texel = scalp.index(a * k + o / k, c * k + o % k);
      const auto cell = static_cast<std::size_t>(a * P + c);
      sub.texel[cell] = texel;
      sub.mask[cell] = scalp.valid(texel) ? 1 : 0;
    }
  return sub;
}

std::vector<std::uint8_t> conservative_patch_mask(const ScalpMap& scalp, int P) {
  const int k = cell_size(scalp.T, P);
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(P) * static_cast<std::size_t>(P), 1);
  for (int row = 0; row < scalp.T; ++row)
    for (int col = 0; col < scalp.T; ++col)
      if (!scalp.valid(row, col)) mask[static_cast<std::size_t>((row / k) * P + col / k)] = 0;
  return mask;
}

}  // namespace haar
