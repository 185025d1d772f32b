#include "haar/core/cache_file.h"

#include <spdlog/spdlog.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>

#include "haar/core/atomic_file.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

fs::path env_path(const char* name) {
  const char* v = std::getenv(name);
  return (v && *v) ? fs::path(v) : fs::path();
}

std::size_t header_bytes(const CacheKey& key) { return key.magic.size() + 2 * sizeof(std::uint32_t) + (key.keys.size() + 1) * sizeof(std::uint64_t); }

template <class V>
void put(std::vector<char>& buf, std::size_t& at, const V& v) {
  std::memcpy(buf.data() + at, &v, sizeof(V));
  at += sizeof(V);
}

template <class V>
V get(const std::vector<char>& buf, std::size_t& at) {
  V v;
  std::memcpy(&v, buf.data() + at, sizeof(V));
  at += sizeof(V);
  return v;
}

}  // namespace

fs::path default_cache_dir() {
  if (fs::path p = env_path("HAAR_CACHE_DIR"); !p.empty()) return p;
  if (fs::path p = env_path("XDG_CACHE_HOME"); !p.empty()) return p / "haar";
  if (fs::path p = env_path("HOME"); !p.empty()) return p / ".cache" / "haar";
  return fs::temp_directory_path() / "haar-cache";
}

std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001B3ull;
  return h;
}

std::optional<std::vector<char>> read_cache_file(const fs::path& path, const CacheKey& key, std::size_t payload_bytes, std::string& why) {
  why.clear();
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::vector<char> buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto fail = [&](std::string reason) {
    why = std::move(reason);
    return std::nullopt;
  };
  const std::size_t head = header_bytes(key);
  if (buf.size() != head + payload_bytes)
    return fail("size " + std::to_string(buf.size()) + " bytes, expected " + std::to_string(head + payload_bytes));
  if (std::memcmp(buf.data(), key.magic.data(), key.magic.size()) != 0) return fail("bad magic");
  std::size_t at = key.magic.size();
  if (get<std::uint32_t>(buf, at) != key.version) return fail("unsupported version");
  if (get<std::uint32_t>(buf, at) != key.keys.size()) return fail("unsupported version");
  for (std::uint64_t k : key.keys)
    if (get<std::uint64_t>(buf, at) != k) return fail("written for other inputs (stale)");
  if (get<std::uint64_t>(buf, at) != fnv1a(buf.data() + head, payload_bytes)) return fail("checksum mismatch");
  buf.erase(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(head));
  return buf;
}

void write_cache_file(const fs::path& path, const CacheKey& key, const std::vector<char>& payload) {
  std::vector<char> head(header_bytes(key));
  std::size_t at = 0;
  for (char ch : key.magic) put(head, at, ch);
  put(head, at, key.version);
  put(head, at, static_cast<std::uint32_t>(key.keys.size()));
  for (std::uint64_t k : key.keys) put(head, at, k);
  put(head, at, fnv1a(payload.data(), payload.size()));
  try {
    write_file_atomic(path, [&](std::ostream& os) {
      os.write(head.data(), static_cast<std::streamsize>(head.size()));
      os.write(payload.data(), static_cast<std::streamsize>(payload.size()));
    });
  } catch (const std::exception& e) {  // IoError or filesystem_error: the cache is only an optimisation
    spdlog::warn("cannot write cache file {}: {}", path.string(), e.what());
  }
}

}  // namespace haar
