// A local site: everything the station needs to know about where it is, in one file
// (`local_station --site FILE`; the docking site ships as local_station/config/docking_site.yaml).
//
// The station reads no scene constant from its code: the remote world's ONE placement in the robot
// frame (used by the haptics and by the overlay alike), the workspace the model covers, the
// contact regions with their gains (a contact config file, haptic_ctrl/contact_config.h), the arm
// and its identified compensation, the hand-eye result (`tp_calibrate hand-eye` output), the held
// object, the fiducial target, the head camera's source and calibration, and the overlay's options.
// Relative paths in the file are relative to the file's folder.
//
// Format (YAML; `format: tp_site/1`):
//   name: docking
//   robot_from_world: {translation: [x, y, z], rpy_deg: [r, p, y]}   # or {matrix: 3x4 row-major}
//   workspace: {min: [x, y, z], max: [x, y, z]}                       # world frame, m
//   contact: FILE                                                     # contact regions and gains
//   device: {type: simulated_wam, wam: FILE, compensation: FILE, rate_hz: 1000}
//   hand_eye: FILE                   # tp_calibrate hand-eye result (tool_from_fiducials: 3x4)
//   held_object: {size: [x, y, z], tool_from_object: POSE}            # the laptop (m)
//   other_users: {stiffness: N/m, damping: N s/m}   # optional: contact with others' objects
//   target: {fiducials: [[x, y, z] x 4]}                              # centres, tracker order
//   head_camera: {source: dataset|none, dataset: DIR, calibration: FILE, sync: session|free}
//   overlay: {box_min: [..], box_max: [..], eye_offset_m: 0.065, robot_hide: {radius, length}}
//   simulated_user: {scene: FILE, object: NAME, start: [x,y,z], waypoints: [{to: [x,y,z], s: T,
//   phase: NAME}], max_force: N,
//                    waits_for_tool: {lead_slow: M, lead_stop: M, give_up_after: S,
//                                     wiggle_m: M},                     # optional; wiggle 0
//                    task: dock,                                      # or path (default dock)
//                    docked_when: {axis: y, above: 0.0}}                # world frame; dock only
// Every field is required unless shown with a default in SiteConfig. Errors are tp::InputError
// naming the file and the field.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "calib/rigid_transform.h"

namespace tp::station {

struct SiteWaypoint {
  Eigen::Vector3d to_in_world = Eigen::Vector3d::Zero();  // laptop centre, world frame (m)
  double seconds = 1.0;                                   // to reach it, > 0
  std::string phase;
};

struct SiteConfig {
  std::string path;  // the file read
  std::string name;
  Rigid3d robot_from_world;  // the remote world's placement in the robot frame (the one placement)
  Eigen::Vector3f workspace_min = Eigen::Vector3f::Zero(), workspace_max = Eigen::Vector3f::Zero();
  std::string contact_config;  // resolved path
  // Device.
  std::string device_type;   // "simulated_wam"
  std::string wam_config;    // resolved path (nominal kinematics and dynamics)
  std::string compensation;  // resolved path (identified compensation, compensation_io.h)
  double rate_hz = 1000;
  // Hand-eye and held object.
  std::string hand_eye_file;  // resolved path
  Rigid3d tool_from_fiducials;
  Eigen::Vector3d object_size = Eigen::Vector3d::Zero();  // the held laptop's box (m)
  Rigid3d tool_from_object;                               // its centre in the tool frame
  // Contact with the other users' held objects (haptic::ObstacleConfig stiffness and damping).
  double other_user_stiffness = 500.0, other_user_damping = 2.0;  // N/m, N s/m (Table 2's L)
  std::array<Eigen::Vector3d, 4> fiducial_centers;  // in the fiducials frame, tracker order
  // Head camera.
  std::string head_source;        // "dataset" or "none"
  std::string head_dataset;       // resolved; "" for none
  std::string head_calibration;   // resolved rig YAML; "" = the dataset's own calibration
  bool head_sync_session = true;  // the head sequence's t = 0 is the session's (haptic) t = 0
  // Overlay.
  Eigen::Vector3f overlay_min = Eigen::Vector3f::Zero(), overlay_max = Eigen::Vector3f::Zero();
  double eye_offset_m = 0.065;
  double robot_hide_radius = 0.03, robot_hide_length = 0.30;  // tool-frame cylinder along -z
  // The simulated user (the device's simulation; a real user replaces it).
  std::string user_scene, user_object;  // the surface the head sequence's motion is simulated on
  Eigen::Vector3d user_start = Eigen::Vector3d::Zero();  // world frame
  std::vector<SiteWaypoint> user_path;
  double user_max_force = 25.0;
  // The user waits for the tool (sim::UserHandConfig::lead_slow, lead_stop, give_up_after);
  // absent: the path runs on the session clock.
  double user_lead_slow = std::numeric_limits<double>::infinity();
  double user_lead_stop = std::numeric_limits<double>::infinity();
  double user_give_up_after = std::numeric_limits<double>::infinity();
  double user_wiggle_m = 0.0;
  // The user's task: true ("dock", the default) judges each cycle docked or not by docked_when;
  // false ("path": e.g. a second user who blocks the slot for a while) follows the path only.
  bool user_docks = true;
  int docked_axis = 1;  // 0 x, 1 y, 2 z: docked when the laptop ends with this coordinate above
  double docked_above = 0.0;

  // fiducials_from_object = tool_from_fiducials^-1 * tool_from_object.
  Rigid3d FiducialsFromObject() const { return tool_from_fiducials.Inverse() * tool_from_object; }
};

// Reads and checks a site file. Throws tp::InputError naming the file and the field: missing or
// malformed field, unknown format or device type, a referenced file that does not exist, an empty
// workspace, fiducial centres that are not a rectangle, a non-positive duration.
SiteConfig LoadSite(const std::string& path);
// The same from text (tests); `name` stands for the path and `base_dir` resolves relative paths.
SiteConfig ParseSite(const std::string& text, const std::string& name, const std::string& base_dir);

// The shipped docking site (TP_SITE_DIR/docking_site.yaml).
std::string DefaultSitePath();

}  // namespace tp::station
