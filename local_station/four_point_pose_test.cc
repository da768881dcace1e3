#include "local_station/four_point_pose.h"

#include <gtest/gtest.h>

#include <random>

namespace tp::station {
namespace {

// Exact data through a 3x3 solve (or a remainder sequence) on O(1) numbers: the 1e-9 bound
// holds with margin for targets 0.2-2 m away.
constexpr double kExactTol = 1e-9;

struct Case {
  Rigid3d cam_from_object;
  double w, h;
  std::array<Eigen::Vector2d, 4> normalized;
};

// A random rectangle 5-40 cm wide, 0.25-1.5 m in front of the camera, its marked face towards the
// camera, tilted up to 60 degrees, projecting inside a 90 degree field of view.
Case RandomCase(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1), size(0.05, 0.4), depth(0.25, 1.5);
  for (;;) {
    Case c;
    c.w = size(rng);
    c.h = size(rng);
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), 0.3 * u(rng)).normalized();
    const double tilt = 60.0 * M_PI / 180 * std::fabs(u(rng));
    // Object z towards the camera: start from a rotation of pi about x, then tilt and spin.
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(tilt, axis)) *
        Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())) *
        Eigen::Quaterniond(Eigen::AngleAxisd(M_PI * u(rng), Eigen::Vector3d::UnitZ()));
    const double z = depth(rng);
    c.cam_from_object = Rigid3d(q, Eigen::Vector3d(0.3 * z * u(rng), 0.3 * z * u(rng), z));
    bool ok = true;
    const auto corners = RectangleCorners(c.w, c.h);
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d p = c.cam_from_object * corners[i];
      if (p.z() < 0.05 || std::fabs(p.x() / p.z()) > 1 || std::fabs(p.y() / p.z()) > 1) ok = false;
      c.normalized[i] = p.head<2>() / p.z();
    }
    if (ok) return c;
  }
}

void ExpectPoseNear(const Rigid3d& a, const Rigid3d& b, double tol, const std::string& what) {
  EXPECT_LT((a.RotationMatrix() - b.RotationMatrix()).cwiseAbs().maxCoeff(), tol) << what;
  EXPECT_LT((a.translation - b.translation).norm(), tol) << what;
}

TEST(FourPointPoseTest, BothSolversRecoverExactPosesWithKnownSize) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 500; ++trial) {
    const Case c = RandomCase(rng);
    FourPointOptions opts;
    opts.side_01_m = c.w;
    opts.side_12_m = c.h;
    const RectanglePose lin = SolveRectangleLinear(c.normalized, opts);
    ASSERT_TRUE(lin.pose.ok()) << trial << ": " << lin.pose.reason;
    ExpectPoseNear(lin.pose.cam_from_object, c.cam_from_object, kExactTol,
                   "linear, trial " + std::to_string(trial));
    EXPECT_NEAR(lin.side_01, c.w, kExactTol);
    EXPECT_NEAR(lin.side_12, c.h, kExactTol);
    EXPECT_LT(lin.max_corner_angle_error_rad, 1e-9);
    const RectanglePose paper = SolveRectanglePaper(c.normalized, opts);
    ASSERT_TRUE(paper.pose.ok()) << trial << ": " << paper.pose.reason;
    ExpectPoseNear(paper.pose.cam_from_object, c.cam_from_object, kExactTol,
                   "paper, trial " + std::to_string(trial));
  }
}

TEST(FourPointPoseTest, UnknownSizeGivesOrientationAndShapeWithUnitFirstRay) {
  std::mt19937_64 rng(12);
  for (int trial = 0; trial < 200; ++trial) {
    const Case c = RandomCase(rng);
    for (const RectanglePose& r :
         {SolveRectangleLinear(c.normalized), SolveRectanglePaper(c.normalized)}) {
      ASSERT_TRUE(r.pose.ok()) << r.pose.reason;
      EXPECT_LT((r.pose.cam_from_object.RotationMatrix() - c.cam_from_object.RotationMatrix())
                    .cwiseAbs()
                    .maxCoeff(),
                kExactTol);
      // Scale-free: the first corner is at unit distance, and the aspect ratio is exact.
      EXPECT_NEAR(r.pose.points_in_cam[0].norm(), 1.0, kExactTol);
      EXPECT_NEAR(r.side_01 / r.side_12, c.w / c.h, kExactTol);
      const double scale = (c.cam_from_object * RectangleCorners(c.w, c.h)[0]).norm();
      EXPECT_LT((r.pose.cam_from_object.translation * scale - c.cam_from_object.translation).norm(),
                kExactTol);
    }
  }
}

// Symmetric views make coefficients of the quartics vanish (the paper's degenerate leading
// coefficients): a fronto-parallel square on the optical axis, and one rotated about the axis.
TEST(FourPointPoseTest, PaperSolverHandlesVanishingLeadingCoefficients) {
  for (double spin : {0.0, M_PI / 4, M_PI / 2}) {
    for (double w : {0.2, 0.3}) {
      const Rigid3d cam_from_object(
          Eigen::Quaterniond(Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ())) *
              Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
          Eigen::Vector3d(0, 0, 0.5));
      std::array<Eigen::Vector2d, 4> n;
      const auto corners = RectangleCorners(w, 0.2);
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector3d p = cam_from_object * corners[i];
        n[i] = p.head<2>() / p.z();
      }
      FourPointOptions opts;
      opts.side_01_m = w;
      opts.side_12_m = 0.2;
      for (const RectanglePose& r : {SolveRectangleLinear(n, opts), SolveRectanglePaper(n, opts)}) {
        ASSERT_TRUE(r.pose.ok()) << "spin " << spin << " w " << w << ": " << r.pose.reason;
        ExpectPoseNear(r.pose.cam_from_object, cam_from_object, kExactTol, "symmetric view");
      }
    }
  }
}

TEST(FourPointPoseTest, BadInputGivesNoPose) {
  std::array<Eigen::Vector2d, 4> good = {Eigen::Vector2d(-0.1, -0.1), Eigen::Vector2d(0.1, -0.1),
                                         Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(-0.1, 0.1)};
  for (auto solve : {&SolveRectangleLinear, &SolveRectanglePaper}) {
    EXPECT_TRUE(solve(good, {}).pose.ok());
    auto nan = good;
    nan[2].x() = std::nan("");
    EXPECT_EQ(solve(nan, {}).pose.status, PoseStatus::kInvalidInput);
    auto collinear = good;
    collinear[1] = Eigen::Vector2d(0.0, -0.1);  // corners 0, 1, 2 all on the line y = -0.1
    collinear[2] = Eigen::Vector2d(0.1, -0.1);
    EXPECT_EQ(solve(collinear, {}).pose.status, PoseStatus::kDegenerate);
    auto coincident = good;
    coincident[1] = coincident[0];
    EXPECT_NE(solve(coincident, {}).pose.status, PoseStatus::kOk);
    // A bow-tie (corners 2 and 3 swapped) is no rectangle seen from the front.
    auto bowtie = good;
    std::swap(bowtie[2], bowtie[3]);
    EXPECT_NE(solve(bowtie, {}).pose.status, PoseStatus::kOk);
  }
  // A symmetric trapezoid is the image of a tilted rectangle (accepted); a skewed parallelogram in
  // the image is a fronto-parallel parallelogram with 63 and 117 degree corners: no rectangle.
  std::array<Eigen::Vector2d, 4> trapezoid = {Eigen::Vector2d(-0.2, 0.1), Eigen::Vector2d(0.2, 0.1),
                                              Eigen::Vector2d(0.1, -0.1),
                                              Eigen::Vector2d(-0.1, -0.1)};
  EXPECT_TRUE(SolveRectangleLinear(trapezoid).pose.ok());
  std::array<Eigen::Vector2d, 4> skewed = {Eigen::Vector2d(-0.1, -0.1), Eigen::Vector2d(0.1, -0.1),
                                           Eigen::Vector2d(0.2, 0.1), Eigen::Vector2d(0.0, 0.1)};
  const RectanglePose lin = SolveRectangleLinear(skewed);
  EXPECT_EQ(lin.pose.status, PoseStatus::kNotARectangle);
  EXPECT_NEAR(lin.max_corner_angle_error_rad, M_PI / 2 - std::atan2(0.2, 0.1), 1e-9);
  // The paper's form imposes right angles at corners 0 and 1, so the error shows at 2 and 3.
  EXPECT_EQ(SolveRectanglePaper(skewed).pose.status, PoseStatus::kNotARectangle);
}

TEST(FourPointPoseTest, CornersFollowTheObjectFrameConvention) {
  const auto c = RectangleCorners(0.2, 0.1);
  EXPECT_EQ(c[0], Eigen::Vector3d(-0.1, -0.05, 0));
  EXPECT_EQ(c[2], Eigen::Vector3d(0.1, 0.05, 0));
  // x along 0 -> 1, y along 1 -> 2.
  EXPECT_GT((c[1] - c[0]).x(), 0);
  EXPECT_GT((c[2] - c[1]).y(), 0);
}

}  // namespace
}  // namespace tp::station
