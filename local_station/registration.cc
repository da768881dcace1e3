#include "local_station/registration.h"

#include <chrono>
#include <cmath>

#include "core/check.h"
#include "core/yaml.h"
#include "local_station/npoint_pose.h"

namespace tp::station {

TargetLayout MakeTargetLayout(const std::array<Eigen::Vector3d, 4>& c, const std::string& context,
                              double tolerance_m) {
  for (const auto& p : c)
    TP_THROW_UNLESS(p.allFinite(), context << ": a fiducial centre is not finite");
  TargetLayout t;
  t.centers = c;
  const Eigen::Vector3d center = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  // A rectangle: the diagonals bisect each other and have equal length.
  TP_THROW_UNLESS(((c[0] + c[2]) - (c[1] + c[3])).norm() / 2 <= tolerance_m &&
                      std::fabs((c[2] - c[0]).norm() - (c[3] - c[1]).norm()) <= tolerance_m,
                  context << ": the four fiducials do not form a rectangle (in order 0-1-2-3)");
  t.side_01 = 0.5 * ((c[1] - c[0]).norm() + (c[2] - c[3]).norm());
  t.side_12 = 0.5 * ((c[2] - c[1]).norm() + (c[3] - c[0]).norm());
  TP_THROW_UNLESS(t.side_01 > tolerance_m && t.side_12 > tolerance_m,
                  context << ": coincident fiducials");
  const Eigen::Vector3d x = ((c[1] - c[0]) + (c[2] - c[3])).normalized();
  Eigen::Vector3d y = ((c[2] - c[1]) + (c[3] - c[0]));
  y = (y - y.dot(x) * x).normalized();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
  t.fiducials_from_rectangle = Rigid3d(R, center);
  return t;
}

TargetLayout ReadTargetLayout(const std::string& path, const std::string& frame) {
  const YamlReader reader(path);
  const YamlNode markers = YamlNode::Root(reader).Required("markers");
  std::array<Eigen::Vector3d, 4> c;
  std::array<bool, 4> found{};
  for (int i = 0; i < markers.size(); ++i) {
    const YamlNode m = markers.At(i);
    if (m.GetString("frame") != frame) continue;
    const std::string name = m.GetString("name");
    for (int k = 0; k < 4; ++k) {
      if (name != "fiducial" + std::to_string(k)) continue;
      const Eigen::MatrixXd v = m.Required("center").AsMatrix(1, 3);
      c[k] = Eigen::Vector3d(v(0, 0), v(0, 1), v(0, 2));
      found[k] = true;
    }
  }
  for (int k = 0; k < 4; ++k)
    TP_THROW_UNLESS(found[k],
                    path << ": no marker 'fiducial" << k << "' in frame '" << frame << "'");
  return MakeTargetLayout(c, path);
}

TargetLayout SceneTargetLayout(const Scene& scene, const std::string& frame) {
  std::array<Eigen::Vector3d, 4> c;
  std::array<bool, 4> found{};
  for (const Marker& m : scene.markers)
    for (int k = 0; k < 4; ++k)
      if (m.frame == frame && m.name == "fiducial" + std::to_string(k)) {
        c[k] = m.center;
        found[k] = true;
      }
  for (int k = 0; k < 4; ++k)
    TP_THROW_UNLESS(found[k],
                    scene.file << ": no marker 'fiducial" << k << "' in frame '" << frame << "'");
  return MakeTargetLayout(c, scene.file);
}

PoseStreamToolSource::PoseStreamToolSource(PoseStream s) : stream_(std::move(s)) {}

bool PoseStreamToolSource::RobotFromTool(int64_t frame, double, Rigid3d* out) {
  if (frame >= 0 && frame < static_cast<int64_t>(stream_.poses.size()) &&
      stream_.poses[frame].frame_index == frame) {
    *out = stream_.poses[frame].pose;
    return true;
  }
  for (const TimedPose& p : stream_.poses)
    if (p.frame_index == frame) {
      *out = p.pose;
      return true;
    }
  return false;
}

void RegistrationOptions::Check() const {
  tracker.Check();
  flip.Check();
  TP_THROW_UNLESS(fiducials_from_tool.translation.allFinite() &&
                      fiducials_from_tool.rotation.coeffs().allFinite() &&
                      std::abs(fiducials_from_tool.rotation.norm() - 1) < 1e-6,
                  "RegistrationOptions.fiducials_from_tool is not a finite rigid transform (unit "
                  "quaternion, finite translation)");
}

VisualRegistration::VisualRegistration(const PinholeCamera& camera, const TargetLayout& layout,
                                       const RegistrationOptions& options)
    : camera_(camera), layout_(layout), options_(options), tracker_(options.tracker) {
  options_.flip.refine.pixel_scale = camera_.fx();  // residuals in pixels of this camera
  options_.Check();
  const Rigid3d rect_from_fiducials = layout_.fiducials_from_rectangle.Inverse();
  for (const auto& c : layout_.centers) object_points_.push_back(rect_from_fiducials * c);
  normalized_.resize(4);
}

void VisualRegistration::Process(const cv::Mat& bgr, int64_t frame, double t, ToolPoseSource* tool,
                                 RegistrationOutput* out) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  tracker_.Process(bgr, &track_);
  const auto t1 = Clock::now();
  out->frame = frame;
  out->target = track_.state;
  out->image_points = track_.points;
  out->pose_valid = false;
  out->has_robot = false;
  out->status = PoseStatus::kInvalidInput;
  out->reason.clear();
  if (track_.state != TargetState::kLost) {
    for (int i = 0; i < 4; ++i) normalized_[i] = camera_.Unproject(track_.points[i]).head<2>();
    PoseEstimate pose;
    if (options_.solver == PoseSolver::kNPointLinear) {
      pose = SolveNPointLinear(object_points_, normalized_);
    } else {
      FourPointOptions fp;
      fp.side_01_m = layout_.side_01;
      fp.side_12_m = layout_.side_12;
      const std::array<Eigen::Vector2d, 4> n = {normalized_[0], normalized_[1], normalized_[2],
                                                normalized_[3]};
      pose = options_.solver == PoseSolver::kFourPointPaper ? SolveRectanglePaper(n, fp).pose
                                                            : SolveRectangleLinear(n, fp).pose;
    }
    if (pose.ok() && options_.refine) {
      const FlipResult flip = ResolvePlanarFlip(object_points_, normalized_, pose.cam_from_object,
                                                last_pose_, options_.flip);
      if (flip.chosen.pose.ok()) pose = flip.chosen.pose;
    }
    out->status = pose.status;
    out->reason = pose.reason;
    if (pose.ok()) {
      // cam_from_fiducials = cam_from_rectangle * rectangle_from_fiducials
      const Rigid3d cam_from_rect = pose.cam_from_object;
      last_pose_ = cam_from_rect;
      out->cam_from_fiducials = cam_from_rect * layout_.fiducials_from_rectangle.Inverse();
      out->reprojection_rms_px =
          ReprojectionRms(object_points_, normalized_, cam_from_rect, camera_.fx());
      out->pose_valid = true;
      last_cam_from_fiducials_ = out->cam_from_fiducials;
    }
  }
  out->has_any_pose = last_cam_from_fiducials_.has_value();
  if (!out->pose_valid && out->has_any_pose) out->cam_from_fiducials = *last_cam_from_fiducials_;
  out->pose_stale = !out->pose_valid && out->has_any_pose;
  Rigid3d robot_from_tool;
  if (out->has_any_pose && tool != nullptr && tool->RobotFromTool(frame, t, &robot_from_tool)) {
    // cam_from_robot = cam_from_fiducials * fiducials_from_tool * tool_from_robot
    out->cam_from_robot =
        out->cam_from_fiducials * options_.fiducials_from_tool * robot_from_tool.Inverse();
    out->has_robot = true;
  }
  const auto t2 = Clock::now();
  out->track_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  out->pose_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
}

}  // namespace tp::station
