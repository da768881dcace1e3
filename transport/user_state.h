// User state over DDS (issue 19 part 1): each local station publishes its user's head pose, held
// object (pose and shape), contact force and status; every other station and the remote site
// subscribe and keep the latest state per station.
//
//   DdsParticipant participant(dds);
//   UserStatePublisher pub(participant, {.station_id = "station_a"});
//   UserStateSample s;                       // fill in world-frame poses (see "Frames" below)
//   s.world_from_head = ToWorld(site.robot_from_world, robot_from_head);
//   pub.Publish(s);                          // >= 100 Hz, from a non-real-time thread
//
//   UserStateSubscriber sub(participant, {.own_station_id = "station_b"});
//   sub.Poll(0.01);                          // takes everything that arrived; liveliness events
//   for (const auto& [id, r] : sub.latest()) ... r.alive, r.state, r.latency_s ...
//
// Topic and QoS (one place: ApplyUserStateQos):
//   tp_user_state   best-effort, volatile, keep-last 1 (per station instance),
//                   liveliness automatic with a kUserStateLeaseS = 0.5 s lease.
// Best effort: a state is superseded 10 ms later, so a lost one costs one period and a slow reader
// never throttles a station. Liveliness: the writer's lease makes its participant assert itself
// at least every 0.5 s; when a station dies (process killed, host gone) the lease lapses and the
// reader drops the writer, which UserStateSubscriber reports as the station lost (on_liveliness
// false, stats().stations_lost) within the lease plus Cyclone's lease-check slack, measured
// 0.50 s on loopback (user_state_test.cc). An orderly exit (the writer or participant deleted)
// unregisters the instance and is reported at once.
//
// Frames: all poses and the force are in the shared remote world frame. A station holds its
// placement of that world in its robot frame (its site file, station::SiteConfig::robot_from_world)
// and converts before it publishes: world_from_x = robot_from_world^-1 * robot_from_x (ToWorld).
//
// Checks (both ends, CheckUserState): a sample with a non-finite pose or force, a quaternion whose
// norm is off 1 by more than kQuaternionNormTolerance (smaller errors are normalised), a box edge
// (2 x half extent) outside (0, 1 m], a mesh id that is empty or longer than kMaxIdLength, an
// unknown shape or status value, a bad station id, or a bad user_contacts list (over
// kMaxUserContacts entries, a bad, repeated or own station id, a non-finite force) is rejected. The
// publisher refuses it (Publish returns the reason, nothing is written); the subscriber drops it,
// never stores it, and counts it per reason (stats().rejected). The subscriber also rejects a
// station not in its allow-list (when one is given), a sample that claims the subscriber's own
// station id, and a sequence number not above the last one from the same writer (a reordered, stale
// sample).
//
// Threads: a publisher may be used from one thread at a time per call (Publish takes a mutex);
// a subscriber's Poll and accessors from one thread. The participant must outlive both. DDS
// failures throw DdsError (transport/dds_participant.h); bad options throw tp::InputError naming
// the field.
#pragma once

#include <dds/dds.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "calib/rigid_transform.h"
#include "transport/dds_participant.h"

namespace tp::transport {

inline constexpr const char* kUserStateTopic = "tp_user_state";
inline constexpr double kUserStateLeaseS = 0.5;  // writer liveliness lease (automatic)
// A quaternion on the wire whose norm is within this of 1 is normalised; beyond it the sample is
// rejected. A normalised double quaternion is unit to ~1e-15 and one from float math to ~1e-6;
// 1e-3 admits either after rounding or a few integration steps, while a zero, uninitialised or
// unnormalised (e.g. scaled) quaternion, which would mean a sender bug, is off by far more. A norm
// within 4 machine epsilons of 1 is left as it is (bit-exact), so checking twice changes nothing.
inline constexpr double kQuaternionNormTolerance = 1e-3;
inline constexpr double kMaxBoxEdgeM = 1.0;  // a held object's box edge (2 x half extent), m
inline constexpr size_t kMaxIdLength = 64;   // station and mesh ids, characters
inline constexpr size_t kMaxStatusMessageLength = 256;
inline constexpr size_t kMaxUserContacts = 8;  // entries of UserStateSample::user_contacts

enum class HeldShape : uint8_t { kNone = 0, kBox = 1, kMesh = 2 };
enum class UserStatus : uint8_t { kIdle = 0, kHolding = 1, kContact = 2, kFault = 3 };

// One user's state. Poses are world_from_x in the remote world frame (see "Frames").
struct UserStateSample {
  std::string station_id;
  uint64_t sequence = 0;       // set by UserStatePublisher::Publish (1, 2, ...)
  int64_t source_wall_ns = 0;  // CLOCK_REALTIME ns when measured; 0: Publish stamps it
  int64_t send_mono_ns = 0;    // CLOCK_MONOTONIC ns, set by Publish just before the write
  bool head_known = true;      // false: no head pose (no head camera, or not registered yet)
  Rigid3d world_from_head;     // unused when !head_known
  Rigid3d world_from_object;
  HeldShape shape = HeldShape::kNone;
  Eigen::Vector3d box_half_extents = Eigen::Vector3d::Zero();  // m (kBox)
  std::string mesh_id;                                         // kMesh
  Eigen::Vector3d contact_force = Eigen::Vector3d::Zero();     // N, world frame
  UserStatus status = UserStatus::kIdle;
  std::string status_message;
  // The other users' objects this user's object touches: per other station, the force on this
  // user's object from it (N, world frame). contact_force includes these and the remote scene's.
  struct Contact {
    std::string station_id;
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
  };
  std::vector<Contact> user_contacts;  // at most kMaxUserContacts, distinct station ids
};

// Why a sample was refused; the order is the order of the checks.
enum class UserStateReject : int {
  kOk = 0,
  kBadStationId,       // empty or longer than kMaxIdLength
  kUnknownStation,     // not in the subscriber's allow-list
  kOwnStation,         // claims the subscriber's own station id
  kNonFinitePose,      // NaN/Inf in a translation or quaternion
  kNonUnitQuaternion,  // | |q| - 1 | > kQuaternionNormTolerance
  kNonFiniteForce,     // NaN/Inf in contact_force
  kBadShape,           // unknown shape value, or a box edge outside (0, kMaxBoxEdgeM]
  kBadMeshId,          // kMesh with an empty or overlong mesh id
  kBadStatus,          // unknown status value or an overlong status message
  kBadUserContact,     // over kMaxUserContacts, a bad or repeated station id, a non-finite force
  kStale,              // sequence not above the last accepted one from the same writer
  kCount
};
inline constexpr int kNumUserStateRejects = static_cast<int>(UserStateReject::kCount);
const char* UserStateRejectName(UserStateReject r);  // "unknown_station", ...

// The checks every sample passes (both ends), station-independent part: the station id's form, the
// poses, force, shape, mesh id and status. Normalises quaternions within the tolerance in place.
// Returns kOk or the first reason found.
UserStateReject CheckUserState(UserStateSample* sample);

// world_from_x = robot_from_world^-1 * robot_from_x: a pose in the station's robot frame to the
// shared world frame, with the station's placement (SiteConfig::robot_from_world).
Rigid3d ToWorld(const Rigid3d& robot_from_world, const Rigid3d& robot_from_x);
// A force (or any free vector) in the robot frame to the world frame.
Eigen::Vector3d ForceToWorld(const Rigid3d& robot_from_world, const Eigen::Vector3d& f_in_robot);

// Clocks (ns).
int64_t MonotonicNs();
int64_t RealtimeNs();

// Fills the QoS of tp_user_state (writer and reader alike).
void ApplyUserStateQos(dds_qos_t* qos);
// Creates (or finds) the tp_user_state topic on the participant.
dds_entity_t CreateUserStateTopic(const DdsParticipant& participant);

struct UserStatePublisherOptions {
  std::string station_id;  // 1..kMaxIdLength characters; every sample is published under it
  // false: write samples unchecked (only for tests of the subscriber's rejections).
  bool check_samples = true;
  void Check() const;  // throws tp::InputError naming the field
};

struct UserStatePublisherStats {
  int64_t published = 0;
  int64_t refused = 0;  // samples CheckUserState refused (not written)
  std::array<int64_t, kNumUserStateRejects> refused_by_reason{};
};

class UserStatePublisher {
 public:
  UserStatePublisher(const DdsParticipant& participant, UserStatePublisherOptions options);
  ~UserStatePublisher();
  UserStatePublisher(const UserStatePublisher&) = delete;
  UserStatePublisher& operator=(const UserStatePublisher&) = delete;

  // Checks `sample` (a copy: the caller's is not changed), sets station id, sequence and stamps,
  // and writes it. Best-effort keep-last 1: never blocks on a reader. Returns kOk, or the reason
  // it was refused (counted, nothing written).
  UserStateReject Publish(const UserStateSample& sample);

  UserStatePublisherStats stats() const;
  int matched_readers() const;
  dds_entity_t writer() const { return writer_; }

 private:
  UserStatePublisherOptions options_;
  mutable std::mutex mutex_;
  UserStatePublisherStats stats_;
  uint64_t sequence_ = 0;
  dds_entity_t topic_ = 0, writer_ = 0;
};

// The latest accepted state of one station.
struct ReceivedUserState {
  UserStateSample state;
  bool alive = true;            // false once the station is lost (its entry is kept)
  int64_t receive_mono_ns = 0;  // CLOCK_MONOTONIC at take
  int64_t receive_wall_ns = 0;  // CLOCK_REALTIME at take
  int64_t write_wall_ns = 0;    // the DDS source timestamp (writer's CLOCK_REALTIME)
  // receive_mono - send_mono: publish to take, meaningful on one host only (one monotonic clock).
  double latency_s = 0;
  int64_t samples = 0;  // accepted from this station so far
};

struct UserStateSubscriberOptions {
  std::string own_station_id;                 // samples claiming it are rejected; "" = none
  std::vector<std::string> allowed_stations;  // empty: any station id
  int take_batch = 32;                        // samples per dds_take, >= 1
  void Check() const;                         // throws tp::InputError naming the field
};

struct UserStateSubscriberStats {
  int64_t accepted = 0;
  int64_t rejected = 0;
  std::array<int64_t, kNumUserStateRejects> rejected_by_reason{};
  int64_t stations_lost = 0;  // liveliness-lost events
  int64_t samples_lost = 0;   // DDS sample-lost status (best effort gaps seen by DDS)
  int64_t rejected_count(UserStateReject r) const {
    return rejected_by_reason[static_cast<int>(r)];
  }
};

struct UserStateCallbacks {
  std::function<void(const ReceivedUserState&)> on_state;  // every accepted sample
  std::function<void(const std::string& station, bool alive)> on_liveliness;  // first seen / lost
  std::function<void(UserStateReject reason, const std::string& station)> on_reject;
};

class UserStateSubscriber {
 public:
  UserStateSubscriber(const DdsParticipant& participant, UserStateSubscriberOptions options,
                      UserStateCallbacks callbacks = {});
  ~UserStateSubscriber();
  UserStateSubscriber(const UserStateSubscriber&) = delete;
  UserStateSubscriber& operator=(const UserStateSubscriber&) = delete;

  // Waits up to timeout_s for data or a liveliness change, takes every sample and handles every
  // change. Returns the number of accepted samples.
  int Poll(double timeout_s);

  // Latest state per station id (lost stations stay, alive = false, until they publish again).
  const std::map<std::string, ReceivedUserState>& latest() const { return latest_; }
  bool IsAlive(const std::string& station) const;
  const UserStateSubscriberStats& stats() const { return stats_; }
  int matched_writers() const;
  dds_entity_t reader() const { return reader_; }

 private:
  void HandleSample(const void* sample, const dds_sample_info_t& info);
  void MarkLost(const std::string& station);
  void CheckWriters();
  void Reject(UserStateReject reason, const std::string& station);

  UserStateSubscriberOptions options_;
  UserStateCallbacks callbacks_;
  UserStateSubscriberStats stats_;
  std::map<std::string, ReceivedUserState> latest_;
  // Writer (publication handle) -> the station it published and its last accepted sequence.
  struct WriterInfo {
    std::string station;
    uint64_t last_sequence = 0;
  };
  std::map<dds_instance_handle_t, WriterInfo> writers_;
  struct Samples;
  Samples* samples_ = nullptr;
  dds_entity_t topic_ = 0, reader_ = 0, read_condition_ = 0, waitset_ = 0;
};

}  // namespace tp::transport
