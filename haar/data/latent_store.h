#pragma once
// Latent hair maps of a dataset, computed once by `haar_data encode` so diffusion training never runs the
// VAE encoder. They live beside the dataset in `<dataset stem>.latents.h5` (written atomically: a
// partial encode never replaces a complete one) — docs/dataset.md describes the layout.
#include <filesystem>
#include <string>

#include "haar/models/latent_map.h"

namespace haar {

class Dataset;

std::filesystem::path latent_store_path(const std::filesystem::path& dataset);

struct EncodeOptions {
  int threads = 0;           // hairstyles regrown in parallel; 0 = all cores
  std::int64_t batch = 8192; // strands per encoder call
  bool fp16 = true;          // store maps as float16
  std::filesystem::path out;  // empty = latent_store_path(dataset)
};

struct EncodeReport {
  std::size_t hairstyles = 0;
  std::int64_t strands = 0;
  double encode_seconds = 0;  // time inside the encoder only
  double total_seconds = 0;
};

// Encodes every record of `dataset` at the scalp's resolution and writes the latent store.
EncodeReport encode_dataset(const Dataset& dataset, const ScalpMap& scalp, StrandVAEImpl& vae,
                            const std::filesystem::path& vae_file, const EncodeOptions& options, torch::Device device);

// Read access to a latent store.
class LatentStore {
 public:
  explicit LatentStore(const std::filesystem::path& path);
  ~LatentStore();
  std::size_t size() const { return size_; }
  int T() const { return T_; }
  int channels() const { return channels_; }
  const std::string& vae_file() const { return vae_file_; }
  // Map of record i (float32) and the shared mask.
  LatentMap map(std::size_t i) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t size_ = 0;
  int T_ = 0, channels_ = 0;
  std::string vae_file_;
};

}  // namespace haar
