#include "transport/mcap/mcap_reader.h"

#include <sys/stat.h>
#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <vector>

#include "core/check.h"

namespace tp::transport::mcap {
namespace {

constexpr uint64_t kRecordHeader = 9;               // opcode + uint64 length
constexpr uint64_t kFooterAndMagic = 9 + 20 + 8;    // footer record + magic
constexpr uint64_t kMaxRecord = uint64_t{1} << 32;  // 4 GiB: larger is taken as damage

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// Bounds-checked little-endian reads from one record's content; `ok` turns false at the first
// read past the end and stays false.
class Cursor {
 public:
  Cursor(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  bool ok() const { return ok_; }
  size_t pos() const { return pos_; }
  size_t left() const { return ok_ ? n_ - pos_ : 0; }
  const uint8_t* here() const { return p_ + pos_; }
  uint64_t Uint(int bytes) {
    if (!Need(bytes)) return 0;
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(p_[pos_ + i]) << (8 * i);
    pos_ += bytes;
    return v;
  }
  uint16_t U16() { return static_cast<uint16_t>(Uint(2)); }
  uint32_t U32() { return static_cast<uint32_t>(Uint(4)); }
  uint64_t U64() { return Uint(8); }
  std::string Str() {
    const uint32_t n = U32();
    if (!Need(n)) return {};
    std::string s(reinterpret_cast<const char*>(p_ + pos_), n);
    pos_ += n;
    return s;
  }
  std::map<std::string, std::string> StrMap() {
    const uint32_t n = U32();
    std::map<std::string, std::string> m;
    if (!Need(n)) return m;
    Cursor sub(p_ + pos_, n);
    while (sub.ok() && sub.left() > 0) {
      std::string k = sub.Str();
      std::string v = sub.Str();
      if (sub.ok()) m[k] = v;
    }
    ok_ = sub.ok();
    pos_ += n;
    return m;
  }
  bool Skip(uint64_t n) {
    if (!Need(n)) return false;
    pos_ += n;
    return true;
  }

 private:
  bool Need(uint64_t k) {
    if (!ok_ || k > n_ - pos_) ok_ = false;
    return ok_;
  }
  const uint8_t* p_;
  size_t n_;
  size_t pos_ = 0;
  bool ok_ = true;
};

bool ParseSchema(Cursor* c, McapSchema* s) {
  s->id = c->U16();
  s->name = c->Str();
  s->encoding = c->Str();
  s->data = c->Str();
  return c->ok();
}

bool ParseChannel(Cursor* c, McapChannel* ch) {
  ch->id = c->U16();
  ch->schema_id = c->U16();
  ch->topic = c->Str();
  ch->message_encoding = c->Str();
  ch->metadata = c->StrMap();
  return c->ok();
}

std::string Hex(uint8_t op) {
  char b[8];
  std::snprintf(b, sizeof(b), "0x%02X", op);
  return b;
}

class Scanner {
 public:
  Scanner(const std::string& path, const std::function<void(const McapMessageView&)>& on_message,
          const std::function<void(const McapChannel&, const McapSchema*)>& on_channel)
      : path_(path), on_message_(on_message), on_channel_(on_channel) {}

  McapScanResult Run() {
    file_.reset(std::fopen(path_.c_str(), "rb"));
    TP_THROW_UNLESS(file_ != nullptr,
                    "MCAP file '" << path_ << "': cannot open: " << std::strerror(errno));
    struct stat st {};
    TP_THROW_UNLESS(fstat(fileno(file_.get()), &st) == 0,
                    "MCAP file '" << path_ << "': cannot stat: " << std::strerror(errno));
    r_.file_size = static_cast<uint64_t>(st.st_size);
    uint8_t magic[8] = {};
    const size_t got = std::fread(magic, 1, 8, file_.get());
    TP_THROW_UNLESS(got == 8 && std::memcmp(magic, kMagic, 8) == 0,
                    "MCAP file '" << path_ << "': offset 0: not an MCAP file (" << got
                                  << " bytes read, the magic 89 4D 43 41 50 30 0D 0A expected)");
    pos_ = 8;
    // Header.
    uint8_t op = 0;
    if (!ReadRecord(&op)) return r_;
    TP_THROW_UNLESS(op == kOpHeader, "MCAP file '" << path_ << "': offset 8: the first record is "
                                                   << OpcodeName(op) << " (opcode " << Hex(op)
                                                   << "), not a Header: not an MCAP file");
    {
      Cursor c(buf_.data(), buf_.size());
      r_.profile = c.Str();
      r_.library = c.Str();
      if (!c.ok()) return Damage(record_start_, "Header record's strings run past the record");
    }
    // Data section.
    for (;;) {
      if (!ReadRecord(&op)) return r_;
      if (op == kOpDataEnd) {
        r_.data_end = true;
        break;
      }
      if (op == kOpFooter) return Footer();
      if (!DataRecord(op)) return r_;
    }
    // Summary and summary offsets up to the footer.
    for (;;) {
      if (!ReadRecord(&op)) return r_;
      if (op == kOpFooter) return Footer();
    }
  }

 private:
  McapScanResult& Damage(uint64_t offset, const std::string& what) {
    r_.damage_offset = offset;
    std::ostringstream s;
    s << "offset " << offset << ": " << what;
    r_.damage = s.str();
    return r_;
  }

  // Reads the record at pos_ into buf_ (content only). False (damage recorded) when the file ends
  // inside it, at a record boundary before the data end, or the opcode is 0.
  bool ReadRecord(uint8_t* op) {
    record_start_ = pos_;
    const uint64_t left = r_.file_size - pos_;
    if (left == 0) {
      Damage(pos_, std::string("the file ends here, without ") +
                       (r_.data_end ? "a Footer (the summary is incomplete)"
                                    : "a DataEnd record (the recording was not closed)"));
      return false;
    }
    uint8_t head[kRecordHeader];
    const size_t got = std::fread(head, 1, kRecordHeader, file_.get());
    if (got < kRecordHeader) {
      std::ostringstream s;
      s << "record header truncated (" << got << " of 9 bytes in the file)";
      Damage(pos_, s.str());
      return false;
    }
    *op = head[0];
    Cursor c(head + 1, 8);
    const uint64_t length = c.U64();
    if (*op == 0) {
      Damage(pos_, "invalid opcode 0x00 (a zeroed or corrupt region)");
      return false;
    }
    if (length > left - kRecordHeader || length > kMaxRecord) {
      std::ostringstream s;
      s << OpcodeName(*op) << " record (opcode " << Hex(*op) << ") declares " << length
        << " bytes of content, " << (left - kRecordHeader) << " remain in the file";
      Damage(pos_, s.str());
      return false;
    }
    buf_.resize(length);
    if (length > 0 && std::fread(buf_.data(), 1, length, file_.get()) != length) {
      Damage(pos_, std::string("read error: ") + std::strerror(errno));
      return false;
    }
    pos_ += kRecordHeader + length;
    return true;
  }

  // One data-section record in buf_. False (damage recorded) when it is malformed.
  bool DataRecord(uint8_t op) {
    const std::string where = std::string(OpcodeName(op)) + " record (opcode " + Hex(op) + ")";
    Cursor c(buf_.data(), buf_.size());
    switch (op) {
      case kOpSchema:
      case kOpChannel:
      case kOpMessage: {
        std::string why;
        if (!Definition(op, &c, &pending_, &why)) {
          Damage(record_start_, where + ": " + why);
          return false;
        }
        Deliver();
        return true;
      }
      case kOpChunk:
        return Chunk(&c, where);
      default:
        return true;  // message indexes, attachments, metadata: not needed here
    }
  }

  // A Schema, Channel or Message record from `c`; a message is queued in `out` (its data points
  // into the buffer being parsed). False with `why` when malformed or it refers to an unknown id.
  bool Definition(uint8_t op, Cursor* c, std::vector<McapMessageView>* out, std::string* why) {
    if (op == kOpSchema) {
      McapSchema s;
      if (!ParseSchema(c, &s)) return *why = "fields run past the record", false;
      if (s.id != 0) schemas_[s.id] = s;
      return true;
    }
    if (op == kOpChannel) {
      McapChannel ch;
      if (!ParseChannel(c, &ch)) return *why = "fields run past the record", false;
      if (ch.schema_id != 0 && !schemas_.count(ch.schema_id)) {
        std::ostringstream s;
        s << "channel " << ch.id << " ('" << ch.topic << "') refers to unknown schema "
          << ch.schema_id;
        *why = s.str();
        return false;
      }
      if (!channels_.count(ch.id)) new_channels_.push_back(ch);
      channels_[ch.id] = ch;
      return true;
    }
    McapMessageView m;
    m.channel_id = c->U16();
    m.sequence = c->U32();
    m.log_time = c->U64();
    m.publish_time = c->U64();
    if (!c->ok()) return *why = "shorter than a message header (22 bytes)", false;
    if (!channels_.count(m.channel_id)) {
      std::ostringstream s;
      s << "message on unknown channel " << m.channel_id;
      *why = s.str();
      return false;
    }
    m.data = c->here();
    m.size = c->left();
    out->push_back(m);
    return true;
  }

  // Commits the definitions and messages parsed since the last call.
  void Deliver() {
    r_.schemas = schemas_;
    for (const McapChannel& ch : new_channels_) {
      r_.channels[ch.id] = ch;
      const auto it = schemas_.find(ch.schema_id);
      if (on_channel_) on_channel_(ch, it == schemas_.end() ? nullptr : &it->second);
    }
    new_channels_.clear();
    for (const McapMessageView& m : pending_) {
      if (r_.messages == 0) r_.message_start_time = r_.message_end_time = m.log_time;
      r_.message_start_time = std::min(r_.message_start_time, m.log_time);
      r_.message_end_time = std::max(r_.message_end_time, m.log_time);
      ++r_.messages;
      ++r_.channel_messages[m.channel_id];
      if (on_message_) on_message_(m);
    }
    pending_.clear();
  }

  bool Chunk(Cursor* c, const std::string& where) {
    c->U64();  // message_start_time
    c->U64();  // message_end_time
    const uint64_t uncompressed_size = c->U64();
    const uint32_t crc = c->U32();
    const std::string compression = c->Str();
    const uint64_t records_size = c->U64();
    if (!c->ok() || records_size > c->left()) {
      Damage(record_start_, where + ": its records run past the record");
      return false;
    }
    const uint8_t* records = c->here();
    if (compression == "zstd") {
      if (uncompressed_size > kMaxRecord) {
        Damage(record_start_, where + ": uncompressed size " + std::to_string(uncompressed_size) +
                                  " is implausible");
        return false;
      }
      chunk_.resize(uncompressed_size);
      const size_t n = ZSTD_decompress(chunk_.data(), chunk_.size(), records, records_size);
      if (ZSTD_isError(n) || n != uncompressed_size) {
        Damage(record_start_,
               where + ": zstd data do not decompress to the declared " +
                   std::to_string(uncompressed_size) + " bytes (" +
                   (ZSTD_isError(n) ? ZSTD_getErrorName(n) : std::to_string(n) + " bytes") + ")");
        return false;
      }
    } else if (compression.empty()) {
      if (records_size != uncompressed_size) {
        Damage(record_start_, where + ": uncompressed records of " + std::to_string(records_size) +
                                  " bytes, declared " + std::to_string(uncompressed_size));
        return false;
      }
      chunk_.assign(records, records + records_size);
    } else {
      Damage(record_start_, where + ": unsupported compression '" + compression + "'");
      return false;
    }
    if (crc != 0) {
      const uint32_t actual = Crc32(chunk_.data(), chunk_.size());
      if (actual != crc) {
        char b[96];
        std::snprintf(b, sizeof(b), ": uncompressed CRC 0x%08X, the record says 0x%08X", actual,
                      crc);
        Damage(record_start_, where + b);
        return false;
      }
    }
    // Every inner record must be sound before any of its messages is delivered.
    Cursor in(chunk_.data(), chunk_.size());
    while (in.left() > 0) {
      const size_t inner = in.pos();
      const uint8_t op = static_cast<uint8_t>(in.Uint(1));
      const uint64_t length = in.U64();
      std::string why;
      if (!in.ok() || length > in.left()) {
        why = "record header or length runs past the chunk";
      } else {
        Cursor rec(in.here(), length);
        in.Skip(length);
        if (op == kOpSchema || op == kOpChannel || op == kOpMessage)
          Definition(op, &rec, &pending_, &why);
      }
      if (!why.empty()) {
        pending_.clear();
        new_channels_.clear();
        std::ostringstream s;
        s << where << ": inner record at uncompressed offset " << inner << ": " << why;
        Damage(record_start_, s.str());
        return false;
      }
    }
    Deliver();
    ++r_.chunks;
    return true;
  }

  McapScanResult& Footer() {
    if (buf_.size() != 20) return Damage(record_start_, "Footer record of the wrong length");
    uint8_t magic[8] = {};
    if (r_.file_size - pos_ < 8 || std::fread(magic, 1, 8, file_.get()) != 8 ||
        std::memcmp(magic, kMagic, 8) != 0)
      return Damage(pos_, "the closing magic is missing or wrong");
    r_.footer = true;
    r_.damage_offset = r_.file_size;
    return r_;
  }

  std::string path_;
  std::function<void(const McapMessageView&)> on_message_;
  std::function<void(const McapChannel&, const McapSchema*)> on_channel_;
  File file_;
  uint64_t pos_ = 0, record_start_ = 0;
  std::vector<uint8_t> buf_, chunk_;
  std::map<uint16_t, McapSchema> schemas_;
  std::map<uint16_t, McapChannel> channels_;
  std::vector<McapChannel> new_channels_;
  std::vector<McapMessageView> pending_;
  McapScanResult r_;
};

}  // namespace

McapScanResult ScanMcap(
    const std::string& path, const std::function<void(const McapMessageView&)>& on_message,
    const std::function<void(const McapChannel&, const McapSchema*)>& on_channel) {
  return Scanner(path, on_message, on_channel).Run();
}

bool ReadMcapSummary(const std::string& path, McapSummary* summary, std::string* why) {
  File f(std::fopen(path.c_str(), "rb"));
  TP_THROW_UNLESS(f != nullptr,
                  "MCAP file '" << path << "': cannot open: " << std::strerror(errno));
  struct stat st {};
  TP_THROW_UNLESS(fstat(fileno(f.get()), &st) == 0,
                  "MCAP file '" << path << "': cannot stat: " << std::strerror(errno));
  const auto size = static_cast<uint64_t>(st.st_size);
  uint8_t magic[8] = {};
  TP_THROW_UNLESS(std::fread(magic, 1, 8, f.get()) == 8 && std::memcmp(magic, kMagic, 8) == 0,
                  "MCAP file '" << path << "': offset 0: not an MCAP file");
  auto fail = [&](const std::string& w) {
    *why = w;
    return false;
  };
  if (size < 8 + kFooterAndMagic) return fail("shorter than a file with a footer");
  std::vector<uint8_t> tail(kFooterAndMagic);
  std::fseek(f.get(), static_cast<long>(size - kFooterAndMagic), SEEK_SET);
  if (std::fread(tail.data(), 1, tail.size(), f.get()) != tail.size())
    return fail("cannot read the footer");
  if (std::memcmp(tail.data() + 29, kMagic, 8) != 0 || tail[0] != kOpFooter)
    return fail("no footer and closing magic at the end (truncated or killed recording)");
  Cursor fc(tail.data() + 1, 28);
  const uint64_t length = fc.U64();
  const uint64_t summary_start = fc.U64();
  const uint64_t summary_offset_start = fc.U64();
  const uint32_t summary_crc = fc.U32();
  const uint64_t footer_start = size - kFooterAndMagic;
  if (length != 20) return fail("footer of the wrong length");
  if (summary_start == 0) return fail("the footer names no summary section");
  if (summary_start >= footer_start || summary_offset_start > footer_start)
    return fail("the footer's summary offsets lie outside the file");
  std::vector<uint8_t> s(footer_start - summary_start);
  std::fseek(f.get(), static_cast<long>(summary_start), SEEK_SET);
  if (std::fread(s.data(), 1, s.size(), f.get()) != s.size())
    return fail("cannot read the summary");
  if (summary_crc != 0) {
    const uint32_t crc = Crc32(tail.data(), 1 + 8 + 16, Crc32(s.data(), s.size()));
    if (crc != summary_crc) return fail("summary CRC mismatch");
  }
  Cursor c(s.data(), s.size());
  *summary = McapSummary();
  while (c.ok() && c.left() > 0) {
    const size_t at = c.pos();
    const uint8_t op = static_cast<uint8_t>(c.Uint(1));
    const uint64_t n = c.U64();
    if (!c.ok() || n > c.left())
      return fail("summary record at offset " + std::to_string(summary_start + at) +
                  " runs past the summary");
    Cursor rec(c.here(), n);
    c.Skip(n);
    if (op == kOpSchema) {
      McapSchema sc;
      if (ParseSchema(&rec, &sc)) summary->schemas[sc.id] = sc;
    } else if (op == kOpChannel) {
      McapChannel ch;
      if (ParseChannel(&rec, &ch)) summary->channels[ch.id] = ch;
    } else if (op == kOpStatistics) {
      summary->messages = rec.U64();
      rec.U16();
      rec.U32();
      rec.U32();
      rec.U32();
      summary->chunks = rec.U32();
      summary->message_start_time = rec.U64();
      summary->message_end_time = rec.U64();
      const uint32_t map_bytes = rec.U32();
      for (uint32_t i = 0; i + 10 <= map_bytes && rec.ok(); i += 10) {
        const uint16_t ch = rec.U16();
        summary->channel_messages[ch] = rec.U64();
      }
      if (!rec.ok()) return fail("Statistics record runs past its length");
    }
  }
  return true;
}

McapRepairReport RepairMcap(const std::string& in, const std::string& out,
                            const McapWriterOptions& options) {
  McapRepairReport report;
  McapWriter writer(out, options);
  std::map<uint16_t, uint16_t> schema_ids, channel_ids;  // input id -> output id
  report.scan = ScanMcap(
      in,
      [&](const McapMessageView& m) {
        writer.AddMessage(channel_ids.at(m.channel_id), m.sequence, m.log_time, m.publish_time,
                          m.data, m.size);
      },
      [&](const McapChannel& ch, const McapSchema* s) {
        uint16_t schema = 0;
        if (s != nullptr) {
          auto it = schema_ids.find(s->id);
          if (it == schema_ids.end())
            it = schema_ids.emplace(s->id, writer.AddSchema(s->name, s->encoding, s->data)).first;
          schema = it->second;
        }
        channel_ids[ch.id] = writer.AddChannel(schema, ch.topic, ch.message_encoding, ch.metadata);
      });
  writer.Close();
  report.written_bytes = writer.stats().file_bytes;
  return report;
}

}  // namespace tp::transport::mcap
