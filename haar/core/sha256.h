#pragma once
// SHA-256 (FIPS 180-4), for pinning files that haar loads but does not ship (a pretrained text encoder's
// weights): the digest a model directory records is the one `sha256sum` prints.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace haar {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t n);
  std::string hex_digest();  // 64 lower-case hex digits; finishes the hash

 private:
  void block(const unsigned char* p);
  std::uint32_t h_[8];
  unsigned char buffer_[64];
  std::size_t buffered_ = 0;
  std::uint64_t length_ = 0;  // bytes
};

// The hex digest of a whole file; IoError naming it when it cannot be read.
std::string sha256_file(const std::filesystem::path& path);

}  // namespace haar
