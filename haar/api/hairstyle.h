#pragma once
// Part of haar's public API (haar/haar.h; docs/cpp_library.md). A generated hairstyle: polyline strands
// rooted on the head's scalp, in metres in the head's frame (y up, +z the face), root first, with the
// guide strands and latent map it was decoded from. Writes the formats DCC tools read and renders previews.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "haar/core/export.h"

namespace haar {

struct HairstyleData;  // the library's side

class HAAR_API Hairstyle {
 public:
  Hairstyle();  // no strands
  std::int64_t num_strands() const;
  // Every point as x, y, z floats, strand after strand: strand i is points [offsets()[i], offsets()[i+1]).
  const std::vector<float>& points() const;
  const std::vector<std::int64_t>& offsets() const;  // num_strands() + 1 entries, starting at 0
  const std::string& prompt() const;                 // the prompt (or condition file stem) it was sampled for
  std::uint64_t seed() const;

  // Writes `stem`.<format> for each format — data (Cem Yuksel's .data), hair, ply, obj, bin, usda — plus
  // `stem`_guides.ply and `stem`_latent.safetensors; "png" adds front, side and back renders. Each file
  // is written atomically. Returns the paths written. Throws haar::Error naming an unknown format.
  std::vector<std::filesystem::path> save(const std::filesystem::path& stem,
                                          const std::vector<std::string>& formats = {"data", "ply", "png"}) const;
  // A shaded three-quarter view on the head, `size`×`size` pixels, as a PNG file (written atomically).
  void render_png(const std::filesystem::path& file, int size = 512) const;

 private:
  friend class Generator;
  explicit Hairstyle(std::shared_ptr<const HairstyleData> data);
  std::shared_ptr<const HairstyleData> data_;
};

}  // namespace haar
