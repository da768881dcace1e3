// Visual registration (paper §2.5): from head-camera frames to cam_from_fiducials and
// cam_from_robot.
//
//   cam_from_robot = cam_from_fiducials * fiducials_from_robot,
//   fiducials_from_robot = fiducials_from_tool * tool_from_robot   (the arm's forward kinematics)
//
// which is the paper's T_R^C = T_F^C T_R^F. Per frame: the fiducial tracker gives the four image
// points; they are undistorted with the camera model; the four-point solver (or the n-point solver)
// gives the pose; optionally Ceres refines it with the temporal flip check. While the target is
// lost the last pose is kept for display and flagged stale.
#pragma once

#include <array>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/camera.h"
#include "datasets/frame.h"
#include "datasets/synthetic/scene.h"
#include "local_station/fiducials.h"
#include "local_station/four_point_pose.h"
#include "local_station/pose_refine.h"

namespace tp::station {

// The four fiducial centres of a target in its own frame (`fiducials`), in tracker order.
struct TargetLayout {
  std::array<Eigen::Vector3d, 4> centers;  // metres, in the fiducials frame
  // Derived: the rectangle's frame (centre, x along 0->1, y along 1->2) and its sides.
  Rigid3d fiducials_from_rectangle;
  double side_01 = 0, side_12 = 0;
};

// Builds the layout from four centres; throws InputError (naming `context`) if they are not a
// rectangle to within `tolerance_m`.
TargetLayout MakeTargetLayout(const std::array<Eigen::Vector3d, 4>& centers,
                              const std::string& context, double tolerance_m = 1e-4);
// Reads markers.yaml as written by tp_synth: markers fiducial0..fiducial3 of `frame`.
TargetLayout ReadTargetLayout(const std::string& markers_yaml,
                              const std::string& frame = "fiducials");
// The same from a synthetic scene's markers.
TargetLayout SceneTargetLayout(const Scene& scene, const std::string& frame = "fiducials");

// Where tool_from_robot comes from: the arm's forward kinematics (haptics issue) or, until then,
// the synthetic sequence's ground truth.
class ToolPoseSource {
 public:
  virtual ~ToolPoseSource() = default;
  // robot_from_tool at frame `frame` (time t); false if unknown.
  virtual bool RobotFromTool(int64_t frame, double t, Rigid3d* robot_from_tool) = 0;
};

// Ground truth from a dataset pose stream `robot_from_tool`, looked up by frame index.
class PoseStreamToolSource : public ToolPoseSource {
 public:
  explicit PoseStreamToolSource(PoseStream robot_from_tool);
  bool RobotFromTool(int64_t frame, double t, Rigid3d* robot_from_tool) override;

 private:
  PoseStream stream_;
};

enum class PoseSolver { kFourPointLinear, kFourPointPaper, kNPointLinear };

struct RegistrationOptions {
  // The pose uses the raw centroids (accurate to ~0.1 px) where measured and the tracker's
  // prediction where a fiducial is hidden: under fast head motion the alpha-beta estimate lags by
  // about (1 - alpha) / beta times the image acceleration (px), 1.8 px median on the synthetic
  // sequence.
  RegistrationOptions() { tracker.output_filtered = false; }

  TrackerOptions tracker;
  PoseSolver solver = PoseSolver::kFourPointLinear;
  bool refine = true;  // Ceres refinement with the temporal flip check
  FlipOptions flip;
  Rigid3d fiducials_from_tool;  // hand-eye (calibration issue); identity until known
  void Check() const;           // throws tp::InputError naming the field (nested included)
};

struct RegistrationOutput {
  int64_t frame = -1;
  TargetState target = TargetState::kLost;
  bool pose_valid = false;  // a pose was estimated from this frame
  bool pose_stale = false;  // no pose this frame; cam_from_fiducials is the last one (for display)
  bool has_any_pose = false;  // some pose has been estimated so far
  Rigid3d cam_from_fiducials;
  bool has_robot = false;  // cam_from_robot is valid (a pose and the arm's pose)
  Rigid3d cam_from_robot;
  std::array<Eigen::Vector2d, 4> image_points;  // tracker output, distorted pixels
  double reprojection_rms_px = 0;
  PoseStatus status = PoseStatus::kInvalidInput;
  std::string reason;
  double track_ms = 0, pose_ms = 0;  // time of the stages for this frame
};

class VisualRegistration {
 public:
  // Throws InputError for invalid options (RegistrationOptions::Check).
  VisualRegistration(const PinholeCamera& camera, const TargetLayout& layout,
                     const RegistrationOptions& options = {});
  // `tool` may be null (then only cam_from_fiducials is produced).
  void Process(const cv::Mat& bgr, int64_t frame, double t, ToolPoseSource* tool,
               RegistrationOutput* out);
  const FiducialTracker& tracker() const { return tracker_; }

 private:
  PinholeCamera camera_;
  TargetLayout layout_;
  RegistrationOptions options_;
  FiducialTracker tracker_;
  TrackerOutput track_;
  std::optional<Rigid3d> last_pose_;                // cam_from_rectangle, for the flip check
  std::optional<Rigid3d> last_cam_from_fiducials_;  // kept for display while the target is lost
  std::vector<Eigen::Vector3d> object_points_;      // fiducial centres in the rectangle frame
  std::vector<Eigen::Vector2d> normalized_;
};

}  // namespace tp::station
