// A parallel loop over indices on a few threads: the work items are taken in
// order by whichever thread is free; the first error is rethrown after all
// threads have stopped.
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace seamap {

// `requested` threads, or all cores when it is 0 (at least 1).
inline int ThreadCount(int requested) {
  return std::max(1, requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency()));
}

// Runs fn(i, worker) for i in [0, n) on `threads` threads (worker in [0,
// threads)); after an error no new item starts, and the first is rethrown.
template <class Fn>
void ParallelFor(int n, int threads, Fn&& fn) {
  threads = std::max(1, std::min(threads, n));
  std::atomic<int> next{0};
  std::vector<std::exception_ptr> errors(static_cast<size_t>(threads));
  auto worker = [&](int w) {
    try {
      for (int i = next++; i < n; i = next++) fn(i, w);
    } catch (...) {
      errors[w] = std::current_exception();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(worker, w);
  worker(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

}  // namespace seamap
