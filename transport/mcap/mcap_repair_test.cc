// Recovery of damaged MCAP files: a recording cut at any byte (what a SIGKILL or a full disk
// leaves) is repaired into a valid file with every complete chunk's messages; corruption is
// reported with its offset and record.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <vector>

#include "core/check.h"
#include "core/test_support.h"
#include "transport/mcap/mcap_reader.h"
#include "transport/mcap/mcap_writer.h"

namespace tp::transport::mcap {
namespace {

using Bytes = std::vector<uint8_t>;

Bytes ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(f)), {});
}
void WriteFile(const std::string& path, const Bytes& b, size_t n) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(n));
}

constexpr int kChunks = 6;
constexpr int kMessagesPerChunk = 10;

// A file of kChunks chunks of kMessagesPerChunk messages; chunk_end[k] is the offset where chunk
// k's message indexes end (the next chunk, or the DataEnd, starts there).
struct Fixture {
  std::string dir, path;
  std::vector<uint64_t> chunk_start, chunk_end;
  uint64_t data_end = 0;
  Bytes file;
  Fixture() {
    dir = tp::testing::MakeTempDir("mcap_repair");
    path = dir + "/whole.mcap";
    McapWriter w(path);
    const uint16_t s = w.AddSchema("std_msgs/msg/String", "ros2msg", "string data");
    const uint16_t a = w.AddChannel(s, "/a", "cdr");
    const uint16_t b = w.AddChannel(s, "/b", "cdr");
    Bytes payload(400);
    uint64_t t = 1'700'000'000'000'000'000ULL;
    for (int c = 0; c < kChunks; ++c) {
      chunk_start.push_back(0);  // set below from the file
      for (int m = 0; m < kMessagesPerChunk; ++m) {
        for (size_t i = 0; i < payload.size(); ++i)
          payload[i] = static_cast<uint8_t>(i * 7 + m + 13 * c);
        ++t;
        w.AddMessage(m % 2 == 0 ? a : b, static_cast<uint32_t>(c * kMessagesPerChunk + m), t, t,
                     payload.data(), payload.size());
      }
      w.FlushChunk();
      chunk_end.push_back(w.stats().file_bytes);
    }
    data_end = w.stats().file_bytes;
    w.Close();
    file = ReadFile(path);
    // The first chunk starts after the header, the schema and the two channels.
    chunk_start[0] = ChunkStartAfter(8);
    for (int c = 1; c < kChunks; ++c) chunk_start[c] = chunk_end[c - 1];
  }
  uint64_t ChunkStartAfter(uint64_t p) const {
    while (file.at(p) != kOpChunk) {
      uint64_t len = 0;
      for (int i = 0; i < 8; ++i) len |= static_cast<uint64_t>(file.at(p + 1 + i)) << (8 * i);
      p += 9 + len;
    }
    return p;
  }
};

TEST(McapRepair, TruncatedAtManyOffsetsKeepsEveryCompleteChunk) {
  const Fixture fx;
  // Cuts: inside the header, before the first chunk, inside a record header, in the middle of
  // each chunk, in each chunk's last message index, at each chunk's end, inside the summary, and
  // the closing magic.
  std::vector<uint64_t> cuts = {8 + 5, fx.chunk_start[0], fx.chunk_start[0] + 4};
  for (int c = 0; c < kChunks; ++c) {
    cuts.push_back((fx.chunk_start[c] + fx.chunk_end[c]) / 2);
    cuts.push_back(fx.chunk_end[c] - 1);
    cuts.push_back(fx.chunk_end[c]);
  }
  cuts.push_back(fx.data_end + 20);
  cuts.push_back(fx.file.size() - 1);
  for (size_t k = 0; k < cuts.size(); ++k) {
    SCOPED_TRACE("cut at byte " + std::to_string(cuts[k]) + " of " +
                 std::to_string(fx.file.size()));
    const std::string in = fx.dir + "/cut" + std::to_string(k) + ".mcap";
    const std::string out = fx.dir + "/fixed" + std::to_string(k) + ".mcap";
    WriteFile(in, fx.file, cuts[k]);
    const McapRepairReport rep = RepairMcap(in, out);
    EXPECT_TRUE(rep.scan.damaged());
    EXPECT_LE(rep.scan.damage_offset, cuts[k]);
    // The repaired file is whole, indexed and holds exactly the recovered messages.
    const McapScanResult again = ScanMcap(out);
    EXPECT_FALSE(again.damaged()) << again.damage;
    EXPECT_EQ(again.messages, rep.scan.messages);
    McapSummary s;
    std::string why;
    ASSERT_TRUE(ReadMcapSummary(out, &s, &why)) << why;
    EXPECT_EQ(s.messages, rep.scan.messages);
  }
  const uint64_t all = static_cast<uint64_t>(kChunks) * kMessagesPerChunk;
  // The exact counts, case by case.
  auto repaired = [&](uint64_t cut) {
    const std::string in = fx.dir + "/c.mcap";
    WriteFile(in, fx.file, cut);
    return RepairMcap(in, fx.dir + "/f.mcap").scan;
  };
  EXPECT_EQ(repaired(13).messages, 0U);
  EXPECT_EQ(repaired(13).damage_offset, 8U);
  for (int c = 0; c < kChunks; ++c) {
    const uint64_t done = static_cast<uint64_t>(c) * kMessagesPerChunk;
    const McapScanResult mid = repaired((fx.chunk_start[c] + fx.chunk_end[c]) / 2);
    EXPECT_EQ(mid.messages, done) << "cut inside chunk " << c;
    EXPECT_EQ(mid.chunks, static_cast<uint64_t>(c));
    EXPECT_EQ(mid.damage_offset, fx.chunk_start[c]);
    EXPECT_NE(mid.damage.find("Chunk record (opcode 0x06) declares"), std::string::npos)
        << mid.damage;
    const McapScanResult in_index = repaired(fx.chunk_end[c] - 1);
    EXPECT_EQ(in_index.messages, done + kMessagesPerChunk) << "cut in chunk " << c << "'s index";
    EXPECT_NE(in_index.damage.find("MessageIndex record"), std::string::npos) << in_index.damage;
    const McapScanResult at_end = repaired(fx.chunk_end[c]);
    EXPECT_EQ(at_end.messages, done + kMessagesPerChunk);
    EXPECT_EQ(at_end.damage_offset, fx.chunk_end[c]);
    EXPECT_NE(at_end.damage.find("without a DataEnd"), std::string::npos) << at_end.damage;
  }
  const McapScanResult summary_cut = repaired(fx.data_end + 20);
  EXPECT_EQ(summary_cut.messages, all);
  EXPECT_TRUE(summary_cut.data_end);
  const McapScanResult magic_cut = repaired(fx.file.size() - 1);
  EXPECT_EQ(magic_cut.messages, all);
  EXPECT_NE(magic_cut.damage.find("closing magic"), std::string::npos) << magic_cut.damage;
  // The whole file repairs to itself, message for message, with no damage.
  const McapRepairReport whole = RepairMcap(fx.path, fx.dir + "/w.mcap");
  EXPECT_FALSE(whole.scan.damaged()) << whole.scan.damage;
  EXPECT_EQ(whole.scan.messages, all);
}

TEST(McapRepair, CorruptChunkIsNamedAndEarlierChunksKept) {
  const Fixture fx;
  Bytes bad = fx.file;
  const uint64_t c2 = fx.chunk_start[2];
  bad[c2 + 9 + 60] ^= 0x5A;  // a byte of chunk 2's compressed records
  const std::string in = fx.dir + "/corrupt.mcap";
  WriteFile(in, bad, bad.size());
  const McapRepairReport rep = RepairMcap(in, fx.dir + "/corrupt_fixed.mcap");
  EXPECT_EQ(rep.scan.messages, 2U * kMessagesPerChunk);
  EXPECT_EQ(rep.scan.chunks, 2U);
  EXPECT_EQ(rep.scan.damage_offset, c2);
  EXPECT_NE(rep.scan.damage.find("offset " + std::to_string(c2) + ": Chunk record (opcode 0x06)"),
            std::string::npos)
      << rep.scan.damage;

  // A zeroed region where a record should start.
  Bytes zeroed = fx.file;
  std::fill(zeroed.begin() + static_cast<long>(fx.chunk_start[4]),
            zeroed.begin() + static_cast<long>(fx.chunk_start[4] + 16), 0);
  WriteFile(in, zeroed, zeroed.size());
  const McapScanResult z = ScanMcap(in);
  EXPECT_EQ(z.messages, 4U * kMessagesPerChunk);
  EXPECT_NE(z.damage.find("offset " + std::to_string(fx.chunk_start[4]) + ": invalid opcode 0x00"),
            std::string::npos)
      << z.damage;
}

TEST(McapRepair, NotMcapIsAnInputErrorNamingTheFile) {
  const std::string dir = tp::testing::MakeTempDir("mcap_notmcap");
  const std::string in = dir + "/text.mcap";
  {
    std::ofstream f(in);
    f << "this is not an MCAP file";
  }
  const std::string msg = InputErrorMessage([&] { ScanMcap(in); });
  EXPECT_NE(msg.find("text.mcap': offset 0: not an MCAP file"), std::string::npos) << msg;
  EXPECT_NE(InputErrorMessage([&] { RepairMcap(in, dir + "/o.mcap"); }).find("not an MCAP file"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              ScanMcap(dir + "/missing.mcap");
            }).find("missing.mcap': cannot open"),
            std::string::npos);
  // Cut inside the opening magic.
  const Fixture fx;
  WriteFile(in, fx.file, 5);
  EXPECT_NE(InputErrorMessage([&] { ScanMcap(in); }).find("(5 bytes read"), std::string::npos);
  // No summary: ReadMcapSummary says why instead of throwing.
  WriteFile(in, fx.file, fx.chunk_end[1]);
  McapSummary s;
  std::string why;
  EXPECT_FALSE(ReadMcapSummary(in, &s, &why));
  EXPECT_NE(why.find("no footer"), std::string::npos) << why;
}

}  // namespace
}  // namespace tp::transport::mcap
