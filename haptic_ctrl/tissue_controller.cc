#include "haptic_ctrl/tissue_controller.h"

#include <algorithm>
#include <cmath>

namespace tp::haptic {

TissueController::TissueController(const WamModel& model, const Compensation& comp,
                                   const HapticControllerConfig& config,
                                   const TissueContactConfig& tissue,
                                   const std::vector<const SignedDistanceGrid*>& grids,
                                   const Rigid3d& robot_from_model)
    : model_(model),
      base_(model, comp, WithoutContact(config)),
      renderer_(tissue, grids),
      R_rm_(robot_from_model.RotationMatrix()),
      t_rm_(robot_from_model.translation),
      tau_max_(config.tau_max) {}

const TissueStepOutput& TissueController::Step(const DeviceState& s) noexcept {
  const StepOutput& b = base_.Step(s);
  out_.faults = b.faults;
  WamVector tau = b.tau;
  if (b.faults == kFaultNone) {
    const Eigen::Matrix4d T = model_.RobotFromTool(s.q);
    const Eigen::Matrix<double, 3, kWamDof> Jv = model_.Jacobian(s.q).topRows<3>();
    out_.x_in_robot = T.block<3, 1>(0, 3);
    out_.xdot_in_robot = Jv * s.qd;
    const Eigen::Vector3d x_m = R_rm_.transpose() * (out_.x_in_robot - t_rm_);
    const Eigen::Vector3d xd_m = R_rm_.transpose() * out_.xdot_in_robot;
    out_.tissue = renderer_.Step(x_m, xd_m);
    out_.force_in_robot = R_rm_ * out_.tissue.force;
    tau += Jv.transpose() * out_.force_in_robot;
  } else {
    out_.force_in_robot.setZero();
  }
  double scale = 1.0;
  for (int i = 0; i < kWamDof; ++i) {
    const double a = std::abs(tau[i]);
    if (a > tau_max_[i]) scale = std::min(scale, tau_max_[i] / a);
  }
  out_.saturated = scale < 1.0;
  out_.tau = scale < 1.0 ? WamVector(tau * scale) : tau;
  if (!out_.tau.allFinite()) out_.tau = b.tau;
  return out_;
}

}  // namespace tp::haptic
