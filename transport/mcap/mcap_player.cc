#include "transport/mcap/mcap_player.h"

#include <chrono>
#include <cstring>
#include <thread>

#include "core/check.h"
#include "tp_transport.h"  // generated from transport/idl/tp_transport.idl
#include "transport/mcap/dds_recorder.h"
#include "transport/qos_profiles.h"
#include "transport/ros2/ros2_types.h"

namespace tp::transport::mcap {

struct McapPlayer::Channel {
  std::string topic;
  std::unique_ptr<ros2::CdrSample> sample;
  dds_entity_t writer = 0;
};

namespace {

const dds_topic_descriptor_t* OurType(const std::string& schema_name) {
  static const std::map<std::string, const dds_topic_descriptor_t*> types = {
      {"tp_dds::Region", &tp_dds_Region_desc},
      {"tp_dds::RegionRemoved", &tp_dds_RegionRemoved_desc},
      {"tp_dds::RigCalibration", &tp_dds_RigCalibration_desc},
      {"tp_dds::NodeStatus", &tp_dds_NodeStatus_desc}};
  const auto it = types.find(schema_name);
  return it == types.end() ? nullptr : it->second;
}

bool OurProfile(const std::string& dds_topic, TopicKind* kind) {
  static const std::map<std::string, TopicKind> kinds = {{kRegionsTopic, TopicKind::kRegions},
                                                         {kRemovedTopic, TopicKind::kRemoved},
                                                         {kBackgroundTopic, TopicKind::kBackground},
                                                         {kRigTopic, TopicKind::kRig},
                                                         {kStatusTopic, TopicKind::kStatus}};
  const auto it = kinds.find(dds_topic);
  if (it == kinds.end()) return false;
  *kind = it->second;
  return true;
}

// "reliability: 1" etc. of rosbag2's offered_qos_profiles (the first profile).
int QosField(const std::string& yaml, const std::string& key, int fallback) {
  const size_t at = yaml.find(key + ": ");
  if (at == std::string::npos) return fallback;
  return std::atoi(yaml.c_str() + at + key.size() + 2);
}

}  // namespace

void PlayerOptions::Check() const {
  TP_THROW_UNLESS(speed >= 0 && speed <= 1000,
                  "PlayerOptions.speed " << speed << ": must lie in [0, 1000]");
  TP_THROW_UNLESS(seek_s >= 0, "PlayerOptions.seek_s " << seek_s << ": must be >= 0");
  TP_THROW_UNLESS(
      wait_for_readers_s >= 0 && wait_for_readers_s <= 60,
      "PlayerOptions.wait_for_readers_s " << wait_for_readers_s << ": must lie in [0, 60]");
}

McapPlayer::McapPlayer(DdsParticipant& participant, const std::string& path,
                       const PlayerOptions& options)
    : participant_(participant), options_(options) {
  options_.Check();
  RecorderOptions filter;
  filter.topics = options_.topics;
  scan_ = ScanMcap(path, [&](const McapMessageView& m) {
    messages_.push_back({m.channel_id, m.log_time, data_.size(), m.size});
    data_.insert(data_.end(), m.data, m.data + m.size);
  });
  Qos pq;
  if (!options_.ros2_partition.empty()) {
    const char* parts[] = {options_.ros2_partition.c_str()};
    dds_qset_partition(pq.get(), 1, parts);
  }
  ros2_publisher_ = DdsCheck(dds_create_publisher(participant_.participant(), pq.get(), nullptr),
                             "dds_create_publisher(replay, ROS 2 partition)");
  for (const auto& [id, ch] : scan_.channels) {
    const auto s = scan_.schemas.find(ch.schema_id);
    const std::string schema = s == scan_.schemas.end() ? "" : s->second.name;
    const std::string encoding = s == scan_.schemas.end() ? "" : s->second.encoding;
    if (!filter.Wants(ch.topic)) {
      skipped_.push_back(ch.topic + ": not in --topics");
      continue;
    }
    const dds_topic_descriptor_t* desc = nullptr;
    std::string dds_topic;
    Qos q;
    dds_entity_t publisher = participant_.publisher();
    if (encoding == "ros2msg") {
      try {
        desc = ros2::FindRos2Type(schema).desc;
        dds_topic = ros2::DdsTopicName(ch.topic);
      } catch (const InputError& e) {
        skipped_.push_back(ch.topic + ": " + e.what());
        continue;
      }
      const auto qos = ch.metadata.find("offered_qos_profiles");
      const std::string yaml = qos == ch.metadata.end() ? "" : qos->second;
      const bool transient_local = QosField(yaml, "durability", 2) == 1;
      dds_qset_reliability(q.get(),
                           QosField(yaml, "reliability", 1) == 2 ? DDS_RELIABILITY_BEST_EFFORT
                                                                 : DDS_RELIABILITY_RELIABLE,
                           ToDuration(kMaxBlockingS));
      dds_qset_durability(
          q.get(), transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, transient_local ? 1 : 100);
      publisher = ros2_publisher_;
    } else if ((desc = OurType(schema)) != nullptr) {
      const auto t = ch.metadata.find("dds_topic");
      dds_topic = t == ch.metadata.end() ? ch.topic : t->second;
      TopicKind kind{};
      if (!OurProfile(dds_topic, &kind)) {
        skipped_.push_back(ch.topic + ": no QoS profile for DDS topic '" + dds_topic + "'");
        continue;
      }
      ApplyProfile(kind, q.get());
    } else {
      skipped_.push_back(ch.topic + ": schema '" + schema + "' (" + encoding +
                         ") is not one of our types");
      continue;
    }
    auto c = std::make_unique<Channel>();
    c->topic = ch.topic;
    c->sample = std::make_unique<ros2::CdrSample>(desc);
    const dds_entity_t topic = DdsCheck(
        dds_create_topic(participant_.participant(), desc, dds_topic.c_str(), nullptr, nullptr),
        "dds_create_topic(" + dds_topic + ")");
    c->writer = DdsCheck(dds_create_writer(publisher, topic, q.get(), nullptr),
                         "dds_create_writer(" + dds_topic + ")");
    channels_[id] = std::move(c);
  }
}

McapPlayer::~McapPlayer() {
  for (auto& [id, c] : channels_)
    if (c->writer > 0) dds_delete(c->writer);
  if (ros2_publisher_ > 0) dds_delete(ros2_publisher_);
}

PlayReport McapPlayer::Play(const std::atomic<bool>& stop) {
  PlayReport rep;
  rep.skipped_channels = skipped_;
  using Clock = std::chrono::steady_clock;
  std::this_thread::sleep_for(std::chrono::duration<double>(options_.wait_for_readers_s));
  if (messages_.empty()) return rep;
  uint64_t first = messages_.front().log_time;
  for (const Message& m : messages_) first = std::min(first, m.log_time);
  const auto seek_ns = static_cast<uint64_t>(options_.seek_s * 1e9);
  do {
    const auto start = Clock::now();
    bool begun = false;
    uint64_t t0 = 0;
    for (const Message& m : messages_) {
      if (stop) return rep;
      if (m.log_time < first + seek_ns) continue;
      if (!begun) {
        begun = true;
        t0 = m.log_time;
      }
      const auto it = channels_.find(m.channel);
      if (it == channels_.end()) continue;
      Channel& c = *it->second;
      if (options_.speed > 0 && m.log_time > t0) {
        const double dt = 1e-9 * static_cast<double>(m.log_time - t0) / options_.speed;
        std::this_thread::sleep_until(
            start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(dt)));
      }
      try {
        c.sample->Clear();
        ros2::DeserializeCdr(data_.data() + m.offset, m.size, c.sample->desc(), c.sample->get(),
                             "message on " + c.topic);
      } catch (const InputError& e) {
        ++rep.decode_errors;
        rep.last_error = e.what();
        continue;
      }
      const dds_return_t rc = dds_write(c.writer, c.sample->get());
      if (rc < 0) {
        ++rep.write_errors;
        rep.last_error = "dds_write(" + c.topic + "): " + dds_strretcode(rc);
        continue;
      }
      ++rep.messages;
      ++rep.per_topic[c.topic];
    }
    ++rep.loops;
  } while (options_.loop && !stop);
  // Reliable readers have everything before the writers go (at most 2 s).
  for (auto& [id, c] : channels_) dds_wait_for_acks(c->writer, ToDuration(2.0));
  return rep;
}

}  // namespace tp::transport::mcap
