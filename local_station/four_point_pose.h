// Four-point pose of a rectangle of unknown size (paper §2.5.1).
//
// Let v_i be the rays to the four corners (in order around the rectangle) and t_i v_i the corners
// themselves for unknown scales t_i. Two closed forms are implemented:
//
//  - SolveRectangleLinear (the default): the corners of a rectangle form a parallelogram, so
//    t_0 v_0 + t_2 v_2 = t_1 v_1 + t_3 v_3: three linear equations in four unknowns whose null
//    space (one-dimensional for rays not through one plane) gives every t_i up to one common scale,
//    which fixes the plane of the rectangle up to the class of parallel planes, as the paper
//    requires. The right angles are then a check (kNotARectangle), not an input. Unique, linear, no
//    metric information for the orientation.
//  - SolveRectanglePaper: the paper's elimination. With t_0 = 1, the right-angle conditions
//    (t_i v_i - t_{i-1} v_{i-1}) . (t_{i+1} v_{i+1} - t_i v_i) = 0 at corners 0 and 1 give t_3 and
//    t_2 as rational functions of t_1; corners 2 and 3 then give two quartics in t_1 sharing the
//    true root. Differences of the monic polynomials reduce them (a cubic, a quadratic, then a
//    linear polynomial H) and H(t_1) = 0; a leading coefficient that vanishes on the way drops the
//    degree, "an easier set of equations" as the paper says. Exact on exact data; kept as the
//    paper's method and compared with the linear form in tests and in tp_eval_pose.
//
// Object frame (matches the synthetic `fiducials` frame): origin at the rectangle's centre, x along
// corner 0 -> 1, y along 1 -> 2, z = x cross y. Corners are at (-a, -b), (a, -b), (a, b), (-a, b)
// with 2a = |01| and 2b = |12|. With the side lengths in the options the pose is metric; otherwise
// the rectangle's distance is in units where t_0 = 1 (the ray v_0 normalised to unit length).
#pragma once

#include <array>

#include "local_station/pose.h"

namespace tp::station {

struct FourPointOptions {
  double side_01_m = 0;  // length of side 0-1 (0 = unknown: scale-free pose, t_0 = 1)
  double side_12_m = 0;  // length of side 1-2 (0 = unknown)
  // A recovered quadrilateral with a corner further than this from 90 degrees is not a rectangle.
  double max_corner_angle_error_rad = 0.25;
  void Check() const;  // throws tp::InputError naming the field
};

struct RectanglePose {
  PoseEstimate pose;                // cam_from_object, points_in_cam (the 4 corners)
  double side_01 = 0, side_12 = 0;  // recovered side lengths (metres when the size is known)
  double max_corner_angle_error_rad = 0;
};

// `normalized_corners`: the corners on the normalised image plane (x/z, y/z), in order. Throws
// InputError for invalid options (FourPointOptions::Check); bad corners give a status instead.
RectanglePose SolveRectangleLinear(const std::array<Eigen::Vector2d, 4>& normalized_corners,
                                   const FourPointOptions& options = {});
RectanglePose SolveRectanglePaper(const std::array<Eigen::Vector2d, 4>& normalized_corners,
                                  const FourPointOptions& options = {});

// The corners of a w x h rectangle in its object frame, in the order above.
std::array<Eigen::Vector3d, 4> RectangleCorners(double side_01, double side_12);

}  // namespace tp::station
