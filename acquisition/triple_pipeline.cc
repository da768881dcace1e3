#include "acquisition/triple_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/check.h"

namespace tp::acq {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Checks the options before any member that consumes them is built.
TriplePipelineOptions Checked(TriplePipelineOptions o) {
  o.Check();
  return o;
}

}  // namespace

void TriplePipelineOptions::Check() const {
  stereo.Check();
  background_stereo.Check();
  change.Check();
  tracker.Check();
  rectify.Check();
  TP_THROW_UNLESS(std::isfinite(min_depth_m) && min_depth_m > 0,
                  "TriplePipelineOptions.min_depth_m = " << min_depth_m << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(max_depth_m) && max_depth_m > min_depth_m,
                  "TriplePipelineOptions.max_depth_m = "
                      << max_depth_m << ": must be > min_depth_m = " << min_depth_m);
  TP_THROW_UNLESS(point_stride >= 1,
                  "TriplePipelineOptions.point_stride = " << point_stride << ": must be >= 1");
  TP_THROW_UNLESS(background_stride >= 1, "TriplePipelineOptions.background_stride = "
                                              << background_stride << ": must be >= 1");
}

TriplePipelineOptions PipelineOptionsFor(StereoMode mode, int min_disparity, int num_disparities) {
  TriplePipelineOptions o;
  o.stereo = StereoOptions::Defaults(mode);
  o.stereo.min_disparity = min_disparity >= 0 ? min_disparity : kDefaultMinDisparity;
  o.stereo.num_disparities = num_disparities > 0 ? num_disparities : kDefaultNumDisparities;
  o.background_stereo.min_disparity = o.stereo.min_disparity;
  o.background_stereo.num_disparities = o.stereo.num_disparities;
  return o;
}

TriplePipeline::TriplePipeline(const Rig& rig, const Triple& triple, TriplePipelineOptions options)
    : options_(Checked(options)),
      rect_(RectifyTriple(rig, triple, options_.rectify)),
      matcher_(options_.stereo),
      detector_(rig.camera(triple.reference).name, rig.camera(triple.reference).camera.width(),
                rig.camera(triple.reference).camera.height(), options_.change),
      tracker_(options_.tracker) {
  // The matcher's disparity range must reach the depth range's far end at least.
  background_.source = rect_.name;
  background_.frame_id = "world";
}

bool TriplePipeline::TakeBackgroundUpdate() {
  const bool u = background_update_;
  background_update_ = false;
  return u;
}

size_t TriplePipeline::buffer_bytes() const {
  size_t b = matcher_.buffer_bytes() + disparity_.total() * 4 + labels_rect_.total() * 4 +
             mask_rect_.total() + colour_ref_.total() * 3;
  for (int k = 0; k < 3; ++k) b += grey_[k].total() + grey_src_[k].total();
  return b;
}

bool TriplePipeline::Rectify(const FrameSet& frames) {
  for (int k = 0; k <= rect_.num_partners; ++k) {
    const std::string& cam = rect_.camera_names[k];
    const Frame* f = frames.Find(cam);
    std::string why;
    if (!f) {
      why = "no frame of camera " + cam;
    } else if (f->image.empty()) {
      why = "camera " + cam + ": empty image";
    } else if (f->image.size() != rect_.source_size[k]) {
      why = "camera " + cam + ": image is " + std::to_string(f->image.cols) + "x" +
            std::to_string(f->image.rows) + ", the rig says " +
            std::to_string(rect_.source_size[k].width) + "x" +
            std::to_string(rect_.source_size[k].height);
    } else if (f->image.type() != CV_8UC3 && f->image.type() != CV_8UC1) {
      why = "camera " + cam + ": image must be 8-bit BGR or grey";
    }
    if (!why.empty()) {
      ++stats_.frames_skipped;
      stats_.last_skip_reason =
          "triple " + rect_.name + ", frame " + std::to_string(frames.index) + ": " + why;
      return false;
    }
    if (f->image.channels() == 3) {
      cv::cvtColor(f->image, grey_src_[k], cv::COLOR_BGR2GRAY);
    } else {
      f->image.copyTo(grey_src_[k]);
    }
    RectifyImage(rect_, k, grey_src_[k], &grey_[k]);
    if (k == 0) RectifyImage(rect_, 0, f->image, &colour_ref_);
  }
  return true;
}

void TriplePipeline::ComputeBackground(int64_t frame_index, double timestamp,
                                       int64_t capture_wall_ns) {
  // Whole-image depth of the first frame set (the static scene), once, in the background mode.
  TrinocularMatcher matcher(options_.background_stereo);
  cv::Mat disp;
  matcher.Compute(bg_grey_[0], bg_grey_[1], rect_.num_partners > 1 ? bg_grey_[2] : cv::Mat(),
                  rect_.shift[1], {}, &disp);
  background_.points.clear();
  background_.colors.clear();
  const int s = options_.background_stride;
  for (int v = 0; v < disp.rows; v += s) {
    const float* d = disp.ptr<float>(v);
    const cv::Vec3b* c = bg_colour_.ptr<cv::Vec3b>(v);
    for (int u = 0; u < disp.cols; u += s) {
      if (d[u] <= 0) continue;
      const double z = rect_.DepthFromDisparity(d[u]);
      if (z < options_.min_depth_m || z > options_.max_depth_m) continue;
      background_.points.push_back(rect_.WorldPoint(u, v, d[u]).cast<float>());
      background_.colors.push_back({c[u][2], c[u][1], c[u][0]});
    }
  }
  background_.source = rect_.name;
  background_.region_id = 0;
  background_.frame_index = frame_index;
  background_.timestamp_s = timestamp;
  background_.capture_wall_ns = capture_wall_ns;
  background_.UpdateBox();
  background_ready_ = true;
  background_update_ = true;
  for (int k = 0; k < 3; ++k) bg_grey_[k].release();
  bg_colour_.release();
}

void TriplePipeline::SetBackground(const std::vector<FrameSet>& background) {
  TP_THROW_UNLESS(!background.empty(),
                  "triple " << rect_.name << ": empty background frame set list");
  std::vector<cv::Mat> refs;
  for (size_t i = 0; i < background.size(); ++i) {
    const int64_t skipped = stats_.frames_skipped;
    const bool ok = Rectify(background[i]);
    stats_.frames_skipped = skipped;  // background frames are not stream frames
    TP_THROW_UNLESS(ok, "background frame set " << i << ": " << stats_.last_skip_reason);
    const Frame* ref = background[i].Find(rect_.camera_names[0]);
    cv::Mat bgr = ref->image;
    if (bgr.channels() == 1) cv::cvtColor(ref->image, bgr, cv::COLOR_GRAY2BGR);
    refs.push_back(bgr.clone());
    if (i == 0) {
      for (int k = 0; k <= rect_.num_partners; ++k) grey_[k].copyTo(bg_grey_[k]);
      colour_ref_.copyTo(bg_colour_);
    }
  }
  stats_.last_skip_reason.clear();
  detector_.SetBackground(refs);
  if (options_.background_points)
    ComputeBackground(background[0].index, background[0].timestamp_s, 0);
}

bool TriplePipeline::Process(const FrameSet& frames, RegionFrame* out, int64_t capture_wall_ns) {
  const auto t0 = std::chrono::steady_clock::now();
  out->source = rect_.name;
  out->frame_index = frames.index;
  out->timestamp_s = frames.timestamp_s;
  out->capture_wall_ns = capture_wall_ns;
  out->removed.clear();
  for (PointRegion& r : out->regions) {
    r.points.clear();
    r.colors.clear();
  }
  size_t used = 0;
  times_ = StageTimes{};
  if (!Rectify(frames)) {
    out->regions.resize(0);
    return false;
  }
  times_.rectify_ms = MsSince(t0);
  const Frame* ref = frames.Find(rect_.camera_names[0]);
  cv::Mat ref_bgr = ref->image;
  if (ref_bgr.channels() == 1) cv::cvtColor(ref->image, ref_bgr, cv::COLOR_GRAY2BGR);
  if (!detector_.ready()) {
    ++stats_.learning_frames;
    if (stats_.learning_frames == 1) {
      for (int k = 0; k <= rect_.num_partners; ++k) grey_[k].copyTo(bg_grey_[k]);
      colour_ref_.copyTo(bg_colour_);
    }
    if (detector_.LearnBackground(ref_bgr) && options_.background_points)
      ComputeBackground(frames.index, frames.timestamp_s, capture_wall_ns);
    out->regions.resize(0);
    times_.total_ms = MsSince(t0);
    return false;
  }
  const auto t1 = std::chrono::steady_clock::now();
  detector_.Detect(ref_bgr, &change_);
  tracker_.Update(&change_.regions, &removed_);
  out->removed.assign(removed_.begin(), removed_.end());
  RemapMask(change_.labels, rect_.ref_map_x, rect_.ref_map_y, &labels_rect_);
  RemapMask(change_.mask, rect_.ref_map_x, rect_.ref_map_y, &mask_rect_);
  // Rectified boxes of the regions (labels are 1..n).
  const int n = static_cast<int>(change_.regions.size());
  rois_.assign(n, cv::Rect());
  std::vector<int>& lo_x = label_to_region_;
  lo_x.assign(4 * (n + 1), 0);
  for (int i = 0; i <= n; ++i) {
    lo_x[4 * i] = labels_rect_.cols;
    lo_x[4 * i + 1] = labels_rect_.rows;
    lo_x[4 * i + 2] = -1;
    lo_x[4 * i + 3] = -1;
  }
  for (int v = 0; v < labels_rect_.rows; ++v) {
    const int32_t* l = labels_rect_.ptr<int32_t>(v);
    for (int u = 0; u < labels_rect_.cols; ++u) {
      const int32_t k = l[u];
      if (k <= 0 || k > n) continue;
      int* b = &lo_x[4 * k];
      b[0] = std::min(b[0], u);
      b[1] = std::min(b[1], v);
      b[2] = std::max(b[2], u);
      b[3] = std::max(b[3], v);
    }
  }
  int num_rois = 0;
  for (int k = 1; k <= n; ++k) {
    const int* b = &lo_x[4 * k];
    if (b[2] < 0) continue;
    rois_[num_rois++] = cv::Rect(cv::Point(b[0], b[1]), cv::Point(b[2] + 1, b[3] + 1));
  }
  rois_.resize(num_rois);
  times_.change_ms = MsSince(t1);
  const auto t2 = std::chrono::steady_clock::now();
  if (num_rois > 0) {
    matcher_.Compute(grey_[0], grey_[1], rect_.num_partners > 1 ? grey_[2] : cv::Mat(),
                     rect_.shift[1], rois_, &disparity_);
    stats_.last_stereo = matcher_.stats();
  }
  times_.stereo_ms = MsSince(t2);
  const auto t3 = std::chrono::steady_clock::now();
  if (num_rois > 0) {
    if (out->regions.size() < static_cast<size_t>(n)) out->regions.resize(n);
    const int s = options_.point_stride;
    for (int k = 1; k <= n; ++k) {
      const int* b = &lo_x[4 * k];
      if (b[2] < 0) continue;
      PointRegion& r = out->regions[used];
      r.points.clear();
      r.colors.clear();
      for (int v = b[1]; v <= b[3]; v += s) {
        const int32_t* l = labels_rect_.ptr<int32_t>(v);
        const uint8_t* m = mask_rect_.ptr<uint8_t>(v);
        const float* d = disparity_.ptr<float>(v);
        const cv::Vec3b* c = colour_ref_.ptr<cv::Vec3b>(v);
        for (int u = b[0]; u <= b[2]; u += s) {
          if (l[u] != k || d[u] <= 0 || (!options_.emit_dilated && m[u] == 0)) continue;
          const double z = rect_.DepthFromDisparity(d[u]);
          if (z < options_.min_depth_m || z > options_.max_depth_m) continue;
          r.points.push_back(rect_.WorldPoint(u, v, d[u]).cast<float>());
          r.colors.push_back({c[u][2], c[u][1], c[u][0]});
        }
      }
      if (r.points.empty()) continue;
      r.source = rect_.name;
      r.region_id = change_.regions[k - 1].id;
      r.frame_index = frames.index;
      r.timestamp_s = frames.timestamp_s;
      r.capture_wall_ns = capture_wall_ns;
      r.frame_id = "world";
      r.UpdateBox();
      ++used;
      ++stats_.regions_emitted;
      stats_.points_emitted += r.num_points();
    }
  }
  out->regions.resize(used);
  times_.points_ms = MsSince(t3);
  times_.total_ms = MsSince(t0);
  ++stats_.frames_processed;
  return true;
}

}  // namespace tp::acq
