// Simulated 4-DOF WAM used to exercise identification and control without hardware.
//
// The "true" arm is the nominal WamModel with each link's mass scaled by (1 + mass_rel u) and its
// centre of mass shifted by com_rel |com| u' per component (u, u' uniform in [-1, 1], seeded); the
// inertia about the com is scaled with the mass so it stays positive definite. Joint friction
// follows friction.h. The forward dynamics
//     qdd = D(q)^-1 (tau + tau_noise + tau_ext - h(q, qd) - c(q) - F(qd))
// are integrated with classic RK4 (default) or semi-implicit (symplectic) Euler; the intended step
// is dt = 0.2 ms (5 kHz). tau_noise is zero-mean Gaussian, drawn once per Step (zero-order hold).
// tau_ext is a hook for later work (motor torque ripple, user hand / force sensor): a callback of
// (t, q, qd), held constant over a Step.
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <string>

#include "haptic_ctrl/friction.h"
#include "haptic_ctrl/wam_model.h"

namespace tp::haptic {

enum class SimIntegrator { kRk4, kSemiImplicitEuler };

struct SimWamConfig {
  double mass_rel = 0.1;  // relative mass perturbation bound, in [0, 0.9]
  double com_rel = 0.1;   // relative com perturbation bound, >= 0
  std::uint32_t seed = 1;
  WamFriction friction{};         // true friction per joint
  double torque_noise_std = 0.0;  // N m, per joint, >= 0
  SimIntegrator integrator = SimIntegrator::kRk4;
  bool gravity = true;  // false: true arm has zero gravity
  void Check() const;   // throws tp::InputError naming the field
};

// Perturbs `nominal` as described above (pure function of the seed).
WamParams PerturbParams(const WamParams& nominal, double mass_rel, double com_rel,
                        std::uint32_t seed);

class SimWam {
 public:
  using ExternalTorque =
      std::function<WamVector(double t, const WamVector& q, const WamVector& qd)>;

  // Throws tp::InputError for out-of-range config fields or bad friction parameters.
  SimWam(const WamModel& nominal, const SimWamConfig& config);

  void Reset(const WamVector& q, const WamVector& qd = WamVector::Zero());
  // Advances by dt (> 0) with joint torque command tau held constant.
  void Step(const WamVector& tau, double dt);

  const WamVector& q() const { return q_; }
  const WamVector& qd() const { return qd_; }
  double time() const { return t_; }

  const WamModel& true_model() const { return true_model_; }
  const WamFriction& true_friction() const { return config_.friction; }
  const SimWamConfig& config() const { return config_; }
  // True gravity torques (zero when config.gravity is false).
  WamVector TrueGravity(const WamVector& q) const;
  // Kinetic + potential energy of the true arm (potential zero when gravity is off).
  double Energy() const;

  void SetExternalTorque(ExternalTorque f) { external_ = std::move(f); }

 private:
  WamVector Acceleration(const WamVector& q, const WamVector& qd, const WamVector& tau) const;

  SimWamConfig config_;
  WamModel true_model_;
  WamVector q_ = WamVector::Zero(), qd_ = WamVector::Zero();
  double t_ = 0.0;
  std::mt19937 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  ExternalTorque external_;
};

}  // namespace tp::haptic
