#include <gtest/gtest.h>

#include <thread>

#include "seamap/core/progress.h"

namespace seamap {
namespace {

TEST(Progress, CountsAcrossThreadsAndReportsRateAndEta) {
  Progress progress("work", 400);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 50; ++i) progress.Tick();
    });
  }
  for (auto& t : threads) t.join();
  const std::string status = progress.Status();
  EXPECT_EQ(status.rfind("200/400 (50%)", 0), 0u) << status;
  EXPECT_NE(status.find("/s"), std::string::npos);
  EXPECT_NE(status.find("ETA"), std::string::npos);
  progress.Finish();
  progress.Finish();  // idempotent
}

}  // namespace
}  // namespace seamap
