// The docking scenario of the simulations (tp_sim: the tests, tp_eval_haptics and the station). It
// reads the synthetic scene through tp_datasets, which the controller (tp_haptic_ctrl) never sees.
//
// Station frame = the world frame of datasets/synthetic/scenes/docking_remote.yaml (dock at
// (0, 0.05, 0.75), outer 0.40 x 0.30 x 0.12 m, slot 0.34 x 0.035 m opening towards -y, wall 0.02
// m). The station is placed in front of the WAM: robot_from_station = Rz(-90 deg) with the dock's
// front face 0.60 m ahead of the shoulder, so insertion (station +y) is robot +x.
#pragma once

#include <string>
#include <vector>

#include "calib/rigid_transform.h"
#include "haptic_ctrl/contact.h"
#include "haptic_ctrl/haptic_controller.h"
#include "sim/simulated_wam_device.h"

namespace tp::sim {

using haptic::Compensation;
using haptic::TriangleMesh;

// The dock object's triangles in the scene's world frame (the station frame).
TriangleMesh DockMesh(const std::string& scene_path, const std::string& object = "docking_station");
std::string DefaultScenePath();      // TP_SCENES_DIR/docking_remote.yaml
std::string DefaultContactConfig();  // TP_HAPTIC_CONFIG_DIR/contact.yaml
std::string DefaultWamConfig();      // TP_HAPTIC_CONFIG_DIR/wam4.yaml

Rigid3d RobotFromStation();

// The true arm of the simulations: 10 % mass, 20 % com perturbation, friction as in
// identification_test.cc, 0.005 N m torque noise, motor ripple on.
SimulatedWamDeviceConfig TrueArm(unsigned seed = 3);
// Compensation from the true parameters (the "perfectly identified" case, for fast tests): K from
// the true arm, its friction, ripple tables sampled from the true ripple model.
Compensation PerfectCompensation(const SimulatedWamDevice& device, const WamModel& nominal);

// Laptop-centre waypoints (station frame) of the docking path with their phases:
// approach (free space), touch the front (top block's face), slide along the face, align with the
// slot, slide in, touch the back.
std::vector<HandWaypoint> DockingPathInStation();
Eigen::Vector3d DockingStartInStation();
// Same in the robot frame.
std::vector<HandWaypoint> ToRobot(const std::vector<HandWaypoint>& in_station,
                                  const Rigid3d& robot_from_station);

// A free-space loop in front of the dock (robot frame), `duration` s, for the transparency test.
std::vector<HandWaypoint> FreeSpacePath(const Eigen::Vector3d& start_in_robot, double scale = 1.0);

}  // namespace tp::sim
