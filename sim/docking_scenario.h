// The docking scenario of the simulations (tp_sim: the tests, tp_eval_haptics and the station). It
// reads the synthetic scene through tp_datasets, which the controller (tp_haptic_ctrl) never sees.
//
// Station frame = the world frame of datasets/synthetic/scenes/docking_remote.yaml (dock at
// (0, 0.05, 0.75), outer 0.40 x 0.30 x 0.12 m, slot 0.34 x 0.035 m opening towards -y, wall 0.02
// m). The station is placed in front of the WAM: robot_from_station = Rz(-90 deg) with the dock's
// front face 0.60 m ahead of the shoulder, so insertion (station +y) is robot +x.
#pragma once

#include <limits>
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

// The simulated user's session, simulated ahead of time (no real-time clock) against a known
// surface: what the head-camera sequence of a site is rendered from (tp_synth headcam_session), so
// that the end effector the head camera sees moves as the arm will (issue 14: one shared
// trajectory and clock). The controller, arm and hand are those of the station (same configs,
// PerfectCompensation: this is the simulation of the user's motion, not the station's
// controller).
struct UserSessionSpec {
  Rigid3d robot_from_world;
  Eigen::Vector3d start_in_world = Eigen::Vector3d::Zero();
  std::vector<HandWaypoint> cycle_in_world;  // one docking cycle, world frame
  double max_force = 25.0;                   // UserHandConfig::max_force
  // UserHandConfig::lead_slow, lead_stop, give_up_after (infinite: the path on the session clock).
  double lead_slow = std::numeric_limits<double>::infinity();
  double lead_stop = std::numeric_limits<double>::infinity();
  double give_up_after = std::numeric_limits<double>::infinity();
  double wiggle_m = 0.0;        // UserHandConfig::wiggle_m
  UserHandConfig Hand() const;  // the hand of the session (defaults, plus the fields above)
  std::string wam_config, contact_config;
  double rate_hz = 1000;
};
// The hand path of `cycles` repetitions of the cycle, robot frame; phases of cycle k > 0 get a
// "#k+1" suffix.
std::vector<HandWaypoint> SessionPathInRobot(const UserSessionSpec& spec, int cycles);
struct TrajectorySample {
  double t = 0;                                          // s since the session start
  Eigen::Vector3d x_in_robot = Eigen::Vector3d::Zero();  // the tool point (forward kinematics)
};
// Runs one cycle closed loop against `world_mesh` (world frame) and samples the tool point every
// 1/sample_hz s from t = 0 to the cycle's end (inclusive). Throws tp::InputError for bad specs.
std::vector<TrajectorySample> SimulateUserCycle(const UserSessionSpec& spec,
                                                const TriangleMesh& world_mesh, double sample_hz);

// A whole session of `cycles` cycles against `world_mesh` (world frame), offline, with the given
// compensation (nullptr: PerfectCompensation), sampled every 1/sample_hz s: what the station's
// haptic loop does against a received model, without its real-time clock (replays of a saved
// model, robustness tests over many noisy models). Does not throw on a fault: reports it.
struct SessionSample {
  double t = 0;
  Eigen::Vector3d x_in_robot = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_in_robot = Eigen::Vector3d::Zero();       // the contact's, on the user
  Eigen::Vector3d hand_force_in_robot = Eigen::Vector3d::Zero();  // the user's, on the tool
  int region = 0;                                                 // haptic::Region
  int phase = -1;                                                 // index into the path
  double depth = 0;
};
struct SessionRun {
  std::vector<SessionSample> samples;
  std::vector<HandWaypoint> path;  // robot frame
  std::uint32_t faults = 0;
  double fault_t = -1;       // s, the first tick with a fault latched
  UserPathStats user;        // the user's path clock (stalls, give-up)
  double path_time_end = 0;  // the path's time at the end (= the duration when never stopped)
};
// A model swapped in at session time t_s (world frame), as the station's builder does when a
// region changes (a remote person's hand appearing in front of the slot, say).
struct TimedMesh {
  double t_s = 0;
  TriangleMesh mesh;
};
struct SessionSimOptions {
  int cycles = 1;
  double sample_hz = 100;                      // in (0, spec.rate_hz]
  const Compensation* compensation = nullptr;  // nullptr: PerfectCompensation
  std::vector<TimedMesh> swaps;                // in time order
  double run_s = 0;                            // s; 0: the path's duration on the session clock
};
SessionRun SimulateUserSession(const UserSessionSpec& spec, const TriangleMesh& world_mesh,
                               const SessionSimOptions& options);

// A free-space loop in front of the dock (robot frame), `duration` s, for the transparency test.
std::vector<HandWaypoint> FreeSpacePath(const Eigen::Vector3d& start_in_robot, double scale = 1.0);

}  // namespace tp::sim
