// What is published on a DDS domain, live in Foxglove (issue 18 part 5; tp_foxglove): a
// FoxgloveLiveView fed from the domain.
//
//   our topics (DdsOptions::partition, RegionSubscriber, any source):
//     tp_regions     -> /tp/scene/points      sensor_msgs/PointCloud2 (one message per region)
//     tp_background  -> /tp/scene/background  sensor_msgs/PointCloud2 (latched)
//     tp_rig         -> /tf_static            world -> each rig camera (merged, latched)
//     tp_status      -> /tp/status            JSON: the node status, "source" naming the node
//   ROS 2 topics (BridgeOptions::ros2_partition; discovered through DCPSPublication, every type of
//   ros2/ros2_types.h on an rt/ topic; payloads forwarded as they travelled, no re-encoding):
//     rt/tf, rt/tp/contact_wrench, rt/tp/overlay/image/compressed -> the live view's channels
//     rt/tf_static    -> merged into /tf_static with the rig's transforms
//     rt/tp/scene/points, rt/tp/scene/background: left out (the same clouds come from tp_regions,
//                        which every node publishes, --ros2 or not)
//     anything else (rt/tp/<camera>/camera_info, ...) -> its own channel, named as ROS 2 users see
//                        it, latched when its writer is transient-local
// Readers mirror each writer's reliability and durability (transient-local: the rig, the
// background, /tf_static, camera_info arrive when the bridge starts after their writers).
// Not thread-safe: one thread calls Poll. The participant must outlive it.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "transport/dds_participant.h"
#include "transport/foxglove/foxglove_live_view.h"
#include "transport/region_subscriber.h"

namespace tp::transport::foxglove {

struct BridgeOptions {
  std::string ros2_partition;  // partition of the ROS 2 topics ("" = none, as ROS 2)
  int history_depth = 16;      // per raw reader and instance
  // Throws tp::InputError naming the field.
  void Check() const;
};

struct BridgedTopic {
  std::string topic;      // the Foxglove topic
  std::string dds_topic;  // where it came from
  std::string type;       // schema name
  int64_t messages = 0, bytes = 0;
};

class DdsFoxgloveBridge {
 public:
  // Throws tp::InputError (bad options) or DdsError.
  DdsFoxgloveBridge(DdsParticipant& participant, FoxgloveLiveView& view,
                    const BridgeOptions& options = {});
  ~DdsFoxgloveBridge();
  DdsFoxgloveBridge(const DdsFoxgloveBridge&) = delete;
  DdsFoxgloveBridge& operator=(const DdsFoxgloveBridge&) = delete;

  // Waits up to timeout_s for our topics, discovered writers or ROS 2 data, then forwards what is
  // there. Returns the number of messages forwarded.
  int Poll(double timeout_s);
  // Per Foxglove topic, sorted.
  std::vector<BridgedTopic> Topics() const;
  int64_t messages() const { return messages_; }
  int64_t bytes() const { return bytes_; }
  const SubscriberStats& subscriber_stats() const;

 private:
  struct Raw {
    BridgedTopic info;
    const dds_topic_descriptor_t* desc = nullptr;
    dds_entity_t reader = 0, condition = 0;
    uint32_t channel = 0;  // Foxglove channel (0: merged into /tf_static)
  };
  void Discover();
  void AddReader(const std::string& dds_topic, const std::string& type_name,
                 const dds_qos_t* writer_qos);
  int TakeAll(Raw* r);
  // Counts a message converted from our topic `dds_topic` (bytes: PointCloud2 data).
  void Count(const std::string& topic, const std::string& dds_topic, size_t bytes);

  DdsParticipant& participant_;
  FoxgloveLiveView& view_;
  BridgeOptions options_;
  std::unique_ptr<RegionSubscriber> subscriber_;
  dds_entity_t builtin_reader_ = 0, builtin_condition_ = 0, waitset_ = 0, ros2_subscriber_ = 0;
  std::map<std::string, Raw> raw_;                 // by DDS topic
  std::map<std::string, BridgedTopic> converted_;  // our topics, by Foxglove topic
  std::vector<uint8_t> scratch_;
  int64_t messages_ = 0, bytes_ = 0;
};

}  // namespace tp::transport::foxglove
