// Importer for Middlebury two-view stereo folders into the project's types.
//
// Two layouts are recognised:
//  - 2001 (LocalExpStereo copy): imL.png, imR.png, groundtruth.png (gray = disparity x scale,
//    0 = unknown), info.txt (line 1 scale, line 2 search bound), optional nonocc.png, all.png,
//    disc.png. groundtruth.png of Tsukuba is a palette PNG: it is decoded with the palette expanded
//    (OpenCV IMREAD_GRAYSCALE), never as raw indices.
//  - OpenCV samples copy of 2006: <name>L.jpg / <name>R.jpg / <name>GT.png, scale 1, no info.txt.
// Middlebury publishes no calibration for these scenes: the rig is two rectified cameras with the
// nominal focal length and baseline given in the options (depth = f * B / d).
#pragma once

#include <string>

#include "datasets/frame.h"

namespace tp {

struct MiddleburyOptions {
  double focal_px = 0;    // nominal focal length in pixels; 0 = image width
  double baseline_m = 1;  // nominal baseline; depth comes out in these units
  void Check() const;     // throws tp::InputError naming the field
};

struct MiddleburyPair {
  std::string name;            // folder name, e.g. "tsukuba"
  FrameSet views;              // two frames, cameras "left" (x_right = x_left - d) and "right"
  Rig rig;                     // two rectified cameras, right at +baseline along x
  cv::Mat gt_disparity;        // CV_32FC1, left view, pixels; NaN where unknown
  cv::Mat nonocc_mask;         // CV_8UC1 255 = not occluded; empty if the folder has none
  cv::Mat all_mask;            // CV_8UC1 255 = evaluated; empty if absent
  double disparity_scale = 1;  // gray level per pixel of disparity in the GT file
  int search_bound = 0;        // disparities lie in [0, search_bound - 1]; 0 if unknown

  // Valid GT range over known pixels.
  double MinDisparity() const;
  double MaxDisparity() const;
};

// Throws InputError naming the file at fault (missing, unreadable, sizes that differ, bad
// info.txt).
MiddleburyPair ImportMiddleburyTwoView(const std::string& folder,
                                       const MiddleburyOptions& options = {});

}  // namespace tp
