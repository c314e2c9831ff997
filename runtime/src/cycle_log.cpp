#include "wheelleg/runtime/cycle_log.hpp"

#include <array>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::runtime {
namespace {

static_assert(std::is_trivially_copyable_v<CycleRecord>);
#define WHEELLEG_COUNT_FIELD(name, unit, type) +1  // NOLINT(bugprone-macro-parentheses): a term
constexpr std::size_t kCycleFieldCount = 0 WHEELLEG_CYCLE_FIELDS(WHEELLEG_COUNT_FIELD);
#undef WHEELLEG_COUNT_FIELD
static_assert(sizeof(CycleRecord) == 8 * kCycleFieldCount, "every field is 8 bytes, no padding");

constexpr std::array<std::uint32_t, 256> MakeCrcTable() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = MakeCrcTable();

void PutU32(std::uint32_t v, std::vector<std::uint8_t>* out) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

std::uint32_t GetU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

std::uint64_t GetU64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

LogParseResult Error(std::size_t offset, const std::string& what) {
  LogParseResult r;
  r.error = "offset " + std::to_string(offset) + ": " + what;
  r.error_offset = offset;
  return r;
}

static_assert(std::endian::native == std::endian::little,
              "the log stores native little-endian doubles");

}  // namespace

const std::vector<LogField>& CycleRecordFields() {
#define WHEELLEG_FIELD_ENTRY(name, unit, type) \
  LogField{#name, unit, static_cast<LogFieldType>(#type[0])},
  static const std::vector<LogField> fields{WHEELLEG_CYCLE_FIELDS(WHEELLEG_FIELD_ENTRY)};
#undef WHEELLEG_FIELD_ENTRY
  return fields;
}

std::uint32_t Crc32(std::span<const std::uint8_t> bytes) noexcept {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::uint8_t b : bytes) c = kCrcTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::vector<std::uint8_t> EncodeLogHeader(const std::vector<LogField>& fields) {
  std::vector<std::uint8_t> h(std::begin(kLogMagic), std::end(kLogMagic));
  PutU32(kLogVersion, &h);
  PutU32(static_cast<std::uint32_t>(fields.size()), &h);
  PutU32(static_cast<std::uint32_t>(8 + 8 * fields.size()), &h);
  const std::size_t size_at = h.size();
  PutU32(0, &h);  // header_size, patched below
  for (const LogField& f : fields) {
    h.push_back(static_cast<std::uint8_t>(f.type));
    h.push_back(static_cast<std::uint8_t>(f.name.size()));
    h.insert(h.end(), f.name.begin(), f.name.end());
    h.push_back(static_cast<std::uint8_t>(f.unit.size()));
    h.insert(h.end(), f.unit.begin(), f.unit.end());
  }
  const auto size = static_cast<std::uint32_t>(h.size());
  for (int i = 0; i < 4; ++i) h[size_at + i] = static_cast<std::uint8_t>(size >> (8 * i));
  return h;
}

void EncodeLogRecord(std::span<const std::uint8_t> values, std::vector<std::uint8_t>* out) {
  PutU32(kRecordSync, out);
  PutU32(Crc32(values), out);
  out->insert(out->end(), values.begin(), values.end());
}

double ParsedLog::Value(std::size_t record, std::size_t field) const {
  const std::uint64_t w = words[record * fields.size() + field];
  if (fields[field].type == LogFieldType::kUint64) return static_cast<double>(w);
  double d;
  std::memcpy(&d, &w, sizeof d);
  return d;
}

int ParsedLog::FieldIndex(std::string_view name) const {
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (fields[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

LogParseResult ParseLog(std::span<const std::uint8_t> b) {
  constexpr std::size_t kFixed = 8 + 4 * 4;
  if (b.size() < kFixed) {
    return Error(b.size(), "truncated header: " + std::to_string(b.size()) + " of at least " +
                               std::to_string(kFixed) + " bytes");
  }
  if (std::memcmp(b.data(), kLogMagic, 8) != 0) return Error(0, "not a wheelleg log (bad magic)");
  const std::uint32_t version = GetU32(&b[8]);
  if (version != kLogVersion) {
    return Error(8, "unsupported log version " + std::to_string(version) + " (expected " +
                        std::to_string(kLogVersion) + ")");
  }
  const std::uint32_t count = GetU32(&b[12]);
  const std::uint32_t record_size = GetU32(&b[16]);
  const std::uint32_t header_size = GetU32(&b[20]);
  if (count == 0 || count > 4096) {
    return Error(12, "field count " + std::to_string(count) + " not in [1, 4096]");
  }
  if (record_size != 8 + 8ull * count) {
    return Error(16, "record size " + std::to_string(record_size) + " != 8 + 8 * field count (" +
                         std::to_string(8 + 8ull * count) + ")");
  }
  if (header_size < kFixed || header_size > b.size()) {
    return Error(header_size < kFixed ? 20 : b.size(), "truncated header: header size " +
                                                           std::to_string(header_size) + ", file " +
                                                           std::to_string(b.size()) + " bytes");
  }
  LogParseResult r;
  ParsedLog& log = r.log;
  log.record_size = record_size;
  std::size_t at = kFixed;
  for (std::uint32_t i = 0; i < count; ++i) {
    LogField f;
    if (at + 2 > header_size)
      return Error(at, "truncated field table at field " + std::to_string(i));
    const std::uint8_t type = b[at];
    if (type != 'f' && type != 'u') {
      return Error(at,
                   "field " + std::to_string(i) + ": unknown type byte " + std::to_string(type));
    }
    f.type = static_cast<LogFieldType>(type);
    const std::size_t name_len = b[at + 1];
    at += 2;
    if (name_len == 0 || at + name_len + 1 > header_size) {
      return Error(at, "field " + std::to_string(i) + ": bad or truncated name");
    }
    f.name.assign(reinterpret_cast<const char*>(&b[at]), name_len);
    at += name_len;
    const std::size_t unit_len = b[at];
    at += 1;
    if (at + unit_len > header_size) {
      return Error(at, "field " + std::to_string(i) + " (" + f.name + "): truncated unit");
    }
    f.unit.assign(reinterpret_cast<const char*>(&b[at]), unit_len);
    at += unit_len;
    log.fields.push_back(std::move(f));
  }
  if (at != header_size) {
    return Error(at, "header size " + std::to_string(header_size) + " does not match its " +
                         std::to_string(at) + " bytes of fields");
  }
  const std::size_t body = b.size() - header_size;
  const std::size_t n = body / record_size;
  log.words.reserve(n * count);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t off = header_size + k * record_size;
    if (GetU32(&b[off]) != kRecordSync) {
      return Error(off, "record " + std::to_string(k) + ": bad sync word (corrupt log)");
    }
    const std::span<const std::uint8_t> values = b.subspan(off + 8, record_size - 8);
    if (GetU32(&b[off + 4]) != Crc32(values)) {
      return Error(off, "record " + std::to_string(k) + ": checksum mismatch (corrupt log)");
    }
    for (std::uint32_t i = 0; i < count; ++i) log.words.push_back(GetU64(&values[8 * i]));
  }
  const std::size_t tail = body - n * record_size;
  if (tail != 0) {
    return Error(header_size + n * record_size, "truncated record " + std::to_string(n) + ": " +
                                                    std::to_string(tail) + " of " +
                                                    std::to_string(record_size) + " bytes");
  }
  log.record_count = n;
  r.ok = true;
  return r;
}

LogParseResult ReadLogFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    LogParseResult r;
    r.error = path + ": cannot open: " + std::strerror(errno);
    return r;
  }
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  LogParseResult r = ParseLog(bytes);
  if (!r.ok) r.error = path + ": " + r.error;
  return r;
}

LogWriter::LogWriter(const std::string& path)
    : queue_(std::make_unique<SpscQueue<CycleRecord, kQueueSize>>()) {
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) {
    throw common::ConfigError("log file " + path + ": cannot create: " + std::strerror(errno));
  }
  const std::vector<std::uint8_t> header = EncodeLogHeader(CycleRecordFields());
  if (std::fwrite(header.data(), 1, header.size(), file_) != header.size()) {
    std::fclose(file_);
    throw common::ConfigError("log file " + path + ": cannot write the header");
  }
  thread_ = std::thread([this] { Run(); });
}

LogWriter::~LogWriter() { Close(); }

bool LogWriter::Push(const CycleRecord& record) noexcept {
  if (queue_->TryPush(record)) return true;
  dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void LogWriter::Drain(std::vector<std::uint8_t>* buffer) {
  CycleRecord r;
  while (queue_->TryPop(&r)) {
    buffer->clear();
    EncodeLogRecord({reinterpret_cast<const std::uint8_t*>(&r), sizeof r}, buffer);
    if (std::fwrite(buffer->data(), 1, buffer->size(), file_) != buffer->size()) {
      write_failed_.store(true, std::memory_order_relaxed);
    } else {
      written_.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

void LogWriter::Run() {
  std::vector<std::uint8_t> buffer;
  buffer.reserve(sizeof(CycleRecord) + 8);
  while (!stop_.load(std::memory_order_acquire)) {
    Drain(&buffer);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  Drain(&buffer);  // the producer has stopped pushing by now (Close's contract)
  std::fflush(file_);
}

void LogWriter::Close() {
  if (!thread_.joinable()) return;
  stop_.store(true, std::memory_order_release);
  thread_.join();
  std::fclose(file_);
  file_ = nullptr;
}

}  // namespace wheelleg::runtime
