#include "seamap/pipeline/lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"

namespace seamap {
namespace {

// The lock file open for reading and writing, or IoError saying why not
// (a read-only or full folder is not another run). `flags`: O_CLOEXEC or 0
// (the run's Snakemake inherits the lock, so that the folder stays locked
// until it has stopped its jobs).
int OpenLockFile(const fs::path& path, int flags) {
  const int fd = open(path.c_str(), O_CREAT | O_RDWR | flags, 0644);
  if (fd < 0) {
    throw IoError(path.string(), std::string("cannot open the run's lock file for writing: ") + std::strerror(errno));
  }
  return fd;
}

void Lock(int fd, int how, const fs::path& folder, const char* busy) {
  if (flock(fd, how | LOCK_NB) == 0) return;
  const int e = errno;
  close(fd);
  throw IoError(folder.string(),
                e == EWOULDBLOCK ? std::string(busy) : std::string("cannot lock: ") + std::strerror(e));
}

std::string ReadToken(int fd) {
  char buffer[64];
  const ssize_t n = pread(fd, buffer, sizeof buffer, 0);
  return n > 0 ? std::string(buffer, static_cast<size_t>(n)) : std::string();
}

}  // namespace

OutputLock OutputLock::ForRun(const fs::path& folder, int wait_s) {
  const int fd = OpenLockFile(File(folder), 0);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(wait_s);
  bool said = false;
  while (flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK && std::chrono::steady_clock::now() < until) {
    if (!said) {
      spdlog::info("{}: in use by another seamap run or a stage command; waiting up to {} s for it to end "
                   "(cluster.lock_wait_s)", folder.string(), wait_s);
      said = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  Lock(fd, LOCK_EX, folder, "another seamap run, or a stage command, is using this output folder");
  // Unique to this run: the process, the time and a random number.
  const std::string token = fmt::format(
      "{}-{}-{:x}", getpid(), std::chrono::steady_clock::now().time_since_epoch().count(), std::random_device()());
  // On disk before any job can read it (a job on another node of a shared file system).
  if (ftruncate(fd, 0) != 0 || pwrite(fd, token.data(), token.size(), 0) != static_cast<ssize_t>(token.size()) ||
      fsync(fd) != 0) {
    const int e = errno;
    close(fd);
    throw IoError(File(folder).string(), std::string("cannot write the run's lock file: ") + std::strerror(e));
  }
  return OutputLock(fd, token);
}

OutputLock OutputLock::ForStage(const fs::path& folder) {
  // No folder yet: no run drives it (and a refused command makes none).
  if (!fs::exists(folder)) return OutputLock(-1);
  const int fd = OpenLockFile(File(folder), O_CLOEXEC);
  const char* token = std::getenv(kTokenVariable);
  if (token && *token && ReadToken(fd) == token && flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK) {
    close(fd);  // a job of the live run that holds the lock
    return OutputLock(-1);
  }
  // By hand, or a job whose run is gone (its token stays in the file): shared,
  // so that no new run starts beside it.
  Lock(fd, LOCK_SH, folder,
       "a seamap run is using this output folder: wait for it, or stop it, before running a "
       "stage by hand");
  return OutputLock(fd);
}

OutputLock::~OutputLock() {
  if (fd_ >= 0) close(fd_);
}

}  // namespace seamap
