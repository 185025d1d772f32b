// OBJ polylines: `v x y z` vertices and `l i j ...` elements (1-based indices, negative ones counted back
// from the last vertex defined so far, `i/t` texture suffixes ignored). Consecutive `l` elements that share
// an endpoint are joined, so files that store strands as chains of 2-point segments (Perm, our own
// segment variant) read back as whole strands. All other statements (faces, normals, groups) are ignored.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "haar/core/atomic_file.h"
#include "haar/io/formats.h"
#include "haar/io/io_util.h"
#include "haar/io/polyline_join.h"
#include "haar/io/text_scan.h"
#include "haar/io/text_sink.h"

namespace fs = std::filesystem;

namespace haar::io {

Strands read_obj(const fs::path& path, std::string_view bytes, ReadReport& report) {
  std::vector<float> xyz;
  PolylineJoiner joiner;
  std::vector<std::uint32_t> run;
  std::uint64_t max_index = 0;
  std::size_t max_index_line = 0;
  std::size_t pos = 0, line_no = 0;
  while (pos < bytes.size()) {
    std::size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) nl = bytes.size();
    std::string_view line = bytes.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    line = line.substr(0, line.find('#'));
    const std::string at = "line " + std::to_string(line_no) + ": ";
    TokenScanner ts(line);
    const std::string_view keyword = ts.next();
    if (keyword == "v") {
      float c[3];
      for (float& v : c) {
        const std::string_view tok = ts.next();
        if (!parse_float(tok, v)) fail(path, at + "vertex needs 3 numeric coordinates, got '" + std::string(tok) + "'");
      }
      if (!std::isfinite(c[0]) || !std::isfinite(c[1]) || !std::isfinite(c[2]))
        fail(path, at + "vertex has a NaN or Inf coordinate");
      xyz.insert(xyz.end(), c, c + 3);
    } else if (keyword == "l") {
      run.clear();
      const auto defined = static_cast<std::int64_t>(xyz.size() / 3);
      for (std::string_view tok = ts.next(); !tok.empty(); tok = ts.next()) {
        std::int64_t i = 0;
        if (!parse_int(tok.substr(0, tok.find('/')), i) || i == 0)
          fail(path, at + "invalid vertex index '" + std::string(tok) + "' in 'l' element (indices start at 1)");
        const std::int64_t r = i > 0 ? i - 1 : defined + i;
        if (r < 0)
          fail(path, at + "relative index " + std::to_string(i) + " reaches before the first vertex (" +
                         std::to_string(defined) + " defined so far)");
        if (static_cast<std::uint64_t>(r) >= kMaxPoints) fail(path, at + "vertex index " + std::to_string(i) + " is beyond 2^31");
        if (static_cast<std::uint64_t>(r) >= max_index) {
          max_index = static_cast<std::uint64_t>(r);
          max_index_line = line_no;
        }
        run.push_back(static_cast<std::uint32_t>(r));
      }
      if (run.empty()) fail(path, at + "'l' element lists no vertices");
      joiner.add(run.data(), run.size());
    }
  }
  const std::size_t num_vertices = xyz.size() / 3;
  if (num_vertices > kMaxPoints) fail(path, std::to_string(num_vertices) + " vertices exceed the limit of 2^31");
  if (joiner.empty()) {
    if (num_vertices > 0) fail(path, "OBJ has " + std::to_string(num_vertices) + " vertices but no 'l' polylines (a mesh, not strands?)");
    return Strands();
  }
  if (max_index >= num_vertices)
    fail(path, "line " + std::to_string(max_index_line) + ": vertex index " + std::to_string(max_index + 1) +
                   " but the file has only " + std::to_string(num_vertices) + " vertices");
  if (joiner.num_indices() > kMaxPoints) fail(path, "'l' elements list more than 2^31 points");
  return joiner.build(xyz, report);
}

void write_obj(const fs::path& path, const Strands& strands, bool segments) {
  write_file_atomic(
      path,
      [&](std::ostream& out) {
        TextSink t(out);
        t << "# haar hairstyle: " << std::uint64_t{strands.num_strands()} << " strands, "
          << std::uint64_t{strands.num_points()} << " points\no hair\n";
        const std::vector<float>& pts = strands.raw_points();
        for (std::size_t i = 0; i < pts.size(); i += 3) t << "v " << pts[i] << ' ' << pts[i + 1] << ' ' << pts[i + 2] << '\n';
        for (std::size_t s = 0; s < strands.num_strands(); ++s) {
          const std::uint64_t first = strands.strand_begin(s) + 1, n = strands.strand_size(s);
          if (segments) {
            for (std::uint64_t k = 0; k + 1 < n; ++k) t << "l " << first + k << ' ' << first + k + 1 << '\n';
          } else {
            t << 'l';
            for (std::uint64_t k = 0; k < n; ++k) t << ' ' << first + k;
            t << '\n';
          }
        }
        t.flush();
      },
      false);
}

}  // namespace haar::io
