// The batch pipe between the engine's thread and a consumer: order kept, nothing dropped when
// the consumer is slow, buffers handed back, failures reported to the producer.
#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>

#include "granular_langevin/core/platform/batch_pipe.hpp"

namespace core = granular_langevin::core;

namespace {
std::vector<core::Sample> batch_of(std::uint64_t first, std::size_t n) {
  std::vector<core::Sample> b(n);
  for (std::size_t k = 0; k < n; ++k) b[k].t = double(first + k);
  return b;
}
}  // namespace

TEST(BatchPipe, ASlowConsumerGetsEverySampleInOrder) {
  std::vector<double> seen;
  std::vector<std::uint64_t> firsts;
  {
    core::BatchPipe pipe(
        [&](const std::vector<core::Sample>& s, std::uint64_t first) {
          std::this_thread::sleep_for(std::chrono::microseconds(200));  // slower than the producer
          firsts.push_back(first);
          for (const core::Sample& x : s) seen.push_back(x.t);
        },
        2);
    std::uint64_t next = 0;
    for (int b = 0; b < 200; ++b) {
      const std::size_t n = 1 + b % 7;
      std::vector<core::Sample> batch = batch_of(next, n);
      pipe.push(batch, next);
      EXPECT_TRUE(batch.empty());  // a recycled buffer comes back empty
      next += n;
    }
    pipe.finish();
    ASSERT_EQ(seen.size(), next);
  }
  for (std::size_t k = 0; k < seen.size(); ++k) ASSERT_EQ(seen[k], double(k));
  EXPECT_EQ(firsts.size(), 200u);
}

TEST(BatchPipe, DrainWaitsForTheConsumer) {
  int handled = 0;
  core::BatchPipe pipe([&](const std::vector<core::Sample>&, std::uint64_t) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ++handled;
  });
  for (int b = 0; b < 5; ++b) {
    std::vector<core::Sample> batch = batch_of(0, 1);
    pipe.push(batch, 0);
  }
  pipe.drain();
  EXPECT_EQ(handled, 5);
}

TEST(BatchPipe, AConsumerFailureReachesTheProducer) {
  core::BatchPipe pipe([](const std::vector<core::Sample>& s, std::uint64_t first) {
    if (first == 3) throw std::runtime_error("disk full");
    (void)s;
  });
  bool thrown = false;
  try {
    for (std::uint64_t b = 0; b < 100; ++b) {
      std::vector<core::Sample> batch = batch_of(b, 1);
      pipe.push(batch, b);
    }
    pipe.drain();
  } catch (const std::runtime_error& e) {
    thrown = true;
    EXPECT_STREQ(e.what(), "disk full");
  }
  EXPECT_TRUE(thrown);
}
