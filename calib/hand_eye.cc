#include "calib/hand_eye.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/SVD>
#include <cmath>
#include <opencv2/calib3d.hpp>

#include "core/check.h"

namespace tp {
namespace {

Eigen::Vector3d Log(const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q);
  return aa.angle() * aa.axis();
}

// Residual of one pose: cam_from_fiducials^-1 * Y * B * X should be the identity.
struct PoseCost {
  PoseCost(const Rigid3d& B, const Rigid3d& C, double w) : B_(B), C_inv_(C.Inverse()), w_(w) {}

  template <typename T>
  static void Compose(const T* aa1, const T* t1, const T* aa2, const T* t2, T* aa, T* t) {
    // (R1, t1) * (R2, t2) = (R1 R2, R1 t2 + t1), with quaternions for the product.
    T q1[4], q2[4], q[4];
    ceres::AngleAxisToQuaternion(aa1, q1);
    ceres::AngleAxisToQuaternion(aa2, q2);
    ceres::QuaternionProduct(q1, q2, q);
    ceres::QuaternionToAngleAxis(q, aa);
    T r[3];
    ceres::AngleAxisRotatePoint(aa1, t2, r);
    for (int k = 0; k < 3; ++k) t[k] = r[k] + t1[k];
  }

  template <typename T>
  bool operator()(const T* x_aa, const T* x_t, const T* y_aa, const T* y_t, T* residual) const {
    const Eigen::Vector3d b_aa = Log(B_.rotation), c_aa = Log(C_inv_.rotation);
    const T B_aa[3] = {T(b_aa.x()), T(b_aa.y()), T(b_aa.z())};
    const T B_t[3] = {T(B_.translation.x()), T(B_.translation.y()), T(B_.translation.z())};
    const T C_aa[3] = {T(c_aa.x()), T(c_aa.y()), T(c_aa.z())};
    const T C_t[3] = {T(C_inv_.translation.x()), T(C_inv_.translation.y()),
                      T(C_inv_.translation.z())};
    T bx_aa[3], bx_t[3], ybx_aa[3], ybx_t[3], e_aa[3], e_t[3];
    Compose(B_aa, B_t, x_aa, x_t, bx_aa, bx_t);
    Compose(y_aa, y_t, bx_aa, bx_t, ybx_aa, ybx_t);
    Compose(C_aa, C_t, ybx_aa, ybx_t, e_aa, e_t);
    for (int k = 0; k < 3; ++k) {
      residual[k] = T(w_) * e_aa[k];
      residual[3 + k] = e_t[k];
    }
    return true;
  }

  Rigid3d B_, C_inv_;
  double w_;
};

}  // namespace

void HandEyeOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(rotation_weight_m) && rotation_weight_m > 0,
                  "HandEyeOptions.rotation_weight_m = " << rotation_weight_m << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(huber_m) && huber_m >= 0,
                  "HandEyeOptions.huber_m = " << huber_m << ": must be >= 0 (0 = no Huber loss)");
  TP_THROW_UNLESS(
      std::isfinite(min_rotation_spread_rad) && min_rotation_spread_rad >= 0,
      "HandEyeOptions.min_rotation_spread_rad = " << min_rotation_spread_rad << ": must be >= 0");
}

HandEyeResult CalibrateHandEye(const std::vector<Rigid3d>& B, const std::vector<Rigid3d>& C,
                               const HandEyeOptions& options) {
  options.Check();
  TP_THROW_UNLESS(B.size() == C.size(),
                  "hand-eye: " << B.size() << " arm poses but " << C.size() << " camera poses");
  TP_THROW_UNLESS(B.size() >= 3, "hand-eye: needs at least 3 pose pairs, got " << B.size());
  for (size_t i = 0; i < B.size(); ++i)
    TP_THROW_UNLESS(B[i].translation.allFinite() && B[i].rotation.coeffs().allFinite() &&
                        C[i].translation.allFinite() && C[i].rotation.coeffs().allFinite(),
                    "hand-eye: pose pair " << i << " is not finite");
  // Relative motions against pose 0 and consecutive ones: A_k X = X B_k.
  std::vector<Rigid3d> As, Bs;
  for (size_t i = 0; i < B.size(); ++i)
    for (size_t j = i + 1; j < B.size(); ++j) {
      As.push_back(B[i].Inverse() * B[j]);
      Bs.push_back(C[i].Inverse() * C[j]);
    }
  // Rotation: R_X log(R_B) = log(R_A) (Park and Martin), by SVD of sum beta alpha^T.
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < As.size(); ++k) {
    const Eigen::Vector3d a = Log(As[k].rotation), b = Log(Bs[k].rotation);
    M += b * a.transpose();
    spread += a * a.transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> spread_svd(spread);
  TP_THROW_UNLESS(
      std::sqrt(spread_svd.singularValues()(1) / As.size()) >= options.min_rotation_spread_rad,
      "hand-eye: the arm's rotations span fewer than two axes (second singular value "
          << std::sqrt(spread_svd.singularValues()(1) / As.size())
          << " rad); rotate the target about at least two different axes");
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d Rx = svd.matrixV() * D * svd.matrixU().transpose();
  // Translation: (R_A - I) t_X = R_X t_B - t_A, stacked.
  Eigen::MatrixXd L(3 * As.size(), 3);
  Eigen::VectorXd r(3 * As.size());
  for (size_t k = 0; k < As.size(); ++k) {
    L.block<3, 3>(3 * k, 0) = As[k].RotationMatrix() - Eigen::Matrix3d::Identity();
    r.segment<3>(3 * k) = Rx * Bs[k].translation - As[k].translation;
  }
  const Eigen::Vector3d tx = L.colPivHouseholderQr().solve(r);
  HandEyeResult out;
  out.closed_form_tool_from_fiducials = Rigid3d(Rx, tx);
  // Y from every pose, averaged (rotation by quaternion mean, translation by mean).
  const Rigid3d X0 = out.closed_form_tool_from_fiducials;
  Eigen::Vector4d qsum = Eigen::Vector4d::Zero();
  Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
  Eigen::Quaterniond ref;
  for (size_t i = 0; i < B.size(); ++i) {
    const Rigid3d Yi = C[i] * X0.Inverse() * B[i].Inverse();
    Eigen::Quaterniond q = Yi.rotation;
    if (i == 0) ref = q;
    if (q.coeffs().dot(ref.coeffs()) < 0) q.coeffs() *= -1;
    qsum += q.coeffs();
    tsum += Yi.translation;
  }
  const Rigid3d Y0(Eigen::Quaterniond(qsum.normalized()), tsum / B.size());

  // Joint refinement over all poses.
  Eigen::Vector3d x_aa = Log(X0.rotation), y_aa = Log(Y0.rotation);
  double xa[3] = {x_aa.x(), x_aa.y(), x_aa.z()},
         xt[3] = {X0.translation.x(), X0.translation.y(), X0.translation.z()};
  double ya[3] = {y_aa.x(), y_aa.y(), y_aa.z()},
         yt[3] = {Y0.translation.x(), Y0.translation.y(), Y0.translation.z()};
  ceres::Problem problem;
  for (size_t i = 0; i < B.size(); ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<PoseCost, 6, 3, 3, 3, 3>(
        new PoseCost(B[i], C[i], options.rotation_weight_m));
    problem.AddResidualBlock(cost,
                             options.huber_m > 0 ? new ceres::HuberLoss(options.huber_m) : nullptr,
                             xa, xt, ya, yt);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 100;
  so.function_tolerance = 1e-15;
  so.gradient_tolerance = 1e-15;
  so.parameter_tolerance = 1e-15;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  auto to_rigid = [](const double* aa, const double* t) {
    const Eigen::Vector3d w(aa[0], aa[1], aa[2]);
    const double a = w.norm();
    return Rigid3d(
        a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, w / a)) : Eigen::Quaterniond::Identity(),
        Eigen::Vector3d(t[0], t[1], t[2]));
  };
  out.tool_from_fiducials = to_rigid(xa, xt);
  out.cam_from_robot = to_rigid(ya, yt);
  double sr = 0, st = 0;
  for (size_t i = 0; i < B.size(); ++i) {
    const Rigid3d e = C[i].Inverse() * out.cam_from_robot * B[i] * out.tool_from_fiducials;
    sr += Log(e.rotation).squaredNorm();
    st += e.translation.squaredNorm();
  }
  out.rms_rotation_rad = std::sqrt(sr / B.size());
  out.rms_translation_m = std::sqrt(st / B.size());
  return out;
}

Rigid3d HandEyeOpenCv(const std::vector<Rigid3d>& B, const std::vector<Rigid3d>& C, int method) {
  TP_THROW_UNLESS(B.size() == C.size() && B.size() >= 3,
                  "hand-eye (OpenCV): needs at least 3 pose pairs of equal count");
  std::vector<cv::Mat> Rg, tg, Rt, tt;
  auto mat = [](const Eigen::Matrix3d& R) {
    cv::Mat m(3, 3, CV_64F);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) m.at<double>(i, j) = R(i, j);
    return m;
  };
  auto vec = [](const Eigen::Vector3d& t) {
    return cv::Mat((cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z()));
  };
  for (size_t i = 0; i < B.size(); ++i) {
    const Rigid3d tool_from_robot = B[i].Inverse();
    Rg.push_back(mat(tool_from_robot.RotationMatrix()));
    tg.push_back(vec(tool_from_robot.translation));
    Rt.push_back(mat(C[i].RotationMatrix()));
    tt.push_back(vec(C[i].translation));
  }
  cv::Mat R, t;
  cv::calibrateHandEye(Rg, tg, Rt, tt, R, t, static_cast<cv::HandEyeCalibrationMethod>(method));
  Eigen::Matrix3d Re;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Re(i, j) = R.at<double>(i, j);
  const Rigid3d robot_from_cam(Re,
                               Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
  return B[0].Inverse() * robot_from_cam * C[0];
}

}  // namespace tp
