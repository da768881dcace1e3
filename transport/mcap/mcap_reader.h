// Reading MCAP files (issue 18): a forward scan that stops at the first damaged record (for
// `tp_record --repair`, `--info` without a summary, and replay), the summary through the footer
// (for `--info`), and the repair of a file whose recording was killed.
//
// The scan checks every record it reads: the opcode, that the declared length fits in the file,
// each field's length inside its record, a chunk's decompressed size and its uncompressed CRC.
// The first record that fails stops the scan; the records before it were delivered. Messages of a
// chunk are delivered only when the whole chunk is good (its CRC is checked first), so a
// truncated file gives every complete chunk's messages and none of a partial one.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "transport/mcap/mcap_writer.h"

namespace tp::transport::mcap {

struct McapMessageView {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0, publish_time = 0;
  const uint8_t* data = nullptr;  // valid during the callback
  size_t size = 0;
};

struct McapScanResult {
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  std::string profile, library;
  uint64_t file_size = 0;
  uint64_t messages = 0;  // delivered
  uint64_t chunks = 0;    // complete chunks delivered
  std::map<uint16_t, uint64_t> channel_messages;
  uint64_t message_start_time = 0, message_end_time = 0;  // log times; 0 with no message
  bool data_end = false;                                  // the DataEnd record was reached
  bool footer = false;  // ... and the footer and closing magic are intact
  // Where the damage starts and what it is; damage_offset = file_size and damage "" when the
  // file is whole. Example: "offset 10459: Chunk record (opcode 0x06) declares 65613 bytes of
  // content, 2411 remain in the file".
  uint64_t damage_offset = 0;
  std::string damage;
  bool damaged() const { return !damage.empty(); }
};

// Scans `path` from the start; calls `on_message` (may be empty) for each message of every
// complete chunk (and any message outside chunks), in file order. Also calls `on_channel` (may be
// empty) with the channel and its schema (null for none) when a channel is first delivered. Throws
// tp::InputError naming the path when the file cannot be read or does not start with the MCAP magic
// and a Header; any later damage is reported in the result, not thrown.
McapScanResult ScanMcap(
    const std::string& path, const std::function<void(const McapMessageView&)>& on_message = {},
    const std::function<void(const McapChannel&, const McapSchema*)>& on_channel = {});

// What the summary says (through the footer and the summary offsets, without reading the data).
struct McapSummary {
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  uint64_t messages = 0, chunks = 0;
  uint64_t message_start_time = 0, message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_messages;
};
// Reads the footer and the summary of `path`. Returns false (and `why`) when the file has no
// readable summary (truncated, killed, no footer); throws tp::InputError when it is not MCAP.
bool ReadMcapSummary(const std::string& path, McapSummary* summary, std::string* why);

struct McapRepairReport {
  McapScanResult scan;  // of the input
  uint64_t written_bytes = 0;
};
// Rewrites `in` into a valid, indexed `out` with every message of every complete chunk (same
// schemas, channels, times and sequence numbers; re-chunked with `options`). Throws
// tp::InputError naming the file when `in` is not MCAP or `out` cannot be written.
McapRepairReport RepairMcap(const std::string& in, const std::string& out,
                            const McapWriterOptions& options = {});

}  // namespace tp::transport::mcap
