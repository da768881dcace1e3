#include "transport/mcap/dds_recorder.h"

#include <dds/ddsi/ddsi_serdata.h>

#include <cstring>
#include <sstream>

#include "core/check.h"
#include "tp_transport.h"   // generated from transport/idl/tp_transport.idl
#include "tp_user_state.h"  // generated from transport/idl/tp_user_state.idl
#include "transport/qos_profiles.h"
#include "transport/ros2/ros2_types.h"

namespace tp::transport::mcap {
namespace {

struct KnownType {
  const dds_topic_descriptor_t* desc;
  std::string schema_name, encoding, text;
  bool ros2;
};

// Every type the recorder can take, by DDS type name.
const std::map<std::string, KnownType>& KnownTypes() {
  static const std::map<std::string, KnownType> types = [] {
    std::map<std::string, KnownType> m;
    for (const dds_topic_descriptor_t* d : {&tp_dds_Region_desc, &tp_dds_RegionRemoved_desc,
                                            &tp_dds_RigCalibration_desc, &tp_dds_NodeStatus_desc})
      m[d->m_typename] = {d, d->m_typename, "omgidl", TpTransportIdl(), false};
    m[tp_dds_UserState_desc.m_typename] = {&tp_dds_UserState_desc, tp_dds_UserState_desc.m_typename,
                                           "omgidl", TpUserStateIdl(), false};
    for (const ros2::Ros2TypeInfo& t : ros2::Ros2Types())
      m[t.desc->m_typename] = {t.desc, t.ros_name, "ros2msg", ros2::Ros2MsgSchema(t.ros_name),
                               true};
    return m;
  }();
  return types;
}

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

// rosbag2's offered_qos_profiles (one profile: the writer's reliability and durability; history
// unknown, infinite durations, as rosbag2 records them).
std::string OfferedQosYaml(bool reliable, bool transient_local) {
  std::ostringstream y;
  const char* inf = "\n    sec: 2147483647\n    nsec: 4294967295";
  y << "- history: 3\n  depth: 0\n  reliability: " << (reliable ? 1 : 2)
    << "\n  durability: " << (transient_local ? 1 : 2) << "\n  deadline:" << inf
    << "\n  lifespan:" << inf << "\n  liveliness: 1\n  liveliness_lease_duration:" << inf
    << "\n  avoid_ros_namespace_conventions: false";
  return y.str();
}

}  // namespace

void RecorderOptions::Check() const {
  TP_THROW_UNLESS(history_depth >= 1 && history_depth <= 100000,
                  "RecorderOptions.history_depth " << history_depth << ": must lie in 1..100000");
  for (const std::string& t : topics)
    TP_THROW_UNLESS(!t.empty() && t != "*", "RecorderOptions.topics: entry '"
                                                << t << "' (use an empty list to record all)");
}

bool RecorderOptions::Wants(const std::string& topic) const {
  if (topics.empty()) return true;
  for (const std::string& t : topics) {
    if (t.back() == '*' ? topic.compare(0, t.size() - 1, t, 0, t.size() - 1) == 0 : topic == t)
      return true;
  }
  return false;
}

DdsRecorder::DdsRecorder(DdsParticipant& participant, McapWriter& writer,
                         const RecorderOptions& options)
    : participant_(participant), writer_(writer), options_(options) {
  options_.Check();
  const dds_entity_t pp = participant_.participant();
  waitset_ = DdsCheck(dds_create_waitset(pp), "dds_create_waitset(recorder)");
  Qos sq;
  if (!options_.ros2_partition.empty()) {
    const char* parts[] = {options_.ros2_partition.c_str()};
    dds_qset_partition(sq.get(), 1, parts);
  }
  ros2_subscriber_ = DdsCheck(dds_create_subscriber(pp, sq.get(), nullptr),
                              "dds_create_subscriber(recorder, ROS 2 partition)");
  builtin_reader_ =
      DdsCheck(dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
               "dds_create_reader(DCPSPublication)");
  builtin_condition_ = DdsCheck(dds_create_readcondition(builtin_reader_, DDS_ANY_STATE),
                                "dds_create_readcondition(DCPSPublication)");
  DdsCheck(dds_waitset_attach(waitset_, builtin_condition_, 0), "dds_waitset_attach");
}

DdsRecorder::~DdsRecorder() {
  if (waitset_ > 0) dds_delete(waitset_);
  for (auto& [name, r] : readers_)
    if (r.reader > 0) dds_delete(r.reader);
  if (builtin_reader_ > 0) dds_delete(builtin_reader_);
  if (ros2_subscriber_ > 0) dds_delete(ros2_subscriber_);
}

void DdsRecorder::Discover() {
  TakeDiscoveredWriters(builtin_reader_,
                        [this](const char* topic, const char* type, const dds_qos_t* qos) {
                          AddReader(topic, type, qos);
                        });
}

void DdsRecorder::AddReader(const std::string& dds_topic, const std::string& type_name,
                            const dds_qos_t* writer_qos) {
  if (readers_.count(dds_topic)) return;
  const auto& known = KnownTypes();
  const auto it = known.find(type_name);
  if (it == known.end()) return;
  const KnownType& kt = it->second;
  std::string topic = dds_topic;
  if (kt.ros2) {
    if (dds_topic.rfind("rt/", 0) != 0) return;  // ROS 2 types travel on rt/ topics
    topic = dds_topic.substr(2);                 // "rt/tf" -> "/tf"
  }
  if (!options_.Wants(topic)) return;
  const std::string& partition =
      kt.ros2 ? options_.ros2_partition : participant_.options().partition;
  if (!InPartition(writer_qos, partition)) return;

  Reader r;
  r.info.topic = topic;
  r.info.dds_topic = dds_topic;
  r.info.type = kt.schema_name;
  r.desc = kt.desc;
  dds_reliability_kind_t rel = DDS_RELIABILITY_BEST_EFFORT;
  dds_duration_t blocking = 0;
  dds_durability_kind_t dur = DDS_DURABILITY_VOLATILE;
  if (writer_qos != nullptr) {
    dds_qget_reliability(writer_qos, &rel, &blocking);
    dds_qget_durability(writer_qos, &dur);
  }
  r.info.reliable = rel == DDS_RELIABILITY_RELIABLE;
  r.info.transient_local = dur != DDS_DURABILITY_VOLATILE;
  r.schema_name = kt.schema_name;
  r.schema_encoding = kt.encoding;
  r.schema_text = kt.text;
  if (kt.ros2) {
    r.metadata["offered_qos_profiles"] = OfferedQosYaml(r.info.reliable, r.info.transient_local);
  } else {
    r.metadata["dds_topic"] = dds_topic;
    r.metadata["partition"] = partition;
  }
  const dds_entity_t tp = DdsCheck(
      dds_create_topic(participant_.participant(), kt.desc, dds_topic.c_str(), nullptr, nullptr),
      "dds_create_topic(" + dds_topic + ")");
  Qos q;
  dds_qset_reliability(q.get(),
                       r.info.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       ToDuration(kMaxBlockingS));
  dds_qset_durability(
      q.get(), r.info.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, options_.history_depth);
  const dds_entity_t sub = kt.ros2 ? ros2_subscriber_ : participant_.subscriber();
  r.reader = DdsCheck(dds_create_reader(sub, tp, q.get(), nullptr),
                      "dds_create_reader(" + dds_topic + ")");
  r.condition = DdsCheck(dds_create_readcondition(r.reader, DDS_ANY_STATE),
                         "dds_create_readcondition(" + dds_topic + ")");
  DdsCheck(dds_waitset_attach(waitset_, r.condition, 0), "dds_waitset_attach(" + dds_topic + ")");
  readers_.emplace(dds_topic, std::move(r));
}

int DdsRecorder::TakeAll(Reader* r) {
  constexpr int kBatch = 32;
  int taken = 0;
  for (;;) {
    ddsi_serdata* data[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n = DdsCheck(dds_takecdr(r->reader, data, kBatch, info, DDS_ANY_STATE),
                                    "dds_takecdr(" + r->info.dds_topic + ")");
    const auto log_time = static_cast<uint64_t>(dds_time());
    for (int i = 0; i < n; ++i) {
      if (info[i].valid_data) {
        if (r->channel < 0) {
          auto s = schema_ids_.find(r->schema_name);
          if (s == schema_ids_.end())
            s = schema_ids_
                    .emplace(r->schema_name,
                             writer_.AddSchema(r->schema_name, r->schema_encoding, r->schema_text))
                    .first;
          r->channel = writer_.AddChannel(s->second, r->info.topic, "cdr", r->metadata);
        }
        const size_t size = ddsi_serdata_size(data[i]);
        scratch_.resize(size);
        ddsi_serdata_to_ser(data[i], 0, size, scratch_.data());
        const int64_t pub = info[i].source_timestamp;
        writer_.AddMessage(static_cast<uint16_t>(r->channel), ++r->sequence, log_time,
                           pub > 0 ? static_cast<uint64_t>(pub) : log_time, scratch_.data(), size);
        ++r->info.messages;
        r->info.bytes += static_cast<int64_t>(size);
        ++taken;
      }
      ddsi_serdata_unref(data[i]);
    }
    if (n < kBatch) break;
  }
  messages_ += taken;
  return taken;
}

int DdsRecorder::Poll(double timeout_s) {
  DdsCheck(dds_waitset_wait(waitset_, nullptr, 0, ToDuration(timeout_s)), "dds_waitset_wait");
  Discover();
  int n = 0;
  for (auto& [name, r] : readers_) {
    const int64_t before = r.info.bytes;
    n += TakeAll(&r);
    bytes_ += r.info.bytes - before;
  }
  return n;
}

std::vector<RecordedTopic> DdsRecorder::Topics() const {
  std::map<std::string, RecordedTopic> by_topic;
  for (const auto& [name, r] : readers_) {
    RecordedTopic t = r.info;
    dds_sample_lost_status_t lost{};
    if (dds_get_sample_lost_status(r.reader, &lost) == DDS_RETCODE_OK) t.lost = lost.total_count;
    dds_sample_rejected_status_t rej{};
    if (dds_get_sample_rejected_status(r.reader, &rej) == DDS_RETCODE_OK)
      t.rejected = rej.total_count;
    by_topic[t.topic] = t;
  }
  std::vector<RecordedTopic> out;
  out.reserve(by_topic.size());
  for (auto& [k, t] : by_topic) out.push_back(t);
  return out;
}

}  // namespace tp::transport::mcap
