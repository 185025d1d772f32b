#include "haar/core/safetensors.h"

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <vector>

#include "haar/core/atomic_file.h"
#include "haar/core/dtype.h"
#include "haar/core/error.h"

namespace haar {
namespace {

constexpr std::uint64_t kMaxHeader = 100ull << 20;  // the format's own limit

DType to_dtype(torch::ScalarType t) {
  switch (t) {
    case torch::kFloat16: return DType::F16;
    case torch::kBFloat16: return DType::BF16;
    case torch::kFloat32: return DType::F32;
    case torch::kFloat64: return DType::F64;
    case torch::kInt8: return DType::I8;
    case torch::kUInt8: return DType::U8;
    case torch::kInt16: return DType::I16;
    case torch::kInt32: return DType::I32;
    case torch::kInt64: return DType::I64;
    case torch::kBool: return DType::Bool;
    default: throw ShapeError(std::string("safetensors: unsupported tensor type ") + c10::toString(t));
  }
}

torch::ScalarType to_scalar(DType t, const std::string& where) {
  switch (t) {
    case DType::F16: return torch::kFloat16;
    case DType::BF16: return torch::kBFloat16;
    case DType::F32: return torch::kFloat32;
    case DType::F64: return torch::kFloat64;
    case DType::I8: return torch::kInt8;
    case DType::U8: return torch::kUInt8;
    case DType::I16: return torch::kInt16;
    case DType::I32: return torch::kInt32;
    case DType::I64: return torch::kInt64;
    case DType::Bool: return torch::kBool;
    default: throw IoError(where + ": dtype " + dtype_name(t) + " has no LibTorch equivalent");
  }
}

}  // namespace

void write_safetensors(const std::filesystem::path& path, const TensorMap& tensors, const Metadata& metadata) {
  nlohmann::json header = nlohmann::json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::vector<torch::Tensor> blobs;
  std::uint64_t offset = 0;
  for (const auto& [name, t] : tensors) {  // std::map: sorted names, a stable file layout
    if (name == "__metadata__") throw ShapeError("safetensors: '__metadata__' is reserved, rename the tensor");
    torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
    const std::uint64_t bytes = static_cast<std::uint64_t>(c.numel()) * dtype_size(to_dtype(c.scalar_type()));
    header[name] = {{"dtype", dtype_name(to_dtype(c.scalar_type()))},
                    {"shape", c.sizes().vec()},
                    {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
    blobs.push_back(std::move(c));
  }
  std::string text = header.dump();
  text.resize((text.size() + 7) / 8 * 8, ' ');  // pad so tensor data starts 8-byte aligned
  write_file_atomic(path, [&](std::ostream& out) {
    const std::uint64_t n = text.size();
    unsigned char len[8];
    for (int i = 0; i < 8; ++i) len[i] = static_cast<unsigned char>(n >> (8 * i));
    out.write(reinterpret_cast<const char*>(len), 8);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    for (const auto& c : blobs)
      out.write(static_cast<const char*>(c.data_ptr()),
                static_cast<std::streamsize>(c.numel() * static_cast<std::int64_t>(c.element_size())));
  });
}

TensorMap read_safetensors(const std::filesystem::path& path, Metadata* metadata) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError(file + ": cannot open (no such file or no permission)");
  const std::uint64_t size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  if (size < 8) throw IoError(file + ": not a safetensors file (shorter than its 8-byte header length)");
  unsigned char len[8];
  in.read(reinterpret_cast<char*>(len), 8);
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<std::uint64_t>(len[i]) << (8 * i);
  if (n > kMaxHeader || n > size - 8)
    throw IoError(file + ": header length " + std::to_string(n) + " exceeds the file size " + std::to_string(size) +
                  " (truncated or not a safetensors file)");
  std::string text(n, '\0');
  in.read(text.data(), static_cast<std::streamsize>(n));
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw IoError(file + ": malformed JSON header: " + e.what());
  }
  if (!header.is_object()) throw IoError(file + ": JSON header is not an object");
  const std::uint64_t data_size = size - 8 - n;

  struct Entry {
    std::string name;
    torch::ScalarType type;
    std::vector<std::int64_t> shape;
    std::uint64_t begin, end;
  };
  std::vector<Entry> entries;
  for (const auto& [name, v] : header.items()) {
    if (name == "__metadata__") {
      if (!v.is_object()) throw IoError(file + ": __metadata__ must be an object of strings");
      if (metadata)
        for (const auto& [k, s] : v.items()) {
          if (!s.is_string()) throw IoError(file + ": __metadata__." + k + " is not a string");
          (*metadata)[k] = s.get<std::string>();
        }
      continue;
    }
    const std::string where = file + ": tensor '" + name + "'";
    try {
      Entry e{name, to_scalar(dtype_from_name(v.at("dtype").get<std::string>()), where),
              v.at("shape").get<std::vector<std::int64_t>>(), v.at("data_offsets").at(0).get<std::uint64_t>(),
              v.at("data_offsets").at(1).get<std::uint64_t>()};
      std::uint64_t numel = 1;
      for (auto d : e.shape) {
        if (d < 0) throw IoError(where + ": negative dimension");
        numel *= static_cast<std::uint64_t>(d);
        if (numel > data_size) throw IoError(where + ": shape larger than the file");
      }
      if (e.begin > e.end || e.end > data_size)
        throw IoError(where + ": data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) +
                      ") outside the data section of " + std::to_string(data_size) + " bytes (truncated file?)");
      if (e.end - e.begin != numel * static_cast<std::uint64_t>(c10::elementSize(e.type)))
        throw IoError(where + ": data_offsets span " + std::to_string(e.end - e.begin) + " bytes but the shape needs " +
                      std::to_string(numel * c10::elementSize(e.type)));
      entries.push_back(std::move(e));
    } catch (const nlohmann::json::exception& ex) {
      throw IoError(where + ": malformed entry: " + ex.what());
    } catch (const IoError&) {
      throw;
    } catch (const Error& ex) {
      throw IoError(where + ": " + ex.what());
    }
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.begin < b.begin; });
  for (std::size_t i = 1; i < entries.size(); ++i)
    if (entries[i].begin < entries[i - 1].end)
      throw IoError(file + ": tensors '" + entries[i - 1].name + "' and '" + entries[i].name + "' overlap");
  // The format has no holes and nothing after the last tensor: bytes the header does not account for mean
  // a corrupted header or data appended to the file.
  std::uint64_t covered = 0;
  for (const auto& e : entries) covered += e.end - e.begin;
  if (covered != data_size)
    throw IoError(file + ": the header accounts for " + std::to_string(covered) + " of the " + std::to_string(data_size) +
                  " data bytes (a corrupted header, or bytes appended to the file)");

  TensorMap out;
  for (const auto& e : entries) {
    torch::Tensor t = torch::empty(e.shape, torch::TensorOptions().dtype(e.type));
    in.seekg(static_cast<std::streamoff>(8 + n + e.begin));
    in.read(static_cast<char*>(t.data_ptr()), static_cast<std::streamsize>(e.end - e.begin));
    if (!in) throw IoError(file + ": read failed for tensor '" + e.name + "'");
    out.emplace(e.name, std::move(t));
  }
  return out;
}

}  // namespace haar
