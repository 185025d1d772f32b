#pragma once
// Bounds-checked reads from a binary file held in memory. Each read checks the remaining size first, so a
// malformed count surfaces as an IoError instead of an out-of-bounds access; memcpy keeps reads at
// unaligned offsets defined.
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "haar/io/io_util.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "haar/io reads little-endian files by memcpy and assumes a little-endian host");

namespace haar::io {

class ByteCursor {
 public:
  // `path` names the file in error messages and must outlive the cursor.
  ByteCursor(std::string_view bytes, const std::filesystem::path& path) : data_(bytes), path_(path) {}

  std::size_t pos() const { return pos_; }
  std::size_t size() const { return data_.size(); }
  std::size_t remaining() const { return data_.size() - pos_; }

  // The next n bytes, which are then consumed; `what` names them in the truncation message.
  const char* take(std::size_t n, const char* what) {
    if (n > remaining())
      fail(path_, std::string("truncated: ") + what + " needs " + std::to_string(n) + " bytes at byte " +
                      std::to_string(pos_) + " but only " + std::to_string(remaining()) + " remain (file has " +
                      std::to_string(size()) + " bytes)");
    const char* p = data_.data() + pos_;
    pos_ += n;
    return p;
  }

  template <class T>
  T read(const char* what) {
    T v;
    std::memcpy(&v, take(sizeof(T), what), sizeof(T));
    return v;
  }

 private:
  std::string_view data_;
  const std::filesystem::path& path_;
  std::size_t pos_ = 0;
};

}  // namespace haar::io
