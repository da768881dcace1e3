// The live overlay (overlay_live.h): known answers on synthetic quads (hand projection,
// hand-derived shading), piece updates, bad pieces, the hand on top, the robot hidden, staleness,
// and agreement with the quality path (OverlayRenderer) on the head-camera docking scene.
#include "local_station/overlay_live.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "core/check.h"
#include "core/test_support.h"

namespace tp::station {
namespace {

using ::testing::HasSubstr;

// A distortion-free 640x480 camera with its principal point on a pixel centre, so that a quad
// whose edges project to half-pixel positions has every pixel centre 0.5 px from an edge.
constexpr double kF = 600, kCx = 320, kCy = 240;
PinholeCamera TestCamera() { return PinholeCamera(640, 480, kF, kF, kCx, kCy); }

// The colour a face seen at cosine `c` must get (LiveOverlayOptions defaults): rgb x (a + d c).
// Rounding to 8 bits (and float vs double) gives at most 1 level.
constexpr int kShadeTolerance = 1;

// A quad piece in the plane z = depth of the camera frame (station = robot = camera frame in these
// tests), covering pixel columns u0 < u < u1 and rows v0 < v < v1 (pixel-centre coordinates).
ColoredMesh QuadPiece(double u0, double u1, double v0, double v1, double depth,
                      std::array<uint8_t, 3> rgb) {
  ColoredMesh m;
  auto at = [&](double u, double v) {
    return Eigen::Vector3d((u - kCx) / kF * depth, (v - kCy) / kF * depth, depth);
  };
  m.mesh.vertices = {at(u0, v0), at(u1, v0), at(u1, v1), at(u0, v1)};
  m.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.rgb = {rgb, rgb};
  return m;
}

// Options with the laptop out of sight (its pose is given far behind the camera in these tests).
OverlayOptions QuadOptions() {
  OverlayOptions o;
  o.robot_from_world = Rigid3d();
  return o;
}
const Rigid3d kLaptopBehind(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -5));

cv::Mat Gray(uint8_t value = 90) { return cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(value)); }

struct Rendered {
  OverlayFrame frame;
  LiveOverlayStats stats;
};
Rendered RenderQuads(LiveOverlay& live, const cv::Mat& image, const PoseAges& ages = {}) {
  Rendered r;
  live.Render(image, Rigid3d(), kLaptopBehind, Rigid3d(), ages, &r.frame, &r.stats);
  return r;
}

uint8_t Shaded(uint8_t c, double u, double v) {
  const double x = (u - kCx) / kF, y = (v - kCy) / kF;
  const double cosine = 1 / std::sqrt(x * x + y * y + 1);  // normal along z, ray (x, y, 1)
  const LiveOverlayOptions d;
  return cv::saturate_cast<uint8_t>(c * (d.ambient + d.diffuse * cosine));
}

TEST(LiveOverlayTest, AQuadIsDrawnInItsColourExactlyWhereItProjects) {
  LiveOverlay live(TestCamera(), {}, QuadOptions());
  const std::array<uint8_t, 3> rgb{200, 120, 40};
  live.SetPiece(7, QuadPiece(200.5, 400.5, 150.5, 300.5, 1.0, rgb));
  const cv::Mat image = Gray();
  const Rendered r = RenderQuads(live, image);
  // Right eye: the camera moved by +eye_offset along x sees the plane z = 1 shifted left by
  // f * offset / z = 39 px: still on half-pixel edges.
  const double shift = kF * OverlayOptions().eye_offset_m / 1.0;
  ASSERT_NEAR(shift, 39.0, 1e-12);
  // Every pixel centre is >= 0.5 px (1/1200 on the normalised plane) from an edge while the float
  // rays and vertices err by ~1e-7: the hand projection must match on every pixel, not 99 %.
  int drawn = 0;
  for (int eye = 0; eye < 2; ++eye) {
    const cv::Mat& img = eye == 0 ? r.frame.left : r.frame.right;
    const cv::Mat& ids = eye == 0 ? r.frame.left_ids : r.frame.right_ids;
    const double s = eye == 0 ? 0 : shift;
    int mismatches = 0, colour_errors = 0;
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const bool inside = u > 200.5 - s && u < 400.5 - s && v > 150.5 && v < 300.5;
        const cv::Vec3b px = img.at<cv::Vec3b>(v, u);
        mismatches += inside != (ids.at<uint8_t>(v, u) == LiveOverlay::kRemoteModelId);
        if (!inside) {
          colour_errors += px != cv::Vec3b(90, 90, 90);
          continue;
        }
        // The right eye's ray through (u, v) has the same direction: the same cosine.
        for (int k = 0; k < 3; ++k)
          colour_errors += std::abs(px[k] - Shaded(rgb[2 - k], u, v)) > kShadeTolerance;
        ++drawn;
      }
    EXPECT_EQ(mismatches, 0) << "eye " << eye;
    EXPECT_EQ(colour_errors, 0) << "eye " << eye;
  }
  EXPECT_EQ(drawn, 2 * 200 * 150);
  EXPECT_EQ(r.frame.virtual_pixels, 200 * 150);
  // The derived shading bounds: cos >= 1/|(x, y, 1)| at the farthest pixel (400, 151).
  const double xf = (400 - kCx) / kF, yf = (151 - kCy) / kF;
  const double cos_min = 1 / std::sqrt(xf * xf + yf * yf + 1);
  const LiveOverlayOptions d;
  cv::Mat red;
  cv::extractChannel(r.frame.left(cv::Rect(201, 151, 200, 150)), red, 2);  // BGR: red is 2
  double lo, hi;
  cv::minMaxLoc(red, &lo, &hi);
  EXPECT_GE(lo, std::floor(200 * (d.ambient + d.diffuse * cos_min)) - kShadeTolerance);
  EXPECT_LE(hi, 200);
  // Only the tiles the quad can cover were traced: far fewer rays than two full images.
  EXPECT_LT(r.stats.rays, 2 * 640 * 480 / 4);
  EXPECT_FALSE(r.frame.stale);
}

TEST(LiveOverlayTest, RemovedPiecesDisappearReplacedPiecesChangeOthersStay) {
  LiveOverlay live(TestCamera(), {}, QuadOptions());
  live.SetPiece(1, QuadPiece(40.5, 180.5, 100.5, 200.5, 0.8, {255, 0, 0}));
  live.SetPiece(2, QuadPiece(240.5, 380.5, 100.5, 200.5, 0.8, {0, 255, 0}));
  live.SetPiece(3, QuadPiece(440.5, 580.5, 100.5, 200.5, 0.8, {0, 0, 255}));
  live.Commit();
  EXPECT_EQ(live.num_pieces(), 3u);
  const cv::Mat image = Gray();
  const cv::Rect a(41, 101, 140, 100), b(241, 101, 140, 100), c(441, 101, 140, 100);
  const Rendered before = RenderQuads(live, image);
  auto dominant = [](const cv::Mat& img, const cv::Rect& r) {
    const cv::Scalar m = cv::mean(img(r));
    return m;
  };
  EXPECT_GT(dominant(before.frame.left, a)[2], 200);  // red (BGR index 2)
  EXPECT_GT(dominant(before.frame.left, b)[1], 200);
  EXPECT_GT(dominant(before.frame.left, c)[0], 200);

  ASSERT_TRUE(live.RemovePiece(1));
  EXPECT_FALSE(live.RemovePiece(1));
  EXPECT_FALSE(live.RemovePiece(99));
  live.Commit();
  const Rendered removed = RenderQuads(live, image);
  EXPECT_EQ(cv::countNonZero(removed.frame.left_ids(a)), 0);
  EXPECT_EQ(cv::norm(removed.frame.left(a), image(a), cv::NORM_INF), 0);  // the camera again
  // The other pieces are untouched, byte for byte, in both eyes.
  EXPECT_EQ(cv::norm(removed.frame.left(b), before.frame.left(b), cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(removed.frame.left(c), before.frame.left(c), cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(removed.frame.right_ids, before.frame.right_ids, cv::NORM_INF), 1)
      << "only piece 1's ids changed";  // 1 -> 0 where piece 1 was

  live.SetPiece(2, QuadPiece(240.5, 380.5, 100.5, 200.5, 0.8, {255, 255, 0}));  // now yellow
  const Rendered replaced = RenderQuads(live, image);  // Render commits by itself
  EXPECT_GT(dominant(replaced.frame.left, b)[2], 200);
  EXPECT_GT(dominant(replaced.frame.left, b)[1], 200);
  EXPECT_LT(dominant(replaced.frame.left, b)[0], 1);
  EXPECT_EQ(cv::countNonZero(replaced.frame.left_ids(a)), 0);
  EXPECT_EQ(cv::norm(replaced.frame.left(c), before.frame.left(c), cv::NORM_INF), 0);
  EXPECT_EQ(live.num_pieces(), 2u);
  EXPECT_EQ(live.num_triangles(), 4);
}

TEST(LiveOverlayTest, ABadPieceIsRejectedNamingItsKeyAndThePreviousOneStays) {
  LiveOverlay live(TestCamera(), {}, QuadOptions());
  const ColoredMesh good = QuadPiece(200.5, 400.5, 150.5, 300.5, 1.0, {200, 120, 40});
  live.SetPiece(42, good);
  const cv::Mat image = Gray();
  const Rendered first = RenderQuads(live, image);

  ColoredMesh bad_index = QuadPiece(100.5, 500.5, 50.5, 400.5, 1.0, {0, 255, 255});
  bad_index.mesh.triangles[1] = {0, 2, 4};
  ColoredMesh bad_rgb = bad_index;
  bad_rgb.mesh.triangles[1] = {0, 2, 3};
  bad_rgb.rgb.pop_back();
  ColoredMesh bad_vertex = bad_rgb;
  bad_vertex.rgb.push_back({0, 255, 255});
  bad_vertex.mesh.vertices[2].y() = NAN;
  ColoredMesh empty;
  EXPECT_THAT(InputErrorMessage([&] { live.SetPiece(42, bad_index); }),
              HasSubstr("piece 42 triangle 1 = (0 2 4) indexes outside its 4 vertices"));
  EXPECT_THAT(InputErrorMessage([&] { live.SetPiece(42, bad_rgb); }),
              HasSubstr("piece 42 has 1 colours for 2 triangles"));
  EXPECT_THAT(InputErrorMessage([&] { live.SetPiece(42, bad_vertex); }),
              HasSubstr("piece 42 vertex 2"));
  EXPECT_THAT(InputErrorMessage([&] { live.SetPiece(42, empty); }),
              HasSubstr("piece 42 has no triangles"));
  EXPECT_THAT(InputErrorMessage([&] { live.SetPiece(43, bad_vertex); }), HasSubstr("piece 43"));
  EXPECT_EQ(live.num_pieces(), 1u);  // 43 was not added
  const Rendered after = RenderQuads(live, image);
  EXPECT_EQ(cv::norm(after.frame.side_by_side, first.frame.side_by_side, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(after.frame.left_ids, first.frame.left_ids, cv::NORM_INF), 0);
}

TEST(LiveOverlayTest, HandPixelsStayOnTop) {
  LiveOverlay live(TestCamera(), {}, QuadOptions());
  live.SetPiece(1, QuadPiece(200.5, 400.5, 150.5, 300.5, 1.0, {40, 60, 220}));
  cv::Mat image = Gray();
  // A skin-coloured patch (the hand texture's colour, inside OverlayOptions' YCrCb box: Y 176,
  // Cr 157, Cb 104) in front of the quad; 40x40 so that the 5x5 opening keeps all of it.
  const cv::Rect hand(260, 200, 40, 40);
  image(hand).setTo(cv::Scalar(133, 163, 217));
  const Rendered r = RenderQuads(live, image);
  // The opening by the 5x5 ellipse (whose kernel lacks its 4 corners) rounds each corner of the
  // square by 2 pixels: 1600 - 8 skin pixels, as SkinMask over the whole image finds.
  cv::Mat skin;
  const OverlayOptions o0;
  SkinMask(image, o0.skin_ycrcb_min, o0.skin_ycrcb_max, &skin);
  ASSERT_EQ(cv::countNonZero(skin), 40 * 40 - 8);
  EXPECT_EQ(r.frame.hand_pixels, 40 * 40 - 8);
  for (const cv::Mat* eye : {&r.frame.left, &r.frame.right}) {
    cv::Mat diff;
    cv::absdiff(*eye, image, diff);
    cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    EXPECT_EQ(cv::countNonZero(diff & skin), 0);  // every skin pixel shows the camera
  }
  EXPECT_EQ(cv::countNonZero(r.frame.left_ids & skin), 0);
  EXPECT_EQ(cv::countNonZero(r.frame.right_ids & skin), 0);
  EXPECT_EQ(r.frame.virtual_pixels, 200 * 150 - (40 * 40 - 8));
  // Without keep_hand the quad covers it.
  OverlayOptions o = QuadOptions();
  o.keep_hand = false;
  LiveOverlay no_hand(TestCamera(), {}, o);
  no_hand.SetPiece(1, QuadPiece(200.5, 400.5, 150.5, 300.5, 1.0, {40, 60, 220}));
  const Rendered covered = RenderQuads(no_hand, image);
  EXPECT_EQ(cv::countNonZero(covered.frame.left_ids(hand)), 40 * 40);
}

TEST(LiveOverlayTest, SkinMaskInRectEqualsSkinMaskInsideTheRect) {
  const Scene head = LoadScene(std::string(TP_SCENES_DIR) + "/headcam_docking.yaml");
  Renderer renderer(head);
  renderer.SetTime(head.TimeOfFrame(78));  // the hand is in view
  RenderOutput cam;
  renderer.RenderCamera("hmd", 78, {}, &cam);
  const OverlayOptions o;
  cv::Mat full, part;
  SkinMask(cam.image, o.skin_ycrcb_min, o.skin_ycrcb_max, &full);
  ASSERT_GT(cv::countNonZero(full), 500);
  for (const cv::Rect& r : {cv::Rect(0, 0, 640, 480), cv::Rect(100, 60, 333, 201),
                            cv::Rect(600, 400, 100, 100), cv::Rect(3, 2, 1, 1)}) {
    const int n = SkinMaskInRect(cam.image, o.skin_ycrcb_min, o.skin_ycrcb_max, r, &part);
    const cv::Rect in = r & cv::Rect(0, 0, 640, 480);
    EXPECT_EQ(cv::norm(part(in), full(in), cv::NORM_INF), 0) << r;
    EXPECT_EQ(n, cv::countNonZero(full(in))) << r;
  }
}

TEST(LiveOverlayTest, RobotPixelsAreHiddenByInpaintingFromTheirSurroundings) {
  // The robot: a 10 x 6 cm plate facing the camera at z = 0.5 m (tool frame = its centre). It
  // projects to u = 320 + 1200 x, v = 240 + 1200 y: with x from 30.5 / 1200 and y from 10.5 / 1200
  // its edges lie on half pixels (u 350.5..470.5, v 250.5..322.5), where the camera image shows it
  // red, on a uniform grey.
  SceneObject link;
  link.name = "link";
  link.frame = "tool";
  link.mesh = MakeQuad(0.10, 0.06);
  const double x0 = 30.5 / 1200, y0 = 10.5 / 1200;
  const Rigid3d robot_from_tool(Eigen::Quaterniond::Identity(),
                                Eigen::Vector3d(x0 + 0.05, y0 + 0.03, 0.5));
  LiveOverlay live(TestCamera(), {link}, QuadOptions());
  cv::Mat image = Gray(100);
  cv::Mat painted(480, 640, CV_8UC1, cv::Scalar(0));
  painted(cv::Rect(351, 251, 120, 72)).setTo(255);
  image.setTo(cv::Scalar(30, 30, 220), painted);
  OverlayFrame out;
  live.Render(image, Rigid3d(), kLaptopBehind, robot_from_tool, {}, &out);
  // The hidden set is the robot's pixels dilated by the 7x7 ellipse (as OverlayRenderer).
  cv::Mat dilated;
  cv::dilate(painted, dilated, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));
  EXPECT_EQ(out.robot_pixels_hidden, cv::countNonZero(dilated));
  // The default push-pull fill gives each hidden pixel a weighted mean of known pixels: on a
  // uniform grey, that grey (1 level for float rounding).
  constexpr double kMeanOfEqualTolerance = 1;
  for (const cv::Mat* eye : {&out.left, &out.right}) {
    cv::Mat diff;
    cv::absdiff(*eye, cv::Scalar::all(100), diff);
    double worst;
    cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
    EXPECT_LE(worst, kMeanOfEqualTolerance);
  }
  // Between two greys (50 left, 150 right of u = 410) every filled value is a convex combination
  // of known ones: within [50, 150], darker on the left end of the hole than on the right.
  cv::Mat two = image.clone();
  two.colRange(0, 410).setTo(cv::Scalar::all(50), painted.colRange(0, 410) == 0);
  two.colRange(410, 640).setTo(cv::Scalar::all(150), painted.colRange(410, 640) == 0);
  live.Render(two, Rigid3d(), kLaptopBehind, robot_from_tool, {}, &out);
  double lo, hi;
  cv::Mat grey;
  cv::cvtColor(out.left, grey, cv::COLOR_BGR2GRAY);
  cv::minMaxLoc(grey, &lo, &hi, nullptr, nullptr, dilated);
  EXPECT_GE(lo, 50 - kMeanOfEqualTolerance);
  EXPECT_LE(hi, 150 + kMeanOfEqualTolerance);
  EXPECT_LT(grey.at<uint8_t>(286, 352), grey.at<uint8_t>(286, 469));
  // The Telea option is OpenCV's inpainting (OverlayRenderer's) on a window around the robot: the
  // peer, cv::inpaint over the whole image with the same mask, agrees within 1 level.
  constexpr double kInpaintPeerTolerance = 1;
  live.set_robot_fill(RobotFill::kTelea);
  live.Render(image, Rigid3d(), kLaptopBehind, robot_from_tool, {}, &out);
  cv::Mat peer;
  cv::inpaint(image, dilated, peer, 5, cv::INPAINT_TELEA);
  EXPECT_LE(cv::norm(out.left, peer, cv::NORM_INF), kInpaintPeerTolerance);
  EXPECT_LE(cv::norm(out.right, peer, cv::NORM_INF), kInpaintPeerTolerance);
  EXPECT_GT(cv::norm(out.left, image, cv::NORM_INF), 100);  // ... and it did fill (red - grey)
  // hide_robot off: the red stays.
  OverlayOptions o = QuadOptions();
  o.hide_robot = false;
  LiveOverlay keep(TestCamera(), {link}, o);
  keep.Render(image, Rigid3d(), kLaptopBehind, robot_from_tool, {}, &out);
  EXPECT_EQ(cv::norm(out.left, image, cv::NORM_INF), 0);
  EXPECT_EQ(out.robot_pixels_hidden, 0);
}

TEST(LiveOverlayTest, OldOrUnknownPosesMarkTheFrameStale) {
  LiveOverlay live(TestCamera(), {}, QuadOptions());
  live.SetPiece(1, QuadPiece(200.5, 400.5, 150.5, 300.5, 1.0, {200, 120, 40}));
  const cv::Mat image = Gray();
  const OverlayOptions o;
  const Rendered fresh = RenderQuads(live, image, {0.05, 0.01});
  EXPECT_FALSE(fresh.frame.stale);
  EXPECT_EQ(fresh.frame.left.at<cv::Vec3b>(2, 2), cv::Vec3b(90, 90, 90));
  const Rendered at_limit = RenderQuads(live, image, {o.max_head_pose_age_s, o.max_arm_pose_age_s});
  EXPECT_FALSE(at_limit.frame.stale);
  const cv::Vec3b red(0, 0, 255);
  for (const PoseAges& ages :
       {PoseAges{0.3, 0.0}, PoseAges{0.0, 0.25}, PoseAges{NAN, 0.0}, PoseAges{0.0, INFINITY}}) {
    const Rendered r = RenderQuads(live, image, ages);
    EXPECT_TRUE(r.frame.stale) << ages.head_s << " " << ages.arm_s;
    EXPECT_EQ(r.frame.arm_pose_age_s, ages.arm_s);
    // The border, on both eyes, in side_by_side too (left and right are views into it).
    for (const cv::Mat* eye : {&r.frame.left, &r.frame.right}) {
      EXPECT_EQ(eye->at<cv::Vec3b>(2, 2), red);
      EXPECT_EQ(eye->at<cv::Vec3b>(477, 637), red);
      EXPECT_EQ(eye->at<cv::Vec3b>(240, 3), red);
    }
    EXPECT_EQ(r.frame.side_by_side.at<cv::Vec3b>(240, 640 + 3), red);
    // The inside is still drawn (the quad's centre), not blanked.
    EXPECT_EQ(r.frame.left_ids.at<uint8_t>(225, 300), LiveOverlay::kRemoteModelId);
  }
  EXPECT_THAT(InputErrorMessage([&] {
                RenderQuads(live, image, {-0.1, 0});
              }),
              HasSubstr("PoseAges.head_s = -0.1"));
  EXPECT_THAT(InputErrorMessage([&] {
                RenderQuads(live, image, {0, -1});
              }),
              HasSubstr("PoseAges.arm_s = -1"));
}

TEST(LiveOverlayTest, EveryPacketKindGivesTheSameFrame) {
  LiveOverlay live(TestCamera(), {}, QuadOptions());
  // A tilted quad (varying shading) and a floor that passes under and behind the camera (its box
  // straddles the camera plane: traced over the whole image).
  ColoredMesh tilted = QuadPiece(150.5, 450.5, 100.5, 380.5, 1.0, {180, 90, 30});
  for (Eigen::Vector3d& p : tilted.mesh.vertices) p.z() += 0.5 * p.x();
  live.SetPiece(1, tilted);
  ColoredMesh floor;
  floor.mesh.vertices = {{-2, 0.3, -1}, {2, 0.3, -1}, {2, 0.3, 4}, {-2, 0.3, 4}};
  floor.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  floor.rgb = {{60, 200, 60}, {60, 60, 200}};
  live.SetPiece(2, floor);
  const cv::Mat image = Gray();
  live.set_packet(RayPacket::kSingle);
  const Rendered ref = RenderQuads(live, image);
  ASSERT_GT(cv::countNonZero(ref.frame.left_ids), 50000);
  for (RayPacket p :
       {RayPacket::kPacket4, RayPacket::kPacket8, RayPacket::kPacket16, RayPacket::kStream}) {
    live.set_packet(p);
    const Rendered r = RenderQuads(live, image);
    // The SIMD kernels use the same test per ray; a ray exactly on the shared diagonal may pick
    // the other triangle (same colour here except on the floor): allow 0.1 % of drawn pixels.
    cv::Mat differ = r.frame.left_ids != ref.frame.left_ids;
    EXPECT_LE(cv::countNonZero(differ), 0.001 * cv::countNonZero(ref.frame.left_ids))
        << RayPacketName(p);
    cv::Mat colour_diff;
    cv::absdiff(r.frame.side_by_side, ref.frame.side_by_side, colour_diff);
    EXPECT_LE(cv::countNonZero(colour_diff.reshape(1) > 1),
              0.001 * cv::countNonZero(ref.frame.left_ids))
        << RayPacketName(p);
    EXPECT_EQ(r.stats.rays, ref.stats.rays) << RayPacketName(p);
  }
}

// The head-camera docking scene, as overlay_test.cc's fixture: the remote dock as one piece (one
// colour per triangle), the laptop on the target, the robot's link hidden, the hand in view.
struct DockFixture {
  Scene head = LoadScene(std::string(TP_SCENES_DIR) + "/headcam_docking.yaml");
  Scene remote = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  OverlayOptions options;
  DockFixture() {
    options.robot_from_world =
        Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.55, 0.20, -0.65));
  }
  ColoredMesh DockPiece() const {
    const std::vector<SceneObject> dock = SelectObjects(remote, {"docking_station"});
    ColoredMesh m;
    for (const Eigen::Vector3f& v : dock[0].mesh.vertices)
      m.mesh.vertices.push_back(v.cast<double>());
    m.mesh.triangles = dock[0].mesh.triangles;
    for (size_t t = 0; t < m.mesh.triangles.size(); ++t)
      m.rgb.push_back(
          {static_cast<uint8_t>(40 + 3 * (t % 50)), 90, static_cast<uint8_t>(200 - t % 7)});
    return m;
  }
};

TEST(LiveOverlayTest, AgreesWithTheQualityPathOnTheDockingScene) {
  DockFixture fx;
  Renderer renderer(fx.head);
  const PinholeCamera& cam = fx.head.camera("hmd").camera;
  OverlayRenderer quality(cam, SelectObjects(fx.remote, {"docking_station"}),
                          SelectObjects(fx.head, {"robot_link"}, false), fx.options);
  LiveOverlay live(cam, SelectObjects(fx.head, {"robot_link"}, false), fx.options);
  const ColoredMesh dock = fx.DockPiece();
  live.SetPiece(5, dock);
  ASSERT_EQ(quality.laptop_id(), live.laptop_id());
  int hand_checked = 0;
  for (int frame : {10, 40, 78, 107}) {
    const double t = fx.head.TimeOfFrame(frame);
    renderer.SetTime(t);
    RenderOutput cam_img;
    renderer.RenderCamera("hmd", frame, {}, &cam_img);
    const Rigid3d cam_from_robot = fx.head.Transform("hmd", "robot", t);
    const Rigid3d cam_from_fiducials = fx.head.Transform("hmd", "fiducials", t);
    const Rigid3d robot_from_tool = fx.head.Transform("robot", "tool", t);
    OverlayFrame q, l;
    quality.Render(cam_img.image, cam_from_robot, cam_from_fiducials, robot_from_tool, &q);
    LiveOverlayStats st;
    live.Render(cam_img.image, cam_from_robot, cam_from_fiducials, robot_from_tool, {}, &l, &st);
    // Id masks: the same rays through the same pixel centres (both remove the distortion with
    // Unproject) against the same triangles; they may differ where a ray passes within float
    // rounding of a silhouette (the quality path moves the vertices to the robot frame, the live
    // path the rays to the station frame). Measured: 0 or 1 pixel per eye and frame; bound 1 %.
    for (int eye = 0; eye < 2; ++eye) {
      const cv::Mat& qi = eye == 0 ? q.left_ids : q.right_ids;
      const cv::Mat& li = eye == 0 ? l.left_ids : l.right_ids;
      const int drawn = cv::countNonZero((qi > 0) | (li > 0));
      const int differ = cv::countNonZero(qi != li);
      EXPECT_GT(drawn, 5000) << frame;
      EXPECT_LE(differ, 0.01 * drawn) << frame << " eye " << eye;
      EXPECT_GT(cv::countNonZero(li == LiveOverlay::kRemoteModelId), 200) << frame;
    }
    // The received colours, shaded: every dock pixel lies within rgb x [ambient, ambient +
    // diffuse] of one of the piece's colours: here blue = 200 - t % 7 in 194..200, green = 90.
    const LiveOverlayOptions d;
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        if (l.left_ids.at<uint8_t>(v, u) != LiveOverlay::kRemoteModelId) continue;
        const cv::Vec3b px = l.left.at<cv::Vec3b>(v, u);
        ASSERT_GE(px[1], std::floor(90 * d.ambient)) << u << "," << v;
        ASSERT_LE(px[1], 90 * (d.ambient + d.diffuse) + kShadeTolerance) << u << "," << v;
        ASSERT_GE(px[0], std::floor(194 * d.ambient)) << u << "," << v;
        ASSERT_LE(px[0], 200) << u << "," << v;
      }
    // As overlay_test.cc: the laptop covers the fiducials, the hand stays, the robot is hidden.
    const cv::Mat markers = (cam_img.mask >= 20) & (cam_img.mask <= 23);
    cv::Mat changed;
    cv::absdiff(l.left, cam_img.image, changed);
    cv::cvtColor(changed, changed, cv::COLOR_BGR2GRAY);
    EXPECT_GE(cv::countNonZero(markers & (changed > 0)), 0.98 * cv::countNonZero(markers)) << frame;
    const cv::Mat hand = cam_img.mask == 12;
    if (cv::countNonZero(hand) > 200) {
      // Where the quality path kept a hand pixel the live path keeps it too (the same skin test
      // where rays are cast); they may differ only where the id masks do (1 % bound above).
      const cv::Mat q_kept = hand & (q.left_ids == 0);
      const cv::Mat l_kept = hand & (l.left_ids == 0);
      EXPECT_LE(cv::countNonZero(q_kept != l_kept), 0.01 * cv::countNonZero(hand)) << frame;
      EXPECT_GE(cv::countNonZero(hand & (changed == 0)), 0.7 * cv::countNonZero(hand)) << frame;
      ++hand_checked;
    }
    const cv::Mat robot = cam_img.mask == 11;
    if (cv::countNonZero(robot) > 200) {
      EXPECT_GE(cv::countNonZero(robot & (changed > 10)), 0.8 * cv::countNonZero(robot)) << frame;
      // The same robot mask, dilated alike (silhouette pixels within float rounding may differ).
      EXPECT_NEAR(l.robot_pixels_hidden, q.robot_pixels_hidden, 0.01 * q.robot_pixels_hidden)
          << frame;
    }
    EXPECT_LT(st.tiles_left, 80 * 60) << frame;  // not the whole image
  }
  EXPECT_GE(hand_checked, 1);
}

TEST(LiveOverlayTest, TheLaptopFaceShortcutDrawsWhatFullTracingDraws) {
  DockFixture fx;
  Renderer renderer(fx.head);
  const PinholeCamera& cam = fx.head.camera("hmd").camera;
  const std::vector<SceneObject> robot = SelectObjects(fx.head, {"robot_link"}, false);
  LiveOverlayOptions full_options;
  full_options.laptop_face_shortcut = false;
  LiveOverlay fast(cam, robot, fx.options), full(cam, robot, fx.options, full_options);
  fast.SetPiece(5, fx.DockPiece());
  full.SetPiece(5, fx.DockPiece());
  int64_t fewer = 0;
  for (int frame : {10, 40, 78, 107}) {
    const double t = fx.head.TimeOfFrame(frame);
    renderer.SetTime(t);
    RenderOutput cam_img;
    renderer.RenderCamera("hmd", frame, {}, &cam_img);
    OverlayFrame a, b;
    LiveOverlayStats sa, sb;
    const Rigid3d cam_from_robot = fx.head.Transform("hmd", "robot", t);
    const Rigid3d cam_from_fiducials = fx.head.Transform("hmd", "fiducials", t);
    const Rigid3d robot_from_tool = fx.head.Transform("robot", "tool", t);
    fast.Render(cam_img.image, cam_from_robot, cam_from_fiducials, robot_from_tool, {}, &a, &sa);
    full.Render(cam_img.image, cam_from_robot, cam_from_fiducials, robot_from_tool, {}, &b, &sb);
    // The shortcut shades each pixel from its own ray and the face's normal, as a traced ray
    // would: colours within 1 level (float order of operations). A tile's interior can leave
    // the corners' hull only by the distortion's curvature over 8 pixels (~1e-3 px here):
    // allow 1e-4 of the pixels to differ in id.
    EXPECT_LE(
        cv::countNonZero(a.left_ids != b.left_ids) + cv::countNonZero(a.right_ids != b.right_ids),
        1e-4 * 2 * 640 * 480)
        << frame;
    cv::Mat diff;
    cv::absdiff(a.side_by_side, b.side_by_side, diff);
    EXPECT_LE(cv::countNonZero(diff.reshape(1) > 1), 1e-4 * 3 * 2 * 640 * 480) << frame;
    fewer += sb.rays - sa.rays;
  }
  EXPECT_GT(fewer, 0);  // the shortcut did skip rays
}

TEST(OptionsCheckTest, LiveOverlayOptionsAndAgeLimitsNameTheField) {
  EXPECT_NO_THROW(LiveOverlayOptions().Check());
  auto with = [](auto change) {
    LiveOverlayOptions o;
    change(o);
    return InputErrorMessage([&] { o.Check(); });
  };
  EXPECT_THAT(with([](auto& o) { o.ambient = -1; }), HasSubstr("LiveOverlayOptions.ambient = -1"));
  EXPECT_THAT(with([](auto& o) { o.diffuse = NAN; }), HasSubstr("LiveOverlayOptions.diffuse"));
  EXPECT_THAT(with([](auto& o) { o.bounds_margin_px = -2; }),
              HasSubstr("LiveOverlayOptions.bounds_margin_px = -2"));
  OverlayOptions oo;
  oo.max_head_pose_age_s = 0;
  EXPECT_THAT(InputErrorMessage([&] { oo.Check(); }),
              HasSubstr("OverlayOptions.max_head_pose_age_s = 0"));
  oo = OverlayOptions();
  oo.max_arm_pose_age_s = NAN;
  EXPECT_THAT(InputErrorMessage([&] { LiveOverlay l(TestCamera(), {}, oo); }),
              HasSubstr("OverlayOptions.max_arm_pose_age_s"));
  LiveOverlay live(TestCamera(), {}, QuadOptions());
  OverlayFrame out;
  EXPECT_THAT(InputErrorMessage([&] {
                live.Render(cv::Mat(10, 10, CV_8UC3), Rigid3d(), Rigid3d(), Rigid3d(), {}, &out);
              }),
              HasSubstr("live overlay: camera image is 10x10, expected 640x480"));
}

}  // namespace
}  // namespace tp::station
