#include "local_station/pose_refine.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>

#include "core/check.h"
#include "core/test_support.h"
#include "local_station/four_point_pose.h"
#include "local_station/npoint_pose.h"

namespace tp::station {
namespace {

// Levenberg-Marquardt on exact data converges to rounding level; 1e-9 is the bound.
constexpr double kExactTol = 1e-9;
constexpr double kFocal = 800;

struct Data {
  std::vector<Eigen::Vector3d> X;
  std::vector<Eigen::Vector2d> x;
  Rigid3d truth;
};

// The 0.17 x 0.12 m fiducial rectangle plus optional extra points, seen from `distance`.
Data Target(std::mt19937_64& rng, double distance, double noise_px, int extra_points = 0) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> n(0, noise_px / kFocal);
  Data d;
  const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), 0.2 * u(rng)).normalized();
  d.truth = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.8 * u(rng), axis)) *
                        Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
                    Eigen::Vector3d(0.05 * u(rng), 0.05 * u(rng), distance));
  for (const auto& c : RectangleCorners(0.17, 0.12)) d.X.push_back(c);
  for (int i = 0; i < extra_points; ++i)
    d.X.emplace_back(0.1 * u(rng), 0.08 * u(rng), 0.05 * u(rng));
  for (const auto& X : d.X) {
    const Eigen::Vector3d p = d.truth * X;
    d.x.emplace_back(p.x() / p.z() + n(rng), p.y() / p.z() + n(rng));
  }
  return d;
}

TEST(PoseRefineTest, ConvergesToTheTruthOnExactData) {
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const Data d = Target(rng, 0.5, 0.0, trial % 3);
    const Rigid3d start =
        d.truth *
        Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized())),
                Eigen::Vector3d(0.01, -0.01, 0.02));
    RefineOptions opts;
    opts.pixel_scale = kFocal;
    const RefineResult r = RefinePose(d.X, d.x, start, opts);
    ASSERT_TRUE(r.pose.ok()) << r.pose.reason;
    EXPECT_LT(
        (r.pose.cam_from_object.RotationMatrix() - d.truth.RotationMatrix()).cwiseAbs().maxCoeff(),
        kExactTol);
    EXPECT_LT((r.pose.cam_from_object.translation - d.truth.translation).norm(), kExactTol);
    EXPECT_LT(r.final_rms_px, 1e-7);
    EXPECT_GT(r.initial_rms_px, 1.0);
  }
}

// Both minimise the same reprojection error: Ceres from our four-point start and OpenCV's
// SOLVEPNP_ITERATIVE (Levenberg-Marquardt) land on the same minimum.
TEST(PoseRefineTest, AgreesWithOpenCvIterativeOnNoisyData) {
  std::mt19937_64 rng(6);
  for (int trial = 0; trial < 100; ++trial) {
    const Data d = Target(rng, 0.6, 1.0, 4);
    std::array<Eigen::Vector2d, 4> corners = {d.x[0], d.x[1], d.x[2], d.x[3]};
    FourPointOptions fp;
    fp.side_01_m = 0.17;
    fp.side_12_m = 0.12;
    const RectanglePose init = SolveRectangleLinear(corners, fp);
    ASSERT_TRUE(init.pose.ok()) << init.pose.reason;
    RefineOptions opts;
    opts.pixel_scale = kFocal;
    const RefineResult r = RefinePose(d.X, d.x, init.pose.cam_from_object, opts);
    ASSERT_TRUE(r.pose.ok());
    EXPECT_LE(r.final_rms_px, r.initial_rms_px + 1e-12);

    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t i = 0; i < d.X.size(); ++i) {
      obj.emplace_back(d.X[i].x(), d.X[i].y(), d.X[i].z());
      img.emplace_back(kFocal * d.x[i].x(), kFocal * d.x[i].y());
    }
    const cv::Mat K = (cv::Mat_<double>(3, 3) << kFocal, 0, 0, 0, kFocal, 0, 0, 0, 1);
    const Eigen::AngleAxisd aa(init.pose.cam_from_object.rotation);
    cv::Mat rvec = (cv::Mat_<double>(3, 1) << aa.angle() * aa.axis().x(),
                    aa.angle() * aa.axis().y(), aa.angle() * aa.axis().z());
    cv::Mat tvec =
        (cv::Mat_<double>(3, 1) << init.pose.cam_from_object.translation.x(),
         init.pose.cam_from_object.translation.y(), init.pose.cam_from_object.translation.z());
    cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
    const Eigen::Vector3d t_cv(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
    // Two LM implementations with their own stopping rules: the same minimum to ~1e-6 m.
    EXPECT_LT((r.pose.cam_from_object.translation - t_cv).norm(), 1e-5) << trial;
  }
}

TEST(PoseRefineTest, TemporalCheckResolvesThePlanarFlip) {
  // A small target far away, seen nearly head-on: its flip fits the image almost as well.
  const Rigid3d truth(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.35, Eigen::Vector3d(1, 0.3, 0).normalized())) *
          Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
      Eigen::Vector3d(0.02, -0.01, 1.2));
  std::vector<Eigen::Vector3d> X;
  std::vector<Eigen::Vector2d> x;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0, 0.5 / kFocal);
  for (const auto& c : RectangleCorners(0.17, 0.12)) {
    X.push_back(c);
    const Eigen::Vector3d p = truth * c;
    x.emplace_back(p.x() / p.z() + n(rng), p.y() / p.z() + n(rng));
  }
  const Rigid3d flipped = FlipCandidate(truth);
  EXPECT_GT(RotationAngleBetween(flipped.rotation, truth.rotation), 0.3);
  EXPECT_LT(ReprojectionRms(X, x, flipped, kFocal), 3.0);  // the ambiguity is real
  FlipOptions opts;
  opts.refine.pixel_scale = kFocal;
  opts.ambiguity_ratio = 10;
  // Started from the wrong branch, the previous frame's pose pulls it back to the true one.
  const FlipResult r = ResolvePlanarFlip(X, x, flipped, truth, opts);
  ASSERT_TRUE(r.chosen.pose.ok());
  EXPECT_TRUE(r.ambiguous);
  EXPECT_TRUE(r.flipped);
  // Noise leaves a few degrees of error on a small far target; the wrong branch is much further
  // off.
  const double to_truth =
      RotationAngleBetween(r.chosen.pose.cam_from_object.rotation, truth.rotation);
  EXPECT_LT(to_truth, 0.25 * RotationAngleBetween(flipped.rotation, truth.rotation));
}

TEST(PoseRefineTest, BadInput) {
  std::vector<Eigen::Vector3d> X(4, Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector2d> x(3, Eigen::Vector2d::Zero());
  EXPECT_THROW(RefinePose(X, x, Rigid3d()), InputError);
  EXPECT_THROW(RefinePose({X[0], X[1]}, {x[0], x[1]}, Rigid3d()), InputError);
  Rigid3d bad;
  bad.translation.x() = std::nan("");
  x.push_back(Eigen::Vector2d::Zero());
  EXPECT_EQ(RefinePose(X, x, bad).pose.status, PoseStatus::kInvalidInput);
}

// The pose solvers' options (n-point, four-point, refinement, flip check).
TEST(OptionsCheckTest, PoseOptionsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(NPointOptions().Check());
  EXPECT_NO_THROW(FourPointOptions().Check());
  EXPECT_NO_THROW(RefineOptions().Check());
  EXPECT_NO_THROW(FlipOptions().Check());

  NPointOptions n;
  n.degenerate_tolerance = NAN;
  EXPECT_THAT(InputErrorMessage([&] { n.Check(); }),
              HasSubstr("NPointOptions.degenerate_tolerance"));
  n = {};
  n.collinear_tolerance = -1;
  EXPECT_THAT(InputErrorMessage([&] { n.Check(); }),
              HasSubstr("NPointOptions.collinear_tolerance"));
  n = {};
  n.coincident_tolerance = INFINITY;
  EXPECT_THAT(InputErrorMessage([&] { n.Check(); }),
              HasSubstr("NPointOptions.coincident_tolerance"));
  n = {};
  n.max_refinement_steps = -1;
  EXPECT_THAT(InputErrorMessage([&] { n.Check(); }),
              HasSubstr("NPointOptions.max_refinement_steps = -1"));
  n = {};
  n.max_relative_fit_error = NAN;
  EXPECT_THAT(InputErrorMessage([&] { SolveNPointLinear({}, {}, n); }),
              HasSubstr("NPointOptions.max_relative_fit_error"));

  FourPointOptions f;
  f.side_01_m = -0.2;
  EXPECT_THAT(InputErrorMessage([&] { f.Check(); }),
              HasSubstr("FourPointOptions.side_01_m = -0.2"));
  f = {};
  f.side_12_m = NAN;
  EXPECT_THAT(InputErrorMessage([&] { f.Check(); }), HasSubstr("FourPointOptions.side_12_m"));
  f = {};
  f.max_corner_angle_error_rad = -1;
  const std::array<Eigen::Vector2d, 4> corners = {
      Eigen::Vector2d(-0.1, -0.1), Eigen::Vector2d(0.1, -0.1), Eigen::Vector2d(0.1, 0.1),
      Eigen::Vector2d(-0.1, 0.1)};
  EXPECT_THAT(InputErrorMessage([&] { SolveRectangleLinear(corners, f); }),
              HasSubstr("FourPointOptions.max_corner_angle_error_rad"));
  EXPECT_THAT(InputErrorMessage([&] { SolveRectanglePaper(corners, f); }),
              HasSubstr("FourPointOptions.max_corner_angle_error_rad"));

  RefineOptions r;
  r.pixel_scale = 0;
  EXPECT_THAT(InputErrorMessage([&] { r.Check(); }), HasSubstr("RefineOptions.pixel_scale = 0"));
  r = {};
  r.huber_px = NAN;
  EXPECT_THAT(InputErrorMessage([&] { r.Check(); }), HasSubstr("RefineOptions.huber_px"));
  r = {};
  r.max_iterations = -1;
  EXPECT_THAT(InputErrorMessage([&] { r.Check(); }),
              HasSubstr("RefineOptions.max_iterations = -1"));
  r = {};
  r.function_tolerance = -1;
  EXPECT_THAT(InputErrorMessage([&] { RefinePose({}, {}, Rigid3d(), r); }),
              HasSubstr("RefineOptions.function_tolerance"));

  FlipOptions flip;
  flip.ambiguity_ratio = NAN;
  EXPECT_THAT(InputErrorMessage([&] { flip.Check(); }), HasSubstr("FlipOptions.ambiguity_ratio"));
  flip = {};
  flip.refine.pixel_scale = -1;
  EXPECT_THAT(InputErrorMessage([&] { ResolvePlanarFlip({}, {}, Rigid3d(), std::nullopt, flip); }),
              HasSubstr("RefineOptions.pixel_scale = -1"));
}

}  // namespace
}  // namespace tp::station
