#include "haar/io/count_prefixed.h"

#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "haar/io/byte_cursor.h"
#include "haar/io/io_util.h"

namespace haar::io {
namespace {

std::string at_byte(const ByteCursor& cur) {
  return "(byte " + std::to_string(cur.pos()) + " of " + std::to_string(cur.size()) + ")";
}

}  // namespace

Strands read_count_prefixed(const std::filesystem::path& path, std::string_view bytes, std::size_t floats_per_point,
                            const char* format, ReadReport& report) {
  const std::size_t point_bytes = 4 * floats_per_point;
  ByteCursor cur(bytes, path);
  if (bytes.size() < 4)
    fail(path, "truncated: file has " + std::to_string(bytes.size()) + " bytes, too few for the 4-byte strand count");
  const std::int32_t header = cur.read<std::int32_t>("strand count");
  if (header < 0) fail(path, "invalid strand count " + std::to_string(header) + " in the header");
  const auto num_strands = static_cast<std::size_t>(header);
  // Every strand takes at least its 4-byte count, which bounds a plausible header before any allocation.
  if (num_strands > cur.remaining() / 4)
    fail(path, "header says " + std::to_string(num_strands) + " strands but the file's " +
                   std::to_string(bytes.size()) + " bytes can hold at most " + std::to_string(cur.remaining() / 4) +
                   " (truncated, or not a " + format + " file)");

  // Pass 1 walks the counts only: a bad count is reported before anything is allocated, and the output is
  // then reserved exactly.
  std::size_t kept_strands = 0, kept_points = 0;
  for (std::size_t s = 0; s < num_strands; ++s) {
    if (cur.remaining() < 4)
      fail(path, "truncated: header says " + std::to_string(num_strands) + " strands but file ends after strand " +
                     std::to_string(s) + " " + at_byte(cur));
    const std::int32_t n = cur.read<std::int32_t>("point count");
    if (n <= 0) fail(path, "strand " + std::to_string(s) + " has invalid point count " + std::to_string(n) + " " + at_byte(cur));
    const std::size_t need = static_cast<std::size_t>(n) * point_bytes;
    if (need > cur.remaining())
      fail(path, "truncated: strand " + std::to_string(s) + " of " + std::to_string(num_strands) + " has " +
                     std::to_string(n) + " points (" + std::to_string(need) + " bytes) but only " +
                     std::to_string(cur.remaining()) + " bytes remain " + at_byte(cur));
    cur.take(need, "strand points");
    if (n >= 2) {
      ++kept_strands;
      kept_points += static_cast<std::size_t>(n);
    }
  }
  if (cur.remaining() != 0)
    fail(path, std::to_string(cur.remaining()) + " unexpected bytes after the last of " + std::to_string(num_strands) +
                   " strands " + at_byte(cur) + ": the strand count is wrong or this is not a " + format + " file");
  if (kept_points > kMaxPoints) fail(path, std::to_string(kept_points) + " points exceed the limit of 2^31");

  Strands out;
  out.reserve(kept_strands, kept_points);
  std::vector<float> xyz;
  ByteCursor data(bytes, path);
  data.take(4, "strand count");
  for (std::size_t s = 0; s < num_strands; ++s) {
    const auto n = static_cast<std::size_t>(data.read<std::int32_t>("point count"));
    const char* rec = data.take(n * point_bytes, "strand points");
    if (n < 2) {
      ++report.dropped_empty;
      continue;
    }
    xyz.resize(3 * n);
    for (std::size_t k = 0; k < n; ++k) std::memcpy(&xyz[3 * k], rec + k * point_bytes, 3 * sizeof(float));
    const std::size_t bad = first_non_finite(xyz.data(), n);
    if (bad != n)
      fail(path, "strand " + std::to_string(s) + " point " + std::to_string(bad) + " has a NaN or Inf coordinate");
    out.add_strand(xyz.data(), n);
  }
  return out;
}

void check_count_prefixed_limits(const std::filesystem::path& path, const Strands& strands) {
  constexpr auto kMax = static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max());
  if (strands.num_strands() > kMax)
    fail(path, "cannot write " + std::to_string(strands.num_strands()) + " strands: the format's int32 count holds at most " +
                   std::to_string(kMax));
  for (std::size_t s = 0; s < strands.num_strands(); ++s)
    if (strands.strand_size(s) > kMax)
      fail(path, "cannot write strand " + std::to_string(s) + " of " + std::to_string(strands.strand_size(s)) +
                     " points: the format's int32 count holds at most " + std::to_string(kMax));
}

void write_int32(std::ostream& out, std::size_t value) {
  const auto v = static_cast<std::int32_t>(value);
  out.write(reinterpret_cast<const char*>(&v), sizeof v);
}

}  // namespace haar::io
