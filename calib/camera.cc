#include "calib/camera.h"

#include <Eigen/LU>
#include <cmath>

#include "core/check.h"

namespace tp {

PinholeCamera::PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                             const Distortion& distortion, const std::string& context)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(distortion) {
  TP_THROW_UNLESS(width > 0, context << ": image_width must be positive, got " << width);
  TP_THROW_UNLESS(height > 0, context << ": image_height must be positive, got " << height);
  TP_THROW_UNLESS(std::isfinite(fx) && fx > 0, context << ": fx must be positive, got " << fx);
  TP_THROW_UNLESS(std::isfinite(fy) && fy > 0, context << ": fy must be positive, got " << fy);
  TP_THROW_UNLESS(std::isfinite(cx), context << ": cx must be finite, got " << cx);
  TP_THROW_UNLESS(std::isfinite(cy), context << ": cy must be finite, got " << cy);
  const char* names[5] = {"k1", "k2", "p1", "p2", "k3"};
  const std::array<double, 5> d = distortion.ToArray();
  for (int i = 0; i < 5; ++i) {
    TP_THROW_UNLESS(std::isfinite(d[i]),
                    context << ": distortion " << names[i] << " must be finite, got " << d[i]);
  }
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx_, 0, cx_, 0, fy_, cy_, 0, 0, 1;
  return k;
}

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& xy) const {
  const Distortion& d = distortion_;
  const double x = xy.x(), y = xy.y();
  const double x2 = x * x, y2 = y * y, xy2 = 2 * x * y;
  const double r2 = x2 + y2;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + d.p1 * xy2 + d.p2 * (r2 + 2 * x2),
          y * radial + d.p1 * (r2 + 2 * y2) + d.p2 * xy2};
}

namespace {

// d(Distort)/d(x, y), 2x2.
Eigen::Matrix2d DistortJacobian(const Distortion& d, const Eigen::Vector2d& xy) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double dradial_dr2 = d.k1 + r2 * (2 * d.k2 + 3 * d.k3 * r2);
  Eigen::Matrix2d J;
  J(0, 0) = radial + 2 * x * x * dradial_dr2 + 2 * d.p1 * y + 6 * d.p2 * x;
  J(0, 1) = 2 * x * y * dradial_dr2 + 2 * d.p1 * x + 2 * d.p2 * y;
  J(1, 0) = 2 * x * y * dradial_dr2 + 2 * d.p1 * x + 2 * d.p2 * y;
  J(1, 1) = radial + 2 * y * y * dradial_dr2 + 6 * d.p1 * y + 2 * d.p2 * x;
  return J;
}

}  // namespace

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p_in_cam) const {
  TP_DCHECK(p_in_cam.z() > 0);
  const Eigen::Vector2d xd =
      Distort(Eigen::Vector2d(p_in_cam.x() / p_in_cam.z(), p_in_cam.y() / p_in_cam.z()));
  return {fx_ * xd.x() + cx_, fy_ * xd.y() + cy_};
}

bool PinholeCamera::ProjectChecked(const Eigen::Vector3d& p_in_cam, Eigen::Vector2d* pixel,
                                   double min_depth) const {
  if (!(p_in_cam.z() > min_depth)) return false;  // also rejects NaN depth
  *pixel = Project(p_in_cam);
  return true;
}

Eigen::Matrix<double, 2, 3> PinholeCamera::ProjectJacobian(const Eigen::Vector3d& p_in_cam) const {
  TP_DCHECK(p_in_cam.z() > 0);
  const double iz = 1.0 / p_in_cam.z();
  const Eigen::Vector2d xy(p_in_cam.x() * iz, p_in_cam.y() * iz);
  // d(x, y)/d(X, Y, Z)
  Eigen::Matrix<double, 2, 3> dxy;
  dxy << iz, 0, -xy.x() * iz, 0, iz, -xy.y() * iz;
  const Eigen::Matrix2d Jd = DistortJacobian(distortion_, xy);
  Eigen::Matrix<double, 2, 3> J = Jd * dxy;
  J.row(0) *= fx_;
  J.row(1) *= fy_;
  return J;
}

Eigen::Vector2d PinholeCamera::Undistort(const Eigen::Vector2d& xy_distorted,
                                         int max_iterations) const {
  if (distortion_.IsZero()) return xy_distorted;
  // Newton / Gauss-Newton on the square 2x2 system Distort(xy) = xy_distorted, started at the
  // distorted point (exact for zero distortion). Keeps the iterate with the smallest residual, so a
  // diverging step never makes the answer worse.
  Eigen::Vector2d xy = xy_distorted;
  Eigen::Vector2d r = Distort(xy) - xy_distorted;
  Eigen::Vector2d best = xy;
  double best_residual = r.norm();
  for (int it = 0; it < max_iterations && best_residual > 0; ++it) {
    const Eigen::Matrix2d J = DistortJacobian(distortion_, xy);
    const double det = J.determinant();
    if (!std::isfinite(det) || det == 0) break;
    const Eigen::Vector2d step = J.inverse() * r;
    xy -= step;
    r = Distort(xy) - xy_distorted;
    const double rn = r.norm();
    if (!std::isfinite(rn)) break;
    if (rn < best_residual) {
      best_residual = rn;
      best = xy;
    }
    // Quadratic convergence: once the step is at rounding level, further steps change nothing.
    if (step.norm() <= 1e-16 * (1 + xy.norm())) break;
  }
  return best;
}

Eigen::Vector3d PinholeCamera::Unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d xy =
      Undistort(Eigen::Vector2d((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_));
  return {xy.x(), xy.y(), 1.0};
}

Eigen::Vector2d PinholeCamera::UndistortPixel(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector3d ray = Unproject(pixel);
  return {fx_ * ray.x() + cx_, fy_ * ray.y() + cy_};
}

PinholeCamera PinholeCamera::Scaled(double factor) const {
  TP_THROW_UNLESS(std::isfinite(factor) && factor > 0,
                  "PinholeCamera::Scaled: factor must be positive, got " << factor);
  const int w = static_cast<int>(std::lround(width_ * factor));
  const int h = static_cast<int>(std::lround(height_ * factor));
  TP_THROW_UNLESS(w > 0 && h > 0, "PinholeCamera::Scaled: factor "
                                      << factor << " gives an empty image from " << width_ << "x"
                                      << height_);
  // Pixel centres are at integers, so the image edge is at -0.5: scale about that point.
  return PinholeCamera(w, h, fx_ * factor, fy_ * factor, (cx_ + 0.5) * factor - 0.5,
                       (cy_ + 0.5) * factor - 0.5, distortion_, "scaled camera");
}

}  // namespace tp
