#pragma once
// Plumbing shared by the hair-format readers and writers: whole-file loading, errors that name the file,
// and the checks every format applies to points.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "haar/geometry/strands.h"

namespace haar::io {

// Most points a file may declare. Beyond it the int32 offsets and indices of other tools overflow, and no
// real hairstyle comes close (HAAR's largest are ~10^7 points).
inline constexpr std::uint64_t kMaxPoints = std::uint64_t{1} << 31;

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what);

// The whole file in memory: formats are parsed from a buffer with bounds-checked reads, never per value
// through a stream.
std::string load_file(const std::filesystem::path& path);

// Index of the first of n xyz points with a NaN or Inf coordinate, or n when all are finite.
std::size_t first_non_finite(const float* xyz, std::size_t n);

// Writers' common precondition: every strand has at least 2 points, all finite.
void validate_for_write(const std::filesystem::path& path, const Strands& strands);

// Coordinates of a read hairstyle are positions in metres: finite and within kMaxCoordinate of the origin
// (a head is about 0.2 m wide). Anything else is a corrupted file or one in other units, and whatever
// sizes its work by the hairstyle's extent (grids, histograms, renders) would ask for unbounded memory.
constexpr float kMaxCoordinate = 10.0f;
// IoError naming the strand and the point, with a units hint where the extent looks like cm or mm.
void validate_read_geometry(const std::filesystem::path& path, const Strands& strands);

}  // namespace haar::io
