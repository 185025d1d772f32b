// USD ASCII: one BasisCurves prim of linear curves, Y up, metres. Hand-written because Debian ships no
// OpenUSD; the layer holds only what usdview, Blender and Omniverse need to show strands as tubes.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "haar/core/atomic_file.h"
#include "haar/io/formats.h"
#include "haar/io/io_util.h"
#include "haar/io/text_sink.h"

namespace fs = std::filesystem;

namespace haar::io {

void write_usda(const fs::path& path, const Strands& strands, float width) {
  if (!std::isfinite(width) || !(width > 0.f))
    fail(path, "USD curve width must be a positive finite number, got " + std::to_string(width));
  // Extent covers the tubes, not just their centre lines.
  float lo[3], hi[3];
  for (int c = 0; c < 3; ++c) {
    lo[c] = std::numeric_limits<float>::max();
    hi[c] = std::numeric_limits<float>::lowest();
  }
  const std::vector<float>& pts = strands.raw_points();
  for (std::size_t i = 0; i < pts.size(); i += 3)
    for (std::size_t c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], pts[i + c]);
      hi[c] = std::max(hi[c], pts[i + c]);
    }

  write_file_atomic(
      path,
      [&](std::ostream& out) {
        TextSink t(out);
        t << "#usda 1.0\n(\n    defaultPrim = \"hair\"\n    metersPerUnit = 1\n    upAxis = \"Y\"\n)\n\n"
          << "def BasisCurves \"hair\"\n{\n    uniform token type = \"linear\"\n    uniform token wrap = \"nonperiodic\"\n";
        if (!pts.empty()) {
          t << "    float3[] extent = [(";
          for (int c = 0; c < 3; ++c) t << (c ? ", " : "") << lo[c] - 0.5f * width;
          t << "), (";
          for (int c = 0; c < 3; ++c) t << (c ? ", " : "") << hi[c] + 0.5f * width;
          t << ")]\n";
        }
        t << "    int[] curveVertexCounts = [";
        for (std::size_t s = 0; s < strands.num_strands(); ++s) t << (s ? ", " : "") << std::uint64_t{strands.strand_size(s)};
        t << "]\n    point3f[] points = [";
        for (std::size_t i = 0; i < pts.size(); i += 3)
          t << (i ? ", (" : "(") << pts[i] << ", " << pts[i + 1] << ", " << pts[i + 2] << ')';
        t << "]\n    float[] widths = [" << width << "] (\n        interpolation = \"constant\"\n    )\n}\n";
        t.flush();
      },
      false);
}

}  // namespace haar::io
