#include "haar/geometry/head.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string_view>

#include "haar/core/atomic_file.h"
#include "haar/core/error.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

constexpr float kUvTolerance = 1e-4f;

struct Corner {
  int v = -1;
  int vt = -1;  // -1: no texture coordinate
};

struct ObjTriangle {
  std::array<Corner, 3> c;
  bool scalp;
  int line;
};

class ObjParser {
 public:
  explicit ObjParser(std::string where) : where_(std::move(where)) {}

  void parse(std::string_view text) {
    std::size_t pos = 0;
    while (pos < text.size()) {
      std::size_t end = text.find('\n', pos);
      if (end == std::string_view::npos) end = text.size();
      ++line_;
      parse_line(text.substr(pos, end - pos));
      pos = end + 1;
    }
  }

  [[noreturn]] void fail(int line, const std::string& what) const {
    throw IoError(where_ + ":" + std::to_string(line) + ": " + what);
  }

  std::vector<float> positions;  // 3 per `v`
  std::vector<float> uvs;        // 2 per `vt`
  std::vector<int> uv_lines;     // line of each `vt`, for messages
  std::vector<ObjTriangle> triangles;
  bool saw_scalp_group = false;

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

  static std::vector<std::string_view> split(std::string_view s) {
    std::vector<std::string_view> out;
    std::size_t i = 0;
    while (i < s.size()) {
      while (i < s.size() && is_space(s[i])) ++i;
      std::size_t j = i;
      while (j < s.size() && !is_space(s[j])) ++j;
      if (j > i) out.push_back(s.substr(i, j - i));
      i = j;
    }
    return out;
  }

  float number(std::string_view tok) const {
    if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
    float value = 0.f;
    const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), value);
    if (ec != std::errc() || ptr != tok.data() + tok.size()) fail(line_, "malformed number '" + std::string(tok) + "'");
    if (!std::isfinite(value)) fail(line_, "non-finite number '" + std::string(tok) + "'");
    return value;
  }

  // OBJ indices are 1-based; negative ones count back from the latest definition.
  int index(std::string_view tok, std::size_t defined, const char* kind) const {
    int value = 0;
    const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), value);
    if (ec != std::errc() || ptr != tok.data() + tok.size() || value == 0)
      fail(line_, std::string("malformed ") + kind + " index '" + std::string(tok) + "'");
    const long long resolved = value > 0 ? value - 1LL : static_cast<long long>(defined) + value;
    if (resolved < 0) fail(line_, std::string(kind) + " index " + std::string(tok) + " refers before the first " + kind);
    return static_cast<int>(resolved);
  }

  Corner corner(std::string_view tok) const {
    Corner c;
    const std::size_t s1 = tok.find('/');
    c.v = index(tok.substr(0, s1), positions.size() / 3, "vertex");
    if (s1 != std::string_view::npos) {
      const std::size_t s2 = tok.find('/', s1 + 1);
      const std::string_view t = tok.substr(s1 + 1, s2 == std::string_view::npos ? std::string_view::npos : s2 - s1 - 1);
      if (!t.empty()) c.vt = index(t, uvs.size() / 2, "texture");
    }
    return c;
  }

  void parse_line(std::string_view s) {
    const std::size_t hash = s.find('#');
    if (hash != std::string_view::npos) s = s.substr(0, hash);
    const std::vector<std::string_view> tok = split(s);
    if (tok.empty()) return;
    const std::string_view key = tok[0];
    if (key == "v") {
      if (tok.size() < 4) fail(line_, "'v' needs x y z");
      for (int k = 1; k <= 3; ++k) positions.push_back(number(tok[static_cast<std::size_t>(k)]));
    } else if (key == "vt") {
      if (tok.size() < 3) fail(line_, "'vt' needs u and v");
      uvs.push_back(number(tok[1]));
      uvs.push_back(number(tok[2]));
      uv_lines.push_back(line_);
    } else if (key == "f") {
      if (tok.size() < 4) fail(line_, "a face needs at least 3 vertices");
      std::vector<Corner> poly;
      for (std::size_t k = 1; k < tok.size(); ++k) poly.push_back(corner(tok[k]));
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) triangles.push_back({{poly[0], poly[k], poly[k + 1]}, in_scalp_, line_});
    } else if (key == "g" || key == "o") {
      in_scalp_ = std::find(tok.begin() + 1, tok.end(), std::string_view("scalp")) != tok.end();
      saw_scalp_group = saw_scalp_group || in_scalp_;
    }
  }

  std::string where_;
  int line_ = 0;
  bool in_scalp_ = false;
};

void append_float(std::string& out, float x) {
  if (x == 0.f) x = 0.f;  // print -0 as 0
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), x);
  out.append(buf, res.ptr);
}

void append_int(std::string& out, long long x) {
  char buf[24];
  const auto res = std::to_chars(buf, buf + sizeof(buf), x);
  out.append(buf, res.ptr);
}

// A triangle up to rotation of its corners (orientation kept), for matching scalp faces to head faces.
std::array<int, 3> canonical(int a, int b, int c) {
  if (b < a && b < c) return {b, c, a};
  if (c < a && c < b) return {c, a, b};
  return {a, b, c};
}

class Fnv1a {
 public:
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 1099511628211ULL;
  }
  void count(std::int64_t n) { bytes(&n, sizeof(n)); }
  void floats(const float* p, std::size_t n) {
    count(static_cast<std::int64_t>(n));
    for (std::size_t i = 0; i < n; ++i) {
      const float x = p[i] == 0.f ? 0.f : p[i];  // -0 and +0 are the same geometry
      std::uint32_t bits;
      std::memcpy(&bits, &x, sizeof(bits));
      bytes(&bits, sizeof(bits));
    }
  }
  void ints(const int* p, std::size_t n) {
    count(static_cast<std::int64_t>(n));
    for (std::size_t i = 0; i < n; ++i) {
      const std::int32_t v = p[i];
      bytes(&v, sizeof(v));
    }
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 14695981039346656037ULL;
};

}  // namespace

Head load_head_obj(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open head OBJ");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw IoError(path.string() + ": read error");

  ObjParser obj(path.string());
  obj.parse(text);
  const std::size_t nv = obj.positions.size() / 3, nvt = obj.uvs.size() / 2;
  if (obj.triangles.empty()) throw IoError(path.string() + ": no faces");
  if (!obj.saw_scalp_group)
    throw IoError(path.string() + ": no group named 'scalp' (add 'g scalp' before the scalp faces)");

  Head head;
  head.source = path.string();
  head.mesh.V = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      obj.positions.data(), static_cast<Eigen::Index>(nv), 3);
  head.mesh.F.resize(static_cast<Eigen::Index>(obj.triangles.size()), 3);
  std::vector<std::pair<int, int>> scalp_pairs;  // (vt, v) of every scalp corner
  std::size_t num_scalp = 0;
  for (std::size_t t = 0; t < obj.triangles.size(); ++t) {
    const ObjTriangle& tri = obj.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const Corner& c = tri.c[static_cast<std::size_t>(k)];
      if (static_cast<std::size_t>(c.v) >= nv)
        obj.fail(tri.line, "vertex index " + std::to_string(c.v + 1) + " out of range (" + std::to_string(nv) + " vertices)");
      head.mesh.F(static_cast<Eigen::Index>(t), k) = c.v;
      if (!tri.scalp) continue;
      if (c.vt < 0) obj.fail(tri.line, "scalp face without texture coordinates (use 'f v/vt ...')");
      if (static_cast<std::size_t>(c.vt) >= nvt)
        obj.fail(tri.line, "texture index " + std::to_string(c.vt + 1) + " out of range (" + std::to_string(nvt) + " vt)");
      scalp_pairs.emplace_back(c.vt, c.v);
    }
    if (tri.scalp) ++num_scalp;
  }
  if (num_scalp == 0) throw IoError(path.string() + ": the 'scalp' group has no faces");

  // Scalp vertices are the distinct (vt, v) pairs, ordered by vt so that a file written by
  // save_head_obj (one vt per scalp vertex, in order) loads back in the same order.
  std::vector<std::pair<int, int>> verts = scalp_pairs;
  std::sort(verts.begin(), verts.end());
  verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
  const Eigen::Index ns = static_cast<Eigen::Index>(verts.size());
  head.scalp.V.resize(ns, 3);
  head.scalp.UV.resize(ns, 2);
  head.scalp_to_head.resize(verts.size());
  for (Eigen::Index i = 0; i < ns; ++i) {
    const auto [vt, v] = verts[static_cast<std::size_t>(i)];
    head.scalp_to_head[static_cast<std::size_t>(i)] = v;
    head.scalp.V.row(i) = head.mesh.V.row(v);
    for (int k = 0; k < 2; ++k) {
      const float x = obj.uvs[2 * static_cast<std::size_t>(vt) + static_cast<std::size_t>(k)];
      if (std::abs(x) > 1.f + kUvTolerance)
        obj.fail(obj.uv_lines[static_cast<std::size_t>(vt)], "scalp UV " + std::to_string(x) + " outside [-1, 1]");
      head.scalp.UV(i, k) = std::clamp(x, -1.f, 1.f);
    }
  }
  head.scalp.F.resize(static_cast<Eigen::Index>(num_scalp), 3);
  Eigen::Index f = 0;
  std::size_t corner = 0;
  for (const ObjTriangle& tri : obj.triangles) {
    if (!tri.scalp) continue;
    for (int k = 0; k < 3; ++k, ++corner) {
      const auto it = std::lower_bound(verts.begin(), verts.end(), scalp_pairs[corner]);
      head.scalp.F(f, k) = static_cast<int>(it - verts.begin());
    }
    ++f;
  }
  return head;
}

void save_head_obj(const fs::path& path, const Head& head) {
  const TriMesh& m = head.mesh;
  const TriMesh& s = head.scalp;
  const Eigen::Index nv = m.num_vertices();
  if (s.num_faces() == 0 || !s.has_uv() || head.scalp_to_head.size() != static_cast<std::size_t>(s.num_vertices()))
    throw ShapeError("save_head_obj(" + path.string() + "): the scalp needs faces, one UV per vertex and a scalp_to_head entry per vertex");
  for (int h : head.scalp_to_head)
    if (h < 0 || h >= nv) throw ShapeError("save_head_obj: scalp_to_head entry " + std::to_string(h) + " out of range");

  // Each scalp face must be one of the head's faces; those are then written once, in the scalp group.
  std::vector<std::pair<std::array<int, 3>, int>> head_faces;
  head_faces.reserve(static_cast<std::size_t>(m.num_faces()));
  for (Eigen::Index f = 0; f < m.num_faces(); ++f)
    head_faces.emplace_back(canonical(m.F(f, 0), m.F(f, 1), m.F(f, 2)), static_cast<int>(f));
  std::sort(head_faces.begin(), head_faces.end());
  std::vector<char> is_scalp(static_cast<std::size_t>(m.num_faces()), 0);
  for (Eigen::Index f = 0; f < s.num_faces(); ++f) {
    const auto map = [&](int k) { return head.scalp_to_head[static_cast<std::size_t>(s.F(f, k))]; };
    const std::array<int, 3> key = canonical(map(0), map(1), map(2));
    auto it = std::lower_bound(head_faces.begin(), head_faces.end(), std::make_pair(key, -1));
    while (it != head_faces.end() && it->first == key && is_scalp[static_cast<std::size_t>(it->second)]) ++it;
    if (it == head_faces.end() || it->first != key)
      throw ShapeError("save_head_obj: scalp face " + std::to_string(f) + " is not a face of the head mesh");
    is_scalp[static_cast<std::size_t>(it->second)] = 1;
  }

  std::string out;
  out.reserve(static_cast<std::size_t>(40 * nv + 20 * s.num_vertices() + 30 * m.num_faces()));
  out += "# haar head from " + head.source + ": " + std::to_string(nv) + " vertices, " +
         std::to_string(m.num_faces()) + " faces, " + std::to_string(s.num_faces()) + " in the scalp group\n";
  for (Eigen::Index i = 0; i < nv; ++i) {
    out += 'v';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_float(out, m.V(i, k));
    }
    out += '\n';
  }
  for (Eigen::Index i = 0; i < s.num_vertices(); ++i) {
    out += "vt ";
    append_float(out, s.UV(i, 0));
    out += ' ';
    append_float(out, s.UV(i, 1));
    out += '\n';
  }
  out += "g scalp\n";
  for (Eigen::Index f = 0; f < s.num_faces(); ++f) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_int(out, head.scalp_to_head[static_cast<std::size_t>(s.F(f, k))] + 1LL);
      out += '/';
      append_int(out, s.F(f, k) + 1LL);
    }
    out += '\n';
  }
  out += "g head\n";
  for (Eigen::Index f = 0; f < m.num_faces(); ++f) {
    if (is_scalp[static_cast<std::size_t>(f)]) continue;
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_int(out, m.F(f, k) + 1LL);
    }
    out += '\n';
  }
  write_file_atomic(path, [&](std::ostream& os) { os.write(out.data(), static_cast<std::streamsize>(out.size())); });
}

std::uint64_t head_fingerprint(const Head& head) {
  Fnv1a h;
  for (const TriMesh* m : {&head.mesh, &head.scalp}) {
    h.floats(m->V.data(), static_cast<std::size_t>(m->V.size()));
    h.ints(m->F.data(), static_cast<std::size_t>(m->F.size()));
    h.floats(m->UV.data(), static_cast<std::size_t>(m->UV.size()));
  }
  h.ints(head.scalp_to_head.data(), head.scalp_to_head.size());
  return h.value();
}

}  // namespace haar
