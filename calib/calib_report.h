// The calibration report of a rig on images of a scene (tp_calibrate report).
//
// Two measures, both computed from image content so that a wrong rig shows in pixels:
//  - Cross-epipolar error of feature matches (SIFT, Lowe ratio test and mutual best match, no
//  RANSAC): for each triple, the
//    reference image is matched with each partner image, both pairs are rectified with
//    cv::stereoRectify from the rig (intrinsics, distortion and the relative pose
//    partner_from_reference), and the residual perpendicular to the rectified baseline is measured:
//    |y_ref - y_partner| for a horizontal pair, |x_ref - x_partner| for a vertical one
//    (stereoRectify puts a vertical baseline along y). Statistics are robust (median, 90th
//    percentile) because a few false matches always remain. The Sampson distance of the same
//    matches to the rig's epipolar geometry (undistorted pixels) is reported too; per camera, the
//    matches of every pair that involves the camera are pooled.
//  - Depth reprojection (only where a reference rig and depth images are given, e.g. the synthetic
//    datasets whose rig.yaml is the ground truth): sampled pixels of each depth camera are
//    back-projected at their true depth and projected into every other camera, once with the rig
//    being reported and once with the reference rig; the distance between the two pixels is the
//    error of the reported rig at that camera. A rigid motion of the whole reported rig cancels
//    exactly.
#pragma once

#include <map>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/json.h"

namespace tp {

struct RobustStats {
  int count = 0;
  double median = 0, p90 = 0, mean = 0, max = 0;
  double within_2px = 0;  // share of values <= 2 px
};
// Of |values| (empty -> all zero).
RobustStats ComputeRobustStats(std::vector<double> values);

struct CalibReportOptions {
  int max_features = 4000;  // SIFT features per image
  double ratio = 0.8;       // Lowe ratio test
  int depth_stride = 8;     // depth reprojection: every n-th pixel in x and y
  double gate_px = 10;  // the gated statistics keep residuals <= gate_px (false matches removed)
  void Check() const;   // throws tp::InputError naming the field
};

struct PairReport {
  std::string triple, reference, partner;
  bool vertical = false;     // rectified along y (vertical baseline)
  int matches = 0;           // ratio-test, mutual matches (all frames)
  RobustStats rectified_px;  // |y_ref - y_partner| (|x..| for vertical pairs) after rectification
  RobustStats rectified_gated_px;        // the same, of residuals <= gate_px only
  RobustStats sampson_px;                // Sampson distance to the rig's epipolar geometry
  std::vector<double> rectified_values;  // raw, for pooling per camera
  std::vector<double> sampson_values;
};

struct CameraReport {
  std::string camera;
  RobustStats sampson_px;    // pooled over the pairs that involve the camera
  RobustStats rectified_px;  // likewise
  bool has_reprojection = false;
  RobustStats
      reprojection_px;  // depth reprojection from the other depth cameras (see header comment)
};

struct CalibrationReport {
  std::string rig_name;
  int frames = 0;
  bool has_reprojection = false;
  std::vector<PairReport> pairs;
  std::vector<CameraReport> cameras;  // in rig order
};

// One frame: camera name -> BGR or grey image, and optional camera name -> CV_32F depth (metres).
struct ReportFrame {
  std::map<std::string, cv::Mat> images;
  std::map<std::string, cv::Mat> depths;
};

// Matches and measures one pair; appends to *pair (fills matches and the raw value vectors).
void MeasurePair(const Rig& rig, CameraId reference, CameraId partner,
                 const cv::Mat& reference_image, const cv::Mat& partner_image,
                 const CalibReportOptions& options, PairReport* pair);

// The report of `rig` on `frames`. `reference_rig` (may be null) enables the depth reprojection for
// cameras present in both rigs. Throws InputError when an image's size differs from its camera's.
CalibrationReport BuildCalibrationReport(const Rig& rig, const std::vector<ReportFrame>& frames,
                                         const Rig* reference_rig,
                                         const CalibReportOptions& options);

std::string CalibrationReportToText(const CalibrationReport& report);
Json CalibrationReportToJson(const CalibrationReport& report);
// A bar chart (median and 90th percentile per pair and per camera), drawn with OpenCV.
cv::Mat DrawCalibrationReport(const CalibrationReport& report);

}  // namespace tp
