#pragma once
// Files of derived data (scalp maps, head SDFs) that are costly to compute and cheap to read. The header
// names what the payload was computed from, and a checksum guards the payload, so a stale, foreign or
// damaged file is rebuilt instead of trusted. A cache is only an optimisation: failing to write one warns.
// Layout (native byte order; a foreign-endian file fails the version check):
//   8-byte magic, u32 version, u32 key count, u64 keys[count], u64 FNV-1a hash of the payload, payload.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace haar {

// $HAAR_CACHE_DIR, else $XDG_CACHE_HOME/haar, else ~/.cache/haar.
std::filesystem::path default_cache_dir();

// 64-bit FNV-1a of n bytes, continuing from h.
std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h = 0xCBF29CE484222325ull);

struct CacheKey {
  std::array<char, 8> magic;        // the kind of file
  std::uint32_t version;            // of the payload layout
  std::vector<std::uint64_t> keys;  // what the payload was computed from
};

// The payload, if `path` exists with this magic, version and keys and an intact payload of
// `payload_bytes`; otherwise nullopt, with the reason in `why` ("" when there is no file).
std::optional<std::vector<char>> read_cache_file(const std::filesystem::path& path, const CacheKey& key, std::size_t payload_bytes, std::string& why);

// Writes the file atomically (temp + rename); a failure is logged as a warning, not thrown.
void write_cache_file(const std::filesystem::path& path, const CacheKey& key, const std::vector<char>& payload);

}  // namespace haar
