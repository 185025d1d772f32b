#include "haar/diffusion/hairstyle_files.h"

#include <algorithm>
#include <future>
#include <sstream>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/runtime.h"
#include "haar/core/safetensors.h"
#include "haar/io/hair_io.h"
#include "haar/render/contact_sheet.h"
#include "haar/render/strand_renderer.h"

namespace fs = std::filesystem;

namespace haar {
namespace {
const std::vector<std::string> kFormats = {"data", "hair", "ply", "obj", "bin", "usda", "png"};
}

std::vector<std::string> parse_output_formats(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  for (std::string f; std::getline(ss, f, ',');) {
    f.erase(0, f.find_first_not_of(' '));
    f.erase(f.find_last_not_of(' ') + 1);
    if (f.empty()) continue;
    if (std::find(kFormats.begin(), kFormats.end(), f) == kFormats.end()) {
      const std::string near = closest_match(f, kFormats);
      throw ConfigError("--formats: unknown format '" + f + "'" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                        " (choose from data, hair, ply, obj, bin, usda, png)");
    }
    out.push_back(f);
  }
  if (out.empty()) throw ConfigError("--formats: give at least one format, e.g. data,png");
  return out;
}

Image hairstyle_preview(const Strands& hair, const Head& head, int size, const std::string& label) {
  // The three views are independent single-threaded renders, so each gets a thread of its own: on two
  // cores the three finish in about 1.5 view-times (at::parallel_for would run them in turn, since
  // its OpenMP pragma is inert in code not compiled with -fopenmp). With --threads 1 they run in turn.
  const std::vector<View> which = {View::Front, View::Right, View::Back};
  const auto render_view = [&](View v) {
    RenderOptions o = preview_render_options(size);
    o.view = v;
    return render_hair(hair, &head.mesh, o);
  };
  std::vector<std::future<Image>> pending;
  for (View v : which) pending.push_back(std::async(worker_launch_policy(), render_view, v));
  std::vector<Image> views;
  for (auto& f : pending) views.push_back(f.get());
  SheetOptions so;
  so.columns = 3;
  return contact_sheet(views, {label, "side", "back"}, so);
}

std::vector<fs::path> write_hairstyle_files(const fs::path& stem, const Strands& dense, const Strands& guides,
                                            const LatentMap& latents, const Head& head, const std::vector<std::string>& formats,
                                            const std::map<std::string, std::string>& metadata) {
  std::vector<fs::path> written;
  const auto with_ext = [&](const std::string& suffix) { return fs::path(stem.string() + suffix); };
  // The preview renders while the strand files are written.
  std::future<Image> preview;
  if (std::find(formats.begin(), formats.end(), "png") != formats.end()) {
    const auto it = metadata.find("prompt");
    const std::string label = it == metadata.end() ? stem.filename().string() : it->second;
    preview = std::async(worker_launch_policy(), [&dense, &head, label] { return hairstyle_preview(dense, head, 512, label); });
  }
  for (const std::string& f : formats) {
    if (f == "png") continue;
    const fs::path p = with_ext("." + f);
    write_hair(p, dense);
    written.push_back(p);
  }
  const fs::path gp = with_ext("_guides.ply");
  write_hair(gp, guides);
  written.push_back(gp);
  const fs::path lp = with_ext("_latent.safetensors");
  Metadata meta(metadata.begin(), metadata.end());
  meta["haar.kind"] = "latent_map";
  write_safetensors(lp, {{"latents", latents.latents.to(torch::kCPU, torch::kFloat)}, {"mask", latents.mask.to(torch::kCPU, torch::kUInt8)}}, meta);
  written.push_back(lp);
  if (preview.valid()) {
    const fs::path pp = with_ext(".png");
    write_png(pp, preview.get());
    written.push_back(pp);
  }
  return written;
}

LatentMap read_latent_file(const fs::path& path) {
  Metadata meta;
  const TensorMap t = read_safetensors(path, &meta);
  const auto l = t.find("latents"), m = t.find("mask");
  if (meta["haar.kind"] != "latent_map" || l == t.end() || m == t.end())
    throw IoError(path.string() + ": not a haar latent map (want `latents` [C,P,P] and `mask` [P,P], as haar_sample writes)");
  if (l->second.dim() != 3 || m->second.dim() != 2 || l->second.size(1) != m->second.size(0) || l->second.size(2) != m->second.size(1))
    throw IoError(path.string() + ": latents " + c10::str(l->second.sizes()) + " and mask " + c10::str(m->second.sizes()) +
                  " do not match ([C,P,P] and [P,P])");
  return {l->second.to(torch::kFloat), m->second.to(torch::kBool)};
}

}  // namespace haar
