// Contact between two users' held objects across a network delay (issue 19 part 2): wave
// variables (Niemeyer & Slotine, "Stable adaptive teleoperation", IEEE J. Oceanic Eng. 16(1),
// 1991; "Telemanipulation with time delays", Int. J. Robotics Research 23(9), 2004; after
// Anderson & Spong, IEEE TAC 34(5), 1989).
//
// Why wave variables rather than a passivity observer + controller (Hannaford & Ryu, IEEE TRA
// 18(1), 2002): the wave channel is passive for ANY constant delay by construction, with no energy
// bookkeeping across the network and no damping switched in and out (which a user feels as
// chatter); what it costs is a softer feel and wave reflections, both set by one parameter, the
// wave impedance b. The two users' stations exchange one wave value each per tick.
//
// Geometry (1 DOF along the contact normal, world frame, m): A's held object's face at x_a, B's at
// x_b, A on the -x side; the objects touch when the penetration p = x_a - x_b > 0. The contact is a
// unilateral spring-damper at Table 2's gains: f = max(0, K p + B pdot) for p > 0, else 0; it
// pushes B along +x and A along -x. Station B hosts the contact; A's object enters it as a proxy
// driven by the waves from A.
//
// Wave transformation (b > 0, N s/m), at each port with velocity xdot and force f into the channel:
//   u = (b xdot + f) / sqrt(2b),  v = (b xdot - f) / sqrt(2b),  power in = f xdot = (u^2 - v^2)
//   / 2. Port A (velocity in): f_a = b xdot_a - sqrt(2b) v_a,  u_a = sqrt(2b) xdot_a - v_a;
//                         the force on device A is -f_a.
//   Channel: u_b(t) = u_a(t - T_ab), v_a(t) = v_b(t - T_ba) (the network; stores >= 0 energy).
//   Port B (force from the contact): the proxy's velocity xdot_p = (sqrt(2b) u_b - f) / b and
//                         v_b = u_b - sqrt(2/b) f, with f the contact force between the proxy
//                         (position x_p = integral of xdot_p) and B's object, solved with the
//                         damping term implicitly: f = (K p + B (sqrt(2b) u_b / b - xdot_b)) /
//                         (1 + B / b), p = x_p - x_b, clipped to 0 when p <= 0 or f < 0.
//   The force on device B is +f. In steady contact (all velocities 0) f_a = f: the users feel equal
//   and opposite forces; while things move, wave reflections make them differ transiently.
//   Wave filter: each port low-passes the wave it receives (first order, cutoff wave_filter_hz:
//   w += alpha (w_in - w), alpha = 1 - exp(-2 pi f_c T)). A filter of gain <= 1 at every frequency
//   passes at most the energy it gets, so the channel stays passive (Niemeyer & Slotine 2004,
//   Sec. 4); it damps the channel's lossless high-frequency reflections, which the sampled device
//   loop (velocity measured at the start of a tick, force held over it) would otherwise slowly
//   pump up: without it, an undamped impact at 1 ms delay diverges (delayed_coupling_test.cc).
//
// The naive peer (DirectCouplingEnd): each station evaluates the same spring-damper with its own
// object and the other's delayed position and velocity. Exact at T = 0; with delay it generates
// energy (active) and at 50 ms and Table 2's H gains it is unstable (delayed_coupling_test.cc).
//
// Real-time contract: Configure/constructors may allocate and throw (tp::InputError naming the
// field); every Step is noexcept, allocates nothing (delay lines are preallocated) and takes no
// locks.
#pragma once

#include <cstddef>
#include <vector>

namespace tp::haptic {

struct DelayedCouplingOptions {
  double stiffness = 2500.0;     // K, N/m (Table 2's H level, contact_config.h)
  double damping = 10.0;         // B, N s/m (Table 2's H level)
  double wave_impedance = 60.0;  // b, N s/m: ~sqrt(K m) for m ~ 1.5 kg
  double tick_s = 1e-3;          // control period, s
  double wave_filter_hz = 50.0;  // cutoff of the received-wave low-pass; 0 = no filter
  void Check() const;            // throws tp::InputError naming the field
};

// A fixed delay of whole ticks (ring buffer). Configure allocates; Step does not.
class DelayLine {
 public:
  DelayLine() = default;
  // Throws tp::InputError when delay_ticks < 0 or > kMaxTicks.
  void Configure(int delay_ticks, double initial = 0.0);
  // Takes the value sent this tick, returns the one sent delay_ticks ticks ago (the initial value
  // before that). With delay 0 it returns `sent`.
  double Step(double sent) noexcept;
  int delay_ticks() const { return static_cast<int>(buffer_.size()); }

  static constexpr int kMaxTicks = 100000;  // 100 s at 1 kHz

 private:
  std::vector<double> buffer_;
  std::size_t head_ = 0;
};

// Station A's end of the wave channel.
class WavePortA {
 public:
  explicit WavePortA(const DelayedCouplingOptions& options);
  // xdot_a: A's object velocity (m/s); v_in: the wave received from B this tick. Returns the
  // force on device A (N) and writes the wave to send to B.
  double Step(double xdot_a, double v_in, double* u_out) noexcept;

 private:
  double b_, sqrt_2b_, alpha_;
  double v_filtered_ = 0.0;
};

// Station B's end: the contact between A's proxy and B's object.
class WavePortB {
 public:
  // proxy_x0: where A's object face starts (the proxy starts there, at rest).
  WavePortB(const DelayedCouplingOptions& options, double proxy_x0);
  // u_in: the wave received from A this tick; x_b, xdot_b: B's object face. Returns the force on
  // device B (N, >= 0) and writes the wave to send to A.
  double Step(double u_in, double x_b, double xdot_b, double* v_out) noexcept;
  double proxy_position() const { return x_p_; }

 private:
  DelayedCouplingOptions o_;
  double sqrt_2b_, alpha_;
  double x_p_;
  double u_filtered_ = 0.0;
};

// The naive peer: one station's end of a direct (non-wave) coupling.
class DirectCouplingEnd {
 public:
  explicit DirectCouplingEnd(const DelayedCouplingOptions& options);
  // The contact force f >= 0 between A's face (x_a, xdot_a) and B's (x_b, xdot_b) as this station
  // sees them (one of the two is delayed); the force on A is -f, on B +f.
  double Step(double x_a, double xdot_a, double x_b, double xdot_b) const noexcept;

 private:
  DelayedCouplingOptions o_;
};

}  // namespace tp::haptic
