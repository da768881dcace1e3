// Layered tissue contact for a probe (issue 16 part 4): soft skin, stiff bone, from signed
// distance grids of the CT's surfaces (haptic_ctrl/tissue_sdf.h), with a time-domain passivity
// observer and controller so that the bone can be rendered stiffer than the sampled wall allows.
//
// PROBE: a sphere of radius r (r = 0: a needle tip) centred on the device point x (model frame).
// LAYERS, outermost first (skin, then bone): the penetration of the probe into layer l is
//   d_l = max(0, r - phi_l(x))
// (exact for a sphere against the offset surface), and each layer pushes along grad(phi_l):
//   F_l = f_l grad(phi_l),  f_l = max(0, K_l d_l - B_l grad(phi_l) . xdot)
// (spring plus a damper acting only while compressed, clamped so the layer never pulls: a
// unilateral contact; with the unnormalised gradient of the trilinear grid the springs form the
// exact gradient field of U = sum_l 1/2 K_l d_l^2). Pressing into the skin meets K_skin; reaching
// the bone surface adds K_bone on top: the force's slope jumps there.
//
// PASSIVITY (the time-domain passivity observer / controller, Hannaford & Ryu, "Time-domain
// passivity control of haptic interfaces", IEEE T-RO 18(1), 2002; with the stored energy as the
// reference, Ryu, Preusche, Hannaford & Hirzinger, "Time domain passivity control with reference
// energy following", IEEE TCST 13(5), 2005). The force sent at tick n - 1 is held (zero-order hold)
// while the device moves from x_{n-1} to x_n, so the energy the device puts into the virtual tissue
// over that sample is exactly -F_{n-1} . (x_n - x_{n-1}) (F is the force on the user). The
// observer sums it, E_in(n), and compares it with what a continuous-time (passive) tissue would
// hold, the springs' energy U(x_n):
//   E_obs(n) = min(E_obs(n-1), E_credit) + [-F_{n-1} . (x_n - x_{n-1})] - [U(x_n) - U(x_{n-1})].
// E_obs < 0 means the sampled tissue has given out energy it never received (the zero-order hold's
// delay makes a stiff sampled spring active: Colgate & Schenkel 1997's b > K T / 2 + B). The
// controller then adds a variable damper that dissipates that energy within this tick:
//   alpha = min(alpha_max, -E_obs / (T |xdot|^2)),  F += -alpha xdot,
// and the dissipated energy comes back into E_obs through the next tick's measured flow (the
// observer sees the total force sent). E_credit (>= 0, default 0) caps the dissipation the
// observer may bank (a past damper's dissipation would otherwise mask later activity, the known
// weakness of the plain observer). alpha_max keeps the discrete damper itself stable
// (alpha T / m << 2 for the arm's effective mass m).
//
// REAL TIME: the constructor validates (tp::InputError) and copies; Step is noexcept and never
// allocates (fixed-size state, grids read only).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "haptic_ctrl/tissue_sdf.h"

namespace tp::haptic {

constexpr int kMaxTissueLayers = 4;

struct TissueLayerGains {
  std::string name;        // "skin", "bone"
  double stiffness = 0.0;  // K, N/m, >= 0
  double damping = 0.0;    // B, N s/m, >= 0
};

struct TissuePassivityConfig {
  bool enabled = true;       // the observer always runs; the controller only when enabled
  double max_damping = 0;    // alpha_max, N s/m, > 0 when enabled
  double energy_credit = 0;  // E_credit, J, >= 0
};

struct TissueContactConfig {
  double probe_radius = 0.002;           // m, >= 0
  std::vector<TissueLayerGains> layers;  // outermost first, 1..kMaxTissueLayers
  TissuePassivityConfig passivity;
  double sample_period = 1e-3;  // T, s, > 0
  // Throws tp::InputError naming `context` and the field.
  void Check(const std::string& context) const;
};

struct TissueState {
  Eigen::Vector3d device = Eigen::Vector3d::Zero();           // x, model frame
  Eigen::Vector3d force = Eigen::Vector3d::Zero();            // on the user, model frame, N (total)
  Eigen::Vector3d passivity_force = Eigen::Vector3d::Zero();  // the controller's part of force
  std::array<double, kMaxTissueLayers> depth{};               // d_l, m
  std::array<double, kMaxTissueLayers> phi{};  // phi_l(x), m (a large value outside a grid)
  std::array<double, kMaxTissueLayers> normal_force{};  // f_l, N
  int deepest_layer = -1;                               // innermost layer with d_l > 0 (-1: free)
  double stored_energy = 0;                             // U(x), J
  double energy_in = 0;             // E_in: the device's work on the tissue since Reset, J
  double energy_observed = 0;       // E_obs after this tick's control, J
  double passivity_damping = 0;     // alpha this tick, N s/m
  double energy_dissipated_pc = 0;  // sum of alpha |xdot|^2 T since Reset, J
};

class TissueRenderer {
 public:
  // One grid per layer (not owned; they must outlive the renderer), in the layers' order. Throws
  // tp::InputError for a bad config, a grid count that differs from the layers, or a bad grid.
  TissueRenderer(const TissueContactConfig& config,
                 const std::vector<const SignedDistanceGrid*>& grids);
  const TissueContactConfig& config() const { return config_; }

  // Forgets the energy history; the next Step starts the observer at x.
  void Reset() noexcept;
  // One tick: x, xdot in the model frame (finite: the caller checks). noexcept, no allocation.
  const TissueState& Step(const Eigen::Vector3d& x, const Eigen::Vector3d& xdot) noexcept;
  const TissueState& state() const { return state_; }

 private:
  TissueContactConfig config_;
  std::array<const SignedDistanceGrid*, kMaxTissueLayers> grids_{};
  int num_layers_ = 0;
  std::array<double, kMaxTissueLayers> k_{}, b_{};
  bool started_ = false;
  Eigen::Vector3d last_x_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_force_ = Eigen::Vector3d::Zero();
  double last_u_ = 0;
  TissueState state_;
};

}  // namespace tp::haptic
