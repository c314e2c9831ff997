// The fixed-rate loop thread: release times, overruns and skipped periods on a simulated clock
// (exact counts, no speed assertions), stop from a thread and from a signal, zero allocations on
// the per-cycle path, the duration histogram against hand-computed buckets, and the real-time
// options' reports when applied and when refused.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "wheelleg/runtime/realtime_loop.hpp"

namespace wheelleg::runtime {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr std::int64_t kPeriod = 2'000'000;  // 2 ms (500 Hz)

/// Simulated time: a sleep jumps to its deadline plus a fixed wake-up latency; the step moves the
/// clock forward by the duration the test gives each cycle.
class SimClock final : public LoopClock {
 public:
  std::int64_t NowNs() noexcept override { return t_ns; }
  void SleepUntilNs(std::int64_t deadline_ns) noexcept override {
    t_ns = std::max(t_ns, deadline_ns) + wake_latency_ns;
  }
  std::int64_t t_ns = 1'000'000'000;
  std::int64_t wake_latency_ns = 0;
};

RealtimeOptions Cycles(std::uint64_t n) {
  RealtimeOptions o;
  o.period_ns = kPeriod;
  o.max_cycles = n;
  return o;
}

TEST(RealtimeLoop, ReleasesEveryPeriodOnAbsoluteTime) {
  SimClock clock;
  const std::int64_t t0 = clock.t_ns;
  std::vector<LoopTick> ticks;
  ticks.reserve(100);
  RealtimeLoop loop(
      Cycles(100),
      [&](const LoopTick& t) {
        ticks.push_back(t);
        clock.t_ns += 300'000;  // 0.15 period of work
      },
      &clock);
  const RealtimeSetupReport report = loop.Run();
  EXPECT_TRUE(report.ok());
  ASSERT_EQ(ticks.size(), 100u);
  for (std::size_t k = 0; k < ticks.size(); ++k) {
    EXPECT_EQ(ticks[k].cycle, k);
    // The first cycle is released at start, cycle k exactly k periods later (no drift from the
    // 0.3 ms of work per cycle).
    EXPECT_EQ(ticks[k].release_ns, t0 + static_cast<std::int64_t>(k) * kPeriod);
    EXPECT_EQ(ticks[k].deadline_ns, ticks[k].release_ns + kPeriod);
  }
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.cycles, 100u);
  EXPECT_EQ(s.overruns, 0u);
  EXPECT_EQ(s.skipped_periods, 0u);
  EXPECT_EQ(s.step_time.count(), 100u);
  EXPECT_EQ(s.step_time.max_ns(), 300'000);
  EXPECT_EQ(loop.cycles(), 100u);
  EXPECT_TRUE(loop.finished());
}

TEST(RealtimeLoop, AStepOfTwoAndAHalfPeriodsIsOneOverrunAndSkipsTwoPeriods) {
  SimClock clock;
  const std::int64_t t0 = clock.t_ns;
  std::vector<LoopTick> ticks;
  ticks.reserve(20);
  RealtimeLoop loop(
      Cycles(20),
      [&](const LoopTick& t) {
        ticks.push_back(t);
        clock.t_ns += (t.cycle == 5) ? 5 * kPeriod / 2 : kPeriod / 10;
      },
      &clock);
  ASSERT_TRUE(loop.Run().ok());
  ASSERT_EQ(ticks.size(), 20u);
  // By hand: cycle 5 is released at t0 + 5P and ends at t0 + 7.5P, after its deadline t0 + 6P
  // (one overrun); the releases t0 + 6P and t0 + 7P have passed (2 skipped); cycle 6 is released
  // at t0 + 8P and every later cycle k at t0 + (k + 2) P.
  EXPECT_EQ(ticks[5].release_ns, t0 + 5 * kPeriod);
  EXPECT_EQ(ticks[6].release_ns, t0 + 8 * kPeriod);
  EXPECT_EQ(ticks[19].release_ns, t0 + 21 * kPeriod);
  EXPECT_EQ(loop.stats().overruns, 1u);
  EXPECT_EQ(loop.stats().skipped_periods, 2u);
  EXPECT_EQ(loop.stats().cycles, 20u);
  EXPECT_EQ(loop.overruns(), 1u);
}

TEST(RealtimeLoop, DeadlineBoundaryEndingExactlyOnTimeIsNoOverrun) {
  // Step of exactly one period: ends at its deadline (not after): no overrun, nothing skipped;
  // one nanosecond more: an overrun, and the next release (= the deadline) has passed: 1 skipped.
  for (const std::int64_t extra : {0, 1}) {
    SimClock clock;
    RealtimeLoop loop(
        Cycles(3),
        [&](const LoopTick& t) { clock.t_ns += (t.cycle == 0) ? kPeriod + extra : 1000; }, &clock);
    ASSERT_TRUE(loop.Run().ok());
    EXPECT_EQ(loop.stats().overruns, static_cast<std::uint64_t>(extra)) << "extra " << extra;
    EXPECT_EQ(loop.stats().skipped_periods, static_cast<std::uint64_t>(extra)) << "extra " << extra;
  }
}

TEST(RealtimeLoop, WakeLatencyAndStepTimeStatistics) {
  SimClock clock;
  clock.wake_latency_ns = 1500;
  RealtimeLoop loop(
      Cycles(100),
      [&](const LoopTick& t) { clock.t_ns += static_cast<std::int64_t>(t.cycle + 1) * 1000; },
      &clock);
  ASSERT_TRUE(loop.Run().ok());
  const LoopStats& s = loop.stats();
  // The first cycle runs at once (no sleep): latency 0; the other 99 wake 1500 ns late.
  EXPECT_EQ(s.wake_latency.count(), 100u);
  EXPECT_EQ(s.wake_latency.max_ns(), 1500);
  EXPECT_EQ(s.wake_latency.median_ns(), 1500);  // bucket 1472..1503, capped at the max 1500
  // Step times 1, 2, ..., 100 us: the median (50th value, 50 us) lies in the bucket
  // [48 << 10, 49 << 10) = [49152, 50176) ns: reported 50175; the p99 (99 us) in
  // [48 << 11, 49 << 11) = [98304, 100352): its upper bound capped at the max, 100000.
  EXPECT_EQ(s.step_time.median_ns(), 50175);
  EXPECT_EQ(s.step_time.p99_ns(), 100'000);
  EXPECT_EQ(s.step_time.max_ns(), 100'000);
}

TEST(DurationHistogram, BucketsByHand) {
  // Exact below 32 ns; above, 32 buckets per power of two.
  EXPECT_EQ(DurationHistogram::BucketOf(0), 0);
  EXPECT_EQ(DurationHistogram::BucketOf(31), 31);
  EXPECT_EQ(DurationHistogram::BucketOf(32), 32);
  EXPECT_EQ(DurationHistogram::BucketOf(63), 63);
  EXPECT_EQ(DurationHistogram::BucketOf(64), 64);  // 64..65 share a bucket of width 2
  EXPECT_EQ(DurationHistogram::BucketOf(65), 64);
  EXPECT_EQ(DurationHistogram::BucketOf(66), 65);
  // 1500 = 0b101_1101_1100: e = 10, top bits after the leading one 01110 = 14 -> bucket
  // 32 + 5 * 32 + 14 = 206, covering [46 << 5, 47 << 5) = [1472, 1504).
  EXPECT_EQ(DurationHistogram::BucketOf(1500), 206);
  EXPECT_EQ(DurationHistogram::BucketLowerNs(206), 1472);
  EXPECT_EQ(DurationHistogram::BucketUpperNs(206), 1503);
  DurationHistogram h;
  EXPECT_EQ(h.median_ns(), 0);
  for (int i = 0; i < 9; ++i) h.Add(10);
  h.Add(1'000'000'000);  // one 1 s outlier
  EXPECT_EQ(h.median_ns(), 10);
  EXPECT_EQ(h.QuantileNs(0.9), 10);  // 9 of 10 values are <= 10
  EXPECT_EQ(h.p99_ns(), 1'000'000'000);
  EXPECT_EQ(h.max_ns(), 1'000'000'000);
  h.Add(-5);  // a negative duration (clock step) counts as 0
  EXPECT_EQ(h.count(), 11u);
  EXPECT_EQ(h.QuantileNs(0.0), 0);
}

TEST(RealtimeLoop, PerCycleLoopPathAllocatesNothing) {
  // Real clock and thread. The loop thread's allocation count is read inside the step at cycle
  // 1 and at the last cycle: in between ran 198 full cycles (sleep, clock, statistics, step).
  // At cycle 0 the step allocates once on purpose: the counter sees allocations in this thread.
  std::size_t before_probe = 0, after_probe = 0, at_first = 0, at_last = 0;
  RealtimeOptions o = Cycles(200);
  o.period_ns = 200'000;
  RealtimeLoop loop(
      o,
      [&](const LoopTick& t) {
        if (t.cycle == 0) {
          before_probe = testing::ThreadAllocationCount();
          int* volatile probe = new int(3);
          delete probe;
          after_probe = testing::ThreadAllocationCount();
        }
        if (t.cycle == 1) at_first = testing::ThreadAllocationCount();
        if (t.cycle == 199) at_last = testing::ThreadAllocationCount();
      },
      nullptr);
  ASSERT_TRUE(loop.Start().ok());
  ASSERT_TRUE(loop.Join(seconds(30)));
  EXPECT_EQ(loop.stats().cycles, 200u);
  EXPECT_EQ(after_probe - before_probe, 1u);
  EXPECT_EQ(at_last - at_first, 0u);
}

TEST(RealtimeLoop, StopFromAnotherThreadEndsTheLoop) {
  RealtimeOptions o;
  o.period_ns = 1'000'000;
  RealtimeLoop loop(
      o, [](const LoopTick&) {}, nullptr);
  ASSERT_TRUE(loop.Start().ok());
  while (loop.cycles() < 5) std::this_thread::sleep_for(milliseconds(1));
  EXPECT_FALSE(loop.finished());
  loop.RequestStop();
  ASSERT_TRUE(loop.Join(seconds(10)));
  EXPECT_TRUE(loop.finished());
  EXPECT_GE(loop.stats().cycles, 5u);
  EXPECT_EQ(loop.stats().cycles, loop.cycles());
}

std::atomic<int> g_signal_flag{0};
void SetFlag(int) { g_signal_flag.store(1, std::memory_order_relaxed); }
static_assert(std::atomic<int>::is_always_lock_free, "the flag is set from a signal handler");

TEST(RealtimeLoop, SignalFlagStopsTheLoop) {
  struct sigaction sa {};
  sa.sa_handler = SetFlag;
  sigemptyset(&sa.sa_mask);
  struct sigaction old {};
  ASSERT_EQ(sigaction(SIGUSR1, &sa, &old), 0);
  g_signal_flag = 0;
  RealtimeOptions o;
  o.period_ns = 1'000'000;
  o.stop_flag = &g_signal_flag;
  RealtimeLoop loop(
      o, [](const LoopTick&) {}, nullptr);
  ASSERT_TRUE(loop.Start().ok());
  while (loop.cycles() < 3) std::this_thread::sleep_for(milliseconds(1));
  ASSERT_EQ(kill(getpid(), SIGUSR1), 0);
  ASSERT_TRUE(loop.Join(seconds(10)));
  EXPECT_EQ(g_signal_flag.load(), 1);
  sigaction(SIGUSR1, &old, nullptr);
}

TEST(RealtimeLoop, StopBeforeStartRunsNoCycle) {
  SimClock clock;
  int steps = 0;
  RealtimeLoop loop(
      Cycles(0), [&](const LoopTick&) { ++steps; }, &clock);
  loop.RequestStop();
  ASSERT_TRUE(loop.Run().ok());
  EXPECT_EQ(steps, 0);
}

TEST(RealtimeOptions, InvalidOptionsAreRefusedAtConstruction) {
  auto make = [](RealtimeOptions o) { RealtimeLoop loop(o, [](const LoopTick&) {}); };
  RealtimeOptions o;
  o.period_ns = 0;
  EXPECT_THROW(make(o), std::invalid_argument);
  o = {};
  o.fifo_priority = 100;
  try {
    make(o);
    ADD_FAILURE() << "priority 100 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fifo_priority 100 outside 0..99"), std::string::npos)
        << e.what();
  }
  o = {};
  o.cpus = {-1};
  EXPECT_THROW(make(o), std::invalid_argument);
  EXPECT_THROW(RealtimeLoop(RealtimeOptions{}, RealtimeLoop::Step{}), std::invalid_argument);
}

TEST(RealtimeOptions, NothingRequestedReportsNotRequested) {
  const RealtimeSetupReport r = ApplyRealtimeOptions(RealtimeOptions{});
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.scheduler.outcome, OptionOutcome::kNotRequested);
  EXPECT_EQ(r.memory_lock.outcome, OptionOutcome::kNotRequested);
  EXPECT_EQ(r.affinity.outcome, OptionOutcome::kNotRequested);
  EXPECT_EQ(r.Describe(),
            "SCHED_FIFO: not requested\nmlockall: not requested\nCPU affinity: not requested\n");
}

TEST(RealtimeOptions, AffinityAppliedAndRefused) {
  {
    RealtimeOptions o = Cycles(3);
    o.cpus = {0};
    int cpu_seen = -1;
    RealtimeLoop loop(
        o, [&](const LoopTick&) { cpu_seen = sched_getcpu(); }, nullptr);
    const RealtimeSetupReport r = loop.Start();
    ASSERT_TRUE(loop.Join(seconds(10)));
    EXPECT_EQ(r.affinity.outcome, OptionOutcome::kApplied);
    EXPECT_EQ(r.affinity.detail, "CPUs 0");
    EXPECT_EQ(cpu_seen, 0);
  }
  // CPU 1000 does not exist (< CPU_SETSIZE, so valid as an option): the kernel refuses it with
  // EINVAL. Not required: reported, and the loop runs; required: the loop runs no cycle.
  for (const bool required : {false, true}) {
    RealtimeOptions o = Cycles(3);
    o.cpus = {1000};
    o.affinity_required = required;
    int steps = 0;
    RealtimeLoop loop(
        o, [&](const LoopTick&) { ++steps; }, nullptr);
    const RealtimeSetupReport r = loop.Start();
    ASSERT_TRUE(loop.Join(seconds(10)));
    EXPECT_EQ(r.affinity.outcome, OptionOutcome::kRefused);
    EXPECT_EQ(r.affinity.error_number, EINVAL);
    EXPECT_NE(r.affinity.detail.find("Invalid argument"), std::string::npos) << r.affinity.detail;
    EXPECT_EQ(r.ok(), !required);
    EXPECT_EQ(steps, required ? 0 : 3);
    EXPECT_NE(r.Describe().find(required ? "CPU affinity: refused (required): "
                                         : "CPU affinity: refused: "),
              std::string::npos)
        << r.Describe();
  }
}

// Drops every privilege that would let SCHED_FIFO or mlockall succeed (runs in a forked child).
void BecomeUnprivileged() {
  const rlimit zero{0, 0};
  if (setrlimit(RLIMIT_RTPRIO, &zero) != 0 || setrlimit(RLIMIT_MEMLOCK, &zero) != 0) _exit(10);
  if (geteuid() == 0 && (setgid(65534) != 0 || setuid(65534) != 0)) _exit(11);  // caps dropped
}

TEST(RealtimeOptionsDeathTest, RefusedWithoutPrivilegeAndReportedWithErrnoText) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "ASan intercepts mlockall as a no-op returning 0: the refusal is not observable "
                  "here (the Release run checks it)";
#endif
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  // Not required: both refusals reported (EPERM: no CAP_SYS_NICE / RLIMIT_RTPRIO 0; mlockall
  // with RLIMIT_MEMLOCK 0 and no CAP_IPC_LOCK: EPERM), the loop still runs its cycles.
  EXPECT_EXIT(
      {
        BecomeUnprivileged();
        RealtimeOptions o = Cycles(2);
        o.fifo_priority = 10;
        o.lock_memory = true;
        int steps = 0;
        RealtimeLoop loop(
            o, [&](const LoopTick&) { ++steps; }, nullptr);
        const RealtimeSetupReport r = loop.Start();
        const bool joined = loop.Join(seconds(10));
        std::fprintf(stderr, "%s", r.Describe().c_str());
        const bool good =
            joined && r.ok() && steps == 2 && r.scheduler.outcome == OptionOutcome::kRefused &&
            r.scheduler.error_number == EPERM && r.memory_lock.outcome == OptionOutcome::kRefused &&
            r.memory_lock.error_number == EPERM;
        std::exit(good ? 0 : 1);
      },
      ::testing::ExitedWithCode(0),
      "SCHED_FIFO: refused: pthread_setschedparam\\(SCHED_FIFO priority 10\\): Operation not "
      "permitted.*\nmlockall: refused: mlockall\\(MCL_CURRENT \\| MCL_FUTURE\\): Operation not "
      "permitted");
  // Required: Start reports the refusal and the loop runs no cycle.
  EXPECT_EXIT(
      {
        BecomeUnprivileged();
        RealtimeOptions o = Cycles(2);
        o.fifo_priority = 10;
        o.fifo_required = true;
        int steps = 0;
        RealtimeLoop loop(
            o, [&](const LoopTick&) { ++steps; }, nullptr);
        const RealtimeSetupReport r = loop.Start();
        const bool joined = loop.Join(seconds(10));
        std::fprintf(stderr, "%s", r.Describe().c_str());
        std::exit(joined && !r.ok() && steps == 0 ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "SCHED_FIFO: refused \\(required\\): ");
}

TEST(RealtimeOptionsDeathTest, FifoAppliedWhenPermitted) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  // With the privilege this process has: either applied (and the step then runs under
  // SCHED_FIFO at that priority) or refused with EPERM; never silently ignored.
  EXPECT_EXIT(
      {
        RealtimeOptions o = Cycles(2);
        o.fifo_priority = 5;
        int policy = -1;
        sched_param param{};
        RealtimeLoop loop(
            o, [&](const LoopTick&) { pthread_getschedparam(pthread_self(), &policy, &param); },
            nullptr);
        const RealtimeSetupReport r = loop.Start();
        const bool joined = loop.Join(seconds(10));
        std::fprintf(stderr, "%s", r.Describe().c_str());
        const bool applied = r.scheduler.outcome == OptionOutcome::kApplied &&
                             policy == SCHED_FIFO && param.sched_priority == 5;
        const bool refused = r.scheduler.outcome == OptionOutcome::kRefused &&
                             r.scheduler.error_number == EPERM && policy == SCHED_OTHER;
        std::exit(joined && (applied || refused) ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "SCHED_FIFO: (applied: SCHED_FIFO priority 5|refused: )");
}

}  // namespace
}  // namespace wheelleg::runtime
