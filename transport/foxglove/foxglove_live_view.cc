#include "transport/foxglove/foxglove_live_view.h"

#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "transport/ros2/ros2_types.h"

namespace tp::transport::foxglove {
namespace {

// A generic JSON schema: Foxglove shows the object's fields in Raw Messages and plots numbers.
constexpr const char* kStatusJsonSchema =
    R"js({"title":"tp.StationStatus","description":"The station's status (free-form object)",)js"
    R"js("type":"object"})js";

FoxgloveChannel Ros2Channel(const std::string& topic, const std::string& ros_type,
                            bool latched = false) {
  FoxgloveChannel c;
  c.topic = topic;
  c.encoding = "cdr";
  c.schema_name = ros_type;
  c.schema = ros2::Ros2MsgSchema(ros_type);
  c.schema_encoding = "ros2msg";
  c.latched = latched;
  return c;
}

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

void FillSequence(dds_sequence_uint8* seq, const void* data, size_t n) {
  seq->_buffer = static_cast<uint8_t*>(dds_alloc(n > 0 ? n : 1));
  seq->_length = seq->_maximum = static_cast<uint32_t>(n);
  seq->_release = true;
  if (n > 0) std::memcpy(seq->_buffer, data, n);
}

}  // namespace

int64_t StampOrNow(int64_t stamp_ns) { return stamp_ns != 0 ? stamp_ns : acq::WallClockNs(); }

void LiveViewOptions::Check() const {
  server.Check();
  TP_THROW_UNLESS(jpeg_quality >= 1 && jpeg_quality <= 100,
                  "LiveViewOptions.jpeg_quality " << jpeg_quality << ": must lie in 1..100");
}

FoxgloveLiveView::FoxgloveLiveView(const LiveViewOptions& options)
    : options_((options.Check(), options)), server_(options.server) {
  auto add = [&](const FoxgloveChannel& c) {
    const uint32_t id = server_.AddChannel(c);
    channels_[c.topic] = id;
    return id;
  };
  points_ = add(Ros2Channel(ros2::kScenePointsTopic, "sensor_msgs/msg/PointCloud2"));
  background_ = add(Ros2Channel(ros2::kSceneBackgroundTopic, "sensor_msgs/msg/PointCloud2", true));
  tf_ = add(Ros2Channel(ros2::kTfTopic, "tf2_msgs/msg/TFMessage"));
  tf_static_ = add(Ros2Channel(ros2::kTfStaticTopic, "tf2_msgs/msg/TFMessage", true));
  overlay_ = add(Ros2Channel(ros2::kOverlayTopic, "sensor_msgs/msg/CompressedImage"));
  wrench_ = add(Ros2Channel(ros2::kWrenchTopic, "geometry_msgs/msg/WrenchStamped"));
  FoxgloveChannel status;
  status.topic = kStatusTopic;
  status.encoding = "json";
  status.schema_name = kStatusSchemaName;
  status.schema = kStatusJsonSchema;
  status.schema_encoding = "jsonschema";
  status_ = add(status);
}

uint32_t FoxgloveLiveView::channel(const std::string& topic) const {
  const auto it = channels_.find(topic);
  TP_THROW_UNLESS(it != channels_.end(), "FoxgloveLiveView: no channel '" << topic << "'");
  return it->second;
}

bool FoxgloveLiveView::Wanted(uint32_t channel) {
  if (server_.HasSubscribers(channel)) return true;
  ++stats_.skipped;
  return false;
}

void FoxgloveLiveView::Send(uint32_t channel, int64_t stamp_ns, std::vector<uint8_t> payload) {
  server_.Publish(channel, static_cast<uint64_t>(stamp_ns),
                  std::make_shared<const std::vector<uint8_t>>(std::move(payload)));
}

bool FoxgloveLiveView::PublishRegion(const acq::PointRegion& region, int64_t stamp_ns,
                                     bool background) {
  const uint32_t ch = background ? background_ : points_;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!background && !Wanted(ch)) return false;  // the background is latched: always kept
  const int64_t stamp = stamp_ns != 0 ? stamp_ns : StampOrNow(region.capture_wall_ns);
  ros2::CdrSample msg(&sensor_msgs_msg_dds__PointCloud2__desc);
  const ros2::CloudReport r = ros2::RegionToPointCloud2(region, stamp, &msg);
  if (r.points_out == 0) {
    ++stats_.empty_regions;
    return false;
  }
  Send(ch, stamp, ros2::SerializeCdr(msg.get(), msg.desc()));
  ++(background ? stats_.backgrounds : stats_.clouds);
  return true;
}

bool FoxgloveLiveView::PublishTransforms(const std::vector<ros2::FrameTransform>& transforms,
                                         int64_t stamp_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  const int64_t stamp = StampOrNow(stamp_ns);
  ros2::CdrSample msg(&tf2_msgs_msg_dds__TFMessage__desc);
  ros2::ToTfMessage(transforms, stamp, &msg);  // validates even with no subscriber
  if (!Wanted(tf_)) return false;
  Send(tf_, stamp, ros2::SerializeCdr(msg.get(), msg.desc()));
  ++stats_.tf;
  return true;
}

bool FoxgloveLiveView::PublishStaticTransforms(const std::vector<ros2::FrameTransform>& transforms,
                                               int64_t stamp_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  const int64_t stamp = StampOrNow(stamp_ns);
  {
    ros2::CdrSample check(&tf2_msgs_msg_dds__TFMessage__desc);
    ros2::ToTfMessage(transforms, stamp, &check);  // throws before anything is kept
  }
  for (const ros2::FrameTransform& t : transforms) static_[t.child] = t;
  std::vector<ros2::FrameTransform> all;
  for (const auto& [child, t] : static_) all.push_back(t);
  ros2::CdrSample msg(&tf2_msgs_msg_dds__TFMessage__desc);
  ros2::ToTfMessage(all, stamp, &msg);
  Send(tf_static_, stamp, ros2::SerializeCdr(msg.get(), msg.desc()));
  ++stats_.tf_static;
  return true;
}

bool FoxgloveLiveView::PublishOverlay(const cv::Mat& image, const std::string& frame_id,
                                      int64_t stamp_ns) {
  TP_THROW_UNLESS(!frame_id.empty(), "FoxgloveLiveView::PublishOverlay: empty frame_id");
  TP_THROW_UNLESS(!image.empty(), "FoxgloveLiveView::PublishOverlay: empty image");
  TP_THROW_UNLESS(image.depth() == CV_8U &&
                      (image.channels() == 1 || image.channels() == 3 || image.channels() == 4),
                  "FoxgloveLiveView::PublishOverlay: image type "
                      << image.type() << " is not 8-bit grey, BGR or BGRA");
  std::lock_guard<std::mutex> lock(mutex_);
  if (!Wanted(overlay_)) return false;
  cv::Mat bgr = image;
  if (image.channels() == 4) cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  std::vector<uint8_t> jpeg;
  TP_THROW_UNLESS(
      cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality}),
      "FoxgloveLiveView::PublishOverlay: JPEG encoding of a " << image.cols << "x" << image.rows
                                                              << " image failed");
  const int64_t stamp = StampOrNow(stamp_ns);
  ros2::CdrSample msg(&sensor_msgs_msg_dds__CompressedImage__desc);
  auto* m = msg.as<sensor_msgs_msg_dds__CompressedImage_>();
  m->header.stamp = ros2::StampFromNs(stamp);
  m->header.frame_id = dds_string_dup(frame_id.c_str());
  // Foxglove's Image panel takes CompressedImage.format "jpeg" (or "png").
  m->format = dds_string_dup("jpeg");
  FillSequence(&m->data, jpeg.data(), jpeg.size());
  Send(overlay_, stamp, ros2::SerializeCdr(msg.get(), msg.desc()));
  ++stats_.images;
  return true;
}

bool FoxgloveLiveView::PublishWrench(const Eigen::Vector3d& force_n,
                                     const Eigen::Vector3d& torque_nm, const std::string& frame_id,
                                     int64_t stamp_ns) {
  TP_THROW_UNLESS(!frame_id.empty(), "FoxgloveLiveView::PublishWrench: empty frame_id");
  TP_THROW_UNLESS(Finite(force_n), "FoxgloveLiveView::PublishWrench: force " << force_n.transpose()
                                                                             << " N is not finite");
  TP_THROW_UNLESS(Finite(torque_nm), "FoxgloveLiveView::PublishWrench: torque "
                                         << torque_nm.transpose() << " N m is not finite");
  std::lock_guard<std::mutex> lock(mutex_);
  if (!Wanted(wrench_)) return false;
  const int64_t stamp = StampOrNow(stamp_ns);
  ros2::CdrSample msg(&geometry_msgs_msg_dds__WrenchStamped__desc);
  auto* m = msg.as<geometry_msgs_msg_dds__WrenchStamped_>();
  m->header.stamp = ros2::StampFromNs(stamp);
  m->header.frame_id = dds_string_dup(frame_id.c_str());
  m->wrench.force = {force_n.x(), force_n.y(), force_n.z()};
  m->wrench.torque = {torque_nm.x(), torque_nm.y(), torque_nm.z()};
  Send(wrench_, stamp, ros2::SerializeCdr(msg.get(), msg.desc()));
  ++stats_.wrenches;
  return true;
}

bool FoxgloveLiveView::PublishStatus(const Json& status, int64_t stamp_ns) {
  TP_THROW_UNLESS(status.is_object(), "FoxgloveLiveView::PublishStatus: status is a JSON "
                                          << status.type_name() << ", not an object");
  std::lock_guard<std::mutex> lock(mutex_);
  if (!Wanted(status_)) return false;
  const std::string text = DumpJson(status, -1);
  Send(status_, StampOrNow(stamp_ns), std::vector<uint8_t>(text.begin(), text.end()));
  ++stats_.statuses;
  return true;
}

LiveViewStats FoxgloveLiveView::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace tp::transport::foxglove
