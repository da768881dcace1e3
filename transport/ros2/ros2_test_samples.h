// Sample ROS 2 messages for the tests of transport/ros2 (fixed seeds): the messages our publisher
// builds (PointCloud2 of a synthetic region with a NaN point, CameraInfo of a synthetic rig camera,
// TFMessage of robot/tool/hmd, WrenchStamped, CompressedImage of a JPEG) and the recording-only
// types (Image, Odometry, PoseWithCovarianceStamped) from JSON values.
#pragma once

#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/json.h"
#include "transport/ros2/ros2_bridge.h"
#include "transport/ros2/ros2_json.h"
#include "transport/ros2/ros2_types.h"
#include "transport/synthetic_regions.h"
#include "transport/synthetic_rig.h"

namespace tp::transport::ros2::samples {

inline constexpr int64_t kSampleStampNs = 1765000000123456789;  // 2025-12-06, a full 9-digit ns

struct Sample {
  std::string name;
  std::string type;  // ROS name
  std::shared_ptr<CdrSample> msg;
};

inline acq::PointRegion SampleRegion(int n = 50) {
  SyntheticRegionOptions o;
  o.num_points = n;
  o.seed = 7;
  acq::PointRegion r = MakeSyntheticRegion("t0", 3, 12, o);
  if (n > 4) r.points[4].y() = std::nanf("");  // one non-finite point (dropped, counted)
  r.capture_wall_ns = kSampleStampNs;
  return r;
}

inline std::vector<FrameTransform> SampleTransforms() {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<FrameTransform> out;
  for (const char* child : {"robot", "tool", "hmd"}) {
    const Eigen::Quaterniond q(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized());
    out.push_back({kWorldFrame, child, Rigid3d(q, Eigen::Vector3d(u(rng), u(rng), u(rng)))});
  }
  out[1].parent = "robot";  // tool in the robot's base frame
  return out;
}

inline cv::Mat SampleOverlay() {
  cv::Mat img(12, 16, CV_8UC3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) img.at<cv::Vec3b>(y, x) = cv::Vec3b(16 * x, 20 * y, 128);
  return img;
}

inline std::shared_ptr<CdrSample> FromJsonSample(const std::string& type, const Json& j) {
  auto s = std::make_shared<CdrSample>(FindRos2Type(type).desc);
  MessageFromJson(type, j, s->get());
  return s;
}

inline std::vector<Sample> MakeSamples() {
  std::vector<Sample> out;
  auto cloud = std::make_shared<CdrSample>(&sensor_msgs_msg_dds__PointCloud2__desc);
  RegionToPointCloud2(SampleRegion(), kSampleStampNs, cloud.get());
  out.push_back({"point_cloud", "sensor_msgs/msg/PointCloud2", cloud});

  const Rig rig = MakeSyntheticRig("sample_rig", {"t0"});
  auto info = std::make_shared<CdrSample>(&sensor_msgs_msg_dds__CameraInfo__desc);
  CameraToCameraInfo(rig.camera(CameraId{1}), kSampleStampNs, info.get());
  out.push_back({"camera_info", "sensor_msgs/msg/CameraInfo", info});

  auto tf = std::make_shared<CdrSample>(&tf2_msgs_msg_dds__TFMessage__desc);
  ToTfMessage(SampleTransforms(), kSampleStampNs, tf.get());
  out.push_back({"tf", "tf2_msgs/msg/TFMessage", tf});

  const Json wrench = {
      {"header", {{"stamp", {{"sec", 1765000000}, {"nanosec", 5}}}, {"frame_id", "tool"}}},
      {"wrench",
       {{"force", {{"x", 1.5}, {"y", -2.25}, {"z", 0.1}}},
        {"torque", {{"x", 0.0}, {"y", 1e-3}, {"z", -7.0}}}}}};
  out.push_back({"wrench", "geometry_msgs/msg/WrenchStamped",
                 FromJsonSample("geometry_msgs/msg/WrenchStamped", wrench)});

  std::vector<uint8_t> jpeg;
  cv::imencode(".jpg", SampleOverlay(), jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  std::string hex;
  for (uint8_t b : jpeg) {
    static const char* d = "0123456789abcdef";
    hex += d[b >> 4];
    hex += d[b & 15];
  }
  const Json overlay = {
      {"header", {{"stamp", {{"sec", 1765000000}, {"nanosec", 999999999}}}, {"frame_id", "hmd"}}},
      {"format", "bgr8; jpeg compressed bgr8"},
      {"data", hex}};
  out.push_back({"overlay", "sensor_msgs/msg/CompressedImage",
                 FromJsonSample("sensor_msgs/msg/CompressedImage", overlay)});

  // An odd-length string before a uint8 (the padding rclpy leaves uninitialised).
  const Json image = {{"header", {{"stamp", {{"sec", 0}, {"nanosec", 1}}}, {"frame_id", "cam"}}},
                      {"height", 2},
                      {"width", 2},
                      {"encoding", "mono8"},
                      {"is_bigendian", 0},
                      {"step", 2},
                      {"data", "0080ff10"}};
  out.push_back({"image", "sensor_msgs/msg/Image", FromJsonSample("sensor_msgs/msg/Image", image)});

  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-10, 10);
  auto cov = [&] {
    Json c = Json::array();
    for (int i = 0; i < 36; ++i) c.push_back(u(rng));
    return c;
  };
  auto vec = [&](const char* w) {
    Json v = {{"x", u(rng)}, {"y", u(rng)}, {"z", u(rng)}};
    if (w != nullptr) v["w"] = u(rng);
    return v;
  };
  const Json pose = {{"pose", {{"position", vec(nullptr)}, {"orientation", vec("w")}}},
                     {"covariance", cov()}};
  const Json header = {{"stamp", {{"sec", -3}, {"nanosec", 7}}}, {"frame_id", "odom"}};
  const Json odom = {
      {"header", header},
      {"child_frame_id", "base_link"},
      {"pose", pose},
      {"twist",
       {{"twist", {{"linear", vec(nullptr)}, {"angular", vec(nullptr)}}}, {"covariance", cov()}}}};
  out.push_back(
      {"odometry", "nav_msgs/msg/Odometry", FromJsonSample("nav_msgs/msg/Odometry", odom)});
  const Json amcl = {{"header", header}, {"pose", pose}};
  out.push_back({"pose_cov", "geometry_msgs/msg/PoseWithCovarianceStamped",
                 FromJsonSample("geometry_msgs/msg/PoseWithCovarianceStamped", amcl)});
  // An empty TFMessage and an empty-string header: zero-length sequences and strings.
  out.push_back({"tf_empty", "tf2_msgs/msg/TFMessage",
                 FromJsonSample("tf2_msgs/msg/TFMessage", {{"transforms", Json::array()}})});
  return out;
}

}  // namespace tp::transport::ros2::samples
