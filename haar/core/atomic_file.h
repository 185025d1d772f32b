#pragma once
// Atomic file output: data goes to a temporary file beside the target and is renamed over it only on
// commit(), so a crash or an exception never leaves a partial file under the final name.
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

namespace haar {

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target, bool binary = true);
  ~AtomicFile();  // removes the temporary file unless commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  const std::filesystem::path& temp_path() const { return temp_; }
  // Flushes, checks the stream state, closes and renames onto the target. Throws IoError on failure.
  void commit();

 private:
  std::filesystem::path target_, temp_;
  std::ofstream out_;
  bool committed_ = false;
};

// Convenience: write through `fill` and commit, or throw IoError naming `target`.
void write_file_atomic(const std::filesystem::path& target, const std::function<void(std::ostream&)>& fill,
                       bool binary = true);

// For writers that need a path rather than a stream (HDF5): `fill` writes to the given temporary path,
// which is renamed onto `target` when it returns normally and deleted when it throws. The temporary may be
// a directory `fill` creates and fills (renamed onto a `target` that does not exist or is empty).
void write_path_atomic(const std::filesystem::path& target,
                       const std::function<void(const std::filesystem::path& tmp)>& fill);

}  // namespace haar
