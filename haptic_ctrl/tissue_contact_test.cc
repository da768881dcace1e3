// Layered tissue contact (issue 16 part 4): the signed distance grid against a sphere's known
// distance, the force's jump from soft to stiff at the bone surface of a sphere-in-sphere phantom,
// the bone press on the simulated WAM with and without the passivity controller, the energy bound
// and the error paths.
#include "haptic_ctrl/tissue_contact.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "core/check.h"
#include "haptic_ctrl/tissue_press.h"
#include "haptic_ctrl/tissue_sdf.h"
#include "sim/docking_scenario.h"
#include "sim/simulated_wam_device.h"

namespace tp::haptic {
namespace {

using ::testing::HasSubstr;
using Vec3 = Eigen::Vector3d;

// Sphere-in-sphere phantom centred at the model origin: skin radius 40 mm, bone 32 mm (8 mm of
// soft tissue, about a scalp's), voxels of h = 1 mm, grid +-50 mm.
constexpr double kH = 1e-3, kRSkin = 0.040, kRBone = 0.032, kHalf = 0.050;

SignedDistanceGrid SphereGrid(double radius, const std::string& name) {
  const int n = static_cast<int>(std::lround(2 * kHalf / kH)) + 1;
  const Eigen::Vector3i dims(n, n, n);
  const Vec3 origin = Vec3::Constant(-kHalf);
  std::vector<float> inside(static_cast<std::size_t>(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        inside[(static_cast<std::size_t>(k) * n + j) * n + i] =
            radius - (origin + kH * Vec3(i, j, k)).norm();
  return SignedDistanceFromVolume(dims, Vec3::Constant(kH), origin, Eigen::Matrix3d::Identity(),
                                  inside, 0.0, name);
}

// The layered slab for the presses: skin surface z = 0, bone surface 8 mm below it (a flat patch
// of the phantom: a press on a sphere with a pure push would roll off its top), +-150 mm wide
// (the arm's task-space inertia turns a vertical push into a partly lateral motion), 2 mm voxels
// (the field is linear: exact at any spacing).
SignedDistanceGrid SlabGrid(double surface_z, const std::string& name) {
  const double h = 2e-3;
  const Eigen::Vector3i dims(151, 151, 26);
  const Vec3 origin(-0.150, -0.150, -0.030);
  std::vector<float> v(static_cast<std::size_t>(dims.prod()));
  for (int k = 0; k < dims.z(); ++k)
    for (int j = 0; j < dims.y(); ++j)
      for (int i = 0; i < dims.x(); ++i)
        v[(static_cast<std::size_t>(k) * dims.y() + j) * dims.x() + i] =
            surface_z - (origin.z() + h * k);
  return SignedDistanceFromVolume(dims, Vec3::Constant(h), origin, Eigen::Matrix3d::Identity(), v,
                                  0.0, name);
}
struct Slab {
  SignedDistanceGrid skin = SlabGrid(0.0, "skin"), bone = SlabGrid(-(kRSkin - kRBone), "bone");
  std::vector<const SignedDistanceGrid*> grids() const { return {&skin, &bone}; }
};
const Slab& TheSlab() {
  static const Slab s;
  return s;
}

struct Phantom {
  SignedDistanceGrid skin = SphereGrid(kRSkin, "skin"), bone = SphereGrid(kRBone, "bone");
  std::vector<const SignedDistanceGrid*> grids() const { return {&skin, &bone}; }
};
const Phantom& ThePhantom() {
  static const Phantom p;
  return p;
}

// The surgery gains (anatomy/config/surgery_tissue.yaml): skin Table 2's L, bone stiff with
// Table 2's M damping (5 N s/m) (the stiffness is each test's).
TissueContactConfig Config(double k_bone, bool passivity) {
  TissueContactConfig c;
  c.probe_radius = 0.002;
  c.layers = {{"skin", 500.0, 2.0}, {"bone", k_bone, 5.0}};
  c.passivity.enabled = passivity;
  c.passivity.max_damping = 200.0;
  return c;
}

TEST(TissueSdfTest, SphereDistanceWithinHalfAVoxelPlusInterpolation) {
  const SignedDistanceGrid& g = ThePhantom().skin;
  // Points on rays in several directions, from 10 mm inside to 8 mm outside the surface.
  double worst = 0;
  const Vec3 dirs[4] = {Vec3(1, 0, 0), Vec3(0, 0.6, 0.8), Vec3(1, 1, 1).normalized(),
                        Vec3(-0.3, 0.2, -0.93).normalized()};
  for (const Vec3& d : dirs) {
    for (double s = kRSkin - 0.010; s <= kRSkin + 0.008; s += 0.00037) {
      double phi;
      Vec3 grad;
      ASSERT_TRUE(g.Sample(s * d, &phi, &grad));
      worst = std::max(worst, std::abs(phi - (s - kRSkin)));
      EXPECT_NEAR(grad.dot(d), 1.0, 0.25) << "gradient along the ray at s = " << s;
    }
  }
  // Halfway surface between unlike voxel centres: <= h/2 off for a face neighbour, a little more
  // across a diagonal, plus the interpolation of a curved surface: one voxel is the bound.
  EXPECT_LT(worst, kH) << "worst |phi - (|x| - R)| = " << worst;
  RecordProperty("worst_sdf_error_m", std::to_string(worst));
  double phi;
  Vec3 grad;
  EXPECT_FALSE(g.Sample(Vec3(0.2, 0, 0), &phi, &grad));  // outside the grid: free
}

// Force along a radial path (static probe: no damping, no passivity control), slope per step.
TEST(TissueContactTest, ForceJumpsFromSoftToStiffAtTheBoneSurface) {
  const Phantom& ph = ThePhantom();
  const TissueContactConfig cfg = Config(20000.0, true);
  TissueRenderer r(cfg, ph.grids());
  const Vec3 dir = Vec3(0.3, -0.5, 0.81).normalized();  // off the grid axes
  const double ds = 2e-5, s0 = kRSkin + 0.004, s1 = kRBone - 0.002;
  double prev = -1, s_skin = -1, s_bone = -1;
  std::vector<double> slope_soft, slope_stiff;
  for (double s = s0; s >= s1; s -= ds) {
    r.Reset();  // static probe: each position its own first tick
    const double f = r.Step(s * dir, Vec3::Zero()).force.dot(dir);
    if (prev >= 0) {
      const double k = (f - prev) / ds;
      if (s_skin < 0 && f > 0) s_skin = s + ds;
      if (s_bone < 0 && k > 0.5 * (500 + 20000)) s_bone = s + ds;
      const double in_skin = s - (kRBone + cfg.probe_radius);
      if (s < kRSkin + cfg.probe_radius - 2 * kH && in_skin > 2 * kH) slope_soft.push_back(k);
      if (in_skin < -2 * kH) slope_stiff.push_back(k);
    }
    prev = f;
  }
  // Contact begins where the probe's sphere meets the skin, the stiff slope where it meets the
  // bone: each within one voxel (h = 1 mm) of the phantom's radii.
  EXPECT_NEAR(s_skin, kRSkin + cfg.probe_radius, kH);
  EXPECT_NEAR(s_bone, kRBone + cfg.probe_radius, kH);
  // The slopes: the skin's K (500 N/m) in the soft tissue, skin + bone (20 500 N/m) past the
  // bone, to 10 % (the grid's gradient magnitude varies a little between voxels).
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / v.size();
  };
  ASSERT_FALSE(slope_soft.empty());
  ASSERT_FALSE(slope_stiff.empty());
  EXPECT_NEAR(mean(slope_soft), 500.0, 50.0);
  EXPECT_NEAR(mean(slope_stiff), 20500.0, 2050.0);
}

// The press: the simulated WAM (sim::TrueArm(): perturbed parameters, friction, ripple, torque
// noise, 5 kHz RK4) with perfect compensation, the controller at 1 kHz, the slab placed so that the
// probe starts 5 mm above the skin; the hand pushes 6 N straight down, through the skin (8 mm at
// 500 N/m hold 4 N at most) onto the bone. The sampled wall's bound (Gillespie & Cutkosky 1996):
// stable while b + B > K T / 2, here b + B = 10 (hand) + 2 (skin) + 5 (bone) N s/m, so without
// the controller the press should settle up to about 34 000 N/m and not beyond.
struct PressRun {
  PressAssessment a;
  std::vector<PressSample> samples;
};

PressRun Press(double k_bone, bool passivity, double seconds = 3.0) {
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  sim::SimulatedWamDevice dev(nominal, sim::TrueArm());
  HapticControllerConfig hc;
  hc.max_pose_age = 1e9;
  hc.null_kd = 0.3;
  const Rigid3d rs = sim::RobotFromStation();
  const Vec3 start = rs * Vec3(0.1, -0.215, 0.86);
  const Vec3 down(0, 0, -1);  // press direction, robot frame = model frame (translation only)
  const Rigid3d robot_from_model(Eigen::Matrix3d::Identity(), start + (0.002 + 0.005) * down);
  TissueController ctl(nominal, sim::PerfectCompensation(dev, nominal), hc,
                       Config(k_bone, passivity), TheSlab().grids(), robot_from_model);
  ctl.base().SetStationPose(rs, 0.0);
  dev.Reset(SolveToolPosition(nominal, start, WamVector(0.0, 0.6, 0.0, 1.6)));
  // The hand: a 6 N push down plus a grasp, 200 N/m and 10 N s/m (config/contact.yaml: a
  // grasping hand has 5-20 N s/m) to the point of the bone's surface below the start (no vertical
  // spring force there). The spring holds the probe laterally (the arm's task-space inertia turns
  // a pure vertical push into a lateral drift); without the hand's damping the probe bounces on
  // the bone nearly elastically (bone B = 5 N s/m: restitution ~0.96) with or without the
  // passivity controller, a passive motion that takes far longer than 3 s to die out.
  sim::UserHandConfig uc;
  uc.stiffness = 200;
  uc.damping = 10;
  const Vec3 bone_top = start + (0.005 + kRSkin - kRBone) * down;
  sim::UserHand hand(uc, start, {{bone_top, 0.001, "press"}, {bone_top, seconds, "press"}});
  hand.push = 6.0 * down;
  dev.SetHand(&hand);
  PressRun r;
  RunTissuePress(&ctl, &dev, static_cast<long>(seconds * 1000), 1e-3, &r.samples);
  r.a = AssessPress(r.samples, down);
  return r;
}

TEST(TissuePressTest, BoneAt40000SettlesWithThePassivityControllerAndOscillatesWithout) {
  const PressRun with = Press(40000.0, true), without = Press(40000.0, false);
  // With: the probe rests on the bone (it went through the skin: bone depth > 0) and is still.
  EXPECT_TRUE(with.a.stable) << "peak-to-peak " << with.a.late_peak_to_peak << " m, speed "
                             << with.a.late_max_speed << " m/s, faulted " << with.a.faulted;
  EXPECT_GT(with.a.final_bone_depth, 0.0);
  // Without: the same press does not settle (sustained oscillation or a latched fault).
  EXPECT_FALSE(without.a.stable) << "peak-to-peak " << without.a.late_peak_to_peak << " m";
  // Passivity: the energy the tissue gave out beyond what it received, max_n (U(x_n) - E_in(n)):
  // with the controller at most one sample's zero-order-hold generation before the controller
  // removes it (K (v T)^2 / 2 = 2e-5 J at 40 000 N/m and 0.03 m/s; measured 1e-6 J); 0.1 mJ is
  // the stated tolerance. Without, the oscillation's generated energy is far above it (measured
  // 5.7 mJ).
  EXPECT_LE(with.a.max_energy_excess, 1e-4);
  EXPECT_GT(without.a.max_energy_excess, 1e-4);
  RecordProperty("energy_excess_with_J", std::to_string(with.a.max_energy_excess));
  RecordProperty("energy_excess_without_J", std::to_string(without.a.max_energy_excess));
}

TEST(TissuePressTest, SofterBoneSettlesWithoutTheController) {
  // 20 000 N/m (below the bound of about 34 000 N/m): stable without the controller, so the test
  // above fails for the stiffness, not the set-up.
  EXPECT_TRUE(Press(20000.0, false).a.stable);
}

TEST(TissueContactTest, BadConfigAndGridsAreNamed) {
  const Phantom& ph = ThePhantom();
  TissueContactConfig c = Config(20000, true);
  c.layers[1].stiffness = -1;
  EXPECT_THAT([&] { TissueRenderer r(c, ph.grids()); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("layers[1] ('bone').stiffness")));
  c = Config(20000, true);
  c.passivity.max_damping = 0;
  EXPECT_THAT([&] { TissueRenderer r(c, ph.grids()); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("passivity.max_damping")));
  c = Config(20000, true);
  EXPECT_THAT([&] { TissueRenderer r(c, {&ph.skin}); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("1 grids for 2 layers")));
  c.probe_radius = -0.001;
  EXPECT_THAT([&] { TissueRenderer r(c, ph.grids()); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("probe_radius")));
  const std::vector<float> empty(27, -1.0f);
  EXPECT_THAT(
      [&] {
        SignedDistanceFromVolume(Eigen::Vector3i(3, 3, 3), Vec3::Constant(kH), Vec3::Zero(),
                                 Eigen::Matrix3d::Identity(), empty, 0.0, "bone");
      },
      ::testing::ThrowsMessage<InputError>(
          HasSubstr("'bone'): every voxel is below the iso-value")));
  EXPECT_THAT(
      [&] {
        SignedDistanceFromVolume(Eigen::Vector3i(3, 3, 3), Vec3(kH, 0, kH), Vec3::Zero(),
                                 Eigen::Matrix3d::Identity(), empty, 0.0, "skin");
      },
      ::testing::ThrowsMessage<InputError>(HasSubstr("spacing must be finite and > 0")));
}

}  // namespace
}  // namespace tp::haptic
