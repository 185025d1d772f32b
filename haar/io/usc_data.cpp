// USC-HairSalon .data: int32 strand count, then per strand int32 point count and xyz float32 triples.
// The database stores 10,000 strands on fixed roots and marks a root without hair by a 1-point strand;
// the shared reader drops those and counts them.
#include "haar/core/atomic_file.h"
#include "haar/io/count_prefixed.h"
#include "haar/io/formats.h"

namespace haar::io {

Strands read_usc_data(const std::filesystem::path& path, std::string_view bytes, ReadReport& report) {
  return read_count_prefixed(path, bytes, 3, "USC-HairSalon .data", report);
}

void write_usc_data(const std::filesystem::path& path, const Strands& strands) {
  check_count_prefixed_limits(path, strands);
  write_file_atomic(path, [&](std::ostream& out) {
    write_int32(out, strands.num_strands());
    const float* pts = strands.raw_points().data();
    for (std::size_t s = 0; s < strands.num_strands(); ++s) {
      const std::size_t n = strands.strand_size(s);
      write_int32(out, n);
      out.write(reinterpret_cast<const char*>(pts + 3 * strands.strand_begin(s)),
                static_cast<std::streamsize>(3 * n * sizeof(float)));
    }
  });
}

}  // namespace haar::io
