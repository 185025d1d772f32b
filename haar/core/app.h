#pragma once
// What every haar executable shares: the common flags (--device, --threads, --seed, --log-level,
// --log-file) and one entry point that turns exceptions into a one-line error and an exit code:
//   0 ok · 1 unexpected error · 2 bad config/flag · 3 unreadable/unwritable file · 4 bad shapes/data ·
//   5 another rank of a data-parallel run failed or stopped answering.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "haar/core/config.h"

namespace haar {

struct CommonOptions {
  std::string device = "auto";
  int threads = 0;  // 0 = all cores
  std::uint64_t seed = 0;
  std::string log_level = "info";
  std::string log_file;
};

void add_common_options(CLI::App& app, CommonOptions& opts);
// The flags every trainer shares: --config (required), --out (default: what `flags.out` holds), --data,
// --steps and --resume, with the given --help texts.
struct TrainingFlags {
  std::string config, out, dataset;
  std::int64_t steps = 0;
  double time_limit_minutes = 0;  // 0 = none
  double dist_timeout_s = 1800;   // data parallel: how long a rank waits for the others
  std::vector<std::string> set;   // --set KEY=VALUE overrides of the config
  bool resume = false;
};
// The training config of `flags.config` with its --set overrides applied (dotted keys, YAML values), as one
// ConfigReader whose resolved text records them. ConfigError for an override that is not KEY=VALUE.
ConfigReader read_training_config(const TrainingFlags& flags);
void add_training_options(CLI::App& app, TrainingFlags& flags, const std::string& config_help, const std::string& out_help,
                          const std::string& data_help);
// Refuses NaN and ±inf, which CLI::Range lets through (every comparison with NaN is false).
CLI::Validator finite_number();
// --precision fp32|bf16 of the tools that run the U-Net (unet.h Precision).
void add_precision_option(CLI::App& app, std::string& precision);
// --cfg of the tools that sample. Not given (count() == 0), it means the model's own scale
// (DiffusionModel::cfg_scale), so the help shows no number.
CLI::Option* add_cfg_option(CLI::App& app, double& cfg);
// The scale to sample with: the flag's value where given, else the model's (logged as such).
double resolve_cfg(const CLI::Option& flag, double given, double model_scale);
// --prior-cfg and --prior-sigma-min: the guidance on a prior mean (GenerateOptions::prior_cfg_scale and
// prior_sigma_min), resolved like --cfg from the model's sampling.prior_cfg_scale / prior_sigma_min; the
// scale is unset where neither gives one (no prior guidance). Given for a model without a prior mean,
// either is refused (ConfigError) rather than silently ignored.
struct PriorFlags {
  double scale = 1.0, sigma_min = 0.0;
  CLI::Option *scale_option = nullptr, *sigma_min_option = nullptr;  // set by add_prior_options
};
void add_prior_options(CLI::App& app, PriorFlags& flags);
struct PriorSampling {
  std::optional<double> scale;
  double sigma_min = 0.0;
};
// The model's own settings (DiffusionModel::prior_cfg_scale, prior_sigma_min).
PriorSampling resolve_prior_options(const PriorFlags& flags, const PriorSampling& model, bool model_has_prior);

// Sets up logging, threads and seed and validates the device; logs one line describing the runtime.
void apply_common_options(const CommonOptions& opts);

// Parses argv and runs `body`, mapping haar's exception types to exit codes.
int run_app(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

// Exit code for the exception currently being handled (used by run_app and tests).
int exit_code_for_current_exception(std::string* message);

}  // namespace haar
