// The output folder's lock, OUT/.seamap-run.lock (an flock, which the kernel
// releases when its holders are gone, even after SIGKILL). `seamap run` holds
// it exclusively for the whole run and writes a fresh token into it, which
// its jobs carry in SEAMAP_RUN_TOKEN (set on their command lines by the
// workflow, so that it reaches Slurm jobs that do not inherit the
// environment: sbatch --export=NONE). A stage command typed by hand holds
// it shared: stage commands may run side by side (chunks of one stage), never
// beside a run. A job whose token is the lock file's belongs to the run that
// holds the lock and takes none.
#pragma once

#include <string>
#include <utility>

#include "seamap/core/fs.h"

namespace seamap {

class OutputLock {
 public:
  // For `seamap run`: exclusive, or IoError ("another seamap run, or a stage command, is using
  // this output folder", or what refused the lock file), with its token.
  // Busy, it waits up to `wait_s` for the lock (a killed run's workflow may
  // still be stopping its jobs), saying so.
  static OutputLock ForRun(const fs::path& folder, int wait_s = 0);
  // For a stage command: nothing when it is a job of the run holding the
  // lock or the folder does not exist yet, else shared, or IoError ("a
  // seamap run is using this output folder").
  static OutputLock ForStage(const fs::path& folder);

  OutputLock(OutputLock&& other) noexcept : fd_(other.fd_), token_(std::move(other.token_)) { other.fd_ = -1; }
  OutputLock& operator=(OutputLock&&) = delete;
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  ~OutputLock();

  // The run's token, for its jobs' SEAMAP_RUN_TOKEN ("" for a stage command).
  const std::string& token() const { return token_; }

  static fs::path File(const fs::path& folder) { return folder / ".seamap-run.lock"; }
  static constexpr const char* kTokenVariable = "SEAMAP_RUN_TOKEN";

 private:
  explicit OutputLock(int fd, std::string token = "") : fd_(fd), token_(std::move(token)) {}
  int fd_ = -1;
  std::string token_;
};

}  // namespace seamap
