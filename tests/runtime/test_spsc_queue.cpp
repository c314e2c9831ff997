// The SPSC queue and the latest-value mailbox: single-thread semantics and two-thread stress.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>

#include "alloc_counter.hpp"
#include "wheelleg/runtime/spsc_queue.hpp"

namespace wheelleg::runtime {
namespace {

TEST(SpscQueue, FifoFullAndEmpty) {
  SpscQueue<int, 8> q;
  EXPECT_EQ(q.capacity(), 7u);
  int v = -1;
  EXPECT_FALSE(q.TryPop(&v));
  EXPECT_EQ(v, -1);
  for (int i = 0; i < 7; ++i) ASSERT_TRUE(q.TryPush(i));
  EXPECT_FALSE(q.TryPush(99));  // full
  EXPECT_EQ(q.SizeApprox(), 7u);
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(q.TryPop(&v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.TryPop(&v));
  // Wrap-around many times.
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(q.TryPush(i));
    ASSERT_TRUE(q.TryPush(i + 1000));
    ASSERT_TRUE(q.TryPop(&v));
    EXPECT_EQ(v, i);
    ASSERT_TRUE(q.TryPop(&v));
    EXPECT_EQ(v, i + 1000);
  }
}

struct Item {
  std::uint64_t seq;
  std::uint64_t check;  // seq * 2654435761 (a torn or reordered slot breaks it)
  double payload[6];
};

TEST(SpscQueue, TwoThreadStressKeepsOrderAndContent) {
  constexpr std::uint64_t kCount = 300000;
  auto q = std::make_unique<SpscQueue<Item, 256>>();
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kCount;) {
      Item it{i, i * 2654435761u, {}};
      it.payload[5] = static_cast<double>(i);
      if (q->TryPush(it)) {
        ++i;
      } else {
        std::this_thread::yield();
      }
    }
  });
  std::uint64_t expected = 0, bad = 0;
  Item it{};
  while (expected < kCount) {
    if (!q->TryPop(&it)) {
      std::this_thread::yield();
      continue;
    }
    if (it.seq != expected || it.check != expected * 2654435761u ||
        it.payload[5] != static_cast<double>(expected)) {
      ++bad;
    }
    ++expected;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_FALSE(q->TryPop(&it));
}

TEST(Mailbox, LatestValueOnce) {
  Mailbox<Item> m;
  Item out{};
  out.seq = 77;
  EXPECT_FALSE(m.TakeLatest(&out));
  EXPECT_EQ(out.seq, 77u);
  m.Publish({1, 1, {}});
  m.Publish({2, 2, {}});
  m.Publish({3, 3, {}});  // overwrites unread values: the consumer wants only the newest
  ASSERT_TRUE(m.TakeLatest(&out));
  EXPECT_EQ(out.seq, 3u);
  EXPECT_FALSE(m.TakeLatest(&out));  // nothing new
  m.Publish({4, 4, {}});
  ASSERT_TRUE(m.TakeLatest(&out));
  EXPECT_EQ(out.seq, 4u);
  EXPECT_EQ(m.published(), 4u);
}

TEST(Mailbox, TwoThreadStressNeverTearsAndNeverGoesBack) {
  constexpr std::uint64_t kCount = 200000;
  auto m = std::make_unique<Mailbox<Item>>();
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kCount; ++i) {
      Item it{i, i * 2654435761u, {}};
      for (double& p : it.payload) p = static_cast<double>(i);
      m->Publish(it);
    }
    done.store(true);
  });
  std::uint64_t last = 0, takes = 0, torn = 0, backwards = 0;
  Item it{};
  while (true) {
    // `done` is read BEFORE the take: once it is true, the final value is already published,
    // so an empty mailbox then means the final value was taken.
    const bool finished = done.load(std::memory_order_acquire);
    if (m->TakeLatest(&it)) {
      ++takes;
      if (it.check != it.seq * 2654435761u) ++torn;
      for (double p : it.payload) {
        if (p != static_cast<double>(it.seq)) ++torn;
      }
      if (it.seq <= last) ++backwards;
      last = it.seq;
    } else if (finished) {
      break;
    }
  }
  producer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, kCount);
  EXPECT_GT(takes, 0u);
}

TEST(SpscQueue, PushPopAndMailboxAllocateNothing) {
  auto q = std::make_unique<SpscQueue<Item, 64>>();
  auto m = std::make_unique<Mailbox<Item>>();
  Item it{};
  testing::AllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    (void)q->TryPush(it);
    (void)q->TryPop(&it);
    m->Publish(it);
    (void)m->TakeLatest(&it);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::runtime
