// Images from the cameras of a rig at one instant, with optional ground truth.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calib/rig.h"

namespace tp {

struct Frame {
  CameraId camera;          // index in the rig
  std::string camera_name;  // the rig camera's name
  int64_t frame_index = -1;
  double timestamp_s = 0;  // capture time, seconds (dataset clock or steady clock for live)
  cv::Mat image;           // CV_8UC3, BGR (OpenCV order), camera's width x height
  cv::Mat depth;  // CV_32FC1 metric depth along the optical axis (m), 0 = no surface; may be empty
  cv::Mat mask;   // CV_8UC1 object id per pixel (see DatasetInfo::objects), 0 = none; may be empty
};

struct FrameSet {
  int64_t index = -1;
  double timestamp_s = 0;
  std::vector<Frame> frames;  // in rig camera order

  // Nullptr if no frame of that camera is present.
  const Frame* Find(const std::string& camera_name) const {
    for (const Frame& f : frames)
      if (f.camera_name == camera_name) return &f;
    return nullptr;
  }
};

// A pose at a frame, e.g. hmd_from_fiducials for frame 12.
struct TimedPose {
  int64_t frame_index = -1;
  double timestamp_s = 0;
  Rigid3d pose;
};

// A named time series of poses; the name is the transform's `a_from_b`.
struct PoseStream {
  std::string name;
  std::vector<TimedPose> poses;
};

}  // namespace tp
