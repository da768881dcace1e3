#include "transport/mcap/mcap_writer.h"

#include <zstd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include "core/check.h"

namespace tp::transport::mcap {
namespace {

// Slicing-by-8 tables of the reflected CRC-32 polynomial 0xEDB88320.
struct CrcTables {
  std::array<std::array<uint32_t, 256>, 8> t{};
  CrcTables() {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1U) ? (0xEDB88320U ^ (c >> 1)) : (c >> 1);
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i)
      for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFU];
  }
};
const CrcTables& Tables() {
  static const CrcTables tables;
  return tables;
}

uint32_t Load32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

}  // namespace

const char* OpcodeName(uint8_t op) {
  switch (op) {
    case kOpHeader:
      return "Header";
    case kOpFooter:
      return "Footer";
    case kOpSchema:
      return "Schema";
    case kOpChannel:
      return "Channel";
    case kOpMessage:
      return "Message";
    case kOpChunk:
      return "Chunk";
    case kOpMessageIndex:
      return "MessageIndex";
    case kOpChunkIndex:
      return "ChunkIndex";
    case kOpAttachment:
      return "Attachment";
    case kOpAttachmentIndex:
      return "AttachmentIndex";
    case kOpStatistics:
      return "Statistics";
    case kOpMetadata:
      return "Metadata";
    case kOpMetadataIndex:
      return "MetadataIndex";
    case kOpSummaryOffset:
      return "SummaryOffset";
    case kOpDataEnd:
      return "DataEnd";
    default:
      return "unknown";
  }
}

uint32_t Crc32(const void* data, size_t size, uint32_t crc) {
  const auto& t = Tables().t;
  const auto* p = static_cast<const uint8_t*>(data);
  uint32_t c = ~crc;
  while (size >= 8) {
    const uint32_t a = Load32(p) ^ c;
    const uint32_t b = Load32(p + 4);
    c = t[7][a & 0xFFU] ^ t[6][(a >> 8) & 0xFFU] ^ t[5][(a >> 16) & 0xFFU] ^ t[4][a >> 24] ^
        t[3][b & 0xFFU] ^ t[2][(b >> 8) & 0xFFU] ^ t[1][(b >> 16) & 0xFFU] ^ t[0][b >> 24];
    p += 8;
    size -= 8;
  }
  while (size-- > 0) c = t[0][(c ^ *p++) & 0xFFU] ^ (c >> 8);
  return ~c;
}

namespace {
constexpr uint32_t kPoly = 0xEDB88320U;  // reflected: bit 31 is x^0, bit 0 is x^31

// a * b mod P, both polynomials in the reflected representation.
uint32_t MulModP(uint32_t a, uint32_t b) {
  uint32_t product = 0;
  for (uint32_t m = 1U << 31; m != 0; m >>= 1) {  // a's terms from x^0 up
    if (a & m) product ^= b;
    b = (b & 1U) ? (b >> 1) ^ kPoly : b >> 1;  // b *= x
  }
  return product;
}
}  // namespace

uint32_t Crc32Combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b) {
  // x^(8 size_b) mod P by square-and-multiply over the bits of 8 size_b.
  uint32_t power = 1U << 31;   // x^0
  uint32_t square = 1U << 30;  // x^1, then x^2, x^4, ...
  for (uint64_t e = size_b * 8; e != 0; e >>= 1) {
    if (e & 1U) power = MulModP(power, square);
    square = MulModP(square, square);
  }
  return MulModP(crc_a, power) ^ crc_b;
}

void PutU16(std::vector<uint8_t>* b, uint16_t v) {
  b->push_back(static_cast<uint8_t>(v));
  b->push_back(static_cast<uint8_t>(v >> 8));
}
void PutU32(std::vector<uint8_t>* b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b->push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void PutU64(std::vector<uint8_t>* b, uint64_t v) {
  for (int i = 0; i < 8; ++i) b->push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void PutString(std::vector<uint8_t>* b, const std::string& s) {
  PutU32(b, static_cast<uint32_t>(s.size()));
  b->insert(b->end(), s.begin(), s.end());
}
void PutStringMap(std::vector<uint8_t>* b, const std::map<std::string, std::string>& m) {
  uint32_t n = 0;
  for (const auto& [k, v] : m) n += static_cast<uint32_t>(8 + k.size() + v.size());
  PutU32(b, n);
  for (const auto& [k, v] : m) {
    PutString(b, k);
    PutString(b, v);
  }
}

void McapWriterOptions::Check() const {
  TP_THROW_UNLESS(compression == "zstd" || compression.empty(),
                  "McapWriterOptions.compression '" << compression << "': must be zstd or empty");
  TP_THROW_UNLESS(zstd_level >= 1 && zstd_level <= 19,
                  "McapWriterOptions.zstd_level " << zstd_level << ": must lie in 1..19");
  TP_THROW_UNLESS(chunk_size >= 1024 && chunk_size <= (size_t{1} << 30),
                  "McapWriterOptions.chunk_size " << chunk_size << ": must lie in 1 KiB..1 GiB");
  TP_THROW_UNLESS(min_saving >= 0 && min_saving < 1,
                  "McapWriterOptions.min_saving " << min_saving << ": must lie in [0, 1)");
  TP_THROW_UNLESS(skip_chunks_after_poor >= 0, "McapWriterOptions.skip_chunks_after_poor "
                                                   << skip_chunks_after_poor << ": must be >= 0");
}

McapWriter::McapWriter(const std::string& path, const McapWriterOptions& options)
    : path_(path), options_(options) {
  options_.Check();
  file_ = std::fopen(path.c_str(), "wb");
  TP_THROW_UNLESS(file_ != nullptr,
                  "MCAP file '" << path << "': cannot create: " << std::strerror(errno));
  if (options_.compression == "zstd") {
    zstd_ = ZSTD_createCCtx();
    TP_CHECK(zstd_ != nullptr);
    ZSTD_CCtx_setParameter(static_cast<ZSTD_CCtx*>(zstd_), ZSTD_c_compressionLevel,
                           options_.zstd_level);
  }
  Write(kMagic, sizeof(kMagic));
  std::vector<uint8_t> header;
  PutString(&header, options_.profile);
  PutString(&header, options_.library);
  WriteRecord(kOpHeader, header);
  chunk_.reserve(options_.chunk_size + 65536);
}

McapWriter::~McapWriter() {
  try {
    Close();
  } catch (const std::exception&) {  // NOLINT(bugprone-empty-catch): a destructor must not throw
  }
  if (file_ != nullptr) std::fclose(file_);
  if (zstd_ != nullptr) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zstd_));
}

void McapWriter::Write(const void* data, size_t size) {
  TP_THROW_UNLESS(file_ != nullptr && !closed_, "MCAP file '" << path_ << "': already closed");
  if (size == 0) return;
  TP_THROW_UNLESS(std::fwrite(data, 1, size, file_) == size,
                  "MCAP file '" << path_ << "': write failed at offset " << offset_ << ": "
                                << std::strerror(errno));
  crc_ = Crc32(data, size, crc_);
  offset_ += size;
}

void McapWriter::WriteWithCrc(const void* data, size_t size, uint32_t crc) {
  TP_THROW_UNLESS(file_ != nullptr && !closed_, "MCAP file '" << path_ << "': already closed");
  if (size == 0) return;
  TP_THROW_UNLESS(std::fwrite(data, 1, size, file_) == size,
                  "MCAP file '" << path_ << "': write failed at offset " << offset_ << ": "
                                << std::strerror(errno));
  crc_ = Crc32Combine(crc_, crc, size);
  offset_ += size;
}

void McapWriter::WriteRecord(uint8_t op, const std::vector<uint8_t>& content) {
  record_.clear();
  record_.push_back(op);
  PutU64(&record_, content.size());
  Write(record_.data(), record_.size());
  Write(content.data(), content.size());
}

namespace {
std::vector<uint8_t> SchemaContent(const McapSchema& s) {
  std::vector<uint8_t> b;
  PutU16(&b, s.id);
  PutString(&b, s.name);
  PutString(&b, s.encoding);
  PutString(&b, s.data);  // uint32 length-prefixed bytes: the same layout as a string
  return b;
}
std::vector<uint8_t> ChannelContent(const McapChannel& c) {
  std::vector<uint8_t> b;
  PutU16(&b, c.id);
  PutU16(&b, c.schema_id);
  PutString(&b, c.topic);
  PutString(&b, c.message_encoding);
  PutStringMap(&b, c.metadata);
  return b;
}
}  // namespace

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::string& data) {
  TP_THROW_UNLESS(schemas_.size() < 65535, "MCAP file '" << path_ << "': more than 65535 schemas");
  McapSchema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};
  WriteRecord(kOpSchema, SchemaContent(s));
  schemas_.push_back(s);
  return s.id;
}

uint16_t McapWriter::AddChannel(uint16_t schema_id, const std::string& topic,
                                const std::string& message_encoding,
                                const std::map<std::string, std::string>& metadata) {
  TP_THROW_UNLESS(schema_id <= schemas_.size(), "MCAP file '" << path_ << "': channel '" << topic
                                                              << "': unknown schema id "
                                                              << schema_id);
  TP_THROW_UNLESS(channels_.size() < 65535,
                  "MCAP file '" << path_ << "': more than 65535 channels");
  McapChannel c{static_cast<uint16_t>(channels_.size()), schema_id, topic, message_encoding,
                metadata};
  WriteRecord(kOpChannel, ChannelContent(c));
  channels_.push_back(c);
  stats_.channel_messages[c.id] = 0;
  return c.id;
}

void McapWriter::AddMessage(uint16_t channel_id, uint32_t sequence, uint64_t log_time,
                            uint64_t publish_time, const uint8_t* data, size_t size) {
  TP_THROW_UNLESS(channel_id < channels_.size(),
                  "MCAP file '" << path_ << "': message on unknown channel id " << channel_id);
  if (!chunk_.empty() && chunk_.size() + size + 31 > options_.chunk_size) FlushChunk();
  if (chunk_message_index_.empty()) {
    chunk_start_time_ = log_time;
    chunk_end_time_ = log_time;
  }
  chunk_start_time_ = std::min(chunk_start_time_, log_time);
  chunk_end_time_ = std::max(chunk_end_time_, log_time);
  chunk_message_index_[channel_id].emplace_back(log_time, chunk_.size());
  chunk_.push_back(kOpMessage);
  PutU64(&chunk_, 2 + 4 + 8 + 8 + size);
  PutU16(&chunk_, channel_id);
  PutU32(&chunk_, sequence);
  PutU64(&chunk_, log_time);
  PutU64(&chunk_, publish_time);
  chunk_.insert(chunk_.end(), data, data + size);
  if (stats_.messages == 0) start_time_ = end_time_ = log_time;
  start_time_ = std::min(start_time_, log_time);
  end_time_ = std::max(end_time_, log_time);
  ++stats_.messages;
  stats_.message_bytes += size;
  ++stats_.channel_messages[channel_id];
}

void McapWriter::FlushChunk() {
  if (chunk_message_index_.empty()) return;
  const uint32_t crc = Crc32(chunk_.data(), chunk_.size());
  const uint8_t* records = chunk_.data();
  size_t records_size = chunk_.size();
  std::string compression;
  if (zstd_ != nullptr && skip_compression_ > 0) {
    --skip_compression_;
  } else if (zstd_ != nullptr) {
    compressed_.resize(ZSTD_compressBound(chunk_.size()));
    const size_t n = ZSTD_compress2(static_cast<ZSTD_CCtx*>(zstd_), compressed_.data(),
                                    compressed_.size(), chunk_.data(), chunk_.size());
    TP_CHECK(!ZSTD_isError(n));
    if (static_cast<double>(n) <=
        (1.0 - options_.min_saving) * static_cast<double>(chunk_.size())) {
      records = compressed_.data();
      records_size = n;
      compression = "zstd";
    } else {
      skip_compression_ = options_.skip_chunks_after_poor;
    }
  }
  if (zstd_ != nullptr && compression.empty()) ++stats_.chunks_stored_uncompressed;
  ChunkIndex ci{};
  ci.start_time = chunk_start_time_;
  ci.end_time = chunk_end_time_;
  ci.offset = offset_;
  ci.compressed_size = records_size;
  ci.uncompressed_size = chunk_.size();
  ci.compression = compression;
  std::vector<uint8_t> head;
  PutU64(&head, chunk_start_time_);
  PutU64(&head, chunk_end_time_);
  PutU64(&head, chunk_.size());
  PutU32(&head, crc);
  PutString(&head, compression);
  PutU64(&head, records_size);
  record_.clear();
  record_.push_back(kOpChunk);
  PutU64(&record_, head.size() + records_size);
  Write(record_.data(), record_.size());
  Write(head.data(), head.size());
  if (compression.empty())
    WriteWithCrc(records, records_size, crc);  // the uncompressed records' CRC, known
  else
    Write(records, records_size);
  ci.length = offset_ - ci.offset;
  const uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_message_index_) {
    ci.index_offsets[channel] = offset_;
    std::vector<uint8_t> b;
    PutU16(&b, channel);
    PutU32(&b, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      PutU64(&b, t);
      PutU64(&b, off);
    }
    WriteRecord(kOpMessageIndex, b);
  }
  ci.index_length = offset_ - index_start;
  TP_THROW_UNLESS(std::fflush(file_) == 0,
                  "MCAP file '" << path_ << "': flush failed: " << std::strerror(errno));
  chunk_indexes_.push_back(ci);
  ++stats_.chunks;
  stats_.uncompressed_chunk_bytes += chunk_.size();
  stats_.compressed_chunk_bytes += records_size;
  stats_.file_bytes = offset_;
  chunk_.clear();
  chunk_message_index_.clear();
}

void McapWriter::Close() {
  if (closed_ || file_ == nullptr) return;
  FlushChunk();
  std::vector<uint8_t> b;
  PutU32(&b, crc_);  // CRC of every byte from the file's start up to the DataEnd record
  WriteRecord(kOpDataEnd, b);

  const uint64_t summary_start = offset_;
  crc_ = 0;  // from here: the summary CRC
  struct Group {
    uint8_t op;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](uint8_t op, const std::vector<std::vector<uint8_t>>& contents) {
    if (contents.empty()) return;
    const uint64_t start = offset_;
    for (const auto& c : contents) WriteRecord(op, c);
    groups.push_back({op, start, offset_ - start});
  };
  std::vector<std::vector<uint8_t>> contents;
  for (const McapSchema& s : schemas_) contents.push_back(SchemaContent(s));
  group(kOpSchema, contents);
  contents.clear();
  for (const McapChannel& c : channels_) contents.push_back(ChannelContent(c));
  group(kOpChannel, contents);
  contents.clear();
  for (const ChunkIndex& ci : chunk_indexes_) {
    std::vector<uint8_t> c;
    PutU64(&c, ci.start_time);
    PutU64(&c, ci.end_time);
    PutU64(&c, ci.offset);
    PutU64(&c, ci.length);
    PutU32(&c, static_cast<uint32_t>(ci.index_offsets.size() * 10));
    for (const auto& [channel, off] : ci.index_offsets) {
      PutU16(&c, channel);
      PutU64(&c, off);
    }
    PutU64(&c, ci.index_length);
    PutString(&c, ci.compression);
    PutU64(&c, ci.compressed_size);
    PutU64(&c, ci.uncompressed_size);
    contents.push_back(c);
  }
  group(kOpChunkIndex, contents);
  contents.clear();
  {
    std::vector<uint8_t> c;
    PutU64(&c, stats_.messages);
    PutU16(&c, static_cast<uint16_t>(schemas_.size()));
    PutU32(&c, static_cast<uint32_t>(channels_.size()));
    PutU32(&c, 0);  // attachments
    PutU32(&c, 0);  // metadata
    PutU32(&c, static_cast<uint32_t>(chunk_indexes_.size()));
    PutU64(&c, start_time_);
    PutU64(&c, end_time_);
    PutU32(&c, static_cast<uint32_t>(stats_.channel_messages.size() * 10));
    for (const auto& [channel, n] : stats_.channel_messages) {
      PutU16(&c, channel);
      PutU64(&c, n);
    }
    contents.push_back(c);
  }
  group(kOpStatistics, contents);
  const uint64_t summary_offset_start = offset_;
  for (const Group& g : groups) {
    std::vector<uint8_t> c;
    c.push_back(g.op);
    PutU64(&c, g.start);
    PutU64(&c, g.length);
    WriteRecord(kOpSummaryOffset, c);
  }
  // Footer: the CRC covers its opcode, length and both offsets.
  std::vector<uint8_t> footer;
  footer.push_back(kOpFooter);
  PutU64(&footer, 8 + 8 + 4);
  PutU64(&footer, summary_start);
  PutU64(&footer, summary_offset_start);
  const uint32_t summary_crc = Crc32(footer.data(), footer.size(), crc_);
  PutU32(&footer, summary_crc);
  Write(footer.data(), footer.size());
  Write(kMagic, sizeof(kMagic));
  stats_.file_bytes = offset_;
  const bool flushed = std::fflush(file_) == 0;
  const bool closed_ok = std::fclose(file_) == 0;
  file_ = nullptr;
  closed_ = true;
  TP_THROW_UNLESS(flushed && closed_ok,
                  "MCAP file '" << path_ << "': close failed: " << std::strerror(errno));
}

}  // namespace tp::transport::mcap
