#include "haar/data/strand_pool.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>

#include "haar/core/error.h"
#include "haar/core/progress.h"
#include "haar/core/rng.h"
#include "haar/core/runtime.h"
#include "haar/geometry/hair_map.h"
#include "haar/geometry/scalp.h"

namespace haar {

StrandPool build_strand_pool(const Dataset& dataset, const ScalpMap& scalp, Split split,
                             const StrandPoolOptions& options, std::uint64_t seed) {
  std::vector<std::size_t> records;
  for (std::size_t i = 0; i < dataset.size(); ++i)
    if (dataset.record(i).split == split) records.push_back(i);
  if (options.max_hairstyles > 0 && records.size() > static_cast<std::size_t>(options.max_hairstyles))
    records.resize(static_cast<std::size_t>(options.max_hairstyles));
  if (records.empty())
    throw ShapeError(dataset.path().string() + ": no hairstyles in the " + to_string(split) + " split");
  const std::vector<std::int32_t> valid = scalp.valid_texels();
  const std::size_t per = std::min<std::size_t>(static_cast<std::size_t>(options.per_hairstyle), valid.size());
  const auto P = static_cast<std::int64_t>(dataset.points());

  StrandPool pool;
  pool.strands = torch::empty({static_cast<std::int64_t>(records.size() * per), P, 3});
  pool.texture = torch::empty({pool.strands.size(0)}, torch::kInt64);
  pool.hairstyle = torch::empty({pool.strands.size(0)}, torch::kInt64);
  float* out = pool.strands.data_ptr<float>();
  std::int64_t* tex = pool.texture.data_ptr<std::int64_t>();
  std::int64_t* hs = pool.hairstyle.data_ptr<std::int64_t>();

  Progress progress("strand pool (" + to_string(split) + ")", static_cast<std::int64_t>(records.size()));
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto work = [&] {
    for (std::size_t k; (k = next++) < records.size();) {
      try {
        const std::size_t r = records[k];
        const Strands hair = dataset.strands(r);
        const HairMap map = build_hair_map(scalp, hair);
        // A seeded partial shuffle picks the texels; the seed depends on the record, not the thread.
        std::vector<std::int32_t> texels = valid;
        Rng rng = make_rng(seed, "strand_pool/texels", r);
        for (std::size_t i = 0; i < per; ++i)
          std::swap(texels[i], texels[i + std::uniform_int_distribution<std::size_t>(0, texels.size() - 1 - i)(rng)]);
        texels.resize(per);
        const Strands local = hair_strands_local(map, scalp, hair, texels);
        const auto xyz = local.all_points();
        std::copy(xyz.data(), xyz.data() + xyz.size(), out + k * per * static_cast<std::size_t>(P) * 3);
        const auto& attrs = dataset.record(r).attributes;
        for (std::size_t i = 0; i < per; ++i) {
          tex[k * per + i] = attrs ? static_cast<std::int64_t>(attrs->texture) : -1;
          hs[k * per + i] = static_cast<std::int64_t>(r);
        }
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = records.size();
      }
      progress.tick();
    }
  };
  const int threads = std::max(1, std::min<int>(options.threads > 0 ? options.threads : hardware_threads(),
                                                static_cast<int>(records.size())));
  std::vector<std::thread> pool_threads;
  for (int t = 1; t < threads; ++t) pool_threads.emplace_back(work);
  work();
  for (auto& t : pool_threads) t.join();
  progress.done();
  if (error) std::rethrow_exception(error);
  return pool;
}

}  // namespace haar
