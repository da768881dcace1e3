// Kinematics and rigid-body dynamics of the 4-DOF Barrett WAM (the haptic arm of the local
// station).
//
// Model: four revolute joints in standard (classic) Denavit-Hartenberg form, as libbarrett uses it:
//   link_{i-1}_from_link_i = Rz(q_i + theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i),   i = 1..4,
// joint i turning about z_{i-1}. Frame 0 is the robot (base) frame; frame 4 carries the tool plate
// (link4_from_tool). Link i's mass, centre of mass and inertia about the centre of mass are given
// in DH frame i. Parameters come from haptic_ctrl/config/wam4.yaml (numbers and their sources
// there).
//
// Equations of motion:  tau = D(q) qdd + h(q, qd) + c(q),  with
//   D  the joint-space mass matrix, h = C(q, qd) qd the Coriolis/centrifugal torques, c = dV/dq the
//   gravity torques, V the potential energy.
//
// Methods (all O(n) or O(n^2) with n = 4, fixed-size Eigen, no heap allocation, no exceptions):
//  - InverseDynamics: recursive Newton-Euler (Luh, Walker, Paul 1980), all vectors in the robot
//  frame.
//  - MassMatrix: column j = RNEA(q, 0, e_j) with gravity off (the kinematics are computed once).
//  - Coriolis: RNEA(q, qd, 0) with gravity off.
//  - Gravity: RNEA(q, 0, 0).
//  - CoriolisMatrix: Christoffel symbols of the first kind, C_kj = sum_i 1/2 (dD_kj/dq_i +
//  dD_ki/dq_j
//    - dD_ij/dq_k) qd_i, with dD/dq_i computed analytically from the link Jacobians (no finite
//    differences). With this C, Ddot - 2C is skew-symmetric and C qd = h.
//  - MassMatrixChristoffel / CoriolisChristoffel: D = sum_k m_k Jv_k^T Jv_k + Jw_k^T I_k Jw_k and
//    h = C qd from the same Jacobian pass; an independent second implementation used to cross-check
//    (and benchmark) the RNEA path.
//
// Units: SI. Torques in N m, D in kg m^2. Frames named a_from_b (docs/ARCHITECTURE.md).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

#include "calib/rigid_transform.h"

namespace tp::haptic {

constexpr int kWamDof = 4;
using WamVector = Eigen::Matrix<double, kWamDof, 1>;
using WamMatrix = Eigen::Matrix<double, kWamDof, kWamDof>;
using WamJacobian = Eigen::Matrix<double, 6, kWamDof>;  // rows: linear (3), then angular (3)

// One joint and the link it moves (standard DH; mass properties in DH frame i).
struct WamJointParams {
  std::string name;
  double a = 0.0;                                            // m, along x_i
  double alpha = 0.0;                                        // rad, about x_i
  double d = 0.0;                                            // m, along z_{i-1}
  double theta_offset = 0.0;                                 // rad, added to q_i
  double q_min = 0.0;                                        // rad, joint limit
  double q_max = 0.0;                                        // rad, joint limit
  double mass = 0.0;                                         // kg, > 0
  Eigen::Vector3d com_in_link = Eigen::Vector3d::Zero();     // m, in DH frame i
  Eigen::Matrix3d inertia_at_com = Eigen::Matrix3d::Zero();  // kg m^2, about com, axes of frame i
};

struct WamParams {
  std::array<WamJointParams, kWamDof> joints;
  Eigen::Matrix4d link4_from_tool = Eigen::Matrix4d::Identity();  // tool plate
  Eigen::Matrix4d j2mp = Eigen::Matrix4d::Identity();             // motor positions = j2mp * q
  Eigen::Vector3d gravity_in_robot{0.0, 0.0, -9.81};              // m/s^2
};

// Robot-frame poses of the DH frames 0..4 and of the tool, for one joint configuration.
struct WamFrames {
  std::array<Eigen::Matrix4d, kWamDof + 1> robot_from_link;  // [0] is the identity
  Eigen::Matrix4d robot_from_tool;
};

class WamModel {
 public:
  // Reads the YAML config (see config/wam4.yaml). Throws tp::InputError naming the file and field
  // on a missing file or field, a number of joints other than 4 ("missing joint"), a non-positive
  // mass, an inertia that is not symmetric positive definite, a tool transform that is not rigid.
  static WamModel FromYaml(const std::string& path);
  // Same, from text held in memory; `name` stands for the file in messages.
  static WamModel FromYamlString(const std::string& text, const std::string& name);
  // Validates `params` (same checks; `context` prefixes the messages).
  explicit WamModel(const WamParams& params, const std::string& context = "WamParams");

  const WamParams& params() const { return params_; }

  // ---- Kinematics (hot path: no allocation, noexcept) ----
  WamFrames Frames(const WamVector& q) const noexcept;
  Eigen::Matrix4d RobotFromTool(const WamVector& q) const noexcept;
  Rigid3d ForwardKinematics(const WamVector& q) const noexcept;  // robot_from_tool as a Rigid3d
  // Geometric Jacobian of the tool-frame origin in the robot frame: [v; w] = J qd.
  WamJacobian Jacobian(const WamVector& q) const noexcept;

  // ---- Dynamics (hot path: no allocation, noexcept) ----
  WamMatrix MassMatrix(const WamVector& q) const noexcept;                     // D(q), RNEA columns
  WamVector Coriolis(const WamVector& q, const WamVector& qd) const noexcept;  // h, RNEA
  WamMatrix CoriolisMatrix(const WamVector& q,
                           const WamVector& qd) const noexcept;  // C, Christoffel
  WamVector Gravity(const WamVector& q) const noexcept;          // c, RNEA
  WamVector InverseDynamics(const WamVector& q, const WamVector& qd,
                            const WamVector& qdd) const noexcept;  // D qdd + h + c
  double PotentialEnergy(const WamVector& q) const noexcept;       // J, zero at z = 0

  // D, h and c in one call sharing the kinematics (RNEA path): what the 1 kHz loop uses.
  void MassCoriolisGravity(const WamVector& q, const WamVector& qd, WamMatrix* D, WamVector* h,
                           WamVector* c) const noexcept;
  // Independent Jacobian/Christoffel implementation of D, h and c (cross-check and benchmark peer).
  void MassCoriolisGravityChristoffel(const WamVector& q, const WamVector& qd, WamMatrix* D,
                                      WamVector* h, WamVector* c) const noexcept;

 private:
  struct Kinematics;  // per-call cache of frame origins, axes and com positions (stack only)
  void ComputeKinematics(const WamVector& q, Kinematics* k) const noexcept;
  // tau = RNEA with base acceleration -g_used (g_used = gravity or zero).
  WamVector Rnea(const Kinematics& k, const WamVector& qd, const WamVector& qdd,
                 bool with_gravity) const noexcept;
  // D, dD/dq_i (i = 0..3) from link Jacobians.
  void MassMatrixAndDerivatives(const Kinematics& k, WamMatrix* D,
                                std::array<WamMatrix, kWamDof>* dD) const noexcept;

  WamParams params_;
  std::array<Eigen::Matrix4d, kWamDof> fixed_;  // Tz(d) Tx(a) Rx(alpha) per joint
};

}  // namespace tp::haptic
