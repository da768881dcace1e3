// n-point linear pose estimation (paper §2.5.2).
#pragma once

#include "local_station/pose.h"

namespace tp::station {

// n-point linear pose (paper §2.5.2; A. Ansar and K. Daniilidis, "Linear pose estimation from
// points or lines", IEEE PAMI 25(5), 2003). With w_i = t_i p_i (p_i = (x, y, 1) the normalised
// image point, t_i the depth), every pair gives t_ii p_ii + t_jj p_jj - 2 t_ij p_ij - rho d_ij^2 =
// 0, linear in the n(n+1)/2 products t_ij and rho. The kernel of that system (dimension n+1;
// computed in closed form, it is the span of the paper's n+1 smallest singular vectors) is
// relinearised through the quadratic constraints t_ii t_jj = t_ij^2, t_ii t_jk = t_ij t_ik, t_ij
// t_kl = t_ik t_jl = t_il t_jk, a linear least-squares problem in the products lambda_kl of the
// kernel coordinates whose solution is one-dimensional, fixed by rho = 1; the depths follow as
// sqrt(t_ii), then the rigid transform by absolute orientation (Horn/Umeyama). No initial guess, no
// iteration on the pose. Any n >= 4 points in general position (coplanar allowed, e.g. the 4-point
// rectangle; not collinear). Cost grows as O(n^6): ~7 us for n = 4, ~85 us for n = 9, ~3 ms for n =
// 20 (one core, Release).
//
// Statuses: kTooFewPoints (n < 4); kInvalidInput (sizes differ, non-finite values); kDegenerate
// (coincident or collinear object points, rays 90 degrees apart, or a relinearised system whose
// kernel is not one-dimensional: symmetric configurations such as a square plus its centre seen
// head-on, or targets so small/far that perspective is lost); kNoSolution (a negative squared
// depth, or recovered points that are not a rigid copy of the object: inconsistent
// correspondences). points_in_cam holds the recovered points, residual the rms of the relinearised
// system (0 on exact data). Exact data, 20 cm target 0.4-0.8 m away, 2000 random views per case
// (rotation error): median 1e-13..1e-15; worst 2e-10 (n = 4 general), 3e-9 (4-point rectangle, 3
// views above 1e-9), 5e-8 (4 random coplanar points, 3% above 1e-9), 1e-9 (5 coplanar), below 3e-10
// for n >= 6. The floor is the relinearised system's condition number (up to ~1e8 for coplanar
// 4-point views) times round-off.
struct NPointOptions {
  // Smallest over largest singular value of the relinearised system (with rho = 1) below which its
  // kernel is taken as not one-dimensional: kDegenerate.
  double degenerate_tolerance = 1e-9;
  // Second principal extent of the object points over the first below which they are collinear.
  double collinear_tolerance = 1e-6;
  // Distance between two object points over their rms distance to the centroid below which they
  // coincide.
  double coincident_tolerance = 1e-6;
  // Most iterative-refinement steps of the relinearised least squares (fast path; it stops earlier
  // when converged, and falls back to an SVD when it does not converge).
  int max_refinement_steps = 8;
  // RMS misfit of the rigid fit to the recovered points, over the object's rms size, above which
  // the correspondences are declared inconsistent (kNoSolution); 1 px noise gives ~1e-3.
  double max_relative_fit_error = 0.25;
  void Check() const;  // throws tp::InputError naming the field
};
// Throws InputError for invalid options (NPointOptions::Check); bad data gives a status instead.
PoseEstimate SolveNPointLinear(const std::vector<Eigen::Vector3d>& points_in_object,
                               const std::vector<Eigen::Vector2d>& normalized_image_points,
                               const NPointOptions& options = {});

}  // namespace tp::station
