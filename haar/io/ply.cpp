// PLY hairstyles in either of two layouts. Without edges (HAAR, NeuralHaircut, trimesh point clouds) the
// vertices are strand-major, root first, a fixed number of points per strand. With an `edge` element
// (vertex1, vertex2), strands are the polylines its consecutive edges trace; this is what Blender imports
// as a mesh of strands. Faces and any other element or property are skipped.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

#include "haar/core/atomic_file.h"
#include "haar/io/byte_cursor.h"
#include "haar/io/formats.h"
#include "haar/io/io_util.h"
#include "haar/io/ply_header.h"
#include "haar/io/polyline_join.h"
#include "haar/io/text_scan.h"

namespace fs = std::filesystem;

namespace haar::io {
namespace {

template <class T>
T load(const char* p, bool swap) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

double decode(const char* p, PlyType t, bool swap) {
  switch (t) {
    case PlyType::Int8: return load<std::int8_t>(p, swap);
    case PlyType::UInt8: return load<std::uint8_t>(p, swap);
    case PlyType::Int16: return load<std::int16_t>(p, swap);
    case PlyType::UInt16: return load<std::uint16_t>(p, swap);
    case PlyType::Int32: return load<std::int32_t>(p, swap);
    case PlyType::UInt32: return load<std::uint32_t>(p, swap);
    case PlyType::Float32: return load<float>(p, swap);
    case PlyType::Float64: return load<double>(p, swap);
  }
  return 0.0;
}

// Which output value (0..2) each property of an element fills, or -1 for properties that are skipped.
using Slots = std::vector<int>;

Slots find_slots(const fs::path& path, const PlyElement& e, std::initializer_list<const char*> names, bool integer) {
  Slots slots(e.properties.size(), -1);
  int slot = 0;
  for (const char* name : names) {
    const int i = e.find(name);
    if (i < 0) fail(path, "PLY element '" + e.name + "' has no property '" + name + "'");
    const PlyProperty& p = e.properties[static_cast<std::size_t>(i)];
    if (p.is_list || ply_type_is_integer(p.type) != integer)
      fail(path, "PLY property '" + e.name + "." + name + "' must be a " +
                     (integer ? "scalar integer" : "float or double") + " property");
    slots[static_cast<std::size_t>(i)] = slot++;
  }
  return slots;
}

std::size_t min_row_bytes(const PlyElement& e, bool ascii) {
  if (ascii) return e.properties.size();  // every value is at least one character
  std::size_t n = 0;
  for (const PlyProperty& p : e.properties) n += ply_type_size(p.is_list ? p.count_type : p.type);
  return n;
}

template <class Sink>
void read_binary_rows(const fs::path& path, ByteCursor& cur, const PlyElement& e, const Slots& slots, bool swap,
                      Sink&& sink) {
  const std::string what = "PLY element '" + e.name + "'";
  double v[3] = {0.0, 0.0, 0.0};
  const bool has_lists = std::any_of(e.properties.begin(), e.properties.end(), [](const PlyProperty& p) { return p.is_list; });
  if (!has_lists) {
    // Fixed-size rows: only the wanted values are decoded.
    struct Target {
      std::size_t offset;
      PlyType type;
      int slot;
    };
    std::vector<Target> targets;
    std::size_t stride = 0;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      if (slots[i] >= 0) targets.push_back({stride, e.properties[i].type, slots[i]});
      stride += ply_type_size(e.properties[i].type);
    }
    const char* base = cur.take(static_cast<std::size_t>(e.count) * stride, what.c_str());
    for (std::size_t row = 0; row < e.count; ++row) {
      const char* r = base + row * stride;
      for (const Target& t : targets) v[t.slot] = decode(r + t.offset, t.type, swap);
      sink(row, v);
    }
    return;
  }
  for (std::size_t row = 0; row < e.count; ++row) {
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const PlyProperty& p = e.properties[i];
      if (p.is_list) {
        const double n = decode(cur.take(ply_type_size(p.count_type), what.c_str()), p.count_type, swap);
        if (n < 0) fail(path, what + " row " + std::to_string(row) + " has a negative list length");
        cur.take(static_cast<std::size_t>(n) * ply_type_size(p.type), what.c_str());
      } else {
        const char* q = cur.take(ply_type_size(p.type), what.c_str());
        if (slots[i] >= 0) v[slots[i]] = decode(q, p.type, swap);
      }
    }
    sink(row, v);
  }
}

template <class Sink>
void read_ascii_rows(const fs::path& path, std::string_view body, std::size_t header_lines, TokenScanner& ts,
                     const PlyElement& e, const Slots& slots, Sink&& sink) {
  double v[3] = {0.0, 0.0, 0.0};
  auto where = [&](std::size_t row) {
    return "PLY element '" + e.name + "' row " + std::to_string(row) + " (line " +
           std::to_string(header_lines + line_at(body, ts.offset())) + ")";
  };
  auto next = [&](std::size_t row) {
    const std::string_view tok = ts.next();
    if (tok.empty())
      fail(path, "truncated: " + where(row) + " of " + std::to_string(e.count) + " ends early");
    return tok;
  };
  for (std::size_t row = 0; row < e.count; ++row) {
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const PlyProperty& p = e.properties[i];
      const std::string_view tok = next(row);
      if (p.is_list) {
        std::int64_t n = 0;
        if (!parse_int(tok, n) || n < 0) fail(path, where(row) + ": invalid list length '" + std::string(tok) + "'");
        // Each item must be a token that is there: a huge length runs into the end of the file.
        for (std::int64_t k = 0; k < n; ++k) next(row);
        continue;
      }
      if (slots[i] < 0) continue;
      bool ok;
      if (p.type == PlyType::Float32) {
        float f = 0.f;
        ok = parse_float(tok, f);
        v[slots[i]] = f;
      } else if (p.type == PlyType::Float64) {
        ok = parse_double(tok, v[slots[i]]);
      } else {
        std::int64_t n = 0;
        ok = parse_int(tok, n);
        v[slots[i]] = static_cast<double>(n);
      }
      if (!ok)
        fail(path, where(row) + ": cannot parse '" + std::string(tok) + "' as property '" + p.name + "'");
    }
    sink(row, v);
  }
}

}  // namespace

Strands read_ply(const fs::path& path, std::string_view bytes, ReadReport& report, std::size_t points_per_strand) {
  const PlyHeader h = parse_ply_header(path, bytes);
  const bool ascii = h.encoding == PlyEncoding::Ascii;
  const bool swap = h.encoding == PlyEncoding::BinaryBigEndian;
  const PlyElement* vertex_el = h.find("vertex");
  if (!vertex_el) fail(path, "PLY file has no 'vertex' element");
  if (vertex_el->count > kMaxPoints)
    fail(path, "PLY header declares " + std::to_string(vertex_el->count) + " vertices, more than the limit of 2^31");
  const PlyElement* edge_el = h.find("edge");
  // Some writers declare an empty edge element for plain point data, so only edges that are there count.
  const bool use_edges = edge_el && edge_el->count > 0;

  ByteCursor cur(bytes, path);
  cur.take(h.body_offset, "PLY header");
  const std::string_view body = bytes.substr(h.body_offset);
  TokenScanner ts(body);
  const std::size_t header_lines = line_at(bytes, h.body_offset) - 1;

  std::vector<float> xyz;
  std::vector<std::uint32_t> edges;
  for (const PlyElement& e : h.elements) {
    if (e.count == 0) continue;
    const std::size_t remaining = ascii ? ts.remaining() : cur.remaining();
    const std::size_t min_row = min_row_bytes(e, ascii);
    if (e.count > remaining / min_row)
      fail(path, "truncated: PLY element '" + e.name + "' declares " + std::to_string(e.count) +
                     " rows of at least " + std::to_string(min_row) + " bytes but only " + std::to_string(remaining) +
                     " bytes remain");
    const auto count = static_cast<std::size_t>(e.count);

    Slots slots(e.properties.size(), -1);
    auto skip = [](std::size_t, const double*) {};
    auto store_vertex = [&](std::size_t row, const double* v) {
      for (std::size_t c = 0; c < 3; ++c) {
        // Also rejects doubles beyond float range, whose conversion would be undefined.
        if (!(std::abs(v[c]) <= std::numeric_limits<float>::max()))
          fail(path, "PLY vertex " + std::to_string(row) + " has a NaN, Inf or beyond-float coordinate");
        xyz[3 * row + c] = static_cast<float>(v[c]);
      }
    };
    auto store_edge = [&](std::size_t row, const double* v) {
      for (std::size_t c = 0; c < 2; ++c) {
        if (v[c] < 0 || v[c] >= static_cast<double>(vertex_el->count))
          fail(path, "PLY edge " + std::to_string(row) + " refers to vertex " + std::to_string(static_cast<std::int64_t>(v[c])) +
                         " but there are " + std::to_string(vertex_el->count) + " vertices");
        edges[2 * row + c] = static_cast<std::uint32_t>(v[c]);
      }
    };
    auto read_rows = [&](const Slots& s, auto&& sink) {
      if (ascii)
        read_ascii_rows(path, body, header_lines, ts, e, s, sink);
      else
        read_binary_rows(path, cur, e, s, swap, sink);
    };
    if (&e == vertex_el) {
      slots = find_slots(path, e, {"x", "y", "z"}, false);
      xyz.resize(3 * count);
      read_rows(slots, store_vertex);
    } else if (&e == edge_el) {
      slots = find_slots(path, e, {"vertex1", "vertex2"}, true);
      edges.resize(2 * count);
      read_rows(slots, store_edge);
    } else {
      read_rows(slots, skip);
    }
  }

  const std::size_t num_vertices = xyz.size() / 3;
  if (use_edges) {
    PolylineJoiner joiner;
    for (std::size_t i = 0; i < edges.size(); i += 2) joiner.add(edges.data() + i, 2);
    if (joiner.num_indices() > kMaxPoints) fail(path, "PLY edges trace more than 2^31 points");
    return joiner.build(xyz, report);
  }
  if (points_per_strand < 2)
    fail(path, "cannot split a PLY point cloud into strands of " + std::to_string(points_per_strand) +
                   " points; need at least 2");
  if (num_vertices % points_per_strand != 0)
    fail(path, "PLY point cloud of " + std::to_string(num_vertices) + " vertices (no edges) is not a whole number of " +
                   std::to_string(points_per_strand) + "-point strands; set the points per strand it was written with");
  return Strands::from_uniform(std::move(xyz), points_per_strand);
}

void write_ply(const fs::path& path, const Strands& strands, bool point_cloud) {
  const std::size_t num_vertices = strands.num_points();
  if (num_vertices > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    fail(path, "cannot write " + std::to_string(num_vertices) + " points: PLY edge indices are int32");
  const std::size_t uniform = strands.uniform_size();
  if (point_cloud && !strands.empty() && uniform == 0)
    fail(path, "a point-cloud PLY needs strands of equal length; resample them or write with edges");
  const std::size_t num_edges = num_vertices - strands.num_strands();

  std::string header = "ply\nformat binary_little_endian 1.0\ncomment haar hairstyle, " +
                       std::to_string(strands.num_strands()) + " strands\n";
  if (point_cloud)
    header += "comment point cloud, strand-major, root first, " + std::to_string(uniform) + " points per strand\n";
  header += "element vertex " + std::to_string(num_vertices) + "\nproperty float x\nproperty float y\nproperty float z\n";
  if (!point_cloud)
    header += "element edge " + std::to_string(num_edges) + "\nproperty int vertex1\nproperty int vertex2\n";
  header += "end_header\n";

  write_file_atomic(path, [&](std::ostream& out) {
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    out.write(reinterpret_cast<const char*>(strands.raw_points().data()),
              static_cast<std::streamsize>(strands.raw_points().size() * sizeof(float)));
    if (point_cloud) return;
    std::vector<std::int32_t> pairs;
    for (std::size_t s = 0; s < strands.num_strands(); ++s) {
      const auto first = static_cast<std::int32_t>(strands.strand_begin(s));
      const auto n = static_cast<std::int32_t>(strands.strand_size(s));
      pairs.clear();
      for (std::int32_t k = 0; k + 1 < n; ++k) {
        pairs.push_back(first + k);
        pairs.push_back(first + k + 1);
      }
      out.write(reinterpret_cast<const char*>(pairs.data()), static_cast<std::streamsize>(pairs.size() * sizeof(std::int32_t)));
    }
  });
}

}  // namespace haar::io
