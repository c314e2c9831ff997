// PNG encoder (ISO/IEC 15948): signature, IHDR, one IDAT (zlib stream of filter-0 rows), IEND;
// each chunk length + type + data + CRC-32 (zlib's crc32, the PNG polynomial).
#include <zlib.h>

#include <cstdio>

#include "wheelleg/sim/render.hpp"

namespace wheelleg::sim {
namespace {

void PutU32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) {
    out->push_back(static_cast<std::uint8_t>((v >> shift) & 0xffu));
  }
}

void PutChunk(std::vector<std::uint8_t>* out, const char type[4],
              const std::vector<std::uint8_t>& data) {
  PutU32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t type_at = out->size();
  out->insert(out->end(), type, type + 4);
  out->insert(out->end(), data.begin(), data.end());
  const uLong crc =
      crc32(crc32(0L, Z_NULL, 0), out->data() + type_at, static_cast<uInt>(4 + data.size()));
  PutU32(out, static_cast<std::uint32_t>(crc));
}

}  // namespace

RenderResult WritePng(const std::string& path, const Image& image) {
  const std::size_t row = 3 * static_cast<std::size_t>(image.width);
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != row * static_cast<std::size_t>(image.height)) {
    return {false, "WritePng: image size " + std::to_string(image.width) + " x " +
                       std::to_string(image.height) + " does not match its " +
                       std::to_string(image.rgb.size()) + " bytes"};
  }
  // Raw scanlines, each preceded by filter type 0 (None).
  std::vector<std::uint8_t> raw;
  raw.reserve((row + 1) * static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) {
    raw.push_back(0);
    const auto* begin = image.rgb.data() + row * static_cast<std::size_t>(y);
    raw.insert(raw.end(), begin, begin + row);
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::vector<std::uint8_t> packed(packed_size);
  if (compress2(packed.data(), &packed_size, raw.data(), static_cast<uLong>(raw.size()), 6) !=
      Z_OK) {
    return {false, "WritePng: zlib compression failed"};
  }
  packed.resize(packed_size);
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<std::uint8_t> ihdr;
  PutU32(&ihdr, static_cast<std::uint32_t>(image.width));
  PutU32(&ihdr, static_cast<std::uint32_t>(image.height));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8-bit, truecolour, deflate, filter 0, no interlace
  PutChunk(&png, "IHDR", ihdr);
  PutChunk(&png, "IDAT", packed);
  PutChunk(&png, "IEND", {});
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return {false, "WritePng: cannot open '" + path + "' for writing"};
  const bool written = std::fwrite(png.data(), 1, png.size(), f) == png.size();
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) return {false, "WritePng: cannot write '" + path + "'"};
  return {true, ""};
}

}  // namespace wheelleg::sim
