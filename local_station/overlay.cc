#include "local_station/overlay.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <sstream>

#include "core/check.h"

namespace tp::station {
namespace {

Motion External(const Rigid3d& pose = Rigid3d()) {
  Motion m;
  m.type = Motion::Type::kExternal;
  m.pose = pose;
  return m;
}

// Half the line width of the stale border (cv::rectangle centres its line on the image edge).
constexpr int kStaleBorderPx = 6;

bool IsRigid(const Rigid3d& t) {
  return t.translation.allFinite() && t.rotation.coeffs().allFinite() &&
         std::abs(t.rotation.norm() - 1) < 1e-6;
}

}  // namespace

std::vector<SceneObject> SelectObjects(const Scene& scene, const std::vector<std::string>& names,
                                       bool in_world) {
  std::vector<SceneObject> out;
  for (const std::string& n : names) {
    bool found = false;
    for (const SceneObject& o : scene.objects) {
      if (o.name != n) continue;
      SceneObject copy = o;
      if (in_world) {
        copy.mesh = Mesh();
        copy.mesh.Append(o.mesh, scene.WorldFrom(o.frame, 0));
        copy.frame = "world";
      }
      out.push_back(std::move(copy));
      found = true;
    }
    TP_THROW_UNLESS(found, scene.file << ": no object named '" << n << "' for the overlay");
  }
  return out;
}

void SkinMask(const cv::Mat& bgr, const cv::Scalar& ycrcb_min, const cv::Scalar& ycrcb_max,
              cv::Mat* mask) {
  cv::Mat ycrcb;
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  cv::inRange(ycrcb, ycrcb_min, ycrcb_max, *mask);
  cv::morphologyEx(*mask, *mask, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
}

int SkinMaskInRect(const cv::Mat& bgr, const cv::Scalar& ycrcb_min, const cv::Scalar& ycrcb_max,
                   const cv::Rect& rect, cv::Mat* mask) {
  mask->create(bgr.size(), CV_8UC1);
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  const cv::Rect inner = rect & image;
  if (inner.empty()) return 0;
  // The opening (erode then dilate, 5x5) reaches 2 + 2 pixels: with that margin the inner pixels
  // see exactly what SkinMask on the whole image sees (the image border is handled alike).
  constexpr int kMargin = 4;
  const cv::Rect outer = cv::Rect(inner.x - kMargin, inner.y - kMargin, inner.width + 2 * kMargin,
                                  inner.height + 2 * kMargin) &
                         image;
  cv::Mat part;
  SkinMask(bgr(outer).clone(), ycrcb_min, ycrcb_max, &part);
  const cv::Mat src =
      part(cv::Rect(inner.x - outer.x, inner.y - outer.y, inner.width, inner.height));
  src.copyTo((*mask)(inner));
  return cv::countNonZero(src);
}

void MarkStaleness(const OverlayOptions& options, const PoseAges& ages, OverlayFrame* out) {
  // NaN compares false with everything: `!(a >= 0)` would reject it, so test it separately.
  TP_THROW_UNLESS(std::isnan(ages.head_s) || ages.head_s >= 0,
                  "PoseAges.head_s = " << ages.head_s << ": must be >= 0 (NaN or inf: unknown)");
  TP_THROW_UNLESS(std::isnan(ages.arm_s) || ages.arm_s >= 0,
                  "PoseAges.arm_s = " << ages.arm_s << ": must be >= 0 (NaN or inf: unknown)");
  out->head_pose_age_s = ages.head_s;
  out->arm_pose_age_s = ages.arm_s;
  // Written so that NaN (unknown) is stale: `!(age <= limit)`.
  out->stale =
      !(ages.head_s <= options.max_head_pose_age_s) || !(ages.arm_s <= options.max_arm_pose_age_s);
  if (!out->stale) return;
  std::ostringstream text;
  text.precision(2);
  text << std::fixed << "STALE head " << ages.head_s << " s arm " << ages.arm_s << " s";
  for (cv::Mat* eye : {&out->left, &out->right}) {
    if (eye->empty()) continue;
    cv::rectangle(*eye, cv::Rect(0, 0, eye->cols, eye->rows), cv::Scalar(0, 0, 255),
                  2 * kStaleBorderPx, cv::LINE_8);
    cv::putText(*eye, text.str(), cv::Point(kStaleBorderPx + 4, kStaleBorderPx + 22),
                cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 255), 2, cv::LINE_8);
  }
}

void OverlayOptions::Check() const {
  TP_THROW_UNLESS(IsRigid(robot_from_world),
                  "OverlayOptions.robot_from_world is not a finite rigid "
                  "transform (unit quaternion, finite translation)");
  TP_THROW_UNLESS(
      laptop_size.allFinite() && (laptop_size.array() > 0).all(),
      "OverlayOptions.laptop_size = (" << laptop_size.transpose() << "): every side must be > 0");
  TP_THROW_UNLESS(IsRigid(fiducials_from_laptop),
                  "OverlayOptions.fiducials_from_laptop is not a finite "
                  "rigid transform (unit quaternion, finite translation)");
  TP_THROW_UNLESS(std::isfinite(eye_offset_m),
                  "OverlayOptions.eye_offset_m = " << eye_offset_m << ": must be finite");
  for (int k = 0; k < 3; ++k) {
    TP_THROW_UNLESS(std::isfinite(skin_ycrcb_min[k]) && std::isfinite(skin_ycrcb_max[k]) &&
                        skin_ycrcb_min[k] <= skin_ycrcb_max[k],
                    "OverlayOptions.skin_ycrcb_min[" << k << "] = " << skin_ycrcb_min[k]
                                                     << ": must be finite and <= skin_ycrcb_max["
                                                     << k << "] = " << skin_ycrcb_max[k]);
  }
  TP_THROW_UNLESS(std::isfinite(virtual_alpha) && virtual_alpha >= 0 && virtual_alpha <= 1,
                  "OverlayOptions.virtual_alpha = " << virtual_alpha << ": must be in [0, 1]");
  TP_THROW_UNLESS(
      std::isfinite(max_head_pose_age_s) && max_head_pose_age_s > 0,
      "OverlayOptions.max_head_pose_age_s = " << max_head_pose_age_s << ": must be finite and > 0");
  TP_THROW_UNLESS(
      std::isfinite(max_arm_pose_age_s) && max_arm_pose_age_s > 0,
      "OverlayOptions.max_arm_pose_age_s = " << max_arm_pose_age_s << ": must be finite and > 0");
}

OverlayRenderer::OverlayRenderer(const PinholeCamera& camera,
                                 std::vector<SceneObject> remote_objects,
                                 std::vector<SceneObject> robot_objects,
                                 const OverlayOptions& options)
    : camera_(camera), options_(options) {
  options_.Check();
  // Virtual scene: world = the robot frame; "remote" places the remote model, "fiducials" the
  // laptop.
  virtual_scene_ = std::make_unique<Scene>(Scene::Empty("overlay"));
  virtual_scene_->light.shadows = false;
  virtual_scene_->light.ambient = 0.45f;
  virtual_scene_->background = Eigen::Vector3f::Zero();
  virtual_scene_->AddFrame("remote", "world", External(options_.robot_from_world));
  virtual_scene_->AddFrame("fiducials", "world", External());
  int next_id = 1;
  for (SceneObject& o : remote_objects) {
    o.frame = "remote";
    o.id = next_id++;
    virtual_scene_->objects.push_back(std::move(o));
  }
  SceneObject laptop;
  laptop.name = "laptop";
  laptop.id = laptop_id_ = next_id++;
  laptop.frame = "fiducials";
  laptop.mesh.Append(MakeBox(options_.laptop_size), options_.fiducials_from_laptop);
  laptop.texture.type = TextureType::kNoise;
  laptop.texture.color = {0.55f, 0.57f, 0.62f};
  laptop.texture.color2 = {0.80f, 0.82f, 0.86f};
  laptop.texture.scale = 0.03f;
  virtual_scene_->objects.push_back(std::move(laptop));
  virtual_renderer_ = std::make_unique<Renderer>(*virtual_scene_);

  robot_scene_ = std::make_unique<Scene>(Scene::Empty("robot"));
  robot_scene_->light.shadows = false;
  robot_scene_->AddFrame("tool", "world", External());
  for (SceneObject& o : robot_objects) {
    o.frame = "tool";
    o.id = next_id++;
    robot_scene_->objects.push_back(std::move(o));
  }
  robot_renderer_ = std::make_unique<Renderer>(*robot_scene_);
}

OverlayRenderer::~OverlayRenderer() = default;

void OverlayRenderer::RenderEye(const cv::Mat& camera_bgr, const Rigid3d& cam_from_robot,
                                const cv::Mat& robot_mask, cv::Mat* out, cv::Mat* ids,
                                int* virtual_pixels) {
  RenderOptions ro;
  ro.sensor_effects = false;
  RenderOutput v;
  virtual_renderer_->Render(camera_, cam_from_robot.Inverse(), 2, ro, 0, &v);
  camera_bgr.copyTo(*out);
  if (options_.hide_robot && !robot_mask.empty() && cv::countNonZero(robot_mask) > 0) {
    cv::Mat hide = robot_mask & (v.mask == 0);
    if (cv::countNonZero(hide) > 0) cv::inpaint(*out, hide, *out, 5, cv::INPAINT_TELEA);
  }
  ids->create(out->size(), CV_8UC1);
  ids->setTo(0);
  int count = 0;
  const float a = static_cast<float>(options_.virtual_alpha);
  for (int r = 0; r < out->rows; ++r) {
    const uint8_t* m = v.mask.ptr<uint8_t>(r);
    const uint8_t* hand = hand_mask_.empty() ? nullptr : hand_mask_.ptr<uint8_t>(r);
    const cv::Vec3b* src = v.image.ptr<cv::Vec3b>(r);
    cv::Vec3b* dst = out->ptr<cv::Vec3b>(r);
    for (int c = 0; c < out->cols; ++c) {
      if (m[c] == 0 || (hand && hand[c])) continue;
      for (int k = 0; k < 3; ++k)
        dst[c][k] = cv::saturate_cast<uint8_t>(a * src[c][k] + (1 - a) * dst[c][k]);
      ids->at<uint8_t>(r, c) = m[c];
      ++count;
    }
  }
  *virtual_pixels = count;
}

void OverlayRenderer::Render(const cv::Mat& camera_bgr, const Rigid3d& cam_from_robot,
                             const Rigid3d& cam_from_fiducials, const Rigid3d& robot_from_tool,
                             OverlayFrame* out, const PoseAges& ages) {
  TP_THROW_UNLESS(!camera_bgr.empty() && camera_bgr.type() == CV_8UC3 &&
                      camera_bgr.cols == camera_.width() && camera_bgr.rows == camera_.height(),
                  "overlay: camera image is " << camera_bgr.cols << "x" << camera_bgr.rows
                                              << ", expected " << camera_.width() << "x"
                                              << camera_.height() << " CV_8UC3");
  // The laptop follows the target: robot_from_fiducials = robot_from_cam * cam_from_fiducials.
  virtual_scene_->mutable_frame("fiducials").motion.pose =
      cam_from_robot.Inverse() * cam_from_fiducials;
  virtual_renderer_->SetTime(0);
  cv::Mat robot_mask;
  if (options_.hide_robot && !robot_scene_->objects.empty()) {
    robot_scene_->mutable_frame("tool").motion.pose = robot_from_tool;
    robot_renderer_->SetTime(0);
    RenderOptions ro;
    ro.sensor_effects = false;
    ro.shadows = false;
    RenderOutput r;
    robot_renderer_->Render(camera_, cam_from_robot.Inverse(), 1, ro, 0, &r);
    robot_mask = r.mask > 0;
    cv::dilate(robot_mask, robot_mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));
    out->robot_pixels_hidden = cv::countNonZero(robot_mask);
  } else {
    out->robot_pixels_hidden = 0;
  }
  if (options_.keep_hand) {
    SkinMask(camera_bgr, options_.skin_ycrcb_min, options_.skin_ycrcb_max, &hand_mask_);
    out->hand_pixels = cv::countNonZero(hand_mask_);
  } else {
    hand_mask_.release();
    out->hand_pixels = 0;
  }
  RenderEye(camera_bgr, cam_from_robot, robot_mask, &out->left, &out->left_ids,
            &out->virtual_pixels);
  // Second eye: the camera moved by the eye offset along its x axis (cam2_from_cam = -offset x).
  const Rigid3d cam2_from_cam(Eigen::Quaterniond::Identity(),
                              Eigen::Vector3d(-options_.eye_offset_m, 0, 0));
  int right_pixels = 0;
  RenderEye(camera_bgr, cam2_from_cam * cam_from_robot, robot_mask, &out->right, &out->right_ids,
            &right_pixels);
  MarkStaleness(options_, ages, out);
  cv::hconcat(out->left, out->right, out->side_by_side);
}

}  // namespace tp::station
