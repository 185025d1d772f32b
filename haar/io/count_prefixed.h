#pragma once
// The layout USC-HairSalon .data and CT2Hair .bin share: int32 strand count, then per strand an int32
// point count followed by that many records of float32 values, xyz first.
#include <cstddef>
#include <filesystem>
#include <ostream>
#include <string_view>

#include "haar/geometry/strands.h"
#include "haar/io/hair_io.h"

namespace haar::io {

// Strands of fewer than 2 points are dropped and counted in report.dropped_empty. `format` names the
// format in messages for files that do not fit the layout at all.
Strands read_count_prefixed(const std::filesystem::path& path, std::string_view bytes, std::size_t floats_per_point,
                            const char* format, ReadReport& report);

// Throws unless the counts fit the layout's int32 fields.
void check_count_prefixed_limits(const std::filesystem::path& path, const Strands& strands);

void write_int32(std::ostream& out, std::size_t value);

}  // namespace haar::io
