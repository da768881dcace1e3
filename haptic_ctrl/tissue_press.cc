#include "haptic_ctrl/tissue_press.h"

#include <algorithm>
#include <cmath>

namespace tp::haptic {

void RunTissuePress(TissueController* controller, HapticDevice* device, long ticks, double T,
                    std::vector<PressSample>* out) {
  out->clear();
  out->reserve(static_cast<std::size_t>(ticks));
  DeviceState s;
  for (long k = 0; k < ticks; ++k) {
    s.t = k * T;
    device->Read(&s.q, &s.qd);
    const TissueStepOutput& o = controller->Step(s);
    device->Write(o.tau);
    device->Advance(T);
    PressSample p;
    p.t = s.t;
    p.x_in_model = o.tissue.device;
    p.force_in_model = o.tissue.force;
    p.skin_depth = o.tissue.depth[0];
    p.bone_depth = controller->renderer().config().layers.size() > 1 ? o.tissue.depth[1] : 0.0;
    p.energy_in = o.tissue.energy_in;
    p.stored_energy = o.tissue.stored_energy;
    p.passivity_damping = o.tissue.passivity_damping;
    p.faults = o.faults;
    out->push_back(p);
  }
}

PressAssessment AssessPress(const std::vector<PressSample>& run, const Eigen::Vector3d& direction,
                            const PressCriterion& c) {
  PressAssessment a;
  if (run.size() < 2) return a;
  const Eigen::Vector3d d = direction.normalized();
  const double t_end = run.back().t;
  double lo = 1e300, hi = -1e300;
  for (std::size_t n = 0; n < run.size(); ++n) {
    const PressSample& p = run[n];
    a.faulted = a.faulted || p.faults != 0;
    a.max_energy_excess = std::max(a.max_energy_excess, p.stored_energy - p.energy_in);
    a.max_force = std::max(a.max_force, p.force_in_model.norm());
    if (p.t < t_end - c.window_s || n == 0) continue;
    const double s = d.dot(p.x_in_model);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
    const double v = d.dot(p.x_in_model - run[n - 1].x_in_model) / (p.t - run[n - 1].t);
    a.late_max_speed = std::max(a.late_max_speed, std::abs(v));
  }
  a.late_peak_to_peak = hi - lo;
  a.final_bone_depth = run.back().bone_depth;
  a.stable =
      !a.faulted && a.late_peak_to_peak <= c.max_peak_to_peak && a.late_max_speed <= c.max_speed;
  return a;
}

}  // namespace tp::haptic
