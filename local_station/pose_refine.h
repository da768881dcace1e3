// Refinement of a pose by minimising reprojection error (Ceres), and the temporal check against the
// planar flip ambiguity.
//
// Residuals are on the normalised image plane scaled by the focal length (`pixel_scale`), so they
// are in pixels of an ideal camera: r_i = f * (pi(R X_i + t) - x_i), pi(X) = (X/Z, Y/Z), with the
// observations x_i already undistorted (PinholeCamera::Unproject). The rotation is an angle-axis
// vector; an optional Huber loss (in pixels) down-weights outliers.
//
// Planar flip: for a planar target seen at a distance, a second pose that mirrors the plane's
// normal about the line of sight fits the image almost as well. FlipCandidate() builds it;
// ResolvePlanarFlip() refines both and, when their errors are within `ambiguity_ratio`, keeps the
// one closer in orientation to the previous frame's pose (the temporal check), else the better fit.
#pragma once

#include <optional>
#include <vector>

#include "local_station/pose.h"

namespace tp::station {

struct RefineOptions {
  double pixel_scale = 600;  // focal length used to express residuals in pixels
  double huber_px = 0;       // Huber loss scale in pixels; 0 = plain least squares
  int max_iterations = 20;
  double function_tolerance = 1e-12;
  void Check() const;  // throws tp::InputError naming the field
};

struct RefineResult {
  PoseEstimate pose;  // refined cam_from_object
  double initial_rms_px = 0;
  double final_rms_px = 0;
  int iterations = 0;
};

// Throws InputError for invalid options, mismatched sizes or fewer than 3 points; a non-finite
// initial pose gives status kInvalidInput.
RefineResult RefinePose(const std::vector<Eigen::Vector3d>& points_in_object,
                        const std::vector<Eigen::Vector2d>& normalized_image_points,
                        const Rigid3d& initial_cam_from_object, const RefineOptions& options = {});

// RMS reprojection error in pixels (scaled as above).
double ReprojectionRms(const std::vector<Eigen::Vector3d>& points_in_object,
                       const std::vector<Eigen::Vector2d>& normalized_image_points,
                       const Rigid3d& cam_from_object, double pixel_scale);

// The flipped pose of a planar target whose normal is the object's z axis.
Rigid3d FlipCandidate(const Rigid3d& cam_from_object);

struct FlipOptions {
  RefineOptions refine;
  double ambiguity_ratio = 1.5;  // the two fits count as ambiguous when their RMS differ by less
  void Check() const;            // throws tp::InputError naming the field (refine included)
};

struct FlipResult {
  RefineResult chosen;
  bool ambiguous = false;  // both fits were within ambiguity_ratio
  bool flipped = false;    // the chosen pose is the flip of the initial one
};

FlipResult ResolvePlanarFlip(const std::vector<Eigen::Vector3d>& points_in_object,
                             const std::vector<Eigen::Vector2d>& normalized_image_points,
                             const Rigid3d& initial, const std::optional<Rigid3d>& previous,
                             const FlipOptions& options = {});

}  // namespace tp::station
