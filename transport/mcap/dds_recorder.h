// Records what is published on a DDS domain into an MCAP file (issue 18 part 3; tp_record).
//
// Discovery: the recorder reads Cyclone's DCPSPublication built-in topic and, for every writer
// of a type it knows, in the partition it records, creates one reader of raw serialised samples
// (dds_takecdr) per topic. Known types: our own (tp_dds::Region on tp_regions and tp_background,
// tp_dds::RegionRemoved, tp_dds::RigCalibration, tp_dds::NodeStatus: transport/idl/
// tp_transport.idl) in DdsOptions::partition, and every ROS 2 type of ros2/ros2_types.h on "rt/"
// topics in RecorderOptions::ros2_partition. Topics that appear later (a camera's camera_info,
// a station's /tf) are picked up when their writer is discovered.
//
// Each reader mirrors the first discovered writer's reliability and durability (a
// transient-local writer's history is received on matching: the rig, the background,
// /tf_static) and keeps the last `history_depth` samples per instance, so a reliable writer is
// never throttled by the recorder and no sample is overwritten unless the recorder falls that far
// behind (counted as lost by DDS for best-effort topics).
//
// MCAP (mcap_writer.h), one channel per topic, created on its first message:
//   ROS 2 topics: topic as ROS 2 users see it ("rt/tf" -> "/tf"), schema "pkg/msg/Name" with
//     encoding "ros2msg" (Ros2MsgSchema: the definition and its dependencies after "====" lines,
//     as rosbag2 writes it), message encoding "cdr", channel metadata "offered_qos_profiles" (the
//     writer's reliability and durability in rosbag2's YAML form).
//   Our topics: topic "tp_regions" etc., schema "tp_dds::Region" with encoding "omgidl" (the text
//     of tp_transport.idl, which Foxglove parses), message encoding "cdr".
//   Every message: the serialised sample as it travelled (4-byte encapsulation header + XCDR1),
//   log_time = CLOCK_REALTIME ns when taken, publish_time = the DDS source timestamp, sequence =
//   per-channel count from 1.
// Not thread-safe: one thread calls Poll. The participant and the writer must outlive it.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "transport/dds_participant.h"
#include "transport/mcap/mcap_writer.h"

namespace tp::transport::mcap {

// The text of transport/idl/tp_transport.idl (embedded at build time).
const std::string& TpTransportIdl();
// The text of transport/idl/tp_user_state.idl (the users' states, issue 19), likewise.
const std::string& TpUserStateIdl();

struct RecorderOptions {
  // Topics to record, as named in the file ("/tf", "tp_regions"); an entry ending in '*' matches
  // that prefix. Empty: everything known.
  std::vector<std::string> topics;
  std::string ros2_partition;  // partition of the ROS 2 topics ("" = none, as ROS 2)
  int history_depth = 256;     // per reader and instance
  // Throws tp::InputError naming the field.
  void Check() const;
  bool Wants(const std::string& topic) const;
};

struct RecordedTopic {
  std::string topic;  // as in the file
  std::string dds_topic;
  std::string type;  // schema name
  bool reliable = false, transient_local = false;
  int64_t messages = 0, bytes = 0;
  int64_t lost = 0;      // DDS sample-lost count (best-effort gaps seen by the reader)
  int64_t rejected = 0;  // DDS sample-rejected count (reader resource limits)
};

class DdsRecorder {
 public:
  // Throws tp::InputError (bad options) or DdsError.
  DdsRecorder(DdsParticipant& participant, McapWriter& writer, const RecorderOptions& options);
  ~DdsRecorder();
  DdsRecorder(const DdsRecorder&) = delete;
  DdsRecorder& operator=(const DdsRecorder&) = delete;

  // Waits up to timeout_s for a discovered writer or data, then takes everything available and
  // writes it. Returns the number of messages written.
  int Poll(double timeout_s);
  // Per topic, sorted by topic (lost/rejected read from DDS now).
  std::vector<RecordedTopic> Topics() const;
  int64_t messages() const { return messages_; }
  int64_t bytes() const { return bytes_; }

 private:
  struct Reader {
    RecordedTopic info;
    const dds_topic_descriptor_t* desc = nullptr;
    std::string schema_name, schema_encoding, schema_text;
    std::map<std::string, std::string> metadata;
    dds_entity_t reader = 0, condition = 0;
    int channel = -1;  // MCAP channel id once the first message came
    uint32_t sequence = 0;
  };
  void Discover();
  void AddReader(const std::string& dds_topic, const std::string& type_name,
                 const dds_qos_t* writer_qos);
  int TakeAll(Reader* r);

  DdsParticipant& participant_;
  McapWriter& writer_;
  RecorderOptions options_;
  dds_entity_t builtin_reader_ = 0, builtin_condition_ = 0, waitset_ = 0, ros2_subscriber_ = 0;
  std::map<std::string, Reader> readers_;       // by DDS topic name
  std::map<std::string, uint16_t> schema_ids_;  // by schema name
  std::vector<uint8_t> scratch_;
  int64_t messages_ = 0, bytes_ = 0;
};

}  // namespace tp::transport::mcap
