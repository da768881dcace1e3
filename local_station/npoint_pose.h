// n-point linear pose estimation (paper §2.5.2).
#pragma once

#include "local_station/pose.h"

namespace tp {

// n-point linear pose (paper §2.5.2; A. Ansar and K. Daniilidis, "Linear pose estimation from points
// or lines", IEEE PAMI 25(5), 2003). With w_i = t_i p_i (p_i the normalised image point, t_i the
// depth-like scale), every pair gives t_ii p_ii + t_jj p_jj - 2 t_ij p_ij - rho d_ij^2 = 0, linear in
// the n(n+1)/2 products t_ij and rho. The SVD kernel of that system (dimension n+1) is relinearised
// through the quadratic constraints t_ij t_kl = t_ik t_jl, solved again by SVD, fixed by rho = 1;
// the depths follow as sqrt(t_ii), then the rigid transform by absolute orientation (Horn/Umeyama).
// Any n >= 4 points in general position (coplanar allowed, not collinear).
struct NPointOptions {
  // Smallest over largest singular value of the relinearised system (with rho = 1) below which its
  // kernel is taken as not one-dimensional: kDegenerate.
  double degenerate_tolerance = 1e-9;
  // Second principal extent of the object points over the first below which they are collinear.
  double collinear_tolerance = 1e-6;
  // Distance between two object points over their rms distance to the centroid below which they coincide.
  double coincident_tolerance = 1e-6;
  // Most iterative-refinement steps of the relinearised least squares (fast path; it stops earlier
  // when converged, and falls back to an SVD when it does not converge).
  int max_refinement_steps = 8;
  // RMS misfit of the rigid fit to the recovered points, over the object's rms size, above which the
  // correspondences are declared inconsistent (kNoSolution); 1 px noise gives ~1e-3.
  double max_relative_fit_error = 0.25;
};
PoseEstimate SolveNPointLinear(const std::vector<Eigen::Vector3d>& points_in_object,
                               const std::vector<Eigen::Vector2d>& normalized_image_points,
                               const NPointOptions& options = {});

}  // namespace tp
