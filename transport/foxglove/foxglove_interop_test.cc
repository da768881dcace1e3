// End to end (issue 18 part 5): FoxgloveLiveView serves known messages; an independent client
// written from the Foxglove WebSocket specification (foxglove_client.py: PyPI websockets, CDR
// decoded by mcap-ros2-support against the advertised ros2msg schema) connects with subprotocol
// foxglove.websocket.v1, subscribes to four channels (and one unknown id), decodes what arrives,
// unsubscribes from one and closes. Its findings must be the values published here: subscription
// ids, log times, every point's x y z rgb, the wrench, the status objects and the latched
// /tf_static. Runs in the venv of scripts/py_readers.sh (fixture ros2_py_readers_setup): skipped
// without it, failed with TP_REQUIRE_DATASETS=1.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "core/json.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "transport/foxglove/foxglove_live_view.h"

namespace tp::transport::foxglove {
namespace {

namespace fs = std::filesystem;

constexpr double kFunctionalTimeoutS = 20.0;  // the client's own timeout is 20 s too
constexpr int kRounds = 3;                    // clouds, wrenches and statuses the client waits for
constexpr int kPointsPerRegion = 50;
// Rotation coefficients pass through CDR as float64 unchanged.
constexpr double kExact = 0.0;

std::string PeerPython() {
  const char* env = std::getenv("TP_PY_READERS");
  return env != nullptr && env[0] != '\0' ? env : TP_PYENV_PYTHON;
}

bool PeerReady() {
  const fs::path py = PeerPython();
  if (!fs::exists(py)) return false;
  const char* env = std::getenv("TP_PY_READERS");
  return (env != nullptr && env[0] != '\0') ||
         fs::exists(py.parent_path().parent_path() / ".tp_readers_ok");
}

acq::PointRegion KnownRegion(uint32_t id, const std::string& frame, std::mt19937* rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  acq::PointRegion r;
  r.source = "t0";
  r.region_id = id;
  r.frame_id = frame;
  for (int i = 0; i < kPointsPerRegion; ++i) {
    r.points.emplace_back(u(*rng), u(*rng), 0.5f + u(*rng));
    r.colors.push_back({static_cast<uint8_t>(i * 5), static_cast<uint8_t>(id * 40),
                        static_cast<uint8_t>(255 - i)});
  }
  r.UpdateBox();
  return r;
}

int TotalSubscriptions(const FoxgloveServer& s) {
  int n = 0;
  for (const auto& c : s.stats().clients) n += c.subscriptions;
  return n;
}

// Waits until the server has `n` subscriptions, or the client ends; false on timeout or exit.
bool WaitSubscriptions(const FoxgloveServer& s, int n, Subprocess* client, ExitStatus* st) {
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(kFunctionalTimeoutS);
  while (std::chrono::steady_clock::now() < end) {
    if (TotalSubscriptions(s) == n) return true;
    if (client->TryWait(st)) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

std::string ReadText(const std::string& path) {
  std::ifstream f(path);
  return std::string((std::istreambuf_iterator<char>(f)), {});
}

TEST(FoxgloveInterop, IndependentClientDecodesWhatTheLiveViewPublished) {
  if (!PeerReady()) {
    TP_SKIP_OR_FAIL("websockets / mcap-ros2-support venv not installed: "
                    << PeerPython()
                    << " is missing or incomplete; run scripts/py_readers.sh BUILD_DIR (ctest's "
                       "ros2_py_readers_setup)");
  }
  LiveViewOptions o;
  o.server.port = 0;
  o.server.name = "foxglove_interop_test";
  FoxgloveLiveView view(o);
  const int64_t t0 = 1765000000123456789;  // known stamps (ns)
  ros2::FrameTransform cam;
  cam.parent = "world";
  cam.child = "cam_0";
  cam.parent_from_child = Rigid3d(Eigen::Quaterniond(0.9, 0.1, -0.2, 0.3), {0.5, -0.25, 1.5});
  view.PublishStaticTransforms({cam}, t0 - 1000);  // before anyone connects: latched

  const std::string tmp = tp::testing::MakeTempDir("foxglove_interop");
  const std::string out = tmp + "/client.json";
  SubprocessOptions so;
  so.stdout_path = tmp + "/client.out";
  so.stderr_path = tmp + "/client.err";
  Subprocess client({PeerPython(), TP_FOXGLOVE_CLIENT, std::to_string(view.port()), out}, so);
  ExitStatus st;
  ASSERT_TRUE(WaitSubscriptions(view.server(), 4, &client, &st))
      << "the client did not subscribe to 4 channels (" << st.ToString()
      << "): " << ReadText(so.stderr_path);

  std::mt19937 rng(18);
  std::vector<acq::PointRegion> regions;
  std::vector<Eigen::Vector3d> forces;
  std::vector<Json> statuses;
  for (int i = 0; i < kRounds; ++i) {
    const int64_t t = t0 + i * 100000000LL;
    regions.push_back(KnownRegion(static_cast<uint32_t>(i), "world", &rng));
    EXPECT_TRUE(view.PublishRegion(regions.back(), t));
    forces.emplace_back(0.5 * i, -1.25, 3.0 + i);
    EXPECT_TRUE(view.PublishWrench(forces.back(), {0.01, 0.02 * i, -0.03}, "tool", t + 1));
    statuses.push_back(Json{{"state", "tracking"}, {"round", i}, {"latency_ms", 12.5 + i}});
    EXPECT_TRUE(view.PublishStatus(statuses.back(), t + 2));
  }
  // The client unsubscribes from the wrench once it has everything; what is published after that
  // must not reach it. The sentinel cloud tells it to close.
  ASSERT_TRUE(WaitSubscriptions(view.server(), 3, &client, &st))
      << "no unsubscribe (" << st.ToString() << "): " << ReadText(so.stderr_path);
  EXPECT_FALSE(view.PublishWrench({9, 9, 9}, {9, 9, 9}, "tool", t0 + 999));  // nobody subscribed
  const acq::PointRegion sentinel = KnownRegion(77, "sentinel", &rng);
  EXPECT_TRUE(view.PublishRegion(sentinel, t0 + 5000));
  st = client.Wait();
  ASSERT_TRUE(st.exited && st.code == 0) << st.ToString() << ": " << ReadText(so.stderr_path);

  const Json r = Json::parse(ReadText(out));
  EXPECT_EQ(r["subprotocol"], "foxglove.websocket.v1");
  EXPECT_EQ(r["server_info"]["op"], "serverInfo");
  EXPECT_EQ(r["server_info"]["name"], "foxglove_interop_test");
  EXPECT_TRUE(r["completed"].get<bool>());
  EXPECT_EQ(r["errors"].size(), 0u) << r["errors"].dump();
  // Every channel advertised with its schema.
  std::map<std::string, Json> channels;
  for (const Json& c : r["channels"]) channels[c["topic"]] = c;
  ASSERT_EQ(channels.size(), 7u) << r["channels"].dump();
  EXPECT_EQ(channels["/tp/scene/points"]["schemaName"], "sensor_msgs/msg/PointCloud2");
  EXPECT_EQ(channels["/tp/overlay/image/compressed"]["schemaName"],
            "sensor_msgs/msg/CompressedImage");
  EXPECT_EQ(channels["/tp/status"]["encoding"], "json");
  EXPECT_EQ(channels["/tp/status"]["schemaEncoding"], "jsonschema");
  // The unknown channel was answered with an error status.
  bool unknown_named = false;
  for (const Json& s : r["statuses"])
    if (s["level"] == 2 &&
        s["message"].get<std::string>().find("unknown channel id 999999") != std::string::npos)
      unknown_named = true;
  EXPECT_TRUE(unknown_named) << r["statuses"].dump();

  // Clouds: subscription 10, log time = stamp, every point bit for bit (float32 through Python's
  // float), rgb = 0x00RRGGBB.
  const Json& clouds = r["messages"]["/tp/scene/points"];
  ASSERT_EQ(clouds.size(), static_cast<size_t>(kRounds + 1));
  for (int i = 0; i <= kRounds; ++i) {
    const acq::PointRegion& want = i < kRounds ? regions[i] : sentinel;
    const int64_t t = i < kRounds ? t0 + i * 100000000LL : t0 + 5000;
    const Json& m = clouds[i];
    EXPECT_EQ(m["subscription"], 10);
    EXPECT_EQ(m["log_time_ns"].get<int64_t>(), t);
    EXPECT_EQ(m["values"]["stamp_ns"].get<int64_t>(), t);
    EXPECT_EQ(m["values"]["frame_id"], want.frame_id);
    EXPECT_EQ(m["values"]["point_step"], 16);
    ASSERT_EQ(m["values"]["points"].size(), want.points.size());
    for (size_t k = 0; k < want.points.size(); ++k) {
      const Json& p = m["values"]["points"][k];
      for (int a = 0; a < 3; ++a)
        EXPECT_EQ(p[a].get<double>(), static_cast<double>(want.points[k][a])) << i << "/" << k;
      const acq::Rgb8& c = want.colors[k];
      EXPECT_EQ(p[3].get<uint32_t>(), (uint32_t{c[0]} << 16) | (uint32_t{c[1]} << 8) | c[2]);
    }
  }
  // Wrenches: the three before the unsubscribe, none after.
  const Json& wrenches = r["messages"]["/tp/contact_wrench"];
  ASSERT_EQ(wrenches.size(), static_cast<size_t>(kRounds));
  for (int i = 0; i < kRounds; ++i) {
    EXPECT_EQ(wrenches[i]["subscription"], 11);
    EXPECT_EQ(wrenches[i]["log_time_ns"].get<int64_t>(), t0 + i * 100000000LL + 1);
    EXPECT_EQ(wrenches[i]["values"]["frame_id"], "tool");
    for (int a = 0; a < 3; ++a)
      EXPECT_EQ(wrenches[i]["values"]["force"][a].get<double>(), forces[i][a]);
    EXPECT_EQ(wrenches[i]["values"]["torque"][1].get<double>(), 0.02 * i);
  }
  EXPECT_EQ(r["wrench_after_unsubscribe"], 0);
  const Json& sts = r["messages"]["/tp/status"];
  ASSERT_EQ(sts.size(), static_cast<size_t>(kRounds));
  for (int i = 0; i < kRounds; ++i) {
    EXPECT_EQ(sts[i]["subscription"], 12);
    EXPECT_EQ(sts[i]["values"], statuses[i]);
  }
  // The latched /tf_static, published before the client connected.
  const Json& tf = r["messages"]["/tf_static"];
  ASSERT_EQ(tf.size(), 1u);
  const Json& tr = tf[0]["values"]["transforms"][0];
  EXPECT_EQ(tf[0]["log_time_ns"].get<int64_t>(), t0 - 1000);
  EXPECT_EQ(tr["parent"], "world");
  EXPECT_EQ(tr["child"], "cam_0");
  const Eigen::Quaterniond& q = cam.parent_from_child.rotation;
  const double want_q[4] = {q.x(), q.y(), q.z(), q.w()};
  for (int a = 0; a < 4; ++a) EXPECT_NEAR(tr["q"][a].get<double>(), want_q[a], kExact);
  for (int a = 0; a < 3; ++a)
    EXPECT_EQ(tr["t"][a].get<double>(), cam.parent_from_child.translation[a]);
  const LiveViewStats ls = view.stats();
  EXPECT_EQ(ls.clouds, kRounds + 1);
  EXPECT_EQ(ls.wrenches, kRounds);
  EXPECT_GE(ls.skipped, 1);  // the wrench after the unsubscribe
}

}  // namespace
}  // namespace tp::transport::foxglove
