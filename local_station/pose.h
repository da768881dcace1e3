// Pose estimation from point correspondences (paper §2.5): common result type and the solvers.
//
// Inputs are image measurements already mapped to the camera's normalised image plane
// (PinholeCamera::Unproject: x = (X/Z, Y/Z, 1), distortion removed), so the solvers are independent
// of the intrinsics. Every solver returns a status: a degenerate or invalid input gives a "no pose"
// status with a reason, never a wrong pose presented as valid.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "calib/rigid_transform.h"

namespace tp::station {

enum class PoseStatus {
  kOk = 0,
  kTooFewPoints,   // fewer than the solver needs
  kInvalidInput,   // NaN/inf coordinates, points behind the camera, sizes that differ
  kDegenerate,     // collinear or coincident points, a singular system
  kNotARectangle,  // four-point solver: the recovered quadrilateral is not a rectangle
  kNoSolution,     // the algebra gave no admissible (positive-depth) solution
};

const char* PoseStatusName(PoseStatus s);

struct PoseEstimate {
  PoseStatus status = PoseStatus::kInvalidInput;
  std::string reason;                          // human-readable, empty when ok
  Rigid3d cam_from_object;                     // valid only when ok()
  std::vector<Eigen::Vector3d> points_in_cam;  // the recovered points (solver-dependent), metres
  double residual = 0;  // solver-specific algebraic residual (0 on exact data)

  bool ok() const { return status == PoseStatus::kOk; }
};

// Absolute orientation: the rigid transform a_from_b minimising sum |a_i - (R b_i + t)|^2 (Horn
// 1987 / Umeyama 1991, SVD with the reflection fix). Needs >= 3 non-collinear points.
bool AbsoluteOrientation(const std::vector<Eigen::Vector3d>& points_in_a,
                         const std::vector<Eigen::Vector3d>& points_in_b, Rigid3d* a_from_b);

}  // namespace tp::station
