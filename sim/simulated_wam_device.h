// The simulated WAM behind the HapticDevice interface (haptic_ctrl/haptic_device.h), the simulated
// user's hand and a simulated six-axis force sensor at the end effector.
//
// SimulatedWamDevice: SimWam (sim_wam.h: perturbed true parameters, friction, torque noise, RK4)
// with the motor ripple (ripple.h) and the user's hand added as external joint torques. Advance(dt)
// holds the last written torque (zero-order hold, as a motor amplifier does) and integrates in
// sub-steps of sim_dt (default 0.2 ms = 5 kHz).
//
// UserHand: an impedance F_hand = Kh (x_h(t) - x) + Bh (xdot_h(t) - xdot) between a hand target
// moving along a path (piecewise smooth-step segments between waypoints, each labelled with a
// phase) and the tool point x (robot frame), applied to the arm as tau = Jv^T F_hand (true
// kinematics). A constant extra force can be added (push) and the hand can let go (enabled =
// false).
//
// ForceSensor: six-axis, mounted at the tool frame between arm and handle; reads the wrench the
// hand applies, expressed in the tool frame: f = R_tool^T F_hand, torque = r_handle x f (the
// handle's grip point r_handle in the tool frame), plus Gaussian noise (seeded). `force_in_robot`
// is the same force in the robot frame (what Fig 9 plots).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "haptic_ctrl/haptic_device.h"
#include "haptic_ctrl/ripple.h"
#include "haptic_ctrl/sim_wam.h"
#include "haptic_ctrl/wam_model.h"

namespace tp::sim {

using haptic::HapticDevice;
using haptic::kWamDof;
using haptic::MotorRipple;
using haptic::MotorRippleConfig;
using haptic::SimWam;
using haptic::SimWamConfig;
using haptic::WamModel;
using haptic::WamVector;

struct HandWaypoint {
  Eigen::Vector3d target_in_robot = Eigen::Vector3d::Zero();  // where the hand goes, m
  double duration = 1.0;  // s to get there from the previous one
  std::string phase;      // label of the segment ending here
};

struct UserHandConfig {
  double stiffness = 400.0;  // Kh, N/m, >= 0
  double damping = 20.0;     // Bh, N s/m, >= 0
  // The most the user pushes with: |F_hand| (impedance + push) is saturated at max_force, > 0. A
  // person pushing a laptop into a dock who meets a hard stop does not press on with 50-90 N;
  // infinity (default) keeps the pure impedance (transparency measurements, worst-case tests).
  double max_force = std::numeric_limits<double>::infinity();  // N
  Eigen::Vector3d handle_in_tool{0.0, 0.0, 0.05};              // grip point r_handle, m
  double sensor_noise_force = 0.0;                             // N, std
  double sensor_noise_torque = 0.0;                            // N m, std
  std::uint32_t seed = 5;
  // THE USER WAITS FOR THE TOOL. A person whose laptop catches on something does not walk on with
  // the hand until the arm breaks free and flies after it: the hand's path has its own clock,
  // which runs at the session's rate while the tool point lags the hand's target by at most
  // lead_slow, slows linearly beyond, and stops at lead_stop (m). Both infinite (default): the path
  // runs on the session's clock (a pure time-driven impedance; transparency measurements,
  // worst-case tests). Stopped for give_up_after s without interruption, the user gives up: the
  // hand's target moves, over release_s (smooth step), from the path to where the tool was then,
  // and stays: the user stops pulling and holds the laptop still (letting go of a handle pressed
  // into a wall would let the contact's spring throw the arm), and the path ends there.
  double lead_slow = std::numeric_limits<double>::infinity();      // m, > 0
  double lead_stop = std::numeric_limits<double>::infinity();      // m, > lead_slow
  double give_up_after = std::numeric_limits<double>::infinity();  // s, > 0
  double release_s = 0.5;                                          // s, > 0
  // While stopped, the user jiggles the laptop up and down (robot z) to free it from a catch (a
  // lip a millimetre high on the received surface): a sine of amplitude wiggle_m (m, >= 0; 0 = no
  // jiggle) at wiggle_hz, faded in over the stall's first second and out (0.3 s time constant)
  // once the laptop follows again.
  double wiggle_m = 0.0;
  double wiggle_hz = 1.0;  // > 0
  void Check() const;      // throws tp::InputError naming the field
};

// What the user's path clock did (UserHand::Tick): how often and how long it stood still, and
// whether the user gave up. Fixed size: the hand runs inside the real-time loop's device step.
struct UserPathStats {
  int stalls = 0;                  // times the clock stopped (lag >= lead_stop)
  double stalled_s = 0;            // session time spent stopped, all stalls
  double longest_stall_s = 0;      // s
  double first_stall_path_t = -1;  // path time of the first stall (-1: none)
  bool gave_up = false;
  double gave_up_t = -1, gave_up_path_t = -1;  // session and path time of the give-up
};

class UserHand {
 public:
  // Throws tp::InputError for a bad config (UserHandConfig::Check), an empty path, a non-positive
  // duration or a non-finite target.
  UserHand(const UserHandConfig& config, const Eigen::Vector3d& start,
           std::vector<HandWaypoint> path);
  // Hand target and its velocity at time t (holds the last waypoint after the end).
  void Target(double t, Eigen::Vector3d* x, Eigen::Vector3d* xd) const noexcept;
  // Phase label at time t, and the times at which the segments end.
  const std::string& Phase(double t) const noexcept;
  std::vector<double> SegmentEnds() const;
  double duration() const;
  // Force on the tool (robot frame) for tool point x, velocity xd, at session time t (within the
  // tick begun by the last Tick, or any t when the path runs on the session clock).
  Eigen::Vector3d Force(double t, const Eigen::Vector3d& x,
                        const Eigen::Vector3d& xd) const noexcept;
  // Advances the path clock over the tick [t, t + dt) from the tool point x at t (the device calls
  // it once per control period, before integrating). noexcept, no allocation.
  void Tick(double t, double dt, const Eigen::Vector3d& x) noexcept;
  // The path's time at session time t (= t when the path runs on the session clock).
  double PathTime(double t) const noexcept;
  // Path time at the start of the current tick, and the clock's rate in it (0..1).
  double path_time() const noexcept { return tau_; }
  double path_rate() const noexcept { return rate_; }
  bool waits_for_tool() const noexcept { return std::isfinite(config_.lead_stop); }
  const UserPathStats& path_stats() const noexcept { return stats_; }
  double wiggle_z() const noexcept { return wiggle_z_; }  // the jiggle's offset now (m, robot z)

  bool enabled = true;
  Eigen::Vector3d push = Eigen::Vector3d::Zero();  // constant extra force, robot frame, N
  const UserHandConfig& config() const { return config_; }

 private:
  UserHandConfig config_;
  Eigen::Vector3d start_;
  std::vector<HandWaypoint> path_;
  std::vector<double> t_end_;
  // The path clock (Tick): path time tau_ at session time t_tick_, rate_ over the tick.
  double t_tick_ = 0, tau_ = 0, rate_ = 1, stall_run_s_ = 0, wiggle_z_ = 0;
  Eigen::Vector3d hold_ = Eigen::Vector3d::Zero();  // the tool point at the give-up
  bool stalled_ = false;
  UserPathStats stats_;
};

struct ForceReading {
  double t = 0.0;
  Eigen::Vector3d force_in_sensor = Eigen::Vector3d::Zero();   // N, tool frame
  Eigen::Vector3d torque_in_sensor = Eigen::Vector3d::Zero();  // N m, tool frame
  Eigen::Vector3d force_in_robot = Eigen::Vector3d::Zero();    // N, robot frame
};

struct SimulatedWamDeviceConfig {
  SimWamConfig wam;
  bool ripple = true;  // add MotorRipple to the true arm
  MotorRippleConfig ripple_config;
  double sim_dt = 2e-4;  // s, integration sub-step (5 kHz), > 0
  void Check() const;    // throws tp::InputError naming the field (wam, ripple_config included)
};

class SimulatedWamDevice : public HapticDevice {
 public:
  SimulatedWamDevice(const WamModel& nominal, const SimulatedWamDeviceConfig& config);

  bool Read(WamVector* q, WamVector* qd) noexcept override;
  bool Write(const WamVector& tau) noexcept override;
  void Advance(double dt) noexcept override;

  void Reset(const WamVector& q, const WamVector& qd = WamVector::Zero());
  // The hand (not owned; nullptr = no user). Its force is recomputed at every sub-step.
  void SetHand(UserHand* hand) { hand_ = hand; }
  const ForceReading& sensor() const { return sensor_; }
  SimWam& sim() { return sim_; }
  const SimWam& sim() const { return sim_; }
  const MotorRipple& ripple() const { return ripple_; }
  const WamVector& command() const { return tau_; }
  // Inject a bad reading (tests): the next Read returns these values.
  void InjectReading(const WamVector& q, const WamVector& qd) {
    inject_ = true;
    inj_q_ = q;
    inj_qd_ = qd;
  }

 private:
  WamVector External(double t, const WamVector& q, const WamVector& qd);

  SimulatedWamDeviceConfig config_;
  SimWam sim_;
  MotorRipple ripple_;
  UserHand* hand_ = nullptr;
  WamVector tau_ = WamVector::Zero();
  ForceReading sensor_;
  std::mt19937 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  bool inject_ = false;
  WamVector inj_q_, inj_qd_;
};

}  // namespace tp::sim
