// The device the haptic loop talks to: read q, qd; write tau.
//
// HapticDevice: Read and Write are noexcept and must not allocate (the 1 kHz loop calls them). A
// real driver (libbarrett's CAN bus at 500 Hz) implements the same two calls; `Advance` is the
// simulator's hook to let simulated time pass, a no-op on hardware. The simulated WAM, the
// simulated user's hand and force sensor implement or drive it from the sim layer
// (sim/simulated_wam_device.h).
#pragma once

#include <Eigen/Core>

#include "haptic_ctrl/wam_model.h"

namespace tp::haptic {

class HapticDevice {
 public:
  virtual ~HapticDevice() = default;
  // Latest joint positions (rad) and velocities (rad/s); false when the device has no valid
  // reading.
  virtual bool Read(WamVector* q, WamVector* qd) noexcept = 0;
  // Joint torque command (N m), held until the next Write. False when not accepted.
  virtual bool Write(const WamVector& tau) noexcept = 0;
  // Simulation only: let `dt` seconds pass (hardware: no-op).
  virtual void Advance(double /*dt*/) noexcept {}
};

// Joint angles putting the tool point at `target` (robot frame), by damped least squares from
// `seed` within the joint limits. Throws tp::InputError when the residual stays above 1e-6 m.
WamVector SolveToolPosition(const WamModel& model, const Eigen::Vector3d& target,
                            const WamVector& seed);

}  // namespace tp::haptic
