#pragma once
// A head model: the closed body mesh that hair must not enter, and its scalp, the UV-parametrised
// sub-mesh that hair grows from. UV convention (as in HAAR / Neural Haircut): per-vertex UV in [-1,1]²,
// u grows toward the back of the head, v runs across it (v falls as x grows, which makes every UV
// triangle of an outward-oriented scalp counter-clockwise), so a map indexed [row = v, col = u] reads
// like a top-down view of the scalp.
//
// On disk a head is an OBJ file: `v` positions (metres, y up, face toward +z), `vt` UVs, and faces in
// groups; faces in a group named `scalp` (by `g` or `o`) form the scalp and must carry UVs, the others
// only add to the head, which is the union of all faces.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "haar/geometry/mesh.h"

namespace haar {

struct Head {
  TriMesh mesh;                    // whole head including the scalp, counter-clockwise seen from outside
  TriMesh scalp;                   // scalp faces over their own vertices, with UV
  std::vector<int> scalp_to_head;  // scalp vertex -> vertex of `mesh` at the same position
  std::string source;              // where it came from (a path, or the builder), for messages
};

// Reads an OBJ head. Polygons are split into triangle fans; negative (relative) indices are accepted.
// A head vertex that carries different UVs in different scalp faces (a seam) becomes one scalp vertex
// per UV. Throws IoError, naming the file and line, when there is no scalp group, a scalp face lacks
// UVs, a UV lies outside [-1,1] by more than 1e-4 (smaller excursions are clamped), an index is out of
// range, or a number is malformed or not finite.
Head load_head_obj(const std::filesystem::path& path);

// Writes `head` atomically in the format above; positions and UVs are printed exactly (shortest
// round-trip form), so loading the file gives back the same head and the same fingerprint. Throws
// ShapeError when the scalp is inconsistent with the head (a scalp face that is not a head face).
void save_head_obj(const std::filesystem::path& path, const Head& head);

// 64-bit hash of the geometry, topology and UVs (not `source`), for keying caches derived from a head.
std::uint64_t head_fingerprint(const Head& head);

}  // namespace haar
