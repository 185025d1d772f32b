#pragma once
// Part of haar's public API (haar/haar.h; docs/cpp_library.md): text → hairstyles with a trained (or
// imported) model directory, as haar_sample does. Every error is a haar::Error with a one-line message
// that names the file, key or argument at fault.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "haar/api/hairstyle.h"
#include "haar/core/export.h"

namespace haar {

struct GeneratorOptions {
  // haar's shipped data (default model, default head). Empty: $HAAR_DATA_DIR where set, else the
  // installed copy that find_package(haar) tells its consumers of (HAAR_INSTALLED_DATA_DIR), else the
  // library's own (haar/core/paths.h).
  std::filesystem::path data_dir;
  std::filesystem::path model_dir;  // a model directory (model.yaml, …); empty = data_dir/models/default
  std::filesystem::path head_obj;   // an OBJ head with a `scalp` group; empty = data_dir/head/default_head.obj
  std::string device = "auto";      // auto | cpu | cuda
  int threads = 0;                  // LibTorch intra-op threads; 0 = all cores (process-wide)
  std::string precision = "fp32";   // fp32 | bf16 (the U-Net and strand decoder)
};

struct SampleOptions {
  std::uint64_t seed = 0;              // the same seed gives the same hairstyles
  int steps = 50;                      // sampling steps (Karras σ levels)
  std::string sampler = "euler_a";     // euler_a | euler | heun | dpmpp_2m
  std::optional<double> cfg_scale;     // classifier-free guidance; unset = the model's
  std::int64_t strands = 100000;       // dense strands per hairstyle, up to 262144; 0 = the guide strands only
  bool collide = true;                 // push decoded points out of the head
};

class HAAR_API Generator {
 public:
  explicit Generator(const GeneratorOptions& options = {}) : Generator(options, installed_data_dir()) {}
  ~Generator();
  Generator(Generator&&) noexcept;
  Generator& operator=(Generator&&) noexcept;

  // `n` hairstyles for a prompt, each from a noise stream of its own: the same seed and options give the same.
  std::vector<Hairstyle> sample(const std::string& prompt, int n = 1, const SampleOptions& options = {});
  // The same from a condition file (haar_sample --condition: a safetensors `embedding` [L, D]), for models
  // without a text encoder of their own, such as the imported published weights.
  std::vector<Hairstyle> sample_condition(const std::filesystem::path& condition_file, int n = 1,
                                          const SampleOptions& options = {});

  std::string device() const;           // "cpu" or "cuda:0", as resolved
  std::int64_t context_dim() const;     // width of the text condition the model reads

 private:
  // The data folder the consumer was compiled against (the CMake package's), or empty.
  static std::filesystem::path installed_data_dir() {
#ifdef HAAR_INSTALLED_DATA_DIR
    return HAAR_INSTALLED_DATA_DIR;
#else
    return {};
#endif
  }
  Generator(const GeneratorOptions& options, const std::filesystem::path& installed_data);
  struct Impl;
  Impl& impl() const;  // throws haar::Error for a moved-from Generator
  std::unique_ptr<Impl> impl_;
};

}  // namespace haar
