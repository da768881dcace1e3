// The remote site's view of the local users (issue 19 part 3): each user's held object and head,
// projected into one remote camera's image and drawn over it.
//
// Projection: p_in_cam = cam_from_world * p_in_world with cam_from_world = world_from_cam^-1, then
// the camera's full model (PinholeCamera::Project: pinhole plus OpenCV radial-tangential
// distortion), so overlays line up with a rendered or recorded image of that camera. Box edges
// are drawn as polylines through kEdgeSamples projected points each, so they bend with the lens
// distortion like the real edges do. Points at or behind the camera (z <= kMinDepthM) are not
// projected: their flags say so and their pixels are NaN.
//
// Box corner order (BoxCornersInObject): corner i has x = +hx if bit 0 of i is set, else -hx;
// y from bit 1 and z from bit 2 likewise.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calib/camera.h"
#include "calib/rigid_transform.h"
#include "core/json.h"
#include "transport/user_state.h"

namespace tp::remote_view {

inline constexpr int kEdgeSamples = 16;         // points per drawn box edge
inline constexpr double kMinDepthM = 0.01;      // nearer points are not projected
inline constexpr double kGazeLengthM = 0.25;    // the drawn line of sight from the head
inline constexpr double kFrustumDepthM = 0.08;  // the drawn head frustum's depth
inline constexpr double kFrustumHalfW = 0.06, kFrustumHalfH = 0.045;  // its far rectangle (m)

struct ProjectedPoint {
  Eigen::Vector2d pixel = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool in_front = false;  // z > kMinDepthM in the camera frame (pixel is set)
  bool in_image = false;  // in front and inside the image
};

struct ProjectedUser {
  std::string station_id;
  bool alive = true;
  bool has_box = false;                       // shape is a box (else only the object centre)
  std::array<ProjectedPoint, 8> box_corners;  // BoxCornersInObject order
  ProjectedPoint object_center;
  ProjectedPoint head;
  ProjectedPoint gaze_end;  // head + kGazeLengthM along the head's +z (line of sight)
};

std::array<Eigen::Vector3d, 8> BoxCornersInObject(const Eigen::Vector3d& half_extents);

ProjectedPoint ProjectPoint(const PinholeCamera& camera, const Rigid3d& cam_from_world,
                            const Eigen::Vector3d& p_in_world);

ProjectedUser ProjectUser(const transport::UserStateSample& state, bool alive,
                          const PinholeCamera& camera, const Rigid3d& world_from_cam);

// BGR colour of the station with this index (a fixed palette, cycled).
cv::Scalar StationColor(int index);

// Draws one user into `image` (CV_8UC3, the camera's size): the box filled translucent and
// outlined (or the object's axes for a mesh), the station id beside it, the head as a marker with
// its frustum and line of sight. A lost station is drawn in grey and labelled "(lost)".
void DrawUser(const transport::UserStateSample& state, const ProjectedUser& projected,
              const PinholeCamera& camera, const Rigid3d& world_from_cam, const cv::Scalar& color,
              cv::Mat* image);

// {"station_id", "alive", "color_bgr", "object_center_px", "box_corners_px", "head_px", ...}:
// pixels as [u, v] or null when behind the camera.
Json ToJson(const ProjectedUser& user, const cv::Scalar& color);

}  // namespace tp::remote_view
