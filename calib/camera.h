// A pinhole camera with OpenCV's radial-tangential ("plumb_bob") distortion.
//
// Model (OpenCV calib3d, k1 k2 p1 p2 k3 order): for a point p_in_cam = (X, Y, Z), Z > 0,
//   x = X/Z, y = Y/Z, r2 = x^2 + y^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx xd + cx, v = fy yd + cy
// Pixel coordinates follow OpenCV: the centre of the top-left pixel is (0, 0).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

namespace tp {

struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  std::array<double, 5> ToArray() const { return {k1, k2, p1, p2, k3}; }
  static Distortion FromArray(const std::array<double, 5>& d) {
    return {d[0], d[1], d[2], d[3], d[4]};
  }
  bool IsZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

class PinholeCamera {
 public:
  PinholeCamera() = default;
  // Throws tp::InputError naming `context` when width/height are not positive, fx or fy is not a
  // positive finite number, or cx, cy or a distortion coefficient is not finite.
  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                const Distortion& distortion = {}, const std::string& context = "camera");

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const Distortion& distortion() const { return distortion_; }
  Eigen::Matrix3d K() const;

  // Pixel of a point in the camera frame. Precondition: p_in_cam.z() > 0 (debug-checked).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_in_cam) const;
  // Same, returning false for points at or behind the camera (z <= min_depth).
  bool ProjectChecked(const Eigen::Vector3d& p_in_cam, Eigen::Vector2d* pixel,
                      double min_depth = 1e-9) const;
  // Jacobian d(pixel)/d(p_in_cam), 2x3, analytic.
  Eigen::Matrix<double, 2, 3> ProjectJacobian(const Eigen::Vector3d& p_in_cam) const;

  // Ray through a pixel: the point on the normalised plane z = 1, (x, y, 1), with distortion
  // removed.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel) const;
  // Back-projects a pixel at metric depth z (along the optical axis).
  Eigen::Vector3d UnprojectDepth(const Eigen::Vector2d& pixel, double depth) const {
    return Unproject(pixel) * depth;
  }

  // Normalised undistorted (x, y) -> normalised distorted (xd, yd).
  Eigen::Vector2d Distort(const Eigen::Vector2d& xy) const;
  // Inverse of Distort by Gauss-Newton on the analytic Jacobian, to ~1e-14 for distortion within
  // the model's invertible range. Returns the best estimate after `max_iterations`.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& xy_distorted, int max_iterations = 50) const;
  // Distorted pixel -> the pixel an ideal (distortion-free) camera with the same K would see.
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& pixel) const;

  // True if pixel lies inside [-0.5, width-0.5) x [-0.5, height-0.5).
  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width_ - 0.5 &&
           pixel.y() < height_ - 0.5;
  }

  // The same camera for an image scaled by `factor` (e.g. 0.5 for half resolution).
  PinholeCamera Scaled(double factor) const;

 private:
  int width_ = 0, height_ = 0;
  double fx_ = 1, fy_ = 1, cx_ = 0, cy_ = 0;
  Distortion distortion_;
};

}  // namespace tp
