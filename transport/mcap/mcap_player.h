// Plays an MCAP recording back onto a DDS domain (issue 18 part 4; `tp_replay --mcap`).
//
// The file is scanned with ScanMcap (mcap_reader.h): every message of every complete chunk is
// kept in memory, so a damaged file plays what precedes the damage (scan().damage names its
// offset and record). Each channel becomes one writer on the topic it was recorded from: ROS 2
// channels (schema encoding "ros2msg") on "rt/" + topic in `ros2_partition` with the reliability
// and durability of their "offered_qos_profiles"; our own (schema "tp_dds::...", "omgidl") on
// their DDS topic in the participant's partition with the QoS profile of transport/qos_profiles.h.
// Each message is decoded with its type (DeserializeCdr: a payload that does not fit the type is
// counted and skipped, never written) and written, so what travels is re-encoded by Cyclone:
// byte-identical for payloads Cyclone wrote, with zeroed padding otherwise.
//
// Timing: message i is written at start + (log_time_i - log_time_first) / speed (speed 0: as
// fast as possible), from the first message at or after first_log_time + seek_s; loop restarts
// there. Not thread-safe; `stop` may be set from another thread or a signal handler.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "transport/dds_participant.h"
#include "transport/mcap/mcap_reader.h"

namespace tp::transport::mcap {

struct PlayerOptions {
  double speed = 1.0;               // recorded-rate factor; 0 = as fast as possible
  double seek_s = 0;                // start this many seconds after the first message
  bool loop = false;                // play again from the seek point until `stop`
  std::vector<std::string> topics;  // as RecorderOptions::topics; empty = all
  std::string ros2_partition;       // partition of the ROS 2 topics ("" as ROS 2)
  double wait_for_readers_s = 1.0;  // after creating the writers, before the first message
  // Throws tp::InputError naming the field.
  void Check() const;
};

struct PlayReport {
  int64_t messages = 0;       // written
  int64_t loops = 0;          // completed passes
  int64_t decode_errors = 0;  // payloads that do not fit their type (skipped)
  int64_t write_errors = 0;   // dds_write failures or timeouts (skipped)
  std::map<std::string, int64_t> per_topic;
  std::vector<std::string> skipped_channels;  // topic: why (unknown schema, filtered)
  std::string last_error;
};

class McapPlayer {
 public:
  // Scans `path` (throws tp::InputError naming it when it is not MCAP) and creates the writers.
  McapPlayer(DdsParticipant& participant, const std::string& path, const PlayerOptions& options);
  ~McapPlayer();
  McapPlayer(const McapPlayer&) = delete;
  McapPlayer& operator=(const McapPlayer&) = delete;

  // What the scan found (damage, counts).
  const McapScanResult& scan() const { return scan_; }
  // Plays (once, or until `stop` with loop) and reports.
  PlayReport Play(const std::atomic<bool>& stop);

 private:
  struct Channel;
  struct Message {
    uint16_t channel;
    uint64_t log_time;
    size_t offset, size;  // in data_
  };
  DdsParticipant& participant_;
  PlayerOptions options_;
  McapScanResult scan_;
  std::vector<uint8_t> data_;
  std::vector<Message> messages_;
  std::map<uint16_t, std::unique_ptr<Channel>> channels_;
  std::vector<std::string> skipped_;
  dds_entity_t ros2_publisher_ = 0;
};

}  // namespace tp::transport::mcap
