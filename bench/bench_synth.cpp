// Times the procedural synthesiser: one hairstyle per attribute value (each length, texture, bangs,
// parting and volume value and an afro, the others held at a base style) on one thread, and with
// --sheet writes a captioned contact sheet of them. Usage:
//   bench_synth [--strands 20000] [--config configs/data/synth.yaml] [--sheet out.png] [--views N]
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "haar/core/app.h"
#include "haar/core/config.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/mesh_query.h"
#include "haar/render/contact_sheet.h"
#include "haar/render/image.h"
#include "haar/render/strand_renderer.h"

using namespace haar;

namespace {

struct Case {
  std::string varied;  // which attribute this case varies
  HairAttributes attributes;
};

// Curl radius in the middle of the texture's configured range.
float mid_curl(const SynthConfig& c, Texture t) {
  if (t == Texture::Straight) return 0.f;
  const auto& r = c.curl[static_cast<std::size_t>(t) - 1];
  return 0.5f * (r.radius_min + r.radius_max);
}

// Each case completed by the synthesiser's own rules (e.g. a buzz cut has no parting, kinky coils stop at
// the shoulders), with the middle curl size of its texture.
std::vector<Case> cases(const SynthConfig& c, const Synthesizer& synth, std::uint64_t seed) {
  HairAttributes base;
  base.length = LengthClass::Shoulder;
  base.parting = Parting::Left;
  std::vector<Case> out;
  const auto add = [&](const std::string& what, HairAttributes a) {
    a.curl_radius = mid_curl(c, a.texture);
    out.push_back({what, synth.complete_attributes(a, seed, out.size())});
  };
  for (LengthClass v : all_length_classes()) add("length", [&] { auto a = base; a.length = v; return a; }());
  for (Texture v : all_textures()) add("texture", [&] { auto a = base; a.texture = v; a.length = LengthClass::Armpit; return a; }());
  for (Bangs v : all_bangs()) add("bangs", [&] { auto a = base; a.bangs = v; a.length = LengthClass::Chin; a.parting = Parting::None; return a; }());
  for (Parting v : all_partings()) add("parting", [&] { auto a = base; a.parting = v; a.length = LengthClass::Neck; return a; }());
  for (Volume v : all_volumes()) add("volume", [&] { auto a = base; a.volume = v; a.texture = Texture::Wavy; return a; }());
  HairAttributes afro;
  afro.afro = true;
  afro.length = LengthClass::Chin;
  afro.texture = Texture::Kinky;
  add("afro", afro);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_synth: time and preview the procedural hairstyle synthesiser"};
  CommonOptions common;
  add_common_options(app, common);
  int strands = 20000, size = 384;
  std::string config, sheet, only, view = "auto";
  app.add_option("--strands", strands, "Strands per hairstyle")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--config", config, "Synth config YAML (its `synth:` section); default: built-in defaults");
  app.add_option("--sheet", sheet, "Write a contact sheet of the hairstyles to this PNG");
  app.add_option("--only", only, "Run only the cases that vary this attribute (length, texture, bangs, parting, volume, afro)");
  app.add_option("--view", view, "Sheet view; auto: front for bangs and parting, else three_quarter")->capture_default_str();
  app.add_option("--size", size, "Sheet cell size in pixels")->capture_default_str()->check(CLI::Range(64, 4096));
  return run_app(app, argc, argv, [&] {
    CommonOptions one = common;
    one.threads = 1;  // the target is per core
    apply_common_options(one);
    SynthConfig cfg = config.empty() ? read_synth_config(ConfigReader::empty())
                                     : read_synth_config(ConfigReader::from_file(config).section("synth"));
    cfg.min_strands = cfg.max_strands = strands;
    const Head head = load_configured_head(HeadConfig{});
    auto t0 = std::chrono::steady_clock::now();
    const Synthesizer synth(head, cfg);
    std::printf("setup (SDF, landmarks, root CDF): %.3f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const HeadSdf sdf(head.mesh, 0.002f, 0.05f);  // finer than the synthesiser's, for an independent measure
    std::vector<Image> images;
    std::vector<std::string> captions;
    double total = 0, worst = 0;
    int runs = 0;
    const std::vector<Case> all = cases(cfg, synth, common.seed);
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (!only.empty() && all[i].varied != only) continue;
      const HairAttributes& a = all[i].attributes;
      t0 = std::chrono::steady_clock::now();
      const Strands hair = synth.grow(a, common.seed, i);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      total += s;
      ++runs;
      worst = std::max(worst, s);
      const double pen = 100.0 * penetration_fraction(hair, sdf);
      std::printf("%-8s %-44s %6zu strands  %.3f s  inside head %.3f %%\n", all[i].varied.c_str(), describe(a).c_str(), hair.num_strands(), s, pen);
      if (!sheet.empty()) {
        RenderOptions ro;
        ro.width = ro.height = size;
        const bool front = all[i].varied == "bangs" || all[i].varied == "parting";
        ro.view = view != "auto" ? view_from_string(view) : front ? View::Front : View::ThreeQuarter;
        ro.line_width = 1.f;
        ro.seed = i;
        images.push_back(render_hair(hair, &head.mesh, ro));
        captions.push_back(describe(a));
      }
    }
    std::printf("mean %.3f s, worst %.3f s per %d-strand hairstyle (one thread)\n", total / std::max(1, runs),
                worst, strands);
    if (!sheet.empty()) {
      SheetOptions so;
      so.columns = 5;
      so.caption_scale = 1;
      write_png(sheet, contact_sheet(images, captions, so));
      std::printf("wrote %s\n", sheet.c_str());
    }
    return 0;
  });
}
