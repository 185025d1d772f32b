#include "haar/data/latent_store.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>

#include "haar/core/error.h"
#include "haar/core/hdf5_file.h"
#include "haar/core/progress.h"
#include "haar/core/runtime.h"
#include "haar/data/dataset.h"
#include "haar/geometry/scalp.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

std::string map_name(std::size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "/maps/%06zu", i);
  return buf;
}

}  // namespace

fs::path latent_store_path(const fs::path& dataset) {
  return dataset.parent_path() / (dataset.stem().string() + ".latents.h5");
}

EncodeReport encode_dataset(const Dataset& dataset, const ScalpMap& scalp, StrandVAEImpl& vae, const fs::path& vae_file,
                            const EncodeOptions& options, torch::Device device) {
  const auto t0 = std::chrono::steady_clock::now();
  EncodeReport report;
  report.hairstyles = dataset.size();
  const std::int64_t T = scalp.T, C = vae.options().latent;
  const fs::path out_path = options.out.empty() ? latent_store_path(dataset.path()) : options.out;
  if (fs::exists(out_path) && fs::equivalent(out_path, dataset.path()))
    throw ConfigError("encode: the output " + out_path.string() + " is the dataset itself; write the latent store to another file");
  if (out_path.has_parent_path()) fs::create_directories(out_path.parent_path());
  H5File out(out_path, H5File::Mode::Create);
  out.create_group("/maps");
  {
    std::vector<std::uint8_t> mask(scalp.face.size());
    for (std::size_t t = 0; t < mask.size(); ++t) mask[t] = scalp.face[t] >= 0;
    out.write("/mask", mask, {T, T});
  }
  // Regrowing hairstyles is the slow part and runs on worker threads; the encoder (itself
  // multi-threaded) and the file writes stay on this thread, in record order.
  std::vector<std::unique_ptr<Strands>> ready(dataset.size());
  std::mutex m;
  std::condition_variable cv;
  std::atomic<std::size_t> next{0};
  std::size_t consumed = 0;  // guarded by m
  std::exception_ptr error;
  const int threads = std::max(1, (options.threads > 0 ? options.threads : hardware_threads()) - 1);
  // Regrown hairstyles are tens of MB each: workers stay at most a few records ahead of the encoder.
  const std::size_t lookahead = 2 * static_cast<std::size_t>(threads);
  const auto worker = [&] {
    for (std::size_t i; (i = next++) < dataset.size();) {
      {
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return i < consumed + lookahead || error; });
      }
      std::unique_ptr<Strands> s;
      try {
        s = std::make_unique<Strands>(dataset.strands(i));
      } catch (...) {
        std::lock_guard<std::mutex> lock(m);
        if (!error) error = std::current_exception();
        next = dataset.size();
      }
      std::lock_guard<std::mutex> lock(m);
      ready[i] = std::move(s);
      cv.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  Progress progress("encode", static_cast<std::int64_t>(dataset.size()));
  H5WriteOptions wo;
  wo.compression = 4;
  wo.store_f16 = options.fp16;
  try {
    for (std::size_t i = 0; i < dataset.size(); ++i) {
      std::unique_ptr<Strands> s;
      {
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return ready[i] || error; });
        if (error) break;
        s = std::move(ready[i]);
        consumed = i + 1;
      }
      cv.notify_all();
      const auto e0 = std::chrono::steady_clock::now();
      const LatentMap map = encode_hair_map(vae, scalp, *s, device, options.batch);
      report.encode_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - e0).count();
      report.strands += map.mask.sum().item<std::int64_t>();
      out.write(map_name(i), map.latents.data_ptr<float>(), {C, T, T}, wo);
      progress.tick();
    }
  } catch (...) {
    {
      std::lock_guard<std::mutex> lock(m);
      next = dataset.size();
      consumed = dataset.size();
    }
    cv.notify_all();
    for (auto& t : pool) t.join();
    throw;
  }
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  progress.done();
  out.set_attr("/", "format", std::string("haar-latents"));
  out.set_attr("/", "dataset", dataset.path().filename().string());
  out.set_attr("/", "vae", vae_file.string());
  out.set_attr("/", "T", T);
  out.set_attr("/", "channels", C);
  out.set_attr("/", "num_records", static_cast<std::int64_t>(dataset.size()));
  out.commit();
  report.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

struct LatentStore::Impl {
  H5File file;
  torch::Tensor mask;
  mutable std::mutex mutex;  // HDF5 is not thread-safe
  explicit Impl(const fs::path& p) : file(p, H5File::Mode::Read) {}
};

LatentStore::LatentStore(const fs::path& path) : impl_(std::make_unique<Impl>(path)) {
  H5File& f = impl_->file;
  if (!f.has_attr("/", "format") || f.attr_string("/", "format") != "haar-latents")
    throw IoError(path.string() + ": not a haar latent store (run `haar_data encode` on the dataset)");
  size_ = static_cast<std::size_t>(f.attr_int("/", "num_records"));
  T_ = static_cast<int>(f.attr_int("/", "T"));
  channels_ = static_cast<int>(f.attr_int("/", "channels"));
  vae_file_ = f.attr_string("/", "vae");
  const auto mask = f.read<std::uint8_t>("/mask", {T_, T_});
  impl_->mask = torch::from_blob(const_cast<std::uint8_t*>(mask.data()), {T_, T_}, torch::kUInt8).to(torch::kBool).clone();
}

LatentStore::~LatentStore() = default;

LatentMap LatentStore::map(std::size_t i) const {
  if (i >= size_)
    throw ShapeError(impl_->file.path().string() + ": no record " + std::to_string(i) + " (it holds " + std::to_string(size_) +
                     " maps, indices 0.." + std::to_string(size_ - 1) + ")");
  std::vector<float> v;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    v = impl_->file.read<float>(map_name(i), {channels_, T_, T_});
  }
  LatentMap m;
  m.latents = torch::from_blob(v.data(), {channels_, T_, T_}, torch::kFloat).clone();
  m.mask = impl_->mask;
  return m;
}

}  // namespace haar
