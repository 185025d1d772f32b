#include "haar/io/zip_archive.h"

#include <algorithm>
#include <cstring>

#include "haar/core/error.h"
#include "haar/io/io_util.h"

namespace haar {
namespace {

constexpr std::uint32_t kEndOfCentralDir = 0x06054b50;
constexpr std::uint32_t kZip64EndOfCentralDir = 0x06064b50;
constexpr std::uint32_t kZip64Locator = 0x07064b50;
constexpr std::uint32_t kCentralHeader = 0x02014b50;
constexpr std::uint32_t kLocalHeader = 0x04034b50;
constexpr std::uint16_t kZip64ExtraId = 0x0001;
constexpr std::size_t kEndRecordSize = 22, kMaxComment = 0xffff;

template <class T>
T le(const std::string& b, std::uint64_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

}  // namespace

ZipArchive::ZipArchive(const std::filesystem::path& path) : bytes_(io::load_file(path)), name_(path.string()) {
  index();
}

ZipArchive::ZipArchive(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)) {
  index();
}

void ZipArchive::fail(const std::string& what) const { throw IoError(name_ + ": " + what); }

void ZipArchive::index() {
  const std::uint64_t n = bytes_.size();
  const auto need = [&](std::uint64_t at, std::uint64_t len, const char* what) {
    if (at > n || len > n - at) fail(std::string("not a valid zip archive (") + what + " lies outside the file)");
  };
  if (n < kEndRecordSize) fail("not a zip archive (too short); is this a torch.save file from PyTorch >= 1.6?");
  // The end record sits in the last 22 + comment bytes; scan backwards for its signature.
  std::uint64_t eocd = n;
  for (std::uint64_t at = n - kEndRecordSize + 1; at-- > 0 && n - at <= kEndRecordSize + kMaxComment;)
    if (le<std::uint32_t>(bytes_, at) == kEndOfCentralDir) {
      eocd = at;
      break;
    }
  if (eocd == n) fail("not a zip archive (no end-of-central-directory record); legacy (pre-1.6) torch files are not supported");
  std::uint64_t count = le<std::uint16_t>(bytes_, eocd + 10);
  std::uint64_t dir_offset = le<std::uint32_t>(bytes_, eocd + 16);
  if (eocd >= 20 && le<std::uint32_t>(bytes_, eocd - 20) == kZip64Locator) {
    const std::uint64_t z64 = le<std::uint64_t>(bytes_, eocd - 20 + 8);
    need(z64, 56, "zip64 end record");
    if (le<std::uint32_t>(bytes_, z64) != kZip64EndOfCentralDir) fail("corrupt zip64 end record");
    count = le<std::uint64_t>(bytes_, z64 + 32);
    dir_offset = le<std::uint64_t>(bytes_, z64 + 48);
  }
  std::uint64_t at = dir_offset;
  for (std::uint64_t i = 0; i < count; ++i) {
    need(at, 46, "central directory entry");
    if (le<std::uint32_t>(bytes_, at) != kCentralHeader) fail("corrupt central directory entry " + std::to_string(i));
    const std::uint16_t method = le<std::uint16_t>(bytes_, at + 10);
    std::uint64_t size = le<std::uint32_t>(bytes_, at + 24);  // uncompressed
    std::uint64_t compressed = le<std::uint32_t>(bytes_, at + 20);
    const std::uint16_t name_len = le<std::uint16_t>(bytes_, at + 28), extra_len = le<std::uint16_t>(bytes_, at + 30),
                        comment_len = le<std::uint16_t>(bytes_, at + 32);
    std::uint64_t local = le<std::uint32_t>(bytes_, at + 42);
    need(at + 46, std::uint64_t{name_len} + extra_len + comment_len, "entry name");
    const std::string entry_name = bytes_.substr(at + 46, name_len);
    // Zip64: 0xffffffff fields are replaced, in order, by 8-byte values in the 0x0001 extra field.
    for (std::uint64_t e = at + 46 + name_len, end = e + extra_len; e + 4 <= end;) {
      const std::uint16_t id = le<std::uint16_t>(bytes_, e), len = le<std::uint16_t>(bytes_, e + 2);
      if (e + 4 + len > end) fail("corrupt extra field of entry '" + entry_name + "'");
      if (id == kZip64ExtraId) {
        std::uint64_t f = e + 4;
        const auto take = [&](std::uint64_t& field) {
          if (field != 0xffffffffu) return;
          if (f + 8 > e + 4 + len) fail("corrupt zip64 field of entry '" + entry_name + "'");
          field = le<std::uint64_t>(bytes_, f);
          f += 8;
        };
        take(size);
        take(compressed);
        take(local);
      }
      e += 4 + std::uint64_t{len};
    }
    if (method != 0)
      fail("entry '" + entry_name + "' is compressed (method " + std::to_string(method) +
           "); torch.save writes stored entries only");
    if (compressed != size) fail("entry '" + entry_name + "' has inconsistent sizes");
    need(local, 30, "local header");
    if (le<std::uint32_t>(bytes_, local) != kLocalHeader) fail("corrupt local header of entry '" + entry_name + "'");
    const std::uint64_t data = local + 30 + le<std::uint16_t>(bytes_, local + 26) + le<std::uint16_t>(bytes_, local + 28);
    need(data, size, ("data of entry '" + entry_name + "'").c_str());
    entries_[entry_name] = {data, size};
    at += 46 + std::uint64_t{name_len} + extra_len + comment_len;
  }
}

std::string_view ZipArchive::entry(const std::string& entry) const {
  const auto it = entries_.find(entry);
  if (it == entries_.end()) fail("missing entry '" + entry + "'");
  return std::string_view(bytes_).substr(it->second.first, it->second.second);
}

std::vector<std::string> ZipArchive::names() const {
  std::vector<std::string> out;
  for (const auto& kv : entries_) out.push_back(kv.first);
  return out;
}

}  // namespace haar
