#pragma once
// Reading and writing hairstyles in the strand file formats of other tools. The format follows from the
// file extension (case-insensitive). Readers load the whole file and check every count against its size
// before allocating, so a corrupt or hostile file gives an IoError naming the file, never a crash or a huge
// allocation. Writers go through a temporary file, so a failed write leaves no partial file behind.
#include <cstddef>
#include <filesystem>

#include "haar/geometry/strands.h"

namespace haar {

enum class HairFormat {
  UscData,     // .data  USC-HairSalon
  CyHair,      // .hair  Cem Yuksel
  Ply,         // .ply   point cloud of N x points_per_strand vertices, or vertices + edges
  Obj,         // .obj   `v` + `l` polylines
  Ct2HairBin,  // .bin   CT2Hair
  Usda,        // .usda  USD BasisCurves, write only
};

// Throws IoError, listing the supported extensions, when the extension is none of them.
HairFormat format_from_path(const std::filesystem::path& path);

struct ReadReport {
  std::size_t dropped_empty = 0;    // strands of fewer than 2 points dropped (USC marks empty roots with 1 point)
  std::size_t unused_vertices = 0;  // PLY (with edges) and OBJ vertices that lie on no polyline
};

struct ReadOptions {
  std::size_t ply_points_per_strand = 100;  // splits an edge-less PLY point cloud into strands
};

struct WriteOptions {
  // OBJ: one 2-point `l` per segment instead of one `l` per strand, for Blender 3.4's OBJ importer, which
  // keeps only the first segment of a longer `l`.
  bool obj_segments = false;
  // PLY: vertices only, strand-major (the HAAR / NeuralHaircut layout); needs equal-length strands.
  bool ply_point_cloud = false;
  float usda_width = 1e-4f;  // USD: constant curve width in scene units
};

Strands read_hair(const std::filesystem::path& path, ReadReport* report = nullptr, const ReadOptions& options = {});

// Every strand needs at least 2 points (readers drop shorter ones) and finite coordinates.
void write_hair(const std::filesystem::path& path, const Strands& strands, const WriteOptions& options = {});

}  // namespace haar
