#include "sim/simulated_wam_device.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace tp::sim {

using Vec3 = Eigen::Vector3d;

// ---------------------------------------------------------------- hand

void UserHandConfig::Check() const {
  TP_THROW_UNLESS(std::isfinite(stiffness) && stiffness >= 0,
                  "UserHandConfig.stiffness = " << stiffness << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(damping) && damping >= 0,
                  "UserHandConfig.damping = " << damping << ": must be >= 0");
  TP_THROW_UNLESS(max_force > 0, "UserHandConfig.max_force = " << max_force << ": must be > 0");
  TP_THROW_UNLESS(handle_in_tool.allFinite(), "UserHandConfig.handle_in_tool is not finite");
  TP_THROW_UNLESS(std::isfinite(sensor_noise_force) && sensor_noise_force >= 0,
                  "UserHandConfig.sensor_noise_force = " << sensor_noise_force << ": must be >= 0");
  TP_THROW_UNLESS(
      std::isfinite(sensor_noise_torque) && sensor_noise_torque >= 0,
      "UserHandConfig.sensor_noise_torque = " << sensor_noise_torque << ": must be >= 0");
  TP_THROW_UNLESS(lead_slow > 0, "UserHandConfig.lead_slow = " << lead_slow << ": must be > 0");
  TP_THROW_UNLESS(
      lead_stop > lead_slow || (std::isinf(lead_stop) && std::isinf(lead_slow)),
      "UserHandConfig.lead_stop = " << lead_stop << ": must be > lead_slow (" << lead_slow << ")");
  TP_THROW_UNLESS(give_up_after > 0,
                  "UserHandConfig.give_up_after = " << give_up_after << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(release_s) && release_s > 0,
                  "UserHandConfig.release_s = " << release_s << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(wiggle_m) && wiggle_m >= 0,
                  "UserHandConfig.wiggle_m = " << wiggle_m << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(wiggle_hz) && wiggle_hz > 0,
                  "UserHandConfig.wiggle_hz = " << wiggle_hz << ": must be > 0");
}

UserHand::UserHand(const UserHandConfig& config, const Vec3& start, std::vector<HandWaypoint> path)
    : config_(config), start_(start), path_(std::move(path)) {
  config_.Check();
  TP_THROW_UNLESS(start.allFinite(), "UserHand: start is not finite");
  TP_THROW_UNLESS(!path_.empty(), "UserHand: empty path");
  double t = 0;
  for (size_t i = 0; i < path_.size(); ++i) {
    TP_THROW_UNLESS(path_[i].target_in_robot.allFinite(),
                    "UserHand: waypoint " << i << " is not finite");
    TP_THROW_UNLESS(std::isfinite(path_[i].duration) && path_[i].duration > 0,
                    "UserHand: waypoint " << i << " duration must be > 0");
    t += path_[i].duration;
    t_end_.push_back(t);
  }
}

void UserHand::Target(double t, Vec3* x, Vec3* xd) const noexcept {
  Vec3 a = start_;
  double t0 = 0;
  for (size_t i = 0; i < path_.size(); ++i) {
    const Vec3& b = path_[i].target_in_robot;
    if (t < t_end_[i]) {
      const double T = path_[i].duration, s = std::clamp((t - t0) / T, 0.0, 1.0);
      // Smooth step 3s^2 - 2s^3: zero velocity at both ends.
      const double h = s * s * (3 - 2 * s), dh = 6 * s * (1 - s) / T;
      *x = a + h * (b - a);
      *xd = dh * (b - a);
      return;
    }
    a = b;
    t0 = t_end_[i];
  }
  *x = a;
  xd->setZero();
}

const std::string& UserHand::Phase(double t) const noexcept {
  for (size_t i = 0; i < path_.size(); ++i)
    if (t < t_end_[i]) return path_[i].phase;
  return path_.back().phase;
}

std::vector<double> UserHand::SegmentEnds() const { return t_end_; }
double UserHand::duration() const { return t_end_.back(); }

double UserHand::PathTime(double t) const noexcept {
  if (!waits_for_tool()) return t;
  return tau_ + rate_ * std::max(0.0, t - t_tick_);
}

void UserHand::Tick(double t, double dt, const Vec3& x) noexcept {
  if (!waits_for_tool()) {
    tau_ = t;
    t_tick_ = t;
    return;
  }
  // Path time at t from the last tick's rate, then this tick's rate from the lag at t.
  tau_ = PathTime(t);
  t_tick_ = t;
  if (stats_.gave_up) {
    rate_ = 0;
    return;
  }
  Vec3 xh, xdh;
  Target(tau_, &xh, &xdh);
  const double lag = (xh - x).norm();
  rate_ = std::clamp((config_.lead_stop - lag) / (config_.lead_stop - config_.lead_slow), 0.0, 1.0);
  // Stopped: the clock under a tenth of its rate (the lag holds at about lead_stop while the tool
  // is held, so the rate flickers near 0); going again above half its rate (hysteresis: one stall
  // is not counted as many).
  const bool stopped = tau_ < duration() && (stalled_ ? rate_ < 0.5 : rate_ < 0.1);
  if (stopped) {
    if (!stalled_) {
      ++stats_.stalls;
      if (stats_.first_stall_path_t < 0) stats_.first_stall_path_t = tau_;
      stall_run_s_ = 0;
    }
    stall_run_s_ += dt;
    stats_.stalled_s += dt;
    stats_.longest_stall_s = std::max(stats_.longest_stall_s, stall_run_s_);
    if (stall_run_s_ >= config_.give_up_after) {
      hold_ = x;
      stats_.gave_up = true;
      stats_.gave_up_t = t;
      stats_.gave_up_path_t = tau_;
    }
  }
  stalled_ = stopped;
  // The jiggle: up and down while stopped, back to the path once it goes on.
  if (stalled_ && config_.wiggle_m > 0)
    wiggle_z_ = config_.wiggle_m * std::min(1.0, stall_run_s_) *
                std::sin(2 * M_PI * config_.wiggle_hz * stall_run_s_);
  else
    wiggle_z_ *= std::exp(-dt / 0.3);
}

Vec3 UserHand::Force(double t, const Vec3& x, const Vec3& xd) const noexcept {
  if (!enabled) return Vec3::Zero();
  Vec3 xh, xdh;
  const double tau = PathTime(t);
  Target(tau, &xh, &xdh);
  if (waits_for_tool()) xdh *= rate_;  // d x_target / dt = (d x_target / d tau) (d tau / dt)
  xh.z() += wiggle_z_;
  if (stats_.gave_up) {  // easing off towards where the tool was, then holding it there
    const double s = std::clamp((t - stats_.gave_up_t) / config_.release_s, 0.0, 1.0);
    xh += s * s * (3 - 2 * s) * (hold_ - xh);
    xdh.setZero();
  }
  Vec3 f = config_.stiffness * (xh - x) + config_.damping * (xdh - xd) + push;
  const double n = f.norm();
  if (n > config_.max_force) f *= config_.max_force / n;
  return f;
}

// ---------------------------------------------------------------- device

void SimulatedWamDeviceConfig::Check() const {
  wam.Check();
  ripple_config.Check();  // MotorRipple is built even when `ripple` is off
  TP_THROW_UNLESS(std::isfinite(sim_dt) && sim_dt > 0 && sim_dt <= 1e-2,
                  "SimulatedWamDeviceConfig.sim_dt = " << sim_dt << ": must be in (0, 0.01]");
}

namespace {
const SimulatedWamDeviceConfig& Checked(const SimulatedWamDeviceConfig& c) {
  c.Check();
  return c;
}
}  // namespace

SimulatedWamDevice::SimulatedWamDevice(const WamModel& nominal,
                                       const SimulatedWamDeviceConfig& config)
    : config_(Checked(config)),
      sim_(nominal, config.wam),
      ripple_(nominal.params().j2mp, config.ripple_config),
      rng_(config.wam.seed * 7919u + 17u) {
  sim_.SetExternalTorque(
      [this](double t, const WamVector& q, const WamVector& qd) { return External(t, q, qd); });
}

WamVector SimulatedWamDevice::External(double t, const WamVector& q, const WamVector& qd) {
  WamVector tau = config_.ripple ? ripple_.JointTorques(q) : WamVector::Zero();
  if (hand_ != nullptr) {
    const WamModel& m = sim_.true_model();
    const Eigen::Matrix4d T = m.RobotFromTool(q);
    const Eigen::Matrix<double, 3, kWamDof> Jv = m.Jacobian(q).topRows<3>();
    const Vec3 x = T.block<3, 1>(0, 3), xd = Jv * qd;
    const Vec3 F = hand_->Force(t, x, xd);
    tau += Jv.transpose() * F;
    const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
    const UserHandConfig& hc = hand_->config();
    sensor_.t = t;
    sensor_.force_in_robot = F;
    sensor_.force_in_sensor = R.transpose() * F;
    sensor_.torque_in_sensor = hc.handle_in_tool.cross(sensor_.force_in_sensor);
    if (hc.sensor_noise_force > 0)
      for (int i = 0; i < 3; ++i)
        sensor_.force_in_sensor[i] += hc.sensor_noise_force * noise_(rng_);
    if (hc.sensor_noise_torque > 0)
      for (int i = 0; i < 3; ++i)
        sensor_.torque_in_sensor[i] += hc.sensor_noise_torque * noise_(rng_);
  }
  return tau;
}

void SimulatedWamDevice::Reset(const WamVector& q, const WamVector& qd) {
  sim_.Reset(q, qd);
  tau_.setZero();
  sensor_ = ForceReading();
}

bool SimulatedWamDevice::Read(WamVector* q, WamVector* qd) noexcept {
  if (inject_) {
    inject_ = false;
    *q = inj_q_;
    *qd = inj_qd_;
    return true;
  }
  *q = sim_.q();
  *qd = sim_.qd();
  return true;
}

bool SimulatedWamDevice::Write(const WamVector& tau) noexcept {
  if (!tau.allFinite()) return false;
  tau_ = tau;
  return true;
}

void SimulatedWamDevice::Advance(double dt) noexcept {
  if (hand_ != nullptr)
    hand_->Tick(sim_.time(), dt, sim_.true_model().RobotFromTool(sim_.q()).block<3, 1>(0, 3));
  const int n = std::max(1, static_cast<int>(std::lround(dt / config_.sim_dt)));
  const double h = dt / n;
  for (int i = 0; i < n; ++i) sim_.Step(tau_, h);
}

}  // namespace tp::sim
