// Motions of the synthetic world's frames: each gives parent_from_frame as a function of time.
//
// Types (scene-file field `motion`):
//  - static:    the frame's `pose` at all times.
//  - sinusoid:  pose composed with a translation offset and a rotation (roll-pitch-yaw offsets)
//  whose
//               components are sums of sines: x(t) = sum_k a_k sin(2 pi f_k t + phi_k). Several
//               incommensurate frequencies give smooth "random" motion (fast head motion); phases
//               come from the seed.
//  - keyframes: piecewise linear translation and spherical-linear rotation through {t, translation,
//               rpy_deg}, with smoothstep easing; held constant outside the key times.
//  - look_at:   a camera frame whose eye follows a sinusoid around `eye` and which looks at the
//               origin of another frame (plus `target_offset`), image-up along `up`.
//  - external:  set by the program each frame through `pose` (a tracked object, e.g. the overlay's
//               virtual laptop on the fiducials); not available in scene files.
#pragma once

#include <string>
#include <vector>

#include "calib/rigid_transform.h"

namespace tp {

struct YamlNode;

// One sine component per axis: amplitude (m or rad), frequency (Hz), phase (rad).
struct SineTerm {
  Eigen::Vector3d amplitude = Eigen::Vector3d::Zero();
  double frequency_hz = 0;
  Eigen::Vector3d phase = Eigen::Vector3d::Zero();
};

struct Keyframe {
  double t = 0;
  Rigid3d pose;
};

struct Motion {
  enum class Type { kStatic, kSinusoid, kKeyframes, kLookAt, kExternal };
  Type type = Type::kStatic;
  Rigid3d pose;                                   // static pose / base pose
  std::vector<SineTerm> translation_terms;        // sinusoid and look_at (eye)
  std::vector<SineTerm> rotation_terms;           // sinusoid: roll, pitch, yaw offsets (rad)
  std::vector<Keyframe> keys;                     // keyframes
  std::string look_at_frame;                      // look_at: target frame name
  Eigen::Vector3d eye = Eigen::Vector3d::Zero();  // look_at: base eye in the parent frame
  Eigen::Vector3d target_offset = Eigen::Vector3d::Zero();  // look_at: in the target frame
  std::vector<SineTerm> target_terms;                       // look_at: jitter of the aim point
  Eigen::Vector3d up = Eigen::Vector3d(0, 0, 1);

  // parent_from_frame at time t; for look_at, `target_in_parent` is the aimed point.
  Rigid3d Evaluate(double t,
                   const Eigen::Vector3d& target_in_parent = Eigen::Vector3d::Zero()) const;
  // The look_at aim point in the target frame at time t.
  Eigen::Vector3d TargetOffset(double t) const;
};

// Pose from {translation: [x,y,z], rpy_deg: [r,p,y]} (R = Rz(yaw) Ry(pitch) Rx(roll)) or
// {matrix: 3x4}; missing fields mean identity.
Rigid3d ParsePose(const YamlNode& node);
Eigen::Quaterniond QuaternionFromRpy(double roll, double pitch, double yaw);

// Parses a `motion` map; `base` is the frame's static pose.
Motion ParseMotion(const YamlNode& node, const Rigid3d& base);

}  // namespace tp
