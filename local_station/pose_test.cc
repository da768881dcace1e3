#include "local_station/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iterator>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace tp::station {
namespace {

// A 3x3 SVD and a few products on O(1) coordinates: a few ulps of 1, with margin.
constexpr double kRoundOffTol = 1e-12;

Rigid3d RandomRigid(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Rigid3d(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)),
                 Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

std::vector<Eigen::Vector3d> RandomPoints(int count, std::mt19937_64& rng, bool planar = false) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> p;
  p.reserve(count);
  for (int i = 0; i < count; ++i) p.emplace_back(u(rng), u(rng), planar ? 0.0 : u(rng));
  return p;
}

std::vector<Eigen::Vector3d> Transform(const Rigid3d& a_from_b,
                                       const std::vector<Eigen::Vector3d>& b) {
  std::vector<Eigen::Vector3d> a;
  a.reserve(b.size());
  for (const auto& p : b) a.push_back(a_from_b * p);
  return a;
}

double Cost(const Rigid3d& a_from_b, const std::vector<Eigen::Vector3d>& a,
            const std::vector<Eigen::Vector3d>& b) {
  double c = 0;
  for (size_t i = 0; i < a.size(); ++i) c += (a[i] - a_from_b * b[i]).squaredNorm();
  return c;
}

void ExpectSameTransform(const Rigid3d& got, const Rigid3d& expected, double tol) {
  EXPECT_LT(RotationAngleBetween(got.rotation, expected.rotation), tol);
  EXPECT_LT((got.translation - expected.translation).norm(), tol);
}

TEST(AbsoluteOrientation, KnownAnswerRandomPoses) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Rigid3d truth = RandomRigid(rng);
    const auto b = RandomPoints(3 + trial, rng);
    Rigid3d got;
    ASSERT_TRUE(AbsoluteOrientation(Transform(truth, b), b, &got));
    ExpectSameTransform(got, truth, kRoundOffTol);
    EXPECT_TRUE(IsRotationMatrix(got.RotationMatrix(), kRoundOffTol));
  }
}

TEST(AbsoluteOrientation, ThreePointsAreEnough) {
  const Rigid3d truth(
      Eigen::Quaterniond(Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -1, 2).normalized())),
      Eigen::Vector3d(0.5, -1, 2));
  const std::vector<Eigen::Vector3d> b = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  Rigid3d got;
  ASSERT_TRUE(AbsoluteOrientation(Transform(truth, b), b, &got));
  ExpectSameTransform(got, truth, kRoundOffTol);
}

TEST(AbsoluteOrientation, CoplanarPointsGiveAProperRotation) {
  // The reflection case of Umeyama (1991): for coplanar points the cross-covariance has rank 2 and
  // the SVD alone may return the mirror image (det -1) that fits equally well; the fix must pick
  // the proper rotation, which here is the exact answer.
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const Rigid3d truth = RandomRigid(rng);
    const auto b = RandomPoints(4 + trial % 5, rng, /*planar=*/true);
    Rigid3d got;
    ASSERT_TRUE(AbsoluteOrientation(Transform(truth, b), b, &got));
    EXPECT_GT(got.RotationMatrix().determinant(), 0);
    ExpectSameTransform(got, truth, kRoundOffTol);
  }
}

TEST(AbsoluteOrientation, MirroredPointsGiveTheBestProperRotation) {
  // a = R0 * diag(1, 1, -1) * b with b spread most along x, least along z: no rotation maps b onto
  // a; the best proper rotation flips the axis of least spread, i.e. it is R0 itself (Umeyama's
  // reflection fix), and the unfixed SVD answer R0 * diag(1, 1, -1) is a reflection.
  const Eigen::Matrix3d R0 =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, -0.4).normalized()).toRotationMatrix();
  const Eigen::Vector3d t0(1, 2, 3);
  // Sign-symmetric set: its scatter matrix is exactly diag(...) with x > y > z spread.
  std::vector<Eigen::Vector3d> b = {{3, 0, 0},  {-3, 0, 0},  {0, 2, 0},
                                    {0, -2, 0}, {0, 0, 0.5}, {0, 0, -0.5}};
  for (const double sx : {-1.0, 1.0}) {
    for (const double sy : {-1.0, 1.0}) {
      for (const double sz : {-1.0, 1.0}) b.emplace_back(1.5 * sx, 1.0 * sy, 0.2 * sz);
    }
  }
  for (auto& p : b) p += Eigen::Vector3d(0.3, -0.2, 0.1);  // off-origin centroid
  std::vector<Eigen::Vector3d> a;
  a.reserve(b.size());
  for (const auto& p : b) a.push_back(R0 * Eigen::Vector3d(p.x(), p.y(), -p.z()) + t0);
  Rigid3d got;
  ASSERT_TRUE(AbsoluteOrientation(a, b, &got));
  EXPECT_TRUE(IsRotationMatrix(got.RotationMatrix(), kRoundOffTol));
  // Centroid-to-centroid translation with the best rotation: t = mean(a) - R mean(b).
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= a.size();
  mb /= b.size();
  ExpectSameTransform(got, Rigid3d(R0, Eigen::Vector3d(ma - R0 * mb)), kRoundOffTol);
}

TEST(AbsoluteOrientation, NoisyDataIsALeastSquaresMinimum) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0.0, 0.05);
  const Rigid3d truth = RandomRigid(rng);
  const auto b = RandomPoints(25, rng);
  auto a = Transform(truth, b);
  for (auto& p : a) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  Rigid3d got;
  ASSERT_TRUE(AbsoluteOrientation(a, b, &got));
  const double best = Cost(got, a, b);
  // Small rotations and translations in every direction must not lower the cost.
  constexpr double kStep = 1e-4;
  for (int axis = 0; axis < 3; ++axis) {
    for (const double sign : {-1.0, 1.0}) {
      const Eigen::Vector3d dir = sign * Eigen::Vector3d::Unit(axis);
      Rigid3d rotated = got;
      rotated.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(kStep, dir)) * got.rotation;
      rotated.translation = got.translation;
      EXPECT_GE(Cost(rotated, a, b), best);
      Rigid3d shifted = got;
      shifted.translation += kStep * dir;
      EXPECT_GE(Cost(shifted, a, b), best);
    }
  }
}

TEST(AbsoluteOrientation, RejectsDegenerateInput) {
  Rigid3d out;
  const Rigid3d truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  // Fewer than three points.
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(AbsoluteOrientation(Transform(truth, two), two, &out));
  EXPECT_FALSE(AbsoluteOrientation({}, {}, &out));
  // Collinear points: the rotation about the line is free.
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {-3, -3, -3}};
  EXPECT_FALSE(AbsoluteOrientation(Transform(truth, line), line, &out));
  // All points coincide.
  const std::vector<Eigen::Vector3d> same(4, Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(AbsoluteOrientation(same, same, &out));
  // Sizes differ.
  const std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_FALSE(AbsoluteOrientation(Transform(truth, three), two, &out));
  // Non-finite coordinates.
  auto bad = three;
  bad[1].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(AbsoluteOrientation(Transform(truth, three), bad, &out));
  bad[1].y() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(AbsoluteOrientation(bad, three, &out));
  // No output.
  EXPECT_FALSE(AbsoluteOrientation(Transform(truth, three), three, nullptr));
}

TEST(PoseStatusName, EveryStatusHasADistinctName) {
  const PoseStatus all[] = {
      PoseStatus::kOk,         PoseStatus::kTooFewPoints,  PoseStatus::kInvalidInput,
      PoseStatus::kDegenerate, PoseStatus::kNotARectangle, PoseStatus::kNoSolution};
  std::set<std::string> names;
  for (const PoseStatus s : all) {
    const std::string name = PoseStatusName(s);
    EXPECT_FALSE(name.empty());
    names.insert(name);
  }
  EXPECT_EQ(names.size(), std::size(all));
  EXPECT_STREQ(PoseStatusName(PoseStatus::kOk), "ok");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kTooFewPoints), "too_few_points");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kInvalidInput), "invalid_input");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kDegenerate), "degenerate");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kNotARectangle), "not_a_rectangle");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kNoSolution), "no_solution");
  EXPECT_STREQ(PoseStatusName(static_cast<PoseStatus>(99)), "unknown");
}

}  // namespace
}  // namespace tp::station
