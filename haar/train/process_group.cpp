// The backends' headers are compiled only where a macro asks for them (PyTorch's own build defines these).
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO
#endif
#if defined(HAAR_WITH_NCCL) && !defined(USE_C10D_NCCL)
#define USE_C10D_NCCL
#endif
#include "haar/train/process_group.h"

#include <spdlog/spdlog.h>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#ifdef USE_C10D_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

#include <algorithm>
#include <atomic>
#include <cctype>
#include <condition_variable>
#include <cstdlib>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include "haar/core/error.h"
#include "haar/core/message.h"
#include "haar/core/rng.h"

namespace haar {
namespace {

#if TORCH_VERSION_MAJOR >= 2
using Backend = c10d::Backend;  // 2.x: the per-device half of a ProcessGroup
#else
using Backend = c10d::ProcessGroup;
#endif

constexpr auto kBeatPeriod = std::chrono::milliseconds(1000);
constexpr double kStaleBeatS = 3.0;  // three periods missed: the rank is stopped or gone

std::int64_t epoch_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::vector<std::uint8_t> bytes(const std::string& s) { return {s.begin(), s.end()}; }
std::string text(const std::vector<std::uint8_t>& b) { return {b.begin(), b.end()}; }

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string seconds(std::chrono::milliseconds t) { return fmt::format("{:.3g} s", static_cast<double>(t.count()) / 1000.0); }

int env_number(const char* name, const std::string& value, int lo, int hi) {
  std::size_t used = 0;
  long v = -1;
  try {
    v = std::stol(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != value.size() || v < lo || v > hi)
    throw ConfigError(std::string(name) + "=" + value + ": expected a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<int>(v);
}

}  // namespace

std::optional<LaunchEnvironment> launch_environment(const std::function<const char*(const char*)>& getenv_fn) {
  const auto get = [&](const char* name) -> std::optional<std::string> {
    const char* v = getenv_fn ? getenv_fn(name) : std::getenv(name);
    if (v == nullptr || *v == '\0') return std::nullopt;
    return std::string(v);
  };
  constexpr int kMaxRanks = 1 << 20;
  LaunchEnvironment e;
  const auto rank = get("RANK"), world = get("WORLD_SIZE");
  const auto slurm_rank = get("SLURM_PROCID"), slurm_world = get("SLURM_NTASKS");
  if (rank || world) {
    if (!rank || !world)
      throw ConfigError(std::string(rank ? "RANK" : "WORLD_SIZE") + " is set but " + (rank ? "WORLD_SIZE" : "RANK") +
                        " is not; a launcher (torchrun, haar_launch) sets both, or unset it to train as one process");
    e.launcher = "torchrun";
    e.world_size = env_number("WORLD_SIZE", *world, 1, kMaxRanks);
    e.rank = env_number("RANK", *rank, 0, kMaxRanks);
    const auto local = get("LOCAL_RANK"), local_world = get("LOCAL_WORLD_SIZE");
    e.local_rank = local ? env_number("LOCAL_RANK", *local, 0, kMaxRanks) : e.rank;
    e.local_world_size = local_world ? env_number("LOCAL_WORLD_SIZE", *local_world, 1, kMaxRanks) : e.world_size;
  } else if (slurm_rank && slurm_world) {
    e.launcher = "SLURM";
    e.world_size = env_number("SLURM_NTASKS", *slurm_world, 1, kMaxRanks);
    if (e.world_size == 1) return std::nullopt;  // one task: a job step, not a group (sbatch runs scripts so)
    e.rank = env_number("SLURM_PROCID", *slurm_rank, 0, kMaxRanks);
    const auto local = get("SLURM_LOCALID");
    e.local_rank = local ? env_number("SLURM_LOCALID", *local, 0, kMaxRanks) : e.rank;
    // "4", "4(x2)" or "4,2": the first count is this job's tasks on the first nodes; enough to place GPUs.
    if (const auto per_node = get("SLURM_NTASKS_PER_NODE")) {
      const std::string head = per_node->substr(0, per_node->find_first_not_of("0123456789"));
      e.local_world_size = head.empty() ? e.world_size : env_number("SLURM_NTASKS_PER_NODE", head, 1, kMaxRanks);
    } else {
      e.local_world_size = e.world_size;
    }
  } else {
    return std::nullopt;
  }
  const std::string rank_name = e.launcher == "SLURM" ? "SLURM_PROCID" : "RANK";
  if (e.rank >= e.world_size)
    throw ConfigError(rank_name + "=" + std::to_string(e.rank) + " must be below the world size " + std::to_string(e.world_size));
  if (e.local_rank >= e.local_world_size)
    throw ConfigError("local rank " + std::to_string(e.local_rank) + " must be below the local world size " + std::to_string(e.local_world_size));
  const auto addr = get("MASTER_ADDR"), port = get("MASTER_PORT");
  if (!addr || !port)
    throw ConfigError(std::string(addr ? "MASTER_PORT" : "MASTER_ADDR") + " is not set: the ranks meet at MASTER_ADDR:MASTER_PORT" +
                      (e.launcher == "SLURM" ? " (export both in the batch script, e.g. MASTER_ADDR=$(scontrol show hostnames "
                                               "\"$SLURM_JOB_NODELIST\" | head -n 1) MASTER_PORT=29500)"
                                             : " (torchrun and haar_launch set both)"));
  e.master_addr = *addr;
  e.master_port = env_number("MASTER_PORT", *port, 1, 65535);
  if (const auto agent = get("TORCHELASTIC_USE_AGENT_STORE")) e.agent_store = lower(*agent) == "true" || *agent == "1";
  if (const auto restart = get("TORCHELASTIC_RESTART_COUNT")) e.restart = *restart;
  return e;
}

std::int64_t tensor_checksum(const std::vector<torch::Tensor>& tensors) {
  torch::NoGradGuard no_grad;
  std::int64_t sum = 0, k = 0;
  for (const torch::Tensor& t : tensors) {
    ++k;
    if (!t.defined() || t.numel() == 0) continue;
    torch::Tensor flat = t.detach().contiguous().view(-1);
    flat = flat.element_size() % 4 == 0 ? flat.view(torch::kInt) : flat.view(torch::kByte);
    // Weighted by the tensor's position, so that two tensors trading values do not cancel out.
    sum += k * flat.sum(torch::kLong).item<std::int64_t>();
  }
  return sum;
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;       // the main thread's connection
  c10::intrusive_ptr<c10d::Store> beat_store;  // the heartbeat thread's own
  c10::intrusive_ptr<Backend> backend;
  const char* backend_name = "gloo";
  std::atomic<std::int64_t> step{0};
  std::thread beat;
  std::mutex mutex;
  std::condition_variable wake;
  bool stop = false;
};

namespace {

c10::intrusive_ptr<c10d::Store> open_store(const LaunchEnvironment& e, bool server, std::chrono::milliseconds timeout) {
  c10d::TCPStoreOptions o;
  o.port = static_cast<std::uint16_t>(e.master_port);
  o.isServer = server;
  o.waitWorkers = false;
  o.timeout = timeout;
  auto tcp = c10::make_intrusive<c10d::TCPStore>(e.master_addr, o);
  return c10::make_intrusive<c10d::PrefixStore>("haar/" + e.restart, tcp);
}

}  // namespace

ProcessGroup::ProcessGroup(const LaunchEnvironment& env, torch::Device device, std::chrono::milliseconds timeout,
                           const std::string& fingerprint)
    : env_(env), timeout_(timeout), impl_(std::make_unique<Impl>()) {
  const std::string me = "rank " + std::to_string(env.rank);
  const std::string where = env.master_addr + ":" + std::to_string(env.master_port);
  const bool host = env.rank == 0 && !env.agent_store;
  try {
    impl_->store = open_store(env, host, timeout);
    impl_->beat_store = open_store(env, false, timeout);
  } catch (const std::exception& e) {
    const std::string why = lower(e.what());
    if (host && (why.find("in use") != std::string::npos || why.find("eaddrinuse") != std::string::npos))
      throw ConfigError(me + ": MASTER_PORT " + std::to_string(env.master_port) + " is in use on this machine (another run?); choose a free one " +
                        "(haar_launch --port, torchrun --master-port, or MASTER_PORT=...)");
    throw DistributedError(me + ": cannot " + (host ? "host" : "reach") + " the rendezvous store at " + where + " within " + seconds(timeout) +
                           (host ? "" : " (is rank 0 running, and MASTER_ADDR reachable from here?)") + ": " + first_line(e.what()));
  }
#if TORCH_VERSION_MAJOR < 2
  // torchrun 2.x shares its own store with the ranks (TORCHELASTIC_USE_AGENT_STORE), and LibTorch 1.13's
  // client gets no answer from it, waiting forever: give the first request a deadline.
  if (env.agent_store) {
    auto answered = std::make_shared<std::promise<void>>();
    std::future<void> answer = answered->get_future();
    std::thread([store = impl_->store, answered] {
      try {
        store->add("probe", 0);
        answered->set_value();
      } catch (...) {
        answered->set_exception(std::current_exception());
      }
    }).detach();  // if it never returns, the process ends with it
    const auto deadline = std::min<std::chrono::milliseconds>(timeout, std::chrono::seconds(30));
    if (answer.wait_for(deadline) != std::future_status::ready)
      throw DistributedError(me + ": torchrun's shared rendezvous store at " + where + " does not answer within " + seconds(deadline) +
                             " (it speaks PyTorch 2.x's protocol, this build's LibTorch " + TORCH_VERSION +
                             " an older one); run torchrun with TORCH_DISABLE_SHARE_RDZV_TCP_STORE=1, or use haar_launch or the LibTorch 2.11 build");
    answer.get();
  }
#endif
  c10d::Store& store = *impl_->store;
  // One process per rank, all with the same world size and config.
  if (store.add("claim/" + std::to_string(env.rank), 1) > 1)
    throw DistributedError(me + ": another process already joined as this rank; give each process its own " +
                           (env.launcher == "SLURM" ? std::string("SLURM_PROCID") : std::string("RANK")));
  const std::string identity = fmt::format("{:016x} world {}", hash_purpose(fingerprint), env.world_size);
  store.set("config/" + std::to_string(env.rank), bytes(identity));
  store.add("joined", 1);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::int64_t joined = 0;
  while ((joined = store.add("joined", 0)) < env.world_size) {
    if (std::chrono::steady_clock::now() > deadline)
      throw DistributedError(me + ": only " + std::to_string(joined) + " of WORLD_SIZE=" + std::to_string(env.world_size) + " ranks joined at " +
                             where + " within " + seconds(timeout) + "; start all of them" +
                             (env.launcher == "SLURM" ? " (each with srun)" : "") + ", or correct WORLD_SIZE");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (joined > env.world_size)
    throw DistributedError(me + ": " + std::to_string(joined) + " processes joined a run of WORLD_SIZE=" + std::to_string(env.world_size) +
                           " at " + where + "; give every rank the same WORLD_SIZE and each run its own MASTER_PORT");
  for (int q = 0; q < env.world_size; ++q) {
    const std::string theirs = text(store.get("config/" + std::to_string(q)));
    if (theirs != identity)
      throw DistributedError(me + ": rank " + std::to_string(q) + " runs another config or world size (" + theirs + ", here " + identity +
                             "); start every rank with the same --config, --set, --steps, --seed and data");
  }
  try {
    if (device.is_cuda()) {
#ifdef USE_C10D_NCCL
      auto o = c10d::ProcessGroupNCCL::Options::create();
      o->timeout = timeout;
      impl_->backend = c10::make_intrusive<c10d::ProcessGroupNCCL>(impl_->store, env.rank, env.world_size, o);
      impl_->backend_name = "nccl";
#else
      throw ConfigError(me + ": this build has no NCCL backend for --device cuda; build with scripts/build.sh --torch pip --cuda");
#endif
    } else {
      auto o = c10d::ProcessGroupGloo::Options::create(timeout);
      const std::string& a = env.master_addr;
      if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"))
        o->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
      else if (a == "127.0.0.1" || a == "localhost" || a == "::1")
        o->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(a));  // one machine: stay on loopback
      else
        o->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
      o->threads = 2;
      impl_->backend = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, env.rank, env.world_size, o);
    }
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    throw DistributedError(me + ": cannot connect the " + std::string(device.is_cuda() ? "NCCL" : "Gloo") + " backend to the other ranks within " +
                           seconds(timeout) + ": " + first_line(e.what()));
  }
  impl_->beat = std::thread([this] {
    const std::string key = "beat/" + std::to_string(env_.rank);
    std::unique_lock<std::mutex> lock(impl_->mutex);
    while (!impl_->stop) {
      const std::int64_t step = impl_->step.load();
      try {
        impl_->beat_store->set(key, bytes(fmt::format("{} {}", epoch_ms(), step)));
      } catch (const std::exception&) {
        return;  // the store's host is gone; the next collective reports it
      }
      // Once a second, and on a new step (at most ten times a second), so that errors name recent steps.
      const auto stop = [this] { return impl_->stop; };
      impl_->wake.wait_for(lock, kBeatPeriod / 10, stop);
      impl_->wake.wait_for(lock, kBeatPeriod * 9 / 10, [&] { return impl_->stop || impl_->step.load() != step; });
    }
  });
  spdlog::info("rank {} of {} joined at {} ({}, {} backend)", env.rank, env.world_size, where, env.launcher, impl_->backend_name);
}

ProcessGroup::~ProcessGroup() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stop = true;
  }
  impl_->wake.notify_all();
  if (impl_->beat.joinable()) impl_->beat.join();
#if TORCH_VERSION_MAJOR >= 2
  try {
    if (impl_->backend) impl_->backend->shutdown();  // NCCL wants it before its destructor
  } catch (const std::exception&) {
  }
#endif
  impl_->backend.reset();
}

const char* ProcessGroup::backend_name() const { return impl_->backend_name; }

void ProcessGroup::set_step(std::int64_t step) {
  impl_->step.store(step);
  impl_->wake.notify_all();
}

std::string ProcessGroup::describe_peers() const {
  const std::int64_t now = epoch_ms();
  std::string out;
  const auto add = [&](const std::string& part) { out += (out.empty() ? "" : ", ") + part; };
  try {
    for (int q = 0; q < env_.world_size; ++q) {
      if (q == env_.rank) continue;
      const std::string key = "beat/" + std::to_string(q), name = "rank " + std::to_string(q);
      if (!impl_->store->check({key})) {
        add(name + " sent no heartbeat");
        continue;
      }
      long long at = 0, step = 0;
      std::sscanf(text(impl_->store->get(key)).c_str(), "%lld %lld", &at, &step);
      const double age = static_cast<double>(now - at) / 1000.0;
      if (age > kStaleBeatS)
        add(fmt::format("{} sent no heartbeat for {:.1f} s (last at step {})", name, age, step));
      else
        add(fmt::format("{} is alive at step {}", name, step));
    }
  } catch (const std::exception&) {
    return env_.agent_store ? "torchrun's rendezvous store is unreachable"
                            : env_.rank == 0 ? "the rendezvous store failed" : "rank 0 is gone (its rendezvous store is unreachable)";
  }
  return out;
}

void ProcessGroup::fail(const std::string& what, const std::string& cause, bool timed_out) const {
  // A collective that failed at once (a closed connection) says nothing about which rank is gone: give a
  // dead rank's heartbeat the time to go stale, so that the line names it.
  if (!timed_out) std::this_thread::sleep_for(std::chrono::duration<double>(kStaleBeatS + 0.5));
  const std::string peers = describe_peers();
  throw DistributedError("rank " + std::to_string(env_.rank) + ": stopped at step " + std::to_string(impl_->step.load()) +
                         (peers.empty() ? "" : ": " + peers) + "; " + what + " failed (" + cause +
                         "); the last checkpoint is intact, resume with --resume");
}

void ProcessGroup::wait(const c10::intrusive_ptr<c10d::Work>& work, const char* what) {
  bool done = false;
  try {
    done = work->wait(timeout_);
  } catch (const std::exception& e) {
    const std::string why = first_line(e.what());
    const bool timed_out = lower(why).find("timed out") != std::string::npos;
    fail(what, timed_out ? "no answer within " + seconds(timeout_) : why, timed_out);
  }
  if (!done) fail(what, "no answer within " + seconds(timeout_), true);
}

void ProcessGroup::complete(const char* what, const std::function<c10::intrusive_ptr<c10d::Work>()>& start) {
  c10::intrusive_ptr<c10d::Work> work;
  try {
    work = start();
  } catch (const std::exception& e) {
    fail(what, first_line(e.what()), false);
  }
  wait(work, what);
}

void ProcessGroup::broadcast(torch::Tensor& tensor, const char* what) {
  // Gloo moves neither bool nor strided tensors: send a contiguous byte or value copy and write it back.
  torch::Tensor wire = tensor.scalar_type() == torch::kBool ? tensor.to(torch::kByte) : tensor.contiguous();
  std::vector<at::Tensor> v{wire};
  c10d::BroadcastOptions o;
  o.rootRank = 0;
  o.timeout = timeout_;
  complete(what, [&] { return impl_->backend->broadcast(v, o); });
  if (!wire.is_same(tensor)) {
    torch::NoGradGuard no_grad;
    tensor.copy_(wire);
  }
}

void ProcessGroup::all_reduce(torch::Tensor& tensor, Reduction op, const char* what) {
  std::vector<at::Tensor> v{tensor};
  c10d::AllreduceOptions o;
  o.reduceOp = op == Reduction::Sum ? c10d::ReduceOp::SUM : c10d::ReduceOp::MAX;
  o.timeout = timeout_;
  complete(what, [&] { return impl_->backend->allreduce(v, o); });
}

c10::intrusive_ptr<c10d::Work> ProcessGroup::all_reduce_async(torch::Tensor& tensor) {
  std::vector<at::Tensor> v{tensor};
  c10d::AllreduceOptions o;
  o.timeout = timeout_;
  try {
    return impl_->backend->allreduce(v, o);
  } catch (const std::exception& e) {
    fail("the gradient all-reduce", first_line(e.what()), false);
  }
}

void ProcessGroup::barrier(const char* what) {
  c10d::BarrierOptions o;
  o.timeout = timeout_;
  complete(what, [&] { return impl_->backend->barrier(o); });
}

}  // namespace haar
