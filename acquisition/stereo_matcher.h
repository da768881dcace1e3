// Trinocular multi-baseline stereo on a rectified triple (see rectify.h), after Mulligan, Isler and
// Daniilidis ("Trinocular stereo: a real-time algorithm and its evaluation", IJCV 2002) and
// Okutomi and Kanade's multi-baseline stereo (PAMI 1993).
//
// One search runs over the reference's disparity d (pair 0: partner pixel x - d). Partner 1's pixel
// follows from the same d through the calibrated geometry, p - d * shift1, so both pairs vote for
// one depth. The score of a pair is the normalised cross-correlation 2 cov / (var_r + var_p) over
// a square window (Moravec's form; 1 for a perfect match, robust to gain and offset); the scores of
// the pairs are averaged. Window sums are incremental: column sums of the products are updated by
// adding the entering row and removing the leaving one, so the cost per pixel and disparity does
// not grow with the window. Partner 1's fractional offsets use bilinear images at 1/8-pixel phases
// (an offset error of at most 1/16 px).
//
// Fast mode (the paper's): winner-take-all, sub-pixel parabola, rejection of low texture, low score
// and ambiguous matches, a left-right consistency check and a 3x3 median over valid neighbours,
// then (beyond the paper) gap filling of short runs of rejected, textured pixels along a row.
// Quality mode (beyond the paper): semi-global aggregation (Hirschmuller, PAMI 2008) of the same
// multi-baseline cost along 8 (or 4) paths, then the same sub-pixel, uniqueness and consistency
// steps. A two-camera "triple" (no partner 1) is binocular matching with the same code.
//
// After the first frame of a given size, Compute() does not allocate.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

namespace tp::acq {

constexpr float kInvalidDisparity = -1.0f;

enum class StereoMode { kFast, kQuality };

struct StereoOptions {
  StereoMode mode = StereoMode::kFast;
  int min_disparity = 0;
  int num_disparities = 64;  // 2..1024
  // Defaults are the fast mode's; Defaults(kQuality) gives the quality mode's. Both were chosen by
  // sweeps on Middlebury Tsukuba and Venus (tp_eval_stereo's options; README, stereo results).
  int window = 7;            // odd, 3..31
  double min_texture = 1.0;  // reference window standard deviation (grey levels) below which a
                             // pixel is rejected as textureless
  int texture_window = 17;   // window of the texture test (odd; 0 = the matching window)
  double texture_noise_factor = 0;  // > 0: also reject windows whose std is under this many times
                                    // the image's noise sigma (EstimateNoiseSigma), i.e. texture
                                    // that cannot be told from sensor noise
  double min_score = 0.5;           // fast mode: best mean NCC below which the match is rejected
  double uniqueness = 0.01;  // fast: the best must beat the best other peak by this (score units);
                             // quality: relative margin on the aggregated cost
  int max_lr_diff = 1;       // consistency check tolerance (pixels); < 0 disables it
  bool median = true;        // 3x3 median over valid neighbours
  int speckle_size = 200;    // blobs of similar disparity smaller than this are removed (0 = off)
  double speckle_range = 1.0;  // neighbours within this disparity belong to one blob
  // Gap filling (the consistency check fills rather than drops): a horizontal run of at most
  // fill_gap rejected pixels (not textureless ones) between two accepted ones gets the two ends'
  // linear interpolation where they differ by at most fill_range, else the lower (background)
  // end, as an occlusion or a depth edge leaves it. 0 = off.
  int fill_gap = 64;
  double fill_range = 1.0;
  bool use_partner1 = true;  // false: ignore the third camera (binocular on pair 0)
  bool general_path =
      false;  // force the any-shift kernels (phases) even where the line kernels apply
  // Semi-global aggregation, in units of the matching cost 1 - score (range 0..2).
  int sgm_paths = 8;  // 4 or 8
  double sgm_p1 = 0.8;
  double sgm_p2 = 12;
  int sgm_edge_grey = 4;  // > 0: P2 scaled by T / (T + |grey step|) with T this many levels

  void Check() const;  // throws tp::InputError naming the field

  // The tuned defaults of a mode.
  static StereoOptions Defaults(StereoMode mode) {
    StereoOptions o;
    o.mode = mode;
    if (mode == StereoMode::kQuality) {
      o.window = 3;
      o.texture_window = 15;  // (17 lets SGM reach into the known-answer test's blank patch)
      o.uniqueness = 0.02;
      o.speckle_size = 60;
      o.fill_gap = 16;  // longer gaps cost the pipeline's background accuracy (station_e2e)
      o.sgm_p1 = 1.2;
      o.sgm_p2 = 14;
      o.sgm_edge_grey = 3;
    }
    return o;
  }
};

struct StereoStats {
  int64_t computed = 0;  // pixels evaluated
  int64_t valid = 0;
  int64_t rejected_texture = 0;
  int64_t rejected_score = 0;
  int64_t rejected_ambiguous = 0;
  int64_t rejected_consistency = 0;
  int64_t rejected_border = 0;
  int64_t rejected_speckle = 0;
  int64_t filled = 0;      // rejected pixels given a disparity by the gap filling (in valid)
  double noise_sigma = 0;  // the reference's estimated noise (grey levels), when used  // no full
                           // window in a partner at the best disparity
};

// Sensor noise standard deviation (grey levels) of an 8-bit image, after Immerkaer ("Fast noise
// variance estimation", CVIU 1996) with a median in place of the mean. Allocation-free.
double EstimateNoiseSigma(const cv::Mat& grey);

// Throws tp::InputError unless partner 1's shift per unit disparity is finite with a norm in
// (1e-3, 20) (stereo_options.cc: compiled without the matcher's finite-math flags).
void CheckPartnerShift(const Eigen::Vector2d& shift1);

class TrinocularMatcher {
 public:
  // Throws InputError on invalid options (named).
  explicit TrinocularMatcher(const StereoOptions& options);

  // ref, partner0 and partner1: rectified CV_8UC1 images of one size; partner1 empty = binocular.
  // shift1: partner 1's offset per unit disparity (rectify.h). rois: the rectangles of the
  // reference to compute (empty = the whole image). disparity: CV_32FC1, kInvalidDisparity where
  // rejected or not computed; reused between calls. Throws InputError naming the image at fault.
  void Compute(const cv::Mat& ref, const cv::Mat& partner0, const cv::Mat& partner1,
               const Eigen::Vector2d& shift1, const std::vector<cv::Rect>& rois,
               cv::Mat* disparity);

  const StereoOptions& options() const { return options_; }
  const StereoStats& stats() const { return stats_; }
  // Per-pixel confidence of the last Compute() (CV_32FC1, the image's size; higher = more
  // trusted, 0 where no disparity): fast mode, the best score's margin over the best other peak;
  // quality mode, the relative margin of the second-best aggregated cost over the best. For
  // error-against-density curves (tp_eval_stereo).
  const cv::Mat& confidence() const { return confidence_; }
  // Bytes held in the matcher's work buffers (for the memory report).
  size_t buffer_bytes() const;

 private:
  struct PairImage;  // one partner at one 1/8-pixel phase, padded, with window sums
  void Prepare(const cv::Mat& ref, const cv::Mat& p0, const cv::Mat& p1,
               const Eigen::Vector2d& shift1);
  void ComputeRect(const cv::Rect& rect, cv::Mat* disparity);  // any partner-1 shift (phases)
  void ComputeRectLines(const cv::Rect& rect,
                        cv::Mat* disparity);                  // binocular or shift1 = (0, +-1)
  void SemiGlobal(const cv::Rect& rect, cv::Mat* disparity);  // quality: aggregate, select
  void SizeRectBuffers(int width, int height, int num_disparities, bool quality);
  float MinTextureVariance() const;
  template <typename SecondFn>
  bool AcceptFastMatch(float best, int bd, SecondFn second, int right_arg);

  StereoOptions options_;
  StereoStats stats_;
  int num_pairs_ = 1;
  int pad_ = 0;
  cv::Size size_;
  // Reference, padded, and its window sums.
  cv::Mat ref_pad_, ref_sum_, ref_sqsum_, tex_sum_, tex_sqsum_;
  // Partner images by (pair, phase); per pair and disparity: which image and integer offsets.
  std::vector<cv::Mat> phase_img_[2], phase_sum_[2], phase_sqsum_[2];
  std::vector<int> d_phase_[2], d_ox_[2], d_oy_[2];
  std::vector<int> phase_key_[2];
  cv::Mat shift_tmp_;
  // Line path (binocular, or partner 1 stepping one row per disparity): see Prepare().
  bool use_lines_ = false;
  int line_sign_ = 0;
  // line*_var_: nw * window sum of squares - sum^2 per partner pixel.
  cv::Mat line0_, line0_sum_, line0_var_, line1_, line1_sum_, line1_var_, line_tmp_;
  // Row work buffers.
  std::vector<int32_t> colsum_;   // [pair][d][x]
  std::vector<float> score_row_;  // [d][x] mean score
  std::vector<float> pair1_row_;  // [x] partner 1's score at one d
  std::vector<int32_t> box_;      // window sums and their doubling scratch
  std::vector<float> best_, second_;
  std::vector<int32_t> best_arg_;
  std::vector<float> right_best_;  // per x, best score seen from partner 0's side
  std::vector<int32_t> right_arg_;
  std::vector<uint32_t> right_min_;  // quality mode: right view's (cost << 10 | d)
  // Quality mode: cost volume and aggregated volume [y][x][d], and path buffers.
  std::vector<uint16_t> cost_vol_;
  std::vector<uint16_t> agg_vol_;
  std::vector<uint16_t> path_prev_[4], path_cur_[4];
  std::vector<uint8_t> texture_ok_;  // [y][x] over the current rect
  cv::Mat raw_disp_;
  cv::Mat confidence_;
  double noise_sigma_ = 0;
  std::vector<int32_t> speckle_label_, speckle_stack_;
  std::vector<float> median_scratch_;
};

}  // namespace tp::acq
