// Unit tests of calib/colmap_rig: the COLMAP text model reader and the input checks that run before
// COLMAP. The full chain on rendered images is tests/rig_calibration_test.cc.
#include "calib/colmap_rig.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::HasSubstr;

void Write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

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
  EXPECT_TRUE((b.cam_from_world.rotation * Eigen::Vector3d::UnitX())
                  .isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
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
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir); }),
              HasSubstr("unknown 3D point 8"));
  WriteModel(dir, "1 2 0 0 0 0 0 0 1 a.png\n\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir); }), HasSubstr("quaternion norm"));
  EXPECT_THAT(InputErrorMessage([&] { ReadColmapTextModel(dir + "/nowhere"); }),
              HasSubstr("cameras.txt"));
}

Rig TwoCameraRig() {
  Rig rig("r");
  RigCamera a{"camA", PinholeCamera(64, 48, 60, 60, 32, 24), Rigid3d::Identity()};
  RigCamera b{"camB", PinholeCamera(64, 48, 60, 60, 32, 24),
              Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0))};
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
  const std::string size = InputErrorMessage([&] {
    CalibrateRigWithColmap(rig, {{good, good}, {small, good}}, o);
  });
  EXPECT_THAT(size, HasSubstr("small.png"));
  EXPECT_THAT(size, HasSubstr("camA"));
  EXPECT_THAT(size, HasSubstr("64x40"));
  EXPECT_THAT(InputErrorMessage([&] { CalibrateRigWithColmap(rig, {{good}}, o); }),
              HasSubstr("2 cameras"));
  // Valid images, but no COLMAP: a clear error naming the executable.
  const std::string exe = InputErrorMessage([&] {
    CalibrateRigWithColmap(rig, {{good, good}}, o);
  });
  EXPECT_THAT(exe, HasSubstr("colmap not found"));
  EXPECT_THAT(exe, HasSubstr("no_such_colmap"));
  o.colmap = "tp_no_such_colmap_on_path";
  EXPECT_THAT(InputErrorMessage([&] {
                CalibrateRigWithColmap(rig, {{good, good}}, o);
              }),
              HasSubstr("tp_no_such_colmap_on_path"));
}

// A stand-in for the COLMAP executable: feature_extractor and exhaustive_matcher do nothing, mapper
// creates one model folder per folder under `models` (sparse/0, sparse/1, ...), and model_converter
// copies models/<k>/*.txt to its output. So the import, the checks and the bundle adjustment are
// tested on hand-made models without COLMAP.
std::string WriteFakeColmap(const std::string& dir, const std::string& models) {
  std::string path = dir + "/fake_colmap";
  Write(path,
        "#!/bin/bash\n"
        "cmd=$1; shift; in=; out=\n"
        "while [ $# -gt 0 ]; do case $1 in --input_path) in=$2; shift;; --output_path) out=$2; "
        "shift;; esac; shift; done\n"
        "case $cmd in\n"
        "  mapper) for m in '" +
            models +
            "'/*; do mkdir -p \"$out/$(basename $m)\"; done;;\n"
            "  model_converter) cp '" +
            models +
            "'/$(basename \"$in\")/*.txt \"$out\"/;;\n"
            "esac\n");
  chmod(path.c_str(), 0755);
  return path;
}

struct SyntheticModel {
  Rig truth;
  std::vector<std::vector<std::string>> images;
  std::string dir, models;
};

// Three cameras, two shots; images.txt/points3D.txt from exact projections (COLMAP's pixel
// convention) in a COLMAP frame that is a similarity (scale 2.5) of the world.
// `register_mask[s][c]` = false drops an image from the model.
SyntheticModel MakeSyntheticModel(const std::string& name,
                                  std::vector<std::vector<bool>> register_mask = {}) {
  SyntheticModel m;
  m.dir = testing::MakeTempDir(name);
  m.models = m.dir + "/models";
  std::filesystem::create_directories(m.models + "/0");
  m.truth = Rig("synthetic");
  const Eigen::Vector3d target(0, 0, 3);
  const Eigen::Vector3d eyes[3] = {{-0.3, 0, 0}, {0.3, 0.02, 0}, {0, -0.25, 0.05}};
  for (int c = 0; c < 3; ++c) {
    const Distortion d{-0.05 * (c + 1), 0.01, 0.001, -0.0005, c == 2 ? 0.002 : 0.0};
    m.truth.AddCamera({"cam" + std::string(1, static_cast<char>('A' + c)),
                       PinholeCamera(64, 48, 60 + c, 61, 31.5 + 0.3 * c, 23.2, d),
                       LookAt(eyes[c], target, Eigen::Vector3d(0, -1, 0))});
  }
  const std::vector<Rigid3d> world_from_shot = {
      Rigid3d::Identity(),
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.2, 1, 0.1).normalized())),
              Eigen::Vector3d(0.2, -0.1, 0.05))};
  // COLMAP's frame: colmap = s * R * world + t.
  const double s = 2.5;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(1, -2, 0.5);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(-1.2, 1.2), uz(2.2, 4.0);
  std::vector<Eigen::Vector3d> points(150);
  for (auto& p : points) p = Eigen::Vector3d(ux(rng), ux(rng), uz(rng));
  std::ostringstream cams, imgs, pts;
  cams.precision(17);
  imgs.precision(17);
  pts.precision(17);
  for (int c = 0; c < 3; ++c) cams << c + 1 << " OPENCV 64 48 60 61 32 24 0 0 0 0\n";
  int id = 0;
  for (int sh = 0; sh < 2; ++sh) {
    for (int c = 0; c < 3; ++c) {
      const std::string path = m.dir + "/s" + std::to_string(sh) + "_" + std::to_string(c) + ".png";
      cv::imwrite(path, cv::Mat(48, 64, CV_8UC3, cv::Scalar(0, 0, 0)));
      if (m.images.size() <= static_cast<size_t>(sh)) m.images.emplace_back();
      m.images[sh].push_back(path);
      if (!register_mask.empty() && !register_mask[sh][c]) continue;
      const RigCamera& rc = m.truth.cameras()[c];
      const Rigid3d cam_from_world = (world_from_shot[sh] * rc.world_from_cam).Inverse();
      // cam_from_colmap = cam_from_world * world_from_colmap; world = R^T (colmap - t) / s.
      const Eigen::Matrix3d Rc = cam_from_world.RotationMatrix() * R.transpose();
      const Eigen::Vector3d center_colmap =
          s * (R * (-(cam_from_world.rotation.conjugate() * cam_from_world.translation))) + t;
      const Eigen::Quaterniond q(Rc);
      const Eigen::Vector3d tc = -(Rc * center_colmap);
      imgs << ++id << " " << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << " " << tc.x()
           << " " << tc.y() << " " << tc.z() << " " << c + 1 << " " << rc.name << "/shot" << sh
           << ".png\n";
      for (size_t k = 0; k < points.size(); ++k) {
        const Eigen::Vector2d uv =
            rc.camera.Project(cam_from_world * points[k]) + Eigen::Vector2d(0.5, 0.5);
        imgs << uv.x() << " " << uv.y() << " " << k << " ";
      }
      imgs << "\n";
    }
  }
  for (size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector3d p = s * (R * points[k]) + t;
    pts << k << " " << p.x() << " " << p.y() << " " << p.z() << " 0 0 0 0.1\n";
  }
  Write(m.models + "/0/cameras.txt", cams.str());
  Write(m.models + "/0/images.txt", imgs.str());
  Write(m.models + "/0/points3D.txt", pts.str());
  return m;
}

TEST(CalibrateRigWithColmap, AlignsAndAdjustsAnExactModel) {
  const SyntheticModel m = MakeSyntheticModel("colmap_rig_exact");
  RigCalibrationOptions o;
  o.colmap = WriteFakeColmap(m.dir, m.models);
  o.work_dir = m.dir + "/work";
  o.verbose = false;
  for (const RigCamera& c : m.truth.cameras())
    o.known_centers.emplace_back(c.name, c.center_in_world());
  Rig initial("synthetic");
  for (RigCamera c : m.truth.cameras()) {
    c.world_from_cam = Rigid3d::Identity();  // ignored
    initial.AddCamera(c);
  }
  const RigCalibrationReport r = CalibrateRigWithColmap(initial, m.images, o);
  EXPECT_EQ(r.registered_images, 6);
  EXPECT_EQ(r.points, 150);
  EXPECT_LT(r.ba_initial_rms_px, 1e-6);  // the +0.5 pixel convention is undone on import
  EXPECT_LT(r.ba_final_rms_px, 1e-6);
  for (int c = 0; c < 3; ++c) {
    const RigCamera& est = r.rig.cameras()[c];
    const RigCamera& gt = m.truth.cameras()[c];
    EXPECT_LT((est.center_in_world() - gt.center_in_world()).norm(), 1e-6) << gt.name;
    EXPECT_LT(RotationAngleBetween(est.world_from_cam.rotation, gt.world_from_cam.rotation), 1e-6)
        << gt.name;
    EXPECT_DOUBLE_EQ(est.camera.fx(), gt.camera.fx());
  }

  // By distance: the world is camA's frame, scaled to the given distance.
  o.known_centers.clear();
  o.distance_camera_a = "camA";
  o.distance_camera_b = "camB";
  o.distance_m =
      (m.truth.cameras()[0].center_in_world() - m.truth.cameras()[1].center_in_world()).norm();
  const RigCalibrationReport d = CalibrateRigWithColmap(initial, m.images, o);
  const Rigid3d a_from_world = m.truth.cameras()[0].cam_from_world();
  for (int c = 0; c < 3; ++c) {
    const Rigid3d expected = a_from_world * m.truth.cameras()[c].world_from_cam;
    EXPECT_LT((d.rig.cameras()[c].world_from_cam.translation - expected.translation).norm(), 1e-6);
    EXPECT_LT(RotationAngleBetween(d.rig.cameras()[c].world_from_cam.rotation, expected.rotation),
              1e-6);
  }
}

TEST(CalibrateRigWithColmap, NamesUnregisteredImagesAndDisconnectedModels) {
  const SyntheticModel m =
      MakeSyntheticModel("colmap_rig_unreg", {{true, true, true}, {true, false, true}});
  RigCalibrationOptions o;
  o.colmap = WriteFakeColmap(m.dir, m.models);
  o.work_dir = m.dir + "/work";
  o.verbose = false;
  for (const RigCamera& c : m.truth.cameras())
    o.known_centers.emplace_back(c.name, c.center_in_world());
  const std::string msg = InputErrorMessage([&] { CalibrateRigWithColmap(m.truth, m.images, o); });
  EXPECT_THAT(msg, HasSubstr("registered 5 of 6"));
  EXPECT_THAT(msg, HasSubstr(m.images[1][1]));
  EXPECT_THAT(msg, HasSubstr("camB"));
  // Allowed with min_registered_images; the unregistered image is reported.
  o.min_registered_images = 5;
  const RigCalibrationReport r = CalibrateRigWithColmap(m.truth, m.images, o);
  ASSERT_EQ(r.unregistered.size(), 1u);
  EXPECT_EQ(r.unregistered[0], m.images[1][1]);
  EXPECT_LT((r.rig.cameras()[1].center_in_world() - m.truth.cameras()[1].center_in_world()).norm(),
            1e-6);

  // A second model: the error counts them and names the images of each.
  std::filesystem::create_directories(m.models + "/1");
  for (const char* f : {"cameras.txt", "points3D.txt"})
    std::filesystem::copy_file(m.models + "/0/" + f, m.models + "/1/" + f);
  Write(m.models + "/1/images.txt", "1 1 0 0 0 0 0 0 2 camB/shot1.png\n\n");
  const std::string split =
      InputErrorMessage([&] { CalibrateRigWithColmap(m.truth, m.images, o); });
  EXPECT_THAT(split, HasSubstr("COLMAP produced 2 disconnected models"));
  EXPECT_THAT(split, HasSubstr(m.images[1][1]));
  EXPECT_THAT(split, HasSubstr(m.images[0][0]));
}

}  // namespace
}  // namespace tp
