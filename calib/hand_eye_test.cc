#include "calib/hand_eye.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>

#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::HasSubstr;

constexpr double kExactTol = 1e-9;  // closed form + Gauss-Newton on exact data

Rigid3d Random(std::mt19937_64& rng, double angle, double dist) {
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle * u(rng), axis)),
                 dist * Eigen::Vector3d(u(rng), u(rng), u(rng)));
}

struct Data {
  Rigid3d X, Y;  // tool_from_fiducials, cam_from_robot
  std::vector<Rigid3d> B, C;
};

Data Make(std::mt19937_64& rng, int n, double rot_noise_rad, double trans_noise_m) {
  Data d;
  d.X = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())),
                Eigen::Vector3d(0.02, -0.01, 0.04));
  d.Y =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.2, 1, 0.1).normalized())),
              Eigen::Vector3d(0.1, 0.3, 1.2));
  std::normal_distribution<double> nr(0, rot_noise_rad), nt(0, trans_noise_m);
  for (int i = 0; i < n; ++i) {
    const Rigid3d B(Random(rng, 0.6, 0.1).rotation,
                    Eigen::Vector3d(0.5, 0, 0.3) + Random(rng, 0, 0.15).translation);
    Rigid3d C = d.Y * B * d.X;
    const Eigen::Vector3d w(nr(rng), nr(rng), nr(rng));
    if (w.norm() > 0)
      C.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized())) * C.rotation;
    C.translation += Eigen::Vector3d(nt(rng), nt(rng), nt(rng));
    d.B.push_back(B);
    d.C.push_back(C);
  }
  return d;
}

Rigid3d OpenCvToolFromFiducials(const Data& d, cv::HandEyeCalibrationMethod method) {
  return HandEyeOpenCv(d.B, d.C, method);
}

TEST(HandEyeTest, ExactDataGivesTheTruth) {
  std::mt19937_64 rng(1);
  const Data d = Make(rng, 12, 0, 0);
  const HandEyeResult r = CalibrateHandEye(d.B, d.C);
  EXPECT_LT((r.tool_from_fiducials.ToMatrix4() - d.X.ToMatrix4()).cwiseAbs().maxCoeff(), kExactTol);
  EXPECT_LT((r.cam_from_robot.ToMatrix4() - d.Y.ToMatrix4()).cwiseAbs().maxCoeff(), kExactTol);
  EXPECT_LT((r.closed_form_tool_from_fiducials.ToMatrix4() - d.X.ToMatrix4()).cwiseAbs().maxCoeff(),
            kExactTol);
  // OpenCV (Park) on the same data agrees.
  const Rigid3d cv_x = OpenCvToolFromFiducials(d, cv::CALIB_HAND_EYE_PARK);
  EXPECT_LT((cv_x.ToMatrix4() - d.X.ToMatrix4()).cwiseAbs().maxCoeff(), 1e-6);
}

// With 0.2 deg and 0.5 mm of camera-pose noise over 20 poses, the joint refinement is at least as
// accurate as OpenCV's solvers on the same data (median over 30 trials).
TEST(HandEyeTest, NoisyDataAtLeastAsGoodAsOpenCv) {
  std::mt19937_64 rng(2);
  std::vector<double> ours, tsai, park, daniilidis;
  for (int trial = 0; trial < 30; ++trial) {
    const Data d = Make(rng, 20, 0.2 * M_PI / 180, 0.0005);
    const HandEyeResult r = CalibrateHandEye(d.B, d.C);
    ours.push_back((r.tool_from_fiducials.translation - d.X.translation).norm());
    tsai.push_back(
        (OpenCvToolFromFiducials(d, cv::CALIB_HAND_EYE_TSAI).translation - d.X.translation).norm());
    park.push_back(
        (OpenCvToolFromFiducials(d, cv::CALIB_HAND_EYE_PARK).translation - d.X.translation).norm());
    daniilidis.push_back(
        (OpenCvToolFromFiducials(d, cv::CALIB_HAND_EYE_DANIILIDIS).translation - d.X.translation)
            .norm());
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf(
      "hand-eye translation error, median of 30: ours %.3f mm, OpenCV Tsai %.3f, Park %.3f, "
      "Daniilidis %.3f mm\n",
      1e3 * median(ours), 1e3 * median(tsai), 1e3 * median(park), 1e3 * median(daniilidis));
  EXPECT_LT(median(ours), 2e-3);  // a few mm at most for this noise
  EXPECT_LE(median(ours), 1.05 * std::min({median(tsai), median(park), median(daniilidis)}));
}

TEST(HandEyeTest, BadInput) {
  std::mt19937_64 rng(3);
  const Data d = Make(rng, 5, 0, 0);
  EXPECT_THAT(InputErrorMessage([&] {
                CalibrateHandEye({d.B[0], d.B[1]}, {d.C[0], d.C[1]});
              }),
              HasSubstr("at least 3"));
  EXPECT_THAT(InputErrorMessage([&] { CalibrateHandEye(d.B, {d.C[0]}); }),
              HasSubstr("5 arm poses but 1 camera poses"));
  // All rotations about one axis: degenerate.
  Data planar;
  planar.X = d.X;
  planar.Y = d.Y;
  for (int i = 0; i < 6; ++i) {
    const Rigid3d B(Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitZ())),
                    Eigen::Vector3d(0.1 * i, 0, 0));
    planar.B.push_back(B);
    planar.C.push_back(planar.Y * B * planar.X);
  }
  EXPECT_THAT(InputErrorMessage([&] { CalibrateHandEye(planar.B, planar.C); }),
              HasSubstr("fewer than two axes"));
  auto nan = d.C;
  nan[2].translation.x() = std::nan("");
  EXPECT_THAT(InputErrorMessage([&] { CalibrateHandEye(d.B, nan); }),
              HasSubstr("pose pair 2 is not finite"));
}

}  // namespace
}  // namespace tp
