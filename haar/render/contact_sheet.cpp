#include "haar/render/contact_sheet.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "haar/core/error.h"
#include "haar/render/font.h"

namespace haar {
namespace {

constexpr std::uint8_t kBackground[3] = {255, 255, 255};
constexpr std::array<std::uint8_t, 3> kCaptionColour{40, 40, 40};

void check_sheet_options(const SheetOptions& o) {
  if (o.columns < 0 || o.cell_width < 0 || o.cell_height < 0 || o.caption_scale < 1 || o.caption_lines < 1 ||
      o.padding < 0)
    throw ConfigError("contact_sheet: columns, cell size and padding must be >= 0, caption scale and lines >= 1");
}

// Copies `img` into `sheet` with its top-left at (x, y), blending RGBA over the sheet.
void paste(Image& sheet, const Image& img, int x, int y) {
  for (int j = 0; j < img.height; ++j)
    for (int i = 0; i < img.width; ++i) {
      const std::uint8_t* s = img.at(i, j);
      std::uint8_t* d = sheet.at(x + i, y + j);
      const int a = img.channels == 4 ? s[3] : 255;
      for (int c = 0; c < 3; ++c) d[c] = static_cast<std::uint8_t>((s[c] * a + d[c] * (255 - a) + 127) / 255);
    }
}

}  // namespace

Image contact_sheet(const std::vector<Image>& cells, const std::vector<std::string>& captions,
                    const SheetOptions& options) {
  check_sheet_options(options);
  if (cells.empty()) throw ShapeError("contact_sheet: no images");
  if (!captions.empty() && captions.size() != cells.size())
    throw ShapeError("contact_sheet: " + std::to_string(captions.size()) + " captions for " +
                     std::to_string(cells.size()) + " images");
  int cell_w = options.cell_width, cell_h = options.cell_height;
  for (const Image& img : cells) {
    if (img.width <= 0 || img.height <= 0 || (img.channels != 3 && img.channels != 4) ||
        img.pixels.size() != static_cast<std::size_t>(img.width) * img.height * img.channels)
      throw ShapeError("contact_sheet: invalid image of " + std::to_string(img.width) + "x" +
                       std::to_string(img.height) + "x" + std::to_string(img.channels));
    if (options.cell_width == 0) cell_w = std::max(cell_w, img.width);
    if (options.cell_height == 0) cell_h = std::max(cell_h, img.height);
  }
  const int count = static_cast<int>(cells.size());
  const int columns = options.columns > 0 ? std::min(options.columns, count)
                                          : static_cast<int>(std::ceil(std::sqrt(static_cast<double>(count))));
  const int rows = (count + columns - 1) / columns;
  const int scale = options.caption_scale, pad = options.padding;
  const bool any_caption = std::any_of(captions.begin(), captions.end(), [](const std::string& c) { return !c.empty(); });
  const int caption_h = any_caption ? options.caption_lines * kLineHeight * scale : 0;
  const int block_h = cell_h + (any_caption ? pad / 2 + caption_h : 0);

  Image sheet(columns * cell_w + (columns + 1) * pad, rows * block_h + (rows + 1) * pad, 3, kBackground);
  const int max_chars = (cell_w + scale) / (kGlyphAdvance * scale);
  for (int n = 0; n < count; ++n) {
    const int x0 = pad + (n % columns) * (cell_w + pad), y0 = pad + (n / columns) * (block_h + pad);
    const Image& img = cells[static_cast<std::size_t>(n)];
    // Shrink only: a small render is shown at its own pixels rather than blown up.
    const double fit = std::min({1.0, static_cast<double>(cell_w) / img.width, static_cast<double>(cell_h) / img.height});
    const int w = std::max(1, static_cast<int>(std::lround(img.width * fit)));
    const int h = std::max(1, static_cast<int>(std::lround(img.height * fit)));
    paste(sheet, fit < 1.0 ? resize_area(img, w, h) : img, x0 + (cell_w - w) / 2, y0 + (cell_h - h) / 2);
    if (captions.empty()) continue;
    const std::vector<std::string> lines =
        wrap_text(captions[static_cast<std::size_t>(n)], max_chars, options.caption_lines);
    for (std::size_t l = 0; l < lines.size(); ++l)
      draw_text(sheet, x0 + (cell_w - text_width(lines[l], scale)) / 2,
                y0 + cell_h + pad / 2 + static_cast<int>(l) * kLineHeight * scale, lines[l], scale, kCaptionColour);
  }
  return sheet;
}

}  // namespace haar
