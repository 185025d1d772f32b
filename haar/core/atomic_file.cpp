#include "haar/core/atomic_file.h"

#include <atomic>
#include <system_error>
#include <unistd.h>

#include "haar/core/error.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

fs::path make_temp_name(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  fs::path t = target;
  t += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  return t;
}

void refuse_directory(const fs::path& target) {
  throw IoError(target.string() + ": is a directory; give a file name (e.g. " + (target / "out.png").string() + ")");
}

void ensure_parent(const fs::path& target) {
  const fs::path parent = target.parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw IoError(target.string() + ": cannot create directory " + parent.string() + ": " + ec.message());
}

void rename_onto(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) {
    const std::string why = ec.message();  // before remove_all() reuses ec
    fs::remove_all(from, ec);  // a directory being assembled, too
    throw IoError(to.string() + ": cannot move temporary file into place: " + why);
  }
}

}  // namespace

AtomicFile::AtomicFile(fs::path target, bool binary) : target_(std::move(target)) {
  std::error_code ec;
  if (fs::is_directory(target_, ec)) refuse_directory(target_);
  ensure_parent(target_);
  temp_ = make_temp_name(target_);
  out_.open(temp_, binary ? std::ios::out | std::ios::binary | std::ios::trunc : std::ios::out | std::ios::trunc);
  if (!out_) throw IoError(target_.string() + ": cannot open for writing (check the directory exists and is writable)");
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

void AtomicFile::commit() {
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok || out_.fail()) {
    std::error_code ec;
    fs::remove(temp_, ec);
    committed_ = true;
    throw IoError(target_.string() + ": write failed (disk full or I/O error)");
  }
  committed_ = true;
  rename_onto(temp_, target_);
}

void write_file_atomic(const fs::path& target, const std::function<void(std::ostream&)>& fill, bool binary) {
  AtomicFile f(target, binary);
  fill(f.stream());
  f.commit();
}

void write_path_atomic(const fs::path& target, const std::function<void(const fs::path& tmp)>& fill) {
  // An empty directory can be replaced by a directory, nothing else by anything.
  std::error_code ec;
  if (fs::is_directory(target, ec) && !fs::is_empty(target, ec)) refuse_directory(target);
  ensure_parent(target);
  const fs::path tmp = make_temp_name(target);
  try {
    fill(tmp);
  } catch (...) {
    fs::remove_all(tmp, ec);  // a directory being assembled, too
    throw;
  }
  if (fs::is_directory(target, ec) && !fs::is_directory(tmp, ec)) {
    fs::remove_all(tmp, ec);
    refuse_directory(target);
  }
  rename_onto(tmp, target);
}

}  // namespace haar
