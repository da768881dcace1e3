#include "calib/camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// Our Project vs cv::projectPoints: same double-precision formula evaluated in a different order;
// rounding is ~1e-16 relative on pixel values ~1e3, so 1e-9 px leaves a wide margin.
constexpr double kOpenCvPixelTol = 1e-9;
// Distort(Undistort(x)) in normalised coordinates (|x| < ~1.5): Newton converges to rounding level.
constexpr double kRoundTripNormTol = 1e-12;
// Newton's iterate stops at rounding level: residual a few ulps of O(1) values.
constexpr double kNewtonResidualTol = 1e-15;
// Central differences with h = 1e-6 * depth: truncation O(h^2 f''') plus rounding O(eps f / h),
// both ~1e-8 relative to Jacobian entries of ~fx/Z.
constexpr double kJacobianRelTol = 1e-6;
// Hand-derived answers: a few flops on O(1) and O(1e3) values.
constexpr double kKnownAnswerTol = 1e-12;
constexpr int kNumCameras = 10;
constexpr int kPointsPerCamera = 2000;

// A realistic random camera: 4:3 image, focal 0.8-1.4 x width, principal point near the centre,
// |k1| < 0.3, |k2| < 0.1, |k3| < 0.02, |p| < 3e-3. Rejects draws whose radial map r -> r*radial(r)
// is not clearly monotonic (derivative < 0.3) out to 1.6 x the undistorted image corner, so the
// model is invertible over the whole image (and OpenCV's fixed-point iteration converges).
PinholeCamera RandomCamera(std::mt19937_64& rng) {
  std::uniform_int_distribution<int> width_dist(4, 12);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> focal_ratio(0.8, 1.4);
  for (;;) {
    const int width = 160 * width_dist(rng);
    const int height = width * 3 / 4;
    const double fx = focal_ratio(rng) * width;
    const double fy = fx * (1.0 + 0.01 * unit(rng));
    const double cx = (width - 1) / 2.0 + 0.03 * width * unit(rng);
    const double cy = (height - 1) / 2.0 + 0.03 * height * unit(rng);
    Distortion d;
    d.k1 = 0.3 * unit(rng);
    d.k2 = 0.1 * unit(rng);
    d.p1 = 3e-3 * unit(rng);
    d.p2 = 3e-3 * unit(rng);
    d.k3 = 0.02 * unit(rng);
    const double corner_x = std::max(cx, width - cx) / fx;
    const double corner_y = std::max(cy, height - cy) / fy;
    const double r2_max = 1.6 * 1.6 * (corner_x * corner_x + corner_y * corner_y);
    bool monotonic = true;
    for (int i = 0; i <= 100; ++i) {
      const double r2 = r2_max * i / 100.0;
      const double slope = 1 + 3 * d.k1 * r2 + 5 * d.k2 * r2 * r2 + 7 * d.k3 * r2 * r2 * r2;
      if (slope < 0.3) monotonic = false;
    }
    if (monotonic) return PinholeCamera(width, height, fx, fy, cx, cy, d, "random camera");
  }
}

std::string FormatSci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

cv::Mat CvK(const PinholeCamera& cam) {
  return (cv::Mat_<double>(3, 3) << cam.fx(), 0, cam.cx(), 0, cam.fy(), cam.cy(), 0, 0, 1);
}

cv::Mat CvD(const PinholeCamera& cam) {
  const Distortion& d = cam.distortion();
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

// Many iterations and a tiny epsilon: OpenCV's default (5 iterations) is far from converged.
const cv::TermCriteria kCvUndistortCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200,
                                            1e-16);

// Random points in front of the camera whose ideal (pinhole) projection lies in the image.
std::vector<Eigen::Vector3d> RandomPointsInView(const PinholeCamera& cam, std::mt19937_64& rng,
                                                int n) {
  std::uniform_real_distribution<double> u(-0.5, cam.width() - 0.5);
  std::uniform_real_distribution<double> v(-0.5, cam.height() - 0.5);
  std::uniform_real_distribution<double> depth(0.2, 20.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) {
    const double z = depth(rng);
    pts.emplace_back((u(rng) - cam.cx()) / cam.fx() * z, (v(rng) - cam.cy()) / cam.fy() * z, z);
  }
  return pts;
}

std::vector<Eigen::Vector2d> RandomPixels(const PinholeCamera& cam, std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> u(-0.5, cam.width() - 0.5);
  std::uniform_real_distribution<double> v(-0.5, cam.height() - 0.5);
  std::vector<Eigen::Vector2d> px;
  px.reserve(n);
  for (int i = 0; i < n; ++i) px.emplace_back(u(rng), v(rng));
  return px;
}

TEST(PinholeCameraTest, Accessors) {
  const Distortion d{0.1, -0.05, 0.001, -0.002, 0.01};
  const PinholeCamera cam(640, 480, 500, 510, 320.5, 240.25, d, "cam");
  EXPECT_EQ(cam.width(), 640);
  EXPECT_EQ(cam.height(), 480);
  EXPECT_EQ(cam.fx(), 500);
  EXPECT_EQ(cam.fy(), 510);
  EXPECT_EQ(cam.cx(), 320.5);
  EXPECT_EQ(cam.cy(), 240.25);
  EXPECT_EQ(cam.distortion().ToArray(), d.ToArray());
  Eigen::Matrix3d K;
  K << 500, 0, 320.5, 0, 510, 240.25, 0, 0, 1;
  EXPECT_EQ(cam.K(), K);
}

TEST(PinholeCameraTest, ConstructorValidation) {
  EXPECT_EQ(InputErrorMessage([] { PinholeCamera(640, 480, -1, 500, 320, 240, {}, "cam3"); }),
            "cam3: fx must be positive, got -1");
  EXPECT_THAT(InputErrorMessage([] { PinholeCamera(640, 480, 500, 0, 320, 240, {}, "cam3"); }),
              AllOf(HasSubstr("cam3"), HasSubstr("fy must be positive, got 0")));
  EXPECT_THAT(InputErrorMessage([] { PinholeCamera(640, 480, NAN, 500, 320, 240, {}, "cam3"); }),
              AllOf(HasSubstr("cam3"), HasSubstr("fx must be positive")));
  EXPECT_THAT(
      InputErrorMessage([] { PinholeCamera(640, 480, INFINITY, 500, 320, 240, {}, "cam3"); }),
      HasSubstr("fx must be positive"));
  EXPECT_THAT(InputErrorMessage([] { PinholeCamera(0, 480, 500, 500, 320, 240, {}, "cam3"); }),
              AllOf(HasSubstr("cam3"), HasSubstr("image_width must be positive, got 0")));
  EXPECT_THAT(InputErrorMessage([] { PinholeCamera(640, -2, 500, 500, 320, 240, {}, "cam3"); }),
              AllOf(HasSubstr("cam3"), HasSubstr("image_height must be positive, got -2")));
  EXPECT_THAT(InputErrorMessage([] { PinholeCamera(640, 480, 500, 500, NAN, 240, {}, "cam3"); }),
              AllOf(HasSubstr("cam3"), HasSubstr("cx must be finite")));
  EXPECT_THAT(
      InputErrorMessage([] { PinholeCamera(640, 480, 500, 500, 320, INFINITY, {}, "cam3"); }),
      AllOf(HasSubstr("cam3"), HasSubstr("cy must be finite")));
  EXPECT_THAT(InputErrorMessage([] {
                PinholeCamera(640, 480, 500, 500, 320, 240, Distortion{0, 0, 0, NAN, 0}, "cam3");
              }),
              AllOf(HasSubstr("cam3"), HasSubstr("p2 must be finite")));
  EXPECT_THAT(InputErrorMessage([] { PinholeCamera(640, 480, -1, 500, 320, 240); }),
              HasSubstr("camera: fx"));
}

TEST(PinholeCameraTest, ZeroDistortionKnownAnswer) {
  const PinholeCamera cam(640, 480, 500, 520, 320, 240);
  // x = 0.1/2 = 0.05, y = -0.2/2 = -0.1 -> u = 500*0.05 + 320 = 345, v = 520*(-0.1) + 240 = 188.
  const Eigen::Vector2d px = cam.Project(Eigen::Vector3d(0.1, -0.2, 2));
  EXPECT_NEAR(px.x(), 345.0, kKnownAnswerTol);
  EXPECT_NEAR(px.y(), 188.0, kKnownAnswerTol);
  // The principal point is the optical axis.
  EXPECT_EQ(cam.Project(Eigen::Vector3d(0, 0, 3)), Eigen::Vector2d(320, 240));
  // Unproject is exact inverse without distortion.
  const Eigen::Vector3d ray = cam.Unproject(Eigen::Vector2d(345, 188));
  EXPECT_NEAR(ray.x(), 0.05, kKnownAnswerTol);
  EXPECT_NEAR(ray.y(), -0.1, kKnownAnswerTol);
  EXPECT_EQ(ray.z(), 1.0);
  EXPECT_EQ(cam.UndistortPixel(Eigen::Vector2d(12.25, 400.5)), Eigen::Vector2d(12.25, 400.5));
  const Eigen::Vector3d p = cam.UnprojectDepth(Eigen::Vector2d(345, 188), 2.0);
  EXPECT_LT((p - Eigen::Vector3d(0.1, -0.2, 2)).norm(), kKnownAnswerTol);
}

TEST(PinholeCameraTest, DistortKnownAnswers) {
  // Radial only: x = 0.1, y = 0.2, r2 = 0.05, radial = 1 + 0.1*0.05 + 0.01*0.0025 + 0.001*0.000125
  //   = 1.005025125 -> xd = 0.1005025125, yd = 0.201005025.
  const PinholeCamera radial(640, 480, 500, 500, 320, 240, Distortion{0.1, 0.01, 0, 0, 0.001});
  const Eigen::Vector2d a = radial.Distort(Eigen::Vector2d(0.1, 0.2));
  EXPECT_NEAR(a.x(), 0.1005025125, kKnownAnswerTol);
  EXPECT_NEAR(a.y(), 0.201005025, kKnownAnswerTol);
  // Tangential only, p1 = 0.01: xd = x + 2 p1 x y = 0.1004, yd = y + p1 (r2 + 2 y^2) = 0.2013.
  const PinholeCamera tan1(640, 480, 500, 500, 320, 240, Distortion{0, 0, 0.01, 0, 0});
  const Eigen::Vector2d b = tan1.Distort(Eigen::Vector2d(0.1, 0.2));
  EXPECT_NEAR(b.x(), 0.1004, kKnownAnswerTol);
  EXPECT_NEAR(b.y(), 0.2013, kKnownAnswerTol);
  // p2 = 0.01: xd = x + p2 (r2 + 2 x^2) = 0.1007, yd = y + 2 p2 x y = 0.2004.
  const PinholeCamera tan2(640, 480, 500, 500, 320, 240, Distortion{0, 0, 0, 0.01, 0});
  const Eigen::Vector2d c = tan2.Distort(Eigen::Vector2d(0.1, 0.2));
  EXPECT_NEAR(c.x(), 0.1007, kKnownAnswerTol);
  EXPECT_NEAR(c.y(), 0.2004, kKnownAnswerTol);
  // Pixel: u = 500 * 0.1007 + 320 = 370.35 for p = (0.2, 0.4, 2).
  EXPECT_NEAR(tan2.Project(Eigen::Vector3d(0.2, 0.4, 2)).x(), 370.35, kKnownAnswerTol);
}

TEST(PinholeCameraTest, ProjectMatchesOpenCv) {
  std::mt19937_64 rng(20240601);
  double worst = 0;
  for (int c = 0; c < kNumCameras; ++c) {
    const PinholeCamera cam = RandomCamera(rng);
    const std::vector<Eigen::Vector3d> pts = RandomPointsInView(cam, rng, kPointsPerCamera);
    std::vector<cv::Point3d> cv_pts;
    cv_pts.reserve(pts.size());
    for (const auto& p : pts) cv_pts.emplace_back(p.x(), p.y(), p.z());
    std::vector<cv::Point2d> cv_px;
    cv::projectPoints(cv_pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), CvK(cam), CvD(cam), cv_px);
    ASSERT_EQ(cv_px.size(), pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector2d px = cam.Project(pts[i]);
      const double err = (px - Eigen::Vector2d(cv_px[i].x, cv_px[i].y)).norm();
      worst = std::max(worst, err);
      ASSERT_LT(err, kOpenCvPixelTol)
          << "camera " << c << " point " << i << " " << pts[i].transpose();
    }
  }
  RecordProperty("worst_project_error_px", FormatSci(worst));
}

TEST(PinholeCameraTest, UndistortMatchesOpenCv) {
  std::mt19937_64 rng(777);
  double worst = 0;
  double max_shift =
      0;  // largest distortion correction seen, to show the test exercises distortion
  for (int c = 0; c < kNumCameras; ++c) {
    const PinholeCamera cam = RandomCamera(rng);
    const std::vector<Eigen::Vector2d> px = RandomPixels(cam, rng, kPointsPerCamera);
    std::vector<cv::Point2d> cv_src;
    cv_src.reserve(px.size());
    for (const auto& p : px) cv_src.emplace_back(p.x(), p.y());
    std::vector<cv::Point2d> cv_norm, cv_pix;
    cv::undistortPoints(cv_src, cv_norm, CvK(cam), CvD(cam), cv::noArray(), cv::noArray(),
                        kCvUndistortCriteria);
    cv::undistortPoints(cv_src, cv_pix, CvK(cam), CvD(cam), cv::noArray(), CvK(cam),
                        kCvUndistortCriteria);
    ASSERT_EQ(cv_norm.size(), px.size());
    ASSERT_EQ(cv_pix.size(), px.size());
    for (size_t i = 0; i < px.size(); ++i) {
      const Eigen::Vector3d ray = cam.Unproject(px[i]);
      EXPECT_EQ(ray.z(), 1.0);
      // Normalised coordinates compared in pixel units.
      ASSERT_NEAR(ray.x() * cam.fx(), cv_norm[i].x * cam.fx(), kOpenCvPixelTol)
          << "camera " << c << " pixel " << i;
      ASSERT_NEAR(ray.y() * cam.fy(), cv_norm[i].y * cam.fy(), kOpenCvPixelTol)
          << "camera " << c << " pixel " << i;
      const Eigen::Vector2d ideal = cam.UndistortPixel(px[i]);
      worst = std::max(worst, (ideal - Eigen::Vector2d(cv_pix[i].x, cv_pix[i].y)).norm());
      max_shift = std::max(max_shift, (ideal - px[i]).norm());
      ASSERT_NEAR(ideal.x(), cv_pix[i].x, kOpenCvPixelTol) << "camera " << c << " pixel " << i;
      ASSERT_NEAR(ideal.y(), cv_pix[i].y, kOpenCvPixelTol) << "camera " << c << " pixel " << i;
    }
  }
  RecordProperty("worst_undistort_error_px", FormatSci(worst));
  RecordProperty("max_distortion_shift_px", FormatSci(max_shift));
  EXPECT_GT(max_shift, 20.0) << "random cameras have too little distortion to test Undistort";
}

TEST(PinholeCameraTest, OpenCvDefaultUndistortIsNotConverged) {
  // Documents why the tests above pass explicit TermCriteria: OpenCV's default 5 fixed-point
  // iterations leave errors far above 1e-9 px for strong distortion at the image corner.
  const PinholeCamera cam(640, 480, 520, 520, 319.5, 239.5, Distortion{-0.28, 0.07, 0, 0, 0});
  const std::vector<cv::Point2d> src{{0.0, 0.0}};
  std::vector<cv::Point2d> dst;
  cv::undistortPoints(src, dst, CvK(cam), CvD(cam), cv::noArray(), CvK(cam));
  const Eigen::Vector2d ours = cam.UndistortPixel(Eigen::Vector2d(0, 0));
  EXPECT_GT((ours - Eigen::Vector2d(dst[0].x, dst[0].y)).norm(), 1e-6);
  // Ours reproduces the observed pixel.
  EXPECT_LT((cam.Project(cam.Unproject(Eigen::Vector2d(0, 0))) - Eigen::Vector2d(0, 0)).norm(),
            kOpenCvPixelTol);
}

TEST(PinholeCameraTest, DistortUndistortRoundTrip) {
  std::mt19937_64 rng(4242);
  double worst_residual = 0;
  for (int c = 0; c < kNumCameras; ++c) {
    const PinholeCamera cam = RandomCamera(rng);
    for (const Eigen::Vector2d& px : RandomPixels(cam, rng, kPointsPerCamera)) {
      const Eigen::Vector2d xd((px.x() - cam.cx()) / cam.fx(), (px.y() - cam.cy()) / cam.fy());
      const Eigen::Vector2d x = cam.Undistort(xd);
      const double residual = (cam.Distort(x) - xd).norm();
      worst_residual = std::max(worst_residual, residual);
      ASSERT_LT(residual, kRoundTripNormTol);
      // And the other direction: undistort(distort(x)) = x for undistorted points in view.
      const Eigen::Vector2d back = cam.Undistort(cam.Distort(xd));
      ASSERT_LT((back - xd).norm(), kRoundTripNormTol);
    }
  }
  EXPECT_LT(worst_residual, kNewtonResidualTol);
}

TEST(PinholeCameraTest, ProjectUnprojectRoundTrip) {
  std::mt19937_64 rng(31337);
  std::uniform_real_distribution<double> depth(0.1, 50.0);
  for (int c = 0; c < kNumCameras; ++c) {
    const PinholeCamera cam = RandomCamera(rng);
    for (const Eigen::Vector2d& px : RandomPixels(cam, rng, kPointsPerCamera)) {
      const double z = depth(rng);
      const Eigen::Vector3d p = cam.UnprojectDepth(px, z);
      ASSERT_NEAR(p.z(), z, 1e-15 * z);
      ASSERT_LT((cam.Project(p) - px).norm(), kOpenCvPixelTol);
      ASSERT_LT((cam.Project(cam.Unproject(px) * z) - px).norm(), kOpenCvPixelTol);
    }
  }
}

TEST(PinholeCameraTest, ProjectJacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(5150);
  for (int c = 0; c < kNumCameras; ++c) {
    const PinholeCamera cam = RandomCamera(rng);
    for (const Eigen::Vector3d& p : RandomPointsInView(cam, rng, 200)) {
      const Eigen::Matrix<double, 2, 3> J = cam.ProjectJacobian(p);
      Eigen::Matrix<double, 2, 3> fd;
      const double h = 1e-6 * p.z();
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d plus = p, minus = p;
        plus[k] += h;
        minus[k] -= h;
        fd.col(k) = (cam.Project(plus) - cam.Project(minus)) / (2 * h);
      }
      const double scale = J.cwiseAbs().maxCoeff();
      ASSERT_LT((J - fd).cwiseAbs().maxCoeff(), kJacobianRelTol * scale) << "J\n"
                                                                         << J << "\nfd\n"
                                                                         << fd;
    }
  }
}

TEST(PinholeCameraTest, ProjectJacobianZeroDistortionKnownAnswer) {
  const PinholeCamera cam(640, 480, 500, 520, 320, 240);
  // d u / d(X, Y, Z) = fx (1/Z, 0, -X/Z^2), d v = fy (0, 1/Z, -Y/Z^2) at (0.1, -0.2, 2).
  Eigen::Matrix<double, 2, 3> expected;
  expected << 250, 0, -12.5, 0, 260, 26;
  EXPECT_LT((cam.ProjectJacobian(Eigen::Vector3d(0.1, -0.2, 2)) - expected).cwiseAbs().maxCoeff(),
            kKnownAnswerTol);
}

TEST(PinholeCameraTest, ProjectChecked) {
  const PinholeCamera cam(640, 480, 500, 500, 320, 240, Distortion{0.1, 0, 0, 0, 0});
  Eigen::Vector2d px(-7, -7);
  EXPECT_FALSE(cam.ProjectChecked(Eigen::Vector3d(0, 0, 0), &px));
  EXPECT_FALSE(cam.ProjectChecked(Eigen::Vector3d(1, 0, -1), &px));
  EXPECT_FALSE(cam.ProjectChecked(Eigen::Vector3d(1, 0, 0.5), &px, 1.0));
  EXPECT_FALSE(cam.ProjectChecked(Eigen::Vector3d(1, 0, NAN), &px));
  EXPECT_EQ(px, Eigen::Vector2d(-7, -7));  // untouched on failure
  ASSERT_TRUE(cam.ProjectChecked(Eigen::Vector3d(0.1, 0.2, 1), &px));
  EXPECT_EQ(px, cam.Project(Eigen::Vector3d(0.1, 0.2, 1)));
}

TEST(PinholeCameraTest, UndistortHonoursIterationLimit) {
  const PinholeCamera cam(640, 480, 500, 500, 320, 240, Distortion{-0.25, 0.05, 0.001, 0.001, 0});
  const Eigen::Vector2d xd(0.5, 0.4);
  const double r0 = (cam.Distort(cam.Undistort(xd, 0)) - xd).norm();
  const double r1 = (cam.Distort(cam.Undistort(xd, 1)) - xd).norm();
  const double r50 = (cam.Distort(cam.Undistort(xd)) - xd).norm();
  EXPECT_EQ(cam.Undistort(xd, 0), xd);  // no iterations: the starting point
  EXPECT_LT(r1, r0);
  EXPECT_LT(r50, kNewtonResidualTol);
}

TEST(PinholeCameraTest, InImage) {
  const PinholeCamera cam(640, 480, 500, 500, 320, 240);
  EXPECT_TRUE(cam.InImage(Eigen::Vector2d(-0.5, -0.5)));
  EXPECT_TRUE(cam.InImage(Eigen::Vector2d(639.49, 479.49)));
  EXPECT_FALSE(cam.InImage(Eigen::Vector2d(639.5, 10)));
  EXPECT_FALSE(cam.InImage(Eigen::Vector2d(10, 479.5)));
  EXPECT_FALSE(cam.InImage(Eigen::Vector2d(-0.51, 10)));
}

TEST(PinholeCameraTest, Scaled) {
  const Distortion d{0.1, -0.02, 0.001, 0.002, 0.003};
  const PinholeCamera cam(640, 480, 500, 510, 319.5, 239.5, d);
  const PinholeCamera half = cam.Scaled(0.5);
  EXPECT_EQ(half.width(), 320);
  EXPECT_EQ(half.height(), 240);
  EXPECT_EQ(half.fx(), 250);
  EXPECT_EQ(half.fy(), 255);
  // The image centre stays the image centre: (319.5 + 0.5) * 0.5 - 0.5 = 159.5.
  EXPECT_EQ(half.cx(), 159.5);
  EXPECT_EQ(half.cy(), 119.5);
  EXPECT_EQ(half.distortion().ToArray(), d.ToArray());
  // A point's pixel maps through the pixel-centre convention: u' = (u + 0.5) f - 0.5.
  for (double f : {0.5, 0.25, 2.0, 1.5}) {
    const PinholeCamera s = cam.Scaled(f);
    const Eigen::Vector3d p(0.3, -0.1, 1.7);
    const Eigen::Vector2d u = cam.Project(p);
    const Eigen::Vector2d us = s.Project(p);
    EXPECT_NEAR(us.x(), (u.x() + 0.5) * f - 0.5, kKnownAnswerTol);
    EXPECT_NEAR(us.y(), (u.y() + 0.5) * f - 0.5, kKnownAnswerTol);
  }
  EXPECT_THAT(InputErrorMessage([&] { cam.Scaled(0); }), HasSubstr("factor"));
  EXPECT_THAT(InputErrorMessage([&] { cam.Scaled(-1); }), HasSubstr("factor"));
  EXPECT_THAT(InputErrorMessage([&] { cam.Scaled(1e-6); }), HasSubstr("empty image"));
}

}  // namespace
}  // namespace tp
