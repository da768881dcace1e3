#include "local_station/pose_refine.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>

#include "core/check.h"

namespace tp::station {
namespace {

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector3d& X, const Eigen::Vector2d& x, double scale)
      : X_(X), x_(x), scale_(scale) {}

  template <typename T>
  bool operator()(const T* angle_axis, const T* translation, T* residual) const {
    const T X[3] = {T(X_.x()), T(X_.y()), T(X_.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(angle_axis, X, p);
    p[0] += translation[0];
    p[1] += translation[1];
    p[2] += translation[2];
    residual[0] = T(scale_) * (p[0] / p[2] - T(x_.x()));
    residual[1] = T(scale_) * (p[1] / p[2] - T(x_.y()));
    return true;
  }

  Eigen::Vector3d X_;
  Eigen::Vector2d x_;
  double scale_;
};

}  // namespace

double ReprojectionRms(const std::vector<Eigen::Vector3d>& X, const std::vector<Eigen::Vector2d>& x,
                       const Rigid3d& cam_from_object, double pixel_scale) {
  double sum = 0;
  for (size_t i = 0; i < X.size(); ++i) {
    const Eigen::Vector3d p = cam_from_object * X[i];
    sum += (pixel_scale * (p.head<2>() / p.z() - x[i])).squaredNorm();
  }
  return X.empty() ? 0 : std::sqrt(sum / X.size());
}

void RefineOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(pixel_scale) && pixel_scale > 0,
                  "RefineOptions.pixel_scale = " << pixel_scale << ": must be > 0");
  TP_THROW_UNLESS(
      std::isfinite(huber_px) && huber_px >= 0,
      "RefineOptions.huber_px = " << huber_px << ": must be >= 0 (0 = plain least squares)");
  TP_THROW_UNLESS(max_iterations >= 0,
                  "RefineOptions.max_iterations = " << max_iterations << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(function_tolerance) && function_tolerance >= 0,
                  "RefineOptions.function_tolerance = " << function_tolerance << ": must be >= 0");
}

void FlipOptions::Check() const {
  refine.Check();
  TP_THROW_UNLESS(std::isfinite(ambiguity_ratio) && ambiguity_ratio >= 0,
                  "FlipOptions.ambiguity_ratio = " << ambiguity_ratio << ": must be >= 0");
}

RefineResult RefinePose(const std::vector<Eigen::Vector3d>& X,
                        const std::vector<Eigen::Vector2d>& x, const Rigid3d& initial,
                        const RefineOptions& options) {
  options.Check();
  TP_THROW_UNLESS(X.size() == x.size(), "RefinePose: " << X.size() << " object points but "
                                                       << x.size() << " image points");
  TP_THROW_UNLESS(X.size() >= 3, "RefinePose: needs at least 3 points, got " << X.size());
  RefineResult out;
  out.pose.cam_from_object = initial;
  if (!initial.translation.allFinite() || !initial.rotation.coeffs().allFinite()) {
    out.pose.status = PoseStatus::kInvalidInput;
    out.pose.reason = "the initial pose is not finite";
    return out;
  }
  out.initial_rms_px = ReprojectionRms(X, x, initial, options.pixel_scale);
  const Eigen::AngleAxisd aa(initial.rotation);
  double angle_axis[3], translation[3];
  for (int k = 0; k < 3; ++k) {
    angle_axis[k] = aa.angle() * aa.axis()[k];
    translation[k] = initial.translation[k];
  }
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (size_t i = 0; i < X.size(); ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3, 3>(
        new ReprojectionCost(X[i], x[i], options.pixel_scale));
    problem.AddResidualBlock(
        cost, options.huber_px > 0 ? new ceres::HuberLoss(options.huber_px) : nullptr, angle_axis,
        translation);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.gradient_tolerance = 1e-14;
  solver.parameter_tolerance = 1e-14;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  const Eigen::Vector3d w(angle_axis[0], angle_axis[1], angle_axis[2]);
  const double angle = w.norm();
  const Eigen::Quaterniond q = angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                                         : Eigen::Quaterniond::Identity();
  out.pose.cam_from_object =
      Rigid3d(q, Eigen::Vector3d(translation[0], translation[1], translation[2]));
  out.iterations = static_cast<int>(summary.iterations.size());
  out.final_rms_px = ReprojectionRms(X, x, out.pose.cam_from_object, options.pixel_scale);
  bool in_front = true;
  for (const auto& p : X) in_front = in_front && (out.pose.cam_from_object * p).z() > 0;
  if (!summary.IsSolutionUsable() || !std::isfinite(out.final_rms_px) || !in_front) {
    out.pose.status = PoseStatus::kNoSolution;
    out.pose.reason = "refinement failed: " + summary.message;
    out.pose.cam_from_object = initial;
    return out;
  }
  out.pose.status = PoseStatus::kOk;
  out.pose.residual = out.final_rms_px;
  out.pose.points_in_cam.clear();
  for (const auto& p : X) out.pose.points_in_cam.push_back(out.pose.cam_from_object * p);
  return out;
}

Rigid3d FlipCandidate(const Rigid3d& cam_from_object) {
  const Eigen::Vector3d c = cam_from_object.translation;
  const Eigen::Vector3d d = c.normalized();
  const Eigen::Vector3d n = cam_from_object.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d n_flipped =
      2 * n.dot(d) * d - n;  // the normal mirrored about the line of sight
  const Eigen::Quaterniond flip = Eigen::Quaterniond::FromTwoVectors(n, n_flipped);
  return Rigid3d(flip * cam_from_object.rotation, c);
}

FlipResult ResolvePlanarFlip(const std::vector<Eigen::Vector3d>& X,
                             const std::vector<Eigen::Vector2d>& x, const Rigid3d& initial,
                             const std::optional<Rigid3d>& previous, const FlipOptions& options) {
  options.Check();
  FlipResult r;
  const RefineResult a = RefinePose(X, x, initial, options.refine);
  const RefineResult b = RefinePose(X, x, FlipCandidate(initial), options.refine);
  if (!b.pose.ok()) {
    r.chosen = a;
    return r;
  }
  if (!a.pose.ok()) {
    r.chosen = b;
    r.flipped = true;
    return r;
  }
  const double lo = std::min(a.final_rms_px, b.final_rms_px),
               hi = std::max(a.final_rms_px, b.final_rms_px);
  r.ambiguous = hi <= options.ambiguity_ratio * std::max(lo, 1e-9);
  bool take_b = b.final_rms_px < a.final_rms_px;
  if (r.ambiguous && previous) {
    take_b = RotationAngleBetween(b.pose.cam_from_object.rotation, previous->rotation) <
             RotationAngleBetween(a.pose.cam_from_object.rotation, previous->rotation);
  }
  r.chosen = take_b ? b : a;
  r.flipped = take_b;
  return r;
}

}  // namespace tp::station
