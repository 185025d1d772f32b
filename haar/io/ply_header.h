#pragma once
// The PLY header: encoding, and each element with its row count and typed properties. Parsing checks the
// header is well formed; what the elements mean is up to the reader (haar/io/ply.cpp).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace haar::io {

enum class PlyType : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };
enum class PlyEncoding { Ascii, BinaryLittleEndian, BinaryBigEndian };

std::size_t ply_type_size(PlyType t);
bool ply_type_is_integer(PlyType t);

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;  // the value type, or for a list the item type
  bool is_list = false;
  PlyType count_type = PlyType::UInt8;  // lists only
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;

  // Index of the property called `name`, or -1.
  int find(std::string_view name) const;
};

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::Ascii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;  // first byte after the end_header line

  const PlyElement* find(std::string_view name) const;
};

PlyHeader parse_ply_header(const std::filesystem::path& path, std::string_view bytes);

}  // namespace haar::io
