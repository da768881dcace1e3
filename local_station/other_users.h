// The other local users (issue 19 part 2) as moving pieces of this station's world: each other
// station's held object, as it publishes it on tp_user_state (transport/user_state.h), in the
// shared remote world frame, which is the station frame of the world model and the overlay (the
// received points' frame). The overlay draws them (Pieces: one box per user, in a colour per
// station); the haptic contact renders them through the controller's moving obstacles.
//
// A user is drawn while it is alive (its DDS liveliness) and its newest state is at most
// max_age_s old (a station that stops publishing without dying is not drawn from a stale pose).
// A user that holds nothing (HeldShape::kNone) or a mesh this station does not know is not drawn
// (counted in stats().not_drawable). The stage is synchronous and unit-tested without DDS; the
// station's user-state thread feeds it and the overlay thread reads Pieces (both under the
// station's lock).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "haptic_ctrl/moving_obstacles.h"
#include "local_station/colored_mesh.h"
#include "transport/user_state.h"

namespace tp::station {

// Overlay keys of other users' pieces: the high bit set, so they never meet the world model's
// pieces (OverlayModel counts its keys up from 1).
inline constexpr uint64_t kOtherUserKeyBit = uint64_t{1} << 63;

// A box (centre and axes world_from_object, half extents) as 12 triangles, one colour, outward
// normals (counter-clockwise seen from outside).
ColoredMesh BoxPiece(const Rigid3d& world_from_object, const Eigen::Vector3d& half_extents,
                     const std::array<uint8_t, 3>& rgb);

struct OtherUsersStats {
  int64_t states = 0;        // states noted
  int64_t not_drawable = 0;  // states with no box (kNone, or a mesh id)
  int64_t users_seen = 0;    // distinct stations
  int64_t users_lost = 0;    // liveliness losses
};

class OtherUsers {
 public:
  // Notes the newest accepted state of a station, taken at now_s and measured at measured_s (both
  // this host's monotonic s; measured_s <= now_s: the take time less the sample's age by the wall
  // clocks, MeasuredAt). The velocity of its object is the finite difference over the measured
  // times of successive states (haptic::ObstacleVelocityEstimator: zero after a gap over 0.1 s).
  void Note(const transport::UserStateSample& state, double now_s, double measured_s);
  void Note(const transport::UserStateSample& state, double now_s) { Note(state, now_s, now_s); }
  // The station's liveliness (transport::UserStateCallbacks::on_liveliness).
  void SetAlive(const std::string& station, bool alive);

  // The boxes to draw now: (overlay key, piece) per alive user holding a box, with a state at
  // most max_age_s old. A station keeps its key for the session.
  std::vector<std::pair<uint64_t, ColoredMesh>> Pieces(double now_s, double max_age_s) const;
  // Every key this stage may have drawn (to remove the ones Pieces no longer gives).
  std::vector<uint64_t> Keys() const;

  // The same users as Pieces, as the haptic loop's moving obstacles (the controller's station
  // frame is the shared world frame: the station places it with SetStationPose(robot_from_world)),
  // stamped with their measured times and velocities; id = ObstacleId (stable for the session).
  // At most `capacity`; returns the number written.
  int Obstacles(double now_s, double max_age_s, haptic::ObstacleBox* out, int capacity) const;
  // The station an obstacle id stands for ("" when none).
  std::string StationOfObstacle(int id) const;
  static int ObstacleId(uint64_t key) { return static_cast<int>(key & ~kOtherUserKeyBit); }

  struct User {
    transport::UserStateSample state;
    bool alive = true;
    double received_s = 0;
    double measured_s = 0;
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // of the held object, world frame, m/s
    uint64_t key = 0;
    std::array<uint8_t, 3> rgb{};
  };
  const std::map<std::string, User>& users() const { return users_; }
  const OtherUsersStats& stats() const { return stats_; }

 private:
  std::map<std::string, User> users_;
  OtherUsersStats stats_;
  haptic::ObstacleVelocityEstimator velocity_;
};

// When a received state was measured, on this host's monotonic clock: its take time less its age
// by the wall clocks (receive_wall_ns - source_wall_ns, the hosts' clocks assumed in step, as
// NTP/PTP keeps them; a negative age, a clock ahead of ours, counts as 0).
double MeasuredAt(const transport::ReceivedUserState& r);

// The haptic loop's newest forces from the other users' objects (haptic::ObstacleState, per
// obstacle id, the controller's station frame = the world frame), handed from the loop's observer
// to the user-state thread by a sequence lock: one writer that never waits, locks or allocates;
// readers retry while a write is in progress (the writer takes well under a microsecond).
class UserForceBoard {
 public:
  struct Entry {
    int id = 0;
    Eigen::Vector3d force = Eigen::Vector3d::Zero();  // on this user, N
  };
  // The loop's observer: the obstacles in contact (in_contact, weight > 0) of `s`.
  void Write(const haptic::ObstacleState& s) noexcept;
  // The entries of the last complete write; returns their count (<= kMaxTracked).
  int Read(std::array<Entry, haptic::kMaxTracked>* out) const noexcept;

 private:
  std::atomic<uint32_t> seq_{0};
  std::atomic<int> count_{0};
  std::array<std::atomic<int>, haptic::kMaxTracked> id_{};
  std::array<std::atomic<double>, 3 * haptic::kMaxTracked> force_{};
};

}  // namespace tp::station
