#include "sim/free_space_residual.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>

#include "core/check.h"
#include "core/test_support.h"
#include "haptic_ctrl/compensation_io.h"

namespace tp::sim {
namespace {

using ::testing::HasSubstr;

// The three compensations on the station's arm (sim::TrueArm()), measured once for all tests.
struct Runs {
  FreeSpaceResidual perfect, identified, none;
};
const Runs& Measured() {
  static const Runs runs = [] {
    const WamModel nominal = WamModel::FromYaml(DefaultWamConfig());
    const SimulatedWamDevice dev(nominal, TrueArm());
    Runs r;
    r.perfect = MeasureFreeSpaceResidual(nominal, PerfectCompensation(dev, nominal));
    r.identified = MeasureFreeSpaceResidual(
        nominal, haptic::LoadCompensationYaml(haptic::DefaultIdentifiedCompensationPath()));
    r.none = MeasureFreeSpaceResidual(nominal, Compensation());
    for (const auto& [name, x] :
         {std::pair{"perfect", &r.perfect}, {"identified", &r.identified}, {"none", &r.none}})
      std::printf("%s: %s\n", name, DumpJson(ToJson(*x), -1).c_str());
    return r;
  }();
  return runs;
}

// PERFECT COMPENSATION leaves the arm's inertia seen through the hand's spring-damper: the
// residual must match the ideal-arm reference (a point mass Lambda(q) on the same hand, computed
// beside it; free_space_residual.h) within kIdealTolerance at p95 and max. What the ideal arm
// lacks: the null-space damping's coupling to the tool (kinematic projector), Coriolis forces, the
// 5 mN m torque noise and the 1 ms zero-order hold of the torque: measured +3.5 % (p95) and
// +2.9 % (max) on 2026-12-16. 10 % leaves room for those, and fails on anything a compensation
// gets wrong at the 0.1 N level (the gravity torques are 4.8 N m RMS, the hand pushes ~1.4 N).
constexpr double kIdealTolerance = 0.10;

TEST(FreeSpaceResidualTest, PerfectCompensationLeavesOnlyTheIdealArmsInertia) {
  const FreeSpaceResidual& p = Measured().perfect;
  EXPECT_EQ(p.faults, 0u);
  EXPECT_EQ(p.ticks, 8000);  // four 2 s segments at 1 kHz after the 1 s settle
  // The path's own numbers (docking_scenario.cc: FreeSpacePath): the longest segment is 0.206 m
  // over 2 s of smooth step, peak speed 1.5 d / T = 0.155 m/s, peak acceleration 6 d / T^2 =
  // 0.309 m/s^2.
  EXPECT_NEAR(p.peak_hand_speed, 1.5 * 0.2062 / 2.0, 1e-3);
  EXPECT_NEAR(p.peak_hand_accel, 6 * 0.2062 / 4.0, 2e-3);
  EXPECT_LE(p.force_N.p95, (1 + kIdealTolerance) * p.ideal_arm_force_N.p95);
  EXPECT_GE(p.force_N.p95, (1 - kIdealTolerance) * p.ideal_arm_force_N.p95);
  EXPECT_LE(p.force_N.max, (1 + kIdealTolerance) * p.ideal_arm_force_N.max);
  EXPECT_GE(p.force_N.max, (1 - kIdealTolerance) * p.ideal_arm_force_N.max);
}

// THE SHIPPED FILE (config/wam_identified.yaml): its gravity error (0.002 N m RMS), friction error
// (< 1 %) and ripple residual (0.0008 N m) move the tool force by ~0.01 N, ~1 % of the 1.4 N p95;
// kIdentifiedFactor allows 10 %.
constexpr double kIdentifiedFactor = 1.10;

TEST(FreeSpaceResidualTest, IdentifiedFileIsWithinAFactorOfPerfect) {
  const Runs& r = Measured();
  EXPECT_EQ(r.identified.faults, 0u);
  EXPECT_LE(r.identified.force_N.p95, kIdentifiedFactor * r.perfect.force_N.p95);
  EXPECT_LE(r.identified.force_N.max, kIdentifiedFactor * r.perfect.force_N.max);
  EXPECT_LE(r.identified.rms_N, kIdentifiedFactor * r.perfect.rms_N);
}

// NO COMPENSATION: the hand holds the arm's weight (gravity torques 4.8 N m RMS through a ~0.5 m
// lever: tens of N), at least kNoneFactor x the perfectly compensated residual at p95.
constexpr double kNoneFactor = 10.0;

TEST(FreeSpaceResidualTest, NoCompensationIsMuchLarger) {
  const Runs& r = Measured();
  EXPECT_GE(r.none.force_N.p95, kNoneFactor * r.perfect.force_N.p95);
  EXPECT_GE(r.none.force_N.p50, kNoneFactor * r.perfect.force_N.p50);
  EXPECT_GE(r.none.rms_N, 10.0);  // N: the arm's weight, not its inertia
}

TEST(FreeSpaceResidualTest, BadOptionsNameTheField) {
  const WamModel nominal = WamModel::FromYaml(DefaultWamConfig());
  FreeSpaceResidualOptions o;
  o.path_scale = 0;
  EXPECT_THAT(InputErrorMessage([&] { MeasureFreeSpaceResidual(nominal, Compensation(), o); }),
              HasSubstr("FreeSpaceResidualOptions.path_scale = 0: must be in (0, 2]"));
  o = FreeSpaceResidualOptions();
  o.settle_s = -1;
  EXPECT_THAT(InputErrorMessage([&] { MeasureFreeSpaceResidual(nominal, Compensation(), o); }),
              HasSubstr("FreeSpaceResidualOptions.settle_s = -1"));
  o = FreeSpaceResidualOptions();
  o.hand.stiffness = -5;
  EXPECT_THAT(InputErrorMessage([&] { MeasureFreeSpaceResidual(nominal, Compensation(), o); }),
              HasSubstr("UserHandConfig.stiffness = -5"));
  Compensation bad;
  bad.gravity_k[5] = std::nan("");
  EXPECT_THAT(InputErrorMessage([&] { MeasureFreeSpaceResidual(nominal, bad); }),
              HasSubstr("Compensation.gravity_k is not finite"));
}

}  // namespace
}  // namespace tp::sim
