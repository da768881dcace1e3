// transport/ros2 without Python: ROS 2 names, CDR bytes derived by hand, round trips of every type,
// the region/camera/transform conversions and their error paths, and the publisher end to end on
// loopback DDS (a partition of its own), read back as raw CDR. ros2_interop_test.cc checks the same
// bytes against independent readers (rosbags, mcap-ros2-support) and real ROS 2 recordings.
#include "transport/ros2/ros2_types.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "core/check.h"
#include "core/test_support.h"
#include "transport/ros2/ros2_bridge.h"
#include "transport/ros2/ros2_json.h"
#include "transport/ros2/ros2_test_samples.h"

namespace tp::transport::ros2 {
namespace {

using samples::MakeSamples;
using samples::SampleRegion;

constexpr double kFunctionalTimeoutS = 10.0;  // "it arrives", not "it is fast"
// JPEG at quality 90 of a smooth 16x12 gradient: mean absolute error per channel level.
constexpr double kJpegMeanAbsTolerance = 4.0;

// Little-endian bytes of a value (the hand derivation's building block).
template <class T>
void Put(std::vector<uint8_t>* b, T v) {
  uint8_t raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  b->insert(b->end(), raw, raw + sizeof(T));
}
void PutString(std::vector<uint8_t>* b, const std::string& s) {
  Put<uint32_t>(b, static_cast<uint32_t>(s.size() + 1));  // CDR string: length with the NUL
  b->insert(b->end(), s.begin(), s.end());
  b->push_back(0);
}
void Align(std::vector<uint8_t>* b, size_t a) {  // relative to the body, after the 4-byte header
  while ((b->size() - 4) % a != 0) b->push_back(0);
}

TEST(Ros2Names, DdsTypeAndTopicNames) {
  EXPECT_STREQ(sensor_msgs_msg_dds__PointCloud2__desc.m_typename,
               "sensor_msgs::msg::dds_::PointCloud2_");
  EXPECT_STREQ(tf2_msgs_msg_dds__TFMessage__desc.m_typename, "tf2_msgs::msg::dds_::TFMessage_");
  for (const Ros2TypeInfo& t : Ros2Types())
    EXPECT_EQ(t.desc->m_typename, DdsTypeName(t.ros_name)) << t.ros_name;
  EXPECT_EQ(Ros2Types().size(), 22u);
  EXPECT_EQ(DdsTopicName("/tf"), "rt/tf");
  EXPECT_EQ(DdsTopicName("/tf_static"), "rt/tf_static");
  EXPECT_EQ(DdsTopicName(kScenePointsTopic), "rt/tp/scene/points");
  EXPECT_EQ(DdsTopicName(CameraInfoTopic("t0_ref")), "rt/tp/t0_ref/camera_info");
  EXPECT_EQ(&FindRos2Type("sensor_msgs::msg::dds_::CameraInfo_"),
            &FindRos2Type("sensor_msgs/msg/CameraInfo"));
}

TEST(Ros2Names, BadNamesAreRefused) {
  EXPECT_NE(InputErrorMessage([] { DdsTopicName(""); }).find("empty"), std::string::npos);
  EXPECT_NE(InputErrorMessage([] { DdsTopicName("/a//b"); }).find("'/a//b'"), std::string::npos);
  EXPECT_NE(InputErrorMessage([] { DdsTopicName("/a b"); }).find("character ' '"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([] { DdsTopicName("/9a"); }).find("digit"), std::string::npos);
  EXPECT_NE(InputErrorMessage([] { DdsTypeName("PointCloud2"); }).find("pkg/msg/Name"),
            std::string::npos);
  EXPECT_NE(
      InputErrorMessage([] { FindRos2Type("std_msgs/msg/String"); }).find("'std_msgs/msg/String'"),
      std::string::npos);
}

TEST(Ros2Schema, PointCloud2SchemaHasItsDependenciesOnce) {
  const std::string s = Ros2MsgSchema("sensor_msgs/msg/PointCloud2");
  EXPECT_EQ(s.rfind("std_msgs/Header header\n", 0), 0u) << s;
  const std::string sep = std::string(80, '=') + "\nMSG: ";
  for (const char* dep : {"std_msgs/Header", "builtin_interfaces/Time", "sensor_msgs/PointField"}) {
    const size_t at = s.find(sep + dep + "\n");
    ASSERT_NE(at, std::string::npos) << dep << " in\n" << s;
    EXPECT_EQ(s.find(sep + dep + "\n", at + 1), std::string::npos) << dep << " twice";
  }
}

// WrenchStamped by hand: header (sec, nanosec, string "tool" = length 5 + 5 bytes), padding to the
// next multiple of 8 (body offset 17 -> 24), then six doubles.
TEST(Ros2Cdr, WrenchStampedMatchesHandDerivedBytes) {
  CdrSample msg(&geometry_msgs_msg_dds__WrenchStamped__desc);
  auto* m = msg.as<geometry_msgs_msg_dds__WrenchStamped_>();
  m->header.stamp = {1, 2};
  m->header.frame_id = dds_string_dup("tool");
  m->wrench.force = {1.0, -2.0, 3.5};
  m->wrench.torque = {0.25, 0.0, -1e-3};
  std::vector<uint8_t> want = {0x00, 0x01, 0x00, 0x00};
  Put<int32_t>(&want, 1);
  Put<uint32_t>(&want, 2);
  PutString(&want, "tool");
  EXPECT_EQ(want.size() - 4, 17u);
  Align(&want, 8);
  for (double v : {1.0, -2.0, 3.5, 0.25, 0.0, -1e-3}) Put<double>(&want, v);
  EXPECT_EQ(want.size(), 4u + 24 + 48);
  EXPECT_EQ(SerializeCdr(msg.get(), msg.desc()), want);
}

// TFMessage with one transform: sequence length, header, child string, align 8, 7 doubles.
TEST(Ros2Cdr, TfMessageMatchesHandDerivedBytes) {
  CdrSample msg(&tf2_msgs_msg_dds__TFMessage__desc);
  ToTfMessage({{"world", "cam0",
                Rigid3d(Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5), Eigen::Vector3d(0.1, -0.2, 1.5))}},
              3000000007LL, &msg);
  std::vector<uint8_t> want = {0x00, 0x01, 0x00, 0x00};
  Put<uint32_t>(&want, 1);
  Put<int32_t>(&want, 3);
  Put<uint32_t>(&want, 7);
  PutString(&want, "world");  // body offset 12 + 4 + 6 = 22
  Align(&want, 4);            // -> 24
  PutString(&want, "cam0");   // -> 33
  Align(&want, 8);            // -> 40
  for (double v : {0.1, -0.2, 1.5, 0.5, -0.5, 0.5, 0.5}) Put<double>(&want, v);  // x y z w
  EXPECT_EQ(SerializeCdr(msg.get(), msg.desc()), want);
}

TEST(Ros2Cdr, EverySampleRoundTrips) {
  for (const samples::Sample& s : MakeSamples()) {
    const std::vector<uint8_t> bytes = SerializeCdr(s.msg->get(), s.msg->desc());
    CdrSample back(s.msg->desc());
    const size_t used = DeserializeCdr(bytes.data(), bytes.size(), back.desc(), back.get(), s.name);
    EXPECT_EQ(used, bytes.size() - 4) << s.name;
    EXPECT_EQ(MessageToJson(s.type, back.get()), MessageToJson(s.type, s.msg->get())) << s.name;
    // Through JSON and back gives the same bytes.
    CdrSample from_json(s.msg->desc());
    MessageFromJson(s.type, MessageToJson(s.type, s.msg->get()), from_json.get());
    EXPECT_EQ(SerializeCdr(from_json.get(), from_json.desc()), bytes) << s.name;
    // Up to 3 bytes of trailing padding (what ROS 2 writers append) are accepted.
    std::vector<uint8_t> padded = bytes;
    padded.insert(padded.end(), {0xaa, 0xbb, 0xcc});
    back.Clear();
    EXPECT_EQ(DeserializeCdr(padded.data(), padded.size(), back.desc(), back.get()), used);
  }
}

TEST(Ros2Cdr, BadPayloadsGetClearErrors) {
  const samples::Sample s = MakeSamples()[2];  // tf
  const std::vector<uint8_t> bytes = SerializeCdr(s.msg->get(), s.msg->desc());
  CdrSample out(s.msg->desc());
  EXPECT_NE(InputErrorMessage([&] {
              DeserializeCdr(bytes.data(), 3, out.desc(), out.get(), "m1");
            }).find("m1 (tf2_msgs::msg::dds_::TFMessage_): 3 bytes, shorter than"),
            std::string::npos);
  std::vector<uint8_t> pl = bytes;
  pl[1] = 0x03;  // PL_CDR_LE: not what ROS 2 sends
  EXPECT_NE(InputErrorMessage([&] {
              DeserializeCdr(pl.data(), pl.size(), out.desc(), out.get());
            }).find("encapsulation 0 3 is not plain CDR"),
            std::string::npos);
  for (size_t cut : {size_t{8}, bytes.size() / 2, bytes.size() - 1}) {
    EXPECT_NE(InputErrorMessage([&] {
                DeserializeCdr(bytes.data(), cut, out.desc(), out.get(), "cut");
              }).find("does not fit the type"),
              std::string::npos)
        << cut;
  }
  std::vector<uint8_t> huge = bytes;
  huge[4] = 0xff;  // sequence length 255 + ... transforms: beyond the end
  EXPECT_NE(InputErrorMessage([&] {
              DeserializeCdr(huge.data(), huge.size(), out.desc(), out.get());
            }).find("does not fit the type"),
            std::string::npos);
  // A boolean that is neither 0 nor 1 (PointCloud2.is_dense, the last byte).
  const std::vector<uint8_t> cloud =
      SerializeCdr(MakeSamples()[0].msg->get(), &sensor_msgs_msg_dds__PointCloud2__desc);
  std::vector<uint8_t> bad_bool = cloud;
  bad_bool.back() = 2;
  CdrSample c(&sensor_msgs_msg_dds__PointCloud2__desc);
  EXPECT_NE(InputErrorMessage([&] {
              DeserializeCdr(bad_bool.data(), bad_bool.size(), c.desc(), c.get());
            }).find("does not fit the type"),
            std::string::npos);
}

TEST(Ros2Json, BadJsonNamesTheField) {
  Json tf = MessageToJson("tf2_msgs/msg/TFMessage", MakeSamples()[2].msg->get());
  tf["transforms"][1]["header"].erase("frame_id");
  CdrSample out(&tf2_msgs_msg_dds__TFMessage__desc);
  EXPECT_NE(InputErrorMessage([&] {
              MessageFromJson("tf2_msgs/msg/TFMessage", tf, out.get());
            }).find("'transforms[1].header.frame_id' is missing"),
            std::string::npos);
  Json w = MessageToJson("geometry_msgs/msg/WrenchStamped", MakeSamples()[3].msg->get());
  w["header"]["stamp"]["nanosec"] = -1;
  CdrSample wo(&geometry_msgs_msg_dds__WrenchStamped__desc);
  EXPECT_NE(InputErrorMessage([&] {
              MessageFromJson("geometry_msgs/msg/WrenchStamped", w, wo.get());
            }).find("'header.stamp.nanosec' = -1 is out of range"),
            std::string::npos);
}

TEST(Ros2Convert, RegionBecomesRvizPointCloud2) {
  const acq::PointRegion region = SampleRegion(50);
  CdrSample msg(&sensor_msgs_msg_dds__PointCloud2__desc);
  const CloudReport rep = RegionToPointCloud2(region, samples::kSampleStampNs, &msg);
  EXPECT_EQ(rep.points_in, 50);
  EXPECT_EQ(rep.points_out, 49);
  EXPECT_EQ(rep.dropped_nonfinite, 1);
  const auto* m = msg.as<sensor_msgs_msg_dds__PointCloud2_>();
  EXPECT_STREQ(m->header.frame_id, "world");
  EXPECT_EQ(m->header.stamp.sec, 1765000000);
  EXPECT_EQ(m->header.stamp.nanosec, 123456789u);
  EXPECT_EQ(m->height, 1u);
  EXPECT_EQ(m->width, 49u);
  EXPECT_EQ(m->point_step, 16u);
  EXPECT_EQ(m->row_step, 16u * 49);
  EXPECT_FALSE(m->is_bigendian);
  EXPECT_TRUE(m->is_dense);
  ASSERT_EQ(m->fields._length, 4u);
  const char* names[] = {"x", "y", "z", "rgb"};
  for (uint32_t i = 0; i < 4; ++i) {
    EXPECT_STREQ(m->fields._buffer[i].name, names[i]);
    EXPECT_EQ(m->fields._buffer[i].offset, 4 * i);
    EXPECT_EQ(m->fields._buffer[i].datatype, 7);  // FLOAT32
    EXPECT_EQ(m->fields._buffer[i].count, 1u);
  }
  ASSERT_EQ(m->data._length, 16u * 49);
  for (int i = 0, k = 0; i < 50; ++i) {
    if (i == 4) continue;  // the NaN point is left out
    float xyz[3];
    uint32_t rgb;
    std::memcpy(xyz, m->data._buffer + 16 * k, 12);
    std::memcpy(&rgb, m->data._buffer + 16 * k + 12, 4);
    EXPECT_EQ(xyz[0], region.points[i].x());
    EXPECT_EQ(xyz[1], region.points[i].y());
    EXPECT_EQ(xyz[2], region.points[i].z());
    const acq::Rgb8& c = region.colors[i];
    EXPECT_EQ(rgb, (uint32_t{c[0]} << 16) | (uint32_t{c[1]} << 8) | c[2]) << i;
    ++k;
  }
  // The packing by hand: red 0xff, green 0x80, blue 0x01 -> bits 0x00ff8001.
  const float f = PackRgb({0xff, 0x80, 0x01});
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  EXPECT_EQ(bits, 0x00ff8001u);
}

TEST(Ros2Convert, BadRegionsGetClearErrors) {
  CdrSample msg(&sensor_msgs_msg_dds__PointCloud2__desc);
  acq::PointRegion r = SampleRegion(10);
  r.frame_id = "";
  EXPECT_NE(InputErrorMessage([&] {
              RegionToPointCloud2(r, 1, &msg);
            }).find("region (source 't0', id 3, frame 12): empty frame_id"),
            std::string::npos);
  r = SampleRegion(10);
  r.colors.pop_back();
  EXPECT_NE(
      InputErrorMessage([&] { RegionToPointCloud2(r, 1, &msg); }).find("10 points but 9 colours"),
      std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              RegionToPointCloud2(SampleRegion(10), -5, &msg);
            }).find("stamp -5 ns"),
            std::string::npos);
  acq::PointRegion empty = SampleRegion(10);
  empty.points.clear();
  empty.colors.clear();
  EXPECT_EQ(RegionToPointCloud2(empty, 1, &msg).points_out, 0);
  EXPECT_EQ(msg.as<sensor_msgs_msg_dds__PointCloud2_>()->width, 0u);
}

TEST(Ros2Convert, CameraInfoOfRigCamera) {
  const Rig rig = MakeSyntheticRig("r", {"t0"});
  const RigCamera& cam = rig.camera(CameraId{0});
  CdrSample msg(&sensor_msgs_msg_dds__CameraInfo__desc);
  CameraToCameraInfo(cam, 5, &msg);
  const auto* m = msg.as<sensor_msgs_msg_dds__CameraInfo_>();
  EXPECT_STREQ(m->header.frame_id, cam.name.c_str());
  EXPECT_EQ(m->width, 640u);
  EXPECT_EQ(m->height, 480u);
  EXPECT_STREQ(m->distortion_model, "plumb_bob");
  EXPECT_EQ(m->d._length, 5u);
  const double want_k[9] = {525, 0, cam.camera.cx(), 0, 525, cam.camera.K()(1, 2), 0, 0, 1};
  const double want_p[12] = {525, 0, cam.camera.cx(), 0, 0, 525, cam.camera.K()(1, 2), 0, 0, 0,
                             1,   0};
  for (int i = 0; i < 9; ++i) EXPECT_EQ(m->k[i], want_k[i]) << i;
  for (int i = 0; i < 12; ++i) EXPECT_EQ(m->p[i], want_p[i]) << i;
  for (int i = 0; i < 9; ++i) EXPECT_EQ(m->r[i], i % 4 == 0 ? 1.0 : 0.0) << i;
}

TEST(Ros2Convert, BadTransformsGetClearErrors) {
  geometry_msgs_msg_dds__TransformStamped_ t{};
  EXPECT_NE(InputErrorMessage([&] {
              ToTransformStamped({"world", "", Rigid3d()}, 1, &t);
            }).find("'world' -> '': empty frame id"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              ToTransformStamped({"tool", "tool", Rigid3d()}, 1, &t);
            }).find("parent and child are the same"),
            std::string::npos);
  Rigid3d nan;
  nan.translation.x() = std::nan("");
  EXPECT_NE(InputErrorMessage([&] {
              ToTransformStamped({"world", "hmd", nan}, 1, &t);
            }).find("'world' -> 'hmd': not finite"),
            std::string::npos);
}

// --- the publisher on loopback DDS ---

std::string UniquePartition() {
  static int n = 0;
  return "tp_ros2_test_" + std::to_string(getpid()) + "_" + std::to_string(++n);
}

// Takes from `reader` until `want` samples arrived or the timeout.
std::vector<std::vector<uint8_t>> TakeN(RawCdrReader& reader, size_t want,
                                        double timeout_s = kFunctionalTimeoutS) {
  std::vector<std::vector<uint8_t>> got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (got.size() < want && std::chrono::steady_clock::now() < end) reader.Take(0.05, &got);
  return got;
}

bool WaitMatched(RawCdrReader& r) {
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(kFunctionalTimeoutS);
  while (r.matched_writers() == 0 && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return r.matched_writers() > 0;
}

Json Decode(const std::vector<uint8_t>& bytes, const std::string& type) {
  CdrSample m(FindRos2Type(type).desc);
  DeserializeCdr(bytes.data(), bytes.size(), m.desc(), m.get());
  return MessageToJson(type, m.get());
}

TEST(Ros2Publisher, EveryTopicArrivesAsRos2Cdr) {
  DdsOptions dds;  // the embedded loopback (or ctest's CYCLONEDDS_URI, loopback too)
  DdsParticipant pub_part(dds), sub_part(dds);
  Ros2Options ro;
  ro.partition = UniquePartition();
  Ros2Publisher pub(pub_part, ro);
  RawCdrReader points(sub_part, kScenePointsTopic, "sensor_msgs/msg/PointCloud2", ro.partition);
  RawCdrReader tf(sub_part, kTfTopic, "tf2_msgs/msg/TFMessage", ro.partition);
  RawCdrReader wrench(sub_part, kWrenchTopic, "geometry_msgs/msg/WrenchStamped", ro.partition);
  RawCdrReader overlay(sub_part, kOverlayTopic, "sensor_msgs/msg/CompressedImage", ro.partition);
  for (RawCdrReader* r : {&points, &tf, &wrench, &overlay}) ASSERT_TRUE(WaitMatched(*r));

  // Latched topics first, read by late joiners.
  const Rig rig = MakeSyntheticRig("ros2_rig", {"t0"});
  pub.PublishRig(rig);
  pub.PublishBackground(SampleRegion(30));
  pub.PublishStaticTransforms({{"world", "placement", Rigid3d()}});

  acq::RegionFrame frame;
  frame.source = "t0";
  frame.regions = {SampleRegion(50), SampleRegion(10), SampleRegion(20)};
  frame.regions[1].points.clear();  // no points: skipped, counted
  frame.regions[1].colors.clear();
  frame.regions[2].frame_id = "";  // rejected, counted
  frame.regions.push_back(SampleRegion(3));
  for (Eigen::Vector3f& p : frame.regions.back().points) p.z() = INFINITY;  // all non-finite
  pub.PublishRegions(frame);
  pub.PublishTransforms(samples::SampleTransforms(), samples::kSampleStampNs);
  pub.PublishWrench({0, 0, -9.81}, {0.1, 0, 0}, "tool", samples::kSampleStampNs);
  pub.PublishOverlay(samples::SampleOverlay(), "hmd", samples::kSampleStampNs);

  const auto got_points = TakeN(points, 1);
  ASSERT_EQ(got_points.size(), 1u);
  const Json cloud = Decode(got_points[0], "sensor_msgs/msg/PointCloud2");
  EXPECT_EQ(cloud["width"], 49);
  EXPECT_EQ(cloud["header"]["frame_id"], "world");
  CdrSample want(&sensor_msgs_msg_dds__PointCloud2__desc);
  RegionToPointCloud2(SampleRegion(50), samples::kSampleStampNs, &want);
  EXPECT_EQ(cloud, MessageToJson("sensor_msgs/msg/PointCloud2", want.get()));
  // What travelled is what SerializeCdr makes, up to the trailing padding to a multiple of 4.
  const std::vector<uint8_t> ours = SerializeCdr(want.get(), want.desc());
  ASSERT_GE(got_points[0].size(), ours.size());
  EXPECT_LT(got_points[0].size() - ours.size(), 4u);
  EXPECT_TRUE(std::equal(ours.begin() + 4, ours.end(), got_points[0].begin() + 4));
  EXPECT_EQ(got_points[0][0], 0x00);
  EXPECT_EQ(got_points[0][1], 0x01);

  const auto got_tf = TakeN(tf, 1);
  ASSERT_EQ(got_tf.size(), 1u);
  const Json tfj = Decode(got_tf[0], "tf2_msgs/msg/TFMessage");
  ASSERT_EQ(tfj["transforms"].size(), 3u);
  EXPECT_EQ(tfj["transforms"][1]["header"]["frame_id"], "robot");
  EXPECT_EQ(tfj["transforms"][1]["child_frame_id"], "tool");

  const auto got_wrench = TakeN(wrench, 1);
  ASSERT_EQ(got_wrench.size(), 1u);
  const Json w = Decode(got_wrench[0], "geometry_msgs/msg/WrenchStamped");
  EXPECT_EQ(w["wrench"]["force"]["z"], -9.81);
  EXPECT_EQ(w["header"]["frame_id"], "tool");

  const auto got_overlay = TakeN(overlay, 1);
  ASSERT_EQ(got_overlay.size(), 1u);
  CdrSample img(&sensor_msgs_msg_dds__CompressedImage__desc);
  DeserializeCdr(got_overlay[0].data(), got_overlay[0].size(), img.desc(), img.get());
  const auto* im = img.as<sensor_msgs_msg_dds__CompressedImage_>();
  EXPECT_STREQ(im->format, "bgr8; jpeg compressed bgr8");
  const cv::Mat decoded = cv::imdecode(
      cv::Mat(1, static_cast<int>(im->data._length), CV_8U, im->data._buffer), cv::IMREAD_COLOR);
  ASSERT_EQ(decoded.size(), samples::SampleOverlay().size());
  cv::Mat diff;
  cv::absdiff(decoded, samples::SampleOverlay(), diff);
  EXPECT_LT(cv::mean(diff)[0], kJpegMeanAbsTolerance);

  // Late joiner: /tf_static (one message, every static transform), CameraInfo, background.
  RawCdrReader tf_static(sub_part, kTfStaticTopic, "tf2_msgs/msg/TFMessage", ro.partition, true);
  const auto got_static = TakeN(tf_static, 1);
  ASSERT_EQ(got_static.size(), 1u);
  const Json st = Decode(got_static[0], "tf2_msgs/msg/TFMessage");
  ASSERT_EQ(st["transforms"].size(), 4u);  // 3 cameras + placement
  for (const Json& t : st["transforms"]) {
    EXPECT_EQ(t["header"]["frame_id"], "world");
    const std::string child = t["child_frame_id"];
    if (child == "placement") continue;
    const RigCamera& c = rig.camera(rig.FindCamera(child));
    EXPECT_EQ(t["transform"]["translation"]["x"], c.world_from_cam.translation.x());
    EXPECT_EQ(t["transform"]["rotation"]["w"], c.world_from_cam.rotation.w());
  }
  RawCdrReader info(sub_part, CameraInfoTopic("t0_h"), "sensor_msgs/msg/CameraInfo", ro.partition,
                    true);
  const auto got_info = TakeN(info, 1);
  ASSERT_EQ(got_info.size(), 1u);
  EXPECT_EQ(Decode(got_info[0], "sensor_msgs/msg/CameraInfo")["header"]["frame_id"], "t0_h");
  RawCdrReader bg(sub_part, kSceneBackgroundTopic, "sensor_msgs/msg/PointCloud2", ro.partition,
                  true);
  const auto got_bg = TakeN(bg, 1);
  ASSERT_EQ(got_bg.size(), 1u);
  EXPECT_EQ(Decode(got_bg[0], "sensor_msgs/msg/PointCloud2")["width"], 29);

  const Ros2Stats s = pub.stats();
  EXPECT_EQ(s.clouds_written, 1);
  EXPECT_EQ(s.backgrounds_written, 1);
  EXPECT_EQ(s.regions_skipped_empty, 2);             // no points; all non-finite
  EXPECT_EQ(s.regions_rejected, 1);                  // empty frame id
  EXPECT_EQ(s.points_dropped_nonfinite, 1 + 1 + 3);  // background, region 0, all-inf region
  EXPECT_NE(s.last_error.find("empty frame_id"), std::string::npos) << s.last_error;
  EXPECT_EQ(s.camera_infos_written, 3);
  EXPECT_EQ(s.tf_static_written, 2);
  EXPECT_EQ(s.tf_written, 1);
  EXPECT_EQ(s.wrenches_written, 1);
  EXPECT_EQ(s.images_written, 1);
  EXPECT_EQ(s.write_timeouts, 0);
  EXPECT_EQ(pub.drops(), 1);
}

TEST(Ros2Publisher, StationCallsRefuseBadInput) {
  DdsParticipant part(DdsOptions{});
  Ros2Options ro;
  ro.partition = UniquePartition();
  Ros2Publisher pub(part, ro);
  EXPECT_NE(InputErrorMessage([&] {
              pub.PublishWrench({0, 0, 1}, {0, 0, 0}, "");
            }).find("PublishWrench: empty frame_id"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              pub.PublishWrench({0, NAN, 1}, {0, 0, 0}, "tool");
            }).find("force"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              pub.PublishWrench({0, 0, 1}, {INFINITY, 0, 0}, "tool");
            }).find("torque"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] { pub.PublishOverlay(cv::Mat(), "hmd"); }).find("empty image"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              pub.PublishOverlay(cv::Mat(4, 4, CV_16UC1), "hmd");
            }).find("not 8-bit"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              pub.PublishOverlay(samples::SampleOverlay(), "");
            }).find("PublishOverlay: empty frame_id"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] { pub.PublishTransforms({}); }).find("no transform"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              pub.PublishStaticTransforms({{"world", "a", Rigid3d()}, {"", "b", Rigid3d()}});
            }).find("'' -> 'b': empty frame id"),
            std::string::npos);
  Ros2Options bad;
  bad.jpeg_quality = 0;
  EXPECT_NE(InputErrorMessage([&] { Ros2Publisher p(part, bad); }).find("'jpeg_quality' = 0"),
            std::string::npos);
  const Ros2Stats s = pub.stats();
  EXPECT_EQ(s.wrenches_written + s.images_written + s.tf_written + s.tf_static_written, 0);
}

}  // namespace
}  // namespace tp::transport::ros2
