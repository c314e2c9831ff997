// drivers: codec encode/decode and a full 6-motor control cycle on the virtual bus
// (emulators answering), both presets. Times are host CPU time of the driver code; the
// virtual bus time (2 ms per cycle) is simulated, not slept.
#include <benchmark/benchmark.h>

#include "drivers_test_rig.hpp"
#include "wheelleg/drivers/dji_codec.hpp"
#include "wheelleg/drivers/dm_codec.hpp"
#include "wheelleg/drivers/lk_codec.hpp"

namespace wheelleg::drivers {
namespace {

const DmLimits kJ4310{12.5, 30.0, 10.0};

void BM_DmEncodeMit(benchmark::State& state) {
  CanFrame f;
  double t = 0.0;
  for ([[maybe_unused]] auto _ : state) {
    t += 0.001;
    if (t > 10.0) t = -10.0;
    benchmark::DoNotOptimize(EncodeDmMit(1, kJ4310, {0.0, 0.0, 0.0, 0.0, t}, &f));
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_DmEncodeMit);

void BM_DmDecodeFeedback(benchmark::State& state) {
  CanFrame f;
  f.id = 0x11;
  f.dlc = 8;
  f.data = {0x11, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20};
  DmFeedback fb;
  for ([[maybe_unused]] auto _ : state) {
    benchmark::DoNotOptimize(f.data);
    benchmark::DoNotOptimize(DecodeDmFeedback(f, kJ4310, &fb));
    benchmark::DoNotOptimize(fb);
  }
}
BENCHMARK(BM_DmDecodeFeedback);

void BM_C620EncodeGroup(benchmark::State& state) {
  CanFrame f;
  std::array<std::int16_t, 4> raw{};
  double a = 0.0;
  for ([[maybe_unused]] auto _ : state) {
    a += 0.01;
    if (a > 20.0) a = -20.0;
    (void)C620CurrentToRaw(a, &raw[0]);
    benchmark::DoNotOptimize(EncodeC620Group(0x200, raw, &f));
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_C620EncodeGroup);

void BM_C620DecodeFeedback(benchmark::State& state) {
  CanFrame f;
  f.id = 0x201;
  f.dlc = 8;
  f.data = {0x1F, 0xFF, 0x01, 0xF4, 0xFC, 0x18, 0x28, 0x00};
  C620Feedback fb;
  for ([[maybe_unused]] auto _ : state) {
    benchmark::DoNotOptimize(f.data);
    benchmark::DoNotOptimize(DecodeC620Feedback(f, &fb));
    benchmark::DoNotOptimize(fb);
  }
}
BENCHMARK(BM_C620DecodeFeedback);

void BM_LkEncodeTorque(benchmark::State& state) {
  CanFrame f;
  std::int32_t iq = 0;
  for ([[maybe_unused]] auto _ : state) {
    iq = (iq + 7) % 4000 - 2000;
    benchmark::DoNotOptimize(EncodeLkTorque(1, iq, 2000, &f));
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_LkEncodeTorque);

void BM_LkDecodeReply(benchmark::State& state) {
  CanFrame f;
  f.id = 0x141;
  f.dlc = 8;
  f.data = {0xA1, 0x28, 0x64, 0x00, 0x68, 0x01, 0x00, 0x80};
  LkFeedback fb;
  for ([[maybe_unused]] auto _ : state) {
    benchmark::DoNotOptimize(f.data);
    benchmark::DoNotOptimize(DecodeLkFeedback(f, 0, &fb));
    benchmark::DoNotOptimize(fb);
  }
}
BENCHMARK(BM_LkDecodeReply);

// One 2 ms control period for all six motors: SetTorque x 6, then per bus send, receive to the
// deadline (emulators reply on the virtual bus), decode, watchdog.
void SixMotorCycle(benchmark::State& state, const char* robot) {
  test::Rig rig(test::LoadCanConfig(robot));
  rig.BringUp();
  std::vector<std::pair<MotorBus*, std::size_t>> motors;
  for (auto& b : rig.buses) {
    for (std::size_t i = 0; i < b->size(); ++i) motors.push_back({b.get(), i});
  }
  if (motors.size() != 6) state.SkipWithError("expected 6 motors");
  double t = 0.0;
  std::int64_t frames = 0;
  for ([[maybe_unused]] auto _ : state) {
    t = t > 0.5 ? -0.5 : t + 0.001;
    for (auto& [b, i] : motors) (void)b->SetTorque(i, t);
    rig.Cycle();
    for (const auto& r : rig.last_reports) frames += r.frames_sent + r.frames_received;
  }
  state.counters["frames_per_cycle"] =
      benchmark::Counter(static_cast<double>(frames) / static_cast<double>(state.iterations()));
  for (const char* name : {"left_hip_front", "right_wheel"}) {
    if (rig.State(name).lifecycle != Lifecycle::kActive)
      state.SkipWithError("motor left active state");
  }
}
// The presets are found through the source path compiled in (bench/CMakeLists.txt), so the
// program runs from any working directory.
void BM_SixMotorCycleDmBalance(benchmark::State& state) {
  SixMotorCycle(state, WHEELLEG_SOURCE_DIR "/config/dm_balance.yaml");
}
void BM_SixMotorCycleRmInfantry(benchmark::State& state) {
  SixMotorCycle(state, WHEELLEG_SOURCE_DIR "/config/rm_infantry.yaml");
}
BENCHMARK(BM_SixMotorCycleDmBalance);
BENCHMARK(BM_SixMotorCycleRmInfantry);

}  // namespace
}  // namespace wheelleg::drivers
