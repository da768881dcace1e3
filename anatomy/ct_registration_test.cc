#include "anatomy/ct_registration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "anatomy/ct_volume.h"
#include "anatomy/iso_surface.h"
#include "anatomy/patient_view.h"
#include "core/stats.h"
#include "core/test_support.h"

namespace tp {
namespace {

Rigid3d TurnAboutVertical(double deg, const Eigen::Vector3d& t) {
  return Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d::UnitZ())), t);
}

double RotationErrorDeg(const Rigid3d& a, const Rigid3d& b) {
  return Eigen::AngleAxisd(a.rotation.inverse() * b.rotation).angle() * 180 / M_PI;
}

// Points on a bumpy, head-sized, asymmetric closed surface (an ellipsoid 8 x 10 x 12 cm in
// semi-axes with bumps), sampled uniformly in the angles.
std::vector<Eigen::Vector3d> BumpySurface(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    const double z = 2 * u(rng) - 1, phi = 2 * M_PI * u(rng);
    const double s = std::sqrt(1 - z * z);
    const double theta = std::acos(z);
    const double r =
        1 + 0.15 * std::sin(3 * theta) * std::cos(2 * phi) + 0.1 * std::cos(phi + 0.5) * z;
    p.emplace_back(0.08 * r * s * std::cos(phi), 0.10 * r * s * std::sin(phi), 0.12 * r * z);
  }
  return p;
}

TEST(CtRegistration, RecoversAKnownRigidTransform) {
  // The model and the observation are different samplings of the same surface (not the same
  // points moved), the observation with 0.5 mm noise.
  const std::vector<Eigen::Vector3d> model = BumpySurface(30000, 1);
  const Rigid3d truth = TurnAboutVertical(130, Eigen::Vector3d(0.05, 0.10, 0.85)) *
                        Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX())),
                                Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector3d> observed;
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0, 0.0005);
  for (const auto& p : BumpySurface(8000, 2)) {
    observed.push_back(truth * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const CtRegistration reg(model);
  const CtRegistrationResult r = reg.Register(observed);
  ASSERT_TRUE(r.used) << r.reason;
  // Tolerances: the fine voxel is 2.5 mm and the noise 0.5 mm; a correct registration of a
  // 20 cm object is far better than 0.5 deg and 1 mm, a wrong one is off by tens of degrees.
  constexpr double kRotationTolDeg = 0.5, kTranslationTolM = 0.001;
  EXPECT_LT(RotationErrorDeg(r.world_from_ct, truth), kRotationTolDeg);
  EXPECT_LT((r.world_from_ct.translation - truth.translation).norm(), kTranslationTolM);
  EXPECT_GT(r.fitness, 0.95);
  EXPECT_LT(r.inlier_rmse_m, 0.0015);
}

TEST(CtRegistration, RejectsAPointSetThatCannotMatch) {
  // A box (15 x 20 x 15 cm, head-sized) observed instead of a head: the result must not be used and
  // the previous pose must be kept exactly.
  const std::vector<Eigen::Vector3d> model = BumpySurface(30000, 1);
  std::vector<Eigen::Vector3d> box;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d half(0.075, 0.10, 0.075), at(0, 0.05, 0.85);
  for (int i = 0; i < 8000; ++i) {
    Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const int face = i % 6;
    p[face / 2] = face % 2 == 0 ? -1 : 1;
    box.push_back(at + p.cwiseProduct(half));
  }
  const CtRegistration reg(model);
  const Rigid3d previous = TurnAboutVertical(20, Eigen::Vector3d(0.01, 0.02, 0.8));
  const CtRegistrationResult r = reg.Register(box, previous);
  EXPECT_FALSE(r.used);
  EXPECT_FALSE(r.reason.empty());
  std::printf("box: fitness %.3f, RMSE %.2f mm: %s\n", r.fitness, r.inlier_rmse_m * 1e3,
              r.reason.c_str());
  EXPECT_EQ(r.world_from_ct.translation, previous.translation);
  EXPECT_EQ(r.world_from_ct.rotation.coeffs(), previous.rotation.coeffs());
  const CtRegistrationResult refined = reg.Refine(box, previous);
  EXPECT_FALSE(refined.used);
  EXPECT_EQ(refined.world_from_ct.translation, previous.translation);
}

// The CT scenario: the real head CT's skin placed at a ground-truth pose in front of the remote
// rig, seen from the seven cameras with 1 mm noise along the rays and 2 % outliers; the TRE is
// measured on the bone surface, which the cameras never see.
TEST(CtRegistration, HeadCtTargetRegistrationError) {
  TP_REQUIRE_DATASET(path, "ct_head_invesalius/head_ct_0051.mha");
  const CtVolume ct = ReadCtVolume(path);
  IsoSurfaceOptions skin_options;
  skin_options.iso_value = -400;
  skin_options.max_triangles = 0;  // registration uses the vertices: no decimation (saves ~10 s)
  const SurfaceMesh skin = ExtractIsoSurface(ct, skin_options);
  IsoSurfaceOptions bone_options = skin_options;
  bone_options.iso_value = 300;
  const SurfaceMesh bone = ExtractIsoSurface(ct, bone_options);

  // The head upright in front of the rig: CT z (inferior to superior) is world up, the face
  // (CT +y) turned by the angle about the vertical axis from facing the cameras (world -y).
  const Eigen::Vector3d ct_centre = 0.5 * (skin.BoundsMin() + skin.BoundsMax());
  auto placement = [&](double deg) {
    return TurnAboutVertical(180 + deg, Eigen::Vector3d(0.01, 0.05, 0.86)) *
           Rigid3d(Eigen::Matrix3d::Identity(), -ct_centre);
  };
  const Rigid3d truth = placement(35);
  SurfaceMesh placed = skin;
  for (auto& v : placed.vertices) v = truth * v;
  RigViewOptions view;
  view.seed = 7;
  const std::vector<Eigen::Vector3d> observed = ViewFromRig(placed, view);

  const CtRegistration reg(skin.vertices);
  const CtRegistrationResult r = reg.Register(observed);
  ASSERT_TRUE(r.used) << r.reason;
  const std::vector<double> tre = TargetRegistrationErrors(bone.vertices, r.world_from_ct, truth);
  const double median = Percentile(tre, 0.5), max = Percentile(tre, 1.0);
  std::printf("head CT at 35 deg: TRE median %.2f max %.2f mm, fitness %.3f RMSE %.2f mm\n",
              median * 1e3, max * 1e3, r.fitness, r.inlier_rmse_m * 1e3);
  // The targets (median 2 mm, max 4 mm).
  constexpr double kMedianTreM = 0.002, kMaxTreM = 0.004;
  EXPECT_LT(median, kMedianTreM);
  EXPECT_LT(max, kMaxTreM);

  // Re-registration after an 8 degree turn of the head, from the previous pose.
  const Rigid3d moved = placement(43);
  SurfaceMesh placed2 = skin;
  for (auto& v : placed2.vertices) v = moved * v;
  view.seed = 8;
  const CtRegistrationResult r2 = reg.Refine(ViewFromRig(placed2, view), r.world_from_ct);
  ASSERT_TRUE(r2.used) << r2.reason;
  const std::vector<double> tre2 = TargetRegistrationErrors(bone.vertices, r2.world_from_ct, moved);
  std::printf("re-registration after 8 deg: TRE median %.2f max %.2f mm\n",
              Percentile(tre2, 0.5) * 1e3, Percentile(tre2, 1.0) * 1e3);
  EXPECT_LT(Percentile(tre2, 0.5), kMedianTreM);
  EXPECT_LT(Percentile(tre2, 1.0), kMaxTreM);
}

}  // namespace
}  // namespace tp
