#include "haar/io/ply_header.h"

#include <charconv>
#include <system_error>

#include "haar/io/io_util.h"

namespace haar::io {
namespace {

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t begin = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > begin) words.push_back(line.substr(begin, i - begin));
  }
  return words;
}

bool parse_type(std::string_view s, PlyType& t) {
  struct Name {
    std::string_view a, b;
    PlyType t;
  };
  static constexpr Name kNames[] = {
      {"char", "int8", PlyType::Int8},     {"uchar", "uint8", PlyType::UInt8},     {"short", "int16", PlyType::Int16},
      {"ushort", "uint16", PlyType::UInt16}, {"int", "int32", PlyType::Int32},     {"uint", "uint32", PlyType::UInt32},
      {"float", "float32", PlyType::Float32}, {"double", "float64", PlyType::Float64}};
  for (const Name& n : kNames)
    if (s == n.a || s == n.b) {
      t = n.t;
      return true;
    }
  return false;
}

}  // namespace

std::size_t ply_type_size(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8: return 1;
    case PlyType::Int16:
    case PlyType::UInt16: return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 0;
}

bool ply_type_is_integer(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

int PlyElement::find(std::string_view prop) const {
  for (std::size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == prop) return static_cast<int>(i);
  return -1;
}

const PlyElement* PlyHeader::find(std::string_view name) const {
  for (const PlyElement& e : elements)
    if (e.name == name) return &e;
  return nullptr;
}

PlyHeader parse_ply_header(const std::filesystem::path& path, std::string_view bytes) {
  if (!(bytes.substr(0, 4) == "ply\n" || bytes.substr(0, 5) == "ply\r\n"))
    fail(path, "not a PLY file (it does not start with a \"ply\" line)");
  PlyHeader h;
  bool have_format = false;
  std::size_t pos = 0, line_no = 0;
  for (;;) {
    const std::size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) fail(path, "PLY header has no end_header line");
    std::string_view line = bytes.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string_view> w = split_words(line);
    const std::string at = "PLY header line " + std::to_string(line_no) + ": ";
    if (line_no == 1 || w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format") {
      if (w.size() < 2) fail(path, at + "format line names no encoding");
      if (w[1] == "ascii") h.encoding = PlyEncoding::Ascii;
      else if (w[1] == "binary_little_endian") h.encoding = PlyEncoding::BinaryLittleEndian;
      else if (w[1] == "binary_big_endian") h.encoding = PlyEncoding::BinaryBigEndian;
      else fail(path, at + "unknown encoding '" + std::string(w[1]) + "'");
      have_format = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) fail(path, at + "expected 'element <name> <count>'");
      PlyElement e;
      e.name = std::string(w[1]);
      const auto [end, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (ec != std::errc() || end != w[2].data() + w[2].size())
        fail(path, at + "element '" + e.name + "' has invalid count '" + std::string(w[2]) + "'");
      if (h.find(e.name)) fail(path, at + "element '" + e.name + "' is declared twice");
      h.elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (h.elements.empty()) fail(path, at + "property before any element");
      PlyProperty p;
      bool ok;
      if (w.size() >= 2 && w[1] == "list") {
        ok = w.size() == 5 && parse_type(w[2], p.count_type) && parse_type(w[3], p.type) &&
             ply_type_is_integer(p.count_type);
        p.is_list = true;
      } else {
        ok = w.size() == 3 && parse_type(w[1], p.type);
      }
      if (!ok) fail(path, at + "cannot parse property '" + std::string(line) + "'");
      p.name = std::string(w.back());
      if (h.elements.back().find(p.name) >= 0)
        fail(path, at + "property '" + p.name + "' is declared twice in element '" + h.elements.back().name + "'");
      h.elements.back().properties.push_back(std::move(p));
    } else {
      fail(path, at + "unknown keyword '" + std::string(w[0]) + "'");
    }
  }
  if (!have_format) fail(path, "PLY header has no format line");
  for (const PlyElement& e : h.elements)
    if (e.count > 0 && e.properties.empty())
      fail(path, "PLY element '" + e.name + "' has " + std::to_string(e.count) + " rows but no properties");
  h.body_offset = pos;
  return h;
}

}  // namespace haar::io
