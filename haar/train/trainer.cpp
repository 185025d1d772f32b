#include "haar/train/trainer.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "haar/core/atomic_file.h"
#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/logging.h"
#include "haar/core/progress.h"
#include "haar/core/rng.h"
#include "haar/core/runtime.h"
#include "haar/core/safetensors.h"
#include "haar/core/torch_compat.h"
#include "haar/models/module_state.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

std::atomic<int> g_signal{0};

extern "C" void on_stop_signal(int sig) { g_signal.store(sig); }

// Installs SIGINT/SIGTERM handlers for the lifetime of a run and restores the previous ones after.
class StopSignals {
 public:
  StopSignals() {
    g_signal.store(0);
    prev_int_ = std::signal(SIGINT, on_stop_signal);
    prev_term_ = std::signal(SIGTERM, on_stop_signal);
  }
  ~StopSignals() {
    std::signal(SIGINT, prev_int_);
    std::signal(SIGTERM, prev_term_);
  }
  bool stopped() const { return g_signal.load() != 0; }

 private:
  void (*prev_int_)(int);
  void (*prev_term_)(int);
};

constexpr const char* kCheckpointDir = "checkpoints";
constexpr const char* kStepPrefix = "step-";

std::string step_name(std::int64_t step) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s%09lld", kStepPrefix, static_cast<long long>(step));
  return buf;
}

void set_lr(torch::optim::Optimizer& opt, double lr) {
  for (auto& group : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
}

}  // namespace

TrainConfig read_train_config(ConfigReader c) {
  TrainConfig t;
  t.steps = c.get_in_range<std::int64_t>("steps", t.steps, 1, std::int64_t{1} << 40);
  t.grad_accumulation = c.get_in_range("grad_accumulation", t.grad_accumulation, 1, 4096);
  t.lr = c.get_in_range("lr", t.lr, 0.0, 10.0);
  t.beta1 = c.get_in_range("beta1", t.beta1, 0.0, 0.999999);
  t.beta2 = c.get_in_range("beta2", t.beta2, 0.0, 0.999999);
  t.eps = c.get_in_range("eps", t.eps, 0.0, 1.0);
  t.weight_decay = c.get_in_range("weight_decay", t.weight_decay, 0.0, 10.0);
  t.grad_clip = c.get_in_range("grad_clip", t.grad_clip, 0.0, 1e9);
  {
    ConfigReader s = c.section("lr_schedule");
    t.lr_schedule.inv_gamma = s.get_in_range("inv_gamma", t.lr_schedule.inv_gamma, 1e-9, 1e18);
    t.lr_schedule.power = s.get_in_range("power", t.lr_schedule.power, 0.0, 100.0);
    t.lr_schedule.warmup = s.get_in_range("warmup", t.lr_schedule.warmup, 0.0, 0.999999999);
    t.lr_schedule.min_lr = s.get_in_range("min_lr", t.lr_schedule.min_lr, 0.0, 10.0);
    s.finish();
  }
  {
    ConfigReader s = c.section("ema");
    t.ema.inv_gamma = s.get_in_range("inv_gamma", t.ema.inv_gamma, 1e-9, 1e18);
    t.ema.power = s.get_in_range("power", t.ema.power, 0.0, 100.0);
    t.ema.min_value = s.get_in_range("min", t.ema.min_value, 0.0, 1.0);
    t.ema.max_value = s.get_in_range("max", t.ema.max_value, 0.0, 1.0);
    t.ema.start_at = s.get_in_range<std::int64_t>("start_at", t.ema.start_at, 0, std::int64_t{1} << 40);
    s.finish();
  }
  t.log_every = c.get_in_range<std::int64_t>("log_every", t.log_every, 1, std::int64_t{1} << 40);
  t.checkpoint_every = c.get_in_range<std::int64_t>("checkpoint_every", t.checkpoint_every, 1, std::int64_t{1} << 40);
  t.keep_checkpoints = c.get_in_range("keep_checkpoints", t.keep_checkpoints, 1, 1000);
  t.validate_every = c.get_in_range<std::int64_t>("validate_every", t.validate_every, 0, std::int64_t{1} << 40);
  t.preview_every = c.get_in_range<std::int64_t>("preview_every", t.preview_every, 0, std::int64_t{1} << 40);
  t.precision = precision_from_string(c.get_choice("precision", "fp32", {"fp32", "bf16"}));
  t.bucket_mb = c.get_in_range("bucket_mb", t.bucket_mb, 0.001, 4096.0);
  c.finish();
  return t;
}

void refuse_existing_run(const fs::path& run_dir, bool resume) {
  if (!resume && fs::exists(run_dir / "checkpoints") && !fs::is_empty(run_dir / "checkpoints"))
    throw ConfigError(run_dir.string() + " already holds a run; pass --resume to continue it or choose another --out");
}

void start_run_dir(const fs::path& run_dir, const std::string& resolved_yaml, ProcessGroup* group) {
  if (!group || group->is_main()) {
    fs::create_directories(run_dir);
    write_file_atomic(run_dir / "config.yaml", [&](std::ostream& out) { out << resolved_yaml << '\n'; }, false);
  }
  if (group) group->barrier("waiting for rank 0 to create the run directory");
  fs::create_directories(run_dir);  // a rank on another machine without a shared filesystem
}

std::shared_ptr<ProcessGroup> join_training_group(const TrainConfig& config, torch::Device& device, const std::string& fingerprint,
                                                  std::int64_t global_batch, const std::string& batch_key) {
  const std::optional<LaunchEnvironment> env = launch_environment();
  if (!env) return nullptr;
  set_log_rank(env->rank);
  if (device.is_cuda() && !device.has_index()) {
    const int visible = static_cast<int>(torch::cuda::device_count());
    if (env->local_rank >= visible)
      throw ConfigError("rank " + std::to_string(env->rank) + ": LOCAL_RANK " + std::to_string(env->local_rank) + " has no GPU (" +
                        std::to_string(visible) + " visible); start at most one rank per GPU on each machine");
    device = torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(env->local_rank));
  }
  if (global_batch % env->world_size != 0)
    throw ConfigError(batch_key + " " + std::to_string(global_batch) + " does not split evenly over " + std::to_string(env->world_size) +
                      " ranks; choose a multiple of the world size (the batch is the global one, shared by all ranks)");
  const auto timeout = std::chrono::milliseconds(static_cast<std::int64_t>(config.dist_timeout_s * 1000.0));
  return std::make_shared<ProcessGroup>(*env, device, timeout, fingerprint);
}

Trainer::Trainer(const ModelFactory& make_model, const TrainConfig& config, const fs::path& run_dir,
                 torch::Device device, std::shared_ptr<ProcessGroup> group)
    : config_(config), run_dir_(run_dir), device_(device), group_(std::move(group)) {
  // Both copies start from the same seeded initialisation.
  torch::manual_seed(derive_seed(config.seed, "train/init"));
  model_ = make_model();
  // Training holds float32 copies of the weights: the model and its EMA, and for trainable ones their
  // gradients and AdamW's two moments. Refused before the EMA and the optimizer are allocated. (Host
  // memory; on CUDA the card's allocator reports what does not fit.)
  std::int64_t parameters = 0, trainable = 0;
  for (const auto& p : model_->parameters(true)) {
    parameters += p.numel();
    if (p.requires_grad()) trainable += p.numel();
  }
  const double bytes = 4.0 * (2.0 * static_cast<double>(parameters) + 3.0 * static_cast<double>(trainable));
  const double limit = static_cast<double>(memory_limit_bytes());
  if (device_.is_cpu() && bytes > limit)
    throw ConfigError("model: " + std::to_string(parameters) + " parameters need " + format_bytes(bytes) +
                      " to train (weights, EMA, gradients, AdamW moments), more than the " + format_bytes(limit) +
                      " of memory this process may use; make the model smaller");
  ema_ = make_model();
  model_->to(device_);
  ema_->to(device_);
  {
    torch::NoGradGuard no_grad;
    auto src = model_->parameters(true);
    auto dst = ema_->parameters(true);
    for (std::size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
    for (auto& p : ema_->parameters(true)) p.requires_grad_(false);
  }
  ema_->eval();
  torch::optim::AdamWOptions opts(config.lr);
  opts.betas({config.beta1, config.beta2}).eps(config.eps).weight_decay(config.weight_decay);
  optimizer_ = std::make_unique<torch::optim::AdamW>(model_->parameters(true), opts);
  if (is_main()) fs::create_directories(run_dir_ / kCheckpointDir);
  if (group_) {
    synchronise_ranks();
    buckets_ = std::make_unique<GradientBuckets>(model_->parameters(true), *group_,
                                                 static_cast<std::int64_t>(config_.bucket_mb * 1024.0 * 1024.0));
    spdlog::info("data parallel over {} ranks ({}): {} gradient buckets of up to {:g} MB", group_->size(), group_->backend_name(),
                 buckets_->size(), config_.bucket_mb);
  }
}

Trainer::~Trainer() = default;

torch::indexing::Slice Trainer::shard(std::int64_t global) const {
  if (!group_) return torch::indexing::Slice(0, global);
  const std::int64_t n = group_->size(), r = group_->rank();
  if (global % n != 0)
    throw ShapeError("training: a batch of " + std::to_string(global) + " does not split over " + std::to_string(n) + " ranks");
  return torch::indexing::Slice(global / n * r, global / n * (r + 1));
}

namespace {
// Parameters and buffers of a module, in registration order.
std::vector<torch::Tensor> state_tensors(torch::nn::Module& m) {
  std::vector<torch::Tensor> out = m.parameters(true);
  for (const auto& b : m.buffers(true)) out.push_back(b);
  return out;
}
}  // namespace

void Trainer::synchronise_ranks() {
  torch::NoGradGuard no_grad;
  torch::Tensor steps = torch::tensor({step_, -step_}, torch::kLong).to(device_);
  group_->all_reduce(steps, Reduction::Max, "the resume check");
  const std::int64_t latest = steps[0].item<std::int64_t>(), earliest = -steps[1].item<std::int64_t>();
  if (latest != earliest)
    throw DistributedError("rank " + std::to_string(group_->rank()) + ": the ranks start at different steps (" + std::to_string(earliest) + " to " +
                           std::to_string(latest) + ", here " + std::to_string(step_) + "); every rank must read " + run_dir_.string() +
                           ": put --out on a filesystem all machines share");
  for (torch::nn::Module* m : {model_.get(), ema_.get()})
    for (torch::Tensor t : state_tensors(*m)) {
      torch::Tensor data = t.detach();
      group_->broadcast(data, "the broadcast of rank 0's parameters");
    }
  torch::Tensor updates = torch::tensor({ema_updates_}, torch::kLong).to(device_);
  group_->broadcast(updates, "the broadcast of rank 0's parameters");
  ema_updates_ = updates.item<std::int64_t>();
  group_->set_step(step_);
}

void Trainer::reduce_metrics(std::map<std::string, double>& logged) {
  std::vector<double> values;
  for (const auto& kv : logged) values.push_back(kv.second);
  torch::Tensor t = torch::tensor(values, torch::kDouble).to(device_);
  group_->all_reduce(t, Reduction::Sum, "the loss all-reduce");
  t = t.cpu().contiguous() / static_cast<double>(group_->size());
  const double* mean = t.data_ptr<double>();
  std::size_t i = 0;
  for (auto& kv : logged) kv.second = mean[i++];
}

std::pair<bool, bool> Trainer::any_rank(bool a, bool b) {
  if (!group_) return {a, b};
  torch::Tensor t = torch::tensor({a ? 1L : 0L, b ? 1L : 0L}, torch::kLong).to(device_);
  group_->all_reduce(t, Reduction::Max, "the stop check");
  t = t.cpu();
  return {t[0].item<std::int64_t>() != 0, t[1].item<std::int64_t>() != 0};
}

std::vector<fs::path> Trainer::checkpoints() const {
  std::vector<fs::path> out;
  const fs::path dir = run_dir_ / kCheckpointDir;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    // Complete checkpoints only: a temporary directory never has the final name.
    if (e.is_directory() && name.rfind(kStepPrefix, 0) == 0 && name.find('.') == std::string::npos &&
        fs::exists(e.path() / "trainer.json"))
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

void Trainer::remove_stale_temporaries() const {
  // A kill during save_checkpoint leaves step-N.tmp.PID behind; one whose process is gone is never completed.
  const fs::path dir = run_dir_ / kCheckpointDir;
  if (!fs::is_directory(dir)) return;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    const std::size_t at = name.find(".tmp.");
    if (name.rfind(kStepPrefix, 0) != 0 || at == std::string::npos) continue;
    const std::string pid_text = name.substr(at + 5);
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(pid_text);
    if (pid == static_cast<long>(::getpid()) || (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM)) continue;  // still alive
    std::error_code ec;
    fs::remove_all(e.path(), ec);
    if (!ec) spdlog::info("removed {}, a checkpoint its killed run never finished", e.path().string());
  }
}

fs::path Trainer::save_checkpoint() {
  const fs::path dir = run_dir_ / kCheckpointDir;
  const fs::path target = dir / step_name(step_);
  std::vector<torch::Tensor> state = state_tensors(*model_);
  for (const auto& t : state_tensors(*ema_)) state.push_back(t);
  const std::int64_t checksum = tensor_checksum(state);
  if (group_) {
    torch::Tensor sums = torch::tensor({checksum, -checksum}, torch::kLong).to(device_);
    group_->all_reduce(sums, Reduction::Max, "the parameter check");
    if (sums[0].item<std::int64_t>() != -sums[1].item<std::int64_t>())
      throw DistributedError("rank " + std::to_string(group_->rank()) + ": the ranks' parameters differ at step " + std::to_string(step_) +
                             " (checksum here " + std::to_string(checksum) + "); data parallelism broke: report it with the config");
    if (!group_->is_main()) return target;
  }
  const fs::path tmp = dir / (step_name(step_) + ".tmp." + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    TensorMap tensors = named_state(*model_, "model.");
    for (auto& kv : named_state(*ema_, "ema.")) tensors.insert(kv);
    write_safetensors(tmp / "weights.safetensors", tensors, {{"step", std::to_string(step_)}});
    torch::serialize::OutputArchive archive;
    optimizer_->save(archive);
    archive.save_to((tmp / "optimizer.pt").string());
    nlohmann::json j = {{"step", step_},
                        {"ema_updates", ema_updates_},
                        {"seed", config_.seed},
                        {"world_size", group_ ? group_->size() : 1},
                        {"parameter_checksum", checksum},
                        {"run_info", run_info_}};
    write_file_atomic(tmp / "trainer.json", [&](std::ostream& out) { out << j.dump(2) << '\n'; }, false);
    if (fs::exists(target)) fs::remove_all(target);
    fs::rename(tmp, target);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  // Keep the newest K.
  auto all = checkpoints();
  for (std::size_t i = 0; i + static_cast<std::size_t>(config_.keep_checkpoints) < all.size(); ++i) fs::remove_all(all[i]);
  spdlog::info("checkpoint {}", target.string());
  return target;
}

void Trainer::trim_metrics_log() {
  // The metrics log continues the same run: drop lines from steps the checkpoint does not contain (all of
  // them when there is none: a run killed before its first checkpoint starts again from step 0).
  hooks_logged_.emplace();
  const fs::path log = run_dir_ / "metrics.jsonl";
  if (!is_main() || !fs::exists(log)) return;
  std::ifstream in(log);
  std::ostringstream kept;
  for (std::string line; std::getline(in, line);) {
    try {
      const nlohmann::json entry = nlohmann::json::parse(line);
      const std::int64_t at = entry.value("step", std::int64_t{0});
      if (at > step_) continue;
      kept << line << '\n';
      if (at == step_)
        for (const auto& item : entry.items())
          if (const auto slash = item.key().find('/'); slash != std::string::npos) hooks_logged_->insert(item.key().substr(0, slash));
    } catch (const nlohmann::json::exception&) {  // a line cut by the kill
    }
  }
  in.close();
  write_file_atomic(log, [&](std::ostream& out) { out << kept.str(); }, false);
}

bool Trainer::resume() {
  if (is_main()) remove_stale_temporaries();
  const auto all = checkpoints();
  if (all.empty()) {  // run() trims the log of a run killed before its first checkpoint
    if (group_) synchronise_ranks();
    return false;
  }
  const fs::path dir = all.back();
  nlohmann::json j;
  std::uint64_t seed = 0;
  try {
    std::ifstream in(dir / "trainer.json");
    j = nlohmann::json::parse(in);
    step_ = j.at("step").get<std::int64_t>();
    ema_updates_ = j.at("ema_updates").get<std::int64_t>();
    seed = j.value("seed", config_.seed);
  } catch (const std::exception& e) {
    throw IoError((dir / "trainer.json").string() + ": unreadable trainer state (" + e.what() + ")");
  }
  if (seed != config_.seed)
    throw ConfigError(dir.string() + " was trained with --seed " + std::to_string(seed) + ", not " + std::to_string(config_.seed) +
                      "; resume with the same seed to continue the same run");
  const TensorMap tensors = read_safetensors(dir / "weights.safetensors");
  restore_state(*model_, tensors, "model.", dir / "weights.safetensors");
  restore_state(*ema_, tensors, "ema.", dir / "weights.safetensors");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from((dir / "optimizer.pt").string(), device_);
    optimizer_->load(archive);
  } catch (const c10::Error& e) {
    throw IoError((dir / "optimizer.pt").string() + ": unreadable optimizer state: " + e.what_without_backtrace());
  }
  trim_metrics_log();
  if (group_) synchronise_ranks();
  spdlog::info("resumed from {} (step {})", dir.string(), step_);
  return true;
}

void Trainer::update_ema() { ema_update(*ema_, *model_, ema_warmup_decay(ema_updates_++, config_.ema)); }

void Trainer::optimizer_step(const LossFn& loss, std::map<std::string, double>& logged) {
  torch::manual_seed(derive_seed(config_.seed, "train/step", static_cast<std::uint64_t>(step_)));
  model_->train();
  optimizer_->zero_grad();
  if (group_) group_->set_step(step_);
  const double scale = 1.0 / config_.grad_accumulation;
  for (int micro = 0; micro < config_.grad_accumulation; ++micro) {
    if (buckets_ && micro + 1 == config_.grad_accumulation) buckets_->arm(true);
    LossTerms terms;
    {
      std::optional<AutocastGuard> autocast;  // around the forward only: backward replays its casts
      if (config_.precision == Precision::BF16) autocast.emplace(device_, torch::kBFloat16);
      terms = loss(step_, micro);
    }
    const auto it = terms.find("loss");
    if (it == terms.end()) throw ShapeError("training: the loss function returned no 'loss' term");
    (it->second * scale).backward();
    for (const auto& [name, value] : terms) logged[name] += value.detach().item<double>() * scale;
  }
  if (buckets_) buckets_->finish();
  if (group_) reduce_metrics(logged);
  if (!std::isfinite(logged["loss"]))
    throw ShapeError("training diverged at step " + std::to_string(step_) +
                     " (loss is not finite); lower train.lr or raise train.grad_clip's strictness");
  if (config_.grad_clip > 0)
    logged["grad_norm"] = torch::nn::utils::clip_grad_norm_(model_->parameters(true), config_.grad_clip);
  const double lr = inverse_lr(config_.lr, step_, config_.lr_schedule);
  set_lr(*optimizer_, lr);
  logged["lr"] = lr;
  optimizer_->step();
  update_ema();
  ++step_;
}

void Trainer::log_metrics(const std::map<std::string, double>& metrics) {
  if (!is_main()) return;
  nlohmann::json j;
  j["step"] = step_;
  for (const auto& [k, v] : metrics) j[k] = v;
  std::ofstream out(run_dir_ / "metrics.jsonl", std::ios::app);
  out << j.dump() << '\n';
  if (!out) throw IoError((run_dir_ / "metrics.jsonl").string() + ": cannot append (disk full?)");
}

void Trainer::run_hook(const HookFn& hook, const char* what) {
  if (!hook || !is_main()) return;  // the EMA is the same on every rank
  torch::NoGradGuard no_grad;
  std::map<std::string, double> metrics;
  try {
    metrics = hook(*ema_, step_);
  } catch (const std::exception& e) {
    // Training state is already checkpointed; a broken preview or validation must not end the run.
    spdlog::warn("step {} {} failed: {}", step_, what, e.what());
    return;
  }
  if (metrics.empty()) return;
  std::map<std::string, double> tagged;
  std::string line;
  for (const auto& [k, v] : metrics) {
    tagged[std::string(what) + "/" + k] = v;
    line += fmt::format(" {} {:.5g}", k, v);
  }
  log_metrics(tagged);
  spdlog::info("step {} {}:{}", step_, what, line);
}

bool Trainer::run(const LossFn& loss) {
  StopSignals signals;
  Progress progress("train", config_.steps);
  progress.resume_at(step_);
  std::map<std::string, double> window;
  std::int64_t in_window = 0;
  const auto started = std::chrono::steady_clock::now();
  if (!hooks_logged_ && step_ == 0) trim_metrics_log();  // a new run in a folder whose run never checkpointed
  // A kill after the checkpoint of a step but before its hooks finished: run the ones that did not log.
  // (A hook that logs nothing, such as a preview, runs again; it writes the same file.)
  if (hooks_logged_ && step_ > 0) {
    const bool last = step_ >= config_.steps;
    if (((config_.validate_every && step_ % config_.validate_every == 0) || last) && !hooks_logged_->count("val"))
      run_hook(validate_, "val");
    if (((config_.preview_every && step_ % config_.preview_every == 0) || last) && !hooks_logged_->count("preview"))
      run_hook(preview_, "preview");
  }
  hooks_logged_.reset();
  const auto out_of_time = [&] {
    return config_.time_limit_s > 0 &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() >= config_.time_limit_s;
  };
  while (step_ < config_.steps) {
    std::map<std::string, double> logged;
    optimizer_step(loss, logged);
    for (const auto& [k, v] : logged) window[k] += v;
    ++in_window;
    progress.set(step_);
    // Agreed by all ranks, so that they stop after the same step.
    const auto [stop_signal, timed_out] = any_rank(signals.stopped(), out_of_time());
    const bool last = step_ == config_.steps || timed_out;
    if (step_ % config_.log_every == 0 || last) {
      for (auto& kv : window) kv.second /= static_cast<double>(in_window);
      log_metrics(window);
      progress.set_postfix(fmt::format("loss {:.4g} lr {:.2e}", window["loss"], window["lr"]));
      window.clear();
      in_window = 0;
    }
    // The checkpoint comes first, so a failing hook can never cost trained steps.
    if (step_ % config_.checkpoint_every == 0 || last) save_checkpoint();
    if ((config_.validate_every && step_ % config_.validate_every == 0) || last) run_hook(validate_, "val");
    if ((config_.preview_every && step_ % config_.preview_every == 0) || last) run_hook(preview_, "preview");
    if (stop_signal && !last) {
      progress.done();
      spdlog::warn("stopped by signal at step {}; resume with --resume", step_);
      save_checkpoint();
      return false;
    }
    if (timed_out) {
      spdlog::info("time limit of {:.3g} min reached at step {} of {}", config_.time_limit_s / 60.0, step_, config_.steps);
      break;
    }
  }
  progress.done();
  return true;
}

}  // namespace haar
