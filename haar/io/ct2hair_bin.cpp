// CT2Hair .bin: like USC .data but each point is 7 float32: xyz, a 3-vector CT2Hair uses as the tangent
// (or a colour), and a label. The reader keeps xyz; the writer stores unit tangents and label 0, the
// layout of CT2Hair's save_bin_strands, so its tools that shade by tangent work on our files.
#include <cmath>
#include <vector>

#include "haar/core/atomic_file.h"
#include "haar/io/count_prefixed.h"
#include "haar/io/formats.h"

namespace haar::io {

Strands read_ct2hair_bin(const std::filesystem::path& path, std::string_view bytes, ReadReport& report) {
  return read_count_prefixed(path, bytes, 7, "CT2Hair .bin", report);
}

void write_ct2hair_bin(const std::filesystem::path& path, const Strands& strands) {
  check_count_prefixed_limits(path, strands);
  write_file_atomic(path, [&](std::ostream& out) {
    write_int32(out, strands.num_strands());
    std::vector<float> rec;
    for (std::size_t s = 0; s < strands.num_strands(); ++s) {
      const StrandView p = strands.strand(s);
      const Eigen::Index n = p.rows();
      rec.assign(static_cast<std::size_t>(7 * n), 0.f);
      for (Eigen::Index k = 0; k < n; ++k) {
        // Forward difference, backward at the tip; a zero-length segment keeps a zero tangent.
        const Eigen::Vector3f d = k + 1 < n ? Eigen::Vector3f(p.row(k + 1) - p.row(k)) : Eigen::Vector3f(p.row(k) - p.row(k - 1));
        const float len = d.norm();
        const Eigen::Vector3f t = len > 0.f ? Eigen::Vector3f(d / len) : Eigen::Vector3f::Zero();
        float* r = rec.data() + 7 * k;
        for (int c = 0; c < 3; ++c) {
          r[c] = p(k, c);
          r[3 + c] = t[c];
        }
      }
      write_int32(out, static_cast<std::size_t>(n));
      out.write(reinterpret_cast<const char*>(rec.data()), static_cast<std::streamsize>(rec.size() * sizeof(float)));
    }
  });
}

}  // namespace haar::io
