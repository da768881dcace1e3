// The station's live view in Foxglove (issue 18 part 5): a FoxgloveServer with one channel per
// stream, each message a ROS 2 type in CDR (the bytes ros2/ros2_types.h makes, schema = its
// ros2msg text), so Foxglove's 3D, Image, Plot and Raw Messages panels decode them as they do a
// ROS 2 live connection or an MCAP recording of ours:
//
//   topic                          type (schema, encoding)                  from
//   /tp/scene/points               sensor_msgs/msg/PointCloud2 (ros2msg)     PublishRegion
//   /tp/scene/background           sensor_msgs/msg/PointCloud2, latched      PublishRegion(bg)
//   /tf                            tf2_msgs/msg/TFMessage                    PublishTransforms
//   /tf_static                     tf2_msgs/msg/TFMessage, latched PublishStaticTransforms
//   /tp/overlay/image/compressed   sensor_msgs/msg/CompressedImage (JPEG)    PublishOverlay
//   /tp/contact_wrench             geometry_msgs/msg/WrenchStamped           PublishWrench
//   /tp/status                     tp.StationStatus (json, jsonschema)       PublishStatus
//
// Same layouts, frames and units as ros2/ros2_bridge.h (PointCloud2 x y z rgb float32, frames
// REP 103/105, N and N m, CLOCK_REALTIME stamps). The Message Data log time is the message's stamp
// (stamp_ns, or now when 0). Every Publish* first asks the server whether anyone subscribed and
// returns false without converting or encoding anything when nobody did (a station with no viewer
// pays one mutex per call); the JPEG encoding of the overlay is the only heavy step.
// Thread-safe (one mutex around the conversions); never blocks on a socket (FoxgloveServer). Not
// for the real-time haptic thread: call it from the station's display/status threads.
//
// The station (local_station --foxglove PORT):
//   foxglove::LiveViewOptions lv;  lv.server.port = port;   // 127.0.0.1 unless lv.server.address
//   foxglove::FoxgloveLiveView view(lv);
//   view.PublishStaticTransforms({{"world", "cam_0", world_from_cam0}, ...});
//   view.PublishRegion(region);                 // each received region (RegionSubscriber)
//   view.PublishTransforms({{"world", "robot", world_from_robot}, ...});
//   view.PublishWrench(force_n, torque_nm, "tool");
//   view.PublishOverlay(overlay_bgr, "hmd");
//   view.PublishStatus(status_json);            // any JSON object, e.g. the status line's fields
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "acquisition/point_region.h"
#include "core/json.h"
#include "transport/foxglove/foxglove_server.h"
#include "transport/ros2/ros2_bridge.h"

namespace tp::transport::foxglove {

inline constexpr const char* kStatusTopic = "/tp/status";
inline constexpr const char* kStatusSchemaName = "tp.StationStatus";

struct LiveViewOptions {
  FoxgloveServerOptions server;  // port 8765, 127.0.0.1 by default
  int jpeg_quality = 90;         // overlay JPEG quality, 1..100
  // Throws tp::InputError naming the field.
  void Check() const;
};

struct LiveViewStats {
  int64_t clouds = 0, backgrounds = 0, tf = 0, tf_static = 0, images = 0, wrenches = 0,
          statuses = 0;       // messages handed to the server (someone subscribed)
  int64_t skipped = 0;        // Publish* calls with no subscriber: nothing encoded
  int64_t empty_regions = 0;  // regions with no finite point: not sent
};

class FoxgloveLiveView {
 public:
  // Starts the server and advertises the channels above. Throws as FoxgloveServer.
  explicit FoxgloveLiveView(const LiveViewOptions& options = {});

  int port() const { return server_.port(); }
  FoxgloveServer& server() { return server_; }

  // PointCloud2 of the region on /tp/scene/points (or /tp/scene/background); frame_id = the
  // region's. Throws tp::InputError as ros2::RegionToPointCloud2 (empty frame id, colour count).
  bool PublishRegion(const acq::PointRegion& region, int64_t stamp_ns = 0, bool background = false);
  // /tf. Throws tp::InputError as ros2::ToTransformStamped (empty or equal frames, non-finite).
  bool PublishTransforms(const std::vector<ros2::FrameTransform>& transforms, int64_t stamp_ns = 0);
  // Adds (or replaces, by child frame) static transforms; the whole set goes on /tf_static, latched
  // (a viewer that subscribes later gets it). Always kept, even with no subscriber.
  bool PublishStaticTransforms(const std::vector<ros2::FrameTransform>& transforms,
                               int64_t stamp_ns = 0);
  // The overlay (8-bit BGR, grey or BGRA) as JPEG. Throws tp::InputError when the image is empty
  // or not 8-bit, or frame_id is empty.
  bool PublishOverlay(const cv::Mat& image, const std::string& frame_id, int64_t stamp_ns = 0);
  // Contact force (N) and torque (N m) in frame_id. Throws tp::InputError when frame_id is empty or
  // a component is not finite.
  bool PublishWrench(const Eigen::Vector3d& force_n, const Eigen::Vector3d& torque_nm,
                     const std::string& frame_id, int64_t stamp_ns = 0);
  // A JSON object on /tp/status (encoding json). Throws tp::InputError when it is not an object.
  bool PublishStatus(const Json& status, int64_t stamp_ns = 0);

  LiveViewStats stats() const;
  uint32_t channel(const std::string& topic) const;  // its id; throws tp::InputError when unknown

 private:
  bool Wanted(uint32_t channel);  // counts a skip; call with mutex_ held
  void Send(uint32_t channel, int64_t stamp_ns, std::vector<uint8_t> payload);

  LiveViewOptions options_;
  FoxgloveServer server_;
  std::map<std::string, uint32_t> channels_;
  uint32_t points_ = 0, background_ = 0, tf_ = 0, tf_static_ = 0, overlay_ = 0, wrench_ = 0,
           status_ = 0;
  mutable std::mutex mutex_;
  LiveViewStats stats_;
  std::map<std::string, ros2::FrameTransform> static_;  // by child frame
};

// The Message Data log time of a stamp: stamp_ns, or CLOCK_REALTIME now when 0.
int64_t StampOrNow(int64_t stamp_ns);

}  // namespace tp::transport::foxglove
