#pragma once
// Native reader of PyTorch checkpoints (`torch.save` zip archives, PyTorch >= 1.6) — no Python, and
// without LibTorch 1.13's `torch::pickle_load`, which fails on the OrderedDict state dicts every real
// checkpoint holds. A checkpoint is untrusted input: its pickle program runs on a small machine that
// knows only the opcodes and globals a checkpoint needs (dicts, OrderedDict, lists, tuples, numbers,
// strings, tensors and their storages) and rejects anything else — no code from the file ever runs.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace haar {

// A tensor as stored: element type, shape, strides (in elements) and offset into a shared storage.
struct CheckpointTensor {
  std::string dtype;  // float32 float64 float16 bfloat16 int64 int32 int16 int8 uint8 bool
  std::vector<std::int64_t> shape, stride;
  std::int64_t offset = 0;                       // elements into the storage
  std::shared_ptr<const std::string> storage;    // raw little-endian bytes of the whole storage
  std::size_t element_size() const;
  std::int64_t numel() const;
  // Copies the elements in row-major order into `out` (element_size() * numel() bytes).
  void copy_contiguous(void* out) const;
};

struct Checkpoint {
  // Every tensor in the pickled object, keyed by its path of dict keys joined with '.':
  // {"encoder": {"conv1.weight": T}} gives "encoder.conv1.weight". List/tuple items use their index.
  std::map<std::string, CheckpointTensor> tensors;
  // Scalar leaves (ints, floats, bools, strings) under the same naming, as text, e.g. "step" -> "5".
  std::map<std::string, std::string> scalars;

  // Tensors whose key starts with `prefix` + '.', with the prefix removed ("model_ema" -> its state dict).
  std::map<std::string, CheckpointTensor> sub(const std::string& prefix) const;
};

// Throws IoError naming the file (and the offending opcode, global or entry) for anything malformed or
// outside the accepted subset.
Checkpoint read_torch_checkpoint(const std::filesystem::path& path);
// The same from bytes in memory; `name` appears in messages.
Checkpoint read_torch_checkpoint_bytes(std::string bytes, const std::string& name);

}  // namespace haar
