#include "haptic_ctrl/ripple.h"

#include <Eigen/LU>
#include <cmath>
#include <random>

#include "core/check.h"

namespace tp::haptic {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;

bool IsPowerOfTwo(std::size_t n) { return n != 0 && (n & (n - 1)) == 0; }
}  // namespace

void MotorRippleConfig::Check() const {
  for (int m = 0; m < kWamDof; ++m)
    TP_THROW_UNLESS(std::isfinite(continuous_torque[m]) && continuous_torque[m] > 0.0,
                    "MotorRippleConfig.continuous_torque[" << m << "] = " << continuous_torque[m]
                                                           << ": must be > 0");
  TP_THROW_UNLESS(pole_pairs >= 1,
                  "MotorRippleConfig.pole_pairs = " << pole_pairs << ": must be >= 1");
  TP_THROW_UNLESS(harmonics.size() == amplitude_rel.size(),
                  "MotorRippleConfig.harmonics (" << harmonics.size() << ") and amplitude_rel ("
                                                  << amplitude_rel.size() << ") differ in size");
  for (std::size_t k = 0; k < harmonics.size(); ++k) {
    TP_THROW_UNLESS(harmonics[k] >= 1, "MotorRippleConfig.harmonics[" << k << "] = " << harmonics[k]
                                                                      << ": must be >= 1");
    TP_THROW_UNLESS(
        std::isfinite(amplitude_rel[k]) && amplitude_rel[k] >= 0.0 && amplitude_rel[k] <= 1.0,
        "MotorRippleConfig.amplitude_rel[" << k << "] = " << amplitude_rel[k]
                                           << ": must be in [0, 1]");
  }
}

MotorRipple::MotorRipple(const Eigen::Matrix4d& j2mp, const MotorRippleConfig& c) : j2mp_(j2mp) {
  TP_THROW_UNLESS(j2mp.allFinite() && std::abs(j2mp.determinant()) > 1e-9,
                  "MotorRipple: j2mp must be finite and invertible");
  c.Check();
  std::mt19937 rng(c.seed);
  std::uniform_real_distribution<double> u(0.0, kTwoPi);
  for (int m = 0; m < kWamDof; ++m) {
    for (std::size_t k = 0; k < c.harmonics.size(); ++k)
      terms_[m].push_back(Term{static_cast<double>(c.harmonics[k] * c.pole_pairs),
                               c.amplitude_rel[k] * c.continuous_torque[m], u(rng)});
  }
}

double MotorRipple::MotorTorque(int motor, double theta_m) const noexcept {
  if (motor < 0 || motor >= kWamDof) return 0.0;
  double r = 0.0;
  for (const Term& t : terms_[motor]) r += t.amplitude * std::sin(t.cycles * theta_m + t.phase);
  return r;
}

WamVector MotorRipple::MotorTorques(const WamVector& theta_m) const noexcept {
  WamVector r;
  for (int m = 0; m < kWamDof; ++m) r[m] = MotorTorque(m, theta_m[m]);
  return r;
}

WamVector MotorRipple::JointTorques(const WamVector& q) const noexcept {
  return j2mp_.transpose() * MotorTorques(j2mp_ * q);
}

SimWam::ExternalTorque MotorRipple::ExternalTorque() const {
  MotorRipple copy = *this;
  return [copy](double, const WamVector& q, const WamVector&) { return copy.JointTorques(q); };
}

RippleTable::RippleTable(std::vector<double> samples) : samples_(std::move(samples)) {
  TP_THROW_UNLESS(samples_.size() >= 16 && IsPowerOfTwo(samples_.size()),
                  "RippleTable: size " << samples_.size() << " must be a power of two >= 16");
  for (std::size_t i = 0; i < samples_.size(); ++i)
    TP_THROW_UNLESS(std::isfinite(samples_[i]), "RippleTable: sample " << i << " is not finite");
}

double RippleTable::spacing() const { return samples_.empty() ? 0.0 : kTwoPi / samples_.size(); }

double RippleTable::operator()(double theta) const noexcept {
  if (samples_.empty() || !std::isfinite(theta)) return 0.0;
  const std::int64_t n = static_cast<std::int64_t>(samples_.size());
  const double x = std::fmod(theta, kTwoPi) / kTwoPi * static_cast<double>(n);  // in (-n, n)
  const double fl = std::floor(x);
  const double frac = x - fl;
  const std::int64_t i0 = static_cast<std::int64_t>(fl) & (n - 1);
  const std::int64_t i1 = (i0 + 1) & (n - 1);
  return (1.0 - frac) * samples_[i0] + frac * samples_[i1];
}

RippleTable BuildRippleTable(const std::vector<double>& theta, const std::vector<double>& torque,
                             int table_size, double* mean_out) {
  TP_THROW_UNLESS(
      theta.size() == torque.size(),
      "BuildRippleTable: " << theta.size() << " angles but " << torque.size() << " torques");
  TP_THROW_UNLESS(table_size >= 16 && IsPowerOfTwo(static_cast<std::size_t>(table_size)),
                  "BuildRippleTable: table_size " << table_size << " must be a power of two >= 16");
  const std::int64_t n = table_size;
  std::vector<double> sum(n, 0.0);
  std::vector<int> count(n, 0);
  for (std::size_t s = 0; s < theta.size(); ++s) {
    TP_THROW_UNLESS(std::isfinite(theta[s]) && std::isfinite(torque[s]),
                    "BuildRippleTable: sample " << s << " is not finite");
    const double x = std::fmod(theta[s], kTwoPi) / kTwoPi * static_cast<double>(n);
    const std::int64_t i = static_cast<std::int64_t>(std::llround(x)) & (n - 1);
    sum[i] += torque[s];
    ++count[i];
  }
  double mean = 0.0;
  for (std::int64_t i = 0; i < n; ++i) {
    TP_THROW_UNLESS(count[i] > 0, "BuildRippleTable: no sample in bin "
                                      << i << " of " << n << " (record at least one revolution)");
    sum[i] /= count[i];
    mean += sum[i];
  }
  mean /= static_cast<double>(n);
  for (double& v : sum) v -= mean;
  if (mean_out) *mean_out = mean;
  return RippleTable(std::move(sum));
}

void RippleIdOptions::Check() const {
  // As BuildRippleTable requires, checked here before the run rather than after it.
  TP_THROW_UNLESS(
      table_size >= 16 && IsPowerOfTwo(static_cast<std::size_t>(table_size)),
      "RippleIdOptions.table_size = " << table_size << ": must be a power of two >= 16");
  TP_THROW_UNLESS(std::isfinite(rpm) && rpm > 0.0,
                  "RippleIdOptions.rpm = " << rpm << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(revolutions) && revolutions >= 1.0,
                  "RippleIdOptions.revolutions = " << revolutions << ": must be >= 1");
  TP_THROW_UNLESS(std::isfinite(settle) && settle >= 0.0,
                  "RippleIdOptions.settle = " << settle << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(dt) && dt > 0.0, "RippleIdOptions.dt = " << dt << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(omega) && omega > 0.0,
                  "RippleIdOptions.omega = " << omega << ": must be > 0");
  TP_THROW_UNLESS(home.allFinite(), "RippleIdOptions.home is not finite");
}

MotorRippleId IdentifyMotorRipple(SimWam* sim, const WamModel& model, const GravityFunction& g_ff,
                                  int motor, const RippleIdOptions& opt) {
  TP_THROW_UNLESS(sim != nullptr, "IdentifyMotorRipple: null sim");
  TP_THROW_UNLESS(motor >= 0 && motor < kWamDof,
                  "IdentifyMotorRipple: motor " << motor << " not in 0..3");
  opt.Check();
  const Eigen::Matrix4d& j2mp = model.params().j2mp;
  const Eigen::Matrix4d m2jp = j2mp.inverse();
  const Eigen::Matrix4d m2jt = m2jp.transpose();  // tau_m = j2mp^-T tau_j

  const double w = opt.rpm * kTwoPi / 60.0;  // rad/s at the motor
  const WamVector qd_ref = m2jp.col(motor) * w;
  const double t_rec = opt.revolutions * kTwoPi / w;
  // Limits over the whole run.
  const WamVector q_end = opt.home + qd_ref * (opt.settle + t_rec);
  for (int i = 0; i < kWamDof; ++i) {
    const auto& jp = model.params().joints[i];
    TP_THROW_UNLESS(
        opt.home[i] >= jp.q_min && opt.home[i] <= jp.q_max && q_end[i] >= jp.q_min &&
            q_end[i] <= jp.q_max,
        "IdentifyMotorRipple: joint " << i << " leaves its limits spinning motor " << motor);
  }
  const WamMatrix D = model.MassMatrix(opt.home);
  WamVector kp, ki, kd;
  for (int i = 0; i < kWamDof; ++i) {
    kp[i] = 3.0 * opt.omega * opt.omega * D(i, i);
    ki[i] = opt.omega * opt.omega * opt.omega * D(i, i);
    kd[i] = 3.0 * opt.omega * D(i, i);
  }

  sim->Reset(opt.home);
  WamVector integ = WamVector::Zero();
  const long steps_settle = static_cast<long>(std::ceil(opt.settle / opt.dt));
  const long steps_rec = static_cast<long>(std::ceil(t_rec / opt.dt));
  std::vector<double> theta, torque;
  theta.reserve(steps_rec);
  torque.reserve(steps_rec);
  for (long s = 0; s < steps_settle + steps_rec; ++s) {
    const double t = s * opt.dt;
    const WamVector q_ref = opt.home + qd_ref * t;
    const WamVector e = q_ref - sim->q();
    integ += e * opt.dt;
    const WamVector pid =
        kp.cwiseProduct(e) + ki.cwiseProduct(integ) + kd.cwiseProduct(qd_ref - sim->qd());
    if (s >= steps_settle) {
      theta.push_back(j2mp.row(motor).dot(sim->q()));
      torque.push_back(m2jt.row(motor).dot(pid));
    }
    sim->Step(g_ff(sim->q()) + pid, opt.dt);
  }
  MotorRippleId id;
  id.samples = static_cast<int>(theta.size());
  id.table = BuildRippleTable(theta, torque, opt.table_size, &id.mean_torque);
  return id;
}

WamVector RippleFeedForward::MotorTorques(const WamVector& theta_m) const noexcept {
  WamVector r;
  for (int m = 0; m < kWamDof; ++m) r[m] = tables[m](theta_m[m]);
  return r;
}

WamVector RippleFeedForward::JointTorques(const WamVector& q) const noexcept {
  return j2mp.transpose() * MotorTorques(j2mp * q);
}

}  // namespace tp::haptic
