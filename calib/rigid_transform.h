// Rigid transforms and the frame convention.
//
// A transform is named `a_from_b`: it maps coordinates of a point in frame b to frame a, so chains
// read straight through: cam_from_robot = cam_from_fiducials * fiducials_from_robot. Points are
// named `p_in_a`. Units are SI (metres, radians).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace tp {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit quaternion
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();         // metres

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& q, const Eigen::Vector3d& t)
      : rotation(q.normalized()), translation(t) {}
  Rigid3d(const Eigen::Matrix3d& R, const Eigen::Vector3d& t)
      : rotation(Eigen::Quaterniond(R).normalized()), translation(t) {}

  static Rigid3d Identity() { return {}; }

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix4d ToMatrix4() const;
  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const;

  Eigen::Vector3d operator*(const Eigen::Vector3d& p_in_b) const {
    return rotation * p_in_b + translation;
  }
  Rigid3d operator*(const Rigid3d& b_from_c) const {
    return Rigid3d(rotation * b_from_c.rotation, rotation * b_from_c.translation + translation);
  }
  Rigid3d Inverse() const {
    const Eigen::Quaterniond qi = rotation.conjugate();
    return Rigid3d(qi, -(qi * translation));
  }
};

// True when R is orthonormal with determinant +1 to within `tolerance` (max abs of R^T R - I, and
// |det R - 1|).
bool IsRotationMatrix(const Eigen::Matrix3d& R, double tolerance = 1e-6);

// Throws tp::InputError naming `context` (e.g. "rig.yaml: cameras[1].world_from_cam.R") when R is
// not a rotation to within `tolerance`; the message gives the measured deviation.
void CheckRotationMatrix(const Eigen::Matrix3d& R, const std::string& context,
                         double tolerance = 1e-6);

// Builds a transform from a 4x4 or 3x4 [R|t] matrix, validating R; throws naming `context`.
Rigid3d RigidFromMatrix(const Eigen::MatrixXd& m, const std::string& context,
                        double tolerance = 1e-6);

// Rotation angle of a_from_b.rotation.inverse() * other, in radians (0..pi).
double RotationAngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// A camera pose looking from `eye` towards `target` with image "up" roughly along `up`, in the
// OpenCV optical convention (x right, y down, z forward). Returns world_from_cam.
Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up);

}  // namespace tp
