#include "local_station/registration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/check.h"
#include "core/test_support.h"
#include "core/yaml.h"
#include "datasets/synthetic/renderer.h"

namespace tp::station {
namespace {

using ::testing::HasSubstr;

std::string SceneFile(const std::string& name) {
  return std::string(TP_SCENES_DIR) + "/" + name + ".yaml";
}

// Over the synthetic head sequence, the registered poses match the ground truth: cam_from_fiducials
// directly, and cam_from_robot through the arm's pose (ground truth here) and the hand-eye
// transform.
TEST(RegistrationTest, MatchesGroundTruthOnTheSyntheticHeadSequence) {
  const Scene scene = LoadScene(SceneFile("headcam_docking"));
  Renderer renderer(scene);
  RegistrationOptions opts;
  // fiducials_from_tool: the hand-eye transform, known exactly in the synthetic world.
  opts.fiducials_from_tool = scene.Transform("fiducials", "tool", 0);
  const SceneCamera& cam = scene.camera("hmd");
  VisualRegistration reg(cam.camera, SceneTargetLayout(scene), opts);
  PoseStream robot_from_tool{"robot_from_tool", {}};
  for (int f = 0; f < 60; ++f)
    robot_from_tool.poses.push_back(
        {f, scene.TimeOfFrame(f), scene.Transform("robot", "tool", scene.TimeOfFrame(f))});
  PoseStreamToolSource tool(robot_from_tool);
  RegistrationOutput out;
  RenderOutput img;
  int valid = 0;
  std::vector<double> rot_deg, trans_mm, robot_trans_mm;
  for (int f = 0; f < 60; ++f) {
    const double t = scene.TimeOfFrame(f);
    renderer.SetTime(t);
    renderer.RenderCamera("hmd", f, {}, &img);
    reg.Process(img.image, f, t, &tool, &out);
    if (!out.pose_valid) continue;
    ++valid;
    const Rigid3d truth = scene.Transform("hmd", "fiducials", t);
    rot_deg.push_back(RotationAngleBetween(out.cam_from_fiducials.rotation, truth.rotation) * 180 /
                      M_PI);
    trans_mm.push_back(1000 * (out.cam_from_fiducials.translation - truth.translation).norm());
    ASSERT_TRUE(out.has_robot);
    const Rigid3d robot_truth = scene.Transform("hmd", "robot", t);
    robot_trans_mm.push_back(1000 *
                             (out.cam_from_robot.translation - robot_truth.translation).norm());
  }
  EXPECT_EQ(valid, 60);  // every frame gives a pose (hidden fiducials are predicted)
  std::sort(rot_deg.begin(), rot_deg.end());
  std::sort(trans_mm.begin(), trans_mm.end());
  std::sort(robot_trans_mm.begin(), robot_trans_mm.end());
  std::printf("registration: valid %d, median rot %.3f deg, trans %.3f mm, robot trans %.3f mm\n",
              valid, rot_deg[rot_deg.size() / 2], trans_mm[trans_mm.size() / 2],
              robot_trans_mm[robot_trans_mm.size() / 2]);
  // Centroids good to ~0.1 px on a 0.17 m target at 0.3-0.7 m, refined by Ceres: measured medians
  // 0.013 deg, 0.083 mm and 0.16 mm (2026-12-13); bounds about 4x those.
  EXPECT_LT(rot_deg[rot_deg.size() / 2], 0.05);
  EXPECT_LT(trans_mm[trans_mm.size() / 2], 0.3);
  // The robot base is ~0.6 m from the target: rotation errors lever up the translation.
  EXPECT_LT(robot_trans_mm[robot_trans_mm.size() / 2], 0.6);
}

TEST(RegistrationTest, KeepsTheLastPoseWhileLost) {
  const Scene scene = LoadScene(SceneFile("headcam_docking"));
  Renderer renderer(scene);
  VisualRegistration reg(scene.camera("hmd").camera, SceneTargetLayout(scene));
  RegistrationOutput out;
  RenderOutput img;
  renderer.SetTime(0);
  renderer.RenderCamera("hmd", 0, {}, &img);
  reg.Process(img.image, 0, 0, nullptr, &out);
  ASSERT_TRUE(out.pose_valid);
  const Rigid3d seen = out.cam_from_fiducials;
  const cv::Mat black(img.image.size(), CV_8UC3, cv::Scalar::all(0));
  for (int f = 1; f <= 6; ++f) reg.Process(black, f, f / 20.0, nullptr, &out);
  EXPECT_EQ(out.target, TargetState::kLost);
  EXPECT_FALSE(out.pose_valid);
  EXPECT_TRUE(out.pose_stale);
  EXPECT_EQ(out.cam_from_fiducials.translation, seen.translation);
  EXPECT_FALSE(out.has_robot);  // no arm pose source
}

TEST(RegistrationTest, LayoutErrors) {
  std::array<Eigen::Vector3d, 4> c = {Eigen::Vector3d(-0.1, -0.05, 0),
                                      Eigen::Vector3d(0.1, -0.05, 0), Eigen::Vector3d(0.1, 0.05, 0),
                                      Eigen::Vector3d(-0.1, 0.05, 0)};
  const TargetLayout ok = MakeTargetLayout(c, "target");
  EXPECT_NEAR(ok.side_01, 0.2, 1e-15);
  EXPECT_NEAR(ok.side_12, 0.1, 1e-15);
  auto bad = c;
  bad[2].x() = 0.15;  // a trapezoid
  EXPECT_THAT(InputErrorMessage([&] { MakeTargetLayout(bad, "markers.yaml"); }),
              HasSubstr("markers.yaml: the four fiducials do not form a rectangle"));
  const std::string dir = testing::MakeTempDir("tp_layout");
  WriteTextFile(dir + "/markers.yaml",
                "markers:\n  - {name: fiducial0, frame: fiducials, center: [0, 0, 0]}\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadTargetLayout(dir + "/markers.yaml"); }),
              HasSubstr("no marker 'fiducial1' in frame 'fiducials'"));
}

TEST(OptionsCheckTest, RegistrationOptionsNameTheField) {
  EXPECT_NO_THROW(RegistrationOptions().Check());
  RegistrationOptions o;
  o.fiducials_from_tool.translation.x() = NAN;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }),
              HasSubstr("RegistrationOptions.fiducials_from_tool"));
  o = {};
  o.fiducials_from_tool.rotation.coeffs() << 0, 0, 0, 2;  // not a unit quaternion
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }),
              HasSubstr("RegistrationOptions.fiducials_from_tool"));
  // Nested options: the tracker's and the flip check's.
  o = {};
  o.tracker.alpha = 2;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("TrackerOptions.alpha = 2"));
  o = {};
  o.flip.ambiguity_ratio = -1;
  const std::array<Eigen::Vector3d, 4> c = {
      Eigen::Vector3d(-0.1, -0.05, 0), Eigen::Vector3d(0.1, -0.05, 0),
      Eigen::Vector3d(0.1, 0.05, 0), Eigen::Vector3d(-0.1, 0.05, 0)};
  const PinholeCamera cam(64, 48, 60, 60, 32, 24);
  EXPECT_THAT(
      InputErrorMessage([&] { VisualRegistration r(cam, MakeTargetLayout(c, "target"), o); }),
      HasSubstr("FlipOptions.ambiguity_ratio = -1"));
}

}  // namespace
}  // namespace tp::station
