// What the station's haptic loop drives (issue 14 part 6: the HapticDevice is passed in): the arm,
// and the user at its handle when the user is simulated. The station asks
// StationOptions::haptic_rig for one when it is built; the default (MakeSimulatedRig, what
// apps/local_station builds) is the simulated WAM (sim/simulated_wam_device.h) with the simulated
// user following the site's docking path (sim/docking_scenario.h). A real arm plugs in as a factory
// returning its HapticDevice (and no hand: the phases then run on the loop's tick clock), without
// touching station.cc.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <vector>

#include "haptic_ctrl/haptic_device.h"
#include "haptic_ctrl/wam_model.h"
#include "local_station/site.h"
#include "sim/simulated_wam_device.h"

namespace tp::station {

// What the station gives the factory.
struct HapticRigRequest {
  const SiteConfig* site = nullptr;
  const haptic::WamModel* wam = nullptr;  // the site's arm model (the controller's)
  std::vector<sim::HandWaypoint> path;    // the session's user path (robot frame)
  Eigen::Vector3d start_in_robot = Eigen::Vector3d::Zero();  // the laptop's start (robot frame)
  sim::UserHandConfig hand;                                  // the site's simulated user
};

struct HapticRig {
  std::unique_ptr<haptic::HapticDevice> device;  // required
  // The simulated user: its path clock runs the phases, the cycles and the head sequence; null
  // for a real user (the path clock is then the tick clock).
  std::unique_ptr<sim::UserHand> hand;
  // The handle's force sensor in the robot frame, read on the loop's thread every tick (must not
  // lock or allocate); empty: zero.
  std::function<Eigen::Vector3d()> hand_force_in_robot;
};

using HapticRigFactory = std::function<HapticRig(const HapticRigRequest&)>;

// The simulated WAM (the simulator's true arm) with the simulated user on `request.path`, the arm
// started with the laptop at `request.start_in_robot`.
HapticRig MakeSimulatedRig(const HapticRigRequest& request);

}  // namespace tp::station
