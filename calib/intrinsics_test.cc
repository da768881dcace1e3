#include "calib/intrinsics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "calib/calib_report.h"
#include "calib/colmap_rig.h"
#include "calib/hand_eye.h"
#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// The acceptance bounds.
constexpr double kFocalRelTol = 0.01;  // focal length within 1 % of OpenCV's stored reference
constexpr double kMaxRmsPx = 0.5;
// OpenCV's reference (opencv_left_intrinsics.yml, 13 views, CALIB_FIX_ASPECT_RATIO).
constexpr double kReferenceFocal = 535.91573;

std::vector<std::string> Images(const std::string& dir, const std::string& side) {
  std::vector<std::string> out;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%s%02d.jpg", side.c_str(), i);
    out.push_back(dir + "/" + name);
  }
  return out;
}

TEST(IntrinsicsTest, RealChessboardMatchesOpenCvsReference) {
  TP_REQUIRE_DATASET(dir, "opencv_stereo_chessboard_9x6");
  ChessboardOptions opts;
  const IntrinsicsResult r = CalibrateIntrinsics(Images(dir, "left"), opts, "left");
  EXPECT_NEAR(r.camera.fx(), kReferenceFocal, kFocalRelTol * kReferenceFocal);
  EXPECT_NEAR(r.camera.fy(), kReferenceFocal, kFocalRelTol * kReferenceFocal);
  EXPECT_LE(r.rms_px, kMaxRmsPx);
  EXPECT_GE(r.views_used, 10);
  for (const ChessboardView& v : r.views)
    if (v.used) EXPECT_LT(v.rms_px, 1.0) << v.image;
  // The same with the reference's own setting (fx = fy).
  opts.fix_aspect_ratio = true;
  const IntrinsicsResult fixed = CalibrateIntrinsics(Images(dir, "left"), opts, "left");
  EXPECT_NEAR(fixed.camera.fx(), kReferenceFocal, kFocalRelTol * kReferenceFocal);
  EXPECT_DOUBLE_EQ(fixed.camera.fx(), fixed.camera.fy());
  EXPECT_LE(fixed.rms_px, kMaxRmsPx);
}

TEST(IntrinsicsTest, StereoPairsGiveAConsistentExtrinsic) {
  TP_REQUIRE_DATASET(dir, "opencv_stereo_chessboard_9x6");
  const ChessboardOptions opts;
  const IntrinsicsResult l = CalibrateIntrinsics(Images(dir, "left"), opts, "left");
  const IntrinsicsResult r = CalibrateIntrinsics(Images(dir, "right"), opts, "right");
  const StereoResult s =
      CalibrateStereo(Images(dir, "left"), Images(dir, "right"), l.camera, r.camera, opts);
  EXPECT_GE(s.pairs_used, 10);
  EXPECT_LT(s.rms_px, 1.0);
  // A side-by-side pair: the baseline is mostly along x, the cameras nearly parallel.
  const Eigen::Vector3d t = s.right_from_left.translation;
  EXPECT_GT(std::fabs(t.x()), 3 * std::hypot(t.y(), t.z()));
  EXPECT_LT(RotationAngleBetween(s.right_from_left.rotation, Eigen::Quaterniond::Identity()), 0.1);
  // After rectification matched corners share a row to a fraction of a pixel.
  EXPECT_LT(s.rectified_epipolar_rms_px, 0.5);
}

TEST(IntrinsicsTest, BadInputNamesTheImages) {
  const std::string dir = testing::MakeTempDir("tp_intrinsics");
  // Unreadable.
  { std::ofstream(dir + "/broken.png") << "not an image"; }
  EXPECT_THAT(InputErrorMessage([&] { CalibrateIntrinsics({dir + "/broken.png"}, {}); }),
              HasSubstr(dir + "/broken.png: cannot decode image"));
  EXPECT_THAT(InputErrorMessage([&] { CalibrateIntrinsics({dir + "/missing.png"}, {}); }),
              HasSubstr("missing.png: image not found"));
  // No board anywhere: every image is named.
  cv::imwrite(dir + "/grey1.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  cv::imwrite(dir + "/grey2.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)));
  EXPECT_THAT(InputErrorMessage([&] {
                CalibrateIntrinsics({dir + "/grey1.png", dir + "/grey2.png"}, {}, "cam3");
              }),
              AllOf(HasSubstr("cam3: no 9x6 chessboard found in any image"), HasSubstr("grey1.png"),
                    HasSubstr("grey2.png")));
  // Mismatched sizes.
  cv::imwrite(dir + "/small.png", cv::Mat(240, 320, CV_8UC1, cv::Scalar(128)));
  EXPECT_THAT(InputErrorMessage([&] {
                CalibrateIntrinsics({dir + "/grey1.png", dir + "/small.png"}, {});
              }),
              AllOf(HasSubstr("small.png: image is 320x240"), HasSubstr("640x480")));
  ChessboardOptions bad;
  bad.square_m = 0;
  EXPECT_THAT(InputErrorMessage([&] { CalibrateIntrinsics({dir + "/grey1.png"}, bad); }),
              HasSubstr("square size"));
}

// Every calib options struct validates itself, naming the struct and the field.
TEST(OptionsCheckTest, CalibOptionsNameTheField) {
  EXPECT_NO_THROW(ChessboardOptions().Check());
  EXPECT_NO_THROW(CalibReportOptions().Check());
  EXPECT_NO_THROW(HandEyeOptions().Check());
  EXPECT_NO_THROW(RigCalibrationOptions().Check());

  ChessboardOptions board;
  board.inner_corners = {1, 6};
  EXPECT_THAT(InputErrorMessage([&] { board.Check(); }),
              HasSubstr("ChessboardOptions.inner_corners = 1x6"));
  board = {};
  board.square_m = NAN;
  EXPECT_THAT(InputErrorMessage([&] { board.Check(); }), HasSubstr("ChessboardOptions.square_m"));
  board = {};
  board.min_views = 2;
  EXPECT_THAT(InputErrorMessage([&] { board.Check(); }),
              HasSubstr("ChessboardOptions.min_views = 2"));
  board = {};
  board.max_view_rms_px = -1;
  EXPECT_THAT(InputErrorMessage([&] { board.Check(); }),
              HasSubstr("ChessboardOptions.max_view_rms_px"));

  CalibReportOptions report;
  report.ratio = 0;
  EXPECT_THAT(InputErrorMessage([&] { report.Check(); }),
              HasSubstr("CalibReportOptions.ratio = 0"));
  report = {};
  report.max_features = -1;
  EXPECT_THAT(InputErrorMessage([&] { report.Check(); }),
              HasSubstr("CalibReportOptions.max_features"));
  report = {};
  report.gate_px = NAN;
  EXPECT_THAT(InputErrorMessage([&] { report.Check(); }), HasSubstr("CalibReportOptions.gate_px"));

  HandEyeOptions he;
  he.rotation_weight_m = 0;
  EXPECT_THAT(InputErrorMessage([&] { he.Check(); }),
              HasSubstr("HandEyeOptions.rotation_weight_m = 0"));
  // CalibrateHandEye checks its options before the poses.
  EXPECT_THAT(InputErrorMessage([&] { CalibrateHandEye({}, {}, he); }),
              HasSubstr("HandEyeOptions.rotation_weight_m"));
  he = {};
  he.huber_m = -0.1;
  EXPECT_THAT(InputErrorMessage([&] { he.Check(); }), HasSubstr("HandEyeOptions.huber_m"));

  RigCalibrationOptions rig;
  rig.colmap.clear();
  EXPECT_THAT(InputErrorMessage([&] { rig.Check(); }), HasSubstr("RigCalibrationOptions.colmap"));
  rig = {};
  rig.distance_m = -1;
  EXPECT_THAT(InputErrorMessage([&] { rig.Check(); }),
              HasSubstr("RigCalibrationOptions.distance_m = -1"));
  rig = {};
  rig.known_centers = {{"cam0", Eigen::Vector3d(0, NAN, 0)}};
  EXPECT_THAT(InputErrorMessage([&] { rig.Check(); }),
              HasSubstr("RigCalibrationOptions.known_centers[0]"));
  rig = {};
  rig.max_features = 0;
  EXPECT_THAT(InputErrorMessage([&] { rig.Check(); }),
              HasSubstr("RigCalibrationOptions.max_features"));
}

}  // namespace
}  // namespace tp
