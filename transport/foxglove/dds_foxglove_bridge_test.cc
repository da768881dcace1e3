// DdsFoxgloveBridge on loopback DDS (issue 18 part 5): what a node publishes on our topics (rig,
// regions, status) and a station on the ROS 2 ones (/tf_static, /tp/contact_wrench) reaches a
// Foxglove client as the live view's channels, decoded here by our CDR types to the published
// values; and tp_foxglove's exit codes.
#include "transport/foxglove/dds_foxglove_bridge.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <thread>

#include "core/subprocess.h"
#include "core/test_support.h"
#include "transport/dds_region_sink.h"
#include "transport/foxglove/foxglove_test_client.h"
#include "transport/synthetic_regions.h"
#include "transport/synthetic_rig.h"

namespace tp::transport::foxglove {
namespace {

using testing::TestClient;

constexpr double kTimeoutS = 10.0;
constexpr int kRegions = 3;

std::string UniquePartition(const std::string& what) {
  return "tp_fox_" + what + "_" + std::to_string(getpid());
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

TEST(DdsFoxgloveBridge, NodeAndStationTopicsReachAFoxgloveClient) {
  DdsOptions dds;
  dds.partition = UniquePartition("ours");
  const std::string ros2_partition = UniquePartition("ros2");
  DdsParticipant participant(dds);
  LiveViewOptions lv;
  lv.server.port = 0;
  FoxgloveLiveView view(lv);
  BridgeOptions bo;
  bo.ros2_partition = ros2_partition;
  DdsFoxgloveBridge bridge(participant, view, bo);
  std::atomic<bool> stop{false};
  std::thread poller([&] {
    while (!stop) bridge.Poll(0.02);
  });

  TestClient c(view.port());
  ASSERT_NE(c.Handshake().find("101"), std::string::npos);
  NextOp(c, "advertise");
  const std::pair<const char*, int> subs[] = {
      {"/tp/scene/points", 1}, {"/tp/contact_wrench", 2}, {"/tf_static", 3}, {"/tp/status", 4}};
  Json sub;
  sub["op"] = "subscribe";
  for (const auto& [topic, id] : subs)
    sub["subscriptions"].push_back({{"id", id}, {"channelId", view.channel(topic)}});
  c.SendText(sub.dump());
  for (int i = 0; i < 1000 && !view.server().HasSubscribers(view.channel("/tp/status")); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));

  // The node (raw codec: points travel exactly) and the station, from another participant.
  DdsParticipant pub_participant(dds);
  PublisherOptions po;
  po.codec.codec = Codec::kRaw;
  DdsRegionSink sink(pub_participant, po);
  const Rig rig = MakeSyntheticRig("fox_rig", {"t0"});
  sink.PublishRig(rig);
  ros2::Ros2Options ro;
  ro.partition = ros2_partition;
  ros2::Ros2Publisher station(pub_participant, ro);
  station.PublishStaticTransforms(
      {{"world", "robot_base", Rigid3d(Eigen::Quaterniond::Identity(), {1.0, 2.0, 3.0})}});

  SyntheticRegionOptions so;
  so.num_points = 200;
  std::vector<acq::PointRegion> regions;
  std::map<int, std::vector<Eigen::Vector3f>> got_points;
  std::map<std::string, Rigid3d> got_static;
  std::vector<Json> got_status;
  std::vector<double> got_force_z;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int round = 0;
  while (std::chrono::steady_clock::now() < end &&
         (got_points.size() < kRegions || got_force_z.empty() || got_status.empty() ||
          got_static.size() < static_cast<size_t>(rig.num_cameras()) + 1)) {
    if (round == 0) {
      for (int k = 0; k < kRegions; ++k)
        regions.push_back(MakeSyntheticRegion("t0", static_cast<uint32_t>(k), 0, so));
    }
    if (round < 200) {  // keep publishing until everything arrived (late matches)
      acq::RegionFrame f;
      f.source = "t0";
      f.frame_index = round;
      f.regions = regions;
      sink.PublishRegions(f);
      station.PublishWrench({0, 0, 1.0 + round}, {0, 0, 0}, "tool");
      acq::NodeStatus st;
      st.source = "t0";
      st.frames_processed = round;
      sink.PublishStatus(st);
      ++round;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    WsMessage m;
    if (!c.Next(&m, 0.2) || m.opcode != WsOpcode::kBinary) continue;
    uint32_t sid = 0;
    for (int i = 0; i < 4; ++i) sid |= uint32_t{static_cast<uint8_t>(m.payload[1 + i])} << (8 * i);
    const auto* p = reinterpret_cast<const uint8_t*>(m.payload.data()) + 13;
    const size_t n = m.payload.size() - 13;
    if (sid == 1) {
      ros2::CdrSample msg(&sensor_msgs_msg_dds__PointCloud2__desc);
      ros2::DeserializeCdr(p, n, msg.desc(), msg.get());
      const auto* pc = msg.as<sensor_msgs_msg_dds__PointCloud2_>();
      std::vector<Eigen::Vector3f> pts(pc->width);
      for (uint32_t k = 0; k < pc->width; ++k)
        std::memcpy(pts[k].data(), pc->data._buffer + 16 * k, 12);
      // Region ids are not in PointCloud2: identify by the first point.
      for (int k = 0; k < kRegions; ++k)
        if (!regions.empty() && !pts.empty() && pts[0] == regions[k].points[0]) got_points[k] = pts;
    } else if (sid == 2) {
      ros2::CdrSample msg(&geometry_msgs_msg_dds__WrenchStamped__desc);
      ros2::DeserializeCdr(p, n, msg.desc(), msg.get());
      got_force_z.push_back(msg.as<geometry_msgs_msg_dds__WrenchStamped_>()->wrench.force.z);
    } else if (sid == 3) {
      ros2::CdrSample msg(&tf2_msgs_msg_dds__TFMessage__desc);
      ros2::DeserializeCdr(p, n, msg.desc(), msg.get());
      const auto* tf = msg.as<tf2_msgs_msg_dds__TFMessage_>();
      for (uint32_t k = 0; k < tf->transforms._length; ++k) {
        const auto& t = tf->transforms._buffer[k];
        got_static[t.child_frame_id] = Rigid3d(
            Eigen::Quaterniond(t.transform.rotation.w, t.transform.rotation.x,
                               t.transform.rotation.y, t.transform.rotation.z),
            {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z});
      }
    } else if (sid == 4) {
      got_status.push_back(Json::parse(std::string(reinterpret_cast<const char*>(p), n)));
    }
  }
  stop = true;
  poller.join();
  ASSERT_EQ(got_points.size(), static_cast<size_t>(kRegions));
  for (int k = 0; k < kRegions; ++k) EXPECT_EQ(got_points[k], regions[k].points) << k;
  ASSERT_FALSE(got_force_z.empty());
  EXPECT_EQ(got_force_z[0], std::floor(got_force_z[0]));  // 1 + round: forwarded unchanged
  ASSERT_FALSE(got_status.empty());
  EXPECT_EQ(got_status[0]["source"], "t0");
  // The rig's cameras and the station's static frame, merged on /tf_static.
  for (int i = 0; i < rig.num_cameras(); ++i) {
    const RigCamera& cam = rig.camera(CameraId{i});
    ASSERT_TRUE(got_static.count(cam.name)) << cam.name;
    EXPECT_LT((got_static[cam.name].translation - cam.world_from_cam.translation).norm(), 1e-12);
  }
  ASSERT_TRUE(got_static.count("robot_base"));
  EXPECT_EQ(got_static["robot_base"].translation, Eigen::Vector3d(1, 2, 3));
}

int RunFoxglove(const std::vector<std::string>& args, std::string* err) {
  const std::string tmp = tp::testing::MakeTempDir("tp_foxglove_cli");
  std::vector<std::string> argv = {TP_FOXGLOVE};
  argv.insert(argv.end(), args.begin(), args.end());
  SubprocessOptions o;
  o.stdout_path = tmp + "/out.txt";
  o.stderr_path = tmp + "/err.txt";
  Subprocess p(argv, o);
  const ExitStatus st = p.Wait();
  std::ifstream f(o.stderr_path), g(o.stdout_path);
  *err = std::string((std::istreambuf_iterator<char>(f)), {}) +
         std::string((std::istreambuf_iterator<char>(g)), {});
  return st.exited ? st.code : 128 + st.signal;
}

TEST(TpFoxglove, UsageAndBadInputExitCodes) {
  std::string out;
  EXPECT_EQ(RunFoxglove({"--help"}, &out), 0);
  EXPECT_NE(out.find("--port"), std::string::npos) << out;
  EXPECT_EQ(RunFoxglove({"--duration", "-1"}, &out), 2);
  EXPECT_NE(out.find("--duration must be >= 0"), std::string::npos) << out;
  EXPECT_EQ(RunFoxglove({"--bogus"}, &out), 2);
  EXPECT_EQ(RunFoxglove({"--port", "70000", "--quiet"}, &out), 3);
  EXPECT_NE(out.find("FoxgloveServerOptions.port 70000"), std::string::npos) << out;
  EXPECT_EQ(RunFoxglove({"--address", "not-an-ip", "--quiet"}, &out), 3);
  EXPECT_NE(out.find("'not-an-ip': not an IPv4 address"), std::string::npos) << out;
  // A port that is taken: a failure (1) naming it.
  FoxgloveServerOptions o;
  o.port = 0;
  FoxgloveServer busy(o);
  EXPECT_EQ(
      RunFoxglove({"--port", std::to_string(busy.port()), "--duration", "1", "--quiet"}, &out), 1);
  EXPECT_NE(out.find("cannot listen on 127.0.0.1:" + std::to_string(busy.port())),
            std::string::npos)
      << out;
  // A short clean run: exit 0 and the summary.
  EXPECT_EQ(RunFoxglove({"--port", "0", "--duration", "0.5", "--json", "--partition",
                         UniquePartition("cli")},
                        &out),
            0);
  EXPECT_NE(out.find("serving ws://127.0.0.1:"), std::string::npos) << out;
  EXPECT_NE(out.find("\"messages\""), std::string::npos) << out;
}

}  // namespace
}  // namespace tp::transport::foxglove
