// Cem Yuksel's .hair (cyHair): a 128-byte header, then the arrays its bit field declares, in a fixed
// order: u16 segments per strand, xyz points, thickness, transparency, colours. Without the segments array
// every strand has the header's default segment count. Only points are read; the writer stores segments
// and points and leaves thickness, transparency and colour to the header defaults.
#include <array>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "haar/core/atomic_file.h"
#include "haar/io/byte_cursor.h"
#include "haar/io/formats.h"
#include "haar/io/io_util.h"

namespace haar::io {
namespace {

constexpr std::size_t kHeaderBytes = 128;
constexpr std::size_t kInfoBytes = 88;
constexpr std::uint32_t kHasSegments = 1, kHasPoints = 2, kHasThickness = 4, kHasTransparency = 8, kHasColors = 16;
constexpr std::size_t kMaxStrandPoints = std::size_t{std::numeric_limits<std::uint16_t>::max()} + 1;

template <class T>
void put(std::string& buf, std::size_t at, T v) {
  std::memcpy(buf.data() + at, &v, sizeof v);
}

}  // namespace

Strands read_cyhair(const std::filesystem::path& path, std::string_view bytes, ReadReport& report) {
  if (bytes.size() < kHeaderBytes)
    fail(path, "truncated: file has " + std::to_string(bytes.size()) + " bytes, a .hair header needs 128");
  if (bytes.substr(0, 4) != "HAIR") fail(path, "not a Cem Yuksel .hair file (no \"HAIR\" signature)");
  ByteCursor cur(bytes, path);
  cur.take(4, "signature");
  const auto hair_count = cur.read<std::uint32_t>("hair count");
  const auto point_count = cur.read<std::uint32_t>("point count");
  const auto arrays = cur.read<std::uint32_t>("array flags");
  const auto default_segments = cur.read<std::uint32_t>("default segments");
  cur.take(kHeaderBytes - cur.pos(), "header defaults");

  if (!(arrays & kHasPoints)) fail(path, "header declares no points array (array flags " + std::to_string(arrays) + ")");
  if (point_count > kMaxPoints) fail(path, "header says " + std::to_string(point_count) + " points, more than the limit of 2^31");
  // 64-bit sums of 32-bit counts times small sizes cannot overflow.
  const std::uint64_t pc = point_count;
  std::uint64_t expected = kHeaderBytes + 12 * pc;
  if (arrays & kHasSegments) expected += 2 * std::uint64_t{hair_count};
  if (arrays & kHasThickness) expected += 4 * pc;
  if (arrays & kHasTransparency) expected += 4 * pc;
  if (arrays & kHasColors) expected += 12 * pc;
  const std::string counts = std::to_string(hair_count) + " strands, " + std::to_string(point_count) +
                             " points and array flags " + std::to_string(arrays);
  if (expected > bytes.size())
    fail(path, "truncated: header says " + counts + ", which need " + std::to_string(expected) +
                   " bytes, but the file has " + std::to_string(bytes.size()));
  if (expected < bytes.size())
    fail(path, std::to_string(bytes.size() - expected) + " unexpected bytes after the arrays the header declares (" +
                   counts + " use " + std::to_string(expected) + " of " + std::to_string(bytes.size()) + " bytes)");

  const char* segments = (arrays & kHasSegments) ? cur.take(2 * std::size_t{hair_count}, "segments array") : nullptr;
  const char* points = cur.take(12 * std::size_t{point_count}, "points array");
  auto strand_points = [&](std::size_t s) -> std::size_t {
    if (!segments) return std::size_t{default_segments} + 1;
    std::uint16_t seg;
    std::memcpy(&seg, segments + 2 * s, sizeof seg);
    return std::size_t{seg} + 1;
  };

  // Strands cover the points array exactly; checked before allocating so that a bad count fails cleanly.
  std::uint64_t total = 0, kept_strands = 0, kept_points = 0;
  if (segments) {
    for (std::size_t s = 0; s < hair_count; ++s) {
      const std::size_t n = strand_points(s);
      total += n;
      if (n >= 2) {
        ++kept_strands;
        kept_points += n;
      }
    }
  } else {
    total = std::uint64_t{hair_count} * (std::uint64_t{default_segments} + 1);  // < 2^64: both factors < 2^32 + 1
    if (default_segments >= 1) {
      kept_strands = hair_count;
      kept_points = total;
    }
  }
  if (total != pc)
    fail(path, "strand lengths add up to " + std::to_string(total) + " points but the header says " +
                   std::to_string(point_count) + (segments ? " (segments array)" : " (default segment count " +
                   std::to_string(default_segments) + " for every strand)"));

  Strands out;
  out.reserve(static_cast<std::size_t>(kept_strands), static_cast<std::size_t>(kept_points));
  std::vector<float> xyz;
  std::size_t first = 0;
  for (std::size_t s = 0; s < hair_count; ++s) {
    const std::size_t n = strand_points(s);
    const char* src = points + 12 * first;
    first += n;
    if (n < 2) {
      ++report.dropped_empty;
      continue;
    }
    xyz.resize(3 * n);
    std::memcpy(xyz.data(), src, 12 * n);
    const std::size_t bad = first_non_finite(xyz.data(), n);
    if (bad != n)
      fail(path, "strand " + std::to_string(s) + " point " + std::to_string(bad) + " has a NaN or Inf coordinate");
    out.add_strand(xyz.data(), n);
  }
  return out;
}

void write_cyhair(const std::filesystem::path& path, const Strands& strands) {
  if (strands.num_strands() > std::numeric_limits<std::uint32_t>::max() ||
      strands.num_points() > std::numeric_limits<std::uint32_t>::max())
    fail(path, "cannot write " + std::to_string(strands.num_points()) + " points in " +
                   std::to_string(strands.num_strands()) + " strands: .hair counts are 32-bit");
  for (std::size_t s = 0; s < strands.num_strands(); ++s)
    if (strands.strand_size(s) > kMaxStrandPoints)
      fail(path, "cannot write strand " + std::to_string(s) + " of " + std::to_string(strands.strand_size(s)) +
                     " points: .hair stores at most 65536 points per strand");

  std::string header(kHeaderBytes, '\0');
  std::memcpy(header.data(), "HAIR", 4);
  put(header, 4, static_cast<std::uint32_t>(strands.num_strands()));
  put(header, 8, static_cast<std::uint32_t>(strands.num_points()));
  put(header, 12, kHasSegments | kHasPoints);
  const std::size_t uniform = strands.uniform_size();
  put(header, 16, static_cast<std::uint32_t>(uniform > 0 ? uniform - 1 : 0));
  put(header, 20, 1.f);  // thickness
  put(header, 24, 0.f);  // transparency
  for (int c = 0; c < 3; ++c) put(header, 28 + 4 * c, 1.f);  // colour
  const char info[] = "haar strand hairstyle";
  static_assert(sizeof info <= kInfoBytes, "info text must fit the header");
  std::memcpy(header.data() + (kHeaderBytes - kInfoBytes), info, sizeof info);

  std::vector<std::uint16_t> segments(strands.num_strands());
  for (std::size_t s = 0; s < segments.size(); ++s) segments[s] = static_cast<std::uint16_t>(strands.strand_size(s) - 1);

  write_file_atomic(path, [&](std::ostream& out) {
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    out.write(reinterpret_cast<const char*>(segments.data()), static_cast<std::streamsize>(2 * segments.size()));
    out.write(reinterpret_cast<const char*>(strands.raw_points().data()),
              static_cast<std::streamsize>(strands.raw_points().size() * sizeof(float)));
  });
}

}  // namespace haar::io
