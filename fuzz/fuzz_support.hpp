#pragma once
/// @file fuzz_support.hpp
/// Shared by the libFuzzer targets: turning fuzzer bytes into a CanFrame, and the failure
/// report for a broken property (a decoder said ok but its output is out of its documented range).

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "wheelleg/drivers/can_transport.hpp"

namespace wheelleg::fuzz {

/// Bytes consumed by FrameFromBytes.
inline constexpr std::size_t kFrameBytes = 14;

/// byte 0: flags (bit 0 extended, bit 1 remote, bit 2 error frame); byte 1: DLC (mod 9: the
/// CanFrame contract is 0..8); bytes 2..5: identifier, little-endian (11 bits unless extended,
/// then 29); bytes 6..13: data. Missing bytes read as 0. Returns the bytes used.
inline std::size_t FrameFromBytes(const std::uint8_t* data, std::size_t size,
                                  drivers::CanFrame* frame) {
  std::uint8_t b[kFrameBytes] = {};
  const std::size_t n = size < kFrameBytes ? size : kFrameBytes;
  if (n > 0) std::memcpy(b, data, n);
  *frame = drivers::CanFrame{};
  frame->extended = (b[0] & 1) != 0;
  frame->remote = (b[0] & 2) != 0;
  frame->error = (b[0] & 4) != 0;
  frame->dlc = static_cast<std::uint8_t>(b[1] % 9);
  const std::uint32_t id =
      static_cast<std::uint32_t>(b[2]) | (static_cast<std::uint32_t>(b[3]) << 8) |
      (static_cast<std::uint32_t>(b[4]) << 16) | (static_cast<std::uint32_t>(b[5]) << 24);
  frame->id = frame->extended ? (id & 0x1FFFFFFFu) : (id & 0x7FFu);
  for (int i = 0; i < 8; ++i) frame->data[static_cast<std::size_t>(i)] = b[6 + i];
  return n;
}

/// A broken property is a finding: print it and abort (libFuzzer saves the input).
[[noreturn]] inline void Fail(const char* what) {
  std::fprintf(stderr, "fuzz property violated: %s\n", what);
  std::abort();
}

inline void Require(bool ok, const char* what) {
  if (!ok) Fail(what);
}

}  // namespace wheelleg::fuzz
