// Delayed coupling between two users' held objects (issue 19 part 2): two simulated 1-DOF devices
// with the WAM's apparent mass at the grip, coupled through Table 2's H spring-damper across
// one-way delays of 0, 10 and 50 ms, with wave variables and with the naive direct coupling.
//
// Passivity is measured as the work the coupling does on the two devices, W(t) = sum over ticks
// of F_c * (x(k+1) - x(k)) for both (the zero-order-hold force times the displacement it acted
// over: the energy the coupling hands to the devices). A passive coupling starting empty never
// hands out more than it took: max_t W(t) <= kEnergyTolJ.
//
// This binary counts heap allocations (core/malloc_counter.h), so it is its own test executable.
#include "haptic_ctrl/delayed_coupling.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/test_support.h"
#include "haptic_ctrl/wam_model.h"
// Last: it interposes malloc and must follow Eigen's declarations of the allocation functions.
#include "core/malloc_counter.h"

namespace tp::haptic {
namespace {

constexpr double kTick = 1e-3;  // 1 kHz, the haptic loop's rate
// The coupling may hand out at most this much more energy than it took (J). The ideal
// continuous-time wave channel is exactly lossless; the sampled contact spring at B adds at most
// ~K T / 2 of negative damping per contact, which B (10 N s/m > K T / 2 = 1.25 N s/m) covers;
// 1 mJ is 0.4% of the 0.03 J kinetic energy of the impact scenario below.
constexpr double kEnergyTolJ = 1e-3;
// In steady contact (the last 0.5 s of pressing) the two users' forces are equal and opposite to
// within this (N): 1% of the ~6 N press.
constexpr double kForceMatchTolN = 0.06;
constexpr double kPositionBoundM = 0.2;  // "bounded": neither device leaves +-20 cm

// The WAM's apparent mass at the grip along robot x at the identification home pose, from the
// nominal model: 1 / (e_x^T Jv D^-1 Jv^T e_x) (the mass a user pushing along x feels).
double WamApparentMassX() {
  const WamModel wam = WamModel::FromYaml(std::string(TP_HAPTIC_CONFIG_DIR) + "/wam4.yaml");
  const WamVector q(0.0, 0.3, 0.0, 1.5);
  const WamMatrix D = wam.MassMatrix(q);
  const Eigen::Matrix<double, 3, kWamDof> Jv = wam.Jacobian(q).topRows<3>();
  const Eigen::Matrix3d inv_lambda = Jv * D.inverse() * Jv.transpose();
  return 1.0 / inv_lambda(0, 0);
}

enum class Method { kWave, kDirect };

struct Scenario {
  double x_a0 = -0.03, x_b0 = 0.03;  // object faces (m); A is on the -x side
  double v_a0 = 0.0, v_b0 = 0.0;
  double hand_k = 300.0, hand_b = 8.0;       // each user's hand: spring to a target, damper
  double target_a = 0.02, target_b = -0.02;  // pressing into each other
  double seconds = 4.0;
};

struct SimResult {
  bool finite = true;
  double max_abs_x = 0;
  double max_work_out_j = -1e300;  // max over t of the coupling's work on the devices
  double final_work_out_j = 0;
  double mean_force_a = 0, mean_force_b = 0;  // over the last 0.5 s (N): on A (<= 0), on B (>= 0)
  double kinetic_end_j = 0;
  double max_penetration_m = 0;
};

SimResult Simulate(Method method, double delay_s, const Scenario& sc, double mass) {
  DelayedCouplingOptions opt;
  opt.tick_s = kTick;
  // Wave: a sampled exchange needs at least one tick each way ("0 ms" = 1 ms); direct at 0 is
  // the ideal coupling (both positions current).
  const int n = static_cast<int>(std::lround(delay_s / kTick));
  const int n_wave = std::max(1, n);
  DelayLine u_line, v_line, xa_line, va_line, xb_line, vb_line;
  u_line.Configure(n_wave - 1);
  v_line.Configure(n_wave - 1);
  xa_line.Configure(n, sc.x_a0);
  va_line.Configure(n, sc.v_a0);
  xb_line.Configure(n, sc.x_b0);
  vb_line.Configure(n, sc.v_b0);
  WavePortA port_a(opt);
  WavePortB port_b(opt, sc.x_a0);
  DirectCouplingEnd direct(opt);

  double xa = sc.x_a0, va = sc.v_a0, xb = sc.x_b0, vb = sc.v_b0;
  double u_prev = 0, v_prev = 0, work = 0;
  SimResult r;
  const int ticks = static_cast<int>(std::lround(sc.seconds / kTick));
  const int tail = static_cast<int>(std::lround(0.5 / kTick));
  for (int k = 0; k < ticks; ++k) {
    double fa = 0, fb = 0;  // coupling force on A, on B
    if (method == Method::kWave) {
      const double u_in = u_line.Step(u_prev);  // u_a from n ticks ago
      const double v_in = v_line.Step(v_prev);
      fa = port_a.Step(va, v_in, &u_prev);
      fb = port_b.Step(u_in, xb, vb, &v_prev);
    } else {
      const double xb_seen = xb_line.Step(xb), vb_seen = vb_line.Step(vb);  // at A
      const double xa_seen = xa_line.Step(xa), va_seen = va_line.Step(va);  // at B
      fa = -direct.Step(xa, va, xb_seen, vb_seen);
      fb = direct.Step(xa_seen, va_seen, xb, vb);
    }
    const double ua = sc.hand_k * (sc.target_a - xa) - sc.hand_b * va;
    const double ub = sc.hand_k * (sc.target_b - xb) - sc.hand_b * vb;
    // Semi-implicit Euler; no physical damping at the grip (the worst case for stability).
    va += (ua + fa) / mass * kTick;
    vb += (ub + fb) / mass * kTick;
    const double xa1 = xa + va * kTick, xb1 = xb + vb * kTick;
    work += fa * (xa1 - xa) + fb * (xb1 - xb);
    xa = xa1;
    xb = xb1;
    r.max_work_out_j = std::max(r.max_work_out_j, work);
    r.max_abs_x = std::max({r.max_abs_x, std::abs(xa), std::abs(xb)});
    r.max_penetration_m = std::max(r.max_penetration_m, xa - xb);
    if (k >= ticks - tail) {
      r.mean_force_a += fa / tail;
      r.mean_force_b += fb / tail;
    }
    if (!std::isfinite(xa) || !std::isfinite(xb) || r.max_abs_x > 100.0) {
      r.finite = false;
      break;
    }
  }
  r.final_work_out_j = work;
  r.kinetic_end_j = 0.5 * mass * (va * va + vb * vb);
  return r;
}

// An impact: A moves into B at 0.2 m/s, nobody holds either device (the users let go): all the
// energy there is is A's kinetic energy; a passive coupling can only keep or lose it.
Scenario Impact() {
  Scenario s;
  s.x_a0 = -0.01;
  s.x_b0 = 0.0;
  s.v_a0 = 0.2;
  s.hand_k = 0;
  s.hand_b = 0;
  s.seconds = 2.0;
  return s;
}

void Print(const char* what, double delay_s, const SimResult& r) {
  std::printf(
      "%-7s %3.0f ms: finite %d max|x| %.4f m max work out %+.5f J final %+.5f J end KE %.5f J "
      "forces A %+.4f B %+.4f N max pen %.2f mm\n",
      what, delay_s * 1e3, r.finite, r.max_abs_x, r.max_work_out_j, r.final_work_out_j,
      r.kinetic_end_j, r.mean_force_a, r.mean_force_b, r.max_penetration_m * 1e3);
}

TEST(DelayedCoupling, WamApparentMassIsPlausible) {
  const double m = WamApparentMassX();
  std::printf("WAM apparent mass at the grip along x (home pose): %.3f kg\n", m);
  EXPECT_GT(m, 0.3);  // a 4-DOF WAM's endpoint mass: order 1 kg, not grams or tens of kg
  EXPECT_LT(m, 10.0);
}

TEST(DelayedCoupling, WaveVariablesAreStableAndPassiveAtTable2Gains) {
  const double mass = WamApparentMassX();
  for (double delay : {0.0, 0.010, 0.050}) {
    const SimResult press = Simulate(Method::kWave, delay, Scenario(), mass);
    Print("wave", delay, press);
    ASSERT_TRUE(press.finite) << delay;
    EXPECT_LT(press.max_abs_x, kPositionBoundM) << delay;
    EXPECT_LE(press.max_work_out_j, kEnergyTolJ) << delay;
    // Steady contact: equal and opposite, and really pressing.
    EXPECT_GT(press.mean_force_b, 3.0) << delay;
    EXPECT_NEAR(press.mean_force_a + press.mean_force_b, 0.0, kForceMatchTolN) << delay;

    const Scenario impact = Impact();
    const SimResult hit = Simulate(Method::kWave, delay, impact, mass);
    Print("wave", delay, hit);
    const double ke0 = 0.5 * mass * impact.v_a0 * impact.v_a0;
    ASSERT_TRUE(hit.finite) << delay;
    EXPECT_LE(hit.max_work_out_j, kEnergyTolJ) << delay;
    EXPECT_LE(hit.kinetic_end_j, ke0 + kEnergyTolJ) << delay;
  }
}

// The check above can fail: the direct coupling with the other's delayed state hands out energy.
// At 0 ms it is the ideal spring-damper and passes the same check.
TEST(DelayedCoupling, DirectCouplingIsPassiveWithoutDelayButNotAt50ms) {
  const double mass = WamApparentMassX();
  const Scenario impact = Impact();
  const double ke0 = 0.5 * mass * impact.v_a0 * impact.v_a0;
  const SimResult ideal = Simulate(Method::kDirect, 0.0, impact, mass);
  Print("direct", 0.0, ideal);
  EXPECT_TRUE(ideal.finite);
  EXPECT_LE(ideal.max_work_out_j, kEnergyTolJ);
  EXPECT_LE(ideal.kinetic_end_j, ke0 + kEnergyTolJ);
  const SimResult press0 = Simulate(Method::kDirect, 0.0, Scenario(), mass);
  Print("direct", 0.0, press0);
  EXPECT_LE(press0.max_work_out_j, kEnergyTolJ);

  const SimResult late = Simulate(Method::kDirect, 0.050, impact, mass);
  Print("direct", 0.050, late);
  EXPECT_GT(late.max_work_out_j, kEnergyTolJ);       // active: the passivity check fails
  EXPECT_GT(late.kinetic_end_j, ke0 + kEnergyTolJ);  // the users end with more than they put in
  const SimResult press50 = Simulate(Method::kDirect, 0.050, Scenario(), mass);
  Print("direct", 0.050, press50);
  EXPECT_GT(press50.max_work_out_j, kEnergyTolJ);
  EXPECT_GT(press50.max_abs_x, kPositionBoundM);  // and it does not stay bounded: unstable
}

TEST(DelayedCoupling, SteadyStateForcesAreEqualAndOppositeByConstruction) {
  // Constant waves through the channel: with all velocities 0 and a proxy penetration p, port B
  // gives f = K p and sends v = u - sqrt(2/b) f; port A, receiving that v with xdot = 0, returns
  // -f_a = sqrt(2b) v; the channel's steady state u = -v then gives f_a = f (hand derivation).
  // The wave filter has unit gain at DC, so it leaves this fixed point as it is; off here so that
  // one step shows it.
  DelayedCouplingOptions o;
  o.wave_filter_hz = 0;
  WavePortA a(o);
  const double p = 0.002, f = o.stiffness * p;
  WavePortB b(o, p);  // proxy 2 mm into B's object at x_b = 0
  const double sqrt_2b = std::sqrt(2 * o.wave_impedance);
  const double u = f / sqrt_2b;  // the steady wave that holds the proxy still: xdot_p = 0
  double v = 0, u_back = 0;
  const double fb = b.Step(u, 0.0, 0.0, &v);
  EXPECT_NEAR(fb, f, 1e-12);
  EXPECT_NEAR(b.proxy_position(), p, 1e-15);  // did not move
  const double fa = a.Step(0.0, v, &u_back);
  EXPECT_NEAR(fa, -f, 1e-12);
  EXPECT_NEAR(u_back, u, 1e-12);  // and A sends back the same wave: a fixed point
}

TEST(DelayedCoupling, DelayLineDelaysByWholeTicks) {
  DelayLine d;
  d.Configure(3, -1.0);
  std::vector<double> out;
  for (int i = 1; i <= 6; ++i) out.push_back(d.Step(i));
  EXPECT_EQ(out, (std::vector<double>{-1, -1, -1, 1, 2, 3}));
  DelayLine zero;
  zero.Configure(0);
  EXPECT_EQ(zero.Step(7.5), 7.5);
}

TEST(DelayedCoupling, StepsNeverAllocate) {
  DelayedCouplingOptions o;
  WavePortA a(o);
  WavePortB b(o, 0.0);
  DirectCouplingEnd direct(o);
  DelayLine line;
  line.Configure(50);
  double u = 0, v = 0, sum = 0;
  testing::MallocCounter counter;
  for (int k = 0; k < 10000; ++k) {
    const double x = 0.001 * std::sin(0.01 * k);
    sum += a.Step(0.01, line.Step(v), &u);
    sum += b.Step(u, x, 0.0, &v);
    sum += direct.Step(x, 0.0, 0.0, 0.0);
  }
  EXPECT_EQ(counter.count(), 0);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(DelayedCoupling, BadOptionsNameTheField) {
  DelayedCouplingOptions o;
  o.wave_impedance = 0;
  EXPECT_NE(InputErrorMessage([&] { WavePortA a(o); }).find("'wave_impedance'"), std::string::npos);
  o = {};
  o.stiffness = -1;
  EXPECT_NE(InputErrorMessage([&] { WavePortB b(o, 0.0); }).find("'stiffness'"), std::string::npos);
  o = {};
  o.tick_s = std::nan("");
  EXPECT_NE(InputErrorMessage([&] { DirectCouplingEnd d(o); }).find("'tick_s'"), std::string::npos);
  DelayLine d;
  EXPECT_NE(InputErrorMessage([&] { d.Configure(-1); }).find("-1 ticks"), std::string::npos);
  o = {};
  EXPECT_NE(InputErrorMessage([&] { WavePortB b(o, INFINITY); }).find("proxy start"),
            std::string::npos);
}

}  // namespace
}  // namespace tp::haptic
