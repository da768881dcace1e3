// A calibrated multi-camera rig: named cameras with intrinsics and pose in the world frame, grouped
// into triples (a reference camera and two partners) for trinocular stereo.
//
// File formats:
//  - Rig YAML (read with OpenCV FileStorage; a "%YAML:1.0" header is optional):
//      rig_name: docking_rig
//      cameras:
//        - name: cam0
//          image_width: 640
//          image_height: 480
//          K: [fx, 0, cx, 0, fy, cy, 0, 0, 1]          # or an !!opencv-matrix 3x3
//          distortion: [k1, k2, p1, p2, k3]            # optional, OpenCV order
//          world_from_cam: [r00, r01, r02, t0, r10, ..., t2]   # 3x4 [R|t] or 4x4, metres
//      triples:
//        - name: t0
//          reference: cam0
//          partners: [cam1, cam2]                       # horizontal then vertical baseline
//  - ROS camera_info YAML (camera_calibration_parsers layout: image_width, image_height,
//    camera_name, camera_matrix, distortion_model: plumb_bob, distortion_coefficients,
//    rectification_matrix, projection_matrix).
// Every reader throws tp::InputError naming the file and the field or camera at fault.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calib/camera.h"
#include "calib/rigid_transform.h"

namespace tp {

// Strong index of a camera within its rig.
struct CameraId {
  int value = -1;
  bool operator==(const CameraId& o) const { return value == o.value; }
  bool operator!=(const CameraId& o) const { return value != o.value; }
};

struct RigCamera {
  std::string name;
  PinholeCamera camera;
  Rigid3d world_from_cam;

  Rigid3d cam_from_world() const { return world_from_cam.Inverse(); }
  Eigen::Vector3d center_in_world() const { return world_from_cam.translation; }
};

struct Triple {
  std::string name;
  CameraId reference;
  CameraId partners[2];  // [0]: first baseline (horizontal in the L-shape), [1]: second (vertical)
};

class Rig {
 public:
  Rig() = default;
  explicit Rig(std::string name) : name_(std::move(name)) {}

  const std::string& name() const { return name_; }
  void set_name(std::string n) { name_ = std::move(n); }

  // Adds a camera; throws if the name is empty or already used.
  CameraId AddCamera(RigCamera camera);
  // Adds a triple by camera names; throws naming the unknown camera, or when the three are not
  // distinct.
  void AddTriple(const std::string& name, const std::string& reference, const std::string& partner0,
                 const std::string& partner1);

  int num_cameras() const { return static_cast<int>(cameras_.size()); }
  const std::vector<RigCamera>& cameras() const { return cameras_; }
  const RigCamera& camera(CameraId id) const;
  RigCamera& mutable_camera(CameraId id);
  const std::vector<Triple>& triples() const { return triples_; }

  // The camera's id; throws InputError naming `name` (and `context` if given) when unknown.
  CameraId FindCamera(const std::string& name, const std::string& context = "") const;
  std::optional<CameraId> TryFindCamera(const std::string& name) const;

 private:
  std::string name_;
  std::vector<RigCamera> cameras_;
  std::vector<Triple> triples_;
};

// Cameras of `rig` named in `list`: comma-separated entries, each a 0-based camera index in the
// rig's order (an entry of digits only) or a camera name, e.g. "0,3,6" or "cam0,cam3,cam6" (white
// space around entries is ignored). Throws InputError starting with `context` for an empty list or
// entry, an index out of range (naming it and the rig's camera count), an unknown name, or a camera
// listed twice.
std::vector<CameraId> ParseCameraList(const Rig& rig, const std::string& list,
                                      const std::string& context);

// The alignment reference of a re-calibration: (name, world centre) of each of `cameras`, in their
// order, for RigCalibrationOptions::known_centers (calib/colmap_rig.h). Checks that they fix a
// similarity: throws InputError starting with `context` for fewer than 3 cameras, a camera listed
// twice, or centres on one line (second singular value of the centred positions below 1e-6 of the
// first, the test CalibrateRigWithColmap applies).
std::vector<std::pair<std::string, Eigen::Vector3d>> AlignmentCenters(
    const Rig& rig, const std::vector<CameraId>& cameras, const std::string& context);

// Rig YAML. ReadRig validates everything (see header comment) and throws naming the file and field.
Rig ReadRig(const std::string& path);
Rig ParseRig(const std::string& yaml_text, const std::string& name_for_messages);
void WriteRig(const Rig& rig, const std::string& path);
std::string RigToYaml(const Rig& rig);

// ROS camera_info YAML for one camera (pose is not part of camera_info).
void WriteCameraInfo(const std::string& camera_name, const PinholeCamera& camera,
                     const std::string& path);
std::string CameraInfoToYaml(const std::string& camera_name, const PinholeCamera& camera);
// Returns the camera and stores its camera_name in *name if given.
PinholeCamera ReadCameraInfo(const std::string& path, std::string* name = nullptr);
// The same from YAML text; `name_for_messages` stands for the path in messages.
PinholeCamera ParseCameraInfo(const std::string& yaml_text, const std::string& name_for_messages,
                              std::string* name = nullptr);

}  // namespace tp
