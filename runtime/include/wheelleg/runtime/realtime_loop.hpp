#pragma once
/// @file realtime_loop.hpp
/// The fixed-rate control thread: one step per period on absolute deadlines, with the real-time
/// options of a Linux robot computer, overrun accounting and timing statistics
/// (docs/runtime.md "The loop thread").
///
/// Timing (all times CLOCK_MONOTONIC nanoseconds). Cycle k is released at
///     release_k = start + k' * period        (k' counts periods, including skipped ones)
/// the thread sleeps until release_k with clock_nanosleep(TIMER_ABSTIME) (never a relative
/// sleep: no drift), calls the step, and the cycle's deadline is release_k + period. A cycle whose
/// step ends after its deadline is an OVERRUN. Releases already in the past when a step ends are
/// SKIPPED (not run late one after another): the next release is the first one after the end
/// of the step, and the periods jumped over are counted (skipped_periods). Example: a step taking
/// 2.5 periods is one overrun, skips 2 periods, and the next cycle is released 3 periods after
/// the slow one.
///   wake-up latency = wake time - release_k (how late the thread got the CPU)
///   step time       = end of step - wake time
///
/// Options (each applied in the loop thread before the first cycle and REPORTED: applied, not
/// requested, or refused with the errno text; a refusal is fatal only if the option says
/// required): SCHED_FIFO priority (needs CAP_SYS_NICE or RLIMIT_RTPRIO), mlockall(MCL_CURRENT |
/// MCL_FUTURE) (needs CAP_IPC_LOCK or a large RLIMIT_MEMLOCK), CPU affinity.
///
/// Real time: the per-cycle path (sleep, clock reads, the step call, statistics) allocates
/// nothing, takes no lock and throws nothing (tests/runtime/test_realtime_loop.cpp proves zero
/// allocations with the allocation counter). The step is called through a std::function built at
/// configuration time; it must itself be noexcept and allocation-free.
///
/// Stop: RequestStop() from any thread, or a signal flag (std::atomic<int>, lock-free, so a signal
/// handler may set it) checked before every cycle; a stop takes effect within one period (the
/// current step finishes first). Thread rules: Start/Run/Join/stats from one controlling thread;
/// RequestStop and the live counters from any thread.

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace wheelleg::runtime {

/// Counts of durations [ns] in log-linear buckets (32 per power of two: a value is known to
/// within 1/32 = 3.1 % of itself; exact below 32 ns) from 0 to 2^62 ns; fixed size, Add() and
/// the queries allocate nothing. Quantiles report the upper bound of the bucket holding them
/// (never below the true quantile), capped at the exact maximum.
class DurationHistogram {
 public:
  static constexpr int kSubBuckets = 32;
  static constexpr int kBuckets = kSubBuckets + (62 - 5) * kSubBuckets;

  void Add(std::int64_t value_ns) noexcept;
  void Clear() noexcept { *this = DurationHistogram(); }
  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t max_ns() const noexcept { return max_ns_; }
  /// Upper bound of the bucket of the q-quantile (0 <= q <= 1); 0 when empty.
  [[nodiscard]] std::int64_t QuantileNs(double q) const noexcept;
  [[nodiscard]] std::int64_t median_ns() const noexcept { return QuantileNs(0.5); }
  [[nodiscard]] std::int64_t p99_ns() const noexcept { return QuantileNs(0.99); }

  /// Bucket of a value and the value range of a bucket (for tests).
  [[nodiscard]] static int BucketOf(std::int64_t value_ns) noexcept;
  [[nodiscard]] static std::int64_t BucketLowerNs(int bucket) noexcept;
  [[nodiscard]] static std::int64_t BucketUpperNs(int bucket) noexcept;

 private:
  std::array<std::uint64_t, kBuckets> counts_{};
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

/// What the step gets each cycle.
struct LoopTick {
  std::uint64_t cycle = 0;       ///< 0, 1, 2, ... (cycles run; skipped periods not counted)
  std::int64_t release_ns = 0;   ///< the absolute time this cycle was due
  std::int64_t wake_ns = 0;      ///< when the thread woke up (>= release_ns)
  std::int64_t deadline_ns = 0;  ///< release_ns + period: the step must end before this
};

/// Clock and sleep of the loop. The real one is CLOCK_MONOTONIC + clock_nanosleep(TIMER_ABSTIME);
/// tests substitute a simulated clock to make overrun and skip counts exact.
class LoopClock {
 public:
  virtual ~LoopClock() = default;
  [[nodiscard]] virtual std::int64_t NowNs() noexcept = 0;
  /// Returns at or after `deadline_ns` (absolute), or earlier if interrupted by a signal (the
  /// loop then re-checks its stop flags and sleeps again).
  virtual void SleepUntilNs(std::int64_t deadline_ns) noexcept = 0;
};

/// CLOCK_MONOTONIC with clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME).
class MonotonicLoopClock final : public LoopClock {
 public:
  [[nodiscard]] std::int64_t NowNs() noexcept override;
  void SleepUntilNs(std::int64_t deadline_ns) noexcept override;
  /// One shared instance (stateless).
  static MonotonicLoopClock& Instance() noexcept;
};

struct RealtimeOptions {
  std::int64_t period_ns = 2'000'000;  ///< > 0
  /// SCHED_FIFO priority 1..99 for the loop thread; 0: keep the default scheduler.
  int fifo_priority = 0;
  bool fifo_required = false;
  /// mlockall(MCL_CURRENT | MCL_FUTURE) (process-wide: no page fault in the loop later).
  bool lock_memory = false;
  bool lock_memory_required = false;
  /// CPUs the loop thread may run on (empty: no affinity set).
  std::vector<int> cpus;
  bool affinity_required = false;
  /// Stop after this many cycles (0: run until stopped).
  std::uint64_t max_cycles = 0;
  /// Stop when *stop_flag != 0 (set by a signal handler; may be nullptr).
  const std::atomic<int>* stop_flag = nullptr;

  /// Throws std::invalid_argument naming the option (period <= 0, priority outside 0..99, a
  /// negative CPU number).
  void Validate() const;
};

enum class OptionOutcome { kNotRequested, kApplied, kRefused };
[[nodiscard]] const char* ToString(OptionOutcome outcome) noexcept;

/// The outcome of one real-time option.
struct OptionReport {
  OptionOutcome outcome = OptionOutcome::kNotRequested;
  bool required = false;
  int error_number = 0;  ///< errno of the refusing call (0 unless refused)
  std::string detail;    ///< e.g. "SCHED_FIFO priority 80", or the refusal with strerror text
};

struct RealtimeSetupReport {
  OptionReport scheduler;    ///< SCHED_FIFO
  OptionReport memory_lock;  ///< mlockall
  OptionReport affinity;     ///< CPU affinity
  /// False if a required option was refused: the loop then runs no cycle.
  [[nodiscard]] bool ok() const noexcept;
  /// One line per option: "SCHED_FIFO: applied (priority 80)" / "mlockall: refused (required):
  /// mlockall(MCL_CURRENT|MCL_FUTURE): Cannot allocate memory" / "CPU affinity: not requested".
  [[nodiscard]] std::string Describe() const;
};

/// Applies the options to the CALLING thread (and mlockall to the process) and reports each.
/// Configuration time (allocates the report's strings).
RealtimeSetupReport ApplyRealtimeOptions(const RealtimeOptions& options);

struct LoopStats {
  std::uint64_t cycles = 0;           ///< steps run
  std::uint64_t overruns = 0;         ///< steps that ended after their deadline
  std::uint64_t skipped_periods = 0;  ///< releases jumped over after overruns
  DurationHistogram wake_latency;     ///< wake time - release time
  DurationHistogram step_time;        ///< step end - wake time
};

class RealtimeLoop {
 public:
  using Step = std::function<void(const LoopTick&)>;

  /// Throws std::invalid_argument on invalid options or an empty step. `clock` (nullptr: the
  /// monotonic clock) must outlive the loop.
  RealtimeLoop(RealtimeOptions options, Step step, LoopClock* clock = nullptr);
  /// Requests a stop and joins the thread if one runs.
  ~RealtimeLoop();
  RealtimeLoop(const RealtimeLoop&) = delete;
  RealtimeLoop& operator=(const RealtimeLoop&) = delete;

  /// Starts the loop thread, waits until it has applied the options, and returns their report.
  /// If a required option was refused the thread ends without running a cycle (report.ok()
  /// false; Join() then returns at once). Call once.
  RealtimeSetupReport Start();
  /// Runs the loop in the calling thread until stopped (options applied to it first). The
  /// returned report is also in setup_report(); stats() holds the statistics afterwards.
  RealtimeSetupReport Run();

  /// From any thread (or via the stop flag): the loop ends after the current step.
  void RequestStop() noexcept { stop_.store(true, std::memory_order_relaxed); }
  /// Waits for the loop thread to end, at most `timeout`; true once it has ended and been joined
  /// (also true if no thread was started).
  bool Join(std::chrono::nanoseconds timeout);
  [[nodiscard]] bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }

  /// Live counters, readable from any thread while the loop runs.
  [[nodiscard]] std::uint64_t cycles() const noexcept {
    return live_cycles_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t overruns() const noexcept {
    return live_overruns_.load(std::memory_order_relaxed);
  }
  /// Full statistics: valid once the loop has finished (finished() true).
  [[nodiscard]] const LoopStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const RealtimeSetupReport& setup_report() const noexcept { return setup_; }
  [[nodiscard]] const RealtimeOptions& options() const noexcept { return options_; }

 private:
  [[nodiscard]] bool StopRequested() const noexcept;
  void Cycles() noexcept;  // the real-time part

  RealtimeOptions options_;
  Step step_;
  LoopClock* clock_;
  RealtimeSetupReport setup_;
  LoopStats stats_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> finished_{false};
  std::atomic<std::uint64_t> live_cycles_{0};
  std::atomic<std::uint64_t> live_overruns_{0};
  std::thread thread_;
  std::mutex mutex_;  // configuration-time hand-over only (setup report, finished), never per cycle
  std::condition_variable cv_;
  bool setup_done_ = false;
};

}  // namespace wheelleg::runtime
