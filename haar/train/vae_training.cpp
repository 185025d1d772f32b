#include "haar/train/vae_training.h"

#include <spdlog/spdlog.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "haar/core/atomic_file.h"
#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/data/dataset_synth.h"
#include "haar/data/strand_pool.h"
#include "haar/geometry/scalp.h"
#include "haar/render/contact_sheet.h"
#include "haar/render/strand_renderer.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

VaeDataConfig read_data_config(ConfigReader c) {
  VaeDataConfig d;
  d.dataset = c.get<std::string>("dataset");
  d.per_hairstyle = c.get_in_range("per_hairstyle", d.per_hairstyle, 1, 1 << 20);
  d.max_train_hairstyles = c.get_in_range("max_train_hairstyles", d.max_train_hairstyles, 0, 1 << 30);
  d.max_val_hairstyles = c.get_in_range("max_val_hairstyles", d.max_val_hairstyles, 0, 1 << 30);
  d.batch_size = c.get_in_range("batch_size", d.batch_size, 1, 1 << 20);
  c.finish();
  return d;
}

// Pools are cached in the run directory so a resumed run does not regrow every hairstyle. In a
// data-parallel run rank 0 builds it and the others read it (or, without a shared filesystem, build the
// same pool themselves: it is a function of the seed).
StrandPool cached_pool(const fs::path& file, const std::function<StrandPool()>& build, ProcessGroup* group) {
  const auto load = [&]() -> std::optional<StrandPool> {
    if (!fs::exists(file)) return std::nullopt;
    std::vector<torch::Tensor> t;
    torch::load(t, file.string());
    if (t.size() == 3) return StrandPool{t[0], t[1], t[2]};
    throw IoError(file.string() + ": not a strand pool cache; delete it to rebuild");
  };
  const bool main = !group || group->is_main();
  std::optional<StrandPool> p = main ? load() : std::nullopt;
  if (main && !p) {
    p = build();
    write_path_atomic(file, [&](const fs::path& tmp) { torch::save(std::vector<torch::Tensor>{p->strands, p->texture, p->hairstyle}, tmp.string()); });
  }
  if (group) group->barrier("waiting for rank 0's strand pool");
  if (!main) p = load();
  return p ? *p : build();
}

ErrorTable reconstruction_errors(StrandVAEImpl& vae, const StrandPool& pool, torch::Device device) {
  torch::NoGradGuard no_grad;
  constexpr std::int64_t kChunk = 4096;
  std::vector<torch::Tensor> errs;
  for (std::int64_t s = 0; s < pool.size(); s += kChunk) {
    const torch::Tensor x = pool.strands.slice(0, s, std::min(pool.size(), s + kChunk)).to(device);
    const auto mu = vae.encode(x).first;
    errs.push_back((vae.decode(mu) - x).norm(2, 2).slice(1, 1).cpu() * 1000.0);  // [B, P-1] mm
  }
  const torch::Tensor err = torch::cat(errs);
  ErrorTable table;
  const auto add = [&](const std::string& name, const torch::Tensor& rows) {
    if (rows.size(0) == 0) return;
    const torch::Tensor flat = rows.flatten();
    ReconstructionError e;
    e.mean_mm = flat.mean().item<double>();
    e.p95_mm = std::get<0>(flat.sort()).index({static_cast<std::int64_t>(0.95 * static_cast<double>(flat.size(0) - 1))}).item<double>();
    e.strands = rows.size(0);
    table[name] = e;
  };
  add("all", err);
  for (Texture t : all_textures()) add(to_string(t), err.index({pool.texture == static_cast<std::int64_t>(t)}));
  return table;
}

std::map<std::string, double> flat_metrics(const ErrorTable& table) {
  std::map<std::string, double> m;
  for (const auto& [name, e] : table) {
    m[name + "_mean_mm"] = e.mean_mm;
    m[name + "_p95_mm"] = e.p95_mm;
  }
  return m;
}

// Originals and reconstructions of a few held-out strands side by side, laid out in a row.
Image preview_image(StrandVAEImpl& vae, const StrandPool& pool, torch::Device device, std::int64_t step) {
  torch::NoGradGuard no_grad;
  const std::int64_t n = std::min<std::int64_t>(12, pool.size());
  const torch::Tensor idx = torch::linspace(0, static_cast<double>(pool.size() - 1), n).to(torch::kLong);
  const torch::Tensor x = pool.strands.index_select(0, idx);
  const torch::Tensor y = vae.decode(vae.encode(x.to(device)).first).cpu();
  // Side by side without overlap: one slot per strand as wide as the widest original.
  const torch::Tensor xs = x.select(2, 0);
  const double spacing = 1.1 * (std::get<0>(xs.max(1)) - std::get<0>(xs.min(1))).max().item<double>() + 0.01;
  const auto layout = [&](const torch::Tensor& s) {
    // Local frame: n (z) is the scalp normal; show it as "up", strands spaced along x.
    torch::Tensor w = torch::stack({s.select(2, 0), s.select(2, 2), s.select(2, 1)}, 2).contiguous();
    w.select(2, 0) += torch::arange(n, torch::kFloat).unsqueeze(1) * spacing;
    Strands out;
    for (std::int64_t i = 0; i < n; ++i) out.add_strand(w[i].data_ptr<float>(), static_cast<std::size_t>(w.size(1)));
    return out;
  };
  RenderOptions o;
  o.width = 1024;
  o.height = 384;
  o.draw_head = false;
  o.line_width = 2.f;
  o.hair_opacity = 1.f;
  const Strands a = layout(x), b = layout(y);
  Eigen::AlignedBox3f box = scene_bounds(a, nullptr);
  box.extend(scene_bounds(b, nullptr));
  o.frame_box = box;
  const Image original = render_hair(a, nullptr, o);
  o.hair_color = Eigen::Vector3f(0.15f, 0.35f, 0.75f);
  const Image recon = render_hair(b, nullptr, o);
  SheetOptions so;
  so.columns = 1;
  return contact_sheet({original, recon}, {"held-out strands", "reconstructions, step " + std::to_string(step)}, so);
}

void write_report(const fs::path& run_dir, const ErrorTable& table, const VaeTrainingConfig& c, std::int64_t step) {
  nlohmann::json j;
  j["step"] = step;
  j["dataset"] = c.data.dataset;
  j["model"] = {{"encoder", c.model.encoder}, {"decoder", c.model.decoder}, {"latent", c.model.latent}};
  for (const auto& [name, e] : table) j["errors_mm"][name] = {{"mean", e.mean_mm}, {"p95", e.p95_mm}, {"strands", e.strands}};
  write_file_atomic(run_dir / "report.json", [&](std::ostream& out) { out << j.dump(2) << '\n'; }, false);
  write_file_atomic(run_dir / "report.md", [&](std::ostream& out) {
    out << "# Strand VAE reconstruction on held-out hairstyles\n\n"
        << "Model " << c.model.encoder << " + " << c.model.decoder << ", step " << step << ", dataset `" << c.data.dataset
        << "` (val split). Point error of decode(μ), all points but the root.\n\n"
        << "| texture | strands | mean (mm) | p95 (mm) |\n| --- | --- | --- | --- |\n";
    for (const auto& [name, e] : table)
      out << "| " << name << " | " << e.strands << " | " << fmt::format("{:.3f}", e.mean_mm) << " | "
          << fmt::format("{:.3f}", e.p95_mm) << " |\n";
  }, false);
}

}  // namespace

VaeTrainingConfig read_vae_training_config(ConfigReader& root) {
  VaeTrainingConfig c;
  c.data = read_data_config(root.section("data", true));
  c.model = read_strand_vae_options(root.section("model"));
  c.loss = read_strand_loss_weights(root.section("loss"));
  c.train = read_train_config(root.section("train"));
  c.head = read_head_config(root.section("head"));
  root.finish();
  if (c.model.encoder == "pca" && (root.has("loss") || root.has("train")))
    spdlog::warn("{}: a pca codec is fitted in closed form; of loss: and train: only train.seed (the strand pool) is used", root.source());
  c.resolved_yaml = root.resolved_yaml();
  return c;
}

bool train_vae(const VaeTrainingConfig& c, const fs::path& run_dir, bool resume, torch::Device device, int threads) {
  const std::string fingerprint = c.resolved_yaml + "\ndata " + c.data.dataset + "\nsteps " + std::to_string(c.train.steps) + "\nseed " +
                                  std::to_string(c.train.seed) + "\nout " + run_dir.string();
  const bool pca_fit = c.model.encoder == "pca";  // closed form, on rank 0 alone; no batch to split
  const std::shared_ptr<ProcessGroup> group = join_training_group(c.train, device, fingerprint, pca_fit ? 0 : c.data.batch_size, "data.batch_size");
  refuse_existing_run(run_dir, resume);

  const Head head = load_configured_head(c.head);
  const ScalpMap scalp = load_or_build_scalp_map(head.scalp, c.head.scalp_resolution, head_fingerprint(head),
                                                 c.head.cache_dir.empty() ? default_cache_dir() : fs::path(c.head.cache_dir));
  Dataset dataset(c.data.dataset);
  dataset.set_synth_source(make_synth_source(c.data.dataset));
  if (dataset.points() != c.model.points)
    throw ConfigError(c.data.dataset + " has " + std::to_string(dataset.points()) + " points per strand but model.points is " +
                      std::to_string(c.model.points));
  start_run_dir(run_dir, c.resolved_yaml, group.get());
  StrandPoolOptions po;
  po.per_hairstyle = c.data.per_hairstyle;
  po.threads = threads;
  po.max_hairstyles = c.data.max_train_hairstyles;
  const StrandPool train = cached_pool(run_dir / "pool_train.pt", [&] { return build_strand_pool(dataset, scalp, Split::Train, po, c.train.seed); }, group.get());
  po.max_hairstyles = c.data.max_val_hairstyles;
  const StrandPool val = cached_pool(run_dir / "pool_val.pt", [&] { return build_strand_pool(dataset, scalp, Split::Val, po, c.train.seed); }, group.get());
  spdlog::info("strands: {} for training, {} held out (from unseen hairstyles)", train.size(), val.size());

  const auto finish = [&](StrandVAE& final_model, std::int64_t step) {
    final_model->eval();
    save_strand_vae(run_dir / "vae.safetensors", final_model);
    write_png(run_dir / "preview.png", preview_image(*final_model, val, device, step));
    const ErrorTable table = reconstruction_errors(*final_model, val, device);
    write_report(run_dir, table, c, step);
    for (const auto& [name, e] : table)
      spdlog::info("held-out {:>9}: mean {:.3f} mm, p95 {:.3f} mm ({} strands)", name, e.mean_mm, e.p95_mm, e.strands);
    spdlog::info("model {} · report {}", (run_dir / "vae.safetensors").string(), (run_dir / "report.md").string());
    return true;
  };
  if (pca_fit) {
    // A linear basis has a closed-form fit: no optimiser, steps or checkpoints.
    if (group && !group->is_main()) return true;
    StrandVAE pca(c.model);
    const double kept = pca->fit_pca(train.strands);
    pca->to(device);
    spdlog::info("pca: {} directions fitted to {} strands keep {:.3f} % of their variance", c.model.latent, train.size(), 100.0 * kept);
    return finish(pca, 0);
  }

  Trainer trainer([&] { return std::static_pointer_cast<torch::nn::Module>(StrandVAE(c.model).ptr()); }, c.train, run_dir, device, group);
  trainer.set_run_info(c.resolved_yaml);
  if (resume && !trainer.resume()) spdlog::info("no checkpoint in {}; starting a new run", run_dir.string());
  auto* model = dynamic_cast<StrandVAEImpl*>(&trainer.model());
  auto* ema = dynamic_cast<StrandVAEImpl*>(&trainer.ema());
  const torch::Tensor train_strands = train.strands.to(device);
  const double scale = c.model.input_scale;

  trainer.set_validation([&](torch::nn::Module&, std::int64_t) { return flat_metrics(reconstruction_errors(*ema, val, device)); });
  trainer.set_preview([&](torch::nn::Module&, std::int64_t step) {
    write_png(run_dir / "preview.png", preview_image(*ema, val, device, step));
    return std::map<std::string, double>{};
  });
  const bool finished = trainer.run([&](std::int64_t step, int) {
    // The trainer seeded LibTorch for this step, so the global batch is a function of (seed, step); this
    // rank computes its shard of it.
    const std::int64_t B = c.data.batch_size;
    const torch::Tensor idx = torch::randint(train.size(), {B}, torch::TensorOptions().dtype(torch::kLong)).to(device);
    const torch::Tensor noise = torch::randn({B, c.model.latent}, torch::TensorOptions().device(device));
    const auto rows = trainer.shard(B);
    const torch::Tensor x = train_strands.index_select(0, idx.index({rows}));
    const StrandVAEOutput out = model->forward(x, noise.index({rows}));
    return strand_vae_loss(out.recon * scale, x * scale, out.mu, out.logvar, c.loss, step);
  });
  if (!finished) return false;
  if (!trainer.is_main()) return true;  // rank 0 writes the model and its report
  StrandVAE final_model(std::dynamic_pointer_cast<StrandVAEImpl>(trainer.ema_ptr()));
  return finish(final_model, trainer.step());
}

}  // namespace haar
