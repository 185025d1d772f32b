#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>
#include <unistd.h>

#include "haar/core/error.h"
#include "haar/geometry/strands.h"
#include "haar/render/camera.h"
#include "haar/render/contact_sheet.h"
#include "haar/render/font.h"
#include "haar/render/image.h"
#include "haar/render/strand_renderer.h"
#include "haar/render/uv_sphere.h"

namespace fs = std::filesystem;

namespace {

const Eigen::Vector3f kCentre(0.f, 1.72f, 0.f);

const haar::TriMesh& head() {
  static const haar::TriMesh mesh = haar::uv_sphere(kCentre, 0.1f, 16, 32);
  return mesh;
}

// A straight strand from a to b in n points.
haar::Strands line_strand(const Eigen::Vector3f& a, const Eigen::Vector3f& b, int n = 8) {
  haar::RowMatrix3f pts(n, 3);
  for (int k = 0; k < n; ++k) pts.row(k) = (a + (b - a) * (static_cast<float>(k) / (n - 1))).transpose();
  haar::Strands s;
  s.add_strand(pts);
  return s;
}

// A few hundred strands hanging from the upper head, leaning to +x so that every view differs.
haar::Strands small_hairstyle() {
  haar::Strands hair;
  for (int i = 0; i < 300; ++i) {
    const float phi = 2.399963f * i, y = 1.f - 0.9f * (i + 0.5f) / 300.f, r = std::sqrt(1.f - y * y);
    const Eigen::Vector3f d(r * std::cos(phi), y, r * std::sin(phi));
    haar::RowMatrix3f pts(16, 3);
    for (int k = 0; k < 16; ++k) {
      const float t = k / 15.f;
      pts.row(k) = (kCentre + (0.102f + 0.01f * t) * d + Eigen::Vector3f(0.03f * t, -0.2f * t * t, 0.f)).transpose();
    }
    hair.add_strand(pts);
  }
  return hair;
}

haar::RenderOptions small_options(haar::View view = haar::View::Front) {
  haar::RenderOptions o;
  o.view = view;
  o.width = o.height = 128;
  o.frame_box = Eigen::AlignedBox3f(kCentre - Eigen::Vector3f::Constant(0.3f), kCentre + Eigen::Vector3f::Constant(0.3f));
  return o;
}

int pixel_difference(const haar::Image& a, const haar::Image& b, int x, int y) {
  int d = 0;
  for (int c = 0; c < 3; ++c) d += std::abs(a.at(x, y)[c] - b.at(x, y)[c]);
  return d;
}

fs::path temp_dir() {
  const fs::path dir = fs::temp_directory_path() / ("haar_test_render_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

}  // namespace

TEST_CASE("render output has the requested size and RGB channels", "[render]") {
  haar::RenderOptions o = small_options();
  o.width = 96;
  o.height = 64;
  const haar::Image img = haar::render_hair(small_hairstyle(), &head(), o);
  CHECK(img.width == 96);
  CHECK(img.height == 64);
  CHECK(img.channels == 3);
  CHECK(img.pixels.size() == 96u * 64u * 3u);
}

TEST_CASE("invalid render options are rejected", "[render]") {
  haar::RenderOptions o = small_options();
  o.width = 0;
  CHECK_THROWS_AS(haar::render_hair(haar::Strands{}, nullptr, o), haar::ConfigError);
  o = small_options();
  o.line_width = -1.f;
  CHECK_THROWS_AS(haar::render_hair(haar::Strands{}, nullptr, o), haar::ConfigError);
}

TEST_CASE("an empty hairstyle renders only background and head", "[render]") {
  const haar::RenderOptions o = small_options();
  const haar::Image bg = haar::render_hair(haar::Strands{}, nullptr, o);
  // A vertical gradient: rows are uniform and the top is lighter than the bottom.
  for (int x = 0; x < bg.width; ++x) CHECK(bg.at(x, 10)[0] == bg.at(0, 10)[0]);
  CHECK(bg.at(0, 0)[0] > bg.at(0, bg.height - 1)[0]);

  const haar::Image with_head = haar::render_hair(haar::Strands{}, &head(), o);
  const Eigen::Vector3f c = haar::frame_camera(o.view, *o.frame_box, o.width, o.height, o.margin).project(kCentre);
  CHECK(pixel_difference(with_head, bg, static_cast<int>(c.x()), static_cast<int>(c.y())) > 30);
  CHECK(pixel_difference(with_head, bg, 2, 2) == 0);
  CHECK(pixel_difference(with_head, bg, o.width - 3, o.height - 3) == 0);

  haar::RenderOptions no_head = o;
  no_head.draw_head = false;
  CHECK(haar::render_hair(haar::Strands{}, &head(), no_head).pixels == bg.pixels);
}

TEST_CASE("a strand lands where the camera projects it", "[render]") {
  const haar::RenderOptions o = small_options();
  const Eigen::Vector3f a(-0.1f, 1.80f, 0.2f), b(0.1f, 1.80f, 0.2f);
  const haar::Image bg = haar::render_hair(haar::Strands{}, nullptr, o);
  const haar::Image img = haar::render_hair(line_strand(a, b), nullptr, o);
  const haar::Camera cam = haar::frame_camera(o.view, *o.frame_box, o.width, o.height, o.margin);
  const Eigen::Vector3f mid = cam.project(0.5f * (a + b));
  const int x = static_cast<int>(mid.x()), y = static_cast<int>(mid.y());
  CHECK(pixel_difference(img, bg, x, y) > 60);
  // Nothing away from the line: 10 px above and below, and beyond its ends.
  CHECK(pixel_difference(img, bg, x, y - 10) == 0);
  CHECK(pixel_difference(img, bg, x, y + 10) == 0);
  CHECK(pixel_difference(img, bg, static_cast<int>(cam.project(b).x()) + 6, y) == 0);
  CHECK(pixel_difference(img, bg, static_cast<int>(cam.project(a).x()) - 6, y) == 0);
}

TEST_CASE("the head hides a strand behind it in front view but not in back view", "[render]") {
  const haar::Strands behind = line_strand({-0.03f, 1.72f, -0.15f}, {0.03f, 1.72f, -0.15f});
  for (haar::View view : {haar::View::Front, haar::View::Back}) {
    const haar::RenderOptions o = small_options(view);
    const haar::Image head_only = haar::render_hair(haar::Strands{}, &head(), o);
    const haar::Image img = haar::render_hair(behind, &head(), o);
    if (view == haar::View::Front) {
      CHECK(img.pixels == head_only.pixels);
    } else {
      const Eigen::Vector3f p =
          haar::frame_camera(view, *o.frame_box, o.width, o.height, o.margin).project({0.f, 1.72f, -0.15f});
      CHECK(pixel_difference(img, head_only, static_cast<int>(p.x()), static_cast<int>(p.y())) > 30);
    }
  }
}

TEST_CASE("views give different images and parse by name", "[render]") {
  const haar::Strands hair = small_hairstyle();
  std::set<std::vector<std::uint8_t>> seen;
  for (haar::View v : haar::all_views()) {
    seen.insert(haar::render_hair(hair, &head(), small_options(v)).pixels);
    CHECK(haar::view_from_string(haar::view_name(v)) == v);
  }
  CHECK(seen.size() == haar::all_views().size());
  CHECK(haar::view_from_string("Three-Quarter") == haar::View::ThreeQuarter);
  try {
    haar::view_from_string("sideways");
    FAIL("no exception");
  } catch (const haar::ConfigError& e) {
    CHECK(std::string(e.what()).find("three_quarter") != std::string::npos);
  }
}

TEST_CASE("automatic framing fits the scene inside the image", "[render]") {
  const haar::Strands hair = small_hairstyle();
  const Eigen::AlignedBox3f box = haar::scene_bounds(hair, &head());
  for (haar::View v : haar::all_views()) {
    const haar::Camera cam = haar::frame_camera(v, box, 200, 100, 0.05f);
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3f p = cam.project(box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(i)));
      CHECK(p.x() >= 4.99f);
      CHECK(p.x() <= 195.01f);
      CHECK(p.y() >= 4.99f);
      CHECK(p.y() <= 95.01f);
    }
  }
}

TEST_CASE("rendering is deterministic and the seed varies strands", "[render]") {
  const haar::Strands hair = small_hairstyle();
  haar::RenderOptions o = small_options(haar::View::ThreeQuarter);
  const haar::Image a = haar::render_hair(hair, &head(), o);
  const haar::Image b = haar::render_hair(hair, &head(), o);
  CHECK(a.pixels == b.pixels);
  o.seed = 1;
  CHECK(haar::render_hair(hair, &head(), o).pixels != a.pixels);
}

TEST_CASE("max_strands draws the evenly spaced subset, and nothing changes below the limit", "[render]") {
  const haar::Strands hair = small_hairstyle();
  haar::RenderOptions o = small_options(haar::View::ThreeQuarter);
  const haar::Image all = haar::render_hair(hair, &head(), o);
  o.max_strands = hair.num_strands();
  CHECK(haar::render_hair(hair, &head(), o).pixels == all.pixels);
  o.max_strands = 100;
  const haar::Image thinned = haar::render_hair(hair, &head(), o);
  CHECK(thinned.pixels != all.pixels);
  o.max_strands = 0;
  CHECK(thinned.pixels == haar::render_hair(haar::evenly_spaced_subset(hair, 100), &head(), o).pixels);
  const haar::RenderOptions p = haar::preview_render_options(512);
  CHECK(p.width == 512);
  CHECK(p.height == 512);
  CHECK(p.max_strands == 26214u);  // 512² / 10: the density of 100k strands at 1024²
}

TEST_CASE("PNG files round-trip exactly", "[render]") {
  const fs::path dir = temp_dir();
  for (int channels : {3, 4}) {
    haar::Image img;
    img.width = 37;
    img.height = 21;
    img.channels = channels;
    img.pixels.resize(37u * 21u * channels);
    for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>((i * 7919u) >> 3);
    const fs::path path = dir / ("round_trip_" + std::to_string(channels) + ".png");
    haar::write_png(path, img);
    const haar::Image back = haar::read_png(path);
    CHECK(back.width == img.width);
    CHECK(back.height == img.height);
    CHECK(back.channels == channels);
    CHECK(back.pixels == img.pixels);
  }
  fs::remove_all(dir);
}

TEST_CASE("PNG errors name the file", "[render]") {
  const fs::path dir = temp_dir();
  const fs::path not_png = dir / "not_a.png";
  std::ofstream(not_png) << "plain text";
  try {
    haar::read_png(not_png);
    FAIL("no exception");
  } catch (const haar::IoError& e) {
    CHECK(std::string(e.what()).find("not_a.png") != std::string::npos);
  }
  const std::uint8_t grey[3] = {128, 128, 128};
  const fs::path blocked = not_png / "out.png";  // parent is a regular file
  CHECK_THROWS_AS(haar::write_png(blocked, haar::Image(4, 4, 3, grey)), haar::IoError);
  haar::Image broken(4, 4, 3, grey);
  broken.pixels.pop_back();
  CHECK_THROWS_AS(haar::write_png(dir / "broken.png", broken), haar::ShapeError);
  fs::remove_all(dir);
}

TEST_CASE("area resize keeps flat colour and sizes", "[render]") {
  const std::uint8_t c[4] = {10, 200, 30, 255};
  const haar::Image small = haar::resize_area(haar::Image(30, 20, 4, c), 7, 5);
  CHECK(small.width == 7);
  CHECK(small.height == 5);
  for (std::size_t i = 0; i < small.pixels.size(); ++i) CHECK(small.pixels[i] == c[i % 4]);
}

TEST_CASE("captions wrap to the cell and truncate", "[render]") {
  CHECK(haar::wrap_text("short", 10, 2) == std::vector<std::string>{"short"});
  CHECK(haar::wrap_text("one two three", 7, 3) == std::vector<std::string>{"one two", "three"});
  CHECK(haar::wrap_text("abcdefghij", 4, 3) == std::vector<std::string>{"abcd", "efgh", "ij"});
  CHECK(haar::wrap_text("one two three four", 7, 1) == std::vector<std::string>{"one ..."});
  CHECK(haar::text_width("ab", 2) == (2 * haar::kGlyphAdvance - 1) * 2);
}

TEST_CASE("contact sheet lays out cells with captions", "[render]") {
  const std::uint8_t red[3] = {200, 30, 30};
  const std::vector<haar::Image> cells(3, haar::Image(40, 30, 3, red));
  haar::SheetOptions o;
  o.columns = 2;
  o.padding = 4;
  o.caption_scale = 1;
  o.caption_lines = 2;
  const haar::Image sheet = haar::contact_sheet(cells, {"front", "", "a longer caption here"}, o);
  const int block_h = 30 + 2 + 2 * haar::kLineHeight;
  CHECK(sheet.width == 2 * 40 + 3 * 4);
  CHECK(sheet.height == 2 * block_h + 3 * 4);
  CHECK(sheet.channels == 3);
  // Count caption-coloured (dark) pixels in each cell's caption strip.
  const auto dark_in_caption = [&](int cell) {
    const int x0 = 4 + (cell % 2) * 44, y0 = 4 + (cell / 2) * (block_h + 4) + 30;
    int n = 0;
    for (int y = y0; y < y0 + block_h - 30; ++y)
      for (int x = x0; x < x0 + 40; ++x) n += sheet.at(x, y)[0] < 100;
    return n;
  };
  CHECK(dark_in_caption(0) > 10);
  CHECK(dark_in_caption(1) == 0);
  CHECK(dark_in_caption(2) > dark_in_caption(0));
  CHECK(sheet.at(4 + 20, 4 + 15)[0] == 200);  // image pixels copied
  CHECK(sheet.at(1, 1)[0] == 255);            // background

  CHECK_THROWS_AS(haar::contact_sheet({}, {}), haar::ShapeError);
  CHECK_THROWS_AS(haar::contact_sheet(cells, {"only one"}), haar::ShapeError);
  o.cell_width = 20;
  o.cell_height = 20;
  const haar::Image shrunk = haar::contact_sheet(cells, {}, o);
  CHECK(shrunk.width == 2 * 20 + 3 * 4);
  CHECK(shrunk.height == 2 * 20 + 3 * 4);
}

TEST_CASE("uv sphere faces wind outwards", "[render]") {
  const haar::TriMesh& m = head();
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3f a = m.V.row(m.F(f, 0)).transpose(), b = m.V.row(m.F(f, 1)).transpose(),
                          c = m.V.row(m.F(f, 2)).transpose();
    REQUIRE((b - a).cross(c - a).dot((a + b + c) / 3.f - kCentre) > 0.f);
  }
}
