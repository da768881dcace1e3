// ROS 2 wire-compatible topics (issue 18): what a ROS 2 machine on the same DDS domain sees with no
// bridge (`ros2 topic echo`, RViz), published beside our own topics from the same participant.
//
//   ROS 2 topic (DDS: "rt/" + name without '/')   type                         QoS
//   /tp/scene/points        one message per region  sensor_msgs/PointCloud2      reliable,
//   volatile, keep-last 8 /tp/scene/background    one per triple          sensor_msgs/PointCloud2
//   reliable, transient-local, keep-last 16 /tf_static              world->cam_i (+ others)
//   tf2_msgs/TFMessage           reliable, transient-local, keep-last 1 /tf robot, tool, hmd, ...
//   tf2_msgs/TFMessage           reliable, volatile, keep-last 100 /tp/<cam_i>/camera_info one per
//   rig camera      sensor_msgs/CameraInfo       reliable, transient-local, keep-last 1
//   /tp/contact_wrench      the station's force     geometry_msgs/WrenchStamped  reliable,
//   volatile, keep-last 10 /tp/overlay/image/compressed  the overlay sensor_msgs/CompressedImage
//   reliable, volatile, keep-last 2
//
// Reliable writers match both reliable and best-effort ROS 2 readers (RViz defaults to reliable);
// /tf_static is one TFMessage holding every static transform, as tf2's static broadcaster sends it,
// so a late joiner's keep-last-1 cache has them all. Every write waits at most kMaxBlockingS and is
// then dropped and counted (stats().write_timeouts).
//
// Frames and units (REP 103, REP 105; docs/ARCHITECTURE.md): metres, newtons, newton-metres,
// seconds; `world` is the remote rig's fixed frame; `cam_i` (the rig camera's name) is an optical
// frame (x right, y down, z forward), which is what CameraInfo's K and P assume; a transform on
// /tf(_static) with parent P and child C is P_from_C (the child's pose in the parent).
// Stamps: builtin_interfaces/Time from CLOCK_REALTIME ns (acq::WallClockNs, ROS 2's system time);
// a region's stamp is its capture_wall_ns, or the time of publishing when that is 0.
//
// PointCloud2 layout (what RViz's and PCL's PointXYZRGB readers expect): height 1, width n,
// fields x, y, z (FLOAT32, offsets 0, 4, 8) and rgb (FLOAT32 at 12, the bits of the uint32
// 0x00RRGGBB), point_step 16, row_step 16 n, little-endian, is_dense true (non-finite points are
// dropped and counted, never sent).
//
// Partition: ROS 2 uses none; Ros2Options::partition "" (the default) is what a ROS 2 machine sees.
// Tests set their own so concurrent runs never mix. Thread-safe; the participant must outlive it.
#pragma once

#include <dds/dds.h>

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "acquisition/point_region.h"
#include "calib/rig.h"
#include "calib/rigid_transform.h"
#include "transport/dds_participant.h"
#include "transport/ros2/ros2_types.h"

namespace tp::transport::ros2 {

inline constexpr const char* kScenePointsTopic = "/tp/scene/points";
inline constexpr const char* kSceneBackgroundTopic = "/tp/scene/background";
inline constexpr const char* kTfTopic = "/tf";
inline constexpr const char* kTfStaticTopic = "/tf_static";
inline constexpr const char* kWrenchTopic = "/tp/contact_wrench";
inline constexpr const char* kOverlayTopic = "/tp/overlay/image/compressed";
inline constexpr const char* kWorldFrame = "world";
// "/tp/<camera>/camera_info".
std::string CameraInfoTopic(const std::string& camera_name);

struct Ros2Options {
  std::string partition;  // "" = no partition, as ROS 2 (a test gives its own)
  int jpeg_quality = 90;  // overlay JPEG quality, 1..100
  // Throws tp::InputError naming the field.
  void Check() const;
};

struct Ros2Stats {
  int64_t clouds_written = 0;            // /tp/scene/points messages
  int64_t backgrounds_written = 0;       // /tp/scene/background messages
  int64_t regions_skipped_empty = 0;     // regions with no point left (none, or all non-finite)
  int64_t regions_rejected = 0;          // bad regions (empty frame id, colour count): not sent
  int64_t points_dropped_nonfinite = 0;  // NaN/inf points left out of the messages sent
  int64_t camera_infos_written = 0;
  int64_t tf_static_written = 0;
  int64_t tf_written = 0;
  int64_t wrenches_written = 0;
  int64_t images_written = 0;
  int64_t write_timeouts = 0;    // writes dropped after kMaxBlockingS
  int64_t cloud_data_bytes = 0;  // PointCloud2 data bytes written (16 per point)
  std::string last_error;        // of the latest rejected region
};

// builtin_interfaces/Time of `ns` (CLOCK_REALTIME ns since the epoch). Throws tp::InputError when
// ns is negative or beyond 2^31 s.
builtin_interfaces_msg_dds__Time_ StampFromNs(int64_t ns);

// The float whose bits are the uint32 0x00RRGGBB (RViz's and PCL's packed "rgb").
float PackRgb(const acq::Rgb8& c);

struct CloudReport {
  int points_in = 0;
  int points_out = 0;         // finite points written into the message
  int dropped_nonfinite = 0;  // points_in - points_out
};

// PointCloud2 of `region` (frame_id = region.frame_id) into `msg` (a CdrSample of
// sensor_msgs/msg/PointCloud2; old contents replaced). stamp_ns as StampFromNs. Non-finite points
// are left out and counted. Throws tp::InputError naming the region (source, id, frame) when its
// frame_id is empty or colours and points differ in number. A region with no finite point gives a
// message of width 0 (points_out == 0); Ros2Publisher skips those.
CloudReport RegionToPointCloud2(const acq::PointRegion& region, int64_t stamp_ns, CdrSample* msg);

// CameraInfo of a rig camera (plumb_bob, D = k1 k2 p1 p2 k3, R = I, P = [K | 0]); frame_id = name.
// Throws tp::InputError when the camera's name is empty.
void CameraToCameraInfo(const RigCamera& camera, int64_t stamp_ns, CdrSample* msg);

// One transform of a TFMessage: parent_from_child, stamped.
struct FrameTransform {
  std::string parent = kWorldFrame;
  std::string child;
  Rigid3d parent_from_child;
};
// Fills `out` (its strings allocated with dds_string_dup; freed with the message). Throws
// tp::InputError naming the frames when a frame id is empty, parent == child, or a number is not
// finite.
void ToTransformStamped(const FrameTransform& t, int64_t stamp_ns,
                        geometry_msgs_msg_dds__TransformStamped_* out);
// A TFMessage of `transforms` into `msg` (a CdrSample of tf2_msgs/msg/TFMessage).
void ToTfMessage(const std::vector<FrameTransform>& transforms, int64_t stamp_ns, CdrSample* msg);

class Ros2Publisher : public acq::RegionSink {
 public:
  Ros2Publisher(DdsParticipant& participant, const Ros2Options& options = {});
  ~Ros2Publisher() override;
  Ros2Publisher(const Ros2Publisher&) = delete;
  Ros2Publisher& operator=(const Ros2Publisher&) = delete;

  // --- the acquisition node (acq::RegionSink; never throws for a bad region: counts it) ---
  // world->camera on /tf_static (merged with PublishStaticTransforms') and CameraInfo per camera.
  void PublishRig(const Rig& rig) override;
  void PublishBackground(const acq::PointRegion& background) override;
  // One PointCloud2 per region on /tp/scene/points (removals have no ROS 2 form: a viewer keeps
  // the latest message per region source, or decays them).
  void PublishRegions(const acq::RegionFrame& frame) override;
  // Re-sends the CameraInfo of the last rig, at most once per second (for volatile late readers).
  void PublishStatus(const acq::NodeStatus& status) override;
  int64_t drops() const override;

  // --- the station ---
  // Adds (or replaces, by child frame) static transforms and re-sends the whole /tf_static set.
  void PublishStaticTransforms(const std::vector<FrameTransform>& transforms, int64_t stamp_ns = 0);
  // Dynamic transforms (robot, tool, hmd) on /tf. Throws tp::InputError (see ToTransformStamped).
  void PublishTransforms(const std::vector<FrameTransform>& transforms, int64_t stamp_ns = 0);
  // The contact force (N) and torque (N m) in `frame_id` (e.g. "tool"). Throws tp::InputError
  // naming the field when frame_id is empty or a component is not finite.
  void PublishWrench(const Eigen::Vector3d& force_n, const Eigen::Vector3d& torque_nm,
                     const std::string& frame_id, int64_t stamp_ns = 0);
  // The overlay as JPEG (OpenCV imencode; 8-bit BGR, grey or BGRA -> BGR). Throws tp::InputError
  // when the image is empty, not 8-bit, or frame_id is empty.
  void PublishOverlay(const cv::Mat& image, const std::string& frame_id, int64_t stamp_ns = 0);

  Ros2Stats stats() const;

 private:
  // dds_write of a generated sample; false (counted) on a timeout. Call with mutex_ held.
  bool Write(dds_entity_t writer, const void* sample, const dds_topic_descriptor_t* desc);
  void PublishCloud(dds_entity_t writer, const acq::PointRegion& region, bool background);
  void WriteStaticLocked(int64_t stamp_ns);
  void WriteCameraInfosLocked(int64_t stamp_ns);
  dds_entity_t Writer(const std::string& ros_topic, const dds_topic_descriptor_t* desc,
                      bool transient_local, int depth);

  DdsParticipant& participant_;
  Ros2Options options_;
  mutable std::mutex mutex_;
  Ros2Stats stats_;
  dds_entity_t publisher_ = 0;
  dds_entity_t points_writer_ = 0, background_writer_ = 0, tf_writer_ = 0, tf_static_writer_ = 0,
               wrench_writer_ = 0, overlay_writer_ = 0;
  std::map<std::string, dds_entity_t> camera_info_writers_;  // by camera name
  std::map<std::string, FrameTransform> static_;             // by child frame
  std::vector<RigCamera> cameras_;                           // of the last rig
  int64_t last_camera_info_ns_ = 0;
};

// A reader of one ROS 2 topic that takes the serialised samples (encapsulation header + CDR, as
// they travelled), for recorders and for tests against independent decoders.
class RawCdrReader {
 public:
  // Throws tp::InputError for a bad topic or unknown type, DdsError for DDS failures.
  RawCdrReader(DdsParticipant& participant, const std::string& ros_topic,
               const std::string& ros_type, const std::string& partition = "",
               bool transient_local = false, int depth = 100);
  ~RawCdrReader();
  RawCdrReader(const RawCdrReader&) = delete;
  RawCdrReader& operator=(const RawCdrReader&) = delete;
  // Waits up to timeout_s for data, then takes everything; appends each sample's bytes to `out`.
  // Returns how many were taken.
  int Take(double timeout_s, std::vector<std::vector<uint8_t>>* out);
  int matched_writers() const;
  const Ros2TypeInfo& type() const { return *type_; }

 private:
  const Ros2TypeInfo* type_;
  dds_entity_t subscriber_ = 0, reader_ = 0, waitset_ = 0, condition_ = 0;
};

}  // namespace tp::transport::ros2
