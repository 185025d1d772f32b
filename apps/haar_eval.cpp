// haar_eval: distribution metrics, prompt faithfulness and physical plausibility of a trained model.
#include <spdlog/spdlog.h>

#include "haar/core/app.h"
#include "haar/core/error.h"
#include "haar/core/paths.h"
#include "haar/core/runtime.h"
#include "haar/data/dataset.h"
#include "haar/data/dataset_synth.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/eval/evaluation.h"
#include "haar/text/prompt_file.h"

namespace fs = std::filesystem;
using namespace haar;

int main(int argc, char** argv) {
  CLI::App app{"haar_eval: evaluate a diffusion model against held-out hairstyles (report.json + report.md with plots)"};
  CommonOptions common;
  add_common_options(app, common);
  std::string model_dir = (data_dir() / "models" / "default").string(), data, out = "out/eval", sampler = "euler_a";
  std::vector<std::string> prompt_files;
  EvalOptions o;
  app.add_option("--model", model_dir, "Model directory")->capture_default_str();
  app.add_option("--data", data, "Dataset (.h5) whose val split is the reference set")->required();
  app.add_option("--prompts", prompt_files, "Extra prompts to score (one per line); several files are also scored each on its own");
  app.add_option("-o,--out", out, "Report directory")->capture_default_str();
  app.add_option("--reference", o.reference, "Held-out hairstyles compared (= generated samples)")
      ->capture_default_str()
      ->check(CLI::Range(2, 100000));
  app.add_option("--faithfulness-prompts", o.prompts,
                 "Held-out-phrasing prompts, each also scored on the held-out hairstyle it describes (the report's ceiling columns)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  app.add_option("--per-prompt", o.per_prompt, "Samples per prompt (K)")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--strands", o.dense_strands, "Dense strands per generated hairstyle")->capture_default_str()->check(CLI::Range(100, 262144));
  app.add_option("--steps", o.sampling.steps, "Sampling steps")->capture_default_str()->check(CLI::Range(1, 1000));
  CLI::Option* cfg_opt = add_cfg_option(app, o.sampling.cfg_scale);
  PriorFlags prior_flags;
  add_prior_options(app, prior_flags);
  app.add_option("--sampler", sampler, "euler_a | euler | heun | dpmpp_2m")->capture_default_str();
  std::string precision = "fp32";
  add_precision_option(app, precision);
  app.add_option("--candidates", o.candidates, "Best of N per sample, as haar_sample --candidates (1 = the model alone)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  app.add_option("--batch", o.sampling.batch, "Samples denoised together")->capture_default_str()->check(CLI::Range(1, 1024));
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    keep_freed_memory();
    o.sampling.sampler.sampler = sampler_from_string(sampler);
    o.sampling.seed = common.seed;
    for (const std::string& file : prompt_files)
      for (std::string& p : read_prompt_file(file)) {
        o.user_prompts.push_back(std::move(p));
        o.user_prompt_sets.push_back(std::filesystem::path(file).filename().string());
      }
    Dataset dataset(data);
    dataset.set_synth_source(make_synth_source(data));
    const torch::Device device(select_device(common.device));
    DiffusionModel model(model_dir, device);
    model.set_precision(precision_from_string(precision));
    o.sampling.cfg_scale = resolve_cfg(*cfg_opt, o.sampling.cfg_scale, model.cfg_scale());
    const PriorSampling prior = resolve_prior_options(prior_flags, {model.prior_cfg_scale(), model.prior_sigma_min()},
                                                      static_cast<bool>(model.net()->prior));
    o.sampling.prior_cfg_scale = prior.scale;
    o.sampling.prior_sigma_min = prior.sigma_min;
    run_evaluation(model, dataset, o, out);
    spdlog::info("report {}", (fs::path(out) / "report.md").string());
    return 0;
  });
}
