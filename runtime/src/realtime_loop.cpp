#include "wheelleg/runtime/realtime_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace wheelleg::runtime {

// ---------------------------------------------------------------- histogram --

int DurationHistogram::BucketOf(std::int64_t value_ns) noexcept {
  if (value_ns < kSubBuckets) return value_ns < 0 ? 0 : static_cast<int>(value_ns);
  const auto v = static_cast<std::uint64_t>(value_ns);
  const int e = 63 - std::countl_zero(v);  // floor(log2 v) >= 5
  const int m = static_cast<int>((v >> (e - 5)) & (kSubBuckets - 1));
  return std::min(kSubBuckets + (e - 5) * kSubBuckets + m, kBuckets - 1);
}

std::int64_t DurationHistogram::BucketLowerNs(int bucket) noexcept {
  if (bucket < kSubBuckets) return bucket;
  const int e = (bucket - kSubBuckets) / kSubBuckets + 5;
  const int m = (bucket - kSubBuckets) % kSubBuckets;
  return static_cast<std::int64_t>(kSubBuckets + m) << (e - 5);
}

std::int64_t DurationHistogram::BucketUpperNs(int bucket) noexcept {
  if (bucket < kSubBuckets) return bucket;
  if (bucket == kBuckets - 1) return INT64_MAX;
  return BucketLowerNs(bucket + 1) - 1;
}

void DurationHistogram::Add(std::int64_t value_ns) noexcept {
  if (value_ns < 0) value_ns = 0;
  ++counts_[static_cast<std::size_t>(BucketOf(value_ns))];
  ++count_;
  max_ns_ = std::max(max_ns_, value_ns);
}

std::int64_t DurationHistogram::QuantileNs(double q) const noexcept {
  if (count_ == 0) return 0;
  q = std::clamp(std::isfinite(q) ? q : 1.0, 0.0, 1.0);
  // The smallest value v such that at least ceil(q * count) samples are <= v (at least 1).
  const auto rank = std::max<std::uint64_t>(
      1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_))));
  std::uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += counts_[static_cast<std::size_t>(b)];
    if (seen >= rank) return std::min(BucketUpperNs(b), max_ns_);
  }
  return max_ns_;
}

// -------------------------------------------------------------------- clock --

std::int64_t MonotonicLoopClock::NowNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void MonotonicLoopClock::SleepUntilNs(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
  // EINTR: return; the loop re-checks its stop flags and sleeps again.
  (void)clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
}

MonotonicLoopClock& MonotonicLoopClock::Instance() noexcept {
  static MonotonicLoopClock clock;
  return clock;
}

// ------------------------------------------------------------------ options --

void RealtimeOptions::Validate() const {
  if (period_ns <= 0) {
    throw std::invalid_argument("realtime loop: period_ns " + std::to_string(period_ns) +
                                " must be > 0");
  }
  if (fifo_priority < 0 || fifo_priority > 99) {
    throw std::invalid_argument("realtime loop: fifo_priority " + std::to_string(fifo_priority) +
                                " outside 0..99 (0: default scheduler)");
  }
  for (int c : cpus) {
    if (c < 0 || c >= CPU_SETSIZE) {
      throw std::invalid_argument("realtime loop: CPU " + std::to_string(c) + " outside 0.." +
                                  std::to_string(CPU_SETSIZE - 1));
    }
  }
}

const char* ToString(OptionOutcome outcome) noexcept {
  switch (outcome) {
    case OptionOutcome::kNotRequested:
      return "not requested";
    case OptionOutcome::kApplied:
      return "applied";
    case OptionOutcome::kRefused:
      return "refused";
  }
  return "?";
}

bool RealtimeSetupReport::ok() const noexcept {
  for (const OptionReport* r : {&scheduler, &memory_lock, &affinity}) {
    if (r->required && r->outcome == OptionOutcome::kRefused) return false;
  }
  return true;
}

std::string RealtimeSetupReport::Describe() const {
  std::string s;
  const std::pair<const char*, const OptionReport*> items[] = {
      {"SCHED_FIFO", &scheduler}, {"mlockall", &memory_lock}, {"CPU affinity", &affinity}};
  for (const auto& [name, r] : items) {
    s += name;
    s += ": ";
    s += ToString(r->outcome);
    if (r->required) s += " (required)";
    if (!r->detail.empty()) s += ": " + r->detail;
    s += "\n";
  }
  return s;
}

namespace {

OptionReport Refused(bool required, int error_number, const std::string& call) {
  OptionReport r;
  r.outcome = OptionOutcome::kRefused;
  r.required = required;
  r.error_number = error_number;
  r.detail = call + ": " + std::strerror(error_number);
  if (error_number == EPERM) r.detail += " (needs CAP_SYS_NICE / CAP_IPC_LOCK or rlimits)";
  return r;
}

}  // namespace

RealtimeSetupReport ApplyRealtimeOptions(const RealtimeOptions& options) {
  options.Validate();
  RealtimeSetupReport report;
  if (options.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      report.memory_lock = {OptionOutcome::kApplied, options.lock_memory_required, 0,
                            "MCL_CURRENT | MCL_FUTURE"};
    } else {
      report.memory_lock =
          Refused(options.lock_memory_required, errno, "mlockall(MCL_CURRENT | MCL_FUTURE)");
    }
  }
  if (!options.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    std::string list;
    for (int c : options.cpus) {
      CPU_SET(static_cast<std::size_t>(c), &set);
      if (!list.empty()) list += ',';
      list += std::to_string(c);
    }
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc == 0) {
      report.affinity = {OptionOutcome::kApplied, options.affinity_required, 0, "CPUs " + list};
    } else {
      report.affinity =
          Refused(options.affinity_required, rc, "pthread_setaffinity_np(CPUs " + list + ")");
    }
  }
  if (options.fifo_priority > 0) {
    sched_param param{};
    param.sched_priority = options.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    const std::string what = "SCHED_FIFO priority " + std::to_string(options.fifo_priority);
    if (rc == 0) {
      report.scheduler = {OptionOutcome::kApplied, options.fifo_required, 0, what};
    } else {
      report.scheduler = Refused(options.fifo_required, rc, "pthread_setschedparam(" + what + ")");
    }
  }
  return report;
}

// --------------------------------------------------------------------- loop --

RealtimeLoop::RealtimeLoop(RealtimeOptions options, Step step, LoopClock* clock)
    : options_(std::move(options)),
      step_(std::move(step)),
      clock_(clock != nullptr ? clock : &MonotonicLoopClock::Instance()) {
  options_.Validate();
  if (!step_) throw std::invalid_argument("realtime loop: empty step function");
}

RealtimeLoop::~RealtimeLoop() {
  RequestStop();
  if (thread_.joinable()) thread_.join();
}

bool RealtimeLoop::StopRequested() const noexcept {
  return stop_.load(std::memory_order_relaxed) ||
         (options_.stop_flag != nullptr &&
          options_.stop_flag->load(std::memory_order_relaxed) != 0);
}

RealtimeSetupReport RealtimeLoop::Run() {
  setup_ = ApplyRealtimeOptions(options_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    setup_done_ = true;
  }
  cv_.notify_all();
  if (setup_.ok()) Cycles();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    finished_.store(true, std::memory_order_release);
  }
  cv_.notify_all();
  return setup_;
}

RealtimeSetupReport RealtimeLoop::Start() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (thread_.joinable() || setup_done_) {
      throw std::logic_error("RealtimeLoop::Start: the loop has already been started");
    }
  }
  thread_ = std::thread([this] { (void)Run(); });
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return setup_done_; });
  return setup_;
}

bool RealtimeLoop::Join(std::chrono::nanoseconds timeout) {
  if (!thread_.joinable()) return true;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_for(lock, timeout,
                      [this] { return finished_.load(std::memory_order_acquire); })) {
      return false;
    }
  }
  thread_.join();
  return true;
}

void RealtimeLoop::Cycles() noexcept {
  const std::int64_t period = options_.period_ns;
  std::int64_t release = clock_->NowNs();
  while (!StopRequested()) {
    // Sleep to the release (again after a signal interrupted the sleep).
    std::int64_t now = clock_->NowNs();
    while (now < release) {
      clock_->SleepUntilNs(release);
      if (StopRequested()) return;
      now = clock_->NowNs();
    }
    LoopTick tick;
    tick.cycle = stats_.cycles;
    tick.release_ns = release;
    tick.wake_ns = now;
    tick.deadline_ns = release + period;
    step_(tick);
    const std::int64_t end = clock_->NowNs();
    stats_.wake_latency.Add(now - release);
    stats_.step_time.Add(end - now);
    ++stats_.cycles;
    live_cycles_.store(stats_.cycles, std::memory_order_relaxed);
    if (end > tick.deadline_ns) {
      ++stats_.overruns;
      live_overruns_.store(stats_.overruns, std::memory_order_relaxed);
    }
    // The next release is the first one after the end of this step; releases in between are
    // skipped and counted (end == release is on time: that release is not skipped).
    release += period;
    if (end > release) {
      const std::int64_t missed = (end - release + period - 1) / period;
      stats_.skipped_periods += static_cast<std::uint64_t>(missed);
      release += missed * period;
    }
    if (options_.max_cycles != 0 && stats_.cycles >= options_.max_cycles) return;
  }
}

}  // namespace wheelleg::runtime
