#include "transport/user_state.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/check.h"
#include "tp_user_state.h"  // generated from idl/tp_user_state.idl
#include "transport/qos_profiles.h"

namespace tp::transport {
namespace {

int64_t ClockNs(clockid_t clock) {
  timespec ts;
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

bool ValidId(const std::string& id) { return !id.empty() && id.size() <= kMaxIdLength; }

bool AllFinite(const Rigid3d& pose) {
  return pose.translation.allFinite() && pose.rotation.coeffs().allFinite();
}

// Normalises a quaternion whose norm is within the tolerance; false when it is not.
bool NormaliseQuaternion(Eigen::Quaterniond* q) {
  const double norm = q->norm();
  if (!(std::abs(norm - 1.0) <= kQuaternionNormTolerance)) return false;
  // Already unit to double precision: left bit-exact, so checking twice (publisher, then
  // subscriber) changes nothing.
  if (std::abs(norm - 1.0) > 4 * std::numeric_limits<double>::epsilon()) q->coeffs() /= norm;
  return true;
}

void PoseToWire(const Rigid3d& pose, tp_dds_UserPose* out) {
  for (int i = 0; i < 3; ++i) out->translation[i] = pose.translation[i];
  out->rotation_wxyz[0] = pose.rotation.w();
  out->rotation_wxyz[1] = pose.rotation.x();
  out->rotation_wxyz[2] = pose.rotation.y();
  out->rotation_wxyz[3] = pose.rotation.z();
}

// Exact copy (no normalisation: CheckUserState judges the norm).
Rigid3d PoseFromWire(const tp_dds_UserPose& in) {
  Rigid3d pose;
  pose.translation = Eigen::Vector3d(in.translation[0], in.translation[1], in.translation[2]);
  pose.rotation = Eigen::Quaterniond(in.rotation_wxyz[0], in.rotation_wxyz[1], in.rotation_wxyz[2],
                                     in.rotation_wxyz[3]);
  return pose;
}

void SampleFromWire(const tp_dds_UserState& s, UserStateSample* out) {
  out->station_id = s.station_id ? s.station_id : "";
  out->sequence = s.sequence_number;
  out->source_wall_ns = s.source_wall_ns;
  out->send_mono_ns = s.send_mono_ns;
  out->head_known = s.head_known;
  out->world_from_head = PoseFromWire(s.world_from_head);
  out->world_from_object = PoseFromWire(s.world_from_object);
  out->shape = static_cast<HeldShape>(static_cast<int>(s.shape));
  out->box_half_extents =
      Eigen::Vector3d(s.box_half_extents[0], s.box_half_extents[1], s.box_half_extents[2]);
  out->mesh_id = s.mesh_id ? s.mesh_id : "";
  out->contact_force = Eigen::Vector3d(s.contact_force[0], s.contact_force[1], s.contact_force[2]);
  out->status = static_cast<UserStatus>(static_cast<int>(s.status));
  out->status_message = s.status_message ? s.status_message : "";
  out->user_contacts.clear();
  // A sample over the bound keeps one entry more than allowed, so CheckUserState rejects it.
  const uint32_t n = std::min<uint32_t>(s.user_contacts._length, kMaxUserContacts + 1);
  for (uint32_t i = 0; i < n && s.user_contacts._buffer; ++i) {
    const tp_dds_UserContact& c = s.user_contacts._buffer[i];
    out->user_contacts.push_back(
        {c.station_id ? c.station_id : "", Eigen::Vector3d(c.force[0], c.force[1], c.force[2])});
  }
}

}  // namespace

const char* UserStateRejectName(UserStateReject r) {
  switch (r) {
    case UserStateReject::kOk:
      return "ok";
    case UserStateReject::kBadStationId:
      return "bad_station_id";
    case UserStateReject::kUnknownStation:
      return "unknown_station";
    case UserStateReject::kOwnStation:
      return "own_station";
    case UserStateReject::kNonFinitePose:
      return "non_finite_pose";
    case UserStateReject::kNonUnitQuaternion:
      return "non_unit_quaternion";
    case UserStateReject::kNonFiniteForce:
      return "non_finite_force";
    case UserStateReject::kBadShape:
      return "bad_shape";
    case UserStateReject::kBadMeshId:
      return "bad_mesh_id";
    case UserStateReject::kBadStatus:
      return "bad_status";
    case UserStateReject::kBadUserContact:
      return "bad_user_contact";
    case UserStateReject::kStale:
      return "stale";
    case UserStateReject::kCount:
      break;
  }
  return "invalid";
}

UserStateReject CheckUserState(UserStateSample* s) {
  if (!ValidId(s->station_id)) return UserStateReject::kBadStationId;
  if (!AllFinite(s->world_from_head) || !AllFinite(s->world_from_object))
    return UserStateReject::kNonFinitePose;
  // Both quaternions are judged before either is changed.
  Eigen::Quaterniond qh = s->world_from_head.rotation, qo = s->world_from_object.rotation;
  if (!NormaliseQuaternion(&qh) || !NormaliseQuaternion(&qo))
    return UserStateReject::kNonUnitQuaternion;
  if (!s->contact_force.allFinite()) return UserStateReject::kNonFiniteForce;
  switch (s->shape) {
    case HeldShape::kNone:
      break;
    case HeldShape::kBox: {
      const Eigen::Vector3d edge = 2.0 * s->box_half_extents;
      // Written so that NaN fails: !(0 < e && e <= max).
      for (int i = 0; i < 3; ++i) {
        if (!(edge[i] > 0.0 && edge[i] <= kMaxBoxEdgeM)) return UserStateReject::kBadShape;
      }
      break;
    }
    case HeldShape::kMesh:
      if (!ValidId(s->mesh_id)) return UserStateReject::kBadMeshId;
      break;
    default:
      return UserStateReject::kBadShape;
  }
  const int status = static_cast<int>(s->status);
  if (status < 0 || status > static_cast<int>(UserStatus::kFault) ||
      s->status_message.size() > kMaxStatusMessageLength)
    return UserStateReject::kBadStatus;
  if (s->user_contacts.size() > kMaxUserContacts) return UserStateReject::kBadUserContact;
  for (size_t i = 0; i < s->user_contacts.size(); ++i) {
    const UserStateSample::Contact& c = s->user_contacts[i];
    if (!ValidId(c.station_id) || c.station_id == s->station_id || !c.force.allFinite())
      return UserStateReject::kBadUserContact;
    for (size_t j = 0; j < i; ++j)
      if (s->user_contacts[j].station_id == c.station_id) return UserStateReject::kBadUserContact;
  }
  s->world_from_head.rotation = qh;
  s->world_from_object.rotation = qo;
  return UserStateReject::kOk;
}

Rigid3d ToWorld(const Rigid3d& robot_from_world, const Rigid3d& robot_from_x) {
  return robot_from_world.Inverse() * robot_from_x;
}

Eigen::Vector3d ForceToWorld(const Rigid3d& robot_from_world, const Eigen::Vector3d& f_in_robot) {
  return robot_from_world.rotation.conjugate() * f_in_robot;
}

int64_t MonotonicNs() { return ClockNs(CLOCK_MONOTONIC); }
int64_t RealtimeNs() { return ClockNs(CLOCK_REALTIME); }

void ApplyUserStateQos(dds_qos_t* qos) {
  dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, ToDuration(kUserStateLeaseS));
}

dds_entity_t CreateUserStateTopic(const DdsParticipant& participant) {
  return DdsCheck(dds_create_topic(participant.participant(), &tp_dds_UserState_desc,
                                   kUserStateTopic, nullptr, nullptr),
                  std::string("dds_create_topic(") + kUserStateTopic + ")");
}

// ---------------------------------------------------------------------------------------------
// Publisher

void UserStatePublisherOptions::Check() const {
  TP_THROW_UNLESS(ValidId(station_id), "user state publisher option 'station_id' = '"
                                           << station_id << "': must have 1.." << kMaxIdLength
                                           << " characters");
}

UserStatePublisher::UserStatePublisher(const DdsParticipant& participant,
                                       UserStatePublisherOptions options)
    : options_(std::move(options)) {
  options_.Check();
  topic_ = CreateUserStateTopic(participant);
  Qos qos;
  ApplyUserStateQos(qos.get());
  writer_ = DdsCheck(dds_create_writer(participant.publisher(), topic_, qos.get(), nullptr),
                     std::string("dds_create_writer(") + kUserStateTopic + ")");
}

UserStatePublisher::~UserStatePublisher() {
  // Unregisters the instance: readers see the station gone at once (an orderly exit).
  if (writer_ > 0) dds_delete(writer_);
}

UserStateReject UserStatePublisher::Publish(const UserStateSample& sample) {
  UserStateSample s = sample;
  s.station_id = options_.station_id;
  std::lock_guard<std::mutex> lock(mutex_);
  if (options_.check_samples) {
    const UserStateReject r = CheckUserState(&s);
    if (r != UserStateReject::kOk) {
      ++stats_.refused;
      ++stats_.refused_by_reason[static_cast<int>(r)];
      return r;
    }
  }
  tp_dds_UserState w{};
  w.station_id = const_cast<char*>(s.station_id.c_str());
  w.sequence_number = ++sequence_;
  w.source_wall_ns = s.source_wall_ns != 0 ? s.source_wall_ns : RealtimeNs();
  w.head_known = s.head_known;
  PoseToWire(s.world_from_head, &w.world_from_head);
  PoseToWire(s.world_from_object, &w.world_from_object);
  w.shape = static_cast<tp_dds_UserShapeKind>(static_cast<int>(s.shape));
  for (int i = 0; i < 3; ++i) {
    w.box_half_extents[i] = s.box_half_extents[i];
    w.contact_force[i] = s.contact_force[i];
  }
  w.mesh_id = const_cast<char*>(s.mesh_id.c_str());
  w.status = static_cast<tp_dds_UserStatusKind>(static_cast<int>(s.status));
  w.status_message = const_cast<char*>(s.status_message.c_str());
  std::vector<tp_dds_UserContact> contacts(s.user_contacts.size());  // unchecked: may exceed 8
  for (size_t i = 0; i < s.user_contacts.size(); ++i) {
    contacts[i].station_id = const_cast<char*>(s.user_contacts[i].station_id.c_str());
    for (int k = 0; k < 3; ++k) contacts[i].force[k] = s.user_contacts[i].force[k];
  }
  w.user_contacts._buffer = contacts.data();
  w.user_contacts._length = static_cast<uint32_t>(s.user_contacts.size());
  w.user_contacts._maximum = static_cast<uint32_t>(contacts.size());
  w.user_contacts._release = false;
  w.send_mono_ns = MonotonicNs();
  DdsCheck(dds_write(writer_, &w), std::string("dds_write(") + kUserStateTopic + ")");
  ++stats_.published;
  return UserStateReject::kOk;
}

UserStatePublisherStats UserStatePublisher::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

int UserStatePublisher::matched_readers() const {
  dds_publication_matched_status_t st;
  DdsCheck(dds_get_publication_matched_status(writer_, &st),
           std::string("dds_get_publication_matched_status(") + kUserStateTopic + ")");
  return static_cast<int>(st.current_count);
}

// ---------------------------------------------------------------------------------------------
// Subscriber

struct UserStateSubscriber::Samples {
  explicit Samples(int n) : samples(n), ptrs(n), infos(n) {
    for (int i = 0; i < n; ++i) ptrs[i] = &samples[i];
  }
  ~Samples() {
    for (tp_dds_UserState& s : samples)
      dds_sample_free(&s, &tp_dds_UserState_desc, DDS_FREE_CONTENTS);
  }
  std::vector<tp_dds_UserState> samples;
  std::vector<void*> ptrs;
  std::vector<dds_sample_info_t> infos;
  UserStateSample scratch;  // the sample being checked (reused: its strings keep their capacity)
};

void UserStateSubscriberOptions::Check() const {
  TP_THROW_UNLESS(own_station_id.empty() || ValidId(own_station_id),
                  "user state subscriber option 'own_station_id' = '"
                      << own_station_id << "': must have 1.." << kMaxIdLength << " characters");
  for (size_t i = 0; i < allowed_stations.size(); ++i) {
    TP_THROW_UNLESS(ValidId(allowed_stations[i]), "user state subscriber option 'allowed_stations["
                                                      << i << "]' = '" << allowed_stations[i]
                                                      << "': must have 1.." << kMaxIdLength
                                                      << " characters");
  }
  TP_THROW_UNLESS(
      take_batch >= 1 && take_batch <= 4096,
      "user state subscriber option 'take_batch' = " << take_batch << ": must lie in [1, 4096]");
}

UserStateSubscriber::UserStateSubscriber(const DdsParticipant& participant,
                                         UserStateSubscriberOptions options,
                                         UserStateCallbacks callbacks)
    : options_(std::move(options)), callbacks_(std::move(callbacks)) {
  options_.Check();
  samples_ = new Samples(options_.take_batch);
  try {
    topic_ = CreateUserStateTopic(participant);
    Qos qos;
    ApplyUserStateQos(qos.get());
    // A station's own states (its publisher on the same participant) are not delivered to its own
    // reader: they are expected, not bad input. A sample that still claims our id comes from
    // another participant and is rejected as kOwnStation.
    dds_qset_ignorelocal(qos.get(), DDS_IGNORELOCAL_PARTICIPANT);
    reader_ = DdsCheck(dds_create_reader(participant.subscriber(), topic_, qos.get(), nullptr),
                       std::string("dds_create_reader(") + kUserStateTopic + ")");
    DdsCheck(dds_set_status_mask(reader_, DDS_LIVELINESS_CHANGED_STATUS |
                                              DDS_SUBSCRIPTION_MATCHED_STATUS |
                                              DDS_DATA_AVAILABLE_STATUS),
             "dds_set_status_mask(tp_user_state)");
    read_condition_ = DdsCheck(dds_create_readcondition(reader_, DDS_ANY_STATE),
                               "dds_create_readcondition(tp_user_state)");
    waitset_ = DdsCheck(dds_create_waitset(participant.participant()), "dds_create_waitset");
    DdsCheck(dds_waitset_attach(waitset_, read_condition_, 0), "dds_waitset_attach(data)");
    DdsCheck(dds_waitset_attach(waitset_, reader_, 1), "dds_waitset_attach(reader status)");
  } catch (...) {
    if (waitset_ > 0) dds_delete(waitset_);
    if (reader_ > 0) dds_delete(reader_);
    delete samples_;
    throw;
  }
}

UserStateSubscriber::~UserStateSubscriber() {
  if (waitset_ > 0) dds_delete(waitset_);
  if (reader_ > 0) dds_delete(reader_);  // and its read condition
  delete samples_;
}

int UserStateSubscriber::Poll(double timeout_s) {
  DdsCheck(dds_waitset_wait(waitset_, nullptr, 0, ToDuration(std::max(0.0, timeout_s))),
           "dds_waitset_wait(tp_user_state)");
  const int64_t accepted_before = stats_.accepted;
  Samples& a = *samples_;
  const int n_max = static_cast<int>(a.samples.size());
  for (;;) {
    const int n = DdsCheck(dds_take(reader_, a.ptrs.data(), a.infos.data(), n_max, n_max),
                           std::string("dds_take(") + kUserStateTopic + ")");
    for (int i = 0; i < n; ++i) HandleSample(&a.samples[i], a.infos[i]);
    if (n < n_max) break;
  }
  dds_sample_lost_status_t lost;
  DdsCheck(dds_get_sample_lost_status(reader_, &lost), "dds_get_sample_lost_status(tp_user_state)");
  stats_.samples_lost = lost.total_count;
  dds_subscription_matched_status_t matched;
  DdsCheck(dds_get_subscription_matched_status(reader_, &matched),
           "dds_get_subscription_matched_status(tp_user_state)");
  dds_liveliness_changed_status_t lv;
  DdsCheck(dds_get_liveliness_changed_status(reader_, &lv),
           "dds_get_liveliness_changed_status(tp_user_state)");
  if (lv.alive_count_change != 0 || lv.not_alive_count_change != 0 ||
      matched.current_count_change != 0)
    CheckWriters();
  return static_cast<int>(stats_.accepted - accepted_before);
}

void UserStateSubscriber::Reject(UserStateReject reason, const std::string& station) {
  ++stats_.rejected;
  ++stats_.rejected_by_reason[static_cast<int>(reason)];
  if (callbacks_.on_reject) callbacks_.on_reject(reason, station);
}

void UserStateSubscriber::HandleSample(const void* raw, const dds_sample_info_t& info) {
  const tp_dds_UserState& w = *static_cast<const tp_dds_UserState*>(raw);
  if (!info.valid_data) {
    // Key only: the instance was unregistered (writer deleted) or disposed, or lost its writers.
    if (info.instance_state != DDS_ALIVE_INSTANCE_STATE && w.station_id != nullptr)
      MarkLost(w.station_id);
    return;
  }
  UserStateSample& s = samples_->scratch;
  SampleFromWire(w, &s);
  const UserStateReject form = CheckUserState(&s);
  if (form == UserStateReject::kBadStationId) return Reject(form, s.station_id);
  if (!options_.allowed_stations.empty() &&
      std::find(options_.allowed_stations.begin(), options_.allowed_stations.end(), s.station_id) ==
          options_.allowed_stations.end())
    return Reject(UserStateReject::kUnknownStation, s.station_id);
  if (!options_.own_station_id.empty() && s.station_id == options_.own_station_id)
    return Reject(UserStateReject::kOwnStation, s.station_id);
  if (form != UserStateReject::kOk) return Reject(form, s.station_id);
  WriterInfo& writer = writers_[info.publication_handle];
  if (writer.station == s.station_id && s.sequence <= writer.last_sequence)
    return Reject(UserStateReject::kStale, s.station_id);
  writer.station = s.station_id;
  writer.last_sequence = s.sequence;

  ReceivedUserState& r = latest_[s.station_id];
  const bool was_alive = r.samples > 0 && r.alive;
  r.state = s;
  r.alive = true;
  r.receive_mono_ns = MonotonicNs();
  r.receive_wall_ns = RealtimeNs();
  r.write_wall_ns = info.source_timestamp;
  r.latency_s = static_cast<double>(r.receive_mono_ns - s.send_mono_ns) * 1e-9;
  ++r.samples;
  ++stats_.accepted;
  if (!was_alive && callbacks_.on_liveliness) callbacks_.on_liveliness(s.station_id, true);
  if (callbacks_.on_state) callbacks_.on_state(r);
}

void UserStateSubscriber::MarkLost(const std::string& station) {
  auto it = latest_.find(station);
  if (it == latest_.end() || !it->second.alive) return;
  it->second.alive = false;
  ++stats_.stations_lost;
  if (callbacks_.on_liveliness) callbacks_.on_liveliness(station, false);
}

// The backstop for a killed station. Its writer's lease (0.5 s) lapsing turns the instance
// NOT_ALIVE_NO_WRITERS (HandleSample's invalid sample: measured 0.50 s after SIGKILL); its
// participant's lease (1 s) lapsing removes the writer from the matched publications. So on every
// liveliness or match change, a station whose writers are all gone is lost too (measured 1.00 s
// with the first path disabled; RegionSubscriber found Cyclone 0.10 sending no invalid sample in
// a similar case).
void UserStateSubscriber::CheckWriters() {
  std::vector<dds_instance_handle_t> matched(16);
  for (;;) {
    const dds_return_t n =
        DdsCheck(dds_get_matched_publications(reader_, matched.data(), matched.size()),
                 "dds_get_matched_publications(tp_user_state)");
    const bool fits = static_cast<size_t>(n) <= matched.size();
    matched.resize(static_cast<size_t>(n));
    if (fits) break;
  }
  std::map<std::string, bool> has_writer;
  for (auto it = writers_.begin(); it != writers_.end();) {
    const bool still = std::find(matched.begin(), matched.end(), it->first) != matched.end();
    if (still) {
      has_writer[it->second.station] = true;
      ++it;
    } else {
      it = writers_.erase(it);
    }
  }
  for (const auto& [station, r] : latest_) {
    if (r.alive && !has_writer.count(station)) MarkLost(station);
  }
}

bool UserStateSubscriber::IsAlive(const std::string& station) const {
  auto it = latest_.find(station);
  return it != latest_.end() && it->second.alive;
}

int UserStateSubscriber::matched_writers() const {
  dds_subscription_matched_status_t st;
  DdsCheck(dds_get_subscription_matched_status(reader_, &st),
           std::string("dds_get_subscription_matched_status(") + kUserStateTopic + ")");
  return static_cast<int>(st.current_count);
}

}  // namespace tp::transport
