// LK-TECH feedback decoder (drivers/include/wheelleg/drivers/lk_codec.hpp) on arbitrary frames
// and expected-command bytes. Properties: no crash or sanitizer report; an ok reply has motor
// ID 1..32 and the command it was asked for (or a state-layout command when 0 was given).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "wheelleg/drivers/lk_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace wheelleg::drivers;
  using wheelleg::fuzz::Require;
  CanFrame f;
  const std::size_t used = wheelleg::fuzz::FrameFromBytes(data, size, &f);
  const std::uint8_t expected = size > used ? data[used] : 0;
  for (std::uint8_t e : {expected, std::uint8_t{0}, std::uint8_t{0x9C}, std::uint8_t{0xA1}}) {
    LkFeedback fb;
    if (DecodeLkFeedback(f, e, &fb) == DecodeStatus::kOk) {
      Require(fb.motor_id >= 1 && fb.motor_id <= 32, "lk motor id 1..32");
      if (e != 0) {
        Require(fb.command == e, "lk reply echoes the expected command");
      } else {
        Require(fb.command == 0x9C || (fb.command >= 0xA1 && fb.command <= 0xA8),
                "lk state layout command");
      }
    }
  }
  return 0;
}
