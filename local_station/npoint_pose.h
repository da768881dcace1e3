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
  double degenerate_tolerance = 1e-9;  // relative singular-value gap below which input is degenerate
};
PoseEstimate SolveNPointLinear(const std::vector<Eigen::Vector3d>& points_in_object,
                               const std::vector<Eigen::Vector2d>& normalized_image_points,
                               const NPointOptions& options = {});

}  // namespace tp
