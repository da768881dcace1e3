// Other users' held objects as moving obstacles of the haptic loop (issue 19 part 2, touch).
//
// FRAMES. Everything is in the controller's station frame (haptic_controller.h: x_s). A local
// station places the shared remote world with SetStationPose(robot_from_world), so its station
// frame IS the remote world frame: a UserStateSample's world_from_object (transport/user_state.h)
// gives an obstacle's centre (translation) and rotation (station_from_box) unchanged.
//
// GEOMETRY. Both are boxes: the held laptop (axis-aligned in the station frame, ContactConfig::
// laptop_size, centred on the proxy) and each obstacle (oriented: centre, rotation, half extents).
// BoxBoxPenetration is the separating axis test (Gottschalk, Lin & Manocha, "OBBTree", SIGGRAPH
// 1996): 15 candidate axes (3 + 3 face normals, 9 edge-edge cross products, the near-parallel
// ones skipped); the boxes overlap iff every axis overlaps; the penetration depth is the smallest
// overlap and the normal its axis, oriented from the obstacle towards the held box.
//
// PROXY (an extension of the god-object of contact.h). ContactRenderer moves its proxy p_s against
// the static model as before (untouched). The obstacles then push a copy of it out: for each
// obstacle in turn, if the laptop box at p overlaps the obstacle (its centre extrapolated to now,
// below), p moves out along one axis by that axis' overlap, so the proxy never ends a tick inside
// an obstacle (the last one processed; one pushing the proxy into an earlier one is not resolved
// again: LIMITATION, as is the proxy being pushed into the static model: the obstacle wins). The
// axis is chosen with history, so a thin obstacle is never popped through: if last tick's proxy
// was free of the obstacle (as it is now), the axis that entered overlap LAST on the straight path
// from last tick's proxy to p (the face hit, as the god-object's time of impact); while in contact
// the same axis as last tick; a first contact that starts overlapped (an obstacle appearing on
// the proxy, or moving into it) takes the SAT's minimum-penetration axis.
//
// FORCE ("other user" region, soft; default Table 2's L level, 500 N/m, 2 N s/m; configurable):
// per obstacle i with push depth d_i >= 0 along n_i (unit, towards the laptop):
//   F_i = w_i * min(max_force, max(0, k d_i - b n_i . (xdot - v_i))) n_i
// (the damper acts only while the spring is compressed and never pulls: unilateral, as contact.h;
// v_i the obstacle's velocity). For a static obstacle (v_i = 0) and no static model this is the
// force ContactRenderer renders for a wall of the same geometry and the same gains (tested).
// The force on the user is the sum of the static force and sum_i F_i; -F_i is the reaction the
// other user should feel: publish F_i (ObstacleForce::force, station = world frame) as the
// station's contact_force; the other station's own F_j from this station's box should equal -F_i
// (mismatch |F_i + F_j|, both in the world frame, within the tolerance stated in the test).
//
// TIME. An obstacle's centre is extrapolated by its velocity over min(age, horizon) (age = now -
// stamp; horizon 50 ms: the largest one-way delay of issue 19; a longer extrapolation of a hand's
// motion is a guess). An obstacle whose age exceeds stale_after (100 ms: 10 missed samples of the
// 100 Hz user state, twice the 50 ms delay budget, and well inside transport's 1 s liveliness) or
// that is absent from the newest update fades: w_i ramps from 1 to 0 over ramp_time (10 ms), then
// it is dropped and counted (stale_drops / removed_drops). A new obstacle ramps in over the same
// time (an obstacle appearing on the proxy would otherwise be a force step).
//
// DELAY (issue 19: stable and passive at one-way delays up to 50 ms). Each station renders its own
// spring against the other's box as last received; the delay makes the pair active (the plain
// spring-damper hands out energy at 50 ms: moving_obstacles_test.cc measures it). A passivity
// observer and controller per obstacle (Hannaford & Ryu, "Time-domain passivity control of haptic
// interfaces", IEEE Trans. Robotics and Automation 18(1), 2002) bounds what each station's
// coupling hands its own user:
//   E_i += -F_i(k-1) . (x(k) - x(k-1))   (the work this user did on the coupling, exact for the
//                                         zero-order hold: the force held over the displacement)
//   while E_i < 0: F_i -= alpha v_n, alpha = min(passivity_damping, -E_i / (v_n^2 T)), F_i kept
//                  in [0, max_force] (a variable damper on the normal velocity: it only takes
//                  energy out; H&R's one-tick repayment, capped).
// The observer acts a tick late and the clamps (never pull, at most max_force) can stop it from
// repaying at once, so the pair is passive up to a bounded transient, measured in the two-user
// test: 12 mJ at 50 ms against 4.7 J (and a 15 N limit cycle) for the plain spring-damper.
// What it costs: the coupling never gives a user net energy, so a user who YIELDS while pushed
// feels the push fade (damped) instead of being shoved; one who resists feels it in full (no
// motion, no energy: the observer does not act), so forces stay equal and opposite in steady
// contact. The wave-variable channel (delayed_coupling.h) transfers energy but needs the two
// stations to exchange a wave value every tick; the 100 Hz user state carries poses.
//
// CAPACITY. An update carries at most kMaxObstacles = 8 boxes (the users are 2 to 4);
// SetObstacles keeps the first 8 and refuses the rest, counted (refused_capacity). Invalid boxes
// (non-finite, not a rotation, a half extent outside (0, 0.5] m, i.e. an edge outside (0, 1] m as
// transport checks) are refused and counted (rejected_invalid). The renderer tracks at most
// kMaxTracked = 16 (8 current + 8 fading out); a new one beyond that is refused and counted.
//
// THREADS. SetObstacles (one producer thread, ~100 Hz) hands a fixed-size ObstacleSet to the 1 kHz
// loop through a triple buffer (three slots and one atomic index): no lock, no allocation, the
// loop never waits and always reads a complete set. ObstacleRenderer::Step is noexcept and
// allocation-free.
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <string>

namespace tp::haptic {

inline constexpr int kMaxObstacles = 8;
inline constexpr int kMaxTracked = 2 * kMaxObstacles;

struct OrientedBox {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // frame_from_box
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  // m, > 0
};

// The separating axis test between two boxes. Returns true when they overlap (depth > 0): then
// *depth is the smallest overlap over the candidate axes and *normal (unit) its axis, oriented from
// b towards a (moving a by depth * normal separates them). Either output may be null.
bool BoxBoxPenetration(const OrientedBox& a, const OrientedBox& b, double* depth,
                       Eigen::Vector3d* normal) noexcept;

// The 15 candidate axes of two boxes (unit; a skipped near-parallel edge pair gets a zero axis)
// and the overlap of the boxes along each (> 0: overlapping along it).
struct SatAxes {
  std::array<Eigen::Vector3d, 15> axis;
  std::array<double, 15> overlap;
  std::array<bool, 15> valid;
};
void ComputeSatAxes(const OrientedBox& a, const OrientedBox& b, SatAxes* out) noexcept;

struct ObstacleBox {
  int id = 0;       // the producer's key (e.g. an index of the other station); unique per update
  OrientedBox box;  // station frame, at `stamp`
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s, station frame
  double stamp = 0.0;                                  // s, the controller's clock (DeviceState::t)
};

struct ObstacleSet {
  int count = 0;
  std::array<ObstacleBox, kMaxObstacles> boxes{};
};

// Empty string when `b` is usable, else why not (naming the field).
std::string CheckObstacle(const ObstacleBox& b);

// Triple buffer of ObstacleSets: one producer, one consumer (the loop).
class ObstacleExchange {
 public:
  // Producer: validates and copies up to kMaxObstacles boxes, publishes them as one set; returns
  // the number accepted. noexcept, no allocation (the checks build no strings).
  int Publish(const ObstacleBox* boxes, int n) noexcept;
  // Consumer: the newest complete set (an empty one before the first Publish); true when it is new
  // since the last call.
  bool Acquire(const ObstacleSet** set) noexcept;

  long refused_capacity() const noexcept { return refused_capacity_.load(); }
  long rejected_invalid() const noexcept { return rejected_invalid_.load(); }
  long publishes() const noexcept { return publishes_.load(); }

 private:
  static constexpr unsigned kNew = 4u;
  std::array<ObstacleSet, 3> slots_{};
  std::atomic<unsigned> middle_{1};  // slot index | kNew
  unsigned back_ = 2, front_ = 0;    // producer-owned, consumer-owned
  std::atomic<long> refused_capacity_{0}, rejected_invalid_{0}, publishes_{0};
};

// Velocity from successive samples of the same object (non-RT helper for the producer): the
// finite difference of the centre over the stamps, zero for a first sample, a non-increasing
// stamp, or a gap over max_gap (s).
class ObstacleVelocityEstimator {
 public:
  explicit ObstacleVelocityEstimator(double max_gap = 0.1) : max_gap_(max_gap) {}
  // Fills b->velocity from the previous sample with b->id.
  void Update(ObstacleBox* b) noexcept;

 private:
  struct Last {
    int id = 0;
    bool used = false;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double stamp = 0;
  };
  double max_gap_;
  std::array<Last, kMaxTracked> last_{};
};

struct ObstacleConfig {
  double stiffness = 500.0;     // N/m (Table 2's L level: the softest non-zero)
  double damping = 2.0;         // N s/m (Table 2's L level)
  double max_force = 15.0;      // N, per obstacle
  double horizon = 0.05;        // s, longest extrapolation by the velocity
  double stale_after = 0.1;     // s, an older obstacle fades out
  double ramp_time = 0.01;      // s, fade in / out
  double sample_period = 1e-3;  // s, the loop period
  // Passivity observer + controller per obstacle (header comment, DELAY); false: the plain
  // spring-damper (active at 50 ms: moving_obstacles_test.cc).
  bool passivity_control = true;
  // N s/m, the controller's largest damping (DELAY): above 2 K T for K = 500 N/m, T = 50 ms.
  double passivity_damping = 60.0;
  void Check(const std::string& context) const;  // throws tp::InputError naming the field
};

struct ObstacleForce {
  int id = 0;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // on this user, station frame, N
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // towards the laptop (0: no contact)
  double depth = 0.0;                                // m, the proxy's push
  double weight = 0.0;                               // fade, [0, 1]
  bool in_contact = false;
  bool fading_out = false;
  double energy = 0.0;     // J, the passivity observer: net work this user did on the coupling
  bool pc_active = false;  // the passivity controller reduced the force this tick
};

struct ObstacleState {
  Eigen::Vector3d proxy = Eigen::Vector3d::Zero();  // the static proxy pushed out of the obstacles
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  // sum of the obstacles' forces, station frame
  int count = 0;                                    // entries of per_obstacle in use
  std::array<ObstacleForce, kMaxTracked> per_obstacle{};
  long stale_drops = 0, removed_drops = 0, refused_tracking = 0;
  long pc_ticks = 0;  // ticks (summed over obstacles) the passivity controller acted
};

class ObstacleRenderer {
 public:
  ObstacleRenderer(const ObstacleConfig& config, const Eigen::Vector3d& laptop_size);
  const ObstacleConfig& config() const { return config_; }
  // Forget every obstacle's history and place the proxy (call with ContactRenderer::Reset).
  void Reset(const Eigen::Vector3d& proxy) noexcept;
  // One tick: `set` (null: keep the last), `changed` when it is a new update; t: now (the stamps'
  // clock); p_static: ContactRenderer's proxy this tick; x, xdot: the device. noexcept, no
  // allocation.
  const ObstacleState& Step(const ObstacleSet* set, bool changed, double t,
                            const Eigen::Vector3d& p_static, const Eigen::Vector3d& x,
                            const Eigen::Vector3d& xdot) noexcept;
  const ObstacleState& state() const { return state_; }
  int tracked() const { return tracked_count_; }  // obstacles held (current and fading)

 private:
  struct Tracked {
    bool used = false, present = false, in_contact = false;
    ObstacleBox box;
    double weight = 0.0;
    int axis = -1;      // contact axis (SatAxes index) while in contact
    double sign = 1;    // orientation of that axis towards the laptop
    double energy = 0;  // passivity observer, J
    Eigen::Vector3d last_force = Eigen::Vector3d::Zero();  // rendered last tick
  };
  ObstacleConfig config_;
  Eigen::Vector3d half_;
  Eigen::Vector3d last_proxy_ = Eigen::Vector3d::Zero(), last_x_ = Eigen::Vector3d::Zero();
  bool have_last_ = false;
  int tracked_count_ = 0;
  std::array<Tracked, kMaxTracked> tracked_{};
  ObstacleState state_;
};

}  // namespace tp::haptic
