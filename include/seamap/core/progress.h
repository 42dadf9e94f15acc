// Progress of long loops: count, rate and ETA; a live bar on a terminal,
// periodic log lines in a batch log. Thread-safe Tick().
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace seamap {

class Progress {
 public:
  // `label` names the work ("render pairs"), `total` its item count (> 0).
  Progress(std::string label, int64_t total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Adds `n` finished items; reports at most every `interval` seconds.
  void Tick(int64_t n = 1);
  // Reports the final line (also done by the destructor).
  void Finish();

  // "12/30 (40%), 3.1/s, ETA 6 s": the report text for the current state.
  std::string Status() const;

 private:
  void Report(bool final);

  std::string label_;
  int64_t total_;
  std::atomic<int64_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_report_;
  std::mutex mutex_;
  bool tty_;
  bool finished_ = false;
};

}  // namespace seamap
