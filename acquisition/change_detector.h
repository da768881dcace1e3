// Background model, change masks, connected changed regions and their identity over time (issue 3,
// part 4): depth is computed only inside the dilated changed areas of a camera, and each connected
// changed area becomes one PointRegion.
//
// Per camera (CV_8UC3 BGR images of one fixed size):
//  1. BackgroundModel: per-pixel running mean and variance per colour channel (Welford), learned
//  from
//     the first frames or given as a background frame set (one or more images).
//  2. Per-pixel test. With mu_c the background mean and s_c = max(learned sigma_c, sigma_floor):
//       changed  <=>  max over c of |I_c - g * mu_c| / max(k_sigma * g * s_c, min_abs) > 1,
//     where g is a global gain (lighting) estimate: the median over a sparse pixel grid of
//     sum_c I_c / sum_c mu_c, clamped to [1/max_gain, max_gain] (g = 1 when normalise_gain is
//     false). A global exposure or light-intensity change scales every pixel by about g and is
//     absorbed; a real object changes a minority of the grid and leaves the median alone. Optional
//     shadow suppression (a chromaticity test, after Horprasert et al., ICCV Frame-rate workshop
//     1999): a pixel that fails the test is reclassified as shadow when, with its own brightness
//     ratio alpha = <I, g mu> / <g mu, g mu> in [shadow_min_ratio, shadow_max_ratio], it passes the
//     same test against alpha * g * mu (same hue, darker). Off by default: a dark object of the
//     background's hue is suppressed with it.
//  3. Clean-up on the binary mask with square (Chebyshev) structuring elements: opening (radius
//     open_radius) kills speckle, closing (close_radius) fills holes; components (8-connected)
//     smaller than min_region_area pixels are dropped -> `mask`.
//  4. Dilation of `mask` by dilate_margin pixels -> `dilated`: where depth must be computed (the
//     stereo window needs context around the changed pixels).
//  5. Regions: the 8-connected components of `dilated` (so nearby changed parts that dilation joins
//     are one region) -> `labels` (CV_32S, 1..n, 0 outside) and `regions`.
//
// Nothing allocates after the first Detect of a given image size: every buffer (cv::Mat and
// std::vector) is owned by the detector or by the caller's ChangeResult and reused; the labelling
// is our own run-based labelling (cv::connectedComponentsWithStats re-creates its stats/centroids
// outputs whenever the number of components changes, i.e. almost every frame). Morphology is our
// own separable filter for the same reason (OpenCV's filter engine allocates per call).
//
// Errors: an image of the wrong size or type throws tp::InputError naming the camera; Detect before
// any background was learned or given throws tp::InputError naming the camera; bad options throw
// tp::InputError naming the field.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

namespace tp::acq {

struct ChangeDetectorOptions {
  int learn_frames = 5;  // frames LearnBackground accumulates before ready() (>= 1); the docking
                         // scene's arm enters the reference cameras' view at frame 5
  double k_sigma = 4.0;  // threshold in units of the per-pixel learned sigma
  double min_abs = 8.0;  // threshold floor, grey levels (0..255): quantisation, blur, flicker
  double sigma_floor = 1.0;       // learned sigma is never taken below this (grey levels); also the
                                  // sigma of a background given as a single image
  bool normalise_gain = true;     // estimate and remove a global gain (lighting/exposure change)
  double max_gain = 2.0;          // the gain estimate is clamped to [1/max_gain, max_gain]
  int gain_grid_step = 8;         // gain from every n-th pixel in x and y
  bool suppress_shadows = false;  // a changed pixel explained by a local darkening is not change
  double shadow_min_ratio = 0.3;  // ... of ratio alpha in [min, max] against the background
  double shadow_max_ratio = 0.95;
  int open_radius = 1;       // opening: (2r+1)^2 square; 0 = none
  int close_radius = 2;      // closing: (2r+1)^2 square; 0 = none
  int min_region_area = 60;  // changed components below this many pixels are dropped
  int dilate_margin = 8;     // pixels; the dilated mask is where depth is computed; 0 = none

  // Throws tp::InputError naming the first bad field.
  void Check() const;
};

// One connected changed region in the image of one camera.
struct ChangeRegion {
  int label = 0;         // its value in ChangeResult::labels (1..n)
  cv::Rect box;          // bounding box of the region's pixels in `dilated`
  int area = 0;          // pixels of the region in `dilated`
  int changed_area = 0;  // of those, pixels in `mask` (changed before dilation)
  uint32_t id = 0;       // stable id over time, set by RegionTracker (0 = not tracked)
};

// What Detect writes. Owned by the caller; pass the same object every frame so buffers are reused.
struct ChangeResult {
  cv::Mat raw;      // CV_8UC1, 255 where the per-pixel test fired
  cv::Mat mask;     // CV_8UC1, 255 changed after clean-up and minimum area
  cv::Mat dilated;  // CV_8UC1, 255 in `mask` dilated by dilate_margin: compute depth here
  cv::Mat labels;   // CV_32SC1, region label (1..n) on `dilated`, 0 elsewhere
  std::vector<ChangeRegion> regions;  // regions[i].label == i + 1
  double gain = 1;                    // the global gain that was removed
  int raw_pixels = 0;
  int shadow_pixels = 0;   // failed the test but were explained as shadow (suppress_shadows)
  int changed_pixels = 0;  // in `mask`
  int dilated_pixels = 0;
};

// Per-pixel colour background of one camera: running mean and variance (Welford) per channel.
class BackgroundModel {
 public:
  // `camera` names the camera in error messages.
  BackgroundModel(std::string camera, int width, int height);

  // Adds one CV_8UC3 frame of the model's size. Throws InputError (naming the camera) otherwise.
  void Add(const cv::Mat& bgr);
  // Forgets everything learned.
  void Reset();

  const std::string& camera() const { return camera_; }
  cv::Size size() const { return size_; }
  int frames() const { return count_; }
  // CV_32FC3 per-pixel mean (valid when frames() >= 1).
  const cv::Mat& mean() const { return mean_; }
  // CV_32FC3 per-pixel sum of squared deviations from the mean (variance = m2 / (frames - 1)).
  const cv::Mat& m2() const { return m2_; }

 private:
  std::string camera_;
  cv::Size size_;
  int count_ = 0;
  cv::Mat mean_;
  cv::Mat m2_;
};

// Background learning plus change detection for one camera.
class ChangeDetector {
 public:
  // Throws InputError for bad options, a size outside 1..65535 or an empty camera name.
  ChangeDetector(std::string camera, int width, int height, ChangeDetectorOptions options = {});

  // Learning from the stream: adds `bgr` to the model while fewer than options.learn_frames frames
  // were learned; returns true once ready(). Throws InputError for a wrong size/type (names the
  // camera).
  bool LearnBackground(const cv::Mat& bgr);
  // An explicit background frame set (one or more images) replaces whatever was learned; ready()
  // afterwards. Throws InputError for an empty set or a wrong size/type (names the camera and
  // index).
  void SetBackground(const std::vector<cv::Mat>& frames);
  bool ready() const;

  // The change mask and regions of `bgr` against the background. Throws InputError (naming the
  // camera) for a wrong size/type or before ready(). Does not allocate once `out` has been used for
  // this size (and out->regions keeps its capacity).
  void Detect(const cv::Mat& bgr, ChangeResult* out);

  const BackgroundModel& model() const { return model_; }
  const ChangeDetectorOptions& options() const { return options_; }
  const std::string& camera() const { return model_.camera(); }

 private:
  void CheckImage(const cv::Mat& bgr, const char* what) const;
  void PrepareThresholds();
  double EstimateGain(const cv::Mat& bgr);
  // The 8-connected components of bin: labels (CV_32S; nullptr = not written), regions, and in
  // kept (may be bin) the components of at least min_area pixels.
  void Label(const cv::Mat& bin, cv::Mat* labels, int min_area, cv::Mat* kept,
             std::vector<ChangeRegion>* regions);

  ChangeDetectorOptions options_;
  BackgroundModel model_;
  bool given_background_ = false;
  bool thresholds_ready_ = false;
  cv::Mat inv_thresh_base_;  // CV_32FC3: k_sigma * max(sigma, sigma_floor) per pixel and channel
  cv::Mat tmp_a_, tmp_b_;    // CV_8UC1 morphology scratch
  // Labelling: the runs of non-zero pixels (row y, columns [x0, x1)), their union-find parents and
  // each row's first run.
  struct Run {
    int y, x0, x1;
    int label = 0;
  };
  std::vector<Run> runs_;
  std::vector<int32_t> run_parent_;
  std::vector<int32_t> row_first_run_;
  std::vector<float> gain_samples_;
  std::vector<uint8_t> row_flags_;  // per-channel test results of one row (3w)
  std::vector<ChangeRegion> cc_regions_;
};

// Maps a CV_8UC1 mask, or a CV_32SC1 label image (ChangeResult::labels), into another image with
// the same maps cv::remap takes, nearest neighbour, 0 outside the source image: out(u, v) =
// mask(map(u, v)). With the rectification maps of cv::initUndistortRectifyMap (which map each
// rectified pixel to its original pixel; CV_32FC1 map1/map2, CV_32FC2 map1 alone, or CV_16SC2 map1
// + CV_16UC1 map2 from convertMaps) this takes a change mask or the region labels of the original
// camera image to the rectified image the matcher works in. `out` gets the maps' size and the
// input's type and must not be `mask`. Throws InputError for an empty mask of another type, an
// empty map1 or maps of different sizes.
void RemapMask(const cv::Mat& mask, const cv::Mat& map1, const cv::Mat& map2, cv::Mat* out);

// Binary morphology on CV_8UC1 masks (0 / non-zero) with a (2r+1)^2 square, separable (a row pass,
// then a column pass, each an OR/AND of 2r+1 neighbours over contiguous bytes: vectorised). `tmp`
// is scratch that only grows (to (h+1) x (w+2r)); no allocation once it is large enough. Outside
// the image counts as 0 for dilation and as 1 for erosion (a region touching the border is not
// eroded from it). Outputs are 0/255. `dst` may be `src`.
void DilateSquare(const cv::Mat& src, int radius, cv::Mat* dst, cv::Mat* tmp);
void ErodeSquare(const cv::Mat& src, int radius, cv::Mat* dst, cv::Mat* tmp);

struct RegionTrackerOptions {
  double min_iou = 0.1;  // a current region continues a previous one if their boxes' IoU >= this
  int reserve_regions =
      64;  // bookkeeping preallocated for this many regions per frame (grows beyond)
  void Check() const;
};

// Stable region ids over time by box overlap. Each frame, pairs (previous, current) are matched
// greedily by decreasing box IoU (>= min_iou, each used once): a matched current region keeps the
// previous id, an unmatched one gets a new id (ids start at 1 and are never reused), an unmatched
// previous region is reported removed. A split keeps the id on the best-overlapping part; a merge
// keeps the best-overlapping id and removes the other. Allocation-free up to reserve_regions
// regions per frame (the caller's `removed` needs its own capacity).
class RegionTracker {
 public:
  explicit RegionTracker(RegionTrackerOptions options = {});
  // Sets regions[i].id; `removed` gets the ids present last frame and gone now (cleared first).
  void Update(std::vector<ChangeRegion>* regions, std::vector<uint32_t>* removed);
  // Forgets the previous frame (all ids it had are reported removed by the next Update).
  void Reset();
  uint32_t next_id() const { return next_id_; }

 private:
  struct Track {
    uint32_t id;
    cv::Rect box;
  };
  struct Candidate {
    double iou;
    int prev, cur;
  };
  RegionTrackerOptions options_;
  uint32_t next_id_ = 1;
  std::vector<Track> prev_, next_;
  std::vector<Candidate> candidates_;
  std::vector<char> prev_used_, cur_used_;
};

}  // namespace tp::acq
