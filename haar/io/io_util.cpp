#include "haar/io/io_util.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <new>
#include <system_error>

#include "haar/core/error.h"

namespace fs = std::filesystem;

namespace haar::io {
namespace {

std::string fmt_float(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", static_cast<double>(v));
  return buf;
}

}  // namespace


void fail(const fs::path& path, const std::string& what) { throw IoError(path.string() + ": " + what); }

std::string load_file(const fs::path& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) fail(path, "cannot open: file does not exist");
  if (ec) fail(path, "cannot open: " + ec.message());
  if (!fs::is_regular_file(st)) fail(path, "cannot read: not a regular file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) fail(path, "cannot read size: " + ec.message());
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open for reading (check permissions)");
  std::string bytes;
  try {
    bytes.resize(static_cast<std::size_t>(size));
  } catch (const std::bad_alloc&) {
    fail(path, "file of " + std::to_string(size) + " bytes does not fit in memory");
  }
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (static_cast<std::uintmax_t>(in.gcount()) != size)
    fail(path, "read error after " + std::to_string(in.gcount()) + " of " + std::to_string(size) + " bytes");
  return bytes;
}

std::size_t first_non_finite(const float* xyz, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(xyz[3 * i]) || !std::isfinite(xyz[3 * i + 1]) || !std::isfinite(xyz[3 * i + 2])) return i;
  return n;
}

void validate_for_write(const fs::path& path, const Strands& strands) {
  const float* pts = strands.raw_points().data();
  for (std::size_t s = 0; s < strands.num_strands(); ++s) {
    const std::size_t n = strands.strand_size(s);
    if (n < 2)
      fail(path, "cannot write strand " + std::to_string(s) + " of " + std::to_string(n) +
                     " point(s): every strand needs at least 2 (readers drop shorter ones)");
    const std::size_t bad = first_non_finite(pts + 3 * strands.strand_begin(s), n);
    if (bad != n)
      fail(path, "cannot write strand " + std::to_string(s) + ": point " + std::to_string(bad) +
                     " has a NaN or Inf coordinate");
  }
}

void validate_read_geometry(const fs::path& path, const Strands& strands) {
  const std::vector<float>& xyz = strands.raw_points();
  const std::size_t n = strands.num_points();
  // "strand s, point p" of flat point i, through the offsets table (only on the error path).
  const auto where = [&](std::size_t i) {
    const auto& off = strands.offsets();
    const std::size_t s = static_cast<std::size_t>(std::upper_bound(off.begin(), off.end(), static_cast<std::int64_t>(i)) - off.begin()) - 1;
    return "strand " + std::to_string(s) + ", point " + std::to_string(i - strands.strand_begin(s)) + ": coordinate ";
  };
  const std::size_t bad = first_non_finite(xyz.data(), n);
  if (bad != n) {
    const float* p = xyz.data() + 3 * bad;
    const float v = !std::isfinite(p[0]) ? p[0] : !std::isfinite(p[1]) ? p[1] : p[2];
    fail(path, where(bad) + fmt_float(v) + " is not a number; this file is corrupted");
  }
  const auto far = std::find_if(xyz.begin(), xyz.end(), [](float v) { return std::abs(v) > kMaxCoordinate; });
  if (far == xyz.end()) return;
  const float extent = std::abs(*std::max_element(xyz.begin(), xyz.end(), [](float a, float b) { return std::abs(a) < std::abs(b); }));
  const std::string units = extent <= 100 * kMaxCoordinate    ? " (the hairstyle spans " + fmt_float(extent) + ": centimetres? divide by 100)"
                            : extent <= 1000 * kMaxCoordinate ? " (the hairstyle spans " + fmt_float(extent) + ": millimetres? divide by 1000)"
                                                               : "";
  fail(path, where(static_cast<std::size_t>(far - xyz.begin()) / 3) + fmt_float(*far) + " is not a position in metres (haar reads metres, |x| <= " +
                 fmt_float(kMaxCoordinate) + "); this file is corrupted or not in metres" + units);
}

}  // namespace haar::io
