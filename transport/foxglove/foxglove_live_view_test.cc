// FoxgloveLiveView without Python: its channels and schemas, nothing encoded without a subscriber,
// the bytes a raw client receives decoded by our own CDR types to the values published, the JPEG
// overlay decoded by OpenCV, and every bad input named.
#include "transport/foxglove/foxglove_live_view.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "core/check.h"
#include "core/test_support.h"
#include "transport/foxglove/foxglove_test_client.h"

namespace tp::transport::foxglove {
namespace {

using testing::TestClient;

constexpr double kTimeoutS = 10.0;
// JPEG quality 90 on a smooth gradient: mean absolute error well under 2 grey levels.
constexpr double kJpegMeanAbsTolerance = 2.0;

LiveViewOptions TestOptions() {
  LiveViewOptions o;
  o.server.port = 0;
  return o;
}

Json NextOp(TestClient& c, const std::string& op) {
  WsMessage m;
  while (c.Next(&m, kTimeoutS))
    if (m.opcode == WsOpcode::kText) {
      Json j = Json::parse(m.payload);
      if (j.value("op", "") == op) return j;
    }
  return Json();
}

// Connects, subscribes to `topic` as subscription 1 and waits until the server has it.
void Subscribe(FoxgloveLiveView& view, TestClient& c, const std::string& topic) {
  ASSERT_NE(c.Handshake().find("101"), std::string::npos);
  NextOp(c, "advertise");
  c.SendText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" +
             std::to_string(view.channel(topic)) + "}]}");
  for (int i = 0; i < 1000 && !view.server().HasSubscribers(view.channel(topic)); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(view.server().HasSubscribers(view.channel(topic)));
}

// The payload of the next Message Data, with its log time.
std::vector<uint8_t> NextPayload(TestClient& c, uint64_t* time) {
  WsMessage m;
  while (c.Next(&m, kTimeoutS)) {
    if (m.opcode != WsOpcode::kBinary || m.payload.size() < 13) continue;
    *time = 0;
    for (int i = 0; i < 8; ++i)
      *time |= uint64_t{static_cast<uint8_t>(m.payload[5 + i])} << (8 * i);
    return std::vector<uint8_t>(m.payload.begin() + 13, m.payload.end());
  }
  return {};
}

TEST(FoxgloveLiveView, AdvertisesEveryStreamWithItsSchema) {
  FoxgloveLiveView view(TestOptions());
  TestClient c(view.port());
  c.Handshake();
  const Json adv = NextOp(c, "advertise");
  std::map<std::string, Json> by_topic;
  for (const Json& ch : adv["channels"]) by_topic[ch["topic"]] = ch;
  const std::pair<const char*, const char*> want[] = {
      {"/tp/scene/points", "sensor_msgs/msg/PointCloud2"},
      {"/tp/scene/background", "sensor_msgs/msg/PointCloud2"},
      {"/tf", "tf2_msgs/msg/TFMessage"},
      {"/tf_static", "tf2_msgs/msg/TFMessage"},
      {"/tp/overlay/image/compressed", "sensor_msgs/msg/CompressedImage"},
      {"/tp/contact_wrench", "geometry_msgs/msg/WrenchStamped"}};
  ASSERT_EQ(by_topic.size(), 7u) << adv.dump();
  for (const auto& [topic, type] : want) {
    ASSERT_TRUE(by_topic.count(topic)) << topic;
    EXPECT_EQ(by_topic[topic]["schemaName"], type);
    EXPECT_EQ(by_topic[topic]["encoding"], "cdr");
    EXPECT_EQ(by_topic[topic]["schemaEncoding"], "ros2msg");
    EXPECT_EQ(by_topic[topic]["schema"], ros2::Ros2MsgSchema(type));
  }
  EXPECT_EQ(by_topic["/tp/status"]["encoding"], "json");
  EXPECT_EQ(by_topic["/tp/status"]["schemaEncoding"], "jsonschema");
  EXPECT_TRUE(Json::parse(by_topic["/tp/status"]["schema"].get<std::string>()).is_object());
}

TEST(FoxgloveLiveView, NothingIsEncodedWithoutASubscriber) {
  FoxgloveLiveView view(TestOptions());
  cv::Mat img(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  EXPECT_FALSE(view.PublishOverlay(img, "hmd"));
  EXPECT_FALSE(view.PublishWrench({1, 2, 3}, {0, 0, 0}, "tool"));
  EXPECT_FALSE(view.PublishStatus(Json{{"a", 1}}));
  EXPECT_FALSE(view.PublishTransforms({{"world", "robot", Rigid3d()}}));
  const LiveViewStats s = view.stats();
  EXPECT_EQ(s.skipped, 4);
  EXPECT_EQ(s.images + s.wrenches + s.statuses + s.tf, 0);
}

TEST(FoxgloveLiveView, WrenchBytesDecodeToThePublishedValues) {
  FoxgloveLiveView view(TestOptions());
  TestClient c(view.port());
  Subscribe(view, c, ros2::kWrenchTopic);
  const int64_t stamp = 1700000000987654321;
  ASSERT_TRUE(view.PublishWrench({1.5, -2.25, 9.81}, {0.125, 0, -0.5}, "tool", stamp));
  uint64_t t = 0;
  const std::vector<uint8_t> p = NextPayload(c, &t);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(t, static_cast<uint64_t>(stamp));
  ros2::CdrSample msg(&geometry_msgs_msg_dds__WrenchStamped__desc);
  ros2::DeserializeCdr(p.data(), p.size(), msg.desc(), msg.get());
  const auto* m = msg.as<geometry_msgs_msg_dds__WrenchStamped_>();
  EXPECT_STREQ(m->header.frame_id, "tool");
  EXPECT_EQ(m->header.stamp.sec, 1700000000);
  EXPECT_EQ(m->header.stamp.nanosec, 987654321u);
  EXPECT_EQ(m->wrench.force.x, 1.5);
  EXPECT_EQ(m->wrench.force.y, -2.25);
  EXPECT_EQ(m->wrench.force.z, 9.81);
  EXPECT_EQ(m->wrench.torque.x, 0.125);
  EXPECT_EQ(m->wrench.torque.z, -0.5);
  // Encapsulation header CDR little-endian, as MCAP and Foxglove's cdr decoder expect.
  EXPECT_EQ(p[0], 0x00);
  EXPECT_EQ(p[1], 0x01);
}

TEST(FoxgloveLiveView, OverlayIsAJpegOfTheImage) {
  FoxgloveLiveView view(TestOptions());
  TestClient c(view.port());
  Subscribe(view, c, ros2::kOverlayTopic);
  cv::Mat img(120, 160, CV_8UC3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) img.at<cv::Vec3b>(y, x) = cv::Vec3b(x, y, (x + y) / 2);
  ASSERT_TRUE(view.PublishOverlay(img, "hmd", 5));
  uint64_t t = 0;
  const std::vector<uint8_t> p = NextPayload(c, &t);
  ros2::CdrSample msg(&sensor_msgs_msg_dds__CompressedImage__desc);
  ros2::DeserializeCdr(p.data(), p.size(), msg.desc(), msg.get());
  const auto* m = msg.as<sensor_msgs_msg_dds__CompressedImage_>();
  EXPECT_STREQ(m->format, "jpeg");
  EXPECT_STREQ(m->header.frame_id, "hmd");
  const std::vector<uint8_t> jpeg(m->data._buffer, m->data._buffer + m->data._length);
  const cv::Mat back = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(back.size(), img.size());
  cv::Mat diff;
  cv::absdiff(back, img, diff);
  const cv::Scalar mean = cv::mean(diff);
  for (int k = 0; k < 3; ++k) EXPECT_LT(mean[k], kJpegMeanAbsTolerance) << k;
}

TEST(FoxgloveLiveView, BadInputIsNamed) {
  FoxgloveLiveView view(TestOptions());
  EXPECT_EQ(InputErrorMessage([&] { view.PublishOverlay(cv::Mat(), "hmd"); }),
            "FoxgloveLiveView::PublishOverlay: empty image");
  EXPECT_NE(InputErrorMessage([&] {
              view.PublishOverlay(cv::Mat(4, 4, CV_32FC1), "hmd");
            }).find("is not 8-bit grey, BGR or BGRA"),
            std::string::npos);
  EXPECT_EQ(InputErrorMessage([&] { view.PublishOverlay(cv::Mat(4, 4, CV_8UC3), ""); }),
            "FoxgloveLiveView::PublishOverlay: empty frame_id");
  EXPECT_NE(InputErrorMessage([&] {
              view.PublishWrench({NAN, 0, 0}, {0, 0, 0}, "tool");
            }).find("FoxgloveLiveView::PublishWrench: force nan"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              view.PublishStatus(Json::array({1}));
            }).find("status is a JSON array, not an object"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              view.PublishStaticTransforms({{"world", "world", Rigid3d()}});
            }),
            "<no tp::InputError thrown>");
  acq::PointRegion r;
  r.frame_id = "";
  r.points = {{0, 0, 1}};
  r.colors = {{1, 2, 3}};
  EXPECT_NE(InputErrorMessage([&] { view.PublishRegion(r, 0, /*background=*/true); }),
            "<no tp::InputError thrown>");
  EXPECT_NE(InputErrorMessage([&] { view.channel("/nope"); }).find("no channel '/nope'"),
            std::string::npos);
  LiveViewOptions o = TestOptions();
  o.jpeg_quality = 0;
  EXPECT_NE(InputErrorMessage([&] { FoxgloveLiveView v(o); }).find("jpeg_quality 0"),
            std::string::npos);
}

}  // namespace
}  // namespace tp::transport::foxglove
