#include "calib/rigid_transform.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "calib/camera.h"
#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// Products of a few unit quaternions/rotations with O(1) translations: rounding is a few ulps of 1.
constexpr double kComposeTol = 1e-12;
// Exact-by-construction quantities computed with a handful of flops on O(1) values.
constexpr double kExactTol = 1e-15;

Rigid3d RandomRigid(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return Rigid3d(q, Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

Eigen::Matrix3d RotZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

TEST(Rigid3dTest, DefaultIsIdentity) {
  const Rigid3d t;
  EXPECT_TRUE(t.ToMatrix4().isApprox(Eigen::Matrix4d::Identity(), 0));
  const Eigen::Vector3d p(1, -2, 3);
  EXPECT_EQ(t * p, p);
  EXPECT_EQ(Rigid3d::Identity().translation, Eigen::Vector3d::Zero());
}

TEST(Rigid3dTest, ToMatrixKnownAnswer) {
  // 90 degrees about z, then translate by (1, 2, 3).
  const Rigid3d t(RotZ(M_PI / 2), Eigen::Vector3d(1, 2, 3));
  Eigen::Matrix4d expected;
  expected << 0, -1, 0, 1,  //
      1, 0, 0, 2,           //
      0, 0, 1, 3,           //
      0, 0, 0, 1;
  EXPECT_LT((t.ToMatrix4() - expected).cwiseAbs().maxCoeff(), kExactTol);
  EXPECT_LT((t.ToMatrix3x4() - expected.topRows<3>()).cwiseAbs().maxCoeff(), kExactTol);
  // (1, 0, 0) -> rotated to (0, 1, 0) -> (1, 3, 3).
  EXPECT_LT((t * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(1, 3, 3)).norm(), kExactTol);
}

TEST(Rigid3dTest, ConstructorNormalisesQuaternion) {
  const Rigid3d t(Eigen::Quaterniond(2, 0, 0, 0), Eigen::Vector3d::Zero());
  EXPECT_NEAR(t.rotation.norm(), 1.0, kExactTol);
}

TEST(Rigid3dTest, CompositionAndInverseIdentities) {
  std::mt19937_64 rng(12345);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Rigid3d a_from_b = RandomRigid(rng);
    const Rigid3d b_from_c = RandomRigid(rng);
    const Rigid3d c_from_d = RandomRigid(rng);
    const Eigen::Vector3d p_in_c(n(rng), n(rng), n(rng));
    // Composition applies right to left.
    EXPECT_LT(((a_from_b * b_from_c) * p_in_c - a_from_b * (b_from_c * p_in_c)).norm(),
              kComposeTol);
    // Associativity.
    EXPECT_LT((((a_from_b * b_from_c) * c_from_d).ToMatrix4() -
               (a_from_b * (b_from_c * c_from_d)).ToMatrix4())
                  .cwiseAbs()
                  .maxCoeff(),
              kComposeTol);
    // T * T^-1 = T^-1 * T = I.
    EXPECT_LT(((a_from_b * a_from_b.Inverse()).ToMatrix4() - Eigen::Matrix4d::Identity())
                  .cwiseAbs()
                  .maxCoeff(),
              kComposeTol);
    EXPECT_LT(((a_from_b.Inverse() * a_from_b).ToMatrix4() - Eigen::Matrix4d::Identity())
                  .cwiseAbs()
                  .maxCoeff(),
              kComposeTol);
    // (AB)^-1 = B^-1 A^-1.
    EXPECT_LT(((a_from_b * b_from_c).Inverse().ToMatrix4() -
               (b_from_c.Inverse() * a_from_b.Inverse()).ToMatrix4())
                  .cwiseAbs()
                  .maxCoeff(),
              kComposeTol);
    // Inverse matches the matrix inverse; the matrix form composes like the transform.
    EXPECT_LT(
        (a_from_b.Inverse().ToMatrix4() - a_from_b.ToMatrix4().inverse()).cwiseAbs().maxCoeff(),
        kComposeTol);
    EXPECT_LT(((a_from_b * b_from_c).ToMatrix4() - a_from_b.ToMatrix4() * b_from_c.ToMatrix4())
                  .cwiseAbs()
                  .maxCoeff(),
              kComposeTol);
    // Round trip of a point.
    EXPECT_LT((a_from_b.Inverse() * (a_from_b * p_in_c) - p_in_c).norm(), kComposeTol);
  }
}

TEST(IsRotationMatrixTest, AcceptsRotationsRejectsOthers) {
  EXPECT_TRUE(IsRotationMatrix(Eigen::Matrix3d::Identity()));
  EXPECT_TRUE(IsRotationMatrix(RotZ(0.3)));
  EXPECT_FALSE(IsRotationMatrix(2.0 * Eigen::Matrix3d::Identity()));
  EXPECT_FALSE(IsRotationMatrix(Eigen::Matrix3d::Zero()));
  const Eigen::Matrix3d reflection = Eigen::Vector3d(1, 1, -1).asDiagonal();
  EXPECT_FALSE(IsRotationMatrix(reflection));
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(0, 0) = NAN;
  EXPECT_FALSE(IsRotationMatrix(nan));
  // Tolerance: a 1e-7 perturbation passes at the default 1e-6, fails at 1e-9.
  Eigen::Matrix3d near = RotZ(0.3);
  near(0, 1) += 1e-7;
  EXPECT_TRUE(IsRotationMatrix(near));
  EXPECT_FALSE(IsRotationMatrix(near, 1e-9));
}

TEST(CheckRotationMatrixTest, MessageNamesContextAndDeviation) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R(0, 0) = 1.01;  // (R^T R)(0,0) - 1 = 0.0201
  const std::string msg =
      InputErrorMessage([&] { CheckRotationMatrix(R, "rig.yaml: cameras[1].world_from_cam"); });
  EXPECT_THAT(msg, AllOf(HasSubstr("rig.yaml: cameras[1].world_from_cam"),
                         HasSubstr("not orthonormal"), HasSubstr("|R^T R - I| = 0.0201")));
  EXPECT_NO_THROW(CheckRotationMatrix(RotZ(1.0), "ok"));
}

TEST(CheckRotationMatrixTest, RejectsReflection) {
  const Eigen::Matrix3d reflection = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  const std::string msg =
      InputErrorMessage([&] { CheckRotationMatrix(reflection, "cam.yaml: R"); });
  EXPECT_THAT(msg, AllOf(HasSubstr("cam.yaml: R"), HasSubstr("reflection"), HasSubstr("det = -1")));
}

TEST(RigidFromMatrixTest, Accepts3x4And4x4) {
  std::mt19937_64 rng(7);
  const Rigid3d t = RandomRigid(rng);
  const Rigid3d a = RigidFromMatrix(t.ToMatrix3x4(), "ctx");
  const Rigid3d b = RigidFromMatrix(t.ToMatrix4(), "ctx");
  EXPECT_LT((a.ToMatrix4() - t.ToMatrix4()).cwiseAbs().maxCoeff(), kComposeTol);
  EXPECT_LT((b.ToMatrix4() - t.ToMatrix4()).cwiseAbs().maxCoeff(), kComposeTol);
}

TEST(RigidFromMatrixTest, Errors) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(3, 0) = 0.5;
  EXPECT_THAT(InputErrorMessage([&] { RigidFromMatrix(m, "pose.yaml: T"); }),
              AllOf(HasSubstr("pose.yaml: T"), HasSubstr("last row"), HasSubstr("[0 0 0 1]")));
  EXPECT_THAT(
      InputErrorMessage([&] { RigidFromMatrix(Eigen::Matrix3d::Identity(), "pose.yaml: T"); }),
      AllOf(HasSubstr("pose.yaml: T"), HasSubstr("3x3")));
  Eigen::Matrix<double, 3, 4> bad = Eigen::Matrix<double, 3, 4>::Zero();
  bad.leftCols<3>() = 1.1 * Eigen::Matrix3d::Identity();
  EXPECT_THAT(InputErrorMessage([&] { RigidFromMatrix(bad, "pose.yaml: T"); }),
              AllOf(HasSubstr("pose.yaml: T"), HasSubstr("not orthonormal")));
  Eigen::Matrix<double, 3, 4> inf = Eigen::Matrix<double, 3, 4>::Zero();
  inf.leftCols<3>().setIdentity();
  inf(1, 3) = INFINITY;
  EXPECT_THAT(InputErrorMessage([&] { RigidFromMatrix(inf, "pose.yaml: T"); }),
              HasSubstr("non-finite"));
}

TEST(RotationAngleBetweenTest, KnownAngles) {
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 2, 3).normalized()));
  EXPECT_NEAR(RotationAngleBetween(a, a), 0.0, kExactTol);
  // q and -q are the same rotation.
  EXPECT_NEAR(RotationAngleBetween(a, Eigen::Quaterniond(-a.coeffs())), 0.0, kExactTol);
  const Eigen::Quaterniond b =
      a * Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0, 1, 1).normalized()));
  EXPECT_NEAR(RotationAngleBetween(a, b), 0.7, 1e-14);
  EXPECT_NEAR(RotationAngleBetween(b, a), 0.7, 1e-14);
  const Eigen::Quaterniond half_turn(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
  EXPECT_NEAR(RotationAngleBetween(Eigen::Quaterniond::Identity(), half_turn), M_PI, 1e-14);
  // Small angles keep full relative precision (atan2 rather than acos).
  const Eigen::Quaterniond tiny(Eigen::AngleAxisd(1e-9, Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(RotationAngleBetween(Eigen::Quaterniond::Identity(), tiny), 1e-9, 1e-22);
}

TEST(LookAtTest, KnownAnswerAlongWorldX) {
  // Looking along world +x with world z up: camera x (right) = world -y, camera y (down) = world
  // -z.
  const Rigid3d world_from_cam =
      LookAt(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(0, 0, 1));
  Eigen::Matrix3d expected;
  expected.col(0) = Eigen::Vector3d(0, -1, 0);
  expected.col(1) = Eigen::Vector3d(0, 0, -1);
  expected.col(2) = Eigen::Vector3d(1, 0, 0);
  EXPECT_LT((world_from_cam.RotationMatrix() - expected).cwiseAbs().maxCoeff(), kExactTol);
}

TEST(LookAtTest, TargetOnOpticalAxisAndUpIsImageUp) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  const PinholeCamera cam(640, 480, 500, 500, 319.5, 239.5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d eye(u(rng), u(rng), u(rng));
    const Eigen::Vector3d target(u(rng), u(rng), u(rng));
    const Eigen::Vector3d up = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const Eigen::Vector3d view = (target - eye).normalized();
    if ((target - eye).norm() < 0.5 || std::abs(view.dot(up)) > 0.9) continue;
    const Rigid3d world_from_cam = LookAt(eye, target, up);
    EXPECT_TRUE(IsRotationMatrix(world_from_cam.RotationMatrix(), 1e-12));
    EXPECT_LT((world_from_cam.translation - eye).norm(), kExactTol * 10);
    const Rigid3d cam_from_world = world_from_cam.Inverse();
    const Eigen::Vector3d target_in_cam = cam_from_world * target;
    EXPECT_NEAR(target_in_cam.x(), 0.0, kComposeTol);
    EXPECT_NEAR(target_in_cam.y(), 0.0, kComposeTol);
    EXPECT_NEAR(target_in_cam.z(), (target - eye).norm(), kComposeTol);
    const Eigen::Vector2d px = cam.Project(target_in_cam);
    EXPECT_NEAR(px.x(), cam.cx(), 1e-9);
    EXPECT_NEAR(px.y(), cam.cy(), 1e-9);
    // A point slightly "up" from the target appears above the principal point (smaller v), with no
    // horizontal offset.
    const Eigen::Vector2d px_up = cam.Project(cam_from_world * (target + 0.01 * up));
    EXPECT_LT(px_up.y(), cam.cy() - 1e-3);
    EXPECT_NEAR(px_up.x(), cam.cx(), 1e-9);
    // The up direction in camera coordinates has negative y and no x component.
    const Eigen::Vector3d up_in_cam = world_from_cam.rotation.conjugate() * up;
    EXPECT_LT(up_in_cam.y(), 0.0);
    EXPECT_NEAR(up_in_cam.x(), 0.0, kComposeTol);
  }
}

TEST(LookAtTest, RightIsImageRight) {
  // Camera at the origin looking along world +y with z up: right = forward x up = (1, 0, 0), so a
  // point displaced along world +x appears right of the principal point.
  const Rigid3d world_from_cam =
      LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 3, 0), Eigen::Vector3d::UnitZ());
  const PinholeCamera cam(640, 480, 500, 500, 320, 240);
  const Eigen::Vector2d px = cam.Project(world_from_cam.Inverse() * Eigen::Vector3d(0.1, 3, 0));
  EXPECT_GT(px.x(), cam.cx());
  EXPECT_NEAR(px.y(), cam.cy(), 1e-9);
}

TEST(LookAtTest, ThrowsOnDegenerateInput) {
  EXPECT_THAT(InputErrorMessage([] {
                LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(0, 0, 1));
              }),
              HasSubstr("parallel"));
  EXPECT_THAT(InputErrorMessage([] {
                LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 2),
                       Eigen::Vector3d(0, 0, -3));
              }),
              HasSubstr("parallel"));
  EXPECT_THAT(InputErrorMessage([] {
                LookAt(Eigen::Vector3d::Ones(), Eigen::Vector3d::Ones(), Eigen::Vector3d(0, 0, 1));
              }),
              HasSubstr("coincide"));
  EXPECT_THAT(InputErrorMessage([] {
                LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero());
              }),
              HasSubstr("zero"));
}

}  // namespace
}  // namespace tp
