// haar_data: hairstyle data tools — convert between hair formats, inspect files, build the default head,
// grow a sample hairstyle, preview the scalp parametrisation.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>

#include "haar/core/app.h"
#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/paths.h"
#include "haar/data/sample_groom.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_builder.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/mesh_query.h"
#include "haar/geometry/scalp.h"
#include "haar/io/hair_io.h"
#include "haar/render/image.h"

using namespace haar;

namespace {

Strands read_reported(const std::string& path, const ReadOptions& ro) {
  ReadReport report;
  Strands s = read_hair(path, &report, ro);
  if (report.dropped_empty) spdlog::info("{}: dropped {} empty strands (fewer than 2 points)", path, report.dropped_empty);
  if (report.unused_vertices) spdlog::info("{}: {} vertices lie on no strand", path, report.unused_vertices);
  return s;
}

HeadConfig head_from(const std::string& head_obj) {
  HeadConfig hc;
  hc.obj = head_obj;
  return hc;
}

void print_info(const std::string& path, const Strands& s, const HeadSdf* sdf) {
  std::size_t mn = s.empty() ? 0 : s.strand_size(0), mx = 0;
  double len = 0;
  for (std::size_t i = 0; i < s.num_strands(); ++i) {
    mn = std::min(mn, s.strand_size(i));
    mx = std::max(mx, s.strand_size(i));
    len += strand_length(s, i);
  }
  const auto pts = s.all_points();
  std::printf("%s\n  strands            %zu\n  points             %zu (per strand: min %zu, max %zu)\n", path.c_str(),
              s.num_strands(), s.num_points(), mn, mx);
  if (!s.empty()) {
    std::printf("  mean length        %.4f m\n", len / static_cast<double>(s.num_strands()));
    std::printf("  bbox min           (%.4f, %.4f, %.4f)\n  bbox max           (%.4f, %.4f, %.4f)\n",
                pts.col(0).minCoeff(), pts.col(1).minCoeff(), pts.col(2).minCoeff(), pts.col(0).maxCoeff(),
                pts.col(1).maxCoeff(), pts.col(2).maxCoeff());
  }
  if (sdf) std::printf("  inside head        %.3f %% of points\n", 100.0 * penetration_fraction(s, *sdf));
}

// Colours texels by (u, v) on the scalp and by face id parity so the raster and its seams are visible.
Image scalp_preview(const ScalpMap& m) {
  const std::uint8_t bg[3] = {40, 40, 40};
  Image img(m.T, m.T, 3, bg);
  for (int i = 0; i < m.T; ++i)
    for (int j = 0; j < m.T; ++j) {
      if (!m.valid(i, j)) continue;
      std::uint8_t* px = img.at(j, i);
      const double u = texel_coord(j, m.T), v = texel_coord(i, m.T);
      const int shade = (m.face[static_cast<std::size_t>(m.index(i, j))] % 2) ? 20 : 0;
      px[0] = static_cast<std::uint8_t>(std::lround(60 + 80 * (u + 1)) - shade);
      px[1] = static_cast<std::uint8_t>(std::lround(60 + 80 * (v + 1)) - shade);
      px[2] = static_cast<std::uint8_t>(200 - shade);
    }
  return img;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"haar_data: convert, inspect and generate hairstyle data"};
  CommonOptions common;
  add_common_options(app, common);
  app.require_subcommand(1);
  app.fallthrough();

  std::string in, out, head_obj;
  std::vector<std::string> inputs;
  ReadOptions ro;
  WriteOptions wo;
  std::size_t resample = 0;

  auto* convert = app.add_subcommand("convert", "Convert a hairstyle between formats (chosen by extension: "
                                                ".data .hair .ply .obj .bin .usda)");
  convert->add_option("input", in, "Input hair file")->required();
  convert->add_option("output", out, "Output hair file")->required();
  convert->add_option("--resample", resample, "Resample every strand to this many points by arc length (0 = keep)");
  convert->add_option("--ply-points-per-strand", ro.ply_points_per_strand,
                      "Points per strand of an edge-less PLY point cloud")->capture_default_str();
  convert->add_flag("--obj-segments", wo.obj_segments, "OBJ: write 2-point `l` segments (Blender 3.4 importer)");
  convert->add_flag("--ply-point-cloud", wo.ply_point_cloud, "PLY: vertices only, strand-major (HAAR layout)");
  convert->add_option("--usda-width", wo.usda_width, "USD curve width (m)")->capture_default_str();

  auto* info = app.add_subcommand("info", "Print strand counts, lengths, bounds and head penetration");
  info->add_option("files", inputs, "Hair files")->required();
  info->add_option("--head", head_obj, "Head OBJ for the penetration figure (default: the shipped head)");
  info->add_option("--ply-points-per-strand", ro.ply_points_per_strand, "Points per strand of a PLY point cloud");

  HeadBuildOptions hb;
  auto* head = app.add_subcommand("head", "Build the default head OBJ (data/head/default_head.obj)");
  head->add_option("-o,--output", out, "Output OBJ")->default_val(default_head_path().string());

  SampleGroomOptions so;
  auto* sample = app.add_subcommand("sample", "Grow a sample hairstyle on the head");
  sample->add_option("-o,--output", out, "Output hair file")->required();
  sample->add_option("--head", head_obj, "Head OBJ (default: the shipped head)");
  sample->add_option("--strands", so.strands, "Number of strands")->capture_default_str()->check(CLI::Range(1, 1000000));
  sample->add_option("--points", so.points, "Points per strand")->capture_default_str()->check(CLI::Range(2, 10000));
  sample->add_option("--length", so.length, "Mean strand length (m)")->capture_default_str()->check(CLI::Range(0.01, 2.0));
  sample->add_option("--wave", so.wave_amplitude, "Wave amplitude (m)")->capture_default_str()->check(CLI::Range(0.0, 0.1));
  sample->add_option("--parting", so.parting_v, "Parting position in UV v (-1..1)")->capture_default_str()->check(CLI::Range(-1.0, 1.0));

  int resolution = 256;
  auto* scalp = app.add_subcommand("scalp", "Rasterise the scalp UVs at resolution T and write a preview PNG");
  scalp->add_option("-o,--output", out, "Preview PNG")->required();
  scalp->add_option("--head", head_obj, "Head OBJ (default: the shipped head)");
  scalp->add_option("-r,--resolution", resolution, "Raster resolution T")->capture_default_str()->check(CLI::Range(2, kMaxScalpResolution));

  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    so.seed = common.seed;
    if (*convert) {
      Strands s = read_reported(in, ro);
      if (resample) s = resample_arclength(s, resample);
      write_hair(out, s, wo);
      spdlog::info("wrote {} strands, {} points to {}", s.num_strands(), s.num_points(), out);
    } else if (*info) {
      const Head h = load_configured_head(head_from(head_obj));
      const HeadSdf sdf(h.mesh);
      for (const auto& f : inputs) print_info(f, read_reported(f, ro), &sdf);
    } else if (*head) {
      const Head h = build_default_head(hb);
      save_head_obj(out, h);
      spdlog::info("wrote {} ({} vertices, {} faces, scalp {} faces)", out, h.mesh.num_vertices(), h.mesh.num_faces(),
                   h.scalp.num_faces());
    } else if (*sample) {
      const Head h = load_configured_head(head_from(head_obj));
      const auto t0 = std::chrono::steady_clock::now();
      const HeadSdf sdf(h.mesh);
      const Strands s = sample_groom(h, sdf, so);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      write_hair(out, s, wo);
      spdlog::info("grew {} strands in {:.2f} s ({:.3f} % of points inside the head) -> {}", s.num_strands(), dt,
                   100.0 * penetration_fraction(s, sdf), out);
    } else if (*scalp) {
      const Head h = load_configured_head(head_from(head_obj));
      const auto t0 = std::chrono::steady_clock::now();
      const ScalpMap m = rasterize_scalp(h.scalp, resolution);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      write_png(out, scalp_preview(m));
      spdlog::info("T={}: {} of {} texels on the scalp ({:.1f} %), raster {:.3f} s -> {}", resolution, m.num_valid(),
                   resolution * resolution, 100.0 * m.num_valid() / (resolution * resolution), dt, out);
    }
    return 0;
  });
}
