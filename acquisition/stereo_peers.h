// OpenCV's block matcher and semi-global matcher as the peers of our trinocular matcher, with one
// set of settings shared by the evaluation tool, the benchmark and the tests, and the Middlebury
// scoring both sides are measured with (the same pixels counted, missing pixels reported).
#pragma once

#include <cstdint>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <vector>

namespace tp::acq {

// OpenCV needs a multiple of 16 disparities; every method is given this rounded range.
inline int RoundUpToMultipleOf16(int n) { return (n + 15) / 16 * 16; }

// StereoBM with a `window` x `window` SAD window over [min_disparity, min_disparity + ndisp), with
// OpenCV's defaults otherwise (no left-right check, no speckle filter): the peer "as today".
cv::Ptr<cv::StereoBM> MakePeerStereoBm(int min_disparity, int ndisp, int window);

// StereoBM on the same terms as our fast mode: the same window, its left-right check
// (disp12MaxDiff 1 px, as ours), uniqueness ratio kPeerBmUniqueness and its speckle filter (window
// kPeerBmSpeckleWindow, range 2 px). The two constants were chosen by a sweep on Tsukuba and Venus
// only (README, stereo results), the same discipline as our own parameters.
constexpr int kPeerBmUniqueness = 10;
constexpr int kPeerBmSpeckleWindow = 100;
cv::Ptr<cv::StereoBM> MakePeerStereoBmChecked(int min_disparity, int ndisp, int window,
                                              int uniqueness = kPeerBmUniqueness,
                                              int speckle_window = kPeerBmSpeckleWindow);

// StereoSGBM, 5x5 blocks, OpenCV's documented P1 = 8 bs^2, P2 = 32 bs^2 (one channel), uniqueness
// 10, speckle window 100 / range 2, left-right check 1 px; mode MODE_SGBM (5 paths) or MODE_HH
// (8 paths, as our quality mode).
cv::Ptr<cv::StereoSGBM> MakePeerStereoSgbm(int min_disparity, int ndisp,
                                           int mode = cv::StereoSGBM::MODE_SGBM);

// OpenCV's 16x fixed-point disparity to ours: float pixels, kInvalidDisparity (-1) where OpenCV
// gives less than min_disparity (its "no match" value is min_disparity - 1, times 16).
cv::Mat PeerDisparityToFloat(const cv::Mat& d16, int min_disparity);

// Disparity errors against an 8-bit ground truth scaled by `gt_scale` (Middlebury 2001: value / 8
// or / 16 = disparity; 0 = unknown), inside `mask` == 255 when the mask is given.
struct DisparityScore {
  int64_t known = 0;           // pixels with ground truth inside the mask
  int64_t estimated = 0;       // of those, pixels the method gave a disparity for
  int64_t bad1 = 0, bad2 = 0;  // of the estimated, off by more than 1 / 2 px

  double Density() const { return known ? static_cast<double>(estimated) / known : 0.0; }
  // Percent of the estimated pixels off by more than 2 px (the pixels the method chose to give).
  double Bad2OfEstimated() const { return estimated ? 100.0 * bad2 / estimated : 0.0; }
  double Bad1OfEstimated() const { return estimated ? 100.0 * bad1 / estimated : 0.0; }
  // Percent of all known pixels that are off by more than 2 px or missing (the field's first
  // measure: a method cannot improve it by leaving hard pixels out).
  double Bad2MissingBad() const { return known ? 100.0 * (bad2 + known - estimated) / known : 0.0; }
  double Bad1MissingBad() const { return known ? 100.0 * (bad1 + known - estimated) / known : 0.0; }
};

// `disp` is CV_32FC1 (negative = none), `gt` CV_8UC1 of the same size, `mask` empty or CV_8UC1.
// Throws if the sizes or types differ or gt_scale is not positive.
DisparityScore ScoreDisparity(const cv::Mat& disp, const cv::Mat& gt, double gt_scale,
                              const cv::Mat& mask);

// The same hole filling for every method, for a dense comparison (as the Middlebury v3 evaluation
// fills sparse submissions): each missing pixel takes the nearest valid disparity to its left and
// to its right on its own scanline, and of the two the LOWER one (the background: a hole next to an
// occlusion or an object's edge belongs to the farther surface). Where only one side has a valid
// pixel, that one; a row without any valid pixel becomes 0 (the smallest disparity). The result is
// dense (no kInvalidDisparity left), so its score's density is 1 and both bad-pixel rates agree.
cv::Mat FillHolesBackground(const cv::Mat& disp);

// Error against density for a method with a per-pixel confidence (higher = more trusted): the
// evaluated pixels the method estimated, sorted by decreasing confidence; point k gives, for the
// `steps` prefixes of equal size, the density (prefix / known pixels) and the bad-2.0 (% of the
// prefix off by more than 2 px). Ties keep image order. `confidence` is CV_32FC1 of disp's size.
struct CurvePoint {
  double density = 0;
  double bad2 = 0;
};
std::vector<CurvePoint> ErrorDensityCurve(const cv::Mat& disp, const cv::Mat& confidence,
                                          const cv::Mat& gt, double gt_scale, const cv::Mat& mask,
                                          int steps);

}  // namespace tp::acq
