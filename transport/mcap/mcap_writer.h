// An MCAP writer (issue 18 part 3), written from the MCAP specification (https://mcap.dev/spec,
// major version 0). Debian 12 packages no C++ MCAP library (`apt-cache search mcap` finds none).
//
// File layout written:
//   Magic Header
//   [Schema | Channel]...   outside chunks, as soon as they are added (so a killed recording keeps
//                           them ahead of every chunk that uses them)
//   (Chunk MessageIndex...)...   each chunk zstd-compressed (or uncompressed), followed by one
//                                Message Index per channel that has messages in it
//   DataEnd                 data_section_crc = CRC-32 of every byte from the file's start to it
//   Summary: Schema... Channel... ChunkIndex... Statistics   (grouped by opcode)
//   SummaryOffset...        one per group
//   Footer Magic            summary_crc = CRC-32 from the summary's start through
//                           summary_offset_start
// Each chunk is zstd-compressed unless that saves under `min_saving` (then it and the next
// `skip_chunks_after_poor` chunks are stored with compression "", which MCAP allows per chunk).
// Chunk.uncompressed_crc is the CRC-32 of the uncompressed records. CRC-32 is the IEEE 802.3 /
// zlib one (reflected polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF).
//
// Durability: a chunk and its message indexes are written with one fflush when the chunk closes
// (FlushChunk, or when its uncompressed records reach `chunk_size`), so a process killed with
// SIGKILL leaves every closed chunk in the file; only the open chunk is lost. McapRepair
// (mcap_reader.h) turns such a file into a valid one.
//
// Not thread-safe: one thread writes. Errors: a file that cannot be created or written throws
// tp::InputError naming the path; a bad call (unknown schema or channel id) throws
// tp::InputError naming the id.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace tp::transport::mcap {

// The 8 magic bytes that begin and end every MCAP file: 0x89 "MCAP" '0' '\r' '\n'.
inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

// Record opcodes of the specification.
enum Opcode : uint8_t {
  kOpHeader = 0x01,
  kOpFooter = 0x02,
  kOpSchema = 0x03,
  kOpChannel = 0x04,
  kOpMessage = 0x05,
  kOpChunk = 0x06,
  kOpMessageIndex = 0x07,
  kOpChunkIndex = 0x08,
  kOpAttachment = 0x09,
  kOpAttachmentIndex = 0x0A,
  kOpStatistics = 0x0B,
  kOpMetadata = 0x0C,
  kOpMetadataIndex = 0x0D,
  kOpSummaryOffset = 0x0E,
  kOpDataEnd = 0x0F,
};

// "Chunk" for 0x06 etc.; "unknown" for opcodes the specification does not define.
const char* OpcodeName(uint8_t op);

// CRC-32 (zlib's) of `size` bytes, continuing from `crc` (0 to start): Crc32(b, crc32(a)) is the
// CRC of a then b.
uint32_t Crc32(const void* data, size_t size, uint32_t crc = 0);
// The CRC-32 of A followed by B from crc_a = Crc32(A), crc_b = Crc32(B) and B's length, without
// reading the bytes again (polynomial arithmetic mod the CRC polynomial: crc_a * x^(8 size_b) +
// crc_b). The writer uses it so that an uncompressed chunk's bytes are read by one CRC pass.
uint32_t Crc32Combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b);

struct McapSchema {
  uint16_t id = 0;       // 1..65535 (0 means "no schema")
  std::string name;      // "sensor_msgs/msg/PointCloud2", "tp_dds::Region"
  std::string encoding;  // "ros2msg", "omgidl", ...
  std::string data;      // the schema text
};

struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;             // "/tf", "tp_regions"
  std::string message_encoding;  // "cdr"
  std::map<std::string, std::string> metadata;
};

struct McapWriterOptions {
  std::string profile = "ros2";  // Header.profile (rosbag2 readers require "ros2")
  std::string library = "tp_record (tele-presence transport/mcap)";
  std::string compression = "zstd";  // "zstd" or "" (none)
  int zstd_level = 1;                // 1..19 (1: fastest; the recorder must keep up)
  size_t chunk_size = 1 << 20;       // close a chunk when its uncompressed records reach this
  // Adaptive compression: a zstd chunk that saves less than this fraction of its size is stored
  // uncompressed instead, and the next `skip_chunks_after_poor` chunks are stored uncompressed
  // without trying. Data already compressed (tp_regions: our codec) saves nothing; raw float
  // point clouds save ~11 % for twice the recorder's CPU (tp_bench_record), so 0.15 keeps the
  // recorder within its CPU target and compresses what compresses well.
  double min_saving = 0.15;
  int skip_chunks_after_poor = 15;
  // Throws tp::InputError naming the field.
  void Check() const;
};

struct McapWriterStats {
  uint64_t messages = 0;
  uint64_t message_bytes = 0;  // payload bytes of every message
  uint64_t chunks = 0;
  uint64_t file_bytes = 0;  // bytes written to the file so far (closed chunks only)
  uint64_t uncompressed_chunk_bytes = 0;
  uint64_t compressed_chunk_bytes = 0;      // the chunks' records as stored
  uint64_t chunks_stored_uncompressed = 0;  // by the adaptive rule (compression "")
  std::map<uint16_t, uint64_t> channel_messages;
};

class McapWriter {
 public:
  // Creates (truncates) `path` and writes the magic and the Header. Throws tp::InputError naming
  // the path when it cannot be created, or a bad option.
  explicit McapWriter(const std::string& path, const McapWriterOptions& options = {});
  // Close()s; errors are swallowed here (call Close() to see them).
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Writes a Schema record; returns its id (1, 2, ... in order).
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  // Writes a Channel record; returns its id (0, 1, ... in order). schema_id 0 = no schema; another
  // id must have been returned by AddSchema (else tp::InputError).
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic,
                      const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata = {});
  // Appends a Message record to the open chunk (closing it first when full). Times are ns since
  // the Unix epoch. Throws tp::InputError for a channel id AddChannel did not return.
  void AddMessage(uint16_t channel_id, uint32_t sequence, uint64_t log_time, uint64_t publish_time,
                  const uint8_t* data, size_t size);
  // Closes the open chunk (if it holds any message): compresses it, writes the Chunk and its
  // Message Index records and flushes the file.
  void FlushChunk();
  // Flushes the chunk, writes DataEnd, the summary, the summary offsets, the footer and the
  // magic, and closes the file. Idempotent. Throws tp::InputError naming the path on a write
  // error.
  void Close();

  const McapWriterStats& stats() const { return stats_; }
  // Uncompressed bytes in the open chunk.
  size_t open_chunk_bytes() const { return chunk_.size(); }
  const std::string& path() const { return path_; }

 private:
  struct ChunkIndex {
    uint64_t start_time, end_time, offset, length;
    std::map<uint16_t, uint64_t> index_offsets;
    uint64_t index_length, compressed_size, uncompressed_size;
    std::string compression;
  };
  void Write(const void* data, size_t size);  // to the file, counting offset and data CRC
  // The same for bytes whose CRC the caller knows.
  void WriteWithCrc(const void* data, size_t size, uint32_t crc);
  void WriteRecord(uint8_t op, const std::vector<uint8_t>& content);

  std::string path_;
  McapWriterOptions options_;
  std::FILE* file_ = nullptr;
  bool closed_ = false;
  void* zstd_ = nullptr;  // ZSTD_CCtx*
  uint64_t offset_ = 0;
  uint32_t crc_ = 0;  // running CRC of everything written (the data section's, then the summary's)
  std::vector<McapSchema> schemas_;
  std::vector<McapChannel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  // The open chunk.
  std::vector<uint8_t> chunk_;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_message_index_;
  uint64_t chunk_start_time_ = 0, chunk_end_time_ = 0;
  std::vector<uint8_t> compressed_, record_;
  uint64_t start_time_ = 0, end_time_ = 0;
  int skip_compression_ = 0;  // chunks left to store uncompressed without trying
  McapWriterStats stats_;
};

// --- serialisation helpers shared with the reader and the tests (little-endian) ---
void PutU16(std::vector<uint8_t>* b, uint16_t v);
void PutU32(std::vector<uint8_t>* b, uint32_t v);
void PutU64(std::vector<uint8_t>* b, uint64_t v);
void PutString(std::vector<uint8_t>* b, const std::string& s);  // uint32 length + bytes
void PutStringMap(std::vector<uint8_t>* b, const std::map<std::string, std::string>& m);

}  // namespace tp::transport::mcap
