// WIT-motion IMU byte-stream parser (drivers/include/wheelleg/drivers/imu.hpp) on arbitrary
// bytes fed in arbitrary chunk sizes. Properties: no crash or sanitizer report; the statistics
// account for the stream (frames, skipped bytes); a completed sample is finite and within the
// protocol's scales (16 g, 2000 deg/s, 180 deg).
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "wheelleg/drivers/imu.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace wheelleg::drivers;
  using wheelleg::fuzz::Require;
  if (size == 0) return 0;
  // The first byte picks the chunk size (1..16) the rest is fed with.
  const std::size_t chunk = 1 + (data[0] % 16);
  WitParser parser;
  std::int64_t now_ns = 1'000'000;
  int samples = 0;
  for (std::size_t off = 1; off < size; off += chunk) {
    const std::size_t n = off + chunk <= size ? chunk : size - off;
    const int got = parser.Feed(data + off, n, now_ns);
    Require(got >= 0, "Feed returns a count");
    samples += got;
    now_ns += 1'000'000;
    if (got > 0) {
      const ImuSample& s = parser.sample();
      Require(s.status == ImuStatus::kOk, "a new sample is ok");
      for (double a : s.attitude_rad)
        Require(std::isfinite(a) && std::fabs(a) <= M_PI + 1e-9, "attitude within 180 deg");
      for (double w : s.angular_rate_radps)
        Require(std::isfinite(w) && std::fabs(w) <= 2000 * M_PI / 180 + 1e-9,
                "rate within 2000 deg/s");
      for (double g : s.acceleration_mps2)
        Require(std::isfinite(g) && std::fabs(g) <= 16 * 9.80665 + 1e-9,
                "acceleration within 16 g");
    }
  }
  const ImuStats& st = parser.stats();
  Require(st.samples == static_cast<std::uint64_t>(samples), "stats.samples counts Feed's samples");
  Require(st.samples <= st.frames_ok, "every sample ends an ok frame");
  // Every byte fed is skipped, part of an ok frame, or one of the < 11 of a partial frame held.
  const std::uint64_t accounted = st.skipped_bytes + st.frames_ok * WitParser::kFrameSize;
  Require(accounted <= size - 1 && accounted + WitParser::kFrameSize > size - 1,
          "skipped + frame bytes account for the stream");
  return 0;
}
