#include "seamap/core/fs.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <sstream>

#include "seamap/core/error.h"

namespace seamap {
namespace {
fs::path TempSibling(const fs::path& final_path) {
  SEAMAP_CHECK(!final_path.filename().empty());
  static std::atomic<int> counter{0};
  return final_path.parent_path() /
         ("." + final_path.filename().string() + ".partial-" + std::to_string(getpid()) + "-" +
          std::to_string(counter++));
}
}  // namespace

fs::path NormalizedPath(const fs::path& path) {
  fs::path p = fs::absolute(path).lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
  return p;
}

std::string ResolvedFolder(const fs::path& path) {
  std::error_code ec;
  const fs::path r = fs::weakly_canonical(fs::absolute(path), ec);
  std::string s = (ec ? NormalizedPath(path) : r).string();
  if (s.empty() || s.back() != '/') s += '/';
  return s;
}

AtomicFile::AtomicFile(fs::path final_path) : final_(NormalizedPath(final_path)), temp_(TempSibling(final_)) {}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    if (out_.is_open()) out_.close();
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

std::ofstream& AtomicFile::stream() {
  if (!out_.is_open()) {
    out_.open(temp_, std::ios::out | std::ios::trunc | std::ios::binary);
    if (!out_) throw IoError(final_.string(), "cannot open for writing (as " + temp_.string() + ")");
  }
  return out_;
}

void AtomicFile::Commit() {
  if (out_.is_open()) {
    out_.flush();
    if (!out_) throw IoError(final_.string(), "write failed");
    out_.close();
  }
  std::error_code ec;
  fs::rename(temp_, final_, ec);
  if (ec) throw IoError(final_.string(), "cannot rename into place: " + ec.message());
  committed_ = true;
}

StagingDir::StagingDir(fs::path final_dir) : final_(NormalizedPath(final_dir)), temp_(TempSibling(final_)) {
  std::error_code ec;
  fs::create_directories(temp_, ec);
  if (ec) throw IoError(temp_.string(), "cannot create folder: " + ec.message());
}

StagingDir::~StagingDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(temp_, ec);
  }
}

void StagingDir::Commit() {
  std::error_code ec;
  if (fs::exists(final_)) {
    const fs::path old = TempSibling(final_);
    fs::rename(final_, old, ec);
    if (ec) throw IoError(final_.string(), "cannot move the previous version aside: " + ec.message());
    fs::rename(temp_, final_, ec);
    if (ec) {
      std::error_code restore;
      fs::rename(old, final_, restore);
      throw IoError(final_.string(), "cannot rename into place: " + ec.message() +
                                         (restore ? "; the previous version is at " + old.string() : ""));
    }
    fs::remove_all(old, ec);
  } else {
    fs::rename(temp_, final_, ec);
    if (ec) throw IoError(final_.string(), "cannot rename into place: " + ec.message());
  }
  committed_ = true;
}

void RemoveEntriesBut(const fs::path& dir, const std::set<std::string>& keep) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name[0] == '.' ? name.find(".partial-") != std::string::npos : !keep.count(name)) fs::remove_all(e.path(), ec);
  }
}

void WriteFileAtomic(const fs::path& path, const std::string& content) {
  AtomicFile file(path);
  file.stream() << content;
  file.Commit();
}

std::string FileChecksum(const fs::path& path) {
  std::ifstream in = OpenInput(path, std::ios::binary);
  uint64_t h = 14695981039346656037ull;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof(buf));
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
  }
  char out[17];
  std::snprintf(out, sizeof(out), "%016llx", static_cast<unsigned long long>(h));
  return out;
}

std::string NotAnInputFile(const fs::path& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status) || fs::is_regular_file(status)) return "";
  return fs::is_directory(status) ? "is a folder, not a file" : "not a regular file (a FIFO, socket or device): not read";
}

std::ifstream OpenInput(const fs::path& path, std::ios::openmode mode) {
  if (const std::string why = NotAnInputFile(path); !why.empty()) throw IoError(path.string(), why);
  std::ifstream in(path, mode | std::ios::in);
  if (!in) throw IoError(path.string(), "cannot open for reading");
  return in;
}

std::string ReadTextFile(const fs::path& path) {
  std::ifstream in = OpenInput(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace seamap
