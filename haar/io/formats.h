#pragma once
// Per-format readers and writers behind read_hair / write_hair (internal to haar/io). Readers get the whole
// file in memory; writers get strands that already passed validate_for_write.
#include <cstddef>
#include <filesystem>
#include <string_view>

#include "haar/geometry/strands.h"
#include "haar/io/hair_io.h"

namespace haar::io {

Strands read_usc_data(const std::filesystem::path& path, std::string_view bytes, ReadReport& report);
void write_usc_data(const std::filesystem::path& path, const Strands& strands);

Strands read_cyhair(const std::filesystem::path& path, std::string_view bytes, ReadReport& report);
void write_cyhair(const std::filesystem::path& path, const Strands& strands);

Strands read_ply(const std::filesystem::path& path, std::string_view bytes, ReadReport& report,
                 std::size_t points_per_strand);
void write_ply(const std::filesystem::path& path, const Strands& strands, bool point_cloud);

Strands read_obj(const std::filesystem::path& path, std::string_view bytes, ReadReport& report);
void write_obj(const std::filesystem::path& path, const Strands& strands, bool segments);

Strands read_ct2hair_bin(const std::filesystem::path& path, std::string_view bytes, ReadReport& report);
void write_ct2hair_bin(const std::filesystem::path& path, const Strands& strands);

void write_usda(const std::filesystem::path& path, const Strands& strands, float width);

}  // namespace haar::io
