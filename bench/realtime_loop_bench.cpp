// The loop thread's own cost (runtime/realtime_loop.hpp): the per-cycle machinery on a simulated
// clock (no sleep: clock reads, statistics, the step call), one histogram Add, and a measurement
// of the real thread on this machine: wake-up latency after clock_nanosleep(TIMER_ABSTIME) at
// 1 kHz with an empty step (counters in us; they depend on the machine's load and scheduler).
#include <benchmark/benchmark.h>

#include "wheelleg/runtime/realtime_loop.hpp"

namespace wheelleg::runtime {
namespace {

class NoSleepClock final : public LoopClock {
 public:
  std::int64_t NowNs() noexcept override { return t_ += 10; }
  void SleepUntilNs(std::int64_t deadline_ns) noexcept override {
    if (t_ < deadline_ns) t_ = deadline_ns;
  }

 private:
  std::int64_t t_ = 0;
};

void BM_LoopMachineryPerCycle(benchmark::State& state) {
  constexpr std::uint64_t kCycles = 10000;
  NoSleepClock clock;
  std::uint64_t sink = 0;
  for (auto _ : state) {
    RealtimeOptions o;
    o.period_ns = 1000;
    o.max_cycles = kCycles;
    RealtimeLoop loop(
        o, [&](const LoopTick& t) { sink += t.cycle; }, &clock);
    (void)loop.Run();
    benchmark::DoNotOptimize(sink);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kCycles));
}
BENCHMARK(BM_LoopMachineryPerCycle)->Unit(benchmark::kMillisecond);

void BM_HistogramAdd(benchmark::State& state) {
  DurationHistogram h;
  std::int64_t v = 12345;
  for (auto _ : state) {
    h.Add(v);
    v = (v * 1103515245 + 12345) & 0xFFFFFF;
    benchmark::DoNotOptimize(h);
  }
}
BENCHMARK(BM_HistogramAdd);

void BM_RealLoopWakeLatency1kHz(benchmark::State& state) {
  for (auto _ : state) {
    RealtimeOptions o;
    o.period_ns = 1'000'000;
    o.max_cycles = 2000;
    RealtimeLoop loop(o, [](const LoopTick&) {});
    (void)loop.Start();
    (void)loop.Join(std::chrono::seconds(60));
    const LoopStats& s = loop.stats();
    state.counters["wake_median_us"] = 1e-3 * static_cast<double>(s.wake_latency.median_ns());
    state.counters["wake_p99_us"] = 1e-3 * static_cast<double>(s.wake_latency.p99_ns());
    state.counters["wake_max_us"] = 1e-3 * static_cast<double>(s.wake_latency.max_ns());
    state.counters["overruns"] = static_cast<double>(s.overruns);
  }
}
BENCHMARK(BM_RealLoopWakeLatency1kHz)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace wheelleg::runtime
