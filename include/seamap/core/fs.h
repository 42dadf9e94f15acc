// Atomic outputs: everything is written under a temporary name in the final
// folder and renamed into place on Commit(), so that a failure never leaves a
// half-written file or folder behind.
#pragma once

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

namespace seamap {

namespace fs = std::filesystem;

// One output file. Write to stream() (or to temp_path() with another library),
// then Commit(). Without Commit() the temporary is removed.
class AtomicFile {
 public:
  explicit AtomicFile(fs::path final_path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ofstream& stream();
  const fs::path& temp_path() const { return temp_; }
  const fs::path& final_path() const { return final_; }
  // Flushes, checks the stream and renames; throws IoError on failure.
  void Commit();

 private:
  fs::path final_;
  fs::path temp_;
  std::ofstream out_;
  bool committed_ = false;
};

// One output folder, filled under a temporary name and swapped into place
// (replacing an older version) on Commit().
class StagingDir {
 public:
  explicit StagingDir(fs::path final_dir);
  ~StagingDir();
  StagingDir(const StagingDir&) = delete;
  StagingDir& operator=(const StagingDir&) = delete;

  const fs::path& path() const { return temp_; }
  void Commit();

 private:
  fs::path final_;
  fs::path temp_;
  bool committed_ = false;
};

// Absolute, lexically normal, without a trailing separator ("out/" -> "/abs/out").
fs::path NormalizedPath(const fs::path& path);

// `path` as it resolves (symlinks included; the part that does not exist yet
// kept as written), absolute and ending in '/', so that a prefix test tells
// what is inside it (/a/m2 is not inside /a/m).
std::string ResolvedFolder(const fs::path& path);

// Removes what an earlier run left in `dir` and no longer needs: every
// entry whose name is not in `keep`, and the half-written folders and files
// (StagingDir, AtomicFile) of jobs that were killed. Dot entries otherwise stay.
void RemoveEntriesBut(const fs::path& dir, const std::set<std::string>& keep);

// Writes `content` to `path` atomically.
void WriteFileAtomic(const fs::path& path, const std::string& content);

// FNV-1a 64-bit checksum of a file's bytes, as 16 hex digits; throws IoError.
std::string FileChecksum(const fs::path& path);

// Reads a whole text file; throws IoError.
std::string ReadTextFile(const fs::path& path);

// Why `path` cannot be read as an input: "" for a regular file or a path that
// does not exist (opening it says so), else what it is.
std::string NotAnInputFile(const fs::path& path);

// `path` opened for reading (`mode` adds to std::ios::in). IoError when it
// cannot be opened or is not a regular file: a FIFO would block the open and a
// device such as /dev/zero never ends, so inputs are regular files only.
std::ifstream OpenInput(const fs::path& path, std::ios::openmode mode = std::ios::in);

}  // namespace seamap
