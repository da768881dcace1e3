#include "local_station/pose.h"

#include <Eigen/SVD>
#include <cmath>

namespace tp::station {

const char* PoseStatusName(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return "ok";
    case PoseStatus::kTooFewPoints:
      return "too_few_points";
    case PoseStatus::kInvalidInput:
      return "invalid_input";
    case PoseStatus::kDegenerate:
      return "degenerate";
    case PoseStatus::kNotARectangle:
      return "not_a_rectangle";
    case PoseStatus::kNoSolution:
      return "no_solution";
  }
  return "unknown";
}

bool AbsoluteOrientation(const std::vector<Eigen::Vector3d>& points_in_a,
                         const std::vector<Eigen::Vector3d>& points_in_b, Rigid3d* a_from_b) {
  const size_t n = points_in_a.size();
  if (a_from_b == nullptr || n != points_in_b.size() || n < 3) return false;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    if (!points_in_a[i].allFinite() || !points_in_b[i].allFinite()) return false;
    ca += points_in_a[i];
    cb += points_in_b[i];
  }
  ca /= static_cast<double>(n);
  cb /= static_cast<double>(n);
  // Cross-covariance H = sum (a_i - ca)(b_i - cb)^T; R = argmax trace(R^T H) over proper rotations.
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  double spread_a = 0, spread_b = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d da = points_in_a[i] - ca, db = points_in_b[i] - cb;
    H.noalias() += da * db.transpose();
    spread_a += da.squaredNorm();
    spread_b += db.squaredNorm();
  }
  if (!(spread_a > 0) || !(spread_b > 0)) return false;  // all points coincide
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d& sv = svd.singularValues();
  // Rank of H below 2 (collinear or coincident points in either set): the rotation about the line
  // is free. 1e-10 relative: far below any real configuration's ratio, far above round-off
  // (~1e-16).
  constexpr double kRankTolerance = 1e-10;
  if (!(sv(1) > kRankTolerance * sv(0))) return false;
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  // Reflection fix (Umeyama 1991): force det R = +1 by flipping the direction of the smallest
  // singular value; this is also what makes coplanar sets (sv(2) = 0) come out right.
  Eigen::Vector3d d(1, 1, 1);
  if (U.determinant() * V.determinant() < 0) d(2) = -1;
  const Eigen::Matrix3d R = U * d.asDiagonal() * V.transpose();
  *a_from_b = Rigid3d(R, ca - R * cb);
  return true;
}

}  // namespace tp::station
