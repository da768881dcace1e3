// The residual free-space force: what the user feels when moving the haptic arm where there is
// nothing to touch, i.e. how well a Compensation hides the arm's own gravity, friction and ripple.
//
// MEASURE (MeasureFreeSpaceResidual). A HapticController with the given Compensation (contact
// rendering off, no collision model; the station pose refreshed every tick so the watchdog never
// trips) drives a SimulatedWamDevice built from `plant` (default sim::TrueArm(), the station's
// arm). A UserHand (impedance F = Kh (x_h - x) + Bh (xdot_h - xdot), sim/simulated_wam_device.h)
// starts at the docking start (sim::DockingStartInStation()), holds still for settle_s (not
// measured), then moves the arm along sim::FreeSpacePath (a 0.3 m loop, four 2 s smooth-step
// segments, peak speed ~0.15 m/s, peak acceleration ~0.31 m/s^2 at scale 1). Every tick after the
// settle the force the hand applies, |F_hand| (SimulatedWamDevice::sensor().force_in_robot, N), is
// one sample. The loop runs in simulated time (no clock, no sleeping), so the result is
// deterministic.
//
// REFERENCE (ideal_arm_force_N). Even a perfect compensation leaves the arm's inertia, and the hand
// is a spring-damper, not a rigid grip. The reference is the force the same hand would apply to an
// IDEAL arm: a point mass Lambda(q) = (Jv D^-1 Jv^T)^-1 (the arm's apparent mass at the tool, true
// model, the redundant 4th DOF free) with no gravity, friction, ripple or noise, following the same
// path: Lambda e'' + Bh e' + Kh e = Lambda a_hand(t), F_ideal = Kh e + Bh e' (e = x_hand - x, from
// rest; Lambda at the measured arm's pose each tick; semi-implicit Euler at 1/10 of the tick; the
// hand's max_force is not applied to it). With the firm grip, Lambda ~ 3-5 kg and Kh = 2000 N/m
// ring at ~3.5 Hz with damping ratio ~0.2 after each of the path's acceleration jumps, so F_ideal
// peaks above Lambda |a_hand|. With PerfectCompensation the residual is close to F_ideal
// (sim/free_space_residual_test.cc states how close); what a compensation leaves beyond it is
// gravity, friction or ripple left uncompensated.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "core/json.h"
#include "core/stats.h"
#include "haptic_ctrl/haptic_controller.h"
#include "sim/docking_scenario.h"
#include "sim/simulated_wam_device.h"

namespace tp::sim {

using haptic::HapticControllerConfig;

// The controller of the measure's default: the haptic controller's defaults with the station's
// null-space damping (local_station/station.cc: Bn = 0.3 N m s/rad, Kn = 0). The null-space term
// uses the kinematic projector (haptic_controller.h), which is not dynamically consistent: a stiff
// posture term (tp_eval_haptics' transparency runs use Kn = 20, Bn = 1) adds ~0.5 N at p95 to the
// perfectly compensated residual through the tool; Bn = 0.3 adds ~0.05 N.
HapticControllerConfig FreeSpaceControllerConfig();
// A firm grip that keeps the arm on the path: Kh = 2000 N/m, Bh = 40 N s/m, no force limit.
UserHandConfig FirmGrip();

struct FreeSpaceResidualOptions {
  SimulatedWamDeviceConfig plant = TrueArm();                       // the simulated arm
  HapticControllerConfig controller = FreeSpaceControllerConfig();  // `contact` is forced off
  UserHandConfig hand = FirmGrip();
  Eigen::Vector3d start_in_station = DockingStartInStation();  // m, station frame
  double path_scale = 1.0;                                     // FreeSpacePath's scale, in (0, 2]
  double settle_s = 1.0;  // s held still at the start before measuring, >= 0
  // Throws tp::InputError naming the field (plant, controller and hand checked too).
  void Check() const;
};

struct FreeSpaceResidual {
  Summary force_N;            // |F_hand| per tick after the settle: n, mean, min, p50, p95, max (N)
  double rms_N = 0.0;         // RMS of |F_hand|, N
  Summary ideal_arm_force_N;  // |F_ideal| at the same ticks (REFERENCE above), N
  double peak_hand_speed = 0.0, peak_hand_accel = 0.0;  // of the hand's path, m/s, m/s^2
  std::uint32_t faults = 0;                             // latched controller faults (haptic::Fault)
  long ticks = 0;                                       // measured ticks
};

// Runs the measure described above. Throws tp::InputError for bad options or a Compensation the
// controller rejects (HapticController's constructor).
FreeSpaceResidual MeasureFreeSpaceResidual(const WamModel& nominal, const Compensation& comp,
                                           const FreeSpaceResidualOptions& opt = {});

// The result as JSON: force_N {n, mean, min, p50, p95, max}, rms_N, ideal_arm_force_N {...},
// peak_hand_speed_m_s, peak_hand_accel_m_s2, faults (FaultNames: "none"), ticks.
Json ToJson(const FreeSpaceResidual& r);

}  // namespace tp::sim
