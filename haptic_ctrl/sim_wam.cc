#include "haptic_ctrl/sim_wam.h"

#include <Eigen/Cholesky>
#include <cmath>

#include "core/check.h"

namespace tp::haptic {

WamParams PerturbParams(const WamParams& nominal, double mass_rel, double com_rel,
                        std::uint32_t seed) {
  WamParams p = nominal;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& j : p.joints) {
    const double f = 1.0 + mass_rel * u(rng);
    j.mass *= f;
    j.inertia_at_com *= f;
    const double scale = com_rel * j.com_in_link.norm();
    for (int k = 0; k < 3; ++k) j.com_in_link[k] += scale * u(rng);
  }
  return p;
}

void SimWamConfig::Check() const {
  TP_THROW_UNLESS(std::isfinite(mass_rel) && mass_rel >= 0.0 && mass_rel <= 0.9,
                  "SimWamConfig.mass_rel = " << mass_rel << ": must be in [0, 0.9]");
  TP_THROW_UNLESS(std::isfinite(com_rel) && com_rel >= 0.0,
                  "SimWamConfig.com_rel = " << com_rel << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(torque_noise_std) && torque_noise_std >= 0.0,
                  "SimWamConfig.torque_noise_std = " << torque_noise_std << ": must be >= 0");
  ValidateFriction(friction, "SimWamConfig.friction");
}

namespace {
WamParams TrueParams(const WamModel& nominal, const SimWamConfig& c) {
  c.Check();
  WamParams p = PerturbParams(nominal.params(), c.mass_rel, c.com_rel, c.seed);
  if (!c.gravity) p.gravity_in_robot.setZero();
  return p;
}
}  // namespace

SimWam::SimWam(const WamModel& nominal, const SimWamConfig& config)
    : config_(config),
      true_model_(TrueParams(nominal, config), "SimWam true arm"),
      rng_(config.seed ^ 0x9e3779b9u) {}

void SimWam::Reset(const WamVector& q, const WamVector& qd) {
  TP_THROW_UNLESS(q.allFinite() && qd.allFinite(), "SimWam::Reset: state must be finite");
  q_ = q;
  qd_ = qd;
  t_ = 0.0;
}

WamVector SimWam::TrueGravity(const WamVector& q) const { return true_model_.Gravity(q); }

double SimWam::Energy() const {
  return 0.5 * qd_.dot(true_model_.MassMatrix(q_) * qd_) + true_model_.PotentialEnergy(q_);
}

WamVector SimWam::Acceleration(const WamVector& q, const WamVector& qd,
                               const WamVector& tau) const {
  WamMatrix D;
  WamVector h, c;
  true_model_.MassCoriolisGravity(q, qd, &D, &h, &c);
  const WamVector rhs = tau - h - c - FrictionTorques(config_.friction, qd);
  return D.llt().solve(rhs);
}

void SimWam::Step(const WamVector& tau_cmd, double dt) {
  TP_THROW_UNLESS(dt > 0.0 && std::isfinite(dt), "SimWam::Step: dt = " << dt << " must be > 0");
  WamVector tau = tau_cmd;
  if (config_.torque_noise_std > 0.0)
    for (int i = 0; i < kWamDof; ++i) tau[i] += config_.torque_noise_std * noise_(rng_);
  if (external_) tau += external_(t_, q_, qd_);
  if (config_.integrator == SimIntegrator::kSemiImplicitEuler) {
    qd_ += dt * Acceleration(q_, qd_, tau);
    q_ += dt * qd_;
  } else {
    const WamVector k1v = Acceleration(q_, qd_, tau), k1q = qd_;
    const WamVector q2 = q_ + 0.5 * dt * k1q, v2 = qd_ + 0.5 * dt * k1v;
    const WamVector k2v = Acceleration(q2, v2, tau);
    const WamVector& k2q = v2;
    const WamVector q3 = q_ + 0.5 * dt * k2q, v3 = qd_ + 0.5 * dt * k2v;
    const WamVector k3v = Acceleration(q3, v3, tau);
    const WamVector& k3q = v3;
    const WamVector q4 = q_ + dt * k3q, v4 = qd_ + dt * k3v;
    const WamVector k4v = Acceleration(q4, v4, tau);
    const WamVector& k4q = v4;
    q_ += dt / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
    qd_ += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
  t_ += dt;
}

}  // namespace tp::haptic
