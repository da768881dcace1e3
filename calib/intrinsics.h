// Intrinsic calibration from chessboard images (OpenCV), and stereo extrinsics from synchronized
// pairs.
//
// Corners: cv::findChessboardCorners (adaptive threshold + normalisation) refined by cornerSubPix.
// Calibration: cv::calibrateCamera (k1 k2 p1 p2 k3) on all views with a board, then automatic
// rejection: a view whose RMS reprojection error exceeds max(max_view_rms_px, outlier_factor x the
// median view RMS) is dropped and the calibration repeated, until none is dropped or min_views
// would be crossed.
#pragma once

#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

#include "calib/camera.h"
#include "calib/rigid_transform.h"

namespace tp {

struct ChessboardOptions {
  cv::Size inner_corners{9, 6};   // inner corners per row and column
  double square_m = 0.025;        // side of a square, metres
  bool fix_aspect_ratio = false;  // CALIB_FIX_ASPECT_RATIO (fx = fy)
  bool fix_k3 = false;            // CALIB_FIX_K3
  double max_view_rms_px =
      1.0;  // a view above this (and above outlier_factor x median) is rejected
  double outlier_factor = 3.0;
  int min_views = 4;   // never calibrate with fewer views
  void Check() const;  // throws tp::InputError naming the field
};

struct ChessboardView {
  std::string image;
  bool board_found = false;
  bool used = false;            // in the final calibration
  std::string rejected_reason;  // why not used
  double rms_px = 0;            // reprojection RMS of this view in the final (or last) calibration
  std::vector<cv::Point2f> corners;
  Rigid3d cam_from_board;  // valid when used
};

struct IntrinsicsResult {
  PinholeCamera camera;
  double rms_px = 0;  // overall RMS reprojection error of the used views
  std::vector<ChessboardView> views;
  int views_used = 0;
  std::vector<double> std_dev;  // std deviations of fx fy cx cy k1 k2 p1 p2 k3 (OpenCV's estimate)
};

// Throws InputError naming the image: unreadable, a size differing from the first image's, or no
// board found in any image (all are named); or fewer than min_views usable views.
IntrinsicsResult CalibrateIntrinsics(const std::vector<std::string>& images,
                                     const ChessboardOptions& options,
                                     const std::string& camera_name = "camera");

// Finds the board's inner corners (refined); false if not found. Throws InputError if unreadable.
bool FindChessboard(const std::string& image, const ChessboardOptions& options,
                    std::vector<cv::Point2f>* corners, cv::Size* image_size);

struct StereoResult {
  Rigid3d right_from_left;  // metres
  double rms_px = 0;        // stereo reprojection RMS over both cameras
  int pairs_used = 0;
  double rectified_epipolar_rms_px =
      0;  // |y_left - y_right| of matched corners after rectification
};

// Pairs left[i] / right[i]; pairs without the board in both images are skipped. Intrinsics are held
// fixed at `left` and `right` (calibrate each first). Throws InputError naming the images.
StereoResult CalibrateStereo(const std::vector<std::string>& left_images,
                             const std::vector<std::string>& right_images,
                             const PinholeCamera& left, const PinholeCamera& right,
                             const ChessboardOptions& options);

}  // namespace tp
