// Zero heap allocations in the probe's 1 kHz tick (issue 16 part 4): TissueController::Step (the
// base controller's compensation and watchdog, the two-layer grid query, the passivity observer
// and controller) over 5,000 ticks of a press through the skin onto the bone of a sphere-in-sphere
// phantom, with the simulated WAM's integration between ticks. This binary interposes the malloc
// family (core/malloc_counter.h).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdlib>
#include <vector>

#include "core/malloc_counter.h"
#include "haptic_ctrl/tissue_controller.h"
#include "sim/docking_scenario.h"
#include "sim/simulated_wam_device.h"

namespace tp::haptic {
namespace {

using Vec3 = Eigen::Vector3d;

SignedDistanceGrid Sphere(double radius, const char* name) {
  const int n = 101;
  const double h = 1e-3;
  const Vec3 o = Vec3::Constant(-0.05);
  std::vector<float> in(static_cast<std::size_t>(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        in[(static_cast<std::size_t>(k) * n + j) * n + i] = radius - (o + h * Vec3(i, j, k)).norm();
  return SignedDistanceFromVolume({n, n, n}, Vec3::Constant(h), o, Eigen::Matrix3d::Identity(), in,
                                  0.0, name);
}

TEST(TissueAllocationTest, StepNeverAllocates) {
  const SignedDistanceGrid skin = Sphere(0.040, "skin"), bone = Sphere(0.032, "bone");
  TissueContactConfig tc;
  tc.layers = {{"skin", 500.0, 2.0}, {"bone", 20000.0, 5.0}};
  tc.passivity.max_damping = 200.0;
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  sim::SimulatedWamDevice dev(nominal, sim::TrueArm());
  HapticControllerConfig hc;
  hc.max_pose_age = 1e9;
  const Rigid3d rs = sim::RobotFromStation();
  const Vec3 start = rs * Vec3(0.1, -0.215, 0.86);
  TissueController ctl(nominal, sim::PerfectCompensation(dev, nominal), hc, tc, {&skin, &bone},
                       Rigid3d(Eigen::Matrix3d::Identity(), start - Vec3(0, 0, 0.047)));
  ctl.base().SetStationPose(rs, 0.0);
  dev.Reset(SolveToolPosition(nominal, start, WamVector(0.0, 0.6, 0.0, 1.6)));
  sim::UserHandConfig uc;
  sim::UserHand hand(uc, start, {{start - Vec3(0, 0, 0.035), 3.0, "press"}});
  dev.SetHand(&hand);
  DeviceState s;
  long in_bone = 0;
  tp::testing::MallocCounter counter;
  for (long k = 0; k < 5000; ++k) {
    s.t = k * 1e-3;
    dev.Read(&s.q, &s.qd);
    const TissueStepOutput& o = ctl.Step(s);
    in_bone += o.tissue.deepest_layer == 1;
    dev.Write(o.tau);
    dev.Advance(1e-3);
  }
  EXPECT_EQ(counter.count(), 0);
  EXPECT_GT(in_bone, 1000);  // the window covered the bone contact, not only free space
  EXPECT_EQ(ctl.last().faults, kFaultNone);
}

}  // namespace
}  // namespace tp::haptic
