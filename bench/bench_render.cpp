// Times the preview renderer on a dense synthetic hairstyle: 100k strands x 100 points at 1024x1024,
// over a stand-in head. `bench_render --help` for options.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "haar/core/app.h"
#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/geometry/strands.h"
#include "haar/render/image.h"
#include "haar/render/strand_renderer.h"
#include "haar/render/uv_sphere.h"

namespace {

const Eigen::Vector3f kHeadCentre(0.f, 1.72f, 0.f);
constexpr float kHeadRadius = 0.1f;

// Uniform floats in [0, 1) from a counter hash: cheap enough for ten million draws.
struct Hash01 {
  std::uint64_t state;
  float operator()() {
    state = haar::mix64(state);
    return static_cast<float>(state >> 40) * (1.f / 16777216.f);
  }
};

// Long hair combed back from the hairline and lying on layered shells over the upper head, then falling
// under gravity,
// with a per-strand wave, so the render has layers, crossings and curvature like a real hairstyle.
haar::Strands synthetic_hair(std::size_t count, std::size_t points, std::uint64_t seed) {
  constexpr float kTwoPi = 6.2831853f;
  haar::Strands hair;
  hair.reserve(count, count * points);
  std::vector<float> xyz(3 * points);
  Hash01 rnd{seed};
  for (std::size_t i = 0; i < count; ++i) {
    Eigen::Vector3f d;
    do {
      const float z = 2.f * rnd() - 1.f, phi = kTwoPi * rnd(), r = std::sqrt(1.f - z * z);
      d = Eigen::Vector3f(r * std::cos(phi), z, r * std::sin(phi));
    } while (d.y() < -0.1f || (d.z() > 0.3f && d.y() < 0.45f) || (std::abs(d.x()) > 0.85f && d.y() < 0.2f));
    const float length = 0.26f + 0.12f * rnd();
    const float step = length / static_cast<float>(points - 1);
    const float amplitude = 0.002f + 0.003f * rnd(), wavelength = 0.08f + 0.06f * rnd(), phase = kTwoPi * rnd();
    const float shell = kHeadRadius + 0.003f + 0.025f * rnd() * rnd();
    const Eigen::Vector3f comb(0.8f * d.x() + 0.1f * (rnd() - 0.5f), -0.2f, -1.f);
    Eigen::Vector3f dir = (comb - comb.dot(d) * d).normalized();
    const Eigen::Vector3f lateral = d.cross(dir).normalized();
    Eigen::Vector3f pos = kHeadCentre + (kHeadRadius + 0.001f) * d;
    for (std::size_t k = 0; k < points; ++k) {
      const float s = static_cast<float>(k) * step;
      const float ramp = std::min(1.f, s / 0.1f);
      const Eigen::Vector3f p = pos + ramp * amplitude * std::sin(kTwoPi * s / wavelength + phase) * lateral;
      std::copy(p.data(), p.data() + 3, &xyz[3 * k]);
      dir = (dir + Eigen::Vector3f(0.f, -8.f * step, 0.f)).normalized();
      pos += step * dir;
      // Above the ears the hair lies on its shell (combed flat); lower down it only slides off the head.
      const Eigen::Vector3f out = pos - kHeadCentre;
      const float radius = kHeadRadius + 0.001f + (shell - kHeadRadius - 0.001f) * std::min(1.f, s / 0.06f);
      if (out.norm() < radius || out.y() > -0.02f) {
        const Eigen::Vector3f n = out.normalized();
        pos = kHeadCentre + radius * n;
        dir = (dir - std::min(0.f, dir.dot(n)) * n).normalized();
      }
    }
    hair.add_strand(xyz.data(), points);
  }
  return hair;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_render: time the preview renderer on a dense hairstyle (default 100k strands x 100 points, 1024x1024)"};
  haar::CommonOptions common;
  haar::add_common_options(app, common);
  std::size_t strands = 100000;
  int size = 1024, runs = 5;
  std::string view = "front", out;
  app.add_option("--strands", strands, "Strands (100 points each)")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--size", size, "Image width and height")->capture_default_str()->check(CLI::Range(16, 8192));
  app.add_option("--runs", runs, "Timed runs (the median is reported)")->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--view", view, "View")->capture_default_str();
  app.add_option("-o,--output", out, "Write the last image to this PNG");
  return haar::run_app(app, argc, argv, [&] {
    haar::apply_common_options(common);
    const haar::Strands hair = synthetic_hair(strands, 100, 7);
    const haar::TriMesh head = haar::uv_sphere(kHeadCentre, kHeadRadius, 48, 96);
    haar::RenderOptions opt;
    opt.view = haar::view_from_string(view);
    opt.width = opt.height = size;
    std::vector<double> seconds;
    haar::Image image;
    for (int run = 0; run < runs; ++run) {
      const auto t0 = std::chrono::steady_clock::now();
      image = haar::render_hair(hair, &head, opt);
      seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(seconds.begin(), seconds.end());
    const double median = seconds[seconds.size() / 2];
    std::printf("render %zu strands x 100 points at %dx%d: median %.3f s over %zu runs (min %.3f s)\n", strands,
                size, size, median, seconds.size(), seconds.front());
    std::printf("{\"bench\":\"render\",\"strands\":%zu,\"size\":%d,\"seconds\":%.4f}\n", strands, size, median);
    if (!out.empty()) haar::write_png(out, image);
    return 0;
  });
}
