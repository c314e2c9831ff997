// DJI C620 feedback decoder and the multi-turn encoder unwrapper
// (drivers/include/wheelleg/drivers/dji_codec.hpp) on arbitrary frame sequences. Properties: no
// crash or sanitizer report (incl. signed overflow in the unwrapper); an ok feedback has ESC ID
// 1..8, angle 0..8191 and a finite current; the unwrapped count moves by at most half a turn per
// sample.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_support.hpp"
#include "wheelleg/drivers/dji_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace wheelleg::drivers;
  using wheelleg::fuzz::Require;
  EncoderUnwrapper unwrap(kDjiEncoderCounts);
  bool have_previous = false;
  std::int64_t previous = 0;
  std::size_t offset = 0;
  do {
    CanFrame f;
    offset += wheelleg::fuzz::FrameFromBytes(data + offset, size - offset, &f);
    C620Feedback fb;
    if (DecodeC620Feedback(f, &fb) == DecodeStatus::kOk) {
      Require(fb.esc_id >= 1 && fb.esc_id <= 8, "c620 esc id 1..8");
      Require(fb.angle_raw < kDjiEncoderCounts, "c620 angle 0..8191");
      Require(std::isfinite(fb.current_a) && std::fabs(fb.current_a) <= 2 * kC620CurrentMaxA,
              "c620 current finite and near its scale");
      const std::int64_t total = unwrap.Update(fb.angle_raw);
      if (have_previous) {
        Require(std::llabs(total - previous) <= kDjiEncoderCounts / 2,
                "unwrapped step at most half a turn");
      }
      Require(total == unwrap.total_counts(), "Update returns total_counts");
      have_previous = true;
      previous = total;
    }
  } while (offset < size);
  return 0;
}
