#include "transport/ros2/ros2_bridge.h"

#include <dds/ddsi/ddsi_serdata.h>

#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "transport/qos_profiles.h"

namespace tp::transport::ros2 {
namespace {

constexpr int kPointStep = 16;              // x y z rgb, float32 each
constexpr double kCameraInfoPeriodS = 1.0;  // re-send period of CameraInfo on PublishStatus

int64_t NowNs() { return static_cast<int64_t>(dds_time()); }
int64_t StampOrNow(int64_t ns) { return ns > 0 ? ns : NowNs(); }

template <class S>
void AllocSequence(S* seq, uint32_t n) {
  using E = std::remove_pointer_t<decltype(seq->_buffer)>;
  seq->_buffer = static_cast<E*>(dds_alloc(sizeof(E) * (n > 0 ? n : 1)));
  std::memset(seq->_buffer, 0, sizeof(E) * (n > 0 ? n : 1));
  seq->_maximum = seq->_length = n;
  seq->_release = true;
}

std::string RegionName(const acq::PointRegion& r) {
  return "region (source '" + r.source + "', id " + std::to_string(r.region_id) + ", frame " +
         std::to_string(r.frame_index) + ")";
}

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

std::string CameraInfoTopic(const std::string& camera_name) {
  return "/tp/" + camera_name + "/camera_info";
}

void Ros2Options::Check() const {
  TP_THROW_UNLESS(jpeg_quality >= 1 && jpeg_quality <= 100,
                  "ROS 2 option 'jpeg_quality' = " << jpeg_quality << ": must lie in [1, 100]");
  TP_THROW_UNLESS(partition.find_first_of("*?[]") == std::string::npos,
                  "ROS 2 option 'partition' = '" << partition << "': wildcards are not allowed");
}

builtin_interfaces_msg_dds__Time_ StampFromNs(int64_t ns) {
  TP_THROW_UNLESS(ns >= 0 && ns / 1000000000 <= INT32_MAX,
                  "ROS 2 stamp " << ns << " ns: outside [0, 2^31) s since the epoch");
  builtin_interfaces_msg_dds__Time_ t;
  t.sec = static_cast<int32_t>(ns / 1000000000);
  t.nanosec = static_cast<uint32_t>(ns % 1000000000);
  return t;
}

float PackRgb(const acq::Rgb8& c) {
  const uint32_t bits = static_cast<uint32_t>(c[0]) << 16 | static_cast<uint32_t>(c[1]) << 8 |
                        static_cast<uint32_t>(c[2]);
  float f;
  std::memcpy(&f, &bits, sizeof(f));
  return f;
}

CloudReport RegionToPointCloud2(const acq::PointRegion& region, int64_t stamp_ns, CdrSample* msg) {
  TP_THROW_UNLESS(msg->desc() == &sensor_msgs_msg_dds__PointCloud2__desc,
                  "RegionToPointCloud2: the message is a " << msg->desc()->m_typename);
  TP_THROW_UNLESS(!region.frame_id.empty(), RegionName(region) << ": empty frame_id");
  TP_THROW_UNLESS(region.colors.size() == region.points.size(),
                  RegionName(region) << ": " << region.points.size() << " points but "
                                     << region.colors.size() << " colours");
  const builtin_interfaces_msg_dds__Time_ stamp = StampFromNs(stamp_ns);
  msg->Clear();
  auto* m = msg->as<sensor_msgs_msg_dds__PointCloud2_>();
  CloudReport rep;
  rep.points_in = region.num_points();
  for (const Eigen::Vector3f& p : region.points) rep.points_out += p.allFinite() ? 1 : 0;
  rep.dropped_nonfinite = rep.points_in - rep.points_out;
  const uint32_t n = static_cast<uint32_t>(rep.points_out);

  m->header.stamp = stamp;
  m->header.frame_id = dds_string_dup(region.frame_id.c_str());
  m->height = 1;
  m->width = n;
  AllocSequence(&m->fields, 4);
  const char* names[4] = {"x", "y", "z", "rgb"};
  for (uint32_t i = 0; i < 4; ++i) {
    m->fields._buffer[i].name = dds_string_dup(names[i]);
    m->fields._buffer[i].offset = 4 * i;
    m->fields._buffer[i].datatype = sensor_msgs_msg_PointField_Constants_FLOAT32;
    m->fields._buffer[i].count = 1;
  }
  m->is_bigendian = false;
  m->point_step = kPointStep;
  m->row_step = kPointStep * n;
  AllocSequence(&m->data, kPointStep * n);
  uint8_t* out = m->data._buffer;
  for (int i = 0; i < rep.points_in; ++i) {
    const Eigen::Vector3f& p = region.points[i];
    if (!p.allFinite()) continue;
    const float v[4] = {p.x(), p.y(), p.z(), PackRgb(region.colors[i])};
    std::memcpy(out, v, sizeof(v));  // little-endian host (static_assert in ros2_types.cc)
    out += kPointStep;
  }
  m->is_dense = true;
  return rep;
}

void CameraToCameraInfo(const RigCamera& camera, int64_t stamp_ns, CdrSample* msg) {
  TP_THROW_UNLESS(msg->desc() == &sensor_msgs_msg_dds__CameraInfo__desc,
                  "CameraToCameraInfo: the message is a " << msg->desc()->m_typename);
  TP_THROW_UNLESS(!camera.name.empty(), "CameraInfo: a rig camera has an empty name");
  const builtin_interfaces_msg_dds__Time_ stamp = StampFromNs(stamp_ns);
  msg->Clear();
  auto* m = msg->as<sensor_msgs_msg_dds__CameraInfo_>();
  const PinholeCamera& c = camera.camera;
  m->header.stamp = stamp;
  m->header.frame_id = dds_string_dup(camera.name.c_str());
  m->height = static_cast<uint32_t>(c.height());
  m->width = static_cast<uint32_t>(c.width());
  m->distortion_model = dds_string_dup("plumb_bob");
  const std::array<double, 5> d = c.distortion().ToArray();
  AllocSequence(&m->d, 5);
  for (int i = 0; i < 5; ++i) m->d._buffer[i] = d[i];
  const Eigen::Matrix3d K = c.K();
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) {
      m->k[3 * r + col] = K(r, col);
      m->r[3 * r + col] = r == col ? 1.0 : 0.0;
      m->p[4 * r + col] = K(r, col);
    }
  // P = [K | 0] (monocular: no baseline term); m->p[3], [7], [11] stay 0.
  m->binning_x = 0;
  m->binning_y = 0;
  m->roi = {0, 0, 0, 0, false};
}

void ToTransformStamped(const FrameTransform& t, int64_t stamp_ns,
                        geometry_msgs_msg_dds__TransformStamped_* out) {
  TP_THROW_UNLESS(!t.parent.empty() && !t.child.empty(),
                  "transform '" << t.parent << "' -> '" << t.child << "': empty frame id");
  TP_THROW_UNLESS(t.parent != t.child, "transform '" << t.parent << "' -> '" << t.child
                                                     << "': parent and child are the same frame");
  const Eigen::Quaterniond& q = t.parent_from_child.rotation;
  TP_THROW_UNLESS(Finite(t.parent_from_child.translation) && q.coeffs().allFinite(),
                  "transform '" << t.parent << "' -> '" << t.child << "': not finite");
  out->header.stamp = StampFromNs(stamp_ns);
  out->header.frame_id = dds_string_dup(t.parent.c_str());
  out->child_frame_id = dds_string_dup(t.child.c_str());
  const Eigen::Vector3d& p = t.parent_from_child.translation;
  out->transform.translation = {p.x(), p.y(), p.z()};
  out->transform.rotation = {q.x(), q.y(), q.z(), q.w()};
}

void ToTfMessage(const std::vector<FrameTransform>& transforms, int64_t stamp_ns, CdrSample* msg) {
  TP_THROW_UNLESS(msg->desc() == &tf2_msgs_msg_dds__TFMessage__desc,
                  "ToTfMessage: the message is a " << msg->desc()->m_typename);
  msg->Clear();
  auto* m = msg->as<tf2_msgs_msg_dds__TFMessage_>();
  AllocSequence(&m->transforms, static_cast<uint32_t>(transforms.size()));
  for (size_t i = 0; i < transforms.size(); ++i)
    ToTransformStamped(transforms[i], stamp_ns, &m->transforms._buffer[i]);
}

// --- Ros2Publisher ---

Ros2Publisher::Ros2Publisher(DdsParticipant& participant, const Ros2Options& options)
    : participant_(participant), options_(options) {
  options_.Check();
  Qos pq;
  if (!options_.partition.empty()) {
    const char* parts[] = {options_.partition.c_str()};
    dds_qset_partition(pq.get(), 1, parts);
  }
  publisher_ = DdsCheck(dds_create_publisher(participant_.participant(), pq.get(), nullptr),
                        "dds_create_publisher(ROS 2)");
  points_writer_ = Writer(kScenePointsTopic, &sensor_msgs_msg_dds__PointCloud2__desc, false, 8);
  background_writer_ =
      Writer(kSceneBackgroundTopic, &sensor_msgs_msg_dds__PointCloud2__desc, true, 16);
  tf_writer_ = Writer(kTfTopic, &tf2_msgs_msg_dds__TFMessage__desc, false, 100);
  tf_static_writer_ = Writer(kTfStaticTopic, &tf2_msgs_msg_dds__TFMessage__desc, true, 1);
  wrench_writer_ = Writer(kWrenchTopic, &geometry_msgs_msg_dds__WrenchStamped__desc, false, 10);
  overlay_writer_ = Writer(kOverlayTopic, &sensor_msgs_msg_dds__CompressedImage__desc, false, 2);
}

Ros2Publisher::~Ros2Publisher() {
  // The participant owns the writers; deleting the publisher deletes them now.
  if (publisher_ > 0) dds_delete(publisher_);
}

dds_entity_t Ros2Publisher::Writer(const std::string& ros_topic, const dds_topic_descriptor_t* desc,
                                   bool transient_local, int depth) {
  const std::string name = DdsTopicName(ros_topic);
  const dds_entity_t topic =
      DdsCheck(dds_create_topic(participant_.participant(), desc, name.c_str(), nullptr, nullptr),
               "dds_create_topic(" + name + ")");
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, ToDuration(kMaxBlockingS));
  dds_qset_durability(q.get(),
                      transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, depth);
  return DdsCheck(dds_create_writer(publisher_, topic, q.get(), nullptr),
                  "dds_create_writer(" + name + ")");
}

bool Ros2Publisher::Write(dds_entity_t writer, const void* sample,
                          const dds_topic_descriptor_t* desc) {
  const dds_return_t rc = dds_write(writer, sample);
  if (rc == DDS_RETCODE_TIMEOUT) {
    ++stats_.write_timeouts;
    return false;
  }
  DdsCheck(rc, std::string("dds_write(") + desc->m_typename + ")");
  return true;
}

void Ros2Publisher::PublishCloud(dds_entity_t writer, const acq::PointRegion& region,
                                 bool background) {
  CdrSample msg(&sensor_msgs_msg_dds__PointCloud2__desc);
  CloudReport rep;
  try {
    rep = RegionToPointCloud2(region, StampOrNow(region.capture_wall_ns), &msg);
  } catch (const InputError& e) {
    ++stats_.regions_rejected;
    stats_.last_error = e.what();
    return;
  }
  stats_.points_dropped_nonfinite += rep.dropped_nonfinite;
  if (rep.points_out == 0) {
    ++stats_.regions_skipped_empty;
    return;
  }
  if (!Write(writer, msg.get(), msg.desc())) return;
  ++(background ? stats_.backgrounds_written : stats_.clouds_written);
  stats_.cloud_data_bytes += kPointStep * static_cast<int64_t>(rep.points_out);
}

void Ros2Publisher::PublishBackground(const acq::PointRegion& background) {
  std::lock_guard<std::mutex> lock(mutex_);
  PublishCloud(background_writer_, background, true);
}

void Ros2Publisher::PublishRegions(const acq::RegionFrame& frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const acq::PointRegion& r : frame.regions) PublishCloud(points_writer_, r, false);
}

void Ros2Publisher::PublishRig(const Rig& rig) {
  std::lock_guard<std::mutex> lock(mutex_);
  const int64_t now = NowNs();
  cameras_.clear();
  for (int i = 0; i < rig.num_cameras(); ++i) {
    const RigCamera& c = rig.camera(CameraId{i});
    TP_THROW_UNLESS(
        !c.name.empty() && c.name != kWorldFrame,
        "rig '" << rig.name() << "': camera " << i << " has the frame name '" << c.name << "'");
    cameras_.push_back(c);
    static_[c.name] = FrameTransform{kWorldFrame, c.name, c.world_from_cam};
    if (!camera_info_writers_.count(c.name))
      camera_info_writers_[c.name] =
          Writer(CameraInfoTopic(c.name), &sensor_msgs_msg_dds__CameraInfo__desc, true, 1);
  }
  WriteStaticLocked(now);
  WriteCameraInfosLocked(now);
}

void Ros2Publisher::PublishStatus(const acq::NodeStatus& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  const int64_t now = NowNs();
  if (!cameras_.empty() && (now - last_camera_info_ns_) * 1e-9 >= kCameraInfoPeriodS)
    WriteCameraInfosLocked(now);
}

void Ros2Publisher::WriteCameraInfosLocked(int64_t stamp_ns) {
  CdrSample msg(&sensor_msgs_msg_dds__CameraInfo__desc);
  for (const RigCamera& c : cameras_) {
    CameraToCameraInfo(c, stamp_ns, &msg);
    if (Write(camera_info_writers_.at(c.name), msg.get(), msg.desc()))
      ++stats_.camera_infos_written;
  }
  last_camera_info_ns_ = stamp_ns;
}

void Ros2Publisher::WriteStaticLocked(int64_t stamp_ns) {
  std::vector<FrameTransform> all;
  for (const auto& [child, t] : static_) all.push_back(t);
  CdrSample msg(&tf2_msgs_msg_dds__TFMessage__desc);
  ToTfMessage(all, stamp_ns, &msg);
  if (Write(tf_static_writer_, msg.get(), msg.desc())) ++stats_.tf_static_written;
}

void Ros2Publisher::PublishStaticTransforms(const std::vector<FrameTransform>& transforms,
                                            int64_t stamp_ns) {
  CdrSample check(&tf2_msgs_msg_dds__TFMessage__desc);
  ToTfMessage(transforms, StampOrNow(stamp_ns), &check);  // validates before anything is merged
  std::lock_guard<std::mutex> lock(mutex_);
  for (const FrameTransform& t : transforms) static_[t.child] = t;
  WriteStaticLocked(StampOrNow(stamp_ns));
}

void Ros2Publisher::PublishTransforms(const std::vector<FrameTransform>& transforms,
                                      int64_t stamp_ns) {
  TP_THROW_UNLESS(!transforms.empty(), "PublishTransforms: no transform");
  CdrSample msg(&tf2_msgs_msg_dds__TFMessage__desc);
  ToTfMessage(transforms, StampOrNow(stamp_ns), &msg);
  std::lock_guard<std::mutex> lock(mutex_);
  if (Write(tf_writer_, msg.get(), msg.desc())) ++stats_.tf_written;
}

void Ros2Publisher::PublishWrench(const Eigen::Vector3d& force_n, const Eigen::Vector3d& torque_nm,
                                  const std::string& frame_id, int64_t stamp_ns) {
  TP_THROW_UNLESS(!frame_id.empty(), "PublishWrench: empty frame_id");
  TP_THROW_UNLESS(Finite(force_n),
                  "PublishWrench: force " << force_n.transpose() << " N is not finite");
  TP_THROW_UNLESS(Finite(torque_nm),
                  "PublishWrench: torque " << torque_nm.transpose() << " N m is not finite");
  CdrSample msg(&geometry_msgs_msg_dds__WrenchStamped__desc);
  auto* m = msg.as<geometry_msgs_msg_dds__WrenchStamped_>();
  m->header.stamp = StampFromNs(StampOrNow(stamp_ns));
  m->header.frame_id = dds_string_dup(frame_id.c_str());
  m->wrench.force = {force_n.x(), force_n.y(), force_n.z()};
  m->wrench.torque = {torque_nm.x(), torque_nm.y(), torque_nm.z()};
  std::lock_guard<std::mutex> lock(mutex_);
  if (Write(wrench_writer_, msg.get(), msg.desc())) ++stats_.wrenches_written;
}

void Ros2Publisher::PublishOverlay(const cv::Mat& image, const std::string& frame_id,
                                   int64_t stamp_ns) {
  TP_THROW_UNLESS(!frame_id.empty(), "PublishOverlay: empty frame_id");
  TP_THROW_UNLESS(!image.empty(), "PublishOverlay: empty image");
  TP_THROW_UNLESS(
      image.depth() == CV_8U &&
          (image.channels() == 1 || image.channels() == 3 || image.channels() == 4),
      "PublishOverlay: image type " << image.type() << " is not 8-bit grey, BGR or BGRA");
  cv::Mat bgr = image;
  if (image.channels() == 4) cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  std::vector<uint8_t> jpeg;
  TP_THROW_UNLESS(
      cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality}),
      "PublishOverlay: JPEG encoding of a " << image.cols << "x" << image.rows << " image failed");
  CdrSample msg(&sensor_msgs_msg_dds__CompressedImage__desc);
  auto* m = msg.as<sensor_msgs_msg_dds__CompressedImage_>();
  m->header.stamp = StampFromNs(StampOrNow(stamp_ns));
  m->header.frame_id = dds_string_dup(frame_id.c_str());
  // image_transport's compressed format string: "<original encoding>; jpeg compressed <encoding>".
  m->format = dds_string_dup(bgr.channels() == 1 ? "mono8; jpeg compressed mono8"
                                                 : "bgr8; jpeg compressed bgr8");
  AllocSequence(&m->data, static_cast<uint32_t>(jpeg.size()));
  std::memcpy(m->data._buffer, jpeg.data(), jpeg.size());
  std::lock_guard<std::mutex> lock(mutex_);
  if (Write(overlay_writer_, msg.get(), msg.desc())) ++stats_.images_written;
}

int64_t Ros2Publisher::drops() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_.write_timeouts + stats_.regions_rejected;
}

Ros2Stats Ros2Publisher::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

// --- RawCdrReader ---

RawCdrReader::RawCdrReader(DdsParticipant& participant, const std::string& ros_topic,
                           const std::string& ros_type, const std::string& partition,
                           bool transient_local, int depth)
    : type_(&FindRos2Type(ros_type)) {
  const std::string name = DdsTopicName(ros_topic);
  TP_THROW_UNLESS(depth >= 1, "RawCdrReader(" << ros_topic << "): depth " << depth << " < 1");
  Qos sq;
  if (!partition.empty()) {
    const char* parts[] = {partition.c_str()};
    dds_qset_partition(sq.get(), 1, parts);
  }
  subscriber_ = DdsCheck(dds_create_subscriber(participant.participant(), sq.get(), nullptr),
                         "dds_create_subscriber(" + name + ")");
  const dds_entity_t topic = DdsCheck(
      dds_create_topic(participant.participant(), type_->desc, name.c_str(), nullptr, nullptr),
      "dds_create_topic(" + name + ")");
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, ToDuration(kMaxBlockingS));
  dds_qset_durability(q.get(),
                      transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, depth);
  reader_ = DdsCheck(dds_create_reader(subscriber_, topic, q.get(), nullptr),
                     "dds_create_reader(" + name + ")");
  waitset_ = DdsCheck(dds_create_waitset(participant.participant()), "dds_create_waitset");
  condition_ =
      DdsCheck(dds_create_readcondition(reader_, DDS_ANY_STATE), "dds_create_readcondition");
  DdsCheck(dds_waitset_attach(waitset_, condition_, 0), "dds_waitset_attach");
}

RawCdrReader::~RawCdrReader() {
  if (waitset_ > 0) dds_delete(waitset_);
  if (subscriber_ > 0) dds_delete(subscriber_);
}

int RawCdrReader::Take(double timeout_s, std::vector<std::vector<uint8_t>>* out) {
  DdsCheck(dds_waitset_wait(waitset_, nullptr, 0, ToDuration(timeout_s)), "dds_waitset_wait");
  constexpr int kBatch = 16;
  int taken = 0;
  for (;;) {
    ddsi_serdata* data[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n =
        DdsCheck(dds_takecdr(reader_, data, kBatch, info, DDS_ANY_STATE), "dds_takecdr");
    for (int i = 0; i < n; ++i) {
      if (info[i].valid_data) {
        std::vector<uint8_t> bytes(ddsi_serdata_size(data[i]));
        ddsi_serdata_to_ser(data[i], 0, bytes.size(), bytes.data());
        out->push_back(std::move(bytes));
        ++taken;
      }
      ddsi_serdata_unref(data[i]);
    }
    if (n < kBatch) break;
  }
  return taken;
}

int RawCdrReader::matched_writers() const {
  dds_subscription_matched_status_t st;
  DdsCheck(dds_get_subscription_matched_status(reader_, &st),
           "dds_get_subscription_matched_status");
  return static_cast<int>(st.current_count);
}

}  // namespace tp::transport::ros2
