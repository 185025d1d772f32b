#include "haar/api/generator.h"

#include <fmt/format.h>
#include <cstdlib>
#include <torch/torch.h>

#include "haar/api/api_guard.h"
#include "haar/api/hairstyle_data.h"
#include "haar/core/paths.h"
#include "haar/core/precision.h"
#include "haar/core/rng.h"
#include "haar/core/runtime.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/diffusion/generate.h"
#include "haar/diffusion/upsample.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/mesh_query.h"
#include "haar/text/precomputed_embeddings.h"

namespace fs = std::filesystem;

namespace haar {

struct Generator::Impl {
  torch::Device device;
  DiffusionModel model;
  std::shared_ptr<const Head> head;
  ScalpMap guides;
  std::unique_ptr<HeadSdf> sdf;  // built on the first sample that pushes points out of the head

  Impl(const GeneratorOptions& o, const fs::path& data)
      : device(select_device(o.device)),
        model(o.model_dir.empty() ? data / "models" / "default" : o.model_dir, device),
        head(std::make_shared<const Head>(load_head(o, data))),
        guides(guide_scalp(*head, model.config().guide_resolution)) {
    model.set_precision(precision_from_string(o.precision));
  }

  static Head load_head(const GeneratorOptions& o, const fs::path& data) {
    HeadConfig c;
    c.obj = (o.head_obj.empty() ? data / "head" / "default_head.obj" : o.head_obj).string();
    return load_configured_head(c);
  }

  // Samples i = 0..n−1 draw noise stream i and the upsampling seed of it, as haar_sample numbers them.
  std::vector<Hairstyle> run(const TextCondition& c, const std::string& label, int n, const SampleOptions& so) {
    if (n < 1 || n > 10000) throw ConfigError("Generator::sample: n = " + std::to_string(n) + " is outside [1, 10000]");
    if (so.steps < 1 || so.steps > 1000) throw ConfigError("SampleOptions::steps " + std::to_string(so.steps) + " is outside [1, 1000]");
    if (so.strands < 0 || so.strands > 262144)
      throw ConfigError("SampleOptions::strands " + std::to_string(so.strands) + " is outside [0, 262144]");
    GenerateOptions g;
    g.steps = so.steps;
    g.sampler.sampler = sampler_from_string(so.sampler);
    g.cfg_scale = so.cfg_scale.value_or(model.cfg_scale());
    g.prior_cfg_scale = model.net()->prior ? model.prior_cfg_scale() : std::nullopt;
    g.prior_sigma_min = model.prior_sigma_min();
    g.seed = so.seed;
    std::vector<std::uint64_t> noise_ids;
    for (int i = 0; i < n; ++i) noise_ids.push_back(static_cast<std::uint64_t>(i));
    const torch::Tensor z = sample_latents(*model.net(), concat_conditions(std::vector<TextCondition>(static_cast<std::size_t>(n), c)), noise_ids, g);

    const ScalpMap target = so.strands > 0 ? load_or_build_scalp_map(head->scalp, resolution_for_strands(head->scalp, so.strands), head_fingerprint(*head))
                                           : ScalpMap{};
    if (so.collide && !sdf) sdf = std::make_unique<HeadSdf>(load_or_build_head_sdf(head->mesh));
    std::vector<Hairstyle> out;
    for (int i = 0; i < n; ++i) {
      UpsampleOptions uo;
      uo.seed = derive_seed(so.seed, "upsample", noise_ids[static_cast<std::size_t>(i)]);
      auto d = std::make_shared<HairstyleData>();
      d->hair = decode_hairstyle(model, z[i], guides, target, uo, so.strands, so.collide ? sdf.get() : nullptr);
      d->head = head;
      d->prompt = label;
      d->seed = so.seed;
      d->metadata = {{"prompt", label}, {"seed", std::to_string(so.seed)}, {"cfg", fmt::format("{}", g.cfg_scale)}, {"sample", std::to_string(i)}};
      out.push_back(Hairstyle(std::move(d)));
    }
    return out;
  }
};

Generator::Generator(const GeneratorOptions& o, const fs::path& installed_data) {
  api_guard([&] {
    set_threads(o.threads);
    fs::path data = o.data_dir;
    const char* env = std::getenv("HAAR_DATA_DIR");
    if (data.empty()) data = env && *env ? fs::path(env) : !installed_data.empty() && fs::is_directory(installed_data) ? installed_data : data_dir();
    impl_ = std::make_unique<Impl>(o, data);
  });
}

Generator::Impl& Generator::impl() const {
  if (!impl_) throw Error("this haar::Generator was moved from; use the one it was moved to");
  return *impl_;
}
Generator::~Generator() = default;
Generator::Generator(Generator&&) noexcept = default;
Generator& Generator::operator=(Generator&&) noexcept = default;

std::vector<Hairstyle> Generator::sample(const std::string& prompt, int n, const SampleOptions& o) {
  return api_guard([&] {
    return impl().run(impl().model.encode({prompt}), prompt, n, o);
  });
}

std::vector<Hairstyle> Generator::sample_condition(const fs::path& file, int n, const SampleOptions& o) {
  return api_guard([&] {
    Impl& g = impl();
    const TextCondition c = load_condition_file(file).to(g.device);
    if (c.dim() != g.model.context_dim())
      throw ConfigError(file.string() + ": " + std::to_string(c.dim()) + "-d condition, the model wants " + std::to_string(g.model.context_dim()));
    const auto prior_scale = g.model.net()->prior ? g.model.prior_cfg_scale() : std::nullopt;
    if (g.model.config().prior.own_text && prior_scale && *prior_scale != 0)
      throw ConfigError(file.string() + ": a condition file holds the U-Net's encoding only, and this model's prior mean reads its own text encoder; "
                                        "sample it from a prompt");
    return g.run(c, file.stem().string(), n, o);
  });
}

std::string Generator::device() const {
  return api_guard([&] { return impl().device.str(); });
}
std::int64_t Generator::context_dim() const {
  return api_guard([&] { return impl().model.context_dim(); });
}

}  // namespace haar
