// Hair file formats (haar/io): round trips, layouts written by other tools, error reporting, atomic
// writes, and corrupted files that must fail with IoError and nothing else.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <typeinfo>
#include <unistd.h>
#include <vector>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/geometry/strands.h"
#include "haar/io/hair_io.h"

namespace fs = std::filesystem;
using haar::IoError;
using haar::Strands;

namespace {

// A fresh directory per test case, removed afterwards.
struct TempDir {
  fs::path dir;
  explicit TempDir(const std::string& name)
      : dir(fs::temp_directory_path() / ("haar_test_io_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  fs::path operator/(const std::string& file) const { return dir / file; }
  std::size_t num_files() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
  }
};

template <class T>
void append(std::string& b, T v) {
  b.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
void append_all(std::string& b, std::initializer_list<T> values) {
  for (T v : values) append(b, v);
}

template <class T>
void append_be(std::string& b, T v) {
  char tmp[sizeof v];
  std::memcpy(tmp, &v, sizeof v);
  std::reverse(tmp, tmp + sizeof v);
  b.append(tmp, sizeof v);
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Ragged strands with coordinates over many magnitudes and signs, so text formats must print them well.
Strands ragged_strands() {
  auto rng = haar::make_rng(7, "test/io/ragged");
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  const float scales[] = {1.f, 1e-3f, 9.75f, 3.7e-30f, 0.25f};  // readers refuse |x| > 10 m
  Strands s;
  std::size_t which = 0;
  for (std::size_t n : {2u, 5u, 100u, 17u, 3u}) {
    std::vector<float> xyz(3 * n);
    for (float& v : xyz) v = u(rng) * scales[which++ % 5];
    s.add_strand(xyz.data(), n);
  }
  return s;
}

Strands uniform_strands(std::size_t count, std::size_t points) {
  auto rng = haar::make_rng(11, "test/io/uniform");
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  std::vector<float> xyz(3 * count * points);
  for (float& v : xyz) v = u(rng);
  return Strands::from_uniform(std::move(xyz), points);
}

void require_identical(const Strands& a, const Strands& b) {
  REQUIRE(a.offsets() == b.offsets());
  REQUIRE(a.raw_points() == b.raw_points());
}

void require_close(const Strands& a, const Strands& b) {
  REQUIRE(a.offsets() == b.offsets());
  const auto& pa = a.raw_points();
  const auto& pb = b.raw_points();
  std::size_t off = 0;
  for (std::size_t i = 0; i < pa.size(); ++i)
    if (std::abs(pa[i] - pb[i]) > 1e-6f * std::max(1e-30f, std::abs(pa[i]))) ++off;
  REQUIRE(off == 0);
}

std::string read_error(const fs::path& p, const haar::ReadOptions& opt = {}) {
  try {
    haar::read_hair(p, nullptr, opt);
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("binary formats round-trip ragged strands exactly", "[io]") {
  TempDir tmp("roundtrip_binary");
  const Strands s = ragged_strands();
  for (const char* name : {"h.data", "h.hair", "h.bin", "h.ply"}) {
    INFO(name);
    haar::write_hair(tmp / name, s);
    haar::ReadReport report;
    require_identical(haar::read_hair(tmp / name, &report), s);
    CHECK(report.dropped_empty == 0);
    CHECK(report.unused_vertices == 0);
  }
  // Extensions are matched case-insensitively.
  haar::write_hair(tmp / "UPPER.DATA", s);
  require_identical(haar::read_hair(tmp / "UPPER.DATA"), s);
}

TEST_CASE("empty hairstyles round-trip", "[io]") {
  TempDir tmp("roundtrip_empty");
  for (const char* name : {"e.data", "e.hair", "e.bin", "e.ply", "e.obj"}) {
    INFO(name);
    haar::write_hair(tmp / name, Strands());
    CHECK(haar::read_hair(tmp / name).empty());
  }
}

TEST_CASE("PLY point-cloud layout round-trips and needs equal-length strands", "[io]") {
  TempDir tmp("ply_cloud");
  haar::WriteOptions opt;
  opt.ply_point_cloud = true;
  const Strands s = uniform_strands(4, 100);
  haar::write_hair(tmp / "pc.ply", s, opt);
  CHECK_FALSE(contains(read_bytes(tmp / "pc.ply"), "element edge"));
  require_identical(haar::read_hair(tmp / "pc.ply"), s);

  const Strands short_strands = uniform_strands(3, 8);
  haar::write_hair(tmp / "pc8.ply", short_strands, opt);
  haar::ReadOptions ro;
  ro.ply_points_per_strand = 8;
  require_identical(haar::read_hair(tmp / "pc8.ply", nullptr, ro), short_strands);

  CHECK_THROWS_AS(haar::write_hair(tmp / "ragged.ply", ragged_strands(), opt), IoError);
  CHECK_FALSE(fs::exists(tmp / "ragged.ply"));
}

TEST_CASE("text formats round-trip to float precision", "[io]") {
  TempDir tmp("roundtrip_text");
  const Strands s = ragged_strands();
  haar::write_hair(tmp / "h.obj", s);
  haar::ReadReport report;
  require_close(haar::read_hair(tmp / "h.obj", &report), s);
  CHECK(report.unused_vertices == 0);

  haar::WriteOptions seg;
  seg.obj_segments = true;
  haar::write_hair(tmp / "seg.obj", s, seg);
  const std::string text = read_bytes(tmp / "seg.obj");
  std::size_t l_lines = 0, l_with_two = 0;
  for (std::size_t pos = text.find("\nl "); pos != std::string::npos; pos = text.find("\nl ", pos + 1)) {
    ++l_lines;
    const std::string line = text.substr(pos + 1, text.find('\n', pos + 1) - pos - 1);
    l_with_two += std::count(line.begin(), line.end(), ' ') == 2;
  }
  CHECK(l_lines == s.num_points() - s.num_strands());
  CHECK(l_with_two == l_lines);
  require_close(haar::read_hair(tmp / "seg.obj"), s);
}

TEST_CASE("USC .data drops 1-point strands and reports them", "[io]") {
  TempDir tmp("usc_drop");
  std::string b;
  append<std::int32_t>(b, 4);
  const float p3[] = {0, 0, 0, 1, 2, 3, 4, 5, 6};
  append<std::int32_t>(b, 1);
  b.append(reinterpret_cast<const char*>(p3), 12);
  append<std::int32_t>(b, 3);
  b.append(reinterpret_cast<const char*>(p3), 36);
  append<std::int32_t>(b, 1);
  b.append(reinterpret_cast<const char*>(p3 + 3), 12);
  append<std::int32_t>(b, 2);
  b.append(reinterpret_cast<const char*>(p3 + 3), 24);
  write_bytes(tmp / "usc.data", b);

  haar::ReadReport report;
  const Strands s = haar::read_hair(tmp / "usc.data", &report);
  CHECK(report.dropped_empty == 2);
  REQUIRE(s.num_strands() == 2);
  CHECK(s.strand_size(0) == 3);
  CHECK(s.strand_size(1) == 2);
  CHECK(s.strand(1)(1, 2) == 6.f);
}

TEST_CASE("USC .data errors name the file and the problem", "[io]") {
  TempDir tmp("usc_errors");
  std::string b;
  append<std::int32_t>(b, 10000);
  append<std::int32_t>(b, 2);
  append_all<float>(b, {0, 0, 0, 1, 1, 1});
  write_bytes(tmp / "hair.data", b);
  std::string err = read_error(tmp / "hair.data");
  CHECK(contains(err, "hair.data: "));
  CHECK(contains(err, "10000 strands"));

  std::string one;
  append<std::int32_t>(one, 1);
  append<std::int32_t>(one, 3);
  append<float>(one, 0.f);
  write_bytes(tmp / "trunc.data", one);
  err = read_error(tmp / "trunc.data");
  CHECK(contains(err, "trunc.data: truncated"));

  std::string zero;
  append<std::int32_t>(zero, 1);
  append<std::int32_t>(zero, 0);
  write_bytes(tmp / "zero.data", zero);
  CHECK(contains(read_error(tmp / "zero.data"), "invalid point count 0"));

  std::string nan = b.substr(0, 4 + 4 + 24);
  nan.replace(0, 4, std::string("\x01\0\0\0", 4));
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nan[8 + 16], &q, 4);
  write_bytes(tmp / "nan.data", nan);
  CHECK(contains(read_error(tmp / "nan.data"), "NaN"));

  CHECK(contains(read_error(tmp / "missing.data"), "does not exist"));
  std::string extra = b.substr(0, 32) + "xyz";
  extra.replace(0, 4, std::string("\x01\0\0\0", 4));
  write_bytes(tmp / "extra.data", extra);
  CHECK(contains(read_error(tmp / "extra.data"), "unexpected bytes"));
}

TEST_CASE("cyHair reads default segments, skips per-point arrays, checks counts", "[io]") {
  TempDir tmp("cyhair");
  auto header = [](std::uint32_t hairs, std::uint32_t points, std::uint32_t arrays, std::uint32_t dseg) {
    std::string h = "HAIR";
    append_all<std::uint32_t>(h, {hairs, points, arrays, dseg});
    append_all<float>(h, {1, 0, 1, 1, 1});
    h.resize(128, '\0');
    return h;
  };
  // No segments array: 2 strands of default 3 segments, followed by thickness and colour arrays.
  std::string b = header(2, 8, 2 | 4 | 16, 3);
  for (int i = 0; i < 24; ++i) append<float>(b, 0.25f * static_cast<float>(i));
  for (int i = 0; i < 8; ++i) append<float>(b, 0.5f);
  for (int i = 0; i < 24; ++i) append<float>(b, 0.9f);
  write_bytes(tmp / "def.hair", b);
  Strands s = haar::read_hair(tmp / "def.hair");
  REQUIRE(s.num_strands() == 2);
  CHECK(s.uniform_size() == 4);
  CHECK(s.strand(1)(3, 2) == 5.75f);

  // Segments array with a 0-segment (1-point) strand, which is dropped.
  std::string g = header(3, 6, 1 | 2, 0);
  append_all<std::uint16_t>(g, {2, 0, 1});
  for (int i = 0; i < 18; ++i) append<float>(g, 0.25f * static_cast<float>(i));
  write_bytes(tmp / "seg.hair", g);
  haar::ReadReport report;
  s = haar::read_hair(tmp / "seg.hair", &report);
  CHECK(report.dropped_empty == 1);
  REQUIRE(s.num_strands() == 2);
  CHECK(s.strand_size(1) == 2);
  CHECK(s.strand(1)(0, 0) == 3.f);

  std::string bad = header(3, 7, 1 | 2, 0);
  append_all<std::uint16_t>(bad, {2, 0, 1});
  for (int i = 0; i < 21; ++i) append<float>(bad, 0.f);
  write_bytes(tmp / "bad.hair", bad);
  CHECK(contains(read_error(tmp / "bad.hair"), "add up to 6 points but the header says 7"));

  write_bytes(tmp / "nopoints.hair", header(0, 0, 1, 0));
  CHECK(contains(read_error(tmp / "nopoints.hair"), "no points array"));
  write_bytes(tmp / "magic.hair", "HAIX" + header(0, 0, 2, 0).substr(4));
  CHECK(contains(read_error(tmp / "magic.hair"), "signature"));
}

TEST_CASE("PLY point cloud as trimesh writes it (xyz + RGBA)", "[io]") {
  TempDir tmp("ply_trimesh");
  const Strands s = uniform_strands(3, 100);
  std::string b =
      "ply\nformat binary_little_endian 1.0\ncomment https://github.com/mikedh/trimesh\nelement vertex 300\n"
      "property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nproperty uchar alpha\nend_header\n";
  for (std::size_t v = 0; v < 300; ++v) {
    for (int c = 0; c < 3; ++c) append<float>(b, s.raw_points()[3 * v + c]);
    b += std::string("\x10\x80\xff\xff", 4);
  }
  write_bytes(tmp / "pc.ply", b);
  require_identical(haar::read_hair(tmp / "pc.ply"), s);

  haar::ReadOptions opt;
  opt.ply_points_per_strand = 50;
  CHECK(haar::read_hair(tmp / "pc.ply", nullptr, opt).num_strands() == 6);
  opt.ply_points_per_strand = 7;
  CHECK(contains(read_error(tmp / "pc.ply", opt), "not a whole number of 7-point strands"));
}

TEST_CASE("ascii PLY with edges, faces and extra properties", "[io]") {
  TempDir tmp("ply_ascii");
  const std::string text =
      "ply\r\nformat ascii 1.0\r\ncomment hand written\r\nelement vertex 6\r\nproperty float x\r\nproperty float y\r\n"
      "property double z\r\nproperty uchar red\r\nelement face 1\r\nproperty list uchar int vertex_indices\r\n"
      "element edge 3\r\nproperty int vertex1\r\nproperty uint vertex2\r\nend_header\r\n"
      "0 0 0 1\r\n1.5 0 -2e-3 1\r\n2 +0 0.25 1\n3 3 3 0\n4 4 4.125 0\n9 9 9 0\n"
      "3 0 1 2\n"
      "0 1\n1 2\n3 4\n";
  write_bytes(tmp / "a.ply", text);
  haar::ReadReport report;
  const Strands s = haar::read_hair(tmp / "a.ply", &report);
  REQUIRE(s.num_strands() == 2);
  CHECK(s.strand_size(0) == 3);
  CHECK(s.strand(0)(1, 0) == 1.5f);
  CHECK(s.strand(0)(1, 2) == static_cast<float>(-2e-3));
  CHECK(s.strand(1)(1, 2) == 4.125f);
  CHECK(report.unused_vertices == 1);

  const std::string cloud =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
      "0 0 0\n0 0 1\n1 0 0\n1 0 1\n";
  write_bytes(tmp / "c.ply", cloud);
  haar::ReadOptions opt;
  opt.ply_points_per_strand = 2;
  CHECK(haar::read_hair(tmp / "c.ply", nullptr, opt).num_strands() == 2);

  std::string nan = cloud;
  nan.replace(nan.rfind("1 0 1"), 5, "1 nan 1");
  write_bytes(tmp / "bad.ply", nan);
  CHECK(contains(read_error(tmp / "bad.ply", opt), "NaN"));
  std::string oob = text;
  oob.replace(oob.rfind("3 4"), 3, "3 6");
  write_bytes(tmp / "oob.ply", oob);
  CHECK(contains(read_error(tmp / "oob.ply"), "refers to vertex 6"));
}

TEST_CASE("big-endian binary PLY with double coordinates and a face list", "[io]") {
  TempDir tmp("ply_be");
  std::string b =
      "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
      "element face 2\nproperty list uchar int vertex_indices\nelement edge 2\nproperty ushort vertex1\n"
      "property ushort vertex2\nend_header\n";
  for (int v = 0; v < 4; ++v)
    for (int c = 0; c < 3; ++c) append_be<double>(b, v * 1.0 + c * 0.1);
  append_be<std::uint8_t>(b, 3);  // face 0: triangle
  for (std::int32_t i : {0, 1, 2}) append_be(b, i);
  append_be<std::uint8_t>(b, 0);  // face 1: empty list
  for (std::uint16_t i : {2, 3, 3, 0}) append_be(b, i);  // edges 2-3, 3-0
  write_bytes(tmp / "be.ply", b);
  haar::ReadReport report;
  const Strands s = haar::read_hair(tmp / "be.ply", &report);
  REQUIRE(s.num_strands() == 1);
  REQUIRE(s.strand_size(0) == 3);
  CHECK(s.strand(0)(0, 0) == 2.f);
  CHECK(s.strand(0)(2, 2) == Approx(0.2f));
  CHECK(report.unused_vertices == 1);
}

TEST_CASE("OBJ polylines from other tools: segments, negative indices, other statements", "[io]") {
  TempDir tmp("obj_read");
  const std::string text =
      "# perm-style\nmtllib hair.mtl\no hair\nv 0 0 0\nv 1 0 0\nv 2 0 0 1.0\nvn 0 0 1\nv 0 1 0\r\nv 0 2 0 # tip\n"
      "l 1 2\nl 2/1 3/1\nl -2 -1\nv 9 9 9\nf 1 2 3\ng rest\nv 5 5 5\nv 6 6 6\nl 7 8 7\n";
  write_bytes(tmp / "p.obj", text);
  haar::ReadReport report;
  const Strands s = haar::read_hair(tmp / "p.obj", &report);
  REQUIRE(s.num_strands() == 3);
  CHECK(s.strand_size(0) == 3);
  CHECK(s.strand(0)(2, 0) == 2.f);
  CHECK(s.strand_size(1) == 2);
  CHECK(s.strand(1)(1, 1) == 2.f);
  CHECK(s.strand_size(2) == 3);
  CHECK(report.unused_vertices == 1);

  write_bytes(tmp / "zero.obj", "v 0 0 0\nv 1 1 1\nl 0 1\n");
  CHECK(contains(read_error(tmp / "zero.obj"), "line 3"));
  write_bytes(tmp / "far.obj", "v 0 0 0\nv 1 1 1\nl 1 5\n");
  CHECK(contains(read_error(tmp / "far.obj"), "vertex index 5"));
  write_bytes(tmp / "neg.obj", "v 0 0 0\nl -1 -2\n");
  CHECK(contains(read_error(tmp / "neg.obj"), "before the first vertex"));
  write_bytes(tmp / "mesh.obj", "v 0 0 0\nv 1 1 1\nv 1 0 1\nf 1 2 3\n");
  CHECK(contains(read_error(tmp / "mesh.obj"), "no 'l' polylines"));
  write_bytes(tmp / "inf.obj", "v 0 inf 0\nv 1 1 1\nl 1 2\n");
  CHECK(contains(read_error(tmp / "inf.obj"), "NaN or Inf"));
}

TEST_CASE("readers refuse coordinates that are not positions in metres, naming the strand and the point", "[io]") {
  // A flipped exponent bit turns a coordinate into 3.4e38; whatever sized its work by the extent then ran out of memory.
  TempDir tmp("geometry");
  Strands s = uniform_strands(3, 4);
  for (const char* name : {"huge.data", "huge.hair", "huge.bin", "huge.ply", "huge.obj"}) {
    INFO(name);
    Strands bad = s;
    bad.raw_points()[3 * (1 * 4 + 2) + 1] = 3.4e38f;  // strand 1, point 2, y
    haar::write_hair(tmp / name, bad);
    const std::string e = read_error(tmp / name);
    CHECK(contains(e, name));
    CHECK(contains(e, "strand 1, point 2: coordinate 3.4e+38 is not a position in metres"));
  }
  Strands cm = s;
  for (float& v : cm.raw_points()) v *= 100.0f;
  cm.raw_points()[0] = 150.0f;
  haar::write_hair(tmp / "cm.data", cm);
  CHECK(contains(read_error(tmp / "cm.data"), "centimetres? divide by 100"));
  Strands mm = s;
  mm.raw_points()[0] = 1700.0f;
  haar::write_hair(tmp / "mm.data", mm);
  CHECK(contains(read_error(tmp / "mm.data"), "millimetres? divide by 1000"));
  write_bytes(tmp / "nan.obj", "v 0 0 0\nv 1 nan 1\nl 1 2\n");
  CHECK_THROWS_AS(haar::read_hair(tmp / "nan.obj"), haar::IoError);
  haar::write_hair(tmp / "ok.data", s);
  CHECK_NOTHROW(haar::read_hair(tmp / "ok.data"));
}

TEST_CASE("USD ascii BasisCurves", "[io]") {
  TempDir tmp("usda");
  const Strands s = ragged_strands();
  haar::WriteOptions opt;
  opt.usda_width = 2e-4f;
  haar::write_hair(tmp / "h.usda", s, opt);
  const std::string text = read_bytes(tmp / "h.usda");
  CHECK(text.rfind("#usda 1.0\n", 0) == 0);
  CHECK(contains(text, "upAxis = \"Y\""));
  CHECK(contains(text, "metersPerUnit = 1\n"));
  CHECK(contains(text, "def BasisCurves \"hair\""));
  CHECK(contains(text, "uniform token type = \"linear\""));
  CHECK(contains(text, "int[] curveVertexCounts = [2, 5, 100, 17, 3]"));
  CHECK(contains(text, "float[] widths = [2e-04] (\n        interpolation = \"constant\""));
  const std::string points_key = "point3f[] points = [";
  const std::size_t begin = text.find(points_key);
  const std::size_t end = text.find(']', begin + points_key.size());
  REQUIRE(begin != std::string::npos);
  CHECK(static_cast<std::size_t>(std::count(text.begin() + static_cast<std::ptrdiff_t>(begin),
                                             text.begin() + static_cast<std::ptrdiff_t>(end), '(')) == s.num_points());
  CHECK_THROWS_AS(haar::read_hair(tmp / "h.usda"), IoError);
  opt.usda_width = -1.f;
  CHECK_THROWS_AS(haar::write_hair(tmp / "neg.usda", s, opt), IoError);
}

TEST_CASE("format_from_path", "[io]") {
  CHECK(haar::format_from_path("a/b.Data") == haar::HairFormat::UscData);
  CHECK(haar::format_from_path("x.HAIR") == haar::HairFormat::CyHair);
  CHECK(haar::format_from_path("x.ply") == haar::HairFormat::Ply);
  CHECK(haar::format_from_path("x.Obj") == haar::HairFormat::Obj);
  CHECK(haar::format_from_path("x.bin") == haar::HairFormat::Ct2HairBin);
  CHECK(haar::format_from_path("x.usda") == haar::HairFormat::Usda);
  try {
    haar::format_from_path("groom.abc");
    FAIL("no exception");
  } catch (const IoError& e) {
    const std::string m = e.what();
    CHECK(contains(m, "groom.abc"));
    CHECK(contains(m, ".abc"));
    for (const char* ext : {".data", ".hair", ".ply", ".obj", ".bin", ".usda"}) CHECK(contains(m, ext));
  }
  CHECK_THROWS_AS(haar::format_from_path("noextension"), IoError);
  CHECK_THROWS_AS(haar::read_hair("nowhere/x.abc"), IoError);
}

TEST_CASE("writers reject bad strands and failed writes leave no file", "[io]") {
  TempDir tmp("write_fail");
  Strands nan = ragged_strands();
  nan.strand(2)(40, 1) = std::numeric_limits<float>::quiet_NaN();
  Strands inf = ragged_strands();
  inf.strand(0)(0, 0) = std::numeric_limits<float>::infinity();
  Strands empty_strand = ragged_strands();
  empty_strand.add_strand(nullptr, 0);
  Strands single = ragged_strands();
  const float p[3] = {1, 2, 3};
  single.add_strand(p, 1);
  for (const char* name : {"w.data", "w.hair", "w.bin", "w.ply", "w.obj", "w.usda"}) {
    INFO(name);
    CHECK_THROWS_AS(haar::write_hair(tmp / name, nan), IoError);
    CHECK_THROWS_AS(haar::write_hair(tmp / name, inf), IoError);
    CHECK_THROWS_AS(haar::write_hair(tmp / name, empty_strand), IoError);
    CHECK_THROWS_AS(haar::write_hair(tmp / name, single), IoError);
  }
  CHECK(tmp.num_files() == 0);

  // A failed write keeps the previous file intact.
  const Strands good = ragged_strands();
  haar::write_hair(tmp / "keep.data", good);
  CHECK_THROWS_AS(haar::write_hair(tmp / "keep.data", nan), IoError);
  require_identical(haar::read_hair(tmp / "keep.data"), good);

  // Unwritable: the parent "directory" is a regular file.
  write_bytes(tmp / "plainfile", "x");
  CHECK_THROWS_AS(haar::write_hair(tmp / "plainfile" / "out.data", good), IoError);
  // The target is a directory: the temporary file is written, the rename fails, and it must be removed.
  fs::create_directories(tmp / "taken.ply");
  CHECK_THROWS_AS(haar::write_hair(tmp / "taken.ply", good), IoError);
  CHECK(tmp.num_files() == 3);  // keep.data, plainfile, taken.ply/
  CHECK(fs::is_empty(tmp / "taken.ply"));
}

namespace {

// Reads `bytes` as file `p`; returns a description when anything other than success or IoError happens.
std::string unexpected_outcome(const fs::path& p, const std::string& bytes, bool* threw_io = nullptr) {
  write_bytes(p, bytes);
  try {
    haar::read_hair(p);
    if (threw_io) *threw_io = false;
    return "";
  } catch (const IoError&) {
    if (threw_io) *threw_io = true;
    return "";
  } catch (const std::exception& e) {
    return std::string(typeid(e).name()) + ": " + e.what();
  } catch (...) {
    return "non-standard exception";
  }
}

struct FuzzCase {
  const char* file;
  std::vector<std::size_t> count_offsets;  // where the file stores 32-bit counts
  bool every_truncation_fails;
};

}  // namespace

TEST_CASE("corrupted files fail with IoError only", "[io]") {
  TempDir tmp("fuzz");
  Strands s = ragged_strands();
  s.add_strand(uniform_strands(1, 4).raw_points().data(), 4);
  // Shorter strands keep the files small, so that every truncation length can be tried.
  const Strands small = haar::resample_arclength(s, 6);
  Strands mixed;
  for (std::size_t i = 0; i < small.num_strands(); ++i) mixed.add_strand(small.strand(i).data(), 2 + i % 5);

  const std::vector<FuzzCase> cases = {
      {"f.data", {0, 4, 4 + 4 + 24}, true},
      {"f.bin", {0, 4, 4 + 4 + 56}, true},
      {"f.hair", {4, 8, 12, 16, 128}, true},
      {"f.ply", {}, true},
      {"f.obj", {}, false},
  };
  auto rng = haar::make_rng(2024, "test/io/fuzz");
  const std::int64_t special[] = {-1, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(),
                                  0, 1, 2, 0x40000000, 0x7FFFFF00, 0xFFFFFFFF, 0x80000001, 65535, 1 << 20};
  std::vector<std::string> problems;
  for (const FuzzCase& fc : cases) {
    const fs::path valid = tmp / (std::string("valid_") + fc.file);
    const fs::path probe = tmp / fc.file;
    haar::write_hair(valid, mixed);
    const std::string good = read_bytes(valid);
    require_identical(haar::read_hair(valid), mixed);

    std::size_t truncations_read = 0;
    for (std::size_t len = 0; len < good.size(); ++len) {
      bool threw = false;
      const std::string what = unexpected_outcome(probe, good.substr(0, len), &threw);
      if (!what.empty()) problems.push_back(std::string(fc.file) + " truncated to " + std::to_string(len) + ": " + what);
      truncations_read += !threw;
    }
    if (fc.every_truncation_fails) CHECK(truncations_read == 0);

    const std::size_t header_end = good.find("end_header\n");
    std::uniform_int_distribution<std::size_t> any_byte(0, good.size() - 1);
    std::uniform_int_distribution<int> byte_value(0, 255), flips(1, 4);
    std::uniform_int_distribution<std::size_t> pick_special(0, std::size(special) - 1);
    for (int variant = 0; variant < 400; ++variant) {
      std::string bad = good;
      const int kind = variant % 4;
      if (kind == 0 || (kind < 3 && fc.count_offsets.empty())) {
        for (int f = flips(rng); f > 0; --f) bad[any_byte(rng)] = static_cast<char>(byte_value(rng));
      } else if (kind < 3) {
        const std::size_t at = fc.count_offsets[variant % fc.count_offsets.size()];
        const std::int64_t v = kind == 1 ? special[pick_special(rng)] : static_cast<std::int64_t>(rng() & 0xFFFFFFFFu);
        const auto v32 = static_cast<std::uint32_t>(v);
        std::memcpy(&bad[at], &v32, 4);
      } else {
        // Overwrite an aligned 4-byte word of the body with a huge or negative value (an index or a count).
        const std::size_t at = std::min(any_byte(rng) & ~std::size_t{3}, good.size() - 4);
        const auto v32 = static_cast<std::uint32_t>(special[pick_special(rng)]);
        std::memcpy(&bad[at], &v32, 4);
      }
      if (header_end != std::string::npos && variant % 8 == 7) {
        // PLY header counts: replace the vertex or edge count with a huge, negative or wrong number.
        const char* counts[] = {"99999999999999", "18446744073709551615", "-5", "0", "1", "3000000000", "x"};
        const std::string key = variant % 16 == 7 ? "element vertex " : "element edge ";
        const std::size_t at = bad.find(key);
        if (at != std::string::npos) {
          const std::size_t num = at + key.size();
          bad.replace(num, bad.find('\n', num) - num, counts[variant % std::size(counts)]);
        }
      }
      const std::string what = unexpected_outcome(probe, bad);
      if (!what.empty()) problems.push_back(std::string(fc.file) + " variant " + std::to_string(variant) + ": " + what);
    }
  }
  INFO((problems.empty() ? std::string() : problems.front()));
  CHECK(problems.empty());
}
