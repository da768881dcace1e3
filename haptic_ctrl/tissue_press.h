// A press of the probe on the tissue in closed loop (issue 16 part 4's stability measure): the
// TissueController drives a HapticDevice (the simulated WAM in tests and the evaluation tool, with
// the simulated hand attached to it by the caller) at the controller's rate, and the run is judged
// by a stated criterion.
//
// STABLE (AssessPress): no fault latched during the run, and over the last `window_s` of it the
// probe's position along the press direction stays within `max_peak_to_peak` (default 0.05 mm:
// far below what a hand can feel, and comparable to the bone's own compression under the press,
// 0.05 mm at 40 000 N/m with 2 N on the bone) and its speed below `max_speed` (1 mm/s), i.e. the
// press has settled with no sustained oscillation. The energy check is separate: the largest excess
// of the energy the tissue gave out over the energy it received, max_n (U(x_n) - E_in(n)) (0 or
// less for a passive tissue).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "haptic_ctrl/haptic_device.h"
#include "haptic_ctrl/tissue_controller.h"

namespace tp::haptic {

struct PressSample {
  double t = 0;                                          // s
  Eigen::Vector3d x_in_model = Eigen::Vector3d::Zero();  // probe centre
  Eigen::Vector3d force_in_model = Eigen::Vector3d::Zero();
  double bone_depth = 0, skin_depth = 0;  // layer 1 (if any) and layer 0 depths, m
  double energy_in = 0, stored_energy = 0, passivity_damping = 0;
  std::uint32_t faults = 0;
};

// Runs `ticks` ticks of period T: read, Step, write, Advance(T). Samples go to *out (reserved
// before the loop; the loop itself does not allocate).
void RunTissuePress(TissueController* controller, HapticDevice* device, long ticks, double T,
                    std::vector<PressSample>* out);

struct PressCriterion {
  double window_s = 0.5;           // s, the end of the run that must be still
  double max_peak_to_peak = 5e-5;  // m, along the press direction
  double max_speed = 1e-3;         // m/s, along the press direction (finite differences)
};

struct PressAssessment {
  bool stable = false;
  bool faulted = false;
  double late_peak_to_peak = 0;  // m, along the direction, last window
  double late_max_speed = 0;     // m/s
  double final_bone_depth = 0;   // m
  double max_energy_excess = 0;  // J, max_n (U(x_n) - E_in(n))
  double max_force = 0;          // N
};

// `direction`: the press direction, model frame (normalised here).
PressAssessment AssessPress(const std::vector<PressSample>& run, const Eigen::Vector3d& direction,
                            const PressCriterion& criterion = PressCriterion());

}  // namespace tp::haptic
