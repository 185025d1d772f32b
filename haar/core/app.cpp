#include "haar/core/app.h"

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "haar/core/activity.h"
#include "haar/core/error.h"
#include "haar/core/logging.h"
#include "haar/core/message.h"
#include "haar/core/runtime.h"

namespace haar {

CLI::Validator finite_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v)) return "'" + text + "' is not a finite number";
        return {};
      },
      "", "finite");
}
void add_training_options(CLI::App& app, TrainingFlags& f, const std::string& config_help, const std::string& out_help,
                          const std::string& data_help) {
  app.add_option("--config", f.config, config_help)->required();
  app.add_option("--out", f.out, out_help)->capture_default_str();
  app.add_option("--data", f.dataset, data_help);
  app.add_option("--steps", f.steps, "Overrides train.steps")->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000}));
  app.add_option("--time-limit", f.time_limit_minutes,
                 "Minutes of training after which the run ends at its next step, as if train.steps ended there (0 = none)")
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--set", f.set, "Override a config key, repeatable: --set data.batch_size=8 --set model.unet.model_channels=16");
  app.add_flag("--resume", f.resume, "Continue the run in --out from its newest checkpoint");
  app.add_option("--dist-timeout", f.dist_timeout_s,
                 "Data parallel (torchrun/SLURM environment): seconds a rank waits for the others before it stops, naming them")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e6));
}

ConfigReader read_training_config(const TrainingFlags& flags) {
  ConfigReader checked = ConfigReader::from_file(flags.config);  // the file's own errors first (duplicates, nulls)
  if (flags.set.empty()) return checked;
  std::ifstream in(flags.config);
  std::stringstream text;
  text << in.rdbuf();
  YAML::Node root = YAML::Load(text.str());
  for (const std::string& kv : flags.set) {
    const std::size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0 || kv.front() == '.' || kv[eq - 1] == '.')
      throw ConfigError("--set '" + kv + "': use KEY=VALUE with a dotted key, e.g. --set data.batch_size=8");
    YAML::Node node = root;
    std::size_t begin = 0;
    for (std::size_t dot; (dot = kv.find('.', begin)) < eq; begin = dot + 1) {
      const std::string part = kv.substr(begin, dot - begin);
      if (!node[part].IsMap()) node[part] = YAML::Node(YAML::NodeType::Map);
      node.reset(node[part]);  // rebinds; `node = node[part]` would overwrite the parent's value
    }
    YAML::Node value;
    try {
      value = YAML::Load(kv.substr(eq + 1));
    } catch (const YAML::Exception& e) {
      throw ConfigError("--set '" + kv + "': the value is not YAML (" + e.msg + ")");
    }
    node[kv.substr(begin, eq - begin)] = value;
  }
  YAML::Emitter out;
  out << root;
  return ConfigReader::from_string(out.c_str(), flags.config + " with --set");
}

void add_precision_option(CLI::App& app, std::string& precision) {
  app.add_option("--precision", precision,
                 "Inference precision of the U-Net and strand decoder: fp32 | bf16 (norms, softmax and sums stay fp32)")
      ->check(CLI::IsMember({"fp32", "bf16"}))
      ->capture_default_str();
}

namespace {

// A scale whose default is the model's own (model.yaml `sampling`), so the help shows no number.
CLI::Option* add_model_scale_option(CLI::App& app, const std::string& name, double& value, const std::string& help) {
  return app.add_option(name, value, help)->default_str("")->check(finite_number());
}

}  // namespace

CLI::Option* add_cfg_option(CLI::App& app, double& cfg) {
  return add_model_scale_option(app, "--cfg", cfg,
                                "Classifier-free guidance scale (1 = conditional, 0 = unconditional); default: the model's sampling.cfg_scale");
}

double resolve_cfg(const CLI::Option& flag, double given, double model_scale) {
  if (flag.count()) return given;
  spdlog::info("CFG {} (the model's sampling.cfg_scale)", model_scale);
  return model_scale;
}

void add_prior_options(CLI::App& app, PriorFlags& f) {
  f.scale_option = add_model_scale_option(app, "--prior-cfg", f.scale,
                                          "Guidance of the prior mean's class shift (models with model.prior); default: the model's sampling.prior_cfg_scale");
  f.sigma_min_option = add_model_scale_option(app, "--prior-sigma-min", f.sigma_min,
                                              "The prior mean's guidance acts only at σ >= this; default: the model's sampling.prior_sigma_min")
                           ->check(CLI::Range(0.0, 1e4));
}

PriorSampling resolve_prior_options(const PriorFlags& f, const PriorSampling& model, bool model_has_prior) {
  for (const CLI::Option* o : {f.scale_option, f.sigma_min_option})
    if (o->count() && !model_has_prior)
      throw ConfigError(o->get_name() + ": the model has no prior mean (model.prior); drop the flag or use a model trained with one");
  PriorSampling p;
  p.scale = f.scale_option->count() ? std::optional<double>(f.scale) : model.scale;
  if (!f.scale_option->count() && model.scale) spdlog::info("prior-mean CFG {} (the model's sampling.prior_cfg_scale)", *model.scale);
  p.sigma_min = f.sigma_min_option->count() ? f.sigma_min : model.sigma_min;
  return p;
}

void add_common_options(CLI::App& app, CommonOptions& o) {
  app.option_defaults()->always_capture_default();
  app.add_option("--device", o.device, "Compute device: auto|cpu|cuda|cuda:N")->capture_default_str();
  app.add_option("--threads", o.threads, "Intra-op CPU threads (0 = all cores, shared by the ranks of a data-parallel run on this machine)")->capture_default_str();
  app.add_option("--seed", o.seed, "Random seed (same seed, same result)")->capture_default_str();
  app.add_option("--log-level", o.log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("--log-file", o.log_file, "Also write the log to this file");
}

void apply_common_options(const CommonOptions& o) {
  init_logging(o.log_level, o.log_file);
  const std::string dev = select_device(o.device);
  const int threads = set_threads(o.threads);
  seed_everything(o.seed);
  spdlog::debug("LibTorch {} · device {} · {} thread(s) · seed {}", torch_version(), dev, threads, o.seed);
}

namespace {
std::string out_of_memory_message() {
  const std::string during = Activity::take_failed();
  return "out of memory" + (during.empty() ? std::string() : " while " + during) +
         "; the input or the configuration asks for more than this machine has";
}
}  // namespace

int exit_code_for_current_exception(std::string* message) {
  try {
    throw;
  } catch (const ConfigError& e) {
    *message = e.what();
    return 2;
  } catch (const IoError& e) {
    *message = e.what();
    return 3;
  } catch (const ShapeError& e) {
    *message = e.what();
    return 4;
  } catch (const DistributedError& e) {
    *message = e.what();
    return 5;
  } catch (const std::bad_alloc&) {
    *message = out_of_memory_message();
    return 1;
  } catch (const std::exception& e) {
    // LibTorch's allocators throw c10::Error ("DefaultCPUAllocator: can't allocate memory: ...").
    const bool oom = std::strstr(e.what(), "can't allocate memory") || std::strstr(e.what(), "CUDA out of memory");
    *message = oom ? out_of_memory_message() : first_line(e.what());
    return 1;
  } catch (...) {
    *message = "unknown error";
    return 1;
  }
}

int run_app(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  try {
    return body();
  } catch (...) {
    std::string msg;
    const int code = exit_code_for_current_exception(&msg);
    const std::string line = app.get_name() + ": error: " + msg;
    std::fprintf(stderr, "%s\n", line.c_str());
    log_error_to_file(line);
    return code;
  }
}

}  // namespace haar
