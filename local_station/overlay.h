// The HMD overlay (paper §2.5, §3.2): the remote scene model and the virtual held object rendered
// from the head camera's pose and intrinsics and composited over the camera image, so the user sees
// the remote object and the laptop where the target is, and their own hand, but not the robot.
//
//  - The remote model (today: meshes, e.g. the docking station taken from the remote scene) sits in
//    the robot frame at `robot_from_world` (where the remote scene appears in the local workspace)
//    and is drawn with cam_from_robot.
//  - The virtual laptop is attached to the fiducials frame (`fiducials_from_laptop`) and drawn with
//    cam_from_fiducials.
//  - The robot's geometry, drawn the same way at the arm's pose, marks pixels to hide: where no
//  virtual
//    object covers them, they are filled from their surroundings (inpainting).
//  - Skin-coloured pixels (the user's hand) stay on top of the virtual objects.
//  - The second eye is the same camera image with the virtual objects rendered from a camera
//  shifted
//    by `eye_offset_m` along its x axis (the paper's "small lateral translation"), side by side.
// Rendering uses the project's Embree renderer, so it runs with no display or GPU.
#pragma once

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "datasets/synthetic/renderer.h"

namespace tp::station {

struct OverlayOptions {
  Rigid3d robot_from_world;  // placement of the remote scene in the local workspace
  Eigen::Vector3d laptop_size{0.32, 0.22, 0.022};  // virtual laptop box (m), x along the target's x
  Rigid3d fiducials_from_laptop;                   // the laptop's centre in the fiducials frame
  double eye_offset_m = 0.065;                     // lateral offset of the second eye (m)
  bool hide_robot = true;
  bool keep_hand = true;  // skin-coloured pixels stay over virtual objects
  // The skin test: a YCrCb box (Chai and Ngan 1999 ranges for Cr and Cb). The luma floor keeps
  // skin-hued but darker surfaces (the wooden table of the synthetic scene) out; tune per lighting.
  cv::Scalar skin_ycrcb_min{140, 138, 77};
  cv::Scalar skin_ycrcb_max{255, 173, 127};
  double virtual_alpha = 1.0;  // opacity of the virtual objects
  // A frame drawn from a head pose (cam_from_robot, cam_from_fiducials) or an arm pose
  // (robot_from_tool) older than this is marked stale (OverlayFrame::stale, a red border and a
  // text on both eyes), never shown as current. 0.1 s = two frames of the 20 Hz head camera.
  double max_head_pose_age_s = 0.1;
  double max_arm_pose_age_s = 0.1;
  void Check() const;  // throws tp::InputError naming the field
};

// How old the poses a frame is drawn from are (s, now minus the time each was measured). NaN or
// +inf means unknown, which counts as stale; negative ages are rejected (tp::InputError).
struct PoseAges {
  double head_s = 0;  // of cam_from_robot and cam_from_fiducials
  double arm_s = 0;   // of robot_from_tool
};

struct OverlayFrame {
  cv::Mat left, right;          // CV_8UC3, the camera's size
  cv::Mat side_by_side;         // CV_8UC3, twice as wide
  cv::Mat left_ids, right_ids;  // CV_8UC1 id of the virtual object drawn per pixel (0 = none)
  int virtual_pixels = 0, hand_pixels = 0, robot_pixels_hidden = 0;
  // True when a pose was older than its limit (OverlayOptions::max_*_pose_age_s) or of unknown
  // age; the images then carry a red border and a "STALE" text. The ages drawn from are kept.
  bool stale = false;
  double head_pose_age_s = 0, arm_pose_age_s = 0;
};

// Sets out->stale and the ages from `ages` against the options' limits and, when stale, draws a red
// border and a "STALE head .. s arm .. s" text into out->left and out->right (before they are put
// side by side, or where they are views into side_by_side). Throws tp::InputError for a negative
// age, naming the field.
void MarkStaleness(const OverlayOptions& options, const PoseAges& ages, OverlayFrame* out);

class OverlayRenderer {
 public:
  // `remote_objects`: meshes of the remote model in the remote world frame (e.g. copied from the
  // remote scene). `robot_objects`: meshes of the robot in the tool frame, to be hidden. Throws
  // InputError for invalid options (OverlayOptions::Check).
  OverlayRenderer(const PinholeCamera& camera, std::vector<SceneObject> remote_objects,
                  std::vector<SceneObject> robot_objects, const OverlayOptions& options = {});
  ~OverlayRenderer();

  // cam_from_robot and cam_from_fiducials from the registration; robot_from_tool from the arm;
  // `ages` of those poses mark the frame stale (MarkStaleness). The quality path: anti-aliased,
  // textured, multi-threaded; ~100 ms per stereo frame (see LiveOverlay for the live path).
  void Render(const cv::Mat& camera_bgr, const Rigid3d& cam_from_robot,
              const Rigid3d& cam_from_fiducials, const Rigid3d& robot_from_tool, OverlayFrame* out,
              const PoseAges& ages = {});
  // The id of the virtual laptop in OverlayFrame::left_ids / right_ids.
  int laptop_id() const { return laptop_id_; }

 private:
  void RenderEye(const cv::Mat& camera_bgr, const Rigid3d& cam_from_robot,
                 const cv::Mat& robot_mask, cv::Mat* out, cv::Mat* ids, int* virtual_pixels);
  PinholeCamera camera_;
  OverlayOptions options_;
  std::unique_ptr<Scene> virtual_scene_, robot_scene_;
  std::unique_ptr<Renderer> virtual_renderer_, robot_renderer_;
  cv::Mat hand_mask_;
  int laptop_id_ = 0;
};

// Objects of a scene by name, as overlay objects: with `in_world` their meshes are placed at their
// t = 0 pose in the scene's world frame (the remote model); otherwise they stay in the frame they
// are attached to (the robot's links in the tool frame). Throws InputError naming a missing object.
std::vector<SceneObject> SelectObjects(const Scene& scene, const std::vector<std::string>& names,
                                       bool in_world = true);

// Skin-colour segmentation in a YCrCb box, opened with a 5x5 ellipse: 255 where skin-like.
void SkinMask(const cv::Mat& bgr, const cv::Scalar& ycrcb_min, const cv::Scalar& ycrcb_max,
              cv::Mat* mask);
// SkinMask computed only inside `rect` (clipped to the image): equal to SkinMask's result there
// (the 5x5 opening sees a 4-pixel margin around `rect`). `mask` is (re)allocated to the image's
// size; its pixels outside `rect` are left as they were (uninitialised on allocation). Returns the
// skin pixels inside `rect`.
int SkinMaskInRect(const cv::Mat& bgr, const cv::Scalar& ycrcb_min, const cv::Scalar& ycrcb_max,
                   const cv::Rect& rect, cv::Mat* mask);

}  // namespace tp::station
