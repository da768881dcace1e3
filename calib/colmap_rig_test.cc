// Unit tests of calib/colmap_rig: the COLMAP text model reader and the input checks that run before
// COLMAP. The full chain on rendered images is tests/rig_calibration_test.cc.
#include "calib/colmap_rig.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::HasSubstr;

void Write(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

void WriteModel(const std::string& dir, const std::string& images_txt) {
  Write(dir + "/cameras.txt",
        "# Camera list with one line of data per camera:\n"
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        "1 OPENCV 640 480 620 621 321.7 238.9 -0.06 0.02 0.0004 -0.0003\n"
        "2 PINHOLE 320 240 300 300 160 120\n");
  Write(dir + "/images.txt", images_txt);
  Write(dir + "/points3D.txt",
        "# 3D point list with one line of data per point:\n"
        "7 0.1 0.2 3.0 255 0 0 0.5 1 0 2 1\n"
        "9 -1 0.5 4.0 0 255 0 0.25 1 1\n");
}

const char* kImages =
    "# Image list with two lines of data per image:\n"
    "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
    "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
    "1 1 0 0 0 0.5 -0.25 1 1 cam0/shot0.png\n"
    "100.5 200.25 7 10 20 -1 30.5 40.5 9\n"
    "2 0.70710678118654757 0 0.70710678118654757 0 1 2 3 2 cam1/shot0.png\n"
    "\n"
    "3 1 0 0 0 0 0 0 2 cam 2/shot1.png\n"
    "50 60 7\n";

TEST(ColmapTextModel, ParsesCamerasImagesAndPoints) {
  const std::string dir = testing::MakeTempDir("colmap_model");
  WriteModel(dir, kImages);
  const ColmapModel m = ReadColmapTextModel(dir);
  ASSERT_EQ(m.cameras.size(), 2u);
  EXPECT_EQ(m.cameras.at(1).model, "OPENCV");
  EXPECT_EQ(m.cameras.at(1).width, 640);
  ASSERT_EQ(m.cameras.at(1).params.size(), 8u);
  EXPECT_DOUBLE_EQ(m.cameras.at(1).params[2], 321.7);
  EXPECT_EQ(m.cameras.at(2).params.size(), 4u);

  ASSERT_EQ(m.images.size(), 3u);
  const ColmapImage& a = m.images.at(1);
  EXPECT_EQ(a.name, "cam0/shot0.png");
  EXPECT_EQ(a.camera_id, 1);
  EXPECT_TRUE(a.cam_from_world.translation.isApprox(Eigen::Vector3d(0.5, -0.25, 1)));
  ASSERT_EQ(a.xy.size(), 3u);
  EXPECT_EQ(a.point3d_ids[0], 7);
  EXPECT_EQ(a.point3d_ids[1], -1);
  EXPECT_EQ(a.point3d_ids[2], 9);
  EXPECT_DOUBLE_EQ(a.xy[2].x(), 30.5);
  // An image with no 2D points (empty second line), then a name with a space.
  const ColmapImage& b = m.images.at(2);
  EXPECT_TRUE(b.xy.empty());
  // QW QX QY QZ = cam_from_world: 90 degrees about y maps x to -z.
  EXPECT_TRUE((b.cam_from_world.rotation * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_EQ(m.images.at(3).name, "cam 2/shot1.png");
  ASSERT_EQ(m.points.size(), 2u);
  EXPECT_DOUBLE_EQ(m.points.at(9).xyz.z(), 4.0);
  EXPECT_DOUBLE_EQ(m.points.at(7).error, 0.5);
}

TEST(ColmapTextModel, ErrorsNameTheFileAndLine) {
  const std::string dir = testing::MakeTempDir("colmap_model_bad");
  WriteModel(dir, "1 1 0 0 0 0 0 0 1 a.png\n1 2 7 3\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir); }), HasSubstr("images.txt:2"));
  WriteModel(dir, "1 1 0 0 0 0 0 0 5 a.png\n1 2 7\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir); }), HasSubstr("unknown camera 5"));
  WriteModel(dir, "1 1 0 0 0 0 0 0 1 a.png\n1 2 8\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir); }), HasSubstr("unknown 3D point 8"));
  WriteModel(dir, "1 2 0 0 0 0 0 0 1 a.png\n\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir); }), HasSubstr("quaternion norm"));
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir + "/nowhere"); }), HasSubstr("cameras.txt"));
}

Rig TwoCameraRig() {
  Rig rig("r");
  RigCamera a{"camA", PinholeCamera(64, 48, 60, 60, 32, 24), Rigid3d::Identity()};
  RigCamera b{"camB", PinholeCamera(64, 48, 60, 60, 32, 24), Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0))};
  rig.AddCamera(a);
  rig.AddCamera(b);
  return rig;
}

TEST(CalibrateRigWithColmap, RejectsBadImagesBeforeRunningColmap) {
  const std::string dir = testing::MakeTempDir("colmap_rig_inputs");
  const std::string good = dir + "/good.png", small = dir + "/small.png";
  cv::imwrite(good, cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite(small, cv::Mat(40, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  RigCalibrationOptions o;
  o.work_dir = dir + "/work";
  o.colmap = dir + "/no_such_colmap";
  o.verbose = false;
  const Rig rig = TwoCameraRig();
  const std::string missing = InputErrorMessage([&] {
    CalibrateRigWithColmap(rig, {{good, dir + "/missing.png"}}, o);
  });
  EXPECT_THAT(missing, HasSubstr("missing.png"));
  EXPECT_THAT(missing, HasSubstr("camB"));
  const std::string size = InputErrorMessage([&] { CalibrateRigWithColmap(rig, {{good, good}, {small, good}}, o); });
  EXPECT_THAT(size, HasSubstr("small.png"));
  EXPECT_THAT(size, HasSubstr("camA"));
  EXPECT_THAT(size, HasSubstr("64x40"));
  EXPECT_THAT(InputErrorMessage([&] { CalibrateRigWithColmap(rig, {{good}}, o); }), HasSubstr("2 cameras"));
  // Valid images, but no COLMAP: a clear error naming the executable.
  const std::string exe = InputErrorMessage([&] { CalibrateRigWithColmap(rig, {{good, good}}, o); });
  EXPECT_THAT(exe, HasSubstr("colmap not found"));
  EXPECT_THAT(exe, HasSubstr("no_such_colmap"));
  o.colmap = "tp_no_such_colmap_on_path";
  EXPECT_THAT(InputErrorMessage([&] { CalibrateRigWithColmap(rig, {{good, good}}, o); }),
              HasSubstr("tp_no_such_colmap_on_path"));
}

}  // namespace
}  // namespace tp
