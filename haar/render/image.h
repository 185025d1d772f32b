#pragma once
// 8-bit raster images and their PNG files.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace haar {

// Interleaved 8-bit pixels, rows top to bottom; channels is 3 (RGB) or 4 (RGBA, straight alpha).
struct Image {
  int width = 0, height = 0, channels = 3;
  std::vector<std::uint8_t> pixels;

  Image() = default;
  // A width x height image filled with `fill` (its first `channels` bytes are used).
  Image(int width, int height, int channels, const std::uint8_t* fill);

  std::uint8_t* at(int x, int y) { return pixels.data() + (static_cast<std::size_t>(y) * width + x) * channels; }
  const std::uint8_t* at(int x, int y) const {
    return pixels.data() + (static_cast<std::size_t>(y) * width + x) * channels;
  }
};

// Writes `image` as an 8-bit RGB or RGBA PNG via a temporary file renamed into place. Throws ShapeError
// for an inconsistent image and IoError naming `path` when the file cannot be written.
void write_png(const std::filesystem::path& path, const Image& image);

// Reads a PNG as RGB, or RGBA when the file has transparency; grey and palette files are expanded.
// Throws IoError naming `path`.
Image read_png(const std::filesystem::path& path);

// Area-averaged resampling (box filter), so downscaled hair keeps its density instead of aliasing.
Image resize_area(const Image& image, int width, int height);

}  // namespace haar
