#include "haptic_ctrl/haptic_controller.h"

#include <Eigen/LU>
#include <cmath>

#include "core/check.h"

namespace tp::haptic {

// ---------------------------------------------------------------- ModelExchange

ModelExchange::~ModelExchange() {
  delete pending_.exchange(nullptr);
  delete retired_.exchange(nullptr);
  delete current_;
}

void ModelExchange::Publish(std::unique_ptr<CollisionModel> model, double stamp) {
  Collect();
  Entry* e = new Entry{std::move(model), stamp};
  delete pending_.exchange(e, std::memory_order_acq_rel);  // one the consumer never took
}

void ModelExchange::Collect() { delete retired_.exchange(nullptr, std::memory_order_acq_rel); }

bool ModelExchange::Acquire(const CollisionModel** model, double* stamp) noexcept {
  bool changed = false;
  if (retired_.load(std::memory_order_acquire) == nullptr) {
    Entry* e = pending_.exchange(nullptr, std::memory_order_acq_rel);
    if (e != nullptr) {
      if (current_ != nullptr) retired_.store(current_, std::memory_order_release);
      current_ = e;
      changed = true;
    }
  }
  *model = current_ ? current_->model.get() : nullptr;
  *stamp = current_ ? current_->stamp : 0.0;
  return changed;
}

// ---------------------------------------------------------------- PoseMailbox

void PoseMailbox::Write(const Rigid3d& robot_from_station, double stamp) noexcept {
  const Eigen::Matrix3d R = robot_from_station.RotationMatrix();
  double v[13];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v[3 * r + c] = R(r, c);
  for (int i = 0; i < 3; ++i) v[9 + i] = robot_from_station.translation[i];
  v[12] = stamp;
  const std::uint64_t s = seq_.load(std::memory_order_relaxed);
  seq_.store(s + 1, std::memory_order_relaxed);  // odd: writing
  std::atomic_thread_fence(std::memory_order_release);
  for (int i = 0; i < 13; ++i) data_[i].store(v[i], std::memory_order_relaxed);
  seq_.store(s + 2, std::memory_order_release);
}

bool PoseMailbox::Read(Eigen::Matrix3d* R, Eigen::Vector3d* t, double* stamp) const noexcept {
  for (int attempt = 0; attempt < 3; ++attempt) {
    const std::uint64_t s0 = seq_.load(std::memory_order_acquire);
    if (s0 == 0) return false;
    if (s0 & 1u) continue;
    double v[13];
    for (int i = 0; i < 13; ++i) v[i] = data_[i].load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) != s0) continue;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) (*R)(r, c) = v[3 * r + c];
    *t = Eigen::Vector3d(v[9], v[10], v[11]);
    *stamp = v[12];
    return true;
  }
  return false;
}

// ---------------------------------------------------------------- config

std::string FaultNames(std::uint32_t f) {
  if (f == 0) return "none";
  static const char* names[] = {"state_nan",  "pose_nan",       "pose_stale",  "model_stale",
                                "torque_nan", "velocity_limit", "torque_limit"};
  std::string s;
  for (int i = 0; i < 7; ++i)
    if (f & (1u << i)) s += (s.empty() ? "" : "|") + std::string(names[i]);
  return s;
}

void HapticControllerConfig::Check(const std::string& ctx) const {
  TP_THROW_UNLESS(std::isfinite(rate_hz) && rate_hz >= 100 && rate_hz <= 10000,
                  ctx << ": rate_hz = " << rate_hz << " must be in [100, 10000]");
  for (int i = 0; i < kWamDof; ++i) {
    TP_THROW_UNLESS(std::isfinite(tau_max[i]) && tau_max[i] > 0,
                    ctx << ": tau_max[" << i << "] must be > 0");
    TP_THROW_UNLESS(std::isfinite(tau_fault[i]) && tau_fault[i] >= tau_max[i],
                    ctx << ": tau_fault[" << i << "] must be >= tau_max");
    TP_THROW_UNLESS(std::isfinite(qd_max[i]) && qd_max[i] > 0,
                    ctx << ": qd_max[" << i << "] must be > 0");
  }
  TP_THROW_UNLESS(std::isfinite(max_pose_age) && max_pose_age > 0,
                  ctx << ": max_pose_age must be > 0");
  TP_THROW_UNLESS(std::isfinite(max_model_age) && max_model_age >= 0,
                  ctx << ": max_model_age must be >= 0");
  TP_THROW_UNLESS(std::isfinite(null_kp) && null_kp >= 0 && std::isfinite(null_kd) && null_kd >= 0,
                  ctx << ": null_kp, null_kd must be >= 0");
  TP_THROW_UNLESS(q_rest.allFinite(), ctx << ": q_rest must be finite");
  contact_config.Check(ctx + ".contact_config");
  obstacle_config.Check(ctx + ".obstacle_config");
}

namespace {
const HapticControllerConfig& Checked(const HapticControllerConfig& c) {
  c.Check("HapticControllerConfig");
  return c;
}
const Compensation& Checked(const Compensation& c) {
  TP_THROW_UNLESS(c.gravity_k.allFinite(), "Compensation.gravity_k is not finite");
  ValidateFriction(c.friction, "Compensation.friction");
  TP_THROW_UNLESS(c.ripple.j2mp.allFinite(), "Compensation.ripple.j2mp is not finite");
  return c;
}
}  // namespace

// ---------------------------------------------------------------- controller

HapticController::HapticController(const WamModel& model, const Compensation& comp,
                                   const HapticControllerConfig& config)
    : model_(model),
      comp_(Checked(comp)),
      config_(Checked(config)),
      renderer_(config.contact_config),
      obstacle_renderer_(
          [&] {
            ObstacleConfig o = config.obstacle_config;
            o.sample_period = 1.0 / config.rate_hz;
            return o;
          }(),
          config.contact_config.laptop_size) {}

WamVector HapticController::GravityEstimate(const WamVector& q) const noexcept {
  return GravityRegressor(model_, q) * comp_.gravity_k;
}

void HapticController::Latch(std::uint32_t f) noexcept {
  faults_.fetch_or(f, std::memory_order_acq_rel);
}

void HapticController::Saturate(WamVector* tau) noexcept {
  double scale = 1.0;
  for (int i = 0; i < kWamDof; ++i) {
    const double a = std::abs((*tau)[i]);
    if (a > config_.tau_max[i]) scale = std::min(scale, config_.tau_max[i] / a);
  }
  out_.saturated = scale < 1.0;
  out_.saturation_scale = scale;
  if (scale < 1.0) *tau *= scale;
}

void HapticController::FallBack(const WamVector& q, bool q_finite) noexcept {
  out_.tau_contact.setZero();
  out_.tau_friction.setZero();
  out_.tau_ripple.setZero();
  out_.force_in_robot.setZero();
  out_.tau_gravity = q_finite ? GravityEstimate(q) : WamVector::Zero();
  WamVector tau = out_.tau_gravity;
  if (!tau.allFinite()) tau.setZero();
  Saturate(&tau);
  out_.tau = tau;
  out_.faults = faults_.load(std::memory_order_acquire);
}

const StepOutput& HapticController::Step(const DeviceState& s) noexcept {
  ++steps_;
  if (clear_requested_.exchange(false, std::memory_order_acq_rel)) {
    faults_.store(kFaultNone, std::memory_order_release);
    proxy_reset_ = true;
    obstacles_reset_ = true;
  }
  // Inputs from other threads.
  double mstamp = 0;
  if (models_.Acquire(&model_now_, &mstamp)) {
    ++model_swaps_;
  }
  model_stamp_ = mstamp;
  const ObstacleSet* obstacle_set = nullptr;
  // A new set is remembered until the obstacle renderer runs (not while faulted).
  obstacles_pending_ |= obstacles_in_.Acquire(&obstacle_set);
  out_.have_model = model_now_ != nullptr;
  {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    double st;
    if (pose_.Read(&R, &t, &st)) {
      if (!(R.allFinite() && t.allFinite() && std::isfinite(st))) {
        Latch(kFaultPoseNaN);
      } else {
        R_rs_ = R;
        t_rs_ = t;
        pose_stamp_ = st;
        pose_seen_ = true;
      }
    }
  }

  const bool q_finite = s.q.allFinite();
  if (!q_finite || !s.qd.allFinite() || !std::isfinite(s.t)) Latch(kFaultStateNaN);
  for (int i = 0; i < kWamDof; ++i)
    if (std::abs(s.qd[i]) > config_.qd_max[i]) Latch(kFaultVelocityLimit);
  if (!pose_seen_ || s.t - pose_stamp_ > config_.max_pose_age) Latch(kFaultPoseStale);
  if (config_.max_model_age > 0 && model_now_ != nullptr &&
      s.t - model_stamp_ > config_.max_model_age)
    Latch(kFaultModelStale);
  if (faults_.load(std::memory_order_acquire) != kFaultNone) {
    FallBack(s.q, q_finite);
    return out_;
  }

  // Kinematics in the robot frame, then the station frame.
  const Eigen::Matrix4d T = model_.RobotFromTool(s.q);
  const WamJacobian J = model_.Jacobian(s.q);
  const Eigen::Matrix<double, 3, kWamDof> Jv = J.topRows<3>();
  const Eigen::Vector3d x_r = T.block<3, 1>(0, 3), xd_r = Jv * s.qd;
  out_.x_in_robot = x_r;
  const Eigen::Vector3d x_s = R_rs_.transpose() * (x_r - t_rs_), xd_s = R_rs_.transpose() * xd_r;

  Eigen::Vector3d f_r = Eigen::Vector3d::Zero();
  if (config_.contact && model_now_ != nullptr) {
    if (proxy_reset_) {
      renderer_.Reset(x_s);
      proxy_reset_ = false;
    }
    out_.contact = renderer_.Step(*model_now_, x_s, xd_s);
    f_r = R_rs_ * out_.contact.force;
  } else {
    out_.contact = ContactState();
    out_.contact.device = out_.contact.proxy = x_s;
    proxy_reset_ = true;
  }
  // Moving obstacles (moving_obstacles.h), only while there are any (no cost otherwise).
  if (config_.contact && (obstacle_set->count > 0 || obstacle_renderer_.tracked() > 0)) {
    const Eigen::Vector3d p_static = model_now_ != nullptr ? out_.contact.proxy : x_s;
    if (obstacles_reset_) {
      obstacle_renderer_.Reset(p_static);
      obstacles_reset_ = false;
    }
    out_.obstacles =
        obstacle_renderer_.Step(obstacle_set, obstacles_pending_, s.t, p_static, x_s, xd_s);
    obstacles_pending_ = false;
    f_r += R_rs_ * out_.obstacles.force;
  } else if (out_.obstacles.count != 0) {
    out_.obstacles.count = 0;
    out_.obstacles.force.setZero();
    out_.obstacles.proxy = x_s;
  }
  out_.force_in_robot = f_r;
  out_.tau_contact = Jv.transpose() * f_r;
  out_.tau_gravity = config_.gravity_compensation ? GravityEstimate(s.q) : WamVector::Zero();
  out_.tau_friction =
      config_.friction_compensation ? FrictionTorques(comp_.friction, s.qd) : WamVector::Zero();
  out_.tau_ripple =
      config_.ripple_compensation ? comp_.ripple.JointTorques(s.q) : WamVector::Zero();
  WamVector tau = out_.tau_contact + out_.tau_gravity + out_.tau_friction + out_.tau_ripple;
  if (config_.null_kp > 0 || config_.null_kd > 0) {
    const Eigen::Matrix3d JJt = Jv * Jv.transpose();
    if (std::abs(JJt.determinant()) > 1e-9) {
      const Eigen::Matrix<double, kWamDof, 3> Jpinv = Jv.transpose() * JJt.inverse();
      const WamMatrix N = WamMatrix::Identity() - Jv.transpose() * Jpinv.transpose();
      tau += N * (-config_.null_kp * (s.q - config_.q_rest) - config_.null_kd * s.qd);
    }
  }
  if (!tau.allFinite()) {
    Latch(kFaultTorqueNaN);
    FallBack(s.q, q_finite);
    return out_;
  }
  for (int i = 0; i < kWamDof; ++i)
    if (std::abs(tau[i]) > config_.tau_fault[i]) Latch(kFaultTorqueLimit);
  if (faults_.load(std::memory_order_acquire) != kFaultNone) {
    FallBack(s.q, q_finite);
    return out_;
  }
  Saturate(&tau);
  out_.tau = tau;
  out_.faults = kFaultNone;
  return out_;
}

}  // namespace tp::haptic
