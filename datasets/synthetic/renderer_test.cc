#include "datasets/synthetic/renderer.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

namespace tp {
namespace {

// Embree works in single precision: a depth of ~2 m carries ~2e-7 relative rounding per operation.
constexpr double kDepthRelTol = 2e-6;
// The acceptance bound of the foundation issue for a fiducial's colour centroid.
constexpr double kCentroidTolPx = 0.3;

std::string Scenes(const std::string& name) {
  return std::string(TP_SCENES_DIR) + "/" + name + ".yaml";
}

// A textured plane and a camera looking at it; the plane's pose is in the camera frame.
Scene PlaneScene(const std::string& plane_pose_rpy, const std::string& distortion) {
  return ParseScene(R"(
name: plane
fps: 10
num_frames: 1
light: {shadows: false}
objects:
  - {name: plane, id: 7, frame: cam, shape: quad, size: [20, 20], pose: )" +
                        plane_pose_rpy + R"(,
     texture: {type: noise, color: [0.1, 0.2, 0.3], color2: [0.9, 0.8, 0.7], scale: 0.05}}
cameras:
  - {name: cam, width: 160, height: 120, fx: 150, fy: 155, cx: 80.3, cy: 59.1, distortion: )" +
                        distortion + R"(,
     pose: {eye: [0, 0, 0], target: [0, 0, 1], up: [0, -1, 0]}}
)",
                    "plane.yaml");
}

TEST(RendererTest, FrontoParallelPlaneRendersItsDepthEverywhere) {
  const Scene scene = PlaneScene("{translation: [0, 0, 2.0]}", "[-0.2, 0.05, 0.001, -0.001, 0]");
  Renderer renderer(scene);
  RenderOutput out;
  renderer.RenderCamera("cam", 0, {}, &out);
  ASSERT_EQ(out.depth.cols, 160);
  int count = 0;
  for (int v = 0; v < out.depth.rows; ++v)
    for (int u = 0; u < out.depth.cols; ++u) {
      ASSERT_NEAR(out.depth.at<float>(v, u), 2.0, 2.0 * kDepthRelTol) << u << "," << v;
      ASSERT_EQ(out.mask.at<uint8_t>(v, u), 7);
      ++count;
    }
  EXPECT_EQ(count, 160 * 120);
}

TEST(RendererTest, TiltedPlaneDepthMatchesTheRayPlaneIntersection) {
  // Plane through (0, 0, 1.5) in the camera frame, tilted 30 deg about x and 20 deg about y.
  const Scene scene =
      PlaneScene("{translation: [0, 0, 1.5], rpy_deg: [30, 20, 0]}", "[-0.1, 0.01, 0, 0, 0]");
  Renderer renderer(scene);
  RenderOutput out;
  renderer.RenderCamera("cam", 0, {}, &out);
  const Rigid3d cam_from_plane(QuaternionFromRpy(30 * M_PI / 180, 20 * M_PI / 180, 0),
                               Eigen::Vector3d(0, 0, 1.5));
  const Eigen::Vector3d n = cam_from_plane.rotation * Eigen::Vector3d::UnitZ();
  const double c = n.dot(cam_from_plane.translation);
  const PinholeCamera& cam = scene.cameras[0].camera;
  for (int v = 0; v < out.depth.rows; v += 3)
    for (int u = 0; u < out.depth.cols; u += 3) {
      const Eigen::Vector3d ray = cam.Unproject(Eigen::Vector2d(u, v));  // z = 1
      const double expected = c / n.dot(ray);
      ASSERT_NEAR(out.depth.at<float>(v, u), expected, expected * 5 * kDepthRelTol)
          << u << "," << v;
    }
}

TEST(RendererTest, EmbreeAgreesWithBruteForceRayCasting) {
  const Scene scene = LoadScene(Scenes("docking_remote"));
  Renderer renderer(scene);
  const double t = 1.7;
  renderer.SetTime(t);
  const WorldTriangles tris = PlaceTriangles(scene, t);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> uni(-1, 1);
  int hits = 0, same_object = 0;
  const int kRays = 1500;
  for (int i = 0; i < kRays; ++i) {
    const Eigen::Vector3d origin(0.8 * uni(rng), -1.2 + 0.2 * uni(rng), 1.0 + 0.3 * uni(rng));
    const Eigen::Vector3d target(0.5 * uni(rng), 0.3 * uni(rng), 0.8 + 0.2 * uni(rng));
    const Eigen::Vector3d dir = (target - origin).normalized();
    int id_embree = 0, id_brute = 0;
    const double d_embree = renderer.CastRay(origin, dir, &id_embree);
    const double d_brute = BruteForceCastRay(tris, origin, dir, &id_brute);
    ASSERT_EQ(std::isinf(d_embree), std::isinf(d_brute)) << i;
    if (std::isinf(d_brute)) continue;
    ++hits;
    // Single precision in Embree against double here: 1e-5 relative covers the rounding.
    EXPECT_NEAR(d_embree, d_brute, 1e-5 * d_brute) << "ray " << i;
    same_object += id_embree == id_brute ? 1 : 0;
  }
  EXPECT_GT(hits, kRays * 9 / 10);
  // Ties on coplanar faces may pick either object; they are a handful at most.
  EXPECT_GE(same_object, hits - 3);
}

TEST(RendererTest, RendersAreDeterministicAcrossRunsAndThreadCounts) {
  const Scene scene = LoadScene(Scenes("headcam_docking"));
  Renderer renderer(scene);
  renderer.SetTime(0.35);
  RenderOutput a, b;
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  renderer.RenderCamera("hmd", 7, one, &a);
  renderer.RenderCamera("hmd", 7, two, &b);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.mask, b.mask, cv::NORM_INF), 0);
  // A different frame index draws different sensor noise.
  RenderOutput c;
  renderer.RenderCamera("hmd", 8, one, &c);
  EXPECT_GT(cv::norm(a.image, c.image, cv::NORM_L1), 0);
}

// Depth of one camera, back-projected and seen from another, matches that camera's depth.
TEST(RendererTest, DepthMapsAreConsistentAcrossTheRig) {
  const Scene scene = LoadScene(Scenes("docking_remote"));
  Renderer renderer(scene);
  RenderOptions opts;
  opts.sensor_effects = false;
  RenderOutput r0, r2;
  renderer.RenderCamera("cam0", 0, opts, &r0);
  renderer.RenderCamera("cam2", 0, opts, &r2);
  const Rig rig = scene.MakeRig();
  const RigCamera& c0 = rig.camera(rig.FindCamera("cam0"));
  const RigCamera& c2 = rig.camera(rig.FindCamera("cam2"));
  const Rigid3d cam2_from_cam0 = c2.cam_from_world() * c0.world_from_cam;
  std::vector<double> errors;
  for (int v = 0; v < 480; v += 4)
    for (int u = 0; u < 640; u += 4) {
      const float z = r0.depth.at<float>(v, u);
      if (z <= 0) continue;
      const Eigen::Vector3d p2 =
          cam2_from_cam0 * c0.camera.UnprojectDepth(Eigen::Vector2d(u, v), z);
      Eigen::Vector2d px;
      if (!c2.camera.ProjectChecked(p2, &px) || !c2.camera.InImage(px)) continue;
      // Bilinear interpolation of cam2's depth where all four neighbours see the same object.
      const int u0 = static_cast<int>(std::floor(px.x())),
                v0 = static_cast<int>(std::floor(px.y()));
      if (u0 < 0 || v0 < 0 || u0 + 1 >= 640 || v0 + 1 >= 480) continue;
      const uint8_t id = r0.mask.at<uint8_t>(v, u);
      if (r2.mask.at<uint8_t>(v0, u0) != id || r2.mask.at<uint8_t>(v0, u0 + 1) != id ||
          r2.mask.at<uint8_t>(v0 + 1, u0) != id || r2.mask.at<uint8_t>(v0 + 1, u0 + 1) != id)
        continue;  // occluded in cam2 or on an edge
      const double a = px.x() - u0, b = px.y() - v0;
      const double z2 = (1 - a) * (1 - b) * r2.depth.at<float>(v0, u0) +
                        a * (1 - b) * r2.depth.at<float>(v0, u0 + 1) +
                        (1 - a) * b * r2.depth.at<float>(v0 + 1, u0) +
                        a * b * r2.depth.at<float>(v0 + 1, u0 + 1);
      errors.push_back(std::fabs(z2 - p2.z()));
    }
  ASSERT_GT(errors.size(), 10000u);
  std::sort(errors.begin(), errors.end());
  // Bilinear interpolation of depth over one pixel of a smooth surface is exact to well under
  // 0.1 mm at 1.3 m; single-precision depths add ~1e-6 m. Creases inside one object (the dock's
  // slot, box edges) make a thin tail, hence the 95th percentile bound is looser.
  EXPECT_LT(errors[errors.size() / 2], 1e-4);
  EXPECT_LT(errors[errors.size() * 95 / 100], 2e-3);
}

// The green/red-weighted centroid of each rendered fiducial lies within 0.3 px of the projection of
// its centre (the camera model includes the lens distortion the renderer applies).
TEST(RendererTest, FiducialColourCentroidsMatchProjectedCentres) {
  const Scene scene = LoadScene(Scenes("headcam_docking"));
  Renderer renderer(scene);
  const PinholeCamera& cam = scene.camera("hmd").camera;
  int checked = 0;
  double worst = 0;
  for (int frame = 0; frame < 160; frame += 7) {
    const double t = scene.TimeOfFrame(frame);
    renderer.SetTime(t);
    RenderOutput out;
    // Shadows off: the other hand's shadow darkens part of a marker now and then, which biases any
    // colour centroid; this test checks where the renderer puts markers, not the detector.
    RenderOptions opts;
    opts.shadows = false;
    renderer.RenderCamera("hmd", frame, opts, &out);
    const Rigid3d hmd_from_world = scene.WorldFrom("hmd", t).Inverse();
    for (const Marker& m : scene.markers) {
      const Eigen::Vector3d p = hmd_from_world * (scene.WorldFrom(m.frame, t) * m.center);
      Eigen::Vector2d px;
      if (!cam.ProjectChecked(p, &px)) continue;
      // A window of 1.5 marker sizes around the centre, wholly inside the image.
      const double half = 0.75 * m.size * cam.fx() / p.z() + 3;
      const int u0 = static_cast<int>(px.x() - half), u1 = static_cast<int>(px.x() + half);
      const int v0 = static_cast<int>(px.y() - half), v1 = static_cast<int>(px.y() + half);
      if (u0 < 0 || v0 < 0 || u1 >= cam.width() || v1 >= cam.height()) continue;
      // Only unoccluded markers: the window holds just the marker and the black target.
      bool clean = true;
      for (int v = v0; v <= v1 && clean; ++v)
        for (int u = u0; u <= u1; ++u) {
          const int id = out.mask.at<uint8_t>(v, u);
          if (id != m.object_id && id != 10) clean = false;
        }
      if (!clean) continue;
      const bool green = m.color == "green";
      double sw = 0, su = 0, sv = 0;
      for (int v = v0; v <= v1; ++v)
        for (int u = u0; u <= u1; ++u) {
          const cv::Vec3b bgr = out.image.at<cv::Vec3b>(v, u);
          const double r = bgr[2], g = bgr[1], b = bgr[0];
          double w = green ? g - std::max(r, b) : r - std::max(g, b);
          if (w < 20) continue;  // well above the noise (sigma 2 grey levels per channel)
          sw += w;
          su += w * u;
          sv += w * v;
        }
      ASSERT_GT(sw, 0) << m.name << " frame " << frame;
      const double err = (Eigen::Vector2d(su / sw, sv / sw) - px).norm();
      worst = std::max(worst, err);
      if (std::getenv("TP_DEBUG"))
        std::printf("%s f%d z=%.3f px=(%.1f,%.1f) err=%.3f\n", m.name.c_str(), frame, p.z(), px.x(),
                    px.y(), err);
      EXPECT_LT(err, kCentroidTolPx) << m.name << " frame " << frame << " at " << px.transpose();
      ++checked;
    }
  }
  EXPECT_GE(checked, 40);
  RecordProperty("worst_centroid_error_px", std::to_string(worst));
}

}  // namespace
}  // namespace tp
