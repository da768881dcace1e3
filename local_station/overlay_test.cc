#include "local_station/overlay.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/test_support.h"

namespace tp::station {
namespace {

std::string SceneFile(const std::string& name) {
  return std::string(TP_SCENES_DIR) + "/" + name + ".yaml";
}

struct Fixture {
  Scene head = LoadScene(SceneFile("headcam_docking"));
  Scene remote = LoadScene(SceneFile("docking_remote"));
  OverlayOptions options;
  Fixture() {
    // The dock's bottom centre (remote world (0, 0.05, 0.75)) at robot (0.55, 0.25, 0.10).
    options.robot_from_world =
        Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.55, 0.20, -0.65));
  }
};

TEST(OverlayTest, DrawsTheLaptopOverTheTargetKeepsTheHandAndHidesTheRobot) {
  Fixture fx;
  Renderer renderer(fx.head);
  const PinholeCamera& cam = fx.head.camera("hmd").camera;
  OverlayRenderer overlay(cam, SelectObjects(fx.remote, {"docking_station"}),
                          SelectObjects(fx.head, {"robot_link"}, false), fx.options);
  int checked = 0;
  for (int frame : {10, 40, 78, 107}) {
    const double t = fx.head.TimeOfFrame(frame);
    renderer.SetTime(t);
    RenderOutput cam_img;
    renderer.RenderCamera("hmd", frame, {}, &cam_img);
    const Rigid3d cam_from_robot = fx.head.Transform("hmd", "robot", t);
    const Rigid3d cam_from_fiducials = fx.head.Transform("hmd", "fiducials", t);
    OverlayFrame out;
    overlay.Render(cam_img.image, cam_from_robot, cam_from_fiducials,
                   fx.head.Transform("robot", "tool", t), &out);
    ASSERT_EQ(out.side_by_side.cols, 2 * cam.width());
    EXPECT_GT(out.virtual_pixels, 5000) << frame;

    // Every fiducial pixel is covered by the virtual laptop (it is larger than the target), except
    // where the user's hand is in front.
    const cv::Mat markers = (cam_img.mask >= 20) & (cam_img.mask <= 23);
    cv::Mat changed;
    cv::absdiff(out.left, cam_img.image, changed);
    cv::cvtColor(changed, changed, cv::COLOR_BGR2GRAY);
    const cv::Mat covered = markers & (changed > 0);
    EXPECT_GE(cv::countNonZero(covered), 0.98 * cv::countNonZero(markers)) << frame;

    // The hand stays visible where it is in front of the laptop. Its shaded faces fall under the
    // skin test's luma floor (which keeps the skin-hued table out): measured 78-92 % of its pixels
    // kept over these frames (2026-12-13).
    const cv::Mat hand = cam_img.mask == 12;
    if (cv::countNonZero(hand) > 200) {
      const cv::Mat hand_kept = hand & (changed == 0);
      EXPECT_GE(cv::countNonZero(hand_kept), 0.7 * cv::countNonZero(hand)) << frame;
      ++checked;
    }
    // The robot's visible link is no longer shown: its pixels changed (inpainted or covered).
    const cv::Mat robot = cam_img.mask == 11;
    if (cv::countNonZero(robot) > 200) {
      cv::Mat robot_changed = robot & (changed > 10);
      EXPECT_GE(cv::countNonZero(robot_changed), 0.8 * cv::countNonZero(robot)) << frame;
    }
    // Second eye: the laptop's silhouette moves left by about f * offset / depth. Measured on its
    // left edge row by row (the silhouette is often clipped by the image border on the right).
    const cv::Mat lm = out.left_ids == overlay.laptop_id(),
                  rm = out.right_ids == overlay.laptop_id();
    std::vector<double> shifts;
    for (int v = 0; v < lm.rows; ++v) {
      int ul = -1, ur = -1;
      for (int u = 0; u < lm.cols && (ul < 0 || ur < 0); ++u) {
        if (ul < 0 && lm.at<uint8_t>(v, u)) ul = u;
        if (ur < 0 && rm.at<uint8_t>(v, u)) ur = u;
      }
      if (ul > 5 && ur > 5) shifts.push_back(ul - ur);
    }
    ASSERT_GT(shifts.size(), 20u) << frame;
    std::sort(shifts.begin(), shifts.end());
    const double shift = shifts[shifts.size() / 2];
    const double depth = (cam_from_fiducials * fx.options.fiducials_from_laptop.translation).z();
    const double expected = cam.fx() * fx.options.eye_offset_m / depth;
    // The edge lies up to half the laptop's tilted extent off the centre's depth: within 20 %.
    EXPECT_NEAR(shift, expected, 0.2 * expected) << frame;
  }
  EXPECT_GE(checked, 1);
}

TEST(OverlayTest, RejectsAnImageOfTheWrongSize) {
  Fixture fx;
  const PinholeCamera& cam = fx.head.camera("hmd").camera;
  OverlayRenderer overlay(cam, SelectObjects(fx.remote, {"docking_station"}), {}, fx.options);
  OverlayFrame out;
  EXPECT_THROW(overlay.Render(cv::Mat(10, 10, CV_8UC3), Rigid3d(), Rigid3d(), Rigid3d(), &out),
               InputError);
  EXPECT_THROW(SelectObjects(fx.remote, {"no_such_object"}), InputError);
}

TEST(OverlayTest, TheQualityPathMarksAFrameFromAnOldPoseStale) {
  const PinholeCamera cam(160, 120, 150, 150, 80, 60);
  OverlayRenderer overlay(cam, {}, {}, OverlayOptions());
  const cv::Mat image(120, 160, CV_8UC3, cv::Scalar::all(90));
  const Rigid3d behind(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -5));  // no laptop
  OverlayFrame fresh, old;
  overlay.Render(image, Rigid3d(), behind, Rigid3d(), &fresh);  // ages default to 0
  EXPECT_FALSE(fresh.stale);
  EXPECT_EQ(cv::norm(fresh.side_by_side(cv::Rect(0, 0, 160, 120)), image, cv::NORM_INF), 0);
  overlay.Render(image, Rigid3d(), behind, Rigid3d(), &old, {0.02, 0.4});
  EXPECT_TRUE(old.stale);
  EXPECT_EQ(old.arm_pose_age_s, 0.4);
  // The red border on both eyes of the side-by-side image.
  EXPECT_EQ(old.side_by_side.at<cv::Vec3b>(60, 2), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(old.side_by_side.at<cv::Vec3b>(60, 160 + 2), cv::Vec3b(0, 0, 255));
  EXPECT_THAT(InputErrorMessage([&] {
                overlay.Render(image, Rigid3d(), behind, Rigid3d(), &old, {-1, 0});
              }),
              ::testing::HasSubstr("PoseAges.head_s = -1"));
}

TEST(OptionsCheckTest, OverlayOptionsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(OverlayOptions().Check());
  auto with = [](auto change) {
    OverlayOptions o;
    change(o);
    return InputErrorMessage([&] { o.Check(); });
  };
  EXPECT_THAT(with([](auto& o) { o.robot_from_world.translation.y() = NAN; }),
              HasSubstr("OverlayOptions.robot_from_world"));
  EXPECT_THAT(with([](auto& o) { o.laptop_size.z() = 0; }),
              HasSubstr("OverlayOptions.laptop_size"));
  EXPECT_THAT(with([](auto& o) { o.fiducials_from_laptop.rotation.coeffs().setZero(); }),
              HasSubstr("OverlayOptions.fiducials_from_laptop"));
  EXPECT_THAT(with([](auto& o) { o.eye_offset_m = INFINITY; }),
              HasSubstr("OverlayOptions.eye_offset_m"));
  EXPECT_THAT(with([](auto& o) { o.skin_ycrcb_min[1] = 200; }),
              HasSubstr("OverlayOptions.skin_ycrcb_min[1] = 200"));
  EXPECT_THAT(with([](auto& o) { o.virtual_alpha = 1.5; }),
              HasSubstr("OverlayOptions.virtual_alpha = 1.5"));
  OverlayOptions bad;
  bad.virtual_alpha = NAN;
  EXPECT_THAT(InputErrorMessage(
                  [&] { OverlayRenderer r(PinholeCamera(64, 48, 60, 60, 32, 24), {}, {}, bad); }),
              HasSubstr("OverlayOptions.virtual_alpha"));
}

}  // namespace
}  // namespace tp::station
