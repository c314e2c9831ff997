// candump log lines (drivers/include/wheelleg/drivers/candump_log.hpp): ParseCandumpLine on
// every line of the input, and FrameDecoder (the presets' can: sections) on what parses.
// Properties: no crash or sanitizer report, no exception (both are documented not to throw for
// bad lines: the error string is the error path); a parsed frame keeps the CanFrame contract
// (DLC <= 8, identifier width); a failed parse explains itself; decoded fields are finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/drivers/candump_log.hpp"

namespace {

using namespace wheelleg::drivers;

std::vector<CanConfig>* g_configs = nullptr;

CanConfig LoadCan(const std::string& path) {
  const auto root = wheelleg::common::ConfigSection::LoadFile(path);
  for (const auto& k : root.Keys()) {
    if (k != "can") root.MarkRead(k);
  }
  return CanConfig::FromConfig(root.Section("can"));
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_configs = new std::vector<CanConfig>{LoadCan(WHEELLEG_SOURCE_DIR "/config/dm_balance.yaml"),
                                         LoadCan(WHEELLEG_SOURCE_DIR "/config/rm_infantry.yaml")};
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using wheelleg::fuzz::Require;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<FrameDecoder> decoders;
  for (const auto& c : *g_configs) decoders.emplace_back(c);
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    std::string error;
    const auto parsed = ParseCandumpLine(line, &error);
    if (!parsed) {
      Require(!error.empty(), "a rejected line has an error message");
      continue;
    }
    const CanFrame& f = parsed->frame;
    Require(f.dlc <= 8, "parsed DLC <= 8");
    Require(f.extended || f.error || f.id <= 0x7FF, "standard identifier has 11 bits");
    Require(f.id <= 0x1FFFFFFF, "identifier has at most 29 bits");
    Require(std::isfinite(parsed->time_s), "timestamp finite");
    for (auto& d : decoders) {
      const DecodedFrame out = d.Decode(parsed->interface, f);
      Require(!out.kind.empty(), "decoded frame has a kind");
      for (const auto& [name, value] : out.fields) {
        Require(!name.empty() && std::isfinite(value), "decoded field named and finite");
      }
    }
  }
  return 0;
}
