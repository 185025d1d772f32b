#pragma once
// Read-only access to the stored (uncompressed) entries of a zip file, as `torch.save` writes them:
// the whole file is read once and entries are views into it. Zip64 records are understood.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace haar {

class ZipArchive {
 public:
  // Throws IoError naming the file for anything that is not a well-formed zip of stored entries.
  explicit ZipArchive(const std::filesystem::path& path);
  // For tests: an archive held in memory under a display name.
  ZipArchive(std::string bytes, std::string name);

  bool has(const std::string& entry) const { return entries_.count(entry) != 0; }
  // The bytes of `entry`; throws IoError when it is missing.
  std::string_view entry(const std::string& entry) const;
  std::vector<std::string> names() const;
  const std::string& name() const { return name_; }

 private:
  void index();
  [[noreturn]] void fail(const std::string& what) const;

  std::string bytes_;
  std::string name_;
  std::map<std::string, std::pair<std::uint64_t, std::uint64_t>> entries_;  // name -> (offset, size)
};

}  // namespace haar
