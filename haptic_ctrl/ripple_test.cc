#include "haptic_ctrl/ripple.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "core/check.h"
#include "core/test_support.h"

namespace tp::haptic {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

const WamModel& Nominal() {
  static const WamModel m =
      WamModel::FromYaml(std::string(TP_SOURCE_DIR) + "/haptic_ctrl/config/wam4.yaml");
  return m;
}

TEST(RippleTableTest, InterpolationKnownAnswers) {
  std::vector<double> s(16);
  for (int i = 0; i < 16; ++i) s[i] = i;  // ramp 0..15, wraps 15 -> 0
  const RippleTable t(s);
  const double d = kTwoPi / 16;
  EXPECT_DOUBLE_EQ(t.spacing(), d);
  EXPECT_NEAR(t(0.0), 0.0, 1e-12);
  EXPECT_NEAR(t(3 * d), 3.0, 1e-12);
  EXPECT_NEAR(t(3.25 * d), 3.25, 1e-12);
  EXPECT_NEAR(t(15.5 * d), 7.5, 1e-12);  // halfway between 15 and entry 0
  EXPECT_NEAR(t(-0.5 * d), 7.5, 1e-12);  // negative angle wraps
  EXPECT_NEAR(t(2 * kTwoPi + 4.5 * d), 4.5, 1e-9);
  EXPECT_NEAR(t(-3 * kTwoPi + 4.5 * d), 4.5, 1e-9);
  EXPECT_EQ(t(std::numeric_limits<double>::quiet_NaN()), 0.0);
  EXPECT_EQ(RippleTable()(1.0), 0.0);
  static_assert(noexcept(t(1.0)));
}

TEST(RippleTableTest, BadInput) {
  EXPECT_THROW(RippleTable(std::vector<double>(8, 0.0)), InputError);
  EXPECT_THROW(RippleTable(std::vector<double>(100, 0.0)), InputError);
  EXPECT_THROW(RippleTable(std::vector<double>{}), InputError);
  std::vector<double> nan(16, 0.0);
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RippleTable{nan}, InputError);
  std::vector<double> th(64), tq(64, 1.0);
  for (int i = 0; i < 64; ++i) th[i] = kTwoPi * i / 64;
  EXPECT_NO_THROW(BuildRippleTable(th, tq, 64));
  EXPECT_THROW(BuildRippleTable(th, tq, 48), InputError);
  EXPECT_THROW(BuildRippleTable(th, tq, 8), InputError);
  EXPECT_THROW(BuildRippleTable(th, tq, 128), InputError);  // empty bins
  EXPECT_THROW(BuildRippleTable(th, std::vector<double>(63, 1.0), 64), InputError);
  tq[5] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(BuildRippleTable(th, tq, 64), InputError);
  MotorRippleConfig c;
  c.amplitude_rel.pop_back();
  EXPECT_THROW(MotorRipple(Nominal().params().j2mp, c), InputError);
  EXPECT_THROW(MotorRipple(Eigen::Matrix4d::Zero(), MotorRippleConfig{}), InputError);
}

TEST(RippleTableTest, BuildSubtractsMeanAndAverages) {
  std::vector<double> th, tq;
  for (int rev = 0; rev < 3; ++rev)
    for (int i = 0; i < 1024; ++i) {
      const double a = kTwoPi * (rev + (i + 0.5) / 1024.0);  // symmetric in each 4-sample bin
      th.push_back(a);
      tq.push_back(2.0 + std::sin(3 * a));
    }
  double mean = 0;
  const RippleTable t = BuildRippleTable(th, tq, 256, &mean);
  EXPECT_NEAR(mean, 2.0, 1e-3);
  for (int i = 0; i < 256; ++i) EXPECT_NEAR(t.samples()[i], std::sin(3 * kTwoPi * i / 256), 1e-3);
}

TEST(MotorRippleTest, TransmissionIsVirtualWork) {
  const MotorRipple r(Nominal().params().j2mp, MotorRippleConfig{});
  const WamVector q(0.1, 0.4, -0.2, 1.0), dq(1e-7, -2e-7, 3e-7, 1e-7);
  const Eigen::Matrix4d& j2mp = Nominal().params().j2mp;
  // Motor power equals joint power.
  const WamVector tm = r.MotorTorques(j2mp * q);
  EXPECT_NEAR(tm.dot(j2mp * dq), r.JointTorques(q).dot(dq), 1e-15);
  // Amplitudes as configured (3 % of 0.35 N m at 8 cycles/rev).
  EXPECT_NEAR(r.terms(0)[0].amplitude, 0.0105, 1e-12);
  EXPECT_DOUBLE_EQ(r.terms(0)[2].cycles, 48.0);
}

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}

TEST(RippleIdentificationTest, RecoversTableAndReducesRipple) {
  const auto t0 = std::chrono::steady_clock::now();
  SimWamConfig sc;
  sc.mass_rel = 0.1;
  sc.com_rel = 0.2;
  sc.seed = 3;
  sc.torque_noise_std = 0.005;  // N m per joint, as identification_test.cc
  sc.friction = {FrictionParams{0.20, 0.50, 0.05}, FrictionParams{0.15, 0.40, 0.05},
                 FrictionParams{0.08, 0.20, 0.05}, FrictionParams{0.03, 0.08, 0.05}};
  SimWam sim(Nominal(), sc);
  const MotorRipple truth(Nominal().params().j2mp, MotorRippleConfig{});
  sim.SetExternalTorque(truth.ExternalTorque());
  // Gravity feed-forward: the true arm's gravity (i.e. after an accurate Sec. 2.3 identification).
  const GravityFunction g_ff = [&sim](const WamVector& q) { return sim.TrueGravity(q); };

  RippleFeedForward ff;
  ff.j2mp = Nominal().params().j2mp;
  for (int m = 0; m < kWamDof; ++m) {
    const MotorRippleId id = IdentifyMotorRipple(&sim, Nominal(), g_ff, m);
    ff.tables[m] = id.table;
    // Table vs the true compensation -r_m at the table's own positions.
    std::vector<double> err, ref;
    for (int i = 0; i < id.table.size(); ++i) {
      const double th = i * id.table.spacing();
      err.push_back(id.table.samples()[i] + truth.MotorTorque(m, th));
      ref.push_back(truth.MotorTorque(m, th));
    }
    double emax = 0;
    for (double e : err) emax = std::max(emax, std::abs(e));
    std::printf(
        "motor %d: %d samples, mean (friction) %.4g N m, ripple rms %.4g N m, table error rms %.3g "
        "N m (%.2f %%), max %.3g N m\n",
        m, id.samples, id.mean_torque, Rms(ref), Rms(err), 100 * Rms(err) / Rms(ref), emax);
    // Bound: measured 0.25-0.52 % of the ripple rms with 5 mN m joint torque noise (0.11-0.13 %
    // without; the remainder is noise averaged over ~29 samples per bin). 2 % is ~4x the worst
    // measured value, margin for other noise seeds; a wrong sign, phase or transmission mapping
    // gives ~100-200 %.
    EXPECT_LT(Rms(err), 0.02 * Rms(ref)) << "motor " << m;
  }

  // Ripple felt at the joints over positions not used in identification (random, off the grid).
  std::vector<double> without, with;
  std::array<std::vector<double>, kWamDof> wo_j, w_j;
  for (const WamVector& q : RandomPoses(Nominal(), 20000, 5)) {
    const WamVector r = truth.JointTorques(q);
    const WamVector res = r + ff.JointTorques(q);
    for (int j = 0; j < kWamDof; ++j) {
      without.push_back(r[j]);
      with.push_back(res[j]);
      wo_j[j].push_back(r[j]);
      w_j[j].push_back(res[j]);
    }
  }
  const double reduction = 100.0 * (1.0 - Rms(with) / Rms(without));
  for (int j = 0; j < kWamDof; ++j)
    std::printf(
        "joint %d: ripple rms %.4g N m without, %.4g N m with feed-forward (%.1f %% reduction)\n",
        j, Rms(wo_j[j]), Rms(w_j[j]), 100.0 * (1.0 - Rms(w_j[j]) / Rms(wo_j[j])));
  std::printf("joint ripple rms reduction: %.2f %%\n", reduction);
  EXPECT_GE(reduction, 70.0);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("identification + evaluation: %.2f s\n", secs);
}

TEST(OptionsCheckTest, RippleOptionsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(MotorRippleConfig().Check());
  EXPECT_NO_THROW(RippleIdOptions().Check());

  MotorRippleConfig c;
  c.continuous_torque[2] = 0;
  EXPECT_THAT(InputErrorMessage([&] { c.Check(); }),
              HasSubstr("MotorRippleConfig.continuous_torque[2] = 0"));
  c = {};
  c.harmonics = {1, 0, 6};
  EXPECT_THAT(InputErrorMessage([&] { c.Check(); }),
              HasSubstr("MotorRippleConfig.harmonics[1] = 0"));
  c = {};
  c.amplitude_rel = {0.03, NAN, 0.01};
  EXPECT_THAT(InputErrorMessage([&] { c.Check(); }),
              HasSubstr("MotorRippleConfig.amplitude_rel[1]"));
  c = {};
  c.amplitude_rel.pop_back();
  EXPECT_THAT(InputErrorMessage([&] { MotorRipple(Nominal().params().j2mp, c); }),
              HasSubstr("MotorRippleConfig.harmonics (3) and amplitude_rel (2)"));

  RippleIdOptions o;
  o.table_size = 48;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("RippleIdOptions.table_size = 48"));
  o = {};
  o.rpm = NAN;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("RippleIdOptions.rpm"));
  o = {};
  o.revolutions = 0.5;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }),
              HasSubstr("RippleIdOptions.revolutions = 0.5"));
  o = {};
  o.home[3] = INFINITY;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("RippleIdOptions.home"));
  // The bad table size is reported before the (long) identification run.
  o = {};
  o.table_size = 100;
  SimWam sim(Nominal(), SimWamConfig{});
  EXPECT_THAT(InputErrorMessage([&] {
                IdentifyMotorRipple(
                    &sim, Nominal(), [](const WamVector&) { return WamVector::Zero(); }, 0, o);
              }),
              HasSubstr("RippleIdOptions.table_size = 100"));
}

}  // namespace
}  // namespace tp::haptic
