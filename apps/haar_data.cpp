// haar_data: hairstyle data tools — convert between hair formats, inspect files, build the default head,
// grow a sample hairstyle, preview the scalp parametrisation, and build datasets (synth, import, augment,
// stats, sheet, vocab), and turn the published HAAR weights into a model directory (import-checkpoint).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>

#include "haar/core/activity.h"
#include "haar/core/app.h"
#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/parallel_ordered.h"
#include "haar/core/paths.h"
#include "haar/core/progress.h"
#include "haar/core/rng.h"
#include "haar/core/runtime.h"
#include "haar/data/augment.h"
#include "haar/data/dataset.h"
#include "haar/data/dataset_synth.h"
#include "haar/data/import.h"
#include "haar/data/latent_store.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/diffusion/import_checkpoint.h"
#include "haar/eval/attributes.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_builder.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/landmarks.h"
#include "haar/geometry/mesh_query.h"
#include "haar/geometry/scalp.h"
#include "haar/io/hair_io.h"
#include "haar/models/strand_vae.h"
#include "haar/render/contact_sheet.h"
#include "haar/render/histogram.h"
#include "haar/render/image.h"
#include "haar/render/strand_renderer.h"
#include "haar/text/captioned_records.h"
#include "haar/text/captions.h"
#include "haar/text/tokenizer.h"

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

void print_info(const std::string& path, const Strands& s, const Head& head, const HeadLandmarks& landmarks, const HeadSdf* sdf) {
  const Activity measuring("measuring the hairstyle of " + path);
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
  if (s.empty()) return;
  // What haar_eval scores prompts with (haar/eval/attributes.h), with the numbers behind each call.
  const AttributeMeasurement m = measure_hair(s, head, landmarks);
  std::printf("  measured           length %s, texture %s, bangs %s%s\n", to_string(m.attributes.length).c_str(),
              to_string(m.attributes.texture).c_str(), to_string(m.attributes.bangs).c_str(), m.attributes.afro ? ", afro" : "");
  if (m.length_from_tips)
    std::printf("  length numbers     lowest points of side/back strands: 10th percentile y %.3f m (%s), median %.3f m (%s)\n", m.tip_height,
                to_string(m.attributes.length).c_str(), m.median_tip_height, to_string(m.median_tip_length).c_str());
  std::printf("  texture numbers    curvature %.1f /m, curl radius %.1f mm, periodic %.0f %% of strands\n", m.curvature, 1e3 * m.curl_radius,
              100 * m.periodic_fraction);
  // The bang kinds are read from these in order: side-swept, curtain, then choppy against blunt by tip spread.
  // Without bangs the kind's numbers are not measured, so they are not printed as zeros.
  std::printf("  bangs numbers      over the forehead %.1f %% of front strands", 100 * m.bangs_fraction);
  if (m.attributes.bangs == Bangs::None)
    std::printf(" (too few for bangs)\n");
  else
    std::printf("; sweep %.1f mm, outward %.1f mm, tip spread %.1f mm\n", 1e3 * m.bangs_sweep, 1e3 * m.bangs_outward, 1e3 * m.bangs_tip_spread);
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


// `n` record indices spread evenly over the dataset.
std::vector<std::size_t> spread_indices(std::size_t size, std::size_t n) {
  std::vector<std::size_t> out;
  n = std::min(n, size);
  for (std::size_t k = 0; k < n; ++k) out.push_back(k * size / n);
  return out;
}

std::string attribute_summary(const DatasetRecord& r) {
  if (!r.attributes) return r.source;
  const HairAttributes& a = *r.attributes;
  std::string s = to_string(a.length) + ", " + to_string(a.texture) + ", bangs " + to_string(a.bangs);
  const std::string style = named_style(a);
  return style.empty() ? s : style + ": " + s;
}

std::string sheet_caption(std::size_t index, const DatasetRecord& r) {
  return "#" + std::to_string(index) + " " + (r.captions.empty() ? attribute_summary(r) : r.captions.front());
}

Image render_cell(const Strands& s, const Head& head, int size) {
  RenderOptions ro = preview_render_options(size);
  ro.line_width = 1.f;
  return render_hair(s, &head.mesh, ro);
}

void write_sheet(const std::string& path, const std::vector<Image>& cells, const std::vector<std::string>& captions) {
  SheetOptions so;
  so.caption_scale = 1;
  so.caption_lines = 3;
  write_png(path, contact_sheet(cells, captions, so));
  spdlog::info("wrote contact sheet of {} hairstyles to {}", cells.size(), path);
}

// Procedural records regenerate through the Synthesizer of the generator they name.
std::unique_ptr<Dataset> open_dataset(const std::string& path) {
  auto d = std::make_unique<Dataset>(path);
  d->set_synth_source(make_synth_source(path));
  return d;
}

void print_stats(const Dataset& d) {
  std::printf("%s\n  records            %zu (points per strand %d)\n", d.path().c_str(), d.size(), d.points());
  std::map<std::string, std::size_t> by_kind, by_split;
  std::map<std::string, std::map<std::string, std::size_t>> by_attr;
  std::int64_t smin = -1, smax = 0, stotal = 0;
  std::size_t captions = 0, labelled = 0;
  for (const auto& r : d.records()) {
    ++by_kind[to_string(r.kind)];
    ++by_split[to_string(r.split)];
    captions += r.captions.size();
    smin = smin < 0 ? r.num_strands : std::min(smin, r.num_strands);
    smax = std::max(smax, r.num_strands);
    stotal += r.num_strands;
    if (!r.attributes) continue;
    ++labelled;
    const HairAttributes& a = *r.attributes;
    ++by_attr["length"][to_string(a.length)];
    ++by_attr["texture"][to_string(a.texture)];
    ++by_attr["bangs"][to_string(a.bangs)];
    ++by_attr["parting"][to_string(a.parting)];
    ++by_attr["volume"][to_string(a.volume)];
    ++by_attr["afro"][a.afro ? "yes" : "no"];
    const std::string style = named_style(a);
    if (!style.empty()) ++by_attr["named style"][style];
  }
  const auto print_map = [](const char* name, const std::map<std::string, std::size_t>& m) {
    std::printf("  %-18s", name);
    for (const auto& [k, v] : m) std::printf(" %s %zu ·", k.c_str(), v);
    std::printf("\n");
  };
  print_map("kind", by_kind);
  print_map("split", by_split);
  std::printf("  strands            min %lld, mean %.0f, max %lld\n", static_cast<long long>(std::max<std::int64_t>(smin, 0)),
              d.size() ? static_cast<double>(stotal) / static_cast<double>(d.size()) : 0.0, static_cast<long long>(smax));
  std::printf("  captions           %zu (%.1f per record)\n  labelled           %zu\n", captions,
              d.size() ? static_cast<double>(captions) / static_cast<double>(d.size()) : 0.0, labelled);
  for (const auto& [name, m] : by_attr) print_map(name.c_str(), m);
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

  auto* info = app.add_subcommand("info", "Print strand counts, lengths, bounds, head penetration and the measured length, texture and bangs");
  info->add_option("files", inputs, "Hair files")->required();
  info->add_option("--head", head_obj, "Head OBJ for the penetration figure (default: the shipped head)");
  info->add_option("--ply-points-per-strand", ro.ply_points_per_strand, "Points per strand of a PLY point cloud");

  HeadBuildOptions hb;
  auto* head = app.add_subcommand("head", "Build the default head OBJ (data/head/default_head.obj)");
  std::string head_out = default_head_path().string();
  head->add_option("-o,--output", head_out, "Output OBJ")->capture_default_str();

  std::string s_length, s_texture, s_bangs, s_parting, s_volume, sample_config = config_dir().string() + "/data/synth.yaml";
  bool s_afro = false;
  int s_strands = 0;
  std::uint64_t s_index = 0;
  auto* sample = app.add_subcommand("sample", "Grow one procedural hairstyle; attributes not given are drawn from --seed/--index");
  sample->add_option("-o,--output", out, "Output hair file")->required();
  sample->add_option("--config", sample_config, "Synth config (synth: and head: sections)")->capture_default_str();
  sample->add_option("--length", s_length, "buzz pixie ear chin neck shoulder armpit mid_back");
  sample->add_option("--texture", s_texture, "straight wavy curly kinky");
  sample->add_option("--bangs", s_bangs, "none blunt side_swept curtain choppy");
  sample->add_option("--parting", s_parting, "none left right centre");
  sample->add_option("--volume", s_volume, "flat normal voluminous");
  sample->add_flag("--afro", s_afro, "An afro (implies a tight texture and volume)");
  sample->add_option("--strands", s_strands, "Strands (default: drawn in the config's range)")->check(CLI::Range(1, 1000000));
  sample->add_option("--index", s_index, "Hairstyle index within the seed")->capture_default_str();

  int resolution = 256;
  auto* scalp = app.add_subcommand("scalp", "Rasterise the scalp UVs at resolution T and write a preview PNG");
  scalp->add_option("-o,--output", out, "Preview PNG")->required();
  scalp->add_option("--head", head_obj, "Head OBJ (default: the shipped head)");
  scalp->add_option("-r,--resolution", resolution, "Raster resolution T")->capture_default_str()->check(CLI::Range(2, kMaxScalpResolution));

  // Dataset tools.
  std::string synth_config, import_config, augment_config, head_flag, sheet_path, plot_path, align_path;
  std::size_t count = 0, sheet_n = 24, sample_n = 16;
  int variants = 10, captions_n = 6;
  bool append = false, store_strands = false;
  double val_fraction = 0.05, test_fraction = 0.05;

  auto* synth = app.add_subcommand("synth", "Synthesise a procedural hairstyle dataset (strands regenerated on read)");
  synth->add_option("-n,--count", count, "Number of hairstyles")->required()->check(CLI::Range(1, 10000000));
  synth->add_option("-o,--output", out, "Output dataset (.h5)")->required();
  synth->add_option("--config", synth_config, "Synth config (synth: and head: sections)")->default_val(config_dir().string() + "/data/synth.yaml");
  synth->add_option("--sheet", sheet_path, "Also write a contact sheet of a spread of the hairstyles (PNG)");
  synth->add_option("--sheet-count", sheet_n, "Hairstyles on the sheet")->capture_default_str();
  synth->add_option("--captions", captions_n, "Captions per hairstyle")->capture_default_str()->check(CLI::Range(0, 100));
  synth->add_flag("--store-strands", store_strands, "Store the strands too (~7 MB per 20k-strand hairstyle) instead of regenerating them");
  synth->add_flag("--append", append, "Add to an existing dataset instead of replacing it");
  synth->add_option("--val-fraction", val_fraction, "Share of hairstyles in the val split")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  synth->add_option("--test-fraction", test_fraction, "Share of hairstyles in the test split")->capture_default_str()->check(CLI::Range(0.0, 1.0));

  auto* import = app.add_subcommand("import", "Import a folder of .data/.hair/.bin/.ply hairstyles (+ .json caption sidecars)");
  import->add_option("dir", in, "Folder of hair files")->required();
  import->add_option("-o,--output", out, "Output dataset (.h5)")->required();
  import->add_option("--config", import_config, "Import config (import: section)");
  import->add_option("--align", align_path, "File with a 4x4 row-major alignment matrix (overrides the config)");
  import->add_flag("--append", append, "Add to an existing dataset instead of replacing it");

  std::string ckpt_unet, ckpt_prior, ckpt_embeddings, ckpt_text_encoder, ckpt_vocab;
  bool ckpt_no_ema = false;
  int ckpt_heads = 0;
  double ckpt_cfg = 1.5;
  auto* import_ckpt = app.add_subcommand("import-checkpoint", "Turn the published HAAR U-Net (haar_diffusion.pth) and Neural Haircut strand prior "
                                                              "(strand_ckpt.pth) into a model directory (docs/published_weights.md)");
  import_ckpt->add_option("--unet", ckpt_unet, "HAAR's diffusion checkpoint (train.py's .pth: model_ema, model, config, …)")->required()->check(CLI::ExistingFile);
  import_ckpt->add_option("--strand-prior", ckpt_prior, "Neural Haircut's strand_ckpt.pth (encoder and decoder state dicts)")->required()->check(CLI::ExistingFile);
  import_ckpt->add_option("-o,--output", out, "New model directory")->required();
  import_ckpt->add_flag("--no-ema", ckpt_no_ema, "Import the `model` state dict instead of `model_ema`");
  import_ckpt->add_option("--num-heads", ckpt_heads, "Attention heads; 0 = the checkpoint's config.model.num_heads (the published model has 8)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
  import_ckpt->add_option("--embeddings", ckpt_embeddings, "Text side: precomputed caption embeddings (.safetensors, docs/dataset.md)");
  import_ckpt->add_option("--text-encoder", ckpt_text_encoder, "Text side: a TorchScript text encoder (with --vocab)");
  import_ckpt->add_option("--vocab", ckpt_vocab, "WordPiece vocab.txt of the TorchScript encoder");
  import_ckpt->add_option("--cfg-scale", ckpt_cfg, "Guidance scale stored as the model's default")->capture_default_str()->check(CLI::Range(-100.0, 100.0));

  auto* augment = app.add_subcommand("augment", "Add K augmented variants of every hairstyle (stretch, rotation, curl, cut)");
  augment->add_option("input", in, "Input dataset (.h5)")->required();
  augment->add_option("-o,--output", out, "Output dataset: the input's records plus their variants")->required();
  augment->add_option("-k,--variants", variants, "Variants per hairstyle")->capture_default_str()->check(CLI::Range(1, 1000));
  augment->add_option("--config", augment_config, "Augment config (augment: and head: sections)")->default_val(config_dir().string() + "/data/augment.yaml");
  augment->add_option("--captions", captions_n, "Captions per labelled variant")->capture_default_str()->check(CLI::Range(0, 100));

  auto* stats = app.add_subcommand("stats", "Counts per attribute, kind and split; strand counts; a strand-length histogram");
  stats->add_option("dataset", in, "Dataset (.h5)")->required();
  stats->add_option("--plot", plot_path, "Write the strand-length histogram of a sample of records (PNG)");
  stats->add_option("--sample", sample_n, "Records the histogram samples")->capture_default_str();

  auto* sheet = app.add_subcommand("sheet", "Contact sheet of a spread of a dataset's hairstyles, with captions");
  sheet->add_option("dataset", in, "Dataset (.h5)")->required();
  sheet->add_option("-o,--output", out, "Output PNG")->required();
  sheet->add_option("-n,--count", sheet_n, "Hairstyles on the sheet")->capture_default_str()->check(CLI::Range(1, 1000));
  sheet->add_option("--head", head_flag, "Head OBJ to draw (default: the shipped head)");

  int vocab_min_count = 1;
  auto* vocab = app.add_subcommand("vocab", "WordPiece vocabulary (BERT vocab.txt) of every record's captions");
  vocab->add_option("dataset", in, "Dataset (.h5)")->required();
  vocab->add_option("-o,--output", out, "Output vocab.txt")->required();
  vocab->add_option("--min-count", vocab_min_count, "Occurrences a whole word needs for its own token")
      ->capture_default_str()->check(CLI::Range(1, 1 << 30));

  std::string vae_path, enc_dataset;
  int enc_resolution = 64;
  bool enc_no_fp16 = false;
  std::string enc_out;
  std::int64_t enc_batch = 8192;
  auto* encode = app.add_subcommand("encode", "Latent hair maps of every hairstyle with a trained strand VAE (-> <dataset>.latents.h5 or --out)");
  encode->add_option("dataset", enc_dataset, "Dataset (.h5)")->required();
  encode->add_option("--vae", vae_path, "Strand VAE (vae.safetensors from train_vae)")->required();
  encode->add_option("-r,--resolution", enc_resolution, "Hair-map resolution T")->capture_default_str()->check(CLI::Range(8, kMaxScalpResolution));
  encode->add_option("--head", head_obj, "Head OBJ (default: the shipped head)");
  encode->add_option("--batch", enc_batch, "Strands per encoder call")->capture_default_str()->check(CLI::Range(1, 1 << 24));
  encode->add_flag("--no-fp16", enc_no_fp16, "Store float32 maps instead of float16");
  encode->add_option("-o,--out", enc_out, "Latent store to write (default: <dataset>.latents.h5, next to the dataset)");

  std::string dec_store;
  std::size_t dec_index = 0;
  auto* decode = app.add_subcommand("decode", "Decode one latent hair map (from haar_data encode) back into strands on the head");
  decode->add_option("latents", dec_store, "Latent store (<dataset>.latents.h5)")->required();
  decode->add_option("-i,--index", dec_index, "Record index")->capture_default_str();
  decode->add_option("--vae", vae_path, "Strand VAE (default: the one the store was encoded with)");
  decode->add_option("-o,--output", out, "Output hair file")->required();
  decode->add_option("--head", head_obj, "Head OBJ (default: the shipped head)");

  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    if (*convert) {
      Strands s = read_reported(in, ro);
      if (resample) s = resample_arclength(s, resample);
      write_hair(out, s, wo);
      spdlog::info("wrote {} strands, {} points to {}", s.num_strands(), s.num_points(), out);
    } else if (*info) {
      const Head h = load_configured_head(head_from(head_obj));
      const HeadSdf sdf = load_or_build_head_sdf(h.mesh);
      const HeadLandmarks landmarks = head_landmarks(h);
      for (const auto& f : inputs) print_info(f, read_reported(f, ro), h, landmarks, &sdf);
    } else if (*head) {
      const Head h = build_default_head(hb);
      save_head_obj(head_out, h);
      spdlog::info("wrote {} ({} vertices, {} faces, scalp {} faces)", head_out, h.mesh.num_vertices(), h.mesh.num_faces(),
                   h.scalp.num_faces());
    } else if (*sample) {
      ConfigReader root = ConfigReader::from_file(sample_config);
      SynthConfig sc = read_synth_config(root.section("synth"));
      const HeadConfig hc = read_head_config(root.section("head"));
      root.finish();
      if (s_strands) sc.min_strands = sc.max_strands = s_strands;
      const Head h = load_configured_head(hc);
      const Synthesizer synth(h, sc);
      HairAttributes a = synth.draw_attributes(common.seed, s_index);
      if (!s_length.empty()) a.length = length_class_from_string(s_length);
      if (!s_texture.empty()) a.texture = texture_from_string(s_texture);
      if (!s_bangs.empty()) a.bangs = bangs_from_string(s_bangs);
      if (!s_parting.empty()) a.parting = parting_from_string(s_parting);
      if (!s_volume.empty()) a.volume = volume_from_string(s_volume);
      if (s_afro) a.afro = true;
      const HairAttributes asked = a;
      a = synth.complete_attributes(a, common.seed, s_index);
      HairAttributes settled = a;
      settled.curl_radius = asked.curl_radius;  // a new curl size is not a change of what was asked
      if (!(settled == asked)) spdlog::warn("grown as {}: the synthesiser cannot grow {}", describe(a), describe(asked));
      const auto t0 = std::chrono::steady_clock::now();
      const Strands s = synth.grow(a, common.seed, s_index);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      write_hair(out, s, wo);
      spdlog::info("\"{}\": {} strands grown in {:.2f} s ({:.3f} % of points inside the head) -> {}",
                   make_captions(a, common.seed, s_index, 1).front(), s.num_strands(), dt,
                   100.0 * penetration_fraction(s, load_or_build_head_sdf(h.mesh)), out);
    } else if (*scalp) {
      const Head h = load_configured_head(head_from(head_obj));
      const auto t0 = std::chrono::steady_clock::now();
      const ScalpMap m = rasterize_scalp(h.scalp, resolution);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      write_png(out, scalp_preview(m));
      spdlog::info("T={}: {} of {} texels on the scalp ({:.1f} %), raster {:.3f} s -> {}", resolution, m.num_valid(),
                   resolution * resolution, 100.0 * m.num_valid() / (resolution * resolution), dt, out);
    } else if (*synth) {
      ConfigReader root = std::filesystem::exists(synth_config) ? ConfigReader::from_file(synth_config)
                                                                : ConfigReader::empty(synth_config + " (missing: defaults)");
      const SynthConfig sc = read_synth_config(root.section("synth"));
      const HeadConfig hc = read_head_config(root.section("head"));
      root.finish();
      const Head h = load_configured_head(hc);
      const Synthesizer synthesizer(h, sc);
      DatasetWriter w = append && std::filesystem::exists(out) ? DatasetWriter::append(out) : DatasetWriter(out, sc.points);
      const std::int32_t gen = w.add_generator(synth_generator_info(root.resolved_yaml(), hc.obj, h));
      const std::vector<std::size_t> on_sheet = sheet_path.empty() ? std::vector<std::size_t>{} : spread_indices(count, sheet_n);
      std::vector<Image> cells;
      std::vector<std::string> cell_captions;
      struct Made {
        DatasetRecord rec;
        Strands strands;
        Image cell;
      };
      Progress progress("synth", static_cast<std::int64_t>(count));
      const std::size_t first = w.size();
      parallel_ordered<Made>(count, worker_threads(common.threads), [&](std::size_t i) {
            Made m;
            m.rec = synth_record(synthesizer, gen, common.seed, i, captions_n, val_fraction, test_fraction);
            m.strands = synthesizer.grow(*m.rec.attributes, common.seed, i);
            if (std::binary_search(on_sheet.begin(), on_sheet.end(), i)) m.cell = render_cell(m.strands, h, 320);
            return m;
          }, [&](std::size_t i, Made&& m) {
            if (!m.cell.pixels.empty()) {
              cells.push_back(std::move(m.cell));
              cell_captions.push_back(sheet_caption(first + i, m.rec));
            }
            if (store_strands) m.rec.kind = RecordKind::Stored, m.rec.generator = -1;
            w.add(std::move(m.rec), m.strands);
            progress.tick();
          });
      progress.done();
      w.commit();
      spdlog::info("wrote {} records ({} new) to {} ({:.1f} MB)", w.size(), count, out,
                   static_cast<double>(std::filesystem::file_size(out)) / 1e6);
      if (!cells.empty()) write_sheet(sheet_path, cells, cell_captions);
    } else if (*import) {
      ConfigReader root = import_config.empty() ? ConfigReader::empty() : ConfigReader::from_file(import_config);
      ImportConfig ic = read_import_config(root.section("import"));
      root.finish();
      if (!align_path.empty()) ic.align = read_matrix_file(align_path);
      DatasetWriter w = append && std::filesystem::exists(out) ? DatasetWriter::append(out) : DatasetWriter(out, ic.points);
      const ImportReport report = import_folder(in, ic, w);
      for (const auto& [file, why] : report.skipped) spdlog::warn("skipped {}: {}", file.filename().string(), why);
      if (report.imported.empty()) {
        if (report.skipped.empty()) throw IoError(in + ": no hair files in it; haar_data import --help lists the formats");
        // The first file's reason in the error itself, so one line names what is wrong.
        const auto& [file, why] = report.skipped.front();
        const std::string reason = why.find(file.string()) != std::string::npos ? why : file.string() + ": " + why;
        const std::size_t more = report.skipped.size() - 1;
        throw IoError(in + ": no hairstyle could be imported; " + reason + (more ? " (and " + std::to_string(more) + " more skipped)" : ""));
      }
      w.commit();
      spdlog::info("imported {} hairstyles, skipped {}; {} records in {}", report.imported.size(), report.skipped.size(), w.size(), out);
    } else if (*augment) {
      ConfigReader root = ConfigReader::from_file(augment_config);
      const AugmentConfig ac = read_augment_config(root.section("augment"));
      const HeadConfig hc = read_head_config(root.section("head"));
      root.finish();
      const Head h = load_configured_head(hc);
      const Augmenter augmenter(h, ac);
      const auto src_ptr = open_dataset(in);
      const Dataset& src = *src_ptr;
      DatasetWriter w(out, src.points());
      for (std::size_t i = 0; i < src.size(); ++i) w.copy_record(src, i, 0);
      GeneratorInfo g;
      g.kind = RecordKind::Augmented;
      g.config_yaml = root.resolved_yaml();
      g.head_obj = hc.obj;
      g.head_fingerprint = head_fingerprint(h);
      const std::int32_t gen = w.add_generator(g);
      using Variants = std::vector<std::pair<DatasetRecord, Strands>>;
      Progress progress("augment", static_cast<std::int64_t>(src.size()));
      parallel_ordered<Variants>(src.size(), worker_threads(common.threads), [&](std::size_t i) {
            const DatasetRecord& parent = src.record(i);
            const Strands strands = src.strands(i);
            const std::uint64_t seed = derive_seed(common.seed, "augment/record", i);
            Variants vs;
            for (int j = 0; j < variants; ++j) {
              Augmenter::Variant v = augmenter.apply(strands, parent.attributes, seed, static_cast<std::uint64_t>(j));
              vs.emplace_back(augmented_record(parent, i, gen, seed, static_cast<std::uint64_t>(j), v.attributes, captions_n), std::move(v.strands));
            }
            return vs;
          }, [&](std::size_t, Variants&& vs) {
            for (auto& [r, s] : vs) w.add(std::move(r), s);
            progress.tick();
          });
      progress.done();
      w.commit();
      spdlog::info("wrote {} records ({} inputs x {} variants + inputs) to {}", w.size(), src.size(), variants, out);
    } else if (*encode) {
      // Every regrown hairstyle is tens of MB; unmapping them let page faults take 40 % of the time.
      keep_freed_memory();
      const torch::Device device(select_device(common.device));
      StrandVAE vae = load_strand_vae(vae_path);
      vae->to(device);
      const Head h = load_configured_head(head_from(head_obj));
      const ScalpMap scalp = load_or_build_scalp_map(h.scalp, enc_resolution, head_fingerprint(h));
      Dataset dataset(enc_dataset);
      dataset.set_synth_source(make_synth_source(enc_dataset));
      EncodeOptions eo;
      eo.threads = common.threads;
      eo.batch = enc_batch;
      eo.fp16 = !enc_no_fp16;
      eo.out = enc_out.empty() ? latent_store_path(enc_dataset) : std::filesystem::path(enc_out);
      const EncodeReport r = encode_dataset(dataset, scalp, *vae, vae_path, eo, device);
      spdlog::info("encoded {} hairstyles, {} strands at T={} in {:.1f} s (encoder {:.0f} strands/s) -> {}", r.hairstyles, r.strands, enc_resolution,
                   r.total_seconds, static_cast<double>(r.strands) / std::max(r.encode_seconds, 1e-9), eo.out.string());
    } else if (*decode) {
      const torch::Device device(select_device(common.device));
      const LatentStore store(dec_store);
      StrandVAE vae = load_strand_vae(vae_path.empty() ? store.vae_file() : vae_path);
      vae->to(device);
      const Head h = load_configured_head(head_from(head_obj));
      const ScalpMap scalp = load_or_build_scalp_map(h.scalp, store.T(), head_fingerprint(h));
      const Strands s = decode_latent_map(*vae, scalp, store.map(dec_index), device);
      write_hair(out, s, wo);
      spdlog::info("decoded record {}: {} strands -> {}", dec_index, s.num_strands(), out);
    } else if (*stats) {
      const auto dp = open_dataset(in);
      const Dataset& d = *dp;
      print_stats(d);
      if (!plot_path.empty()) {
        std::vector<float> lengths;
        for (std::size_t i : spread_indices(d.size(), sample_n)) {
          const Strands s = d.strands(i);
          for (std::size_t k = 0; k < s.num_strands(); ++k) lengths.push_back(strand_length(s, k));
        }
        if (lengths.empty()) throw IoError(in + ": no strands to plot");
        write_png(plot_path, histogram_plot({{"strands", lengths}}, std::to_string(lengths.size()) + " strands of " +
                                                           std::to_string(std::min(sample_n, d.size())) + " hairstyles", "strand length (cm)", 100.f));
        spdlog::info("wrote strand-length histogram to {}", plot_path);
      }
    } else if (*sheet) {
      const auto dp = open_dataset(in);
      const Dataset& d = *dp;
      if (d.size() == 0) throw IoError(in + ": the dataset has no records");
      const Head h = load_configured_head(head_from(head_flag));
      const std::vector<std::size_t> idx = spread_indices(d.size(), sheet_n);
      std::vector<Image> cells(idx.size());
      std::vector<std::string> caps;
      parallel_ordered<Image>(idx.size(), worker_threads(common.threads),
                              [&](std::size_t k) { return render_cell(d.strands(idx[k]), h, 320); },
                              [&](std::size_t k, Image&& img) {
                                cells[k] = std::move(img);
                                caps.push_back(sheet_caption(idx[k], d.record(idx[k])));
                              });
      write_sheet(out, cells, caps);
    } else if (*import_ckpt) {
      CheckpointImportOptions o;
      o.use_ema = !ckpt_no_ema;
      if (ckpt_heads > 0) o.num_heads = ckpt_heads;
      o.embeddings = ckpt_embeddings;
      o.text_encoder = ckpt_text_encoder;
      o.vocab = ckpt_vocab;
      o.cfg_scale = ckpt_cfg;
      import_checkpoint_files(ckpt_unet, ckpt_prior, o, out);
    } else if (*vocab) {
      const Dataset d(in);
      std::vector<std::string> texts;
      for (std::size_t i = 0; i < d.size(); ++i)
        texts.insert(texts.end(), d.record(i).captions.begin(), d.record(i).captions.end());
      WordPieceTokenizer::write_vocab(texts, out, vocab_min_count);
      spdlog::info("wrote {} tokens ({} captions of {} records, --min-count {}) to {}", WordPieceTokenizer(out).size(),
                   texts.size(), d.size(), vocab_min_count, out);
    }
    return 0;
  });
}
