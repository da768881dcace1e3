// The vision loop's stage (issue 14 part 6): what the station does with each head-camera frame
// besides tracking it, with no threads and no clocks of its own.
//
//   PosePredictor    the one-frame constant-velocity prediction of cam_from_fiducials (what hides
//                    a frame of latency): from the poses of frames k-2 and k-1, R = R1 (R2^T R1),
//                    t = 2 t1 - t2; scored at frame k against the dataset's ground truth, beside
//                    the stale pose (frame k-1's), in mm and degrees.
//   HeadFrameClock   the head-frame choice on the user's path clock: the newest frame g =
//                    floor(path_t fps) the haptic loop has reached; none when g was taken already
//                    (a user standing still shows no new frame); frames skipped over are dropped
//                    (counted), as a camera's are; the one-cycle sequence repeats (g mod frames).
//   FirstSeenContact the seen-contact check at every head frame delivered since the last one
//                    taken (the dropped ones too): the first frame in which the laptop, where the
//                    arm held it at that frame's time, collides with the drawn model.
//   CycleTouches     the first touch time per docking cycle on the path clock (seen, drawn).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "calib/rigid_transform.h"
#include "datasets/frame.h"

namespace tp::station {

struct PredictionErrors {
  std::vector<double> stale_mm, pred_mm, stale_deg, pred_deg;
};

class PosePredictor {
 public:
  // Frame `frame`'s registration: `valid` with `cam_from_fiducials` when posed. Scores the
  // prediction made from the two previous frames (consecutive, posed) against `truth` at `frame`
  // when the truth has it (`truth` null or short: not scored), then keeps the pose.
  void Observe(int64_t frame, bool valid, const Rigid3d& cam_from_fiducials,
               const PoseStream* truth);
  // The prediction for the frame after the last observed one; false without two consecutive
  // posed frames.
  bool Predict(Rigid3d* cam_from_fiducials) const;
  // The constant-velocity step: the pose one frame after `p1` given `p2` one frame before it.
  static Rigid3d Extrapolate(const Rigid3d& p2, const Rigid3d& p1);
  const PredictionErrors& errors() const { return errors_; }

 private:
  struct Last {
    bool valid = false;
    int64_t frame = -1;
    Rigid3d pose;
  } p1_, p2_;
  PredictionErrors errors_;
};

// Rotation angle between two rotations, degrees.
double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

class HeadFrameClock {
 public:
  // `fps` of the sequence, `sequence_frames` in it (> 0).
  HeadFrameClock(double fps, int64_t sequence_frames);
  struct Choice {
    int64_t global = -1;          // the frame on the session clock (g)
    int64_t index = 0;            // in the sequence (g mod frames)
    int64_t loop = 0;             // g / frames
    int64_t dropped_now = 0;      // frames skipped since the last one taken
    int64_t first_delivered = 0;  // the first frame delivered since the last one taken
  };
  // The loop's newest path time; false when its frame was taken already (nothing new).
  bool Next(double newest_path_t, Choice* choice);
  int64_t dropped() const { return dropped_; }
  int64_t last_global() const { return last_global_; }
  double fps() const { return fps_; }

 private:
  double fps_;
  int64_t frames_;
  int64_t last_global_ = -1, dropped_ = 0;
};

// The first frame h in [first, last] (frame h at h / fps s of path time) at which the laptop
// collides: `robot_from_tool_at(h, t, &pose)` gives the arm's pose at frame h (false: no pose,
// skipped); `collides(robot_from_tool)` checks the laptop held so against the model. -1: none.
int64_t FirstSeenContact(int64_t first, int64_t last, double fps,
                         const std::function<bool(int64_t, double, Rigid3d*)>& robot_from_tool_at,
                         const std::function<bool(const Rigid3d&)>& collides);

// The first touch per docking cycle on the path clock: cycle = min(cycles - 1, floor(t /
// cycle_s)), at least one cycle; -1 where none yet.
class CycleTouches {
 public:
  CycleTouches(int cycles, double cycle_s);
  // Notes a touch at path time t; true when it is the first of its cycle.
  bool Note(double t);
  int CycleOf(double t) const;
  const std::vector<double>& times() const { return t_; }

 private:
  std::vector<double> t_;
  double cycle_s_;
};

}  // namespace tp::station
