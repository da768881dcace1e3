// The 1 kHz haptic controller of the local station (paper Sec. 2.1-2.4, 3.2): contact force at the
// tool mapped to joint torques with gravity, friction and ripple compensation, a watchdog, and the
// lock-free inputs another thread feeds it (the station's pose from the vision loop, the collision
// model built from received points).
//
// TORQUE (one Step, q and qd from the device):
//   x = station_from_robot * p_tool(q),  xdot = R_station_from_robot Jv(q) qd
//   F = ContactRenderer::Step(model, x, xdot)            (station frame, contact.h)
//     + ObstacleRenderer::Step(...).force               (other users' boxes, moving_obstacles.h)
//   tau = Jv^T R_robot_from_station F + g^(q) + f^(qd) + r^(q) + tau_null
// g^ = psi(q) K^ (identified gravity, identification.h), f^ the friction model (friction.h) with
// the identified V, S, r^ the ripple tables (ripple.h), tau_null = (I - Jv^T Jv^+T)(-Kn (q -
// q_rest) - Bn qd) a posture term that produces no static force at the tool (Jv^+ = Jv^T (Jv
// Jv^T)^-1; it keeps the 4th DOF of the 4-DOF arm, redundant for a 3-D point, from drifting; 0 by
// default). SATURATION: if any |tau_i| > tau_max_i the whole vector is scaled by min_i tau_max_i /
// |tau_i| (the direction is kept). FAULT LIMITS: |qd_i| > qd_max_i or an unsaturated |tau_i| >
// tau_fault_i latches.
//
// WATCHDOG. Latches a fault (kept until ClearFault) when: q or qd is not finite; the station pose
// is older than max_pose_age or contains NaN; the model is older than max_model_age (when > 0); the
// torque is not finite; a limit above is exceeded. Faulted output: gravity compensation only,
// tau = g^(q) (saturated), or zero when q itself is not finite. A fault is never cleared by Step.
//
// REAL TIME. Configure (the constructor) validates and allocates; Step is noexcept, allocation-free
// (tested by counting operator new over 10,000 Steps), lock-free. SetStationPose (seqlock) and
// PublishModel (single-slot hand-off with a retired slot, ModelExchange) may be called from one
// other thread while Step runs; Step never waits on them.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "calib/rigid_transform.h"
#include "haptic_ctrl/contact.h"
#include "haptic_ctrl/friction.h"
#include "haptic_ctrl/identification.h"
#include "haptic_ctrl/moving_obstacles.h"
#include "haptic_ctrl/ripple.h"
#include "haptic_ctrl/wam_model.h"

namespace tp::haptic {

// Single-producer (any non-RT thread), single-consumer (the RT loop) hand-off of immutable models.
// Publish may allocate and delete; Acquire never does: it takes a pending model only when the
// retired slot is empty, and leaves the previous model there for the producer to delete (next
// Publish or Collect). So the loop never blocks, allocates or frees.
class ModelExchange {
 public:
  ModelExchange() = default;
  ~ModelExchange();
  ModelExchange(const ModelExchange&) = delete;
  ModelExchange& operator=(const ModelExchange&) = delete;

  // Producer side. `stamp`: time of the data (s, the controller's clock). Frees a retired model and
  // any pending model the consumer never took.
  void Publish(std::unique_ptr<CollisionModel> model, double stamp);
  void Collect();  // frees the retired model, if any
  // Consumer side: the newest model (nullptr before the first Publish) and its stamp. Returns true
  // when the model changed in this call.
  bool Acquire(const CollisionModel** model, double* stamp) noexcept;

 private:
  struct Entry {
    std::unique_ptr<CollisionModel> model;
    double stamp = 0;
  };
  std::atomic<Entry*> pending_{nullptr};
  std::atomic<Entry*> retired_{nullptr};
  Entry* current_ = nullptr;  // consumer-owned
};

// Seqlock for the station pose: one writer, one reader; the reader retries at most 3 times and then
// keeps its last good copy (counted).
class PoseMailbox {
 public:
  void Write(const Rigid3d& robot_from_station, double stamp) noexcept;
  // Returns false when no consistent copy could be read (writer mid-update three times).
  bool Read(Eigen::Matrix3d* R, Eigen::Vector3d* t, double* stamp) const noexcept;
  bool written() const noexcept { return seq_.load(std::memory_order_acquire) != 0; }

 private:
  std::atomic<std::uint64_t> seq_{0};
  std::atomic<double> data_[13] = {};  // R (9, row-major), t (3), stamp
};

enum Fault : std::uint32_t {
  kFaultNone = 0,
  kFaultStateNaN = 1u << 0,    // q or qd not finite
  kFaultPoseNaN = 1u << 1,     // station pose not finite
  kFaultPoseStale = 1u << 2,   // no pose, or older than max_pose_age
  kFaultModelStale = 1u << 3,  // model older than max_model_age
  kFaultTorqueNaN = 1u << 4,   // computed torque not finite
  kFaultVelocityLimit = 1u << 5,
  kFaultTorqueLimit = 1u << 6,
};
std::string FaultNames(std::uint32_t faults);  // "pose_stale|velocity_limit", "none"

struct HapticControllerConfig {
  double rate_hz = 1000.0;  // loop rate (500 for a real WAM on its CAN bus), in [100, 10000]
  bool gravity_compensation = true;
  bool friction_compensation = true;
  bool ripple_compensation = true;
  bool contact = true;                          // render contact forces
  WamVector tau_max{30.0, 30.0, 15.0, 15.0};    // N m, saturation (scale the vector)
  WamVector tau_fault{60.0, 60.0, 30.0, 30.0};  // N m, unsaturated demand that latches a fault
  WamVector qd_max{3.0, 3.0, 4.0, 4.0};         // rad/s, latches a fault
  double max_pose_age = 0.5;                    // s; the station pose must be newer
  double max_model_age = 0.0;                   // s; 0 disables (a static mesh)
  double null_kp = 0.0, null_kd = 0.0;          // posture term gains (N m/rad, N m s/rad)
  WamVector q_rest{0.0, 0.0, 0.0, 1.5};
  ContactConfig contact_config;
  // Other users' held objects (moving_obstacles.h); its sample_period is replaced by 1 / rate_hz.
  ObstacleConfig obstacle_config;
  // Throws tp::InputError naming `context` and the field.
  void Check(const std::string& context) const;
};

// Identified compensation terms (what Configure needs from identification).
struct Compensation {
  GravityParamVector gravity_k = GravityParamVector::Zero();  // full K^ (basis.ToFull(beta))
  WamFriction friction{};
  RippleFeedForward ripple;
};

struct DeviceState {
  double t = 0.0;  // s, the clock the pose and model stamps use
  WamVector q = WamVector::Zero(), qd = WamVector::Zero();
};

struct StepOutput {
  WamVector tau = WamVector::Zero();  // command, N m
  std::uint32_t faults = kFaultNone;  // latched faults
  bool saturated = false;
  double saturation_scale = 1.0;
  bool have_model = false;
  ContactState contact;  // station frame; the static model's part (force: without obstacles)
  // The moving obstacles' part (moving_obstacles.h): per-obstacle forces on this user (station
  // frame; publish them as contact_force), their sum, the pushed proxy. count == 0 when none.
  ObstacleState obstacles;
  Eigen::Vector3d x_in_robot = Eigen::Vector3d::Zero();
  // Contact force on the user: contact.force + obstacles.force, robot frame.
  Eigen::Vector3d force_in_robot = Eigen::Vector3d::Zero();
  WamVector tau_contact = WamVector::Zero(), tau_gravity = WamVector::Zero(),
            tau_friction = WamVector::Zero(), tau_ripple = WamVector::Zero();
};

class HapticController {
 public:
  // Configure: validates (tp::InputError) and allocates everything Step needs.
  HapticController(const WamModel& model, const Compensation& comp,
                   const HapticControllerConfig& config);

  // One tick. noexcept, no allocation, no locks.
  const StepOutput& Step(const DeviceState& s) noexcept;

  // Inputs from other threads (see the header comment).
  void SetStationPose(const Rigid3d& robot_from_station, double stamp) noexcept {
    pose_.Write(robot_from_station, stamp);
  }
  void PublishModel(std::unique_ptr<CollisionModel> model, double stamp) {
    models_.Publish(std::move(model), stamp);
  }
  void CollectRetiredModels() { models_.Collect(); }
  // Other users' held objects (moving_obstacles.h), station frame, stamps on DeviceState::t's
  // clock: replaces the whole set (an id absent from it fades out). One producer thread, ~100 Hz;
  // lock-free (triple buffer), no allocation. Keeps the first kMaxObstacles valid boxes and
  // returns how many; the rest are counted (obstacle_exchange().refused_capacity(),
  // rejected_invalid()).
  int SetObstacles(const ObstacleBox* boxes, int n) noexcept {
    return obstacles_in_.Publish(boxes, n);
  }
  const ObstacleExchange& obstacle_exchange() const { return obstacles_in_; }

  // Clears latched faults (non-RT; takes effect at the next Step) and re-places the proxy.
  void ClearFault() noexcept { clear_requested_.store(true, std::memory_order_release); }
  std::uint32_t faults() const noexcept { return faults_.load(std::memory_order_acquire); }

  const HapticControllerConfig& config() const { return config_; }
  const WamModel& model() const { return model_; }
  const StepOutput& last() const { return out_; }
  WamVector GravityEstimate(const WamVector& q) const noexcept;
  long steps() const { return steps_; }
  long model_swaps() const { return model_swaps_; }

 private:
  void Latch(std::uint32_t f) noexcept;
  void FallBack(const WamVector& q, bool q_finite) noexcept;
  void Saturate(WamVector* tau) noexcept;

  WamModel model_;
  Compensation comp_;
  HapticControllerConfig config_;
  ContactRenderer renderer_;
  ObstacleRenderer obstacle_renderer_;
  ObstacleExchange obstacles_in_;
  bool obstacles_reset_ = true, obstacles_pending_ = false;
  ModelExchange models_;
  PoseMailbox pose_;
  const CollisionModel* model_now_ = nullptr;
  double model_stamp_ = 0.0;
  Eigen::Matrix3d R_rs_ = Eigen::Matrix3d::Identity();  // robot_from_station
  Eigen::Vector3d t_rs_ = Eigen::Vector3d::Zero();
  double pose_stamp_ = -1e300;
  bool pose_seen_ = false;
  bool proxy_reset_ = true;
  std::atomic<std::uint32_t> faults_{kFaultNone};
  std::atomic<bool> clear_requested_{false};
  StepOutput out_;
  long steps_ = 0, model_swaps_ = 0;
};

}  // namespace tp::haptic
