#include "local_station/pose_predictor.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace tp::station {

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

Rigid3d PosePredictor::Extrapolate(const Rigid3d& p2, const Rigid3d& p1) {
  const Eigen::Matrix3d R1 = p1.RotationMatrix(), R2 = p2.RotationMatrix();
  return Rigid3d(Eigen::Matrix3d(R1 * (R2.transpose() * R1)),
                 Eigen::Vector3d(2 * p1.translation - p2.translation));
}

void PosePredictor::Observe(int64_t frame, bool valid, const Rigid3d& cam_from_fiducials,
                            const PoseStream* truth) {
  // Score the prediction made at the previous frame for this one.
  if (valid && p1_.valid && p2_.valid && p1_.frame == frame - 1 && p2_.frame == frame - 2 &&
      truth != nullptr && frame >= 0 && frame < static_cast<int64_t>(truth->poses.size())) {
    const Rigid3d& gt = truth->poses[frame].pose;
    const Rigid3d pred = Extrapolate(p2_.pose, p1_.pose);
    errors_.stale_mm.push_back((p1_.pose.translation - gt.translation).norm() * 1e3);
    errors_.pred_mm.push_back((pred.translation - gt.translation).norm() * 1e3);
    errors_.stale_deg.push_back(AngleDeg(p1_.pose.RotationMatrix(), gt.RotationMatrix()));
    errors_.pred_deg.push_back(AngleDeg(pred.RotationMatrix(), gt.RotationMatrix()));
  }
  if (valid) {
    p2_ = p1_;
    p1_ = {true, frame, cam_from_fiducials};
  } else {
    p1_.valid = p2_.valid = false;
  }
}

bool PosePredictor::Predict(Rigid3d* cam_from_fiducials) const {
  if (!p1_.valid || !p2_.valid || p2_.frame != p1_.frame - 1) return false;
  *cam_from_fiducials = Extrapolate(p2_.pose, p1_.pose);
  return true;
}

HeadFrameClock::HeadFrameClock(double fps, int64_t sequence_frames)
    : fps_(fps), frames_(sequence_frames) {
  TP_THROW_UNLESS(fps > 0, "HeadFrameClock: fps must be > 0, got " << fps);
  TP_THROW_UNLESS(sequence_frames > 0,
                  "HeadFrameClock: the head sequence has no frames (" << sequence_frames << ")");
}

bool HeadFrameClock::Next(double newest_path_t, Choice* c) {
  const int64_t g = static_cast<int64_t>(std::floor(newest_path_t * fps_ + 1e-9));
  if (g <= last_global_) return false;
  c->dropped_now = last_global_ >= 0 ? g - last_global_ - 1 : 0;
  dropped_ += c->dropped_now;
  last_global_ = g;
  c->global = g;
  c->loop = g / frames_;
  c->index = g % frames_;
  c->first_delivered = std::max<int64_t>(0, g - c->dropped_now);
  return true;
}

int64_t FirstSeenContact(int64_t first, int64_t last, double fps,
                         const std::function<bool(int64_t, double, Rigid3d*)>& robot_from_tool_at,
                         const std::function<bool(const Rigid3d&)>& collides) {
  for (int64_t h = std::max<int64_t>(0, first); h <= last; ++h) {
    Rigid3d rt;
    if (!robot_from_tool_at(h, static_cast<double>(h) / fps, &rt)) continue;
    if (collides(rt)) return h;
  }
  return -1;
}

CycleTouches::CycleTouches(int cycles, double cycle_s)
    : t_(std::max(1, cycles), -1.0), cycle_s_(cycle_s) {}

int CycleTouches::CycleOf(double t) const {
  if (cycle_s_ <= 0) return -1;
  return std::min(static_cast<int>(t_.size()) - 1, static_cast<int>(t / cycle_s_));
}

bool CycleTouches::Note(double t) {
  const int c = CycleOf(t);
  if (c < 0 || t_[c] >= 0) return false;
  t_[c] = t;
  return true;
}

}  // namespace tp::station
