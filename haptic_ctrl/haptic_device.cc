#include "haptic_ctrl/haptic_device.h"

#include <Eigen/Cholesky>
#include <algorithm>

#include "core/check.h"

namespace tp::haptic {

using Vec3 = Eigen::Vector3d;

// ---------------------------------------------------------------- IK

WamVector SolveToolPosition(const WamModel& model, const Vec3& target, const WamVector& seed) {
  TP_THROW_UNLESS(target.allFinite() && seed.allFinite(), "SolveToolPosition: non-finite input");
  WamVector q = seed;
  const auto& jp = model.params().joints;
  double err = 1e9;
  for (int it = 0; it < 200; ++it) {
    const Vec3 e = target - model.RobotFromTool(q).block<3, 1>(0, 3);
    err = e.norm();
    if (err < 1e-9) break;
    const Eigen::Matrix<double, 3, kWamDof> J = model.Jacobian(q).topRows<3>();
    const Eigen::Matrix3d A = J * J.transpose() + 1e-6 * Eigen::Matrix3d::Identity();
    q += J.transpose() * A.ldlt().solve(e);
    for (int i = 0; i < kWamDof; ++i)
      q[i] = std::clamp(q[i], jp[i].q_min + 1e-3, jp[i].q_max - 1e-3);
  }
  TP_THROW_UNLESS(err < 1e-6, "SolveToolPosition: target (" << target.transpose()
                                                            << ") not reached (residual " << err
                                                            << " m)");
  return q;
}

}  // namespace tp::haptic
