#include "calib/rigid_transform.h"

#include <cmath>

#include "core/check.h"

namespace tp {

Eigen::Matrix4d Rigid3d::ToMatrix4() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = RotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix3x4() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = RotationMatrix();
  m.col(3) = translation;
  return m;
}

namespace {

// max |R^T R - I| (infinite for non-finite input).
double OrthonormalityError(const Eigen::Matrix3d& R) {
  if (!R.allFinite()) return INFINITY;
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

}  // namespace

bool IsRotationMatrix(const Eigen::Matrix3d& R, double tolerance) {
  const double ortho = OrthonormalityError(R);
  return ortho <= tolerance && std::abs(R.determinant() - 1.0) <= tolerance;
}

void CheckRotationMatrix(const Eigen::Matrix3d& R, const std::string& context, double tolerance) {
  TP_THROW_UNLESS(R.allFinite(), context << ": rotation has non-finite entries");
  const double ortho = OrthonormalityError(R);
  TP_THROW_UNLESS(ortho <= tolerance, context << ": rotation is not orthonormal (|R^T R - I| = "
                                              << ortho << "), tolerance " << tolerance);
  const double det = R.determinant();
  TP_THROW_UNLESS(det > 0, context << ": rotation is a reflection (det = " << det
                                   << "); a right-handed rotation has det = +1");
  TP_THROW_UNLESS(std::abs(det - 1.0) <= tolerance, context << ": rotation determinant is " << det
                                                            << ", expected 1 (tolerance "
                                                            << tolerance << ")");
}

Rigid3d RigidFromMatrix(const Eigen::MatrixXd& m, const std::string& context, double tolerance) {
  TP_THROW_UNLESS(
      (m.rows() == 3 || m.rows() == 4) && m.cols() == 4,
      context << ": expected a 3x4 [R|t] or 4x4 matrix, got " << m.rows() << "x" << m.cols());
  TP_THROW_UNLESS(m.allFinite(), context << ": matrix has non-finite entries");
  if (m.rows() == 4) {
    const Eigen::RowVector4d last = m.row(3);
    const Eigen::RowVector4d expected(0, 0, 0, 1);
    TP_THROW_UNLESS(
        (last - expected).cwiseAbs().maxCoeff() <= tolerance,
        context << ": last row of a 4x4 transform must be [0 0 0 1], got [" << last << "]");
  }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  CheckRotationMatrix(R, context, tolerance);
  return Rigid3d(R, Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

double RotationAngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
  // atan2 form is accurate for both small and large angles (acos(w) loses precision near 0).
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up) {
  TP_THROW_UNLESS(eye.allFinite() && target.allFinite() && up.allFinite(),
                  "LookAt: non-finite eye, target or up");
  const Eigen::Vector3d view = target - eye;
  TP_THROW_UNLESS(view.norm() > 0,
                  "LookAt: eye and target coincide at [" << eye.transpose() << "]");
  const Eigen::Vector3d z = view.normalized();
  TP_THROW_UNLESS(up.norm() > 0, "LookAt: up vector is zero");
  const Eigen::Vector3d x_raw = z.cross(up.normalized());
  // sin(angle between up and the viewing direction) below ~1e-9 rad: no usable "right" direction.
  TP_THROW_UNLESS(x_raw.norm() > 1e-9, "LookAt: up [" << up.transpose()
                                                      << "] is parallel to the viewing direction ["
                                                      << z.transpose() << "]");
  // x = right, y = down (so world `up` has a negative y component: it points up in the image).
  const Eigen::Vector3d x = x_raw.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return Rigid3d(R, eye);
}

}  // namespace tp
