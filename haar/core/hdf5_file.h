#pragma once
// Thin, checked HDF5 access for datasets: typed n-d arrays with shape checks on read, optional
// compression and fp16 storage on write, row-range reads for streaming, and scalar/string attributes.
// Files opened with Mode::Create are written under a temporary name and appear only on commit().
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "haar/core/dtype.h"

namespace haar {

using Shape = std::vector<std::int64_t>;
std::string shape_to_string(const Shape& s);

struct H5WriteOptions {
  int compression = 0;                  // deflate level 0 (off) … 9, with byte shuffle
  bool store_f16 = false;               // store float data as IEEE half (h5py/numpy read it as float16)
  std::int64_t chunk_rows = 0;          // rows (dim 0) per chunk; 0 = about 1 MiB per chunk
};

class H5File {
 public:
  enum class Mode { Read, ReadWrite, Create };
  H5File(const std::filesystem::path& path, Mode mode);
  ~H5File();
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;

  // For Mode::Create: closes the file and renames it into place. Without commit() nothing is left.
  void commit();

  bool has(const std::string& name) const;
  void create_group(const std::string& name);  // with intermediate groups
  std::vector<std::string> list(const std::string& group = "/") const;
  // Renames a group or dataset (one link change: readers see the old or the new name, never half).
  void move(const std::string& from, const std::string& to);
  // Unlinks a group or dataset (its space is reused by later writes to this file).
  void remove(const std::string& name);

  template <class T>
  void write(const std::string& name, const T* data, const Shape& shape, const H5WriteOptions& opts = {});
  template <class T>
  void write(const std::string& name, const std::vector<T>& data, const Shape& shape, const H5WriteOptions& opts = {}) {
    write(name, data.data(), shape, opts);
  }

  Shape shape(const std::string& name) const;
  // Element type as stored in the file (F16 for half-precision storage).
  DType stored_dtype(const std::string& name) const;

  // Whole dataset; `expected` may hold -1 wildcards and is checked (rank and sizes) before reading.
  template <class T>
  std::vector<T> read(const std::string& name, const Shape& expected = {}, Shape* shape_out = nullptr) const;
  // Rows [begin, begin+count) along dim 0.
  template <class T>
  std::vector<T> read_rows(const std::string& name, std::int64_t begin, std::int64_t count, Shape* shape_out = nullptr) const;

  // Attributes on a group or dataset ("/" for the file).
  void set_attr(const std::string& obj, const std::string& key, const std::string& value);
  void set_attr(const std::string& obj, const std::string& key, std::int64_t value);
  void set_attr(const std::string& obj, const std::string& key, double value);
  bool has_attr(const std::string& obj, const std::string& key) const;
  std::string attr_string(const std::string& obj, const std::string& key) const;
  std::int64_t attr_int(const std::string& obj, const std::string& key) const;
  double attr_double(const std::string& obj, const std::string& key) const;

  const std::filesystem::path& path() const { return path_; }

 private:
  [[noreturn]] void fail(const std::string& what) const;
  // IoError when reading `s` elements of element_bytes would need far more memory than the dataset stores.
  void check_read_size(const std::string& name, const Shape& s, std::size_t element_bytes) const;
  std::int64_t open_dataset(const std::string& name) const;
  void write_raw(const std::string& name, const void* data, DType mem, const Shape& shape, const H5WriteOptions& opts);
  void read_raw(const std::string& name, void* out, DType mem, std::int64_t begin, std::int64_t count) const;
  // `type` is an hid_t (int64_t in HDF5 >= 1.10), kept out of this header so users need no hdf5.h.
  void write_scalar_attr(const std::string& obj, const std::string& key, std::int64_t type, const void* value);
  void close();

  std::filesystem::path path_, temp_;
  std::int64_t id_ = -1;
  bool create_ = false, committed_ = false;
};

}  // namespace haar
