#pragma once
// Histogram charts drawn with the built-in font (no plotting library): one or two series over shared
// bins, each normalised to its own peak so sets of different sizes compare by shape.
#include <string>
#include <vector>

#include "haar/render/image.h"

namespace haar {

struct HistogramSeries {
  std::string label;
  std::vector<float> values;
};

// Values are binned over [0, max of all values]; `scale` multiplies values for the axis labels (e.g. 100
// for metres shown as cm). Throws ShapeError when every series is empty.
Image histogram_plot(const std::vector<HistogramSeries>& series, const std::string& title, const std::string& x_label,
                     float scale = 1.f, int bins = 40);

}  // namespace haar
