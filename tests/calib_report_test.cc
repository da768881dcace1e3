// The calibration report on a rendered docking_remote frame (sensor noise on): with the true rig
// the rectified cross-baseline residual of feature matches has a median under 0.5 px for every
// triple pair and the depth reprojection error is zero; with cam2 rotated by 0.5 degree the pairs
// that involve cam2 show a median over 2 px, and the others stay under 0.5 px.
#include "calib/calib_report.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace tp {
namespace {

TEST(CalibReport, RectifiedResidualShowsARotatedCamera) {
  const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  const Rig truth = scene.MakeRig(0);
  Renderer renderer(scene);
  renderer.SetTime(0);
  RenderOptions ro;
  ro.sensor_effects = true;
  ReportFrame frame;
  for (const RigCamera& c : truth.cameras()) {
    RenderOutput out;
    renderer.Render(c.camera, c.world_from_cam, scene.camera(c.name).antialias, ro,
                    77 + frame.images.size(), &out);
    frame.images[c.name] = out.image;
    if (c.name == "cam0" || c.name == "cam2" || c.name == "cam4") frame.depths[c.name] = out.depth;
  }
  CalibReportOptions options;

  const CalibrationReport good = BuildCalibrationReport(truth, {frame}, &truth, options);
  std::printf("%s", CalibrationReportToText(good).c_str());
  ASSERT_EQ(good.pairs.size(), 6u);
  for (const PairReport& p : good.pairs) {
    EXPECT_GT(p.rectified_px.count, 100) << p.reference << "-" << p.partner;
    EXPECT_LT(p.rectified_px.median, 0.5) << p.reference << "-" << p.partner;
    EXPECT_LT(p.sampson_px.median, 0.5) << p.reference << "-" << p.partner;
  }
  ASSERT_TRUE(good.has_reprojection);
  for (const CameraReport& c : good.cameras) EXPECT_LT(c.reprojection_px.max, 1e-6) << c.camera;

  Rig bad = truth;
  RigCamera& cam2 = bad.mutable_camera(bad.FindCamera("cam2"));
  const Eigen::Quaterniond delta(
      Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d(1, 1, 0).normalized()));
  cam2.world_from_cam = cam2.world_from_cam * Rigid3d(delta, Eigen::Vector3d::Zero());
  const CalibrationReport rotated = BuildCalibrationReport(bad, {frame}, &truth, options);
  std::printf("%s", CalibrationReportToText(rotated).c_str());
  for (const PairReport& p : rotated.pairs) {
    const bool involves = p.reference == "cam2" || p.partner == "cam2";
    if (involves)
      EXPECT_GT(p.rectified_px.median, 2.0) << p.reference << "-" << p.partner;
    else
      EXPECT_LT(p.rectified_px.median, 0.5) << p.reference << "-" << p.partner;
  }
  for (const CameraReport& c : rotated.cameras) {
    if (c.camera == "cam2") {
      EXPECT_GT(c.reprojection_px.median, 2.0);
    }  // cam0's and cam4's depth seen through the bad pose
  }
  const cv::Mat png = DrawCalibrationReport(rotated);
  EXPECT_FALSE(png.empty());
}

}  // namespace
}  // namespace tp
