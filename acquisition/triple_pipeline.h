// One triple's stage chain (the remote site of the paper, §2.6): frame set -> rectified images ->
// change mask against the learned background -> trinocular depth inside the (dilated) changed
// regions only -> textured world-frame points per connected region (PointRegion), with stable ids
// and the ids of regions that disappeared. The static background's points are computed once,
// over the whole image, when the background has been learned, and kept for late joiners.
//
// Buffers are reused from frame to frame; Process() takes caller-owned outputs.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "acquisition/change_detector.h"
#include "acquisition/point_region.h"
#include "acquisition/rectify.h"
#include "acquisition/stereo_matcher.h"
#include "datasets/frame.h"

namespace tp::acq {

struct TriplePipelineOptions {
  StereoOptions stereo = StereoOptions::Defaults(StereoMode::kFast);
  // The background's one-off full-image depth (quality by default: it is computed once).
  StereoOptions background_stereo = StereoOptions::Defaults(StereoMode::kQuality);
  ChangeDetectorOptions change;
  RegionTrackerOptions tracker;
  RectifyOptions rectify;
  double min_depth_m = 0.2;  // points outside [min, max] depth (rectified z) are dropped
  double max_depth_m = 6.0;
  int point_stride = 1;       // keep every n-th pixel in x and y (1 = all)
  bool emit_dilated = false;  // false: points of changed pixels only; true: of the dilated region
  bool background_points = true;
  int background_stride = 2;  // the background's points: every n-th pixel
  void Check() const;         // throws tp::InputError naming the field (nested options included)
};

// Wall time of each stage of the last Process() (ms).
struct StageTimes {
  double rectify_ms = 0, change_ms = 0, stereo_ms = 0, points_ms = 0, total_ms = 0;
};

struct TriplePipelineStats {
  int64_t frames_processed = 0;
  int64_t frames_skipped = 0;   // frame sets without a usable image of this triple's cameras
  int64_t learning_frames = 0;  // frames spent learning the background
  int64_t regions_emitted = 0;
  int64_t points_emitted = 0;
  std::string last_skip_reason;
  StereoStats last_stereo;
};

// The disparity search the node tools run with by default: 40..167 px covers the docking rig's
// scene (0.66 m to 2.8 m at f = 620 px, |B0| = 0.18 m).
constexpr int kDefaultMinDisparity = 40;
constexpr int kDefaultNumDisparities = 128;

// Pipeline options with `mode` for the changed regions and the same disparity search [min, min +
// num) for the regions and the background (-1 / 0: the defaults above).
TriplePipelineOptions PipelineOptionsFor(StereoMode mode, int min_disparity = -1,
                                         int num_disparities = 0);

class TriplePipeline {
 public:
  // Throws InputError naming the triple or camera (not in the rig, degenerate geometry).
  TriplePipeline(const Rig& rig, const Triple& triple, TriplePipelineOptions options = {});

  const std::string& name() const { return rect_.name; }
  const RectifiedTriple& rectification() const { return rect_; }

  // Processes one frame set. Returns false when the frame set is skipped (a camera's image is
  // missing, empty, of the wrong size or type: counted, reason kept; nothing is emitted) and
  // while the background is still being learned. `out` gets the changed regions and removed ids.
  // `capture_wall_ns` (WallClockNs() when the frame set was captured, 0 = unknown) is copied into
  // `out`, each of its regions and the background computed from this frame set; the node passes
  // the time the frame set entered it (acquisition_node.h).
  bool Process(const FrameSet& frames, RegionFrame* out, int64_t capture_wall_ns = 0);

  // Gives the background as frame sets (e.g. recorded with the scene empty) instead of learning it
  // from the first frames of the stream: the change model from all of them, the background's depth
  // from the first. Throws InputError naming the camera when a frame set lacks a usable image.
  // The background's capture_wall_ns is 0 (unknown): these frame sets carry no wall-clock stamp.
  void SetBackground(const std::vector<FrameSet>& background);

  // The static background's points (valid once background_ready()).
  bool background_ready() const { return background_ready_; }
  const PointRegion& background() const { return background_; }
  // True once, right after the background has been computed (for the node to publish it).
  bool TakeBackgroundUpdate();

  const StageTimes& times() const { return times_; }
  const TriplePipelineStats& stats() const { return stats_; }
  const ChangeResult& last_change() const { return change_; }
  const cv::Mat& last_disparity() const { return disparity_; }
  size_t buffer_bytes() const;

 private:
  bool Rectify(const FrameSet& frames);
  void ComputeBackground(int64_t frame_index, double timestamp, int64_t capture_wall_ns);
  void EmitRegions(const FrameSet& frames, RegionFrame* out);

  TriplePipelineOptions options_;
  RectifiedTriple rect_;
  TrinocularMatcher matcher_;
  ChangeDetector detector_;
  RegionTracker tracker_;
  ChangeResult change_;
  std::vector<uint32_t> removed_;
  cv::Mat grey_src_[3], grey_[3], colour_ref_;
  cv::Mat labels_rect_, mask_rect_;
  cv::Mat disparity_;
  std::vector<cv::Rect> rois_;
  std::vector<int> label_to_region_;
  PointRegion background_;
  bool background_ready_ = false;
  bool background_update_ = false;
  cv::Mat bg_grey_[3], bg_colour_;  // the first frame's rectified images, for the background depth
  StageTimes times_;
  TriplePipelineStats stats_;
};

}  // namespace tp::acq
