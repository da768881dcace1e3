#include "local_station/haptic_rig.h"

#include "core/check.h"
#include "haptic_ctrl/haptic_device.h"
#include "sim/docking_scenario.h"

namespace tp::station {

HapticRig MakeSimulatedRig(const HapticRigRequest& q) {
  TP_THROW_UNLESS(q.wam != nullptr, "MakeSimulatedRig: no arm model (HapticRigRequest.wam)");
  auto device = std::make_unique<sim::SimulatedWamDevice>(*q.wam, sim::TrueArm());
  HapticRig rig;
  rig.hand = std::make_unique<sim::UserHand>(q.hand, q.start_in_robot, q.path);
  device->Reset(
      haptic::SolveToolPosition(*q.wam, q.start_in_robot, haptic::WamVector(0.0, 0.6, 0.0, 1.6)));
  device->SetHand(rig.hand.get());
  const sim::SimulatedWamDevice* d = device.get();
  rig.hand_force_in_robot = [d] { return d->sensor().force_in_robot; };
  rig.device = std::move(device);
  return rig;
}

}  // namespace tp::station
