// The 1 kHz controller of the surgery station's probe (issue 16 part 4): the docking controller's
// compensation and watchdog (haptic_ctrl/haptic_controller.h, with its own contact off) plus the
// layered tissue force (haptic_ctrl/tissue_contact.h) of the probe at the tool point.
//
// TORQUE: tau = base.Step(s).tau (gravity + friction + ripple compensation, posture term; gravity
// only when a fault is latched) + Jv^T R_robot_from_model F_tissue, then saturated as the base
// saturates (the whole vector scaled by min_i tau_max_i / |tau_i|). While the base has a fault
// latched no tissue force is added.
// FRAMES: the tissue grids are in the model frame (the CT frame for anatomy);
// robot_from_model places them (the registration's result composed with the station's pose).
//
// REAL TIME: the constructor validates (tp::InputError) and allocates; Step is noexcept and never
// allocates.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "calib/rigid_transform.h"
#include "haptic_ctrl/haptic_controller.h"
#include "haptic_ctrl/tissue_contact.h"

namespace tp::haptic {

struct TissueStepOutput {
  WamVector tau = WamVector::Zero();  // command, N m
  std::uint32_t faults = kFaultNone;
  bool saturated = false;
  Eigen::Vector3d x_in_robot = Eigen::Vector3d::Zero(), xdot_in_robot = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_in_robot = Eigen::Vector3d::Zero();  // tissue force on the user
  TissueState tissue;                                        // model frame
};

class TissueController {
 public:
  // `config.contact` is ignored (the base renders no docking contact). The grids are not owned.
  TissueController(const WamModel& model, const Compensation& comp,
                   const HapticControllerConfig& config, const TissueContactConfig& tissue,
                   const std::vector<const SignedDistanceGrid*>& grids,
                   const Rigid3d& robot_from_model);

  const TissueStepOutput& Step(const DeviceState& s) noexcept;

  // The compensation and watchdog (feed it the station pose: SetStationPose).
  HapticController& base() { return base_; }
  TissueRenderer& renderer() { return renderer_; }
  const TissueStepOutput& last() const { return out_; }

 private:
  static HapticControllerConfig WithoutContact(HapticControllerConfig c) {
    c.contact = false;
    return c;
  }
  WamModel model_;
  HapticController base_;
  TissueRenderer renderer_;
  Eigen::Matrix3d R_rm_;
  Eigen::Vector3d t_rm_;
  WamVector tau_max_;
  TissueStepOutput out_;
};

}  // namespace tp::haptic
