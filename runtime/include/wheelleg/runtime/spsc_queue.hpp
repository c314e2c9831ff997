#pragma once
/// @file spsc_queue.hpp
/// Lock-free single-producer single-consumer channels between the control loop and its helper
/// threads (MPC, log writer). Wait-free on both sides, allocation-free after construction, no
/// locks, no exceptions. Exactly ONE thread may call the producer methods and exactly ONE thread
/// the consumer methods (docs/runtime.md section 2).
///
/// SpscQueue<T, N>: a FIFO ring of N - 1 usable slots (N a power of two). The producer writes
/// the slot, then publishes the new tail with a release store; the consumer reads the tail with
/// an acquire load before reading the slot (and the mirror image for the head), so a popped
/// value is always completely written. Each side caches the other side's index to avoid
/// touching its cache line on every call.
///
/// Mailbox<T>: a latest-value channel (triple buffer) for MPC solutions: the producer's
/// Publish() never waits and overwrites an unread value; the consumer's TakeLatest() returns the
/// newest published value once (true) and false when nothing new arrived.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

namespace wheelleg::runtime {

inline constexpr std::size_t kCacheLine = 64;

template <typename T, std::size_t N>
class SpscQueue {
  static_assert(std::is_trivially_copyable_v<T>, "SpscQueue carries trivially copyable values");
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");

 public:
  /// Usable slots.
  static constexpr std::size_t capacity() { return N - 1; }

  /// Producer: copies `value` in; false (nothing changes) when full.
  [[nodiscard]] bool TryPush(const T& value) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    const std::size_t next = (tail + 1) & (N - 1);
    if (next == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (next == head_cache_) return false;
    }
    slots_[tail] = value;
    tail_.store(next, std::memory_order_release);
    return true;
  }

  /// Consumer: moves the oldest value to *out; false (out untouched) when empty.
  [[nodiscard]] bool TryPop(T* out) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head == tail_cache_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head == tail_cache_) return false;
    }
    *out = slots_[head];
    head_.store((head + 1) & (N - 1), std::memory_order_release);
    return true;
  }

  /// Approximate number of queued values (exact when both sides are idle).
  [[nodiscard]] std::size_t SizeApprox() const noexcept {
    const std::size_t t = tail_.load(std::memory_order_acquire);
    const std::size_t h = head_.load(std::memory_order_acquire);
    return (t - h) & (N - 1);
  }

 private:
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};  // written by the producer
  std::size_t head_cache_ = 0;                            // producer's copy of head_
  alignas(kCacheLine) std::atomic<std::size_t> head_{0};  // written by the consumer
  std::size_t tail_cache_ = 0;                            // consumer's copy of tail_
  alignas(kCacheLine) std::array<T, N> slots_{};
};

// The padding is the point: producer and consumer indices on separate cache lines.
template <typename T>
class Mailbox {  // NOLINT(clang-analyzer-optin.performance.Padding)
  static_assert(std::is_trivially_copyable_v<T>, "Mailbox carries trivially copyable values");

 public:
  /// Producer: makes `value` the latest; never waits.
  void Publish(const T& value) noexcept {
    slots_[back_] = value;
    const std::uint32_t prev = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel);
    back_ = prev & kIndex;
    published_.fetch_add(1, std::memory_order_relaxed);
  }

  /// Consumer: true and *out = the newest value if one was published since the last take;
  /// false (out untouched) otherwise.
  [[nodiscard]] bool TakeLatest(T* out) noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint32_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    *out = slots_[front_];
    return true;
  }

  /// Values published so far (for tests and statistics).
  [[nodiscard]] std::uint64_t published() const noexcept {
    return published_.load(std::memory_order_relaxed);
  }

 private:
  static constexpr std::uint32_t kFresh = 4;
  static constexpr std::uint32_t kIndex = 3;
  std::array<T, 3> slots_{};
  alignas(kCacheLine) std::atomic<std::uint32_t> middle_{1};
  alignas(kCacheLine) std::uint32_t back_ = 0;   // producer-owned slot
  std::atomic<std::uint64_t> published_{0};      // written by the producer only
  alignas(kCacheLine) std::uint32_t front_ = 2;  // consumer-owned slot
};

}  // namespace wheelleg::runtime
