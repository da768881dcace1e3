#include "haptic_ctrl/tissue_contact.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace tp::haptic {

void TissueContactConfig::Check(const std::string& context) const {
  TP_THROW_UNLESS(std::isfinite(probe_radius) && probe_radius >= 0,
                  context << ".probe_radius must be finite and >= 0, got " << probe_radius);
  TP_THROW_UNLESS(
      !layers.empty() && static_cast<int>(layers.size()) <= kMaxTissueLayers,
      context << ".layers must hold 1.." << kMaxTissueLayers << " layers, got " << layers.size());
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const TissueLayerGains& l = layers[i];
    const std::string where = context + ".layers[" + std::to_string(i) + "] ('" + l.name + "')";
    TP_THROW_UNLESS(std::isfinite(l.stiffness) && l.stiffness >= 0,
                    where << ".stiffness must be finite and >= 0 N/m, got " << l.stiffness);
    TP_THROW_UNLESS(std::isfinite(l.damping) && l.damping >= 0,
                    where << ".damping must be finite and >= 0 N s/m, got " << l.damping);
  }
  TP_THROW_UNLESS(std::isfinite(sample_period) && sample_period > 0,
                  context << ".sample_period must be > 0 s, got " << sample_period);
  if (passivity.enabled)
    TP_THROW_UNLESS(std::isfinite(passivity.max_damping) && passivity.max_damping > 0,
                    context << ".passivity.max_damping must be > 0 N s/m when the controller is "
                               "enabled, got "
                            << passivity.max_damping);
  TP_THROW_UNLESS(std::isfinite(passivity.energy_credit) && passivity.energy_credit >= 0,
                  context << ".passivity.energy_credit must be finite and >= 0 J, got "
                          << passivity.energy_credit);
}

TissueRenderer::TissueRenderer(const TissueContactConfig& config,
                               const std::vector<const SignedDistanceGrid*>& grids)
    : config_(config) {
  config_.Check("TissueContactConfig");
  TP_THROW_UNLESS(
      grids.size() == config_.layers.size(),
      "TissueRenderer: " << grids.size() << " grids for " << config_.layers.size() << " layers");
  num_layers_ = static_cast<int>(grids.size());
  for (int l = 0; l < num_layers_; ++l) {
    TP_THROW_UNLESS(grids[l] != nullptr,
                    "TissueRenderer: no grid for layer '" << config_.layers[l].name << "'");
    grids[l]->Check("TissueRenderer layer '" + config_.layers[l].name + "'");
    grids_[l] = grids[l];
    k_[l] = config_.layers[l].stiffness;
    b_[l] = config_.layers[l].damping;
  }
}

void TissueRenderer::Reset() noexcept {
  started_ = false;
  state_ = TissueState();
}

const TissueState& TissueRenderer::Step(const Eigen::Vector3d& x,
                                        const Eigen::Vector3d& xdot) noexcept {
  const double r = config_.probe_radius, T = config_.sample_period;
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  double u = 0;
  state_.device = x;
  state_.deepest_layer = -1;
  for (int l = 0; l < num_layers_; ++l) {
    double phi = 0;
    Eigen::Vector3d g;
    state_.depth[l] = 0;
    state_.normal_force[l] = 0;
    if (!grids_[l]->Sample(x, &phi, &g)) {
      state_.phi[l] = 1e9;  // outside the grid: free space
      continue;
    }
    state_.phi[l] = phi;
    const double d = r - phi;
    if (d <= 0) continue;
    const double fn = std::max(0.0, k_[l] * d - b_[l] * g.dot(xdot));
    f += fn * g;
    u += 0.5 * k_[l] * d * d;
    state_.depth[l] = d;
    state_.normal_force[l] = fn;
    state_.deepest_layer = l;
  }
  // Passivity observer: the energy the device put in over the last sample (the force then held)
  // against the change of the springs' energy.
  if (!started_) {
    started_ = true;
    state_.energy_in = 0;
    state_.energy_observed = 0;
    state_.energy_dissipated_pc = 0;
  } else {
    const double flow = -last_force_.dot(x - last_x_);
    state_.energy_in += flow;
    state_.energy_observed =
        std::min(state_.energy_observed, config_.passivity.energy_credit) + flow - (u - last_u_);
  }
  // Passivity controller: a damper that dissipates the observed deficit within this sample.
  double alpha = 0;
  const double v2 = xdot.squaredNorm();
  if (config_.passivity.enabled && state_.energy_observed < 0 && v2 > 1e-12)
    alpha = std::min(config_.passivity.max_damping, -state_.energy_observed / (T * v2));
  state_.passivity_damping = alpha;
  state_.passivity_force = -alpha * xdot;
  state_.energy_dissipated_pc += alpha * v2 * T;
  f += state_.passivity_force;
  state_.force = f;
  state_.stored_energy = u;
  last_x_ = x;
  last_force_ = f;
  last_u_ = u;
  return state_;
}

}  // namespace tp::haptic
