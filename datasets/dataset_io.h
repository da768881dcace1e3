// The on-disk dataset format (documented in datasets/README.md) and its reader and writer.
//
//   <root>/dataset.yaml            name, fps, frame count, camera order, ground-truth flags,
//   objects <root>/rig.yaml                the rig (calib/rig.h) <root>/<cam>/timestamps.txt
//   "frame_index timestamp_s" per line, '#' comments <root>/<cam>/image/NNNNNN.png  8-bit colour
//   <root>/<cam>/depth/NNNNNN.pfm  optional: metric depth along the optical axis, 32-bit float PFM
//   <root>/<cam>/mask/NNNNNN.png   optional: 8-bit object ids (0 = none)
//   <root>/poses/<a_from_b>.txt    optional: "frame_index timestamp_s tx ty tz qx qy qz qw" per
//   line
//
// Errors are tp::InputError and name the file, and the camera and frame where one is at fault.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "datasets/frame.h"

namespace tp {

struct DatasetObject {
  int id = 0;        // value in the mask images, 1..255
  std::string name;  // e.g. "docking_station"
};

struct DatasetInfo {
  std::string name;
  double fps = 0;                    // nominal frame rate (> 0)
  int64_t num_frames = 0;            // frame sets in the dataset
  std::vector<std::string> cameras;  // camera order; every name is in the rig
  bool has_depth = false;
  bool has_masks = false;
  std::vector<DatasetObject> objects;     // mask labels
  std::vector<std::string> pose_streams;  // names of files under poses/
  std::string description;                // free text (what rendered it, with which seed)
};

// Portable Float Map (greyscale "Pf"), the format Middlebury uses for float disparity. Rows are
// stored bottom to top as the format specifies; little-endian (negative scale) on write.
void WritePfm(const std::string& path, const cv::Mat& image_32f);
cv::Mat ReadPfm(const std::string& path);
// The same from the file's bytes in memory; `name` stands for the path in messages.
cv::Mat ParsePfm(const std::string& data, const std::string& name);

// Pose stream text files.
void WritePoseStream(const std::string& path, const PoseStream& stream);
PoseStream ReadPoseStream(const std::string& path);
// The same from text; `name` stands for the path in messages (and gives the default stream name).
PoseStream ParsePoseStream(const std::string& text, const std::string& name);

// A camera's timestamps.txt ("frame_index timestamp_s" per line, indices 0, 1, 2, ...): the
// timestamps in frame order. Throws InputError naming `name` and the line at fault.
std::vector<double> ParseTimestamps(const std::string& text, const std::string& name);

// Writes a dataset frame by frame. Timestamps are appended and flushed per frame, so an interrupted
// recording leaves a readable prefix; dataset.yaml is rewritten by Close() with the final count.
class DatasetWriter {
 public:
  // Creates <root> (which must be empty or absent unless `overwrite`), writes rig.yaml.
  DatasetWriter(const std::string& root, const Rig& rig, DatasetInfo info, bool overwrite = false);
  ~DatasetWriter();  // calls Close() (errors there are printed, not thrown)

  // Writes every frame of the set. Throws InputError naming the camera and frame if an image's size
  // does not match its camera or the frame index is not the next one.
  void Write(const FrameSet& frames);
  void AddPose(const std::string& stream_name, const TimedPose& pose);
  void Close();

  const std::string& root() const { return root_; }
  int64_t frames_written() const { return info_.num_frames; }

 private:
  std::string root_;
  Rig rig_;
  DatasetInfo info_;
  std::map<std::string, std::ofstream> timestamps_;
  std::map<std::string, PoseStream> poses_;
  bool closed_ = false;
};

struct DatasetReadOptions {
  bool images = true;
  bool depth = false;  // read depth if the dataset has it
  bool masks = false;  // read masks if the dataset has it
  void Check() const;  // throws tp::InputError naming the field (every combination is valid today)
};

// Reads a dataset. The constructor validates dataset.yaml, the rig and the timestamps files.
class DatasetReader {
 public:
  explicit DatasetReader(const std::string& root);

  const DatasetInfo& info() const { return info_; }
  const Rig& rig() const { return rig_; }
  const std::string& root() const { return root_; }
  int64_t num_frames() const { return info_.num_frames; }
  // Timestamp of frame `index` of the first camera.
  double timestamp(int64_t index) const;

  // Reads frame set `index`. Throws InputError naming the file, camera and frame when a file is
  // missing or unreadable or its size does not match the camera.
  void Read(int64_t index, const DatasetReadOptions& options, FrameSet* out) const;
  PoseStream ReadPoses(const std::string& stream_name) const;

  std::string ImagePath(const std::string& camera, int64_t index) const;
  std::string DepthPath(const std::string& camera, int64_t index) const;
  std::string MaskPath(const std::string& camera, int64_t index) const;

 private:
  std::string root_;
  DatasetInfo info_;
  Rig rig_;
  std::map<std::string, std::vector<double>> timestamps_;  // per camera
};

DatasetInfo ReadDatasetInfo(const std::string& path);
// The same from text; `name` stands for the path in messages.
DatasetInfo ParseDatasetInfo(const std::string& text, const std::string& name);
void WriteDatasetInfo(const DatasetInfo& info, const std::string& path);

}  // namespace tp
