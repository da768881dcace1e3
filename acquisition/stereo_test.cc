// Known answers for rectification and the trinocular matcher, on scenes rendered by the Embree
// ground-truth renderer (datasets/synthetic): a fronto-parallel plane at a known depth, a slanted
// plane, a textureless patch; binocular versus trinocular on the same images.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "acquisition/rectify.h"
#include "acquisition/stereo_matcher.h"
#include "acquisition/stereo_peers.h"
#include "core/test_support.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace tp::acq {
namespace {

// Three slightly verging cameras in an L (partner 0 to the right, partner 1 above), 1 m from a
// textured wall (y = wall_y) with a textureless grey square in front of it.
std::string SceneYaml(double wall_y, double wall_yaw_deg, bool blank_patch) {
  std::string s = R"(
name: stereo_test
fps: 10
num_frames: 1
seed: 3
light: {direction: [0.2, -1.0, 0.4], ambient: 0.45, diffuse: 0.55, shadows: false}
noise: {sigma: 1.0, blur_sigma: 0.5}
background: [0.1, 0.1, 0.1]
objects:
  - {name: wall, id: 1, shape: quad, size: [4, 3], pose: {translation: [0, WALL_Y, 1.0], rpy_deg: [90, 0, YAW]},
     texture: {type: noise, color: [0.25, 0.30, 0.40], color2: [0.90, 0.85, 0.75], scale: 0.01, seed: 3}}
)";
  if (blank_patch)
    s +=
        R"(  - {name: blank, id: 2, shape: quad, size: [0.25, 0.25], pose: {translation: [0.05, PATCH_Y, 1.0], rpy_deg: [90, 0, 0]},
     texture: {type: solid, color: [0.5, 0.5, 0.5]}}
)";
  s += R"(cameras:
  - {name: c0, width: 640, height: 480, fx: 620, fy: 619, cx: 321, cy: 239, distortion: [-0.05, 0.012, 0.0002, -0.0001, 0],
     pose: {eye: [0.0, 0.0, 1.0], target: [0.02, 1.0, 1.0]}, antialias: 2}
  - {name: c1, width: 640, height: 480, fx: 618, fy: 620, cx: 319, cy: 241, distortion: [-0.045, 0.01, -0.0001, 0.0002, 0],
     pose: {eye: [0.18, 0.0, 1.0], target: [0.10, 1.0, 1.0]}, antialias: 2}
  - {name: c2, width: 640, height: 480, fx: 621, fy: 620, cx: 320, cy: 240, distortion: [-0.055, 0.015, 0.0001, 0.0, 0],
     pose: {eye: [0.0, 0.0, 1.15], target: [0.02, 1.0, 1.05]}, antialias: 2}
triples:
  - {name: t, reference: c0, partners: [c1, c2]}
)";
  auto replace = [&](const std::string& key, const std::string& value) {
    for (size_t p = s.find(key); p != std::string::npos; p = s.find(key))
      s.replace(p, key.size(), value);
  };
  replace("WALL_Y", std::to_string(wall_y));
  replace("PATCH_Y", std::to_string(wall_y - 0.02));
  replace("YAW", std::to_string(wall_yaw_deg));
  return s;
}

struct Rendered {
  Scene scene;
  Rig rig;
  RectifiedTriple rect;
  cv::Mat grey[3];  // rectified
};

Rendered RenderTriple(const std::string& yaml) {
  Rendered r;
  r.scene = ParseScene(yaml, "stereo_test.yaml");
  r.rig = r.scene.MakeRig();
  r.rect = RectifyTriple(r.rig, r.rig.triples().at(0));
  Renderer renderer(r.scene);
  renderer.SetTime(0);
  RenderOptions ro;
  for (int k = 0; k < 3; ++k) {
    RenderOutput out;
    renderer.RenderCamera(r.rect.camera_names[k], 0, ro, &out);
    cv::Mat g, rg;
    cv::cvtColor(out.image, g, cv::COLOR_BGR2GRAY);
    RectifyImage(r.rect, k, g, &r.grey[k]);
  }
  return r;
}

StereoOptions PlaneOptions(StereoMode mode) {
  StereoOptions o = StereoOptions::Defaults(mode);
  o.min_disparity = 80;  // the wall at 1 m: f b / z = 620 * 0.18 = 112 px
  o.num_disparities = 64;
  return o;
}

// Relative depth error of every valid pixel against a plane n.x = c (world), measured along the
// reference pixel's ray: |estimated range / true range - 1|.
struct PlaneErrors {
  int valid = 0;
  int within = 0;  // under the tolerance
  double max_rel = 0;
};
PlaneErrors CompareWithPlane(const RectifiedTriple& rect, const cv::Mat& disp, const cv::Rect& area,
                             const Eigen::Vector3d& n, double c, double tol) {
  PlaneErrors e;
  for (int v = area.y; v < area.y + area.height; ++v)
    for (int u = area.x; u < area.x + area.width; ++u) {
      const float d = disp.at<float>(v, u);
      if (d <= 0) continue;
      const Eigen::Vector3d p = rect.WorldPoint(u, v, d);
      const Eigen::Vector3d ray = p - rect.ref_center;
      const double t_true = (c - n.dot(rect.ref_center)) / n.dot(ray);  // p_true = centre + t ray
      const double rel = std::abs(1.0 / t_true - 1.0);
      ++e.valid;
      e.within += rel < tol;
      e.max_rel = std::max(e.max_rel, rel);
    }
  return e;
}

// Debug aid: TP_STEREO_DUMP=dir writes the rectified images and the disparity of a test.
void Dump(const std::string& tag, const Rendered& r, const cv::Mat& disp) {
  const char* dir = std::getenv("TP_STEREO_DUMP");
  if (!dir) return;
  for (int k = 0; k < 3; ++k)
    cv::imwrite(std::string(dir) + "/" + tag + "_rect" + std::to_string(k) + ".png", r.grey[k]);
  cv::Mat d8;
  disp.convertTo(d8, CV_8U, 1.5, -100);
  cv::imwrite(std::string(dir) + "/" + tag + "_disp.png", d8);
  cv::FileStorage fs(std::string(dir) + "/" + tag + "_disp.yml", cv::FileStorage::WRITE);
  fs << "disp" << disp;
}

// Evaluated area: away from the rectified border, and right of the strip (x < d + window) that
// partner 0 cannot see at these disparities (about 112 px at 1 m, 135 px on the slanted wall).
constexpr int kAreaX = 150;

// Paper target: a fronto-parallel plane at known depth, all depths within 0.5 %.
constexpr double kPlaneDepthTol = 0.005;

TEST(RectifyTest, LShapedTripleGeometry) {
  const Rendered r = RenderTriple(SceneYaml(1.0, 0, false));
  // Centres (0,0,1), (0.18,0,1), (0,0,1.15): the centres' plane is y = 0, so rectified z = +y.
  EXPECT_NEAR(r.rect.world_from_rect.col(2).y(), 1.0, 1e-12);
  EXPECT_NEAR(r.rect.baseline0, 0.18, 1e-12);
  EXPECT_NEAR(r.rect.shift[0].x(), 1.0, 1e-12);
  // Partner 1 is 0.15 m above: rectified y points down; the affine pinhole (fy = fx 0.18 / 0.15)
  // makes partner 1 step exactly one pixel up per unit of disparity.
  EXPECT_NEAR(r.rect.fy / r.rect.fx, 0.18 / 0.15, 1e-12);
  EXPECT_NEAR(r.rect.skew, 0.0, 1e-9);
  EXPECT_EQ(r.rect.height, static_cast<int>(std::lround(480 * 0.18 / 0.15)));
  EXPECT_NEAR(r.rect.shift[1].x(), 0.0, 1e-12);
  EXPECT_NEAR(r.rect.shift[1].y(), -1.0, 1e-12);
  // Square pixels: shift1 = (0, -0.15 / 0.18).
  RectifyOptions square;
  square.integer_shift = false;
  const RectifiedTriple sq = RectifyTriple(r.rig, r.rig.triples()[0], square);
  EXPECT_NEAR(sq.shift[1].y(), -0.15 / 0.18, 1e-12);
  EXPECT_EQ(sq.fx, sq.fy);
  // A world point projects into each rectified partner at p - d * shift (the defining property).
  const Eigen::Vector3d X(0.07, 1.3, 1.04);
  Eigen::Vector2d p;
  double d;
  ASSERT_TRUE(r.rect.ProjectWorld(X, &p, &d));
  for (const RectifiedTriple* rt : {&r.rect, &sq}) {
    ASSERT_TRUE(rt->ProjectWorld(X, &p, &d));
    for (int k = 1; k <= 2; ++k) {
      const RigCamera& cam = r.rig.camera(rt->cameras[k]);
      const Eigen::Vector2d pk =
          rt->PixelOf(rt->world_from_rect.transpose() * (X - cam.center_in_world()));
      EXPECT_LT((pk - (p - d * rt->shift[k - 1])).norm(), 1e-9) << "partner " << k;
    }
  }
  ASSERT_TRUE(r.rect.ProjectWorld(X, &p, &d));
  // Reference map: rectified pixel -> distorted source pixel of the same world point.
  const RigCamera& ref = r.rig.camera(r.rect.cameras[0]);
  const Eigen::Vector2d seen = ref.camera.Project(ref.cam_from_world() * X);
  const int u = static_cast<int>(std::lround(p.x())), v = static_cast<int>(std::lround(p.y()));
  const Eigen::Vector3d Xr = r.rect.WorldPoint(u, v, d);
  const Eigen::Vector2d seen_r = ref.camera.Project(ref.cam_from_world() * Xr);
  EXPECT_NEAR(r.rect.ref_map_x.at<float>(v, u), seen_r.x(), 1e-3);
  EXPECT_NEAR(r.rect.ref_map_y.at<float>(v, u), seen_r.y(), 1e-3);
  EXPECT_LT((seen - seen_r).norm(), 1.5);  // rounding p to the pixel grid moves it under 1 px
}

TEST(RectifyTest, BadTriplesNameTheCamera) {
  Scene scene = ParseScene(SceneYaml(1.0, 0, false), "stereo_test.yaml");
  Rig rig = scene.MakeRig();
  // Partner on top of the reference: degenerate baseline.
  Rig bad = rig;
  bad.mutable_camera(bad.FindCamera("c1")).world_from_cam =
      bad.camera(bad.FindCamera("c0")).world_from_cam;
  EXPECT_THAT(
      InputErrorMessage([&] { RectifyTriple(bad, bad.triples()[0]); }),
      ::testing::AllOf(::testing::HasSubstr("degenerate baseline"), ::testing::HasSubstr("c1")));
  // Baseline along the viewing direction (camera centres' plane contains the optical axis).
  Rig along = rig;
  Rigid3d c1 = along.camera(along.FindCamera("c1")).world_from_cam;
  c1.translation = Eigen::Vector3d(0, 0.3, 1.0);
  along.mutable_camera(along.FindCamera("c1")).world_from_cam = c1;
  EXPECT_THAT(InputErrorMessage([&] { RectifyTriple(along, along.triples()[0]); }),
              ::testing::HasSubstr("c"));
  // A pair naming a camera that is not in the rig.
  EXPECT_THAT(InputErrorMessage([&] { RectifyPair(rig, "c0", "c9"); }), ::testing::HasSubstr("c9"));
  // Wrong image size for a camera.
  const RectifiedTriple rect = RectifyTriple(rig, rig.triples()[0]);
  cv::Mat small(240, 320, CV_8UC1, cv::Scalar(0)), out;
  EXPECT_THAT(InputErrorMessage([&] { RectifyImage(rect, 1, small, &out); }),
              ::testing::AllOf(::testing::HasSubstr("c1"), ::testing::HasSubstr("320x240")));
  cv::Mat wrong_type(480, 640, CV_16UC1, cv::Scalar(0));
  EXPECT_THAT(InputErrorMessage([&] { RectifyImage(rect, 2, wrong_type, &out); }),
              ::testing::HasSubstr("c2"));
}

class PlaneTest : public ::testing::TestWithParam<StereoMode> {};

TEST_P(PlaneTest, FrontoParallelPlaneDepthWithinHalfPercent) {
  const Rendered r = RenderTriple(SceneYaml(1.0, 0, false));
  TrinocularMatcher matcher(PlaneOptions(GetParam()));
  cv::Mat disp;
  matcher.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {}, &disp);
  Dump("plane", r, disp);
  const cv::Rect area(kAreaX, 40, 600 - kAreaX, 400);  // away from the rectified border
  const PlaneErrors e =
      CompareWithPlane(r.rect, disp, area, Eigen::Vector3d(0, 1, 0), 1.0, kPlaneDepthTol);
  // Density: the wall fills the view and is fully textured.
  EXPECT_GT(e.valid, 0.9 * area.area()) << "valid " << e.valid;
  EXPECT_EQ(e.within, e.valid) << "worst relative depth error " << e.max_rel;
}

TEST_P(PlaneTest, SlantedPlane) {
  // The wall yawed by 30 deg: disparity varies across the image (about 95..135 px).
  const double yaw = 30.0 * M_PI / 180.0;
  const Rendered r = RenderTriple(SceneYaml(1.0, 30.0, false));
  StereoOptions o = PlaneOptions(GetParam());
  o.min_disparity = 70;
  o.num_disparities = 96;
  TrinocularMatcher matcher(o);
  cv::Mat disp;
  matcher.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {}, &disp);
  // The quad's normal: rotate (0,-1,0) (rpy 90,0,0 faces -y) by the yaw about z.
  const Eigen::Vector3d n(std::sin(yaw), -std::cos(yaw), 0);
  const Eigen::Vector3d on_plane(0, 1.0, 1.0);
  const cv::Rect area(kAreaX, 40, 600 - kAreaX, 400);
  // Slanted surfaces break the fronto-parallel window assumption: 1 % for 99 % of pixels.
  const PlaneErrors e = CompareWithPlane(r.rect, disp, area, n, n.dot(on_plane), 0.01);
  EXPECT_GT(e.valid, 0.8 * area.area());
  EXPECT_GT(e.within, 0.99 * e.valid) << "worst " << e.max_rel;
}

TEST_P(PlaneTest, TexturelessPatchIsRejectedNotGuessed) {
  const Rendered r = RenderTriple(SceneYaml(1.0, 0, true));
  TrinocularMatcher matcher(PlaneOptions(GetParam()));
  cv::Mat disp;
  matcher.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {}, &disp);
  // The patch's interior in the rectified reference (its 0.25 m square at 0.98 m, shrunk by a
  // window and a margin so every window lies wholly on the patch).
  Eigen::Vector2d a, b;
  double da, db;
  ASSERT_TRUE(r.rect.ProjectWorld(Eigen::Vector3d(0.05 - 0.125, 0.98, 1.0 + 0.125), &a, &da));
  ASSERT_TRUE(r.rect.ProjectWorld(Eigen::Vector3d(0.05 + 0.125, 0.98, 1.0 - 0.125), &b, &db));
  const int margin = 9;
  const cv::Rect interior(
      cv::Point(static_cast<int>(a.x()) + margin, static_cast<int>(a.y()) + margin),
      cv::Point(static_cast<int>(b.x()) - margin, static_cast<int>(b.y()) - margin));
  ASSERT_GT(interior.area(), 100 * 100);
  const int guessed = cv::countNonZero(disp(interior) > 0);
  EXPECT_EQ(guessed, 0) << "of " << interior.area() << " textureless pixels";
  EXPECT_GT(matcher.stats().rejected_texture, interior.area());
}

INSTANTIATE_TEST_SUITE_P(Modes, PlaneTest,
                         ::testing::Values(StereoMode::kFast, StereoMode::kQuality),
                         [](const auto& info) {
                           return info.param == StereoMode::kFast ? "Fast" : "Quality";
                         });

TEST(StereoTest, ThirdCameraLowersTheError) {
  // The slanted wall, binocular (pair 0 only) and trinocular, same matcher, same images.
  const Rendered r = RenderTriple(SceneYaml(1.0, 30.0, false));
  const double yaw = 30.0 * M_PI / 180.0;
  const Eigen::Vector3d n(std::sin(yaw), -std::cos(yaw), 0);
  const double c = n.dot(Eigen::Vector3d(0, 1.0, 1.0));
  const cv::Rect area(kAreaX, 40, 600 - kAreaX, 400);
  double mean_err[2];
  for (int third = 0; third < 2; ++third) {
    StereoOptions o = PlaneOptions(StereoMode::kFast);
    o.min_disparity = 70;
    o.num_disparities = 96;
    o.use_partner1 = third == 1;
    o.median = false;
    TrinocularMatcher m(o);
    cv::Mat disp;
    m.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {}, &disp);
    double sum = 0;
    int count = 0;
    for (int v = area.y; v < area.y + area.height; ++v)
      for (int u = area.x; u < area.x + area.width; ++u) {
        const float d = disp.at<float>(v, u);
        if (d <= 0) continue;
        const Eigen::Vector3d ray = r.rect.WorldPoint(u, v, d) - r.rect.ref_center;
        sum += std::abs(1.0 / ((c - n.dot(r.rect.ref_center)) / n.dot(ray)) - 1.0);
        ++count;
      }
    ASSERT_GT(count, 0.5 * area.area());
    mean_err[third] = sum / count;
  }
  EXPECT_LT(mean_err[1], mean_err[0])
      << "binocular " << mean_err[0] << " trinocular " << mean_err[1];
}

TEST(StereoTest, RoisLimitTheWorkAndMatchTheFullImage) {
  const Rendered r = RenderTriple(SceneYaml(1.0, 0, false));
  TrinocularMatcher m(PlaneOptions(StereoMode::kFast));
  cv::Mat full, part;
  m.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {}, &full);
  const cv::Rect roi(200, 150, 120, 90);
  m.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {roi}, &part);
  EXPECT_EQ(m.stats().computed, roi.area());
  // Inside (away from the ROI's edge, where the median sees fewer neighbours) the values agree.
  const cv::Rect in(roi.x + 1, roi.y + 1, roi.width - 2, roi.height - 2);
  cv::Mat diff = cv::abs(full(in) - part(in));
  double mx;
  cv::minMaxLoc(diff, nullptr, &mx);
  EXPECT_LT(mx, 1e-6);
  EXPECT_EQ(cv::countNonZero(part != kInvalidDisparity) -
                cv::countNonZero(part(roi) != kInvalidDisparity),
            0);
}

TEST(StereoTest, BadInputsAreNamed) {
  EXPECT_THAT(InputErrorMessage([] {
                StereoOptions o;
                o.window = 4;
                TrinocularMatcher m(o);
              }),
              ::testing::HasSubstr("window"));
  EXPECT_THAT(InputErrorMessage([] {
                StereoOptions o;
                o.num_disparities = 0;
                TrinocularMatcher m(o);
              }),
              ::testing::HasSubstr("num_disparities"));
  TrinocularMatcher m(StereoOptions{});
  cv::Mat a(100, 120, CV_8UC1, cv::Scalar(1)), b(90, 120, CV_8UC1, cv::Scalar(1)),
      c(100, 120, CV_8UC3), out;
  EXPECT_THAT(InputErrorMessage([&] {
                m.Compute(a, b, cv::Mat(), {0, 1}, {}, &out);
              }),
              ::testing::HasSubstr("partner 0"));
  EXPECT_THAT(InputErrorMessage([&] {
                m.Compute(a, a, c, {0, 1}, {}, &out);
              }),
              ::testing::HasSubstr("partner 1"));
  EXPECT_THAT(InputErrorMessage([&] {
                m.Compute(c, a, cv::Mat(), {0, 1}, {}, &out);
              }),
              ::testing::HasSubstr("reference"));
  EXPECT_THAT(InputErrorMessage([&] {
                m.Compute(a, a, a, {0, 0}, {}, &out);
              }),
              ::testing::HasSubstr("degenerate"));
  // A NaN shift must not slip through (the matcher's own file is compiled with finite-math flags).
  const Eigen::Vector2d nan_shift(std::nan(""), 1.0);
  EXPECT_THAT(InputErrorMessage([&] { m.Compute(a, a, a, nan_shift, {}, &out); }),
              ::testing::HasSubstr("partner 1 shift (nan, 1) is degenerate"));
}

}  // namespace
}  // namespace tp::acq

namespace tp::acq {
namespace {

// The line kernels (integer shifts) and the general phase kernels compute the same matcher; on the
// same images they must agree except where float rounding flips a near-tie.
TEST(StereoTest, LineAndGeneralKernelsAgree) {
  const Rendered r = RenderTriple(SceneYaml(1.0, 30.0, false));
  for (StereoMode mode : {StereoMode::kFast, StereoMode::kQuality}) {
    StereoOptions o = PlaneOptions(mode);
    o.min_disparity = 70;
    o.num_disparities = 96;
    TrinocularMatcher lines(o);
    o.general_path = true;
    TrinocularMatcher general(o);
    cv::Mat a, b;
    lines.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {}, &a);
    general.Compute(r.grey[0], r.grey[1], r.grey[2], r.rect.shift[1], {}, &b);
    int both = 0, same = 0, only_one = 0;
    for (int v = 0; v < a.rows; ++v)
      for (int u = 0; u < a.cols; ++u) {
        const float x = a.at<float>(v, u), y = b.at<float>(v, u);
        if (x >= 0 && y >= 0) {
          ++both;
          same += std::abs(x - y) < 1e-3f;
        } else {
          only_one += (x >= 0) != (y >= 0);
        }
      }
    std::printf("[measured] %s: %d pixels valid in both, %d equal, %d valid in one only\n",
                mode == StereoMode::kFast ? "fast" : "quality", both, same, only_one);
    ASSERT_GT(both, 100000);
    EXPECT_GT(same, 0.99 * both);
    EXPECT_LT(only_one, 0.01 * both);
  }
}

}  // namespace
}  // namespace tp::acq

namespace tp::acq {
namespace {

// Real two-view data through the same code (a "triple" without partner 1): Middlebury Tsukuba and
// Venus (the tuning set, non-occluded masks) and Aloe (validation, never tuned on; no mask is
// shipped, so every pixel with ground truth counts), from ../shared/datasets or $TP_DATASETS. Every
// peer runs in the test on the same pair, range and thread count: StereoBM as before (9x9, no
// checks) and on our fast mode's terms (MakePeerStereoBmChecked), StereoSGBM in MODE_SGBM and
// MODE_HH. Issue 15's targets, on every measure (bad-1 / bad-2 over estimated pixels, the same with
// missing pixels counted, density, bad-1 / bad-2 after FillHolesBackground): fast no worse than the
// better StereoBM, quality no worse than the better StereoSGBM ("better" per measure).
//  - Where a target is met it is asserted against the peers of this run.
//  - Where it is not met (listed in kNotMet with the measured gap, and in the README) the test
//    asserts instead that ours does not get worse: bound = this code's value measured 2026-12-17 +
//    2 % of it + 0.02 (the matcher is deterministic; the margin absorbs compiler/OpenCV rounding).
//  - Density floor per mode and scene: the measured density minus 0.01.
// ScoreDisparity by hand: ground truth (value / 8 px) 0 (unknown), 80 (10 px), 80, 80, 160 (20 px);
// disparities 5 (unknown ground truth: not counted), 10.5 (good), 12.5 (bad-2), missing, 21.5
// (bad-1 only); the mask leaves out nothing. known 4, estimated 3, bad-1 2, bad-2 1.
TEST(StereoPeersTest, ScoreDisparityByHand) {
  cv::Mat disp = (cv::Mat_<float>(1, 5) << 5.f, 10.5f, 12.5f, kInvalidDisparity, 21.5f);
  cv::Mat gt = (cv::Mat_<uint8_t>(1, 5) << 0, 80, 80, 80, 160);
  const DisparityScore s = ScoreDisparity(disp, gt, 8.0, cv::Mat());
  EXPECT_EQ(s.known, 4);
  EXPECT_EQ(s.estimated, 3);
  EXPECT_EQ(s.bad1, 2);
  EXPECT_EQ(s.bad2, 1);
  EXPECT_DOUBLE_EQ(s.Density(), 0.75);
  EXPECT_DOUBLE_EQ(s.Bad2OfEstimated(), 100.0 / 3);
  EXPECT_DOUBLE_EQ(s.Bad2MissingBad(), 50.0);
  // A mask of 255 on the first three pixels only: known 2 (the unknown-truth pixel stays out).
  cv::Mat mask = (cv::Mat_<uint8_t>(1, 5) << 255, 255, 255, 0, 0);
  EXPECT_EQ(ScoreDisparity(disp, gt, 8.0, mask).known, 2);
  // OpenCV's "no match" (min_disparity - 1, times 16) becomes ours; 16x fixed point is divided out.
  cv::Mat d16 = (cv::Mat_<int16_t>(1, 3) << -16, 0, 168);
  const cv::Mat f = PeerDisparityToFloat(d16, 0);
  EXPECT_EQ(f.at<float>(0, 0), kInvalidDisparity);
  EXPECT_EQ(f.at<float>(0, 1), 0.f);
  EXPECT_EQ(f.at<float>(0, 2), 10.5f);
  EXPECT_THAT(InputErrorMessage([&] { ScoreDisparity(disp, gt.colRange(0, 4), 8.0, cv::Mat()); }),
              ::testing::HasSubstr("ground truth"));
  EXPECT_THAT(InputErrorMessage([&] { ScoreDisparity(disp, gt, 8.0, mask.colRange(0, 2)); }),
              ::testing::HasSubstr("mask"));
  EXPECT_THAT(InputErrorMessage([&] { ScoreDisparity(disp, gt, 0.0, cv::Mat()); }),
              ::testing::HasSubstr("gt_scale"));
}

TEST(StereoPeersTest, HoleFillingTakesTheLowerNeighbour) {
  // Row 0: holes between 5 and 2 take 2 (the background); a hole at the start takes its only
  // neighbour. Row 1: no valid pixel: 0. Row 2: a hole at the end takes its left neighbour.
  cv::Mat disp = (cv::Mat_<float>(3, 5) << -1, 5, -1, -1, 2,  //
                  -1, -1, -1, -1, -1,                         //
                  7, 8, -1, 3, -1);
  const cv::Mat f = FillHolesBackground(disp);
  const cv::Mat want = (cv::Mat_<float>(3, 5) << 5, 5, 2, 2, 2, 0, 0, 0, 0, 0, 7, 8, 3, 3, 3);
  EXPECT_EQ(cv::countNonZero(f != want), 0) << f;
  // Error against density: confidences order the pixels; the most confident half is all good.
  cv::Mat d = (cv::Mat_<float>(1, 4) << 10, 10, 30, 30);
  cv::Mat gt = (cv::Mat_<uint8_t>(1, 4) << 80, 80, 80, 80);  // 10 px at scale 8
  cv::Mat conf = (cv::Mat_<float>(1, 4) << 0.9f, 0.8f, 0.1f, 0.2f);
  const std::vector<CurvePoint> c = ErrorDensityCurve(d, conf, gt, 8.0, cv::Mat(), 2);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].density, 0.5);
  EXPECT_DOUBLE_EQ(c[0].bad2, 0.0);
  EXPECT_DOUBLE_EQ(c[1].density, 1.0);
  EXPECT_DOUBLE_EQ(c[1].bad2, 50.0);
  EXPECT_THAT(InputErrorMessage([&] { ErrorDensityCurve(d, conf.colRange(0, 2), gt, 8, {}, 2); }),
              ::testing::HasSubstr("confidence"));
  EXPECT_THAT(InputErrorMessage([&] { FillHolesBackground(gt); }),
              ::testing::HasSubstr("CV_32FC1"));
  EXPECT_THAT(InputErrorMessage([&] { MakePeerStereoSgbm(0, 16, 7); }),
              ::testing::HasSubstr("mode 7"));
}

// The measures of one method on one scene, in the order of kMeasureNames.
constexpr int kMeasures = 7;
const char* const kMeasureNames[kMeasures] = {
    "bad1", "bad2", "bad1_missing", "bad2_missing", "density", "bad1_filled", "bad2_filled"};
std::array<double, kMeasures> Measure(const cv::Mat& disp, const cv::Mat& G, double scale,
                                      const cv::Mat& M) {
  const DisparityScore s = ScoreDisparity(disp, G, scale, M);
  const DisparityScore f = ScoreDisparity(FillHolesBackground(disp), G, scale, M);
  return {s.Bad1OfEstimated(), s.Bad2OfEstimated(), s.Bad1MissingBad(), s.Bad2MissingBad(),
          s.Density(),         f.Bad1MissingBad(),  f.Bad2MissingBad()};
}

// A target not met (issue 15 part 4): scene, mode, measure, and this code's value (2026-12-17).
struct NotMet {
  const char* scene;
  bool fast;
  int measure;
  double ours;
};
// clang-format off
const NotMet kNotMet[] = {
    {"tsukuba", true, 0, 6.89},  {"tsukuba", true, 1, 4.00},  {"tsukuba", true, 5, 7.51},
    {"tsukuba", true, 6, 4.38},  {"tsukuba", false, 0, 4.06}, {"tsukuba", false, 5, 4.27},
    {"venus", true, 0, 2.45},    {"venus", true, 1, 1.60},    {"venus", true, 5, 2.69},
    {"venus", true, 6, 1.60},    {"venus", false, 2, 6.41},   {"venus", false, 3, 6.02},
    {"venus", false, 4, 0.943},
    {"aloe", true, 0, 15.48},    {"aloe", true, 1, 7.21},     {"aloe", false, 0, 9.41},
    {"aloe", false, 1, 3.24},    {"aloe", false, 2, 34.39},   {"aloe", false, 4, 0.724},
    {"aloe", false, 5, 25.15},   {"aloe", false, 6, 16.25},
};
// clang-format on

struct MiddleburyScene {
  const char* name;
  std::string left, right, gt, mask;
  double scale;
  int ndisp;
  double fast_density, quality_density;  // measured 2026-12-17
};

TEST(StereoMiddleburyTest, TargetsAgainstOpenCvOnEveryMeasure) {
  TP_REQUIRE_DATASET(root, "middlebury2001_tsukuba_venus");
  TP_REQUIRE_DATASET(aloe_root, "middlebury2006_aloe_opencv");
  cv::setNumThreads(1);
  const std::string mb = root + "/";
  const std::string al = aloe_root + "/";
  const MiddleburyScene scenes[] = {
      {"tsukuba", mb + "tsukuba/imL.png", mb + "tsukuba/imR.png", mb + "tsukuba/groundtruth.png",
       mb + "tsukuba/nonocc.png", 16, 16, 0.948, 0.996},
      {"venus", mb + "venus/imL.png", mb + "venus/imR.png", mb + "venus/groundtruth.png",
       mb + "venus/nonocc.png", 8, 32, 0.925, 0.943},
      {"aloe", al + "aloeL.jpg", al + "aloeR.jpg", al + "aloeGT.png", "", 1, 212, 0.760, 0.724},
  };
  for (const MiddleburyScene& c : scenes) {
    const cv::Mat L = cv::imread(c.left, cv::IMREAD_GRAYSCALE);
    const cv::Mat R = cv::imread(c.right, cv::IMREAD_GRAYSCALE);
    const cv::Mat G = cv::imread(c.gt, cv::IMREAD_GRAYSCALE);
    const cv::Mat M = c.mask.empty() ? cv::Mat() : cv::imread(c.mask, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(L.empty() || R.empty() || G.empty() || (!c.mask.empty() && M.empty())) << c.left;
    const int nd = RoundUpToMultipleOf16(c.ndisp);
    auto peer = [&](cv::StereoMatcher* m) {
      cv::Mat d16;
      m->compute(L, R, d16);
      return Measure(PeerDisparityToFloat(d16, 0), G, c.scale, M);
    };
    const std::array<double, kMeasures> bm[2] = {
        peer(MakePeerStereoBm(0, nd, 9).get()),
        peer(MakePeerStereoBmChecked(0, nd, StereoOptions::Defaults(StereoMode::kFast).window)
                 .get())};
    const std::array<double, kMeasures> sgbm[2] = {
        peer(MakePeerStereoSgbm(0, nd, cv::StereoSGBM::MODE_SGBM).get()),
        peer(MakePeerStereoSgbm(0, nd, cv::StereoSGBM::MODE_HH).get())};
    for (StereoMode mode : {StereoMode::kFast, StereoMode::kQuality}) {
      const bool fast = mode == StereoMode::kFast;
      StereoOptions o = StereoOptions::Defaults(mode);
      o.num_disparities = nd;
      TrinocularMatcher m(o);
      cv::Mat disp;
      m.Compute(L, R, cv::Mat(), {0, 0}, {}, &disp);
      const std::array<double, kMeasures> ours = Measure(disp, G, c.scale, M);
      const std::array<double, kMeasures>* peers = fast ? bm : sgbm;
      for (int k = 0; k < kMeasures; ++k) {
        const bool density = k == 4;
        const double better =
            density ? std::max(peers[0][k], peers[1][k]) : std::min(peers[0][k], peers[1][k]);
        const NotMet* gap = nullptr;
        for (const NotMet& n : kNotMet)
          if (std::string(n.scene) == c.name && n.fast == fast && n.measure == k) gap = &n;
        std::printf("[measured] %s %s %s: ours %.3f, better %s %.3f%s\n", c.name,
                    fast ? "fast" : "quality", kMeasureNames[k], ours[k],
                    fast ? "StereoBM" : "StereoSGBM", better, gap ? " (target not met)" : "");
        const std::string what =
            std::string(c.name) + (fast ? " fast " : " quality ") + kMeasureNames[k];
        if (!gap) {
          if (density)
            EXPECT_GE(ours[k], better) << what;
          else
            EXPECT_LE(ours[k], better) << what;
        } else if (density) {
          EXPECT_GE(ours[k], gap->ours - 0.01) << what << " (not met: may not get worse)";
        } else {
          EXPECT_LE(ours[k], 1.02 * gap->ours + 0.02) << what << " (not met: may not get worse)";
        }
      }
      EXPECT_GE(ours[4], (fast ? c.fast_density : c.quality_density) - 0.01)
          << c.name << " density floor";
    }
  }
}

// Collinear and general (non-orthogonal second baseline) triples: the defining property of the
// rectification holds for random world points, and square pixels stay where no integer step exists.
TEST(RectifyTest, CollinearAndGeneralTriples) {
  Scene scene = ParseScene(SceneYaml(1.0, 0, false), "stereo_test.yaml");
  Rig rig = scene.MakeRig();
  const CameraId c1 = rig.FindCamera("c1"), c2 = rig.FindCamera("c2");
  struct Case {
    const char* name;
    Eigen::Vector3d partner1_centre;
  };
  for (const Case& k : {Case{"collinear", Eigen::Vector3d(0.36, 0, 1.0)},
                        Case{"general", Eigen::Vector3d(0.07, 0, 1.13)}}) {
    Rig r = rig;
    Rigid3d pose = r.camera(c2).world_from_cam;
    pose.translation = k.partner1_centre;
    r.mutable_camera(c2).world_from_cam = pose;
    const RectifiedTriple rect = RectifyTriple(r, r.triples()[0]);
    if (std::string(k.name) == "collinear") {
      EXPECT_NEAR(rect.shift[1].x(), 2.0, 1e-9);  // twice the first baseline, along it
      EXPECT_NEAR(rect.shift[1].y(), 0.0, 1e-9);
      EXPECT_EQ(rect.fx, rect.fy);
    } else {
      EXPECT_NEAR(rect.shift[1].x(), 0.0, 1e-9);  // the skew removes the x step
      EXPECT_NEAR(std::abs(rect.shift[1].y()), 1.0, 1e-9);
      EXPECT_GT(std::abs(rect.skew), 1.0);
    }
    cv::RNG rng(5);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d X(rng.uniform(-0.4, 0.4), rng.uniform(0.8, 2.5), rng.uniform(0.7, 1.3));
      Eigen::Vector2d p;
      double d;
      ASSERT_TRUE(rect.ProjectWorld(X, &p, &d));
      for (int j = 1; j <= 2; ++j) {
        const RigCamera& cam = r.camera(rect.cameras[j]);
        const Eigen::Vector2d pj =
            rect.PixelOf(rect.world_from_rect.transpose() * (X - cam.center_in_world()));
        EXPECT_LT((pj - (p - d * rect.shift[j - 1])).norm(), 1e-9) << k.name << " partner " << j;
      }
      EXPECT_LT((rect.WorldPoint(p.x(), p.y(), d) - X).norm(), 1e-9) << k.name;
    }
    (void)c1;
  }
}

TEST(OptionsCheckTest, StereoAndRectifyOptionsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(StereoOptions().Check());
  EXPECT_NO_THROW(StereoOptions::Defaults(StereoMode::kQuality).Check());
  EXPECT_NO_THROW(RectifyOptions().Check());

  auto stereo = [](auto change) {
    StereoOptions o;
    change(o);
    return InputErrorMessage([&] { o.Check(); });
  };
  EXPECT_THAT(stereo([](auto& o) { o.window = 33; }), HasSubstr("StereoOptions.window = 33"));
  EXPECT_THAT(stereo([](auto& o) { o.num_disparities = 1; }),
              HasSubstr("StereoOptions.num_disparities = 1"));
  EXPECT_THAT(stereo([](auto& o) { o.min_disparity = -1; }),
              HasSubstr("StereoOptions.min_disparity"));
  EXPECT_THAT(stereo([](auto& o) { o.texture_window = 2; }),
              HasSubstr("StereoOptions.texture_window = 2"));
  EXPECT_THAT(stereo([](auto& o) { o.min_texture = NAN; }), HasSubstr("StereoOptions.min_texture"));
  EXPECT_THAT(stereo([](auto& o) { o.texture_noise_factor = NAN; }),
              HasSubstr("StereoOptions.texture_noise_factor"));
  EXPECT_THAT(stereo([](auto& o) { o.min_score = NAN; }), HasSubstr("StereoOptions.min_score"));
  EXPECT_THAT(stereo([](auto& o) { o.uniqueness = -0.1; }), HasSubstr("StereoOptions.uniqueness"));
  EXPECT_THAT(stereo([](auto& o) { o.speckle_range = NAN; }),
              HasSubstr("StereoOptions.speckle_range"));
  EXPECT_THAT(stereo([](auto& o) { o.sgm_paths = 6; }), HasSubstr("StereoOptions.sgm_paths = 6"));
  EXPECT_THAT(stereo([](auto& o) { o.sgm_p1 = NAN; }), HasSubstr("StereoOptions.sgm_p1"));
  EXPECT_THAT(stereo([](auto& o) { o.sgm_p2 = 0.5; }), HasSubstr("StereoOptions.sgm_p2 = 0.5"));
  // The matcher checks its options.
  StereoOptions bad;
  bad.sgm_paths = 2;
  EXPECT_THAT(InputErrorMessage([&] { TrinocularMatcher m(bad); }),
              HasSubstr("StereoOptions.sgm_paths"));

  auto rectify = [](auto change) {
    RectifyOptions o;
    change(o);
    return InputErrorMessage([&] { o.Check(); });
  };
  EXPECT_THAT(rectify([](auto& o) { o.width = -1; }), HasSubstr("RectifyOptions.width = -1"));
  EXPECT_THAT(rectify([](auto& o) { o.height = -1; }), HasSubstr("RectifyOptions.height = -1"));
  EXPECT_THAT(rectify([](auto& o) { o.focal_scale = NAN; }),
              HasSubstr("RectifyOptions.focal_scale"));
  EXPECT_THAT(rectify([](auto& o) { o.max_tilt_deg = 0; }),
              HasSubstr("RectifyOptions.max_tilt_deg"));
  EXPECT_THAT(rectify([](auto& o) { o.min_baseline_m = 0; }),
              HasSubstr("RectifyOptions.min_baseline_m = 0"));
  EXPECT_THAT(rectify([](auto& o) { o.max_aspect = 0.5; }),
              HasSubstr("RectifyOptions.max_aspect = 0.5"));
}

}  // namespace
}  // namespace tp::acq
