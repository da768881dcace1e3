// The MCAP writer against bytes derived by hand from the specification (https://mcap.dev/spec),
// zlib's crc32 and libzstd's decoder, and round trips through our reader.
#include "transport/mcap/mcap_writer.h"

#include <gtest/gtest.h>
#include <zlib.h>
#include <zstd.h>

#include <cstring>
#include <fstream>
#include <random>
#include <vector>

#include "core/check.h"
#include "core/test_support.h"
#include "transport/mcap/mcap_reader.h"

namespace tp::transport::mcap {
namespace {

using Bytes = std::vector<uint8_t>;

Bytes ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(f)), {});
}

uint64_t U64At(const Bytes& b, size_t at) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(b.at(at + i)) << (8 * i);
  return v;
}
uint32_t U32At(const Bytes& b, size_t at) {
  return static_cast<uint32_t>(U64At(b, at) & 0xFFFFFFFFU);
}

uint32_t ZlibCrc(const uint8_t* p, size_t n) {
  return static_cast<uint32_t>(crc32(0L, p, static_cast<uInt>(n)));
}

TEST(McapCrc32, KnownValueAndZlib) {
  // The CRC-32 check value of the catalogue (IEEE 802.3, as zlib): "123456789" -> 0xCBF43926.
  EXPECT_EQ(Crc32("123456789", 9), 0xCBF43926U);
  EXPECT_EQ(Crc32("", 0), 0U);
  std::mt19937 rng(18);
  Bytes data(100003);
  for (uint8_t& b : data) b = static_cast<uint8_t>(rng());
  for (size_t n : {size_t{1}, size_t{7}, size_t{8}, size_t{9}, size_t{4096}, data.size()})
    EXPECT_EQ(Crc32(data.data(), n), ZlibCrc(data.data(), n)) << n << " bytes";
  // Continued CRCs compose.
  EXPECT_EQ(Crc32(data.data() + 1000, data.size() - 1000, Crc32(data.data(), 1000)),
            ZlibCrc(data.data(), data.size()));
  // Combined CRCs equal zlib's CRC of the concatenation, for every split tried.
  for (size_t split : {size_t{0}, size_t{1}, size_t{3}, size_t{1000}, size_t{65536}, data.size()}) {
    const uint32_t a = ZlibCrc(data.data(), split);
    const uint32_t b = ZlibCrc(data.data() + split, data.size() - split);
    EXPECT_EQ(Crc32Combine(a, b, data.size() - split), ZlibCrc(data.data(), data.size()))
        << "split at " << split;
  }
}

// One schema, one channel, one message, no compression: every byte up to the DataEnd written out
// by hand from the specification's record tables.
TEST(McapWriter, KnownBytesUncompressed) {
  const std::string dir = tp::testing::MakeTempDir("mcap_known");
  const std::string path = dir + "/known.mcap";
  {
    McapWriterOptions o;
    o.profile = "ros2";
    o.library = "t";
    o.compression = "";
    McapWriter w(path, o);
    EXPECT_EQ(w.AddSchema("a/msg/B", "ros2msg", "int32 x"), 1);
    EXPECT_EQ(w.AddChannel(1, "/x", "cdr"), 0);
    const uint8_t payload[3] = {1, 2, 3};
    w.AddMessage(0, 7, 1000, 900, payload, 3);
    w.Close();
  }
  const Bytes f = ReadFile(path);
  const Bytes expected_start = {
      0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n',  // magic
      // Header: opcode 1, length 4+4 + 4+1 = 13, profile "ros2", library "t"
      0x01, 13, 0, 0, 0, 0, 0, 0, 0, 4, 0, 0, 0, 'r', 'o', 's', '2', 1, 0, 0, 0, 't',
      // Schema: opcode 3, length 2 + (4+7) + (4+7) + (4+7) = 35
      0x03, 35, 0, 0, 0, 0, 0, 0, 0, 1, 0,  // id 1
      7, 0, 0, 0, 'a', '/', 'm', 's', 'g', '/', 'B', 7, 0, 0, 0, 'r', 'o', 's', '2', 'm', 's', 'g',
      7, 0, 0, 0, 'i', 'n', 't', '3', '2', ' ', 'x',
      // Channel: opcode 4, length 2 + 2 + (4+2) + (4+3) + 4 (empty map) = 21
      0x04, 21, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0,  // id 0, schema 1
      2, 0, 0, 0, '/', 'x', 3, 0, 0, 0, 'c', 'd', 'r', 0, 0, 0, 0,
      // Chunk: opcode 6, length 8+8+8+4+(4+0)+8+34 = 74
      0x06, 74, 0, 0, 0, 0, 0, 0, 0, 0xE8, 3, 0, 0, 0, 0, 0, 0,  // start 1000
      0xE8, 3, 0, 0, 0, 0, 0, 0,                                 // end 1000
      34, 0, 0, 0, 0, 0, 0, 0};                                  // uncompressed size 34
  ASSERT_GE(f.size(), expected_start.size() + 4);
  EXPECT_EQ(Bytes(f.begin(), f.begin() + static_cast<long>(expected_start.size())), expected_start);
  size_t at = expected_start.size();
  const uint32_t chunk_crc = U32At(f, at);
  at += 4;
  const Bytes expected_chunk_tail = {
      0, 0, 0, 0,               // compression ""
      34, 0, 0, 0, 0, 0, 0, 0,  // records length 34
      // Message: opcode 5, length 2+4+8+8+3 = 25
      0x05, 25, 0, 0, 0, 0, 0, 0, 0, 0, 0, 7, 0, 0, 0,       // channel 0, sequence 7
      0xE8, 3, 0, 0, 0, 0, 0, 0, 0x84, 3, 0, 0, 0, 0, 0, 0,  // log 1000, publish 900
      1, 2, 3,
      // Message Index: opcode 7, length 2 + 4 + 16 = 22: channel 0, one (1000, offset 0)
      0x07, 22, 0, 0, 0, 0, 0, 0, 0, 0, 0, 16, 0, 0, 0, 0xE8, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
      0, 0,
      // Data End: opcode 15, length 4
      0x0F, 4, 0, 0, 0, 0, 0, 0, 0};
  ASSERT_GE(f.size(), at + expected_chunk_tail.size() + 4);
  EXPECT_EQ(Bytes(f.begin() + static_cast<long>(at),
                  f.begin() + static_cast<long>(at + expected_chunk_tail.size())),
            expected_chunk_tail);
  const size_t records_at = at + 12;
  EXPECT_EQ(chunk_crc, ZlibCrc(f.data() + records_at, 34)) << "chunk uncompressed_crc";
  at += expected_chunk_tail.size();
  const size_t data_end_at = at - 9;
  EXPECT_EQ(U32At(f, at), ZlibCrc(f.data(), data_end_at)) << "data_section_crc";
  const size_t summary_start = at + 4;

  // Footer and magic at the end.
  const size_t footer_at = f.size() - 37;
  EXPECT_EQ(Bytes(f.end() - 8, f.end()), Bytes(kMagic, kMagic + 8));
  EXPECT_EQ(f[footer_at], kOpFooter);
  EXPECT_EQ(U64At(f, footer_at + 1), 20U);
  EXPECT_EQ(U64At(f, footer_at + 9), summary_start);
  const uint64_t summary_offset_start = U64At(f, footer_at + 17);
  EXPECT_EQ(U32At(f, footer_at + 25),
            ZlibCrc(f.data() + summary_start, footer_at + 25 - summary_start))
      << "summary_crc";
  // Summary: Schema, Channel, ChunkIndex, Statistics, each group named by a Summary Offset.
  std::vector<uint8_t> ops;
  for (size_t p = summary_start; p < summary_offset_start; p += 9 + U64At(f, p + 1))
    ops.push_back(f[p]);
  EXPECT_EQ(ops, (std::vector<uint8_t>{kOpSchema, kOpChannel, kOpChunkIndex, kOpStatistics}));
  std::vector<uint8_t> groups;
  for (size_t p = summary_offset_start; p < footer_at; p += 9 + U64At(f, p + 1)) {
    EXPECT_EQ(f[p], kOpSummaryOffset);
    EXPECT_EQ(U64At(f, p + 1), 17U);
    groups.push_back(f[p + 9]);
    const uint64_t group_start = U64At(f, p + 10);
    EXPECT_EQ(f[group_start], f[p + 9]) << "group start points at a record of its opcode";
  }
  EXPECT_EQ(groups, ops);
  // Chunk Index: chunk at offset of the chunk record, length 9 + 74.
  const size_t ci = summary_start + (9 + 35) + (9 + 21);
  EXPECT_EQ(f[ci], kOpChunkIndex);
  EXPECT_EQ(U64At(f, ci + 9), 1000U);
  EXPECT_EQ(U64At(f, ci + 17), 1000U);
  EXPECT_EQ(f[U64At(f, ci + 25)], kOpChunk);
  EXPECT_EQ(U64At(f, ci + 33), 9U + 74U);
}

// A zstd chunk decoded by libzstd directly: its CRC, the message index offsets pointing at the
// Message records, and the messages.
TEST(McapWriter, ZstdChunkDecodesWithLibzstd) {
  const std::string path = tp::testing::MakeTempDir("mcap_zstd") + "/z.mcap";
  {
    McapWriter w(path);
    const uint16_t s = w.AddSchema("a/msg/B", "ros2msg", "uint8[] data");
    const uint16_t c0 = w.AddChannel(s, "/a", "cdr");
    const uint16_t c1 = w.AddChannel(s, "/b", "cdr");
    Bytes payload(500);
    for (int i = 0; i < 20; ++i) {
      std::fill(payload.begin(), payload.end(), static_cast<uint8_t>(i));
      w.AddMessage(i % 3 == 0 ? c1 : c0, static_cast<uint32_t>(i), 5000 + static_cast<uint64_t>(i),
                   4000, payload.data(), payload.size());
    }
    w.Close();
  }
  const Bytes f = ReadFile(path);
  size_t p = 8;
  while (f[p] != kOpChunk) p += 9 + U64At(f, p + 1);
  const uint64_t uncompressed_size = U64At(f, p + 9 + 16);
  const uint32_t crc = U32At(f, p + 9 + 24);
  const uint32_t comp_len = U32At(f, p + 9 + 28);
  ASSERT_EQ(comp_len, 4U);
  EXPECT_EQ(std::string(f.begin() + static_cast<long>(p + 9 + 32),
                        f.begin() + static_cast<long>(p + 9 + 36)),
            "zstd");
  const uint64_t records_len = U64At(f, p + 9 + 36);
  Bytes raw(uncompressed_size);
  const size_t n = ZSTD_decompress(raw.data(), raw.size(), f.data() + p + 9 + 44, records_len);
  ASSERT_FALSE(ZSTD_isError(n)) << ZSTD_getErrorName(n);
  ASSERT_EQ(n, uncompressed_size);
  EXPECT_EQ(crc, ZlibCrc(raw.data(), raw.size()));
  EXPECT_EQ(uncompressed_size, 20U * (9 + 22 + 500));
  // The message indexes follow the chunk; each offset points at a Message of that channel.
  size_t q = p + 9 + U64At(f, p + 1);
  int indexed = 0;
  while (f[q] == kOpMessageIndex) {
    const uint16_t channel = static_cast<uint16_t>(f[q + 9] | (f[q + 10] << 8));
    const uint32_t bytes = U32At(f, q + 11);
    for (uint32_t e = 0; e < bytes; e += 16) {
      const uint64_t log_time = U64At(f, q + 15 + e);
      const uint64_t off = U64At(f, q + 15 + e + 8);
      ASSERT_LT(off, raw.size());
      EXPECT_EQ(raw[off], kOpMessage);
      EXPECT_EQ(raw[off + 9] | (raw[off + 10] << 8), channel);
      EXPECT_EQ(U64At(raw, off + 15), log_time);
      ++indexed;
    }
    q += 9 + U64At(f, q + 1);
  }
  EXPECT_EQ(indexed, 20);
  EXPECT_EQ(f[q], kOpDataEnd);
}

TEST(McapWriter, RoundTripThroughReaderAndSummary) {
  const std::string path = tp::testing::MakeTempDir("mcap_rt") + "/rt.mcap";
  std::mt19937 rng(7);
  struct Sent {
    uint16_t channel;
    uint64_t t;
    Bytes data;
  };
  std::vector<Sent> sent;
  {
    McapWriterOptions o;
    o.chunk_size = 4096;
    McapWriter w(path, o);
    const uint16_t s1 = w.AddSchema("a/msg/A", "ros2msg", "int32 a");
    const uint16_t s2 = w.AddSchema("tp_dds::Region", "omgidl", "module tp_dds {};");
    w.AddChannel(s1, "/a", "cdr", {{"offered_qos_profiles", "- history: 3"}});
    w.AddChannel(s2, "tp_regions", "cdr");
    w.AddChannel(s1, "/c", "cdr");
    for (int i = 0; i < 1000; ++i) {
      Sent m{static_cast<uint16_t>(rng() % 3), 1'000'000'000ULL + 1000ULL * i, Bytes(rng() % 700)};
      for (uint8_t& b : m.data) b = static_cast<uint8_t>(rng());
      w.AddMessage(m.channel, static_cast<uint32_t>(i + 1), m.t, m.t - 5, m.data.data(),
                   m.data.size());
      sent.push_back(std::move(m));
    }
    w.Close();
    EXPECT_GT(w.stats().chunks, 50U);
  }
  size_t i = 0;
  int mismatches = 0;
  const McapScanResult r = ScanMcap(path, [&](const McapMessageView& m) {
    const Sent& s = sent.at(i++);
    if (m.channel_id != s.channel || m.log_time != s.t || m.publish_time != s.t - 5 ||
        m.sequence != i || Bytes(m.data, m.data + m.size) != s.data)
      ++mismatches;
  });
  EXPECT_EQ(i, sent.size());
  EXPECT_EQ(mismatches, 0);
  EXPECT_FALSE(r.damaged()) << r.damage;
  EXPECT_TRUE(r.data_end && r.footer);
  EXPECT_EQ(r.channels.at(0).metadata.at("offered_qos_profiles"), "- history: 3");
  EXPECT_EQ(r.schemas.at(2).encoding, "omgidl");
  McapSummary s;
  std::string why;
  ASSERT_TRUE(ReadMcapSummary(path, &s, &why)) << why;
  EXPECT_EQ(s.messages, 1000U);
  EXPECT_EQ(s.chunks, r.chunks);
  EXPECT_EQ(s.message_start_time, 1'000'000'000ULL);
  EXPECT_EQ(s.message_end_time, 1'000'000'000ULL + 999'000ULL);
  uint64_t total = 0;
  for (const auto& [c, n] : s.channel_messages) {
    EXPECT_EQ(n, r.channel_messages.at(c));
    total += n;
  }
  EXPECT_EQ(total, 1000U);
  EXPECT_EQ(s.channels.at(1).topic, "tp_regions");
}

// Chunks that zstd cannot shrink by min_saving are stored uncompressed, and the next
// skip_chunks_after_poor chunks are not tried; compressible chunks after that are compressed.
TEST(McapWriter, AdaptiveCompressionStoresIncompressibleChunksRaw) {
  const std::string path = tp::testing::MakeTempDir("mcap_adaptive") + "/a.mcap";
  constexpr int kRandomChunks = 20, kZeroChunks = 10;
  McapWriterOptions o;
  o.chunk_size = 4096;
  o.min_saving = 0.05;
  o.skip_chunks_after_poor = 3;  // tries at chunks 0, 4, 8, 12, 16, then 20 (zeros)
  uint64_t stored_raw = 0;
  {
    McapWriter w(path, o);
    const uint16_t c = w.AddChannel(0, "/x", "cdr");
    std::mt19937 rng(3);
    Bytes payload(3500);
    for (int k = 0; k < kRandomChunks + kZeroChunks; ++k) {
      for (uint8_t& b : payload) b = k < kRandomChunks ? static_cast<uint8_t>(rng()) : 0;
      w.AddMessage(c, static_cast<uint32_t>(k), 100 + static_cast<uint64_t>(k), 100, payload.data(),
                   payload.size());
      w.FlushChunk();
    }
    w.Close();
    stored_raw = w.stats().chunks_stored_uncompressed;
  }
  const Bytes f = ReadFile(path);
  std::vector<std::string> compression;
  for (size_t p = 8; f[p] != kOpDataEnd; p += 9 + U64At(f, p + 1)) {
    if (f[p] != kOpChunk) continue;
    const uint32_t n = U32At(f, p + 9 + 28);
    compression.emplace_back(f.begin() + static_cast<long>(p + 9 + 32),
                             f.begin() + static_cast<long>(p + 9 + 32 + n));
  }
  std::vector<std::string> expected(kRandomChunks, "");
  expected.resize(kRandomChunks + kZeroChunks, "zstd");
  EXPECT_EQ(compression, expected);
  EXPECT_EQ(stored_raw, static_cast<uint64_t>(kRandomChunks));
  const McapScanResult r = ScanMcap(path);
  EXPECT_FALSE(r.damaged()) << r.damage;
  EXPECT_EQ(r.messages, static_cast<uint64_t>(kRandomChunks + kZeroChunks));
}

TEST(McapWriter, EmptyFileIsValid) {
  const std::string path = tp::testing::MakeTempDir("mcap_empty") + "/e.mcap";
  McapWriter(path).Close();
  const McapScanResult r = ScanMcap(path);
  EXPECT_FALSE(r.damaged()) << r.damage;
  EXPECT_EQ(r.messages, 0U);
  McapSummary s;
  std::string why;
  EXPECT_TRUE(ReadMcapSummary(path, &s, &why)) << why;
}

TEST(McapWriter, BadCallsNameTheirFault) {
  const std::string dir = tp::testing::MakeTempDir("mcap_bad");
  McapWriterOptions o;
  o.compression = "lz4";
  EXPECT_NE(InputErrorMessage([&] {
              McapWriter w(dir + "/a.mcap", o);
            }).find("McapWriterOptions.compression 'lz4'"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              McapWriter w(dir + "/no/such/dir/a.mcap");
            }).find("no/such/dir/a.mcap': cannot create"),
            std::string::npos);
  McapWriter w(dir + "/b.mcap");
  EXPECT_NE(InputErrorMessage([&] { w.AddChannel(3, "/t", "cdr"); }).find("unknown schema id 3"),
            std::string::npos);
  const uint8_t b = 0;
  EXPECT_NE(InputErrorMessage([&] {
              w.AddMessage(0, 1, 1, 1, &b, 1);
            }).find("message on unknown channel id 0"),
            std::string::npos);
}

}  // namespace
}  // namespace tp::transport::mcap
