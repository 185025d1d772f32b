#include "haar/render/image.h"

#include <png.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "haar/core/atomic_file.h"
#include "haar/core/error.h"

namespace haar {

Image::Image(int w, int h, int c, const std::uint8_t* fill) : width(w), height(h), channels(c) {
  if (w <= 0 || h <= 0 || (c != 3 && c != 4))
    throw ShapeError("Image: invalid size " + std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(c));
  pixels.resize(static_cast<std::size_t>(w) * h * c);
  for (std::size_t i = 0; i < pixels.size(); i += c) std::memcpy(&pixels[i], fill, c);
}

namespace {

void check_image(const Image& image, const char* what) {
  const bool ok = image.width > 0 && image.height > 0 && (image.channels == 3 || image.channels == 4) &&
                  image.pixels.size() == static_cast<std::size_t>(image.width) * image.height * image.channels;
  if (!ok)
    throw ShapeError(std::string(what) + ": image of " + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + "x" + std::to_string(image.channels) + " with " +
                     std::to_string(image.pixels.size()) + " bytes is inconsistent");
}

// Source pixels and weights that make up each destination pixel along one axis.
struct Taps {
  std::vector<int> first;       // per destination pixel: index into src/weight
  std::vector<int> src;
  std::vector<float> weight;
};

Taps area_taps(int src_size, int dst_size) {
  Taps t;
  const double scale = static_cast<double>(src_size) / dst_size;
  for (int d = 0; d < dst_size; ++d) {
    t.first.push_back(static_cast<int>(t.src.size()));
    const double lo = d * scale, hi = (d + 1) * scale;
    for (int s = static_cast<int>(lo); s < src_size && s < hi; ++s) {
      const double w = std::min<double>(hi, s + 1) - std::max<double>(lo, s);
      if (w <= 0) continue;
      t.src.push_back(s);
      t.weight.push_back(static_cast<float>(w / scale));
    }
  }
  t.first.push_back(static_cast<int>(t.src.size()));
  return t;
}

}  // namespace

void write_png(const std::filesystem::path& path, const Image& image) {
  check_image(image, ("write_png " + path.string()).c_str());
  write_path_atomic(path, [&](const std::filesystem::path& tmp) {
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    png.width = static_cast<png_uint_32>(image.width);
    png.height = static_cast<png_uint_32>(image.height);
    png.format = image.channels == 4 ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB;
    const int ok = png_image_write_to_file(&png, tmp.c_str(), 0, image.pixels.data(), 0, nullptr);
    const std::string message = png.message;
    png_image_free(&png);
    if (!ok) throw IoError(path.string() + ": cannot write PNG: " + message);
  });
}

Image read_png(const std::filesystem::path& path) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    const std::string message = png.message;
    png_image_free(&png);
    throw IoError(path.string() + ": cannot read PNG: " + message);
  }
  const bool alpha = (png.format & PNG_FORMAT_FLAG_ALPHA) != 0;
  png.format = alpha ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB;
  Image image;
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  image.channels = alpha ? 4 : 3;
  image.pixels.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.pixels.data(), 0, nullptr)) {
    const std::string message = png.message;
    png_image_free(&png);
    throw IoError(path.string() + ": cannot decode PNG: " + message);
  }
  return image;
}

Image resize_area(const Image& image, int width, int height) {
  check_image(image, "resize_area");
  if (width <= 0 || height <= 0)
    throw ShapeError("resize_area: invalid target size " + std::to_string(width) + "x" + std::to_string(height));
  if (width == image.width && height == image.height) return image;
  const int c = image.channels;
  const Taps tx = area_taps(image.width, width), ty = area_taps(image.height, height);

  // Horizontal pass into floats, then vertical, so each source byte is rounded only once.
  std::vector<float> rows(static_cast<std::size_t>(image.height) * width * c, 0.f);
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* src = image.at(0, y);
    float* dst = &rows[static_cast<std::size_t>(y) * width * c];
    for (int x = 0; x < width; ++x)
      for (int k = tx.first[x]; k < tx.first[x + 1]; ++k)
        for (int ch = 0; ch < c; ++ch) dst[x * c + ch] += tx.weight[k] * src[tx.src[k] * c + ch];
  }
  Image out;
  out.width = width;
  out.height = height;
  out.channels = c;
  out.pixels.resize(static_cast<std::size_t>(width) * height * c);
  std::vector<float> acc(static_cast<std::size_t>(width) * c);
  for (int y = 0; y < height; ++y) {
    std::fill(acc.begin(), acc.end(), 0.f);
    for (int k = ty.first[y]; k < ty.first[y + 1]; ++k) {
      const float w = ty.weight[k];
      const float* src = &rows[static_cast<std::size_t>(ty.src[k]) * width * c];
      for (std::size_t i = 0; i < acc.size(); ++i) acc[i] += w * src[i];
    }
    std::uint8_t* dst = out.at(0, y);
    for (std::size_t i = 0; i < acc.size(); ++i)
      dst[i] = static_cast<std::uint8_t>(std::clamp(acc[i] + 0.5f, 0.f, 255.f));
  }
  return out;
}

}  // namespace haar
