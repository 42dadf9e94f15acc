#include "seamap/core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"

namespace seamap {
namespace {
constexpr double kTtyIntervalS = 0.2;
constexpr double kLogIntervalS = 10.0;

std::string FormatDuration(double s) {
  if (!std::isfinite(s)) return "?";
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof(buf), "%.0f s", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof(buf), "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%dh%02dm", static_cast<int>(s) / 3600, (static_cast<int>(s) % 3600) / 60);
  }
  return buf;
}
}  // namespace

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_report_(start_),
      tty_(isatty(STDERR_FILENO) && spdlog::get_level() <= spdlog::level::info) {
  SEAMAP_CHECK(total > 0);
}

Progress::~Progress() { Finish(); }

std::string Progress::Status() const {
  const int64_t done = done_.load();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  const double eta = rate > 0 ? (total_ - done) / rate : std::nan("");
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%lld/%lld (%.0f%%), %.3g/s, ETA %s", static_cast<long long>(done),
                static_cast<long long>(total_), 100.0 * done / total_, rate, FormatDuration(eta).c_str());
  return buf;
}

void Progress::Tick(int64_t n) {
  done_ += n;
  const auto now = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  const double since = std::chrono::duration<double>(now - last_report_).count();
  if (since >= (tty_ ? kTtyIntervalS : kLogIntervalS)) {
    last_report_ = now;
    Report(false);
  }
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  Report(true);
}

void Progress::Report(bool final) {
  const std::string status = Status();
  if (tty_) {
    const int width = 30;
    const int filled = static_cast<int>(width * static_cast<double>(done_.load()) / total_);
    std::string bar(std::min(filled, width), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %s\033[K%s", label_.c_str(), bar.c_str(), status.c_str(), final ? "\n" : "");
    std::fflush(stderr);
  } else {
    spdlog::info("{}: {}", label_, status);
  }
}

}  // namespace seamap
