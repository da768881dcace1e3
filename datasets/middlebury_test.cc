#include "datasets/middlebury.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/check.h"
#include "core/test_support.h"
#include "datasets/dataset_io.h"

namespace tp {
namespace {

namespace fs = std::filesystem;

// GT disparities are gray / scale with an integer gray level, so they are exact in float.
constexpr double kExactDisparity = 0;
// Mean absolute gray difference along the GT disparity must be below this fraction of the one at
// zero disparity (measured: 4.3/20.4 Tsukuba, 3.7/19.5 Venus, 7.8/33.1 Aloe, all below 0.25).
constexpr double kPhotoConsistencyRatio = 0.5;

int CountUnknown(const cv::Mat& d) {
  int n = 0;
  for (int r = 0; r < d.rows; ++r)
    for (int c = 0; c < d.cols; ++c) n += std::isnan(d.at<float>(r, c)) ? 1 : 0;
  return n;
}

// Mean absolute gray difference between left(x, y) and right(x - s * d, y) over known-GT pixels
// whose match lies inside the right image (linear interpolation along x).
struct Consistency {
  double at_gt = 0, at_zero = 0;
};
Consistency PhotoConsistency(const MiddleburyPair& p) {
  cv::Mat gl, gr;
  cv::cvtColor(p.views.Find("left")->image, gl, cv::COLOR_BGR2GRAY);
  cv::cvtColor(p.views.Find("right")->image, gr, cv::COLOR_BGR2GRAY);
  double sum_gt = 0, sum_zero = 0;
  int n = 0;
  for (int y = 0; y < gl.rows; ++y)
    for (int x = 0; x < gl.cols; ++x) {
      const float d = p.gt_disparity.at<float>(y, x);
      if (std::isnan(d)) continue;
      const double xr = x - d;
      if (xr < 0 || xr > gl.cols - 1) continue;
      const int x0 = static_cast<int>(std::floor(xr));
      const int x1 = std::min(x0 + 1, gl.cols - 1);
      const double a = xr - x0;
      const double right = (1 - a) * gr.at<uint8_t>(y, x0) + a * gr.at<uint8_t>(y, x1);
      sum_gt += std::abs(gl.at<uint8_t>(y, x) - right);
      sum_zero += std::abs(gl.at<uint8_t>(y, x) - gr.at<uint8_t>(y, x));
      ++n;
    }
  EXPECT_GT(n, 0);
  return {sum_gt / n, sum_zero / n};
}

void ExpectRig(const MiddleburyPair& p, double focal, double baseline) {
  const int w = p.views.frames[0].image.cols, h = p.views.frames[0].image.rows;
  ASSERT_EQ(p.rig.num_cameras(), 2);
  const RigCamera& l = p.rig.cameras()[0];
  const RigCamera& r = p.rig.cameras()[1];
  EXPECT_EQ(l.name, "left");
  EXPECT_EQ(r.name, "right");
  for (const RigCamera* c : {&l, &r}) {
    EXPECT_EQ(c->camera.width(), w);
    EXPECT_EQ(c->camera.height(), h);
    EXPECT_EQ(c->camera.fx(), focal);
    EXPECT_EQ(c->camera.fy(), focal);
    EXPECT_EQ(c->camera.cx(), (w - 1) / 2.0);
    EXPECT_EQ(c->camera.cy(), (h - 1) / 2.0);
  }
  EXPECT_EQ(l.world_from_cam.translation, Eigen::Vector3d::Zero());
  EXPECT_EQ(l.world_from_cam.rotation.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_EQ(r.world_from_cam.translation, Eigen::Vector3d(baseline, 0, 0));
  EXPECT_EQ(r.world_from_cam.rotation.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  ASSERT_EQ(p.views.frames.size(), 2u);
  EXPECT_EQ(p.views.frames[0].camera_name, "left");
  EXPECT_EQ(p.views.frames[0].camera, CameraId{0});
  EXPECT_EQ(p.views.frames[1].camera_name, "right");
  EXPECT_EQ(p.views.frames[1].camera, CameraId{1});
  EXPECT_EQ(p.views.frames[1].image.size(), p.views.frames[0].image.size());
  EXPECT_EQ(p.gt_disparity.size(), p.views.frames[0].image.size());
  EXPECT_EQ(p.gt_disparity.type(), CV_32FC1);
}

TEST(Middlebury, TsukubaGroundTruthAndPaletteTrap) {
  TP_REQUIRE_DATASET(dir, "middlebury2001_tsukuba_venus/tsukuba");
  MiddleburyOptions opt;
  opt.baseline_m = 0.1;
  const MiddleburyPair p = ImportMiddleburyTwoView(dir, opt);
  EXPECT_EQ(p.name, "tsukuba");
  EXPECT_EQ(p.disparity_scale, 16);
  EXPECT_EQ(p.search_bound, 15);
  ASSERT_EQ(p.views.frames[0].image.cols, 384);
  ASSERT_EQ(p.views.frames[0].image.rows, 288);
  ExpectRig(p, 384, 0.1);
  EXPECT_EQ(p.MinDisparity(), 5);
  EXPECT_EQ(p.MaxDisparity(), 14);

  // Palette trap: the imported GT must be the palette-expanded gray levels / 16, not indices 0..7.
  const cv::Mat gray8 = cv::imread(dir + "/groundtruth_gray8.pgm", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(gray8.type(), CV_8UC1);
  ASSERT_EQ(gray8.size(), p.gt_disparity.size());
  int known = 0;
  for (int y = 0; y < gray8.rows; ++y)
    for (int x = 0; x < gray8.cols; ++x) {
      const uint8_t g = gray8.at<uint8_t>(y, x);
      const float d = p.gt_disparity.at<float>(y, x);
      if (g == 0) {
        EXPECT_TRUE(std::isnan(d)) << x << "," << y;
      } else {
        ++known;
        EXPECT_NEAR(d, g / 16.0, kExactDisparity) << x << "," << y;
      }
    }
  EXPECT_GT(known, 0);

  // The unknown border: 18 px on every side (README), everything inside is known.
  constexpr int kBorder = 18;
  for (int y = 0; y < gray8.rows; ++y)
    for (int x = 0; x < gray8.cols; ++x) {
      const bool border =
          x < kBorder || y < kBorder || x >= gray8.cols - kBorder || y >= gray8.rows - kBorder;
      if (border != std::isnan(p.gt_disparity.at<float>(y, x))) {
        ADD_FAILURE() << "pixel " << x << "," << y
                      << (border ? " in the border is known" : " inside is unknown");
        y = gray8.rows;
        break;
      }
    }

  // Masks are expanded too (255, not palette index 1) and match the derived PGMs.
  ASSERT_FALSE(p.nonocc_mask.empty());
  ASSERT_FALSE(p.all_mask.empty());
  EXPECT_EQ(cv::norm(p.nonocc_mask, cv::imread(dir + "/nonocc_gray8.pgm", cv::IMREAD_UNCHANGED),
                     cv::NORM_INF),
            0);
  EXPECT_EQ(
      cv::norm(p.all_mask, cv::imread(dir + "/all_gray8.pgm", cv::IMREAD_UNCHANGED), cv::NORM_INF),
      0);
  double mx = 0;
  cv::minMaxLoc(p.all_mask, nullptr, &mx);
  EXPECT_EQ(mx, 255);

  // Left depth is f * B / d where known, 0 where unknown.
  const cv::Mat& depth = p.views.frames[0].depth;
  ASSERT_EQ(depth.type(), CV_32FC1);
  EXPECT_EQ(depth.at<float>(0, 0), 0.f);
  const float d = p.gt_disparity.at<float>(144, 192);
  EXPECT_FLOAT_EQ(depth.at<float>(144, 192), static_cast<float>(384 * 0.1 / d));
  EXPECT_TRUE(p.views.frames[1].depth.empty());

  const Consistency c = PhotoConsistency(p);
  EXPECT_LT(c.at_gt, kPhotoConsistencyRatio * c.at_zero) << c.at_gt << " vs " << c.at_zero;
}

TEST(Middlebury, VenusEighthPixelGroundTruth) {
  TP_REQUIRE_DATASET(dir, "middlebury2001_tsukuba_venus/venus");
  const MiddleburyPair p = ImportMiddleburyTwoView(dir);
  EXPECT_EQ(p.name, "venus");
  EXPECT_EQ(p.disparity_scale, 8);
  EXPECT_EQ(p.search_bound, 19);
  ASSERT_EQ(p.views.frames[0].image.cols, 434);
  ASSERT_EQ(p.views.frames[0].image.rows, 383);
  ExpectRig(p, 434, 1.0);
  EXPECT_EQ(p.MinDisparity(), 3);
  EXPECT_EQ(p.MaxDisparity(), 19.75);
  for (int y = 0; y < p.gt_disparity.rows; ++y)
    for (int x = 0; x < p.gt_disparity.cols; ++x) {
      const float d = p.gt_disparity.at<float>(y, x);
      if (std::isnan(d)) continue;
      if (d * 8 != std::round(d * 8)) {
        ADD_FAILURE() << "disparity " << d << " at " << x << "," << y
                      << " is not a multiple of 1/8";
        return;
      }
    }
  const Consistency c = PhotoConsistency(p);
  EXPECT_LT(c.at_gt, kPhotoConsistencyRatio * c.at_zero) << c.at_gt << " vs " << c.at_zero;
}

TEST(Middlebury, AloeOpenCvLayout) {
  TP_REQUIRE_DATASET(dir, "middlebury2006_aloe_opencv");
  MiddleburyOptions opt;
  opt.focal_px = 3740;
  opt.baseline_m = 0.16;
  const MiddleburyPair p = ImportMiddleburyTwoView(dir, opt);
  EXPECT_EQ(p.name, "aloe");
  EXPECT_EQ(p.disparity_scale, 1);
  EXPECT_EQ(p.search_bound, 0);
  EXPECT_TRUE(p.nonocc_mask.empty());
  EXPECT_TRUE(p.all_mask.empty());
  ASSERT_EQ(p.views.frames[0].image.cols, 1282);
  ASSERT_EQ(p.views.frames[0].image.rows, 1110);
  ExpectRig(p, 3740, 0.16);
  EXPECT_EQ(p.MaxDisparity(), 211);
  const double unknown = static_cast<double>(CountUnknown(p.gt_disparity)) / p.gt_disparity.total();
  // README: 3.5 % unknown.
  EXPECT_GT(unknown, 0.030);
  EXPECT_LT(unknown, 0.040);
  const Consistency c = PhotoConsistency(p);
  EXPECT_LT(c.at_gt, kPhotoConsistencyRatio * c.at_zero) << c.at_gt << " vs " << c.at_zero;
}

TEST(Middlebury, ErrorsNameTheFile) {
  TP_REQUIRE_DATASET(src, "middlebury2001_tsukuba_venus/tsukuba");
  TP_REQUIRE_DATASET(venus, "middlebury2001_tsukuba_venus/venus");
  TP_REQUIRE_DATASET(aloe, "middlebury2006_aloe_opencv");
  const std::string tmp = testing::MakeTempDir("tp_middlebury");
  ASSERT_FALSE(tmp.empty());
  struct Cleanup {
    std::string dir;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } cleanup{tmp};

  const std::string missing = tmp + "/no_such_scene";
  std::string msg = InputErrorMessage([&] { ImportMiddleburyTwoView(missing); });
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;

  const std::string dir = tmp + "/tsukuba";
  fs::create_directories(dir);
  for (const char* f : {"imL.png", "groundtruth.png", "info.txt"})
    fs::copy_file(src + "/" + f, dir + "/" + f);
  // Copies of read-only files are read-only; make them writable so the test can change them.
  for (const auto& e : fs::directory_iterator(dir))
    fs::permissions(e.path(), fs::perms::owner_read | fs::perms::owner_write,
                    fs::perm_options::add);
  msg = InputErrorMessage([&] { ImportMiddleburyTwoView(dir); });
  EXPECT_NE(msg.find(dir + "/imR.png"), std::string::npos) << msg;

  // A right image of another size.
  fs::copy_file(venus + "/imR.png", dir + "/imR.png");
  msg = InputErrorMessage([&] { ImportMiddleburyTwoView(dir); });
  EXPECT_NE(msg.find(dir + "/imR.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("434x383"), std::string::npos) << msg;
  fs::remove(dir + "/imR.png");
  fs::copy_file(src + "/imR.png", dir + "/imR.png");
  EXPECT_NO_THROW(ImportMiddleburyTwoView(dir));

  // Bad info.txt.
  { std::ofstream(dir + "/info.txt", std::ios::trunc) << "sixteen\n15\n"; }
  msg = InputErrorMessage([&] { ImportMiddleburyTwoView(dir); });
  EXPECT_NE(msg.find(dir + "/info.txt:1:"), std::string::npos) << msg;
  fs::remove(dir + "/info.txt");
  msg = InputErrorMessage([&] { ImportMiddleburyTwoView(dir); });
  EXPECT_NE(msg.find(dir + "/info.txt"), std::string::npos) << msg;

  // Missing ground truth.
  fs::copy_file(src + "/info.txt", dir + "/info.txt");
  fs::remove(dir + "/groundtruth.png");
  msg = InputErrorMessage([&] { ImportMiddleburyTwoView(dir); });
  EXPECT_NE(msg.find(dir + "/groundtruth.png"), std::string::npos) << msg;

  // A folder with neither layout.
  const std::string empty = tmp + "/empty";
  fs::create_directories(empty);
  msg = InputErrorMessage([&] { ImportMiddleburyTwoView(empty); });
  EXPECT_NE(msg.find(empty), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a Middlebury"), std::string::npos) << msg;

  // OpenCV layout with the right image missing.
  const std::string adir = tmp + "/aloe";
  fs::create_directories(adir);
  for (const char* f : {"aloeL.jpg", "aloeGT.png"}) fs::copy_file(aloe + "/" + f, adir + "/" + f);
  msg = InputErrorMessage([&] { ImportMiddleburyTwoView(adir); });
  EXPECT_NE(msg.find(adir + "/aloeR.jpg"), std::string::npos) << msg;
}

TEST(OptionsCheckTest, DatasetsOptionsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(MiddleburyOptions().Check());
  EXPECT_NO_THROW(DatasetReadOptions().Check());
  MiddleburyOptions o;
  o.focal_px = -1;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("MiddleburyOptions.focal_px = -1"));
  o = {};
  o.baseline_m = NAN;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("MiddleburyOptions.baseline_m"));
  // The importer checks its options before touching the folder.
  o.baseline_m = 0;
  EXPECT_THAT(InputErrorMessage([&] { ImportMiddleburyTwoView("/nonexistent", o); }),
              HasSubstr("MiddleburyOptions.baseline_m = 0"));
}

}  // namespace
}  // namespace tp
