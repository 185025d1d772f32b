#include "haar/render/histogram.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "haar/core/error.h"
#include "haar/render/font.h"

namespace haar {
namespace {

using Rgb = std::array<std::uint8_t, 3>;

void fill_rect(Image& img, int x0, int y0, int x1, int y1, const Rgb& c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x1); ++x) std::copy(c.begin(), c.end(), img.at(x, y));
}

}  // namespace

Image histogram_plot(const std::vector<HistogramSeries>& series, const std::string& title, const std::string& x_label, float scale,
                     int bins) {
  float hi = 0;
  bool any = false;
  for (const auto& s : series)
    for (float v : s.values) hi = std::max(hi, v), any = true;
  if (!any) throw ShapeError("histogram_plot: no values");
  hi = std::max(hi, 1e-9f);
  const int W = 720, H = 420, left = 60, right = 20, top = 40, bottom = 60;
  const std::uint8_t white[3] = {255, 255, 255};
  Image img(W, H, 3, white);
  const int pw = W - left - right, ph = H - top - bottom;
  const std::array<Rgb, 2> colours{Rgb{70, 110, 170}, Rgb{220, 120, 40}};
  const int n = static_cast<int>(std::min<std::size_t>(series.size(), colours.size()));
  const Rgb ink{0, 0, 0};
  for (int k = 0; k < n; ++k) {
    const auto& values = series[static_cast<std::size_t>(k)].values;
    std::vector<std::size_t> counts(static_cast<std::size_t>(bins), 0);
    for (float v : values) ++counts[static_cast<std::size_t>(std::clamp(static_cast<int>(v / hi * bins), 0, bins - 1))];
    const std::size_t peak = std::max<std::size_t>(1, *std::max_element(counts.begin(), counts.end()));
    // Side by side within each bin when two series share the chart.
    for (int b = 0; b < bins; ++b) {
      const int h = static_cast<int>(std::lround(static_cast<double>(ph) * counts[static_cast<std::size_t>(b)] / peak));
      const int x0 = left + b * pw / bins + 1, x1 = left + (b + 1) * pw / bins, mid = (x0 + x1) / 2;
      fill_rect(img, n == 1 ? x0 : (k == 0 ? x0 : mid), top + ph - h, n == 1 ? x1 : (k == 0 ? mid : x1), top + ph, colours[static_cast<std::size_t>(k)]);
    }
    const std::string legend = series[static_cast<std::size_t>(k)].label + " (" + std::to_string(values.size()) + ")";
    fill_rect(img, W - right - 220, top + 6 + 18 * k, W - right - 208, top + 18 + 18 * k, colours[static_cast<std::size_t>(k)]);
    draw_text(img, W - right - 202, top + 6 + 18 * k, legend, 1, ink);
  }
  fill_rect(img, left, top + ph, left + pw, top + ph + 1, ink);
  fill_rect(img, left - 1, top, left, top + ph, ink);
  draw_text(img, left, 12, title, 2, ink);
  char buf[64];
  for (int k = 0; k <= 4; ++k) {
    std::snprintf(buf, sizeof buf, "%.3g", hi * scale * k / 4);
    draw_text(img, left + k * pw / 4 - text_width(buf, 1) / 2, top + ph + 8, buf, 1, ink);
  }
  draw_text(img, left + pw / 2 - text_width(x_label, 2) / 2, H - 28, x_label, 2, ink);
  return img;
}

}  // namespace haar
