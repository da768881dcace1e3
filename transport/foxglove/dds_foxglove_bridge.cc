#include "transport/foxglove/dds_foxglove_bridge.h"

#include <dds/ddsi/ddsi_serdata.h>

#include "core/check.h"
#include "transport/qos_profiles.h"
#include "transport/ros2/ros2_types.h"

namespace tp::transport::foxglove {
namespace {

bool InPartition(const dds_qos_t* qos, const std::string& want) {
  uint32_t n = 0;
  char** ps = nullptr;
  if (qos == nullptr || !dds_qget_partition(qos, &n, &ps) || n == 0) return want.empty();
  bool match = false;
  for (uint32_t i = 0; i < n; ++i) {
    if (want == ps[i]) match = true;
    dds_free(ps[i]);
  }
  dds_free(ps);
  return match;
}

Json StatusJson(const acq::NodeStatus& s) {
  Json j;
  j["source"] = s.source;
  j["healthy"] = s.healthy;
  j["frames_per_s"] = s.frames_per_s;
  j["frames_processed"] = s.frames_processed;
  j["frames_skipped"] = s.frames_skipped;
  j["frames_dropped"] = s.frames_dropped;
  j["regions_emitted"] = s.regions_emitted;
  j["sink_drops"] = s.sink_drops;
  j["mean_latency_ms"] = s.mean_latency_ms;
  j["message"] = s.message;
  return j;
}

}  // namespace

void BridgeOptions::Check() const {
  TP_THROW_UNLESS(history_depth >= 1 && history_depth <= 100000,
                  "BridgeOptions.history_depth " << history_depth << ": must lie in 1..100000");
}

DdsFoxgloveBridge::DdsFoxgloveBridge(DdsParticipant& participant, FoxgloveLiveView& view,
                                     const BridgeOptions& options)
    : participant_(participant), view_(view), options_(options) {
  options_.Check();
  SubscriberCallbacks cb;
  cb.on_region = [this](const acq::PointRegion& r, const RegionInfo&) {
    if (view_.PublishRegion(r)) Count(ros2::kScenePointsTopic, "tp_regions", 16 * r.points.size());
  };
  cb.on_background = [this](const acq::PointRegion& r, const RegionInfo&) {
    if (view_.PublishRegion(r, 0, /*background=*/true))
      Count(ros2::kSceneBackgroundTopic, "tp_background", 16 * r.points.size());
  };
  cb.on_rig = [this](const Rig& rig, const std::string&) {
    std::vector<ros2::FrameTransform> ts;
    for (int i = 0; i < rig.num_cameras(); ++i) {
      const RigCamera& c = rig.camera(CameraId{i});
      if (c.name.empty() || c.name == ros2::kWorldFrame) continue;
      ts.push_back({ros2::kWorldFrame, c.name, c.world_from_cam});
    }
    if (!ts.empty() && view_.PublishStaticTransforms(ts)) Count(ros2::kTfStaticTopic, "tp_rig", 0);
  };
  cb.on_status = [this](const acq::NodeStatus& s) {
    if (view_.PublishStatus(StatusJson(s))) Count(kStatusTopic, "tp_status", 0);
  };
  SubscriberOptions so;
  so.accept_any_source = true;
  subscriber_ = std::make_unique<RegionSubscriber>(participant_, so, cb);

  const dds_entity_t pp = participant_.participant();
  waitset_ = DdsCheck(dds_create_waitset(pp), "dds_create_waitset(foxglove bridge)");
  Qos sq;
  if (!options_.ros2_partition.empty()) {
    const char* parts[] = {options_.ros2_partition.c_str()};
    dds_qset_partition(sq.get(), 1, parts);
  }
  ros2_subscriber_ = DdsCheck(dds_create_subscriber(pp, sq.get(), nullptr),
                              "dds_create_subscriber(foxglove bridge, ROS 2 partition)");
  builtin_reader_ =
      DdsCheck(dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
               "dds_create_reader(DCPSPublication)");
  builtin_condition_ = DdsCheck(dds_create_readcondition(builtin_reader_, DDS_ANY_STATE),
                                "dds_create_readcondition(DCPSPublication)");
  DdsCheck(dds_waitset_attach(waitset_, builtin_condition_, 0), "dds_waitset_attach");
}

DdsFoxgloveBridge::~DdsFoxgloveBridge() {
  subscriber_.reset();
  if (waitset_ > 0) dds_delete(waitset_);
  for (auto& [name, r] : raw_)
    if (r.reader > 0) dds_delete(r.reader);
  if (builtin_reader_ > 0) dds_delete(builtin_reader_);
  if (ros2_subscriber_ > 0) dds_delete(ros2_subscriber_);
}

const SubscriberStats& DdsFoxgloveBridge::subscriber_stats() const { return subscriber_->stats(); }

void DdsFoxgloveBridge::Count(const std::string& topic, const std::string& dds_topic,
                              size_t bytes) {
  BridgedTopic& t = converted_[topic];
  t.topic = topic;
  if (t.dds_topic.empty()) t.dds_topic = dds_topic;
  t.type = topic == kStatusTopic           ? kStatusSchemaName
           : topic == ros2::kTfStaticTopic ? "tf2_msgs/msg/TFMessage"
                                           : "sensor_msgs/msg/PointCloud2";
  ++t.messages;
  t.bytes += static_cast<int64_t>(bytes);
  ++messages_;
  bytes_ += static_cast<int64_t>(bytes);
}

void DdsFoxgloveBridge::Discover() {
  TakeDiscoveredWriters(builtin_reader_,
                        [this](const char* topic, const char* type, const dds_qos_t* qos) {
                          AddReader(topic, type, qos);
                        });
}

void DdsFoxgloveBridge::AddReader(const std::string& dds_topic, const std::string& type_name,
                                  const dds_qos_t* writer_qos) {
  if (raw_.count(dds_topic) || dds_topic.rfind("rt/", 0) != 0) return;
  const ros2::Ros2TypeInfo* type = nullptr;
  for (const ros2::Ros2TypeInfo& t : ros2::Ros2Types())
    if (type_name == t.desc->m_typename) type = &t;
  if (type == nullptr) return;
  const std::string topic = dds_topic.substr(2);  // "rt/tf" -> "/tf"
  if (topic == ros2::kScenePointsTopic || topic == ros2::kSceneBackgroundTopic) return;
  if (!InPartition(writer_qos, options_.ros2_partition)) return;

  Raw r;
  r.info.topic = topic;
  r.info.dds_topic = dds_topic;
  r.info.type = type->ros_name;
  r.desc = type->desc;
  dds_reliability_kind_t rel = DDS_RELIABILITY_BEST_EFFORT;
  dds_duration_t blocking = 0;
  dds_durability_kind_t dur = DDS_DURABILITY_VOLATILE;
  if (writer_qos != nullptr) {
    dds_qget_reliability(writer_qos, &rel, &blocking);
    dds_qget_durability(writer_qos, &dur);
  }
  const bool reliable = rel == DDS_RELIABILITY_RELIABLE;
  const bool transient_local = dur != DDS_DURABILITY_VOLATILE;
  if (topic == ros2::kTfStaticTopic) {
    r.channel = 0;  // decoded and merged with the rig's transforms
  } else if (topic == ros2::kTfTopic || topic == ros2::kWrenchTopic ||
             topic == ros2::kOverlayTopic) {
    r.channel = view_.channel(topic);
  } else {
    FoxgloveChannel c;
    c.topic = topic;
    c.schema_name = type->ros_name;
    c.schema = ros2::Ros2MsgSchema(type->ros_name);
    c.latched = transient_local;
    r.channel = view_.server().AddChannel(c);
  }
  const dds_entity_t tp = DdsCheck(
      dds_create_topic(participant_.participant(), type->desc, dds_topic.c_str(), nullptr, nullptr),
      "dds_create_topic(" + dds_topic + ")");
  Qos q;
  dds_qset_reliability(q.get(), reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       ToDuration(kMaxBlockingS));
  dds_qset_durability(q.get(),
                      transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, options_.history_depth);
  r.reader = DdsCheck(dds_create_reader(ros2_subscriber_, tp, q.get(), nullptr),
                      "dds_create_reader(" + dds_topic + ")");
  r.condition = DdsCheck(dds_create_readcondition(r.reader, DDS_ANY_STATE),
                         "dds_create_readcondition(" + dds_topic + ")");
  DdsCheck(dds_waitset_attach(waitset_, r.condition, 0), "dds_waitset_attach(" + dds_topic + ")");
  raw_.emplace(dds_topic, std::move(r));
}

int DdsFoxgloveBridge::TakeAll(Raw* r) {
  constexpr int kBatch = 32;
  int taken = 0;
  for (;;) {
    ddsi_serdata* data[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n = DdsCheck(dds_takecdr(r->reader, data, kBatch, info, DDS_ANY_STATE),
                                    "dds_takecdr(" + r->info.dds_topic + ")");
    for (int i = 0; i < n; ++i) {
      if (info[i].valid_data) {
        const size_t size = ddsi_serdata_size(data[i]);
        scratch_.resize(size);
        ddsi_serdata_to_ser(data[i], 0, size, scratch_.data());
        const int64_t pub = info[i].source_timestamp;
        const int64_t stamp = pub > 0 ? pub : StampOrNow(0);
        bool sent = false;
        if (r->channel != 0) {
          view_.server().Publish(r->channel, static_cast<uint64_t>(stamp), scratch_.data(), size);
          sent = true;
        } else {
          // /tf_static: decode and merge (PublishStaticTransforms keeps the union by child).
          ros2::CdrSample msg(r->desc);
          try {
            ros2::DeserializeCdr(scratch_.data(), size, r->desc, msg.get(), r->info.dds_topic);
            const auto* m = msg.as<tf2_msgs_msg_dds__TFMessage_>();
            std::vector<ros2::FrameTransform> ts;
            for (uint32_t k = 0; k < m->transforms._length; ++k) {
              const auto& t = m->transforms._buffer[k];
              ros2::FrameTransform f;
              f.parent = t.header.frame_id != nullptr ? t.header.frame_id : "";
              f.child = t.child_frame_id != nullptr ? t.child_frame_id : "";
              const auto& q = t.transform.rotation;
              const auto& p = t.transform.translation;
              f.parent_from_child =
                  Rigid3d(Eigen::Quaterniond(q.w, q.x, q.y, q.z), {p.x, p.y, p.z});
              ts.push_back(f);
            }
            view_.PublishStaticTransforms(ts, stamp);
            sent = true;
          } catch (const InputError&) {
            // A sample that does not decode, or with bad frames: not forwarded.
          }
        }
        if (sent) {
          ++r->info.messages;
          r->info.bytes += static_cast<int64_t>(size);
          ++taken;
          bytes_ += static_cast<int64_t>(size);
        }
      }
      ddsi_serdata_unref(data[i]);
    }
    if (n < kBatch) break;
  }
  messages_ += taken;
  return taken;
}

int DdsFoxgloveBridge::Poll(double timeout_s) {
  const int64_t before = messages_;
  subscriber_->Poll(timeout_s / 2);
  DdsCheck(dds_waitset_wait(waitset_, nullptr, 0, ToDuration(timeout_s / 2)), "dds_waitset_wait");
  Discover();
  for (auto& [name, r] : raw_) TakeAll(&r);
  return static_cast<int>(messages_ - before);
}

std::vector<BridgedTopic> DdsFoxgloveBridge::Topics() const {
  std::map<std::string, BridgedTopic> all = converted_;
  for (const auto& [name, r] : raw_) {
    BridgedTopic& t = all[r.info.topic];
    if (t.topic.empty()) {
      t = r.info;
    } else {
      t.messages += r.info.messages;
      t.bytes += r.info.bytes;
    }
  }
  std::vector<BridgedTopic> out;
  for (auto& [topic, t] : all) out.push_back(t);
  return out;
}

}  // namespace tp::transport::foxglove
