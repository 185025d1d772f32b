#include "haar/text/precomputed_embeddings.h"

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <utility>

#include "haar/core/error.h"
#include "haar/core/shape_string.h"
#include "haar/core/safetensors.h"

namespace haar {
namespace {

constexpr const char* kFormat = "haar-text-embeddings";
constexpr const char* kLayout =
    "expected tensor 'embeddings' [N, L, D] or [N, D] float32/float16, optional 'mask' [N, L] bool/uint8 and "
    "metadata 'captions' = JSON array of N strings";
constexpr const char* kConditionLayout =
    "expected a safetensors file with tensor 'embedding' [D] or [L, D] float32/float16 (optional 'mask' [L]), "
    "or a precomputed-embeddings file ('embeddings' [1, L, D], metadata 'captions') with exactly one row";

bool is_float_type(torch::ScalarType t) {
  return t == torch::kFloat32 || t == torch::kFloat16 || t == torch::kBFloat16;
}

bool is_mask_type(torch::ScalarType t) { return t == torch::kBool || t == torch::kUInt8; }

// Keeps the leading columns up to the last one that is a real token in some row (at least one column).
TextCondition trim_padding(torch::Tensor context, torch::Tensor mask) {
  const std::int64_t L = mask.size(1);
  if (L > 1 && mask.size(0) > 0) {
    const torch::Tensor any = mask.any(0);  // [L]
    const torch::Tensor real = any.nonzero();
    const std::int64_t keep = real.numel() ? real.max().item<std::int64_t>() + 1 : L;
    if (keep < L) {
      context = context.narrow(1, 0, keep);
      mask = mask.narrow(1, 0, keep);
    }
  }
  return {context.to(torch::kFloat32).contiguous(), mask.contiguous()};
}

}  // namespace

PrecomputedEmbeddings::PrecomputedEmbeddings(const std::filesystem::path& path) : path_(path) {
  Metadata metadata;
  TensorMap tensors = read_safetensors(path, &metadata);
  *this = PrecomputedEmbeddings(path, std::move(tensors), metadata);
}

PrecomputedEmbeddings::PrecomputedEmbeddings(const std::filesystem::path& path,
                                             std::map<std::string, torch::Tensor> tensors,
                                             const std::map<std::string, std::string>& metadata)
    : path_(path) {
  const std::string file = path.string();
  auto it = tensors.find("embeddings");
  if (it == tensors.end()) throw IoError(file + ": no tensor 'embeddings' (" + kLayout + ")");
  torch::Tensor emb = it->second;
  if (!is_float_type(emb.scalar_type()) || (emb.dim() != 2 && emb.dim() != 3) || emb.size(-1) == 0)
    throw IoError(file + ": tensor 'embeddings' is " + std::string(c10::toString(emb.scalar_type())) + " " +
                  shape_string(emb) + " (" + kLayout + ")");
  if (emb.dim() == 2) emb = emb.unsqueeze(1);
  const std::int64_t N = emb.size(0), L = emb.size(1);
  if (L == 0) throw IoError(file + ": tensor 'embeddings' has no tokens (L = 0) (" + kLayout + ")");

  torch::Tensor mask;
  if (auto m = tensors.find("mask"); m != tensors.end()) {
    mask = m->second;
    if (!is_mask_type(mask.scalar_type()) || mask.dim() != 2 || mask.size(0) != N || mask.size(1) != L)
      throw IoError(file + ": tensor 'mask' is " + std::string(c10::toString(mask.scalar_type())) + " " +
                    shape_string(mask) + ", expected bool/uint8 [" + std::to_string(N) + ", " + std::to_string(L) +
                    "] to match 'embeddings'");
    mask = mask.ne(0);
    if (N > 0) {
      const torch::Tensor empty_rows = mask.any(1).logical_not().nonzero();
      if (empty_rows.numel() > 0)
        throw IoError(file + ": mask row " + std::to_string(empty_rows[0].item<std::int64_t>()) +
                      " has no real token (every caption needs at least one)");
    }
  } else {
    mask = torch::ones({N, L}, torch::kBool);
  }

  auto c = metadata.find("captions");
  if (c == metadata.end())
    throw IoError(file + ": no metadata key 'captions' (" + kLayout + ")");
  try {
    const nlohmann::json j = nlohmann::json::parse(c->second);
    if (!j.is_array()) throw IoError(file + ": metadata 'captions' is not a JSON array of strings");
    for (const auto& s : j) {
      if (!s.is_string()) throw IoError(file + ": metadata 'captions' holds a non-string entry " + s.dump());
      captions_.push_back(s.get<std::string>());
    }
  } catch (const nlohmann::json::exception& e) {
    throw IoError(file + ": metadata 'captions' is not valid JSON: " + e.what());
  }
  if (static_cast<std::int64_t>(captions_.size()) != N)
    throw IoError(file + ": metadata 'captions' lists " + std::to_string(captions_.size()) +
                  " captions but 'embeddings' has " + std::to_string(N) + " rows");
  for (std::size_t i = 0; i < captions_.size(); ++i)
    if (!rows_.emplace(captions_[i], static_cast<std::int64_t>(i)).second)
      throw IoError(file + ": caption '" + captions_[i] + "' appears twice (rows " +
                    std::to_string(rows_.at(captions_[i])) + " and " + std::to_string(i) + ")");
  embeddings_ = emb.contiguous();
  mask_ = mask.contiguous();
}

TextCondition PrecomputedEmbeddings::lookup(const std::vector<std::string>& captions) const {
  std::vector<std::int64_t> idx;
  idx.reserve(captions.size());
  for (const auto& caption : captions) {
    auto it = rows_.find(caption);
    if (it == rows_.end())
      throw IoError(path_.string() + ": no embedding for caption '" + caption + "' (" +
                    std::to_string(captions_.size()) +
                    " captions stored); encode every caption of the dataset with the external encoder and write "
                    "them with PrecomputedEmbeddings::write (layout: docs/dataset.md, 'Precomputed text "
                    "embeddings')");
    idx.push_back(it->second);
  }
  const torch::Tensor index = torch::tensor(idx, torch::kLong);
  return trim_padding(embeddings_.index_select(0, index), mask_.index_select(0, index));
}

void PrecomputedEmbeddings::write(const std::filesystem::path& path, const std::vector<std::string>& captions,
                                  const torch::Tensor& embeddings, const torch::Tensor& mask) {
  const std::string where = "PrecomputedEmbeddings::write(" + path.string() + ")";
  if (!embeddings.defined() || (embeddings.dim() != 2 && embeddings.dim() != 3) ||
      !c10::isFloatingType(embeddings.scalar_type()))
    throw ShapeError(where + ": embeddings must be floating point [N, L, D] or [N, D], got " +
                     shape_string(embeddings));
  const std::int64_t N = embeddings.size(0);
  const std::int64_t L = embeddings.dim() == 3 ? embeddings.size(1) : 1;
  if (embeddings.size(-1) == 0 || L == 0)
    throw ShapeError(where + ": embeddings " + shape_string(embeddings) + " have an empty token or feature dim");
  if (static_cast<std::int64_t>(captions.size()) != N)
    throw ShapeError(where + ": " + std::to_string(captions.size()) + " captions for " + std::to_string(N) +
                     " embedding rows");
  std::unordered_map<std::string, std::size_t> seen;
  for (std::size_t i = 0; i < captions.size(); ++i)
    if (!seen.emplace(captions[i], i).second)
      throw ShapeError(where + ": caption '" + captions[i] + "' appears twice (rows " +
                       std::to_string(seen.at(captions[i])) + " and " + std::to_string(i) + ")");

  TensorMap tensors;
  torch::Tensor e = embeddings.detach().to(torch::kCPU);
  if (!is_float_type(e.scalar_type())) e = e.to(torch::kFloat32);
  tensors["embeddings"] = e;
  if (mask.defined()) {
    if (mask.dim() != 2 || mask.size(0) != N || mask.size(1) != L)
      throw ShapeError(where + ": mask must be [N, L] = [" + std::to_string(N) + ", " + std::to_string(L) +
                       "], got " + shape_string(mask));
    torch::Tensor m = mask.detach().to(torch::kCPU).ne(0);
    if (N > 0) {
      const torch::Tensor empty_rows = m.any(1).logical_not().nonzero();
      if (empty_rows.numel() > 0)
        throw ShapeError(where + ": mask row " + std::to_string(empty_rows[0].item<std::int64_t>()) +
                         " has no real token (every caption needs at least one)");
    }
    tensors["mask"] = m;
  }
  Metadata metadata{{"format", kFormat}, {"captions", nlohmann::json(captions).dump()}};
  write_safetensors(path, tensors, metadata);
}

TextCondition load_condition_file(const std::filesystem::path& path) {
  const std::string file = path.string();
  Metadata metadata;
  TensorMap tensors = read_safetensors(path, &metadata);
  if (tensors.count("embeddings")) {
    PrecomputedEmbeddings table(path, std::move(tensors), metadata);
    if (table.size() != 1)
      throw IoError(file + ": holds " + std::to_string(table.size()) + " precomputed embeddings, not one (" +
                    kConditionLayout + ")");
    return table.lookup({table.captions().front()});
  }
  auto it = tensors.find("embedding");
  if (it == tensors.end()) throw IoError(file + ": no tensor 'embedding' (" + kConditionLayout + ")");
  torch::Tensor emb = it->second;
  if (!is_float_type(emb.scalar_type()) || (emb.dim() != 1 && emb.dim() != 2) || emb.size(-1) == 0 ||
      emb.numel() == 0)
    throw IoError(file + ": tensor 'embedding' is " + std::string(c10::toString(emb.scalar_type())) + " " +
                  shape_string(emb) + " (" + kConditionLayout + ")");
  if (emb.dim() == 1) emb = emb.unsqueeze(0);
  const std::int64_t L = emb.size(0);
  torch::Tensor mask;
  if (auto m = tensors.find("mask"); m != tensors.end()) {
    mask = m->second;
    if (!is_mask_type(mask.scalar_type()) || mask.dim() != 1 || mask.size(0) != L)
      throw IoError(file + ": tensor 'mask' is " + std::string(c10::toString(mask.scalar_type())) + " " +
                    shape_string(mask) + ", expected bool/uint8 [" + std::to_string(L) + "] to match 'embedding'");
    mask = mask.ne(0);
    if (!mask.any().item<bool>()) throw IoError(file + ": tensor 'mask' marks no real token");
  } else {
    mask = torch::ones({L}, torch::kBool);
  }
  return trim_padding(emb.unsqueeze(0), mask.unsqueeze(0));
}

}  // namespace haar
