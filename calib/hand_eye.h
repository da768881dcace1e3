// Hand-eye calibration of the target on the arm: fiducials_from_tool.
//
// The camera is held still while the arm moves the target through N poses (eye-to-hand), so
//   cam_from_fiducials_i = cam_from_robot * robot_from_tool_i * tool_from_fiducials
// with two constant unknowns X = tool_from_fiducials and Y = cam_from_robot (the AX = ZB form).
// Relative motions eliminate Y: (robot_from_tool_i^-1 robot_from_tool_j) X = X
// (cam_from_fiducials_i^-1 cam_from_fiducials_j), the classic AX = XB, solved in closed form (Park
// and Martin 1994: rotation by SVD of the rotation-vector pairs, then linear least squares for the
// translation), and then refined jointly for X and Y over all poses with Ceres (rotation residuals
// in radians weighted by `rotation_weight_m` metres, translation residuals in metres, Huber loss).
#pragma once

#include <vector>

#include "calib/rigid_transform.h"

namespace tp {

struct HandEyeOptions {
  double rotation_weight_m = 0.1;  // a radian of rotation error counts as this many metres
  double huber_m = 0.01;           // Huber loss scale on the residuals (metres); 0 = none
  double min_rotation_spread_rad =
      0.05;            // relative rotations must span at least two axes by this much
  void Check() const;  // throws tp::InputError naming the field
};

struct HandEyeResult {
  Rigid3d tool_from_fiducials;                         // X
  Rigid3d cam_from_robot;                              // Y
  double rms_rotation_rad = 0, rms_translation_m = 0;  // residuals over the poses
  Rigid3d closed_form_tool_from_fiducials;             // before refinement
};

// Throws InputError for fewer than 3 poses, different counts, or degenerate motion (all relative
// rotations about one axis, which leaves X's translation along it unobservable).
HandEyeResult CalibrateHandEye(const std::vector<Rigid3d>& robot_from_tool,
                               const std::vector<Rigid3d>& cam_from_fiducials,
                               const HandEyeOptions& options = {});

// The peer: OpenCV's cv::calibrateHandEye in the eye-to-hand arrangement (it is given the inverted
// arm poses, tool_from_robot, and returns robot_from_cam), with tool_from_fiducials then taken from
// the first pose pair. `method` is a cv::HandEyeCalibrationMethod (Tsai, Park, Horaud, Andreff,
// Daniilidis).
Rigid3d HandEyeOpenCv(const std::vector<Rigid3d>& robot_from_tool,
                      const std::vector<Rigid3d>& cam_from_fiducials, int method);

}  // namespace tp
