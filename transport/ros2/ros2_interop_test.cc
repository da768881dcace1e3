// The ROS 2 wire layout proved without ROS 2 (issue 18, part 2), against independent peers run in
// the same test: rosbags (ROS 2 Humble message store, its own CDR (de)serialiser, rosbag2 reader)
// and mcap-ros2-support (MCAP ros2msg decoder and encoder), through transport/ros2/ros2_peer.py in
// the venv of scripts/py_readers.sh.
//  - Real recordings made by ROS 2 tools (../shared/datasets/ros2_recordings): every message
//  decodes
//    with our types to the values both readers give, and re-encodes to rosbags' bytes exactly and
//    to the recorded bytes outside padding (rclpy and rosbag2 leave padding uninitialised; ROS 2
//    writers pad the payload to a multiple of 4).
//  - Our sample messages, both directions: rosbags' and mcap-ros2-support's encodings of their
//    values are our bytes; both decode our bytes to our values; our ros2msg schemas parse to the
//    ROS 2 Humble definitions.
//  - Live: payloads our publisher put on loopback DDS, taken as raw CDR, decode with both readers.
// Missing venv or data: skipped, or failed with TP_REQUIRE_DATASETS=1.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "core/check.h"
#include "core/json.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "transport/ros2/ros2_bridge.h"
#include "transport/ros2/ros2_json.h"
#include "transport/ros2/ros2_test_samples.h"
#include "transport/ros2/ros2_types.h"

namespace tp::transport::ros2 {
namespace {

namespace fs = std::filesystem;

constexpr double kFunctionalTimeoutS = 10.0;
// The README states the first point to 3 decimals.
constexpr double kReadmeDecimalsTolerance = 0.5e-3;
constexpr size_t kMaxTrailingPadding = 3;  // payloads padded to a multiple of 4

// The venv's python: $TP_PY_READERS when set (the skip/require test points it at nothing), else the
// one scripts/py_readers.sh makes under this build folder.
std::string PeerPython() {
  const char* env = std::getenv("TP_PY_READERS");
  return env != nullptr && env[0] != '\0' ? env : TP_PYENV_PYTHON;
}

// Ready: the python exists and, for the build folder's venv, py_readers.sh finished (its stamp).
bool PeerReady() {
  const fs::path py = PeerPython();
  if (!fs::exists(py)) return false;
  const char* env = std::getenv("TP_PY_READERS");
  return (env != nullptr && env[0] != '\0') ||
         fs::exists(py.parent_path().parent_path() / ".tp_readers_ok");
}

#define TP_REQUIRE_PEER()                                                                         \
  if (!PeerReady()) {                                                                             \
    TP_SKIP_OR_FAIL("independent readers (rosbags, mcap-ros2-support) not installed: "            \
                    << PeerPython()                                                               \
                    << " is missing or incomplete; run scripts/py_readers.sh BUILD_DIR (ctest's " \
                       "ros2_py_readers_setup)");                                                 \
  }

// Runs the peer; returns its stdout parsed (the last line), failing the test on a bad exit.
Json RunPeer(const std::vector<std::string>& args, const std::string& tmp) {
  std::vector<std::string> argv = {PeerPython(), TP_ROS2_PEER};
  argv.insert(argv.end(), args.begin(), args.end());
  SubprocessOptions o;
  o.stdout_path = tmp + "/peer.out";
  o.stderr_path = tmp + "/peer.err";
  Subprocess p(argv, o);
  const ExitStatus st = p.Wait();
  std::ifstream err(o.stderr_path), out(o.stdout_path);
  const std::string err_text((std::istreambuf_iterator<char>(err)), {});
  EXPECT_TRUE(st.exited && st.code == 0)
      << "ros2_peer.py " << args[0] << ": " << st.ToString() << "\n"
      << err_text;
  std::string line, last;
  while (std::getline(out, line))
    if (!line.empty()) last = line;
  return last.empty() ? Json() : Json::parse(last);
}

std::vector<uint8_t> FromHex(const std::string& hex) {
  std::vector<uint8_t> b(hex.size() / 2);
  for (size_t i = 0; i < b.size(); ++i)
    b[i] = static_cast<uint8_t>(std::stoi(hex.substr(2 * i, 2), nullptr, 16));
  return b;
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& b) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)), {});
}

struct Compared {
  int64_t messages = 0, value_mismatches = 0, rosbags_bytes_mismatches = 0;
  int64_t padding_bytes_differing = 0, trailing_bytes = 0, non_padding_differences = 0;
};

TEST(Ros2Recordings, EveryMessageDecodesAndReencodesLikeRos2) {
  TP_REQUIRE_PEER();
  TP_REQUIRE_DATASET(rec_dir, "ros2_recordings/evo_nav2_turtlebot.mcap");
  const std::string tmp = tp::testing::MakeTempDir("ros2_recordings");
  const Json summary = RunPeer({"recordings", tp::testing::DatasetsDir(), tmp}, tmp);
  ASSERT_TRUE(summary.contains("recordings")) << summary.dump();

  // Message counts from the data set's README.
  const std::map<std::string, std::map<std::string, int64_t>> want_counts = {
      {"pct_d435_points_first5.mcap", {{"/point_cloud", 5}}},
      {"evo_nav2_turtlebot.mcap",
       {{"/tf", 5422}, {"/tf_static", 1}, {"/odom", 2639}, {"/amcl_pose", 135}}},
      {"ait_images.bag", {{"/image", 3}}}};
  Compared total;
  for (const auto& [recording, counts] : want_counts) {
    std::map<std::string, int64_t> got_counts;
    std::ifstream f(tmp + "/" + recording + ".jsonl");
    ASSERT_TRUE(f.good()) << recording;
    std::string line;
    int64_t mcap_agreed = 0;
    while (std::getline(f, line)) {
      const Json j = Json::parse(line);
      const std::string type = j["type"], topic = j["topic"];
      const std::string where =
          recording + " " + topic + " #" + std::to_string(j["index"].get<int>());
      ++got_counts[topic];
      ++total.messages;
      const std::vector<uint8_t> raw = FromHex(j["raw"]);
      CdrSample msg(FindRos2Type(type).desc);
      DeserializeCdr(raw.data(), raw.size(), msg.desc(), msg.get(), where);
      const Json ours = MessageToJson(type, msg.get());
      if (ours != j["values"]) {
        if (++total.value_mismatches < 3)
          ADD_FAILURE() << where << ": our values differ from rosbags'";
      }
      if (j["mcap_ros2_agrees"].is_boolean()) mcap_agreed += j["mcap_ros2_agrees"].get<bool>();
      const std::vector<uint8_t> enc = SerializeCdr(msg.get(), msg.desc());
      if (enc != FromHex(j["rosbags_reencoded"])) {
        if (++total.rosbags_bytes_mismatches < 3)
          ADD_FAILURE() << where << ": our encoding differs from rosbags'";
      }
      // Against the recorded bytes: equal, except padding (where we write 0) and the trailing
      // padding to a multiple of 4.
      ASSERT_GE(raw.size(), enc.size()) << where;
      ASSERT_LE(raw.size() - enc.size(), kMaxTrailingPadding) << where;
      total.trailing_bytes += static_cast<int64_t>(raw.size() - enc.size());
      std::vector<size_t> diffs;
      for (size_t i = 0; i < enc.size(); ++i)
        if (raw[i] != enc[i]) {
          diffs.push_back(i);
          if (enc[i] != 0) ++total.non_padding_differences;
        }
      total.padding_bytes_differing += static_cast<int64_t>(diffs.size());
      if (recording == "ait_images.bag") {
        // README: rclpy left 0x61 in the padding byte at offset 59 of messages 2 and 3.
        const int idx = j["index"];
        EXPECT_EQ(diffs, idx == 0 ? std::vector<size_t>{} : std::vector<size_t>{59}) << where;
        if (idx > 0) {
          EXPECT_EQ(raw[59], 0x61);
        }
      }
      if (recording == "pct_d435_points_first5.mcap" && j["index"] == 0) {
        const auto* m = msg.as<sensor_msgs_msg_dds__PointCloud2_>();
        EXPECT_STREQ(m->header.frame_id, "d435_depth_optical_frame");
        EXPECT_EQ(m->height, 1u);
        EXPECT_EQ(m->width, 41098u);
        EXPECT_EQ(m->point_step, 16u);
        EXPECT_EQ(m->row_step, 657568u);
        EXPECT_TRUE(m->is_dense);
        ASSERT_EQ(m->fields._length, 3u);
        for (uint32_t i = 0; i < 3; ++i) {
          EXPECT_EQ(std::string(m->fields._buffer[i].name), std::string(1, "xyz"[i]));
          EXPECT_EQ(m->fields._buffer[i].offset, 4 * i);
          EXPECT_EQ(m->fields._buffer[i].datatype, sensor_msgs_msg_PointField_Constants_FLOAT32);
        }
        float p[3];
        std::memcpy(p, m->data._buffer, sizeof(p));
        EXPECT_NEAR(p[0], -0.060, kReadmeDecimalsTolerance);
        EXPECT_NEAR(p[1], -0.426, kReadmeDecimalsTolerance);
        EXPECT_NEAR(p[2], 0.819, kReadmeDecimalsTolerance);
      }
    }
    EXPECT_EQ(got_counts, counts) << recording;
    int64_t n = 0;
    for (const auto& [t, c] : counts) n += c;
    if (recording != "ait_images.bag") {  // mcap-ros2-support reads MCAP only
      EXPECT_EQ(mcap_agreed, n) << recording << ": mcap-ros2-support and rosbags disagree";
    }
  }
  EXPECT_EQ(total.value_mismatches, 0);
  EXPECT_EQ(total.rosbags_bytes_mismatches, 0);
  EXPECT_EQ(total.non_padding_differences, 0);
  std::printf(
      "[ros2 recordings] %lld messages; %lld with values unlike rosbags', %lld with bytes "
      "unlike rosbags' re-encoding, %lld differing bytes outside padding; %lld recorded "
      "padding bytes non-zero, %lld trailing padding bytes\n",
      static_cast<long long>(total.messages), static_cast<long long>(total.value_mismatches),
      static_cast<long long>(total.rosbags_bytes_mismatches),
      static_cast<long long>(total.non_padding_differences),
      static_cast<long long>(total.padding_bytes_differing),
      static_cast<long long>(total.trailing_bytes));
  RecordProperty("messages", std::to_string(total.messages));
  RecordProperty("padding_bytes_differing", std::to_string(total.padding_bytes_differing));
  fs::remove_all(tmp);
}

// Runs the peer's check on `entries` (name -> {type, sample or null, cdr bytes or empty}).
struct Entry {
  std::string name, type;
  Json values;               // null: no values (live payloads)
  std::vector<uint8_t> cdr;  // empty: schema only
};
Json Check(const std::vector<Entry>& entries, const std::string& tmp) {
  Json manifest = Json::array();
  for (const Entry& e : entries) {
    Json m = {{"name", e.name}, {"type", e.type}, {"schema", Ros2MsgSchema(e.type)}};
    if (!e.values.is_null()) m["values"] = e.values;
    if (!e.cdr.empty()) {
      WriteBytes(tmp + "/" + e.name + ".ours.cdr", e.cdr);
      m["cdr"] = tmp + "/" + e.name + ".ours.cdr";
    }
    manifest.push_back(m);
  }
  WriteJsonFile(tmp + "/manifest.json", manifest);
  RunPeer({"check", tmp + "/manifest.json", tmp}, tmp);
  return ReadJsonFile(tmp + "/check.json");
}

TEST(Ros2Samples, BytesEqualRosbagsAndMcapRos2InBothDirections) {
  TP_REQUIRE_PEER();
  const std::string tmp = tp::testing::MakeTempDir("ros2_samples");
  std::vector<Entry> entries;
  for (const samples::Sample& s : samples::MakeSamples())
    entries.push_back({s.name, s.type, MessageToJson(s.type, s.msg->get()),
                       SerializeCdr(s.msg->get(), s.msg->desc())});
  for (const Ros2TypeInfo& t : Ros2Types())  // every schema, also of the nested types
    entries.push_back({std::string("schema_") + t.desc->m_typename, t.ros_name, Json(), {}});
  const Json got = Check(entries, tmp);
  int compared = 0;
  for (const Entry& e : entries) {
    ASSERT_TRUE(got.contains(e.name)) << e.name;
    const Json& r = got[e.name];
    EXPECT_TRUE(r["schema_problems"].empty()) << e.type << ": " << r["schema_problems"].dump();
    if (e.cdr.empty()) continue;
    ++compared;
    // Theirs -> bytes: both independent encoders write exactly our bytes.
    const std::vector<uint8_t> rosbags = ReadBytes(r["rosbags_cdr"]);
    const std::vector<uint8_t> mcap = ReadBytes(r["mcap_ros2_cdr"]);
    EXPECT_EQ(rosbags, e.cdr) << e.name << ": rosbags' encoding differs from ours";
    // mcap-ros2-support pads its payload to a multiple of 4 (as ROS 2 writers do).
    ASSERT_GE(mcap.size(), e.cdr.size()) << e.name;
    EXPECT_LE(mcap.size() - e.cdr.size(), kMaxTrailingPadding) << e.name;
    EXPECT_TRUE(std::equal(e.cdr.begin(), e.cdr.end(), mcap.begin()))
        << e.name << ": mcap-ros2-support's encoding differs from ours";
    // Our bytes -> their values, and their bytes -> our values.
    EXPECT_EQ(r["rosbags_values"], e.values) << e.name;
    EXPECT_EQ(r["mcap_ros2_values"], e.values) << e.name;
    for (const std::vector<uint8_t>* theirs : {&rosbags, &mcap}) {
      CdrSample back(FindRos2Type(e.type).desc);
      DeserializeCdr(theirs->data(), theirs->size(), back.desc(), back.get(), e.name);
      EXPECT_EQ(MessageToJson(e.type, back.get()), e.values) << e.name;
    }
  }
  EXPECT_EQ(compared, 9);  // every sample of MakeSamples()
  fs::remove_all(tmp);
}

TEST(Ros2Live, PublishedPayloadsDecodeWithRosbags) {
  TP_REQUIRE_PEER();
  const std::string tmp = tp::testing::MakeTempDir("ros2_live");
  DdsParticipant pub_part(DdsOptions{}), sub_part(DdsOptions{});
  Ros2Options ro;
  ro.partition = "tp_ros2_live_" + std::to_string(getpid());
  Ros2Publisher pub(pub_part, ro);
  struct Capture {
    std::string name, topic, type;
    bool latched;
    std::unique_ptr<RawCdrReader> reader;
    std::vector<std::vector<uint8_t>> got;
  };
  std::vector<Capture> caps;
  for (auto [name, topic, type, latched] :
       std::vector<std::tuple<std::string, std::string, std::string, bool>>{
           {"points", kScenePointsTopic, "sensor_msgs/msg/PointCloud2", false},
           {"background", kSceneBackgroundTopic, "sensor_msgs/msg/PointCloud2", true},
           {"tf_static", kTfStaticTopic, "tf2_msgs/msg/TFMessage", true},
           {"camera_info", CameraInfoTopic("t0_ref"), "sensor_msgs/msg/CameraInfo", true},
           {"tf", kTfTopic, "tf2_msgs/msg/TFMessage", false},
           {"wrench", kWrenchTopic, "geometry_msgs/msg/WrenchStamped", false},
           {"overlay", kOverlayTopic, "sensor_msgs/msg/CompressedImage", false}}) {
    caps.push_back({name,
                    topic,
                    type,
                    latched,
                    std::make_unique<RawCdrReader>(sub_part, topic, type, ro.partition, latched),
                    {}});
  }
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(kFunctionalTimeoutS);
  while (std::chrono::steady_clock::now() < end) {
    bool all = true;
    for (const Capture& c : caps)
      if (c.topic != CameraInfoTopic("t0_ref") && c.reader->matched_writers() == 0) all = false;
    if (all) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  pub.PublishRig(MakeSyntheticRig("live_rig", {"t0"}));
  pub.PublishBackground(samples::SampleRegion(40));
  acq::RegionFrame frame;
  frame.regions = {samples::SampleRegion(60)};
  pub.PublishRegions(frame);
  pub.PublishTransforms(samples::SampleTransforms(), samples::kSampleStampNs);
  pub.PublishWrench({1, 2, 3}, {4, 5, 6}, "tool", samples::kSampleStampNs);
  pub.PublishOverlay(samples::SampleOverlay(), "hmd", samples::kSampleStampNs);
  for (Capture& c : caps) {
    const auto until =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(kFunctionalTimeoutS);
    while (c.got.empty() && std::chrono::steady_clock::now() < until) c.reader->Take(0.05, &c.got);
    ASSERT_EQ(c.got.size(), 1u) << c.topic;
  }
  std::vector<Entry> entries;
  for (const Capture& c : caps) entries.push_back({c.name, c.type, Json(), c.got[0]});
  const Json got = Check(entries, tmp);
  for (const Capture& c : caps) {
    CdrSample ours(FindRos2Type(c.type).desc);
    DeserializeCdr(c.got[0].data(), c.got[0].size(), ours.desc(), ours.get(), c.name);
    const Json want = MessageToJson(c.type, ours.get());
    EXPECT_EQ(got[c.name]["rosbags_values"], want) << c.name;
    EXPECT_EQ(got[c.name]["mcap_ros2_values"], want) << c.name;
  }
  // And what they decoded is what we meant to send (independent of our decoder).
  CdrSample cloud(&sensor_msgs_msg_dds__PointCloud2__desc);
  RegionToPointCloud2(samples::SampleRegion(60), samples::kSampleStampNs, &cloud);
  EXPECT_EQ(got["points"]["rosbags_values"],
            MessageToJson("sensor_msgs/msg/PointCloud2", cloud.get()));
  CdrSample tf(&tf2_msgs_msg_dds__TFMessage__desc);
  ToTfMessage(samples::SampleTransforms(), samples::kSampleStampNs, &tf);
  EXPECT_EQ(got["tf"]["rosbags_values"], MessageToJson("tf2_msgs/msg/TFMessage", tf.get()));
  EXPECT_EQ(got["tf_static"]["rosbags_values"]["transforms"].size(), 3u);
  EXPECT_EQ(got["camera_info"]["rosbags_values"]["k"][0], 525.0);
  EXPECT_EQ(got["wrench"]["rosbags_values"]["wrench"]["torque"]["z"], 6.0);
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace tp::transport::ros2
