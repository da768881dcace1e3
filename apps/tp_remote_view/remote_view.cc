#include "apps/tp_remote_view/remote_view.h"

#include <opencv2/imgproc.hpp>

namespace tp::remote_view {
namespace {

cv::Point ToCv(const Eigen::Vector2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
}

// A world segment as a projected polyline; points behind the camera split it.
void DrawSegment(const PinholeCamera& camera, const Rigid3d& cam_from_world,
                 const Eigen::Vector3d& a, const Eigen::Vector3d& b, const cv::Scalar& color,
                 int thickness, cv::Mat* image) {
  std::vector<cv::Point> run;
  auto flush = [&] {
    if (run.size() >= 2) cv::polylines(*image, run, false, color, thickness, cv::LINE_8);
    run.clear();
  };
  for (int i = 0; i <= kEdgeSamples; ++i) {
    const double s = static_cast<double>(i) / kEdgeSamples;
    const ProjectedPoint p = ProjectPoint(camera, cam_from_world, a + s * (b - a));
    if (!p.in_front) {
      flush();
      continue;
    }
    run.push_back(ToCv(p.pixel));
  }
  flush();
}

}  // namespace

std::array<Eigen::Vector3d, 8> BoxCornersInObject(const Eigen::Vector3d& h) {
  std::array<Eigen::Vector3d, 8> c;
  for (int i = 0; i < 8; ++i)
    c[i] = Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                           (i & 4) ? h.z() : -h.z());
  return c;
}

ProjectedPoint ProjectPoint(const PinholeCamera& camera, const Rigid3d& cam_from_world,
                            const Eigen::Vector3d& p_in_world) {
  ProjectedPoint out;
  const Eigen::Vector3d p_in_cam = cam_from_world * p_in_world;
  if (!(p_in_cam.z() > kMinDepthM)) return out;
  out.in_front = true;
  out.pixel = camera.Project(p_in_cam);
  out.in_image = camera.InImage(out.pixel);
  return out;
}

ProjectedUser ProjectUser(const transport::UserStateSample& state, bool alive,
                          const PinholeCamera& camera, const Rigid3d& world_from_cam) {
  const Rigid3d cam_from_world = world_from_cam.Inverse();
  ProjectedUser u;
  u.station_id = state.station_id;
  u.alive = alive;
  u.has_box = state.shape == transport::HeldShape::kBox;
  if (u.has_box) {
    const std::array<Eigen::Vector3d, 8> corners = BoxCornersInObject(state.box_half_extents);
    for (int i = 0; i < 8; ++i)
      u.box_corners[i] = ProjectPoint(camera, cam_from_world, state.world_from_object * corners[i]);
  }
  u.object_center = ProjectPoint(camera, cam_from_world, state.world_from_object.translation);
  if (state.head_known) {  // else head and gaze stay not in front (null in the JSON)
    u.head = ProjectPoint(camera, cam_from_world, state.world_from_head.translation);
    u.gaze_end = ProjectPoint(camera, cam_from_world,
                              state.world_from_head * Eigen::Vector3d(0, 0, kGazeLengthM));
  }
  return u;
}

cv::Scalar StationColor(int index) {
  static const cv::Scalar kPalette[] = {
      {0, 140, 255},   // orange
      {255, 200, 0},   // sky blue
      {200, 60, 220},  // magenta
      {60, 220, 60},   // green
      {0, 230, 255},   // yellow
      {255, 90, 90},   // blue
  };
  const int n = static_cast<int>(sizeof(kPalette) / sizeof(kPalette[0]));
  return kPalette[((index % n) + n) % n];
}

void DrawUser(const transport::UserStateSample& state, const ProjectedUser& p,
              const PinholeCamera& camera, const Rigid3d& world_from_cam,
              const cv::Scalar& color_in, cv::Mat* image) {
  const cv::Scalar color = p.alive ? color_in : cv::Scalar(150, 150, 150);
  const Rigid3d cam_from_world = world_from_cam.Inverse();
  const Rigid3d& wo = state.world_from_object;
  cv::Point label_at(-1, -1);
  if (p.has_box) {
    // Translucent fill of the corners' hull (all corners in front only), then the 12 edges.
    std::vector<cv::Point> pts;
    for (const ProjectedPoint& c : p.box_corners)
      if (c.in_front) pts.push_back(ToCv(c.pixel));
    if (pts.size() == 8) {
      std::vector<cv::Point> hull;
      cv::convexHull(pts, hull);
      cv::Mat overlay = image->clone();
      cv::fillConvexPoly(overlay, hull, color, cv::LINE_8);
      cv::addWeighted(overlay, 0.35, *image, 0.65, 0.0, *image);
      label_at = *std::min_element(
          pts.begin(), pts.end(), [](const cv::Point& a, const cv::Point& b) { return a.y < b.y; });
    }
    const std::array<Eigen::Vector3d, 8> corners = BoxCornersInObject(state.box_half_extents);
    for (int i = 0; i < 8; ++i) {
      for (int bit : {1, 2, 4}) {
        const int j = i | bit;
        if (j == i) continue;
        DrawSegment(camera, cam_from_world, wo * corners[i], wo * corners[j], color, 2, image);
      }
    }
  } else {
    // No box: the object's axes, 5 cm.
    for (int a = 0; a < 3; ++a)
      DrawSegment(camera, cam_from_world, wo.translation, wo * (0.05 * Eigen::Vector3d::Unit(a)),
                  color, 2, image);
  }
  if (label_at.x < 0 && p.object_center.in_front) label_at = ToCv(p.object_center.pixel);
  // Head: frustum, line of sight, marker (only a head the station knows).
  if (state.head_known) {
    const Rigid3d& wh = state.world_from_head;
    const Eigen::Vector3d eye = wh.translation;
    const double w = kFrustumHalfW, h = kFrustumHalfH, d = kFrustumDepthM;
    const Eigen::Vector3d far[4] = {wh * Eigen::Vector3d(-w, -h, d), wh * Eigen::Vector3d(w, -h, d),
                                    wh * Eigen::Vector3d(w, h, d), wh * Eigen::Vector3d(-w, h, d)};
    for (int i = 0; i < 4; ++i) {
      DrawSegment(camera, cam_from_world, eye, far[i], color, 1, image);
      DrawSegment(camera, cam_from_world, far[i], far[(i + 1) % 4], color, 1, image);
    }
    DrawSegment(camera, cam_from_world, eye, wh * Eigen::Vector3d(0, 0, kGazeLengthM), color, 1,
                image);
    if (p.head.in_front) {
      cv::circle(*image, ToCv(p.head.pixel), 6, color, 2, cv::LINE_AA);
      cv::drawMarker(*image, ToCv(p.head.pixel), color, cv::MARKER_CROSS, 10, 1);
    }
  }
  if (label_at.x >= 0 || label_at.y >= 0) {
    std::string text = p.station_id;
    if (state.shape == transport::HeldShape::kMesh) text += " [" + state.mesh_id + "]";
    if (!state.head_known) text += " (no head pose)";
    if (!p.alive) text += " (lost)";
    const cv::Point at(label_at.x - 10, label_at.y - 10);
    cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3,
                cv::LINE_AA);
    cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, color, 1, cv::LINE_AA);
  }
}

Json ToJson(const ProjectedUser& u, const cv::Scalar& color) {
  auto px = [](const ProjectedPoint& p) -> Json {
    if (!p.in_front) return nullptr;
    return Json::array({p.pixel.x(), p.pixel.y()});
  };
  Json j;
  j["station_id"] = u.station_id;
  j["alive"] = u.alive;
  j["color_bgr"] = Json::array({color[0], color[1], color[2]});
  j["object_center_px"] = px(u.object_center);
  j["object_center_in_image"] = u.object_center.in_image;
  Json corners = Json::array();
  if (u.has_box)
    for (const ProjectedPoint& c : u.box_corners) corners.push_back(px(c));
  j["box_corners_px"] = corners;
  j["head_px"] = px(u.head);
  j["head_in_image"] = u.head.in_image;
  j["gaze_end_px"] = px(u.gaze_end);
  return j;
}

}  // namespace tp::remote_view
