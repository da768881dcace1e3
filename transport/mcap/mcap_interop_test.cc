// tp_record end to end (issue 18 part 3): a short live session on loopback DDS (our topics and the
// ROS 2 ones, published in this process through DdsRegionSink and Ros2Publisher) recorded by the
// tp_record binary, then read by our reader and by three independent readers from PyPI (mcap,
// mcap-ros2-support, rosbags; transport/mcap/mcap_peer.py in the venv of scripts/py_readers.sh):
// every message published is in the file, every reader reads all of them, and the ROS 2 ones
// decode to the same values everywhere. A recording killed with SIGKILL is repaired by
// `tp_record --repair` and read by the same readers.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "core/json.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "tp_transport.h"  // generated from transport/idl/tp_transport.idl
#include "transport/dds_participant.h"
#include "transport/dds_region_sink.h"
#include "transport/mcap/mcap_reader.h"
#include "transport/mcap/mcap_writer.h"
#include "transport/ros2/ros2_bridge.h"
#include "transport/ros2/ros2_json.h"
#include "transport/ros2/ros2_types.h"
#include "transport/synthetic_regions.h"
#include "transport/synthetic_rig.h"

namespace tp::transport::mcap {
namespace {

namespace fs = std::filesystem;

// Discovery on loopback takes milliseconds; the recorder must have matched every volatile writer
// before the first sample, so the session starts this long after the writers exist (shared,
// loaded machines stall).
constexpr double kDiscoveryWaitS = 2.0;
constexpr int kFrames = 20;
constexpr double kRateHz = 10.0;
constexpr int kRegions = 3;
constexpr int kPoints = 300;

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

std::string ReadText(const std::string& path) {
  std::ifstream f(path);
  return std::string((std::istreambuf_iterator<char>(f)), {});
}

// The JSON a tool printed on stdout (null when it printed none).
Json StdoutJson(const std::string& path) {
  const std::string text = ReadText(path);
  return text.find('{') == std::string::npos ? Json() : Json::parse(text);
}

// What was published, by topic as the recorder names it.
using Counts = std::map<std::string, int64_t>;

struct Session {
  Counts published;
  std::vector<double> wrench_x;  // force.x of each wrench, in order
};

// Publishes a short session: rig, background, kFrames frames of regions with status, /tf, a
// wrench every frame and an overlay every fifth, then the removal notices.
Session PublishSession(const std::string& partition, int frames) {
  DdsOptions dds;
  dds.partition = partition;
  DdsParticipant participant(dds);
  PublisherOptions po;
  po.node_name = "t0";
  DdsRegionSink sink(participant, po);
  ros2::Ros2Options ro;
  ro.partition = partition;
  ros2::Ros2Publisher ros(participant, ro);
  std::this_thread::sleep_for(std::chrono::duration<double>(kDiscoveryWaitS));
  Session s;
  const Rig rig = MakeSyntheticRig("mcap_e2e", {"t0"});
  sink.PublishRig(rig);
  ros.PublishRig(rig);
  SyntheticRegionOptions so;
  so.seed = 18;
  so.num_points = 1000;
  acq::PointRegion bg = MakeSyntheticRegion("t0", 0, 0, so);
  bg.capture_wall_ns = acq::WallClockNs();
  sink.PublishBackground(bg);
  ros.PublishBackground(bg);
  so.num_points = kPoints;
  acq::RegionFrame rf;
  rf.source = "t0";
  acq::NodeStatus status;
  status.source = "t0";
  const cv::Mat overlay(24, 32, CV_8UC3, cv::Scalar(10, 200, 30));
  for (int f = 1; f <= frames; ++f) {
    rf.frame_index = f;
    rf.timestamp_s = f / kRateHz;
    rf.capture_wall_ns = acq::WallClockNs();
    rf.regions.clear();
    for (int r = 1; r <= kRegions; ++r) {
      rf.regions.push_back(MakeSyntheticRegion("t0", static_cast<uint32_t>(r), f, so));
      rf.regions.back().capture_wall_ns = rf.capture_wall_ns;
    }
    sink.PublishRegions(rf);
    ros.PublishRegions(rf);
    status.frames_processed = f;
    sink.PublishStatus(status);
    ros.PublishStatus(status);
    const double t = 0.01 * f;
    ros.PublishTransforms(
        {{ros2::kWorldFrame, "robot", Rigid3d::Identity()},
         {"robot", "tool", Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(t, 0, 0.5))}});
    s.wrench_x.push_back(0.25 * f);
    ros.PublishWrench(Eigen::Vector3d(0.25 * f, -1.0, 2.0), Eigen::Vector3d(0, 0, 0.01 * f),
                      "tool");
    if (f % 5 == 0) ros.PublishOverlay(overlay, "hmd");
    std::this_thread::sleep_for(std::chrono::duration<double>(1.0 / kRateHz));
  }
  rf.regions.clear();
  rf.removed = {1, 2, 3};
  sink.PublishRegions(rf);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // let the last samples travel
  const PublisherStats ps = sink.stats();
  const ros2::Ros2Stats rs = ros.stats();
  EXPECT_EQ(ps.drops, 0);
  EXPECT_EQ(rs.write_timeouts, 0);
  s.published = {{"tp_rig", ps.rigs_written},
                 {"tp_background", ps.backgrounds_written},
                 {"tp_regions", ps.regions_written},
                 {"tp_region_removed", ps.removed_written},
                 // DdsRegionSink's constructor writes a "starting" status before any reader can
                 // have matched its new (volatile) writer: not recordable by anyone.
                 {"tp_status", ps.statuses_written - 1},
                 {"/tp/scene/points", rs.clouds_written},
                 {"/tp/scene/background", rs.backgrounds_written},
                 {"/tf_static", rs.tf_static_written},
                 {"/tf", rs.tf_written},
                 {"camera_info (all cameras)", rs.camera_infos_written},
                 {"/tp/contact_wrench", rs.wrenches_written},
                 {"/tp/overlay/image/compressed", rs.images_written}};
  return s;
}

// A few fields of one of our own messages (omgidl schema), for the peer's independent decoding.
Json OurFields(const std::string& type, const uint8_t* data, size_t size) {
  static const std::map<std::string, const dds_topic_descriptor_t*> descs = {
      {"tp_dds::Region", &tp_dds_Region_desc},
      {"tp_dds::RegionRemoved", &tp_dds_RegionRemoved_desc},
      {"tp_dds::RigCalibration", &tp_dds_RigCalibration_desc},
      {"tp_dds::NodeStatus", &tp_dds_NodeStatus_desc}};
  ros2::CdrSample msg(descs.at(type));
  ros2::DeserializeCdr(data, size, msg.desc(), msg.get(), "message of " + type);
  if (type == "tp_dds::Region") {
    const auto* r = msg.as<tp_dds_Region>();
    return {{"source", r->source},
            {"region_id", r->region_id},
            {"frame_index", r->frame_index},
            {"num_points", r->num_points},
            {"capture_wall_ns", r->capture_wall_ns},
            {"payload_bytes", r->payload._length}};
  }
  if (type == "tp_dds::RegionRemoved") {
    const auto* r = msg.as<tp_dds_RegionRemoved>();
    return {{"source", r->source}, {"region_id", r->region_id}, {"frame_index", r->frame_index}};
  }
  if (type == "tp_dds::RigCalibration") {
    const auto* r = msg.as<tp_dds_RigCalibration>();
    return {{"rig_name", r->rig_name}, {"source", r->source}};
  }
  const auto* r = msg.as<tp_dds_NodeStatus>();
  return {
      {"source", r->source}, {"frames_processed", r->frames_processed}, {"healthy", r->healthy}};
}

// Per topic of the file: the count, and (ROS 2 topics) our decoding of every message; camera_info
// topics are also summed under "camera_info (all cameras)".
// NOLINTNEXTLINE(bugprone-exception-escape): its implicit members (Json, maps) in a test
struct FileContents {
  Counts counts;
  Json expected;  // for mcap_peer.py
  std::vector<double> wrench_x;
  McapScanResult scan;
};

void ReadOurs(const std::string& path, FileContents* out) {
  FileContents& fc = *out;
  std::map<uint16_t, std::string> topic, type;
  fc.expected["topics"] = Json::object();
  fc.scan = ScanMcap(
      path,
      [&](const McapMessageView& m) {
        const std::string& t = topic.at(m.channel_id);
        ++fc.counts[t];
        if (t.find("/camera_info") != std::string::npos) ++fc.counts["camera_info (all cameras)"];
        Json& e = fc.expected["topics"][t];
        e["count"] = e.value("count", 0) + 1;
        if (type.at(m.channel_id).rfind("tp_dds::", 0) == 0) {
          e["fields"].push_back(OurFields(type.at(m.channel_id), m.data, m.size));
          return;
        }
        ros2::CdrSample msg(ros2::FindRos2Type(type.at(m.channel_id)).desc);
        ros2::DeserializeCdr(m.data, m.size, msg.desc(), msg.get(), "message on " + t);
        const Json v = ros2::MessageToJson(type.at(m.channel_id), msg.get());
        e["values"].push_back(v);
        if (t == "/tp/contact_wrench") fc.wrench_x.push_back(v["wrench"]["force"]["x"]);
      },
      [&](const McapChannel& ch, const McapSchema* s) {
        topic[ch.id] = ch.topic;
        const bool ros = s != nullptr && s->encoding == "ros2msg";
        type[ch.id] = s != nullptr ? s->name : "";
        fc.expected["topics"][ch.topic] = {{"count", 0},
                                           {"ros2_type", ros ? Json(s->name) : Json()},
                                           {"values", Json::array()},
                                           {"fields", Json::array()}};
      });
}

std::string RecordPartition(const std::string& what) {
  return "mcap_" + what + "_" + std::to_string(getpid());
}

std::vector<std::string> RecordArgs(const std::string& partition, const std::string& out) {
  return {TP_RECORD, "--partition", partition,      "--ros2-partition", partition,
          "--out",   out,           "--stats-json", out + ".stats.json"};
}

// Runs the peer on `file` with `expected`; returns its JSON (failing the test on a bad exit).
Json RunPeer(const std::string& file, const Json& expected, const std::string& tmp) {
  const std::string exp = tmp + "/expected.json";
  WriteJsonFile(exp, expected, -1);
  SubprocessOptions o;
  o.stdout_path = tmp + "/peer.out";
  o.stderr_path = tmp + "/peer.err";
  Subprocess p({PeerPython(), TP_MCAP_PEER, "check", file, exp}, o);
  const ExitStatus st = p.Wait();
  EXPECT_TRUE(st.exited && st.code == 0) << "mcap_peer.py: " << st.ToString() << "\n"
                                         << ReadText(o.stderr_path);
  return StdoutJson(o.stdout_path);
}

// Every reader read every message of `fc`, and the ROS 2 ones decoded to our values.
void ExpectPeerReadsAll(const Json& peer, const FileContents& fc, bool with_summary) {
  ASSERT_TRUE(peer.is_object()) << "no JSON from the peer";
  const auto total = static_cast<int64_t>(fc.scan.messages);
  int64_t ros2_total = 0;
  for (const auto& [t, e] : fc.expected["topics"].items())
    if (!e["ros2_type"].is_null()) ros2_total += e["count"].get<int64_t>();
  EXPECT_EQ(peer["mcap_stream"]["messages"], total) << "mcap StreamReader (CRCs validated)";
  if (with_summary) {
    EXPECT_EQ(peer["mcap_summary"]["messages"], total) << "Statistics.message_count";
    EXPECT_EQ(peer["mcap_summary"]["chunk_indexes"], peer["mcap_summary"]["chunks"]);
  }
  for (const auto& [t, e] : fc.expected["topics"].items()) {
    const int64_t n = e["count"];
    EXPECT_EQ(peer["mcap_summary"]["channel_counts"].value(t, int64_t{-1}), n) << t;
    EXPECT_EQ(peer["mcap_read"].value(t, int64_t{0}), n) << "mcap seeking reader, " << t;
    EXPECT_EQ(peer["rosbags"]["read"].value(t, int64_t{0}), n) << "rosbags, " << t;
    EXPECT_EQ(peer["mcap_summary"]["message_encodings"][t], "cdr") << t;
    EXPECT_EQ(peer["mcap_summary"]["schema_encodings"][t],
              e["ros2_type"].is_null() ? "omgidl" : "ros2msg")
        << t;
  }
  EXPECT_EQ(peer["mcap_range"]["seek"], peer["mcap_range"]["linear"])
      << "iter_messages(start_time, end_time) through the chunk indexes";
  EXPECT_GT(peer["mcap_range"]["seek"].get<int64_t>(), 0);
  EXPECT_EQ(peer["mcap_ros2"]["decoded"], ros2_total);
  EXPECT_EQ(peer["mcap_ros2"]["mismatches"], 0) << peer["mcap_ros2"]["first_mismatch"];
  EXPECT_EQ(peer["rosbags"]["messages"], total);
  EXPECT_EQ(peer["rosbags"]["decoded"], ros2_total);
  EXPECT_EQ(peer["rosbags"]["mismatches"], 0) << peer["rosbags"]["first_mismatch"];
  EXPECT_EQ(peer["rosbags"]["types"]["/tf"], "tf2_msgs/msg/TFMessage");
  EXPECT_EQ(peer["rosbags_omgidl"]["decoded"], total - ros2_total)
      << "our own topics, decoded by rosbags from the file's omgidl schema";
  EXPECT_EQ(peer["rosbags_omgidl"]["mismatches"], 0) << peer["rosbags_omgidl"]["first_mismatch"];
}

TEST(McapRecord, LiveSessionEveryMessageInTheFileAndReadByThreeReaders) {
  const std::string tmp = tp::testing::MakeTempDir("mcap_e2e");
  const std::string partition = RecordPartition("e2e");
  const std::string file = tmp + "/session.mcap";
  SubprocessOptions o;
  o.stdout_path = tmp + "/record.out";
  o.stderr_path = tmp + "/record.err";
  Subprocess rec(RecordArgs(partition, file), o);
  const Session s = PublishSession(partition, kFrames);
  rec.Signal(SIGINT);
  const ExitStatus st = rec.Wait();
  ASSERT_TRUE(st.exited && st.code == 0) << st.ToString() << "\n" << ReadText(o.stderr_path);

  FileContents fc;
  ReadOurs(file, &fc);
  EXPECT_FALSE(fc.scan.damaged()) << fc.scan.damage;
  EXPECT_TRUE(fc.scan.footer);
  int64_t published = 0;
  for (const auto& [t, n] : s.published) {
    EXPECT_EQ(fc.counts.count(t) ? fc.counts.at(t) : 0, n) << "messages published on " << t;
    published += n;
  }
  EXPECT_EQ(static_cast<int64_t>(fc.scan.messages), published);
  EXPECT_EQ(fc.wrench_x, s.wrench_x) << "the wrenches' force.x, in order";
  // ROS 2 names and schemas as rosbag2 writes them.
  std::map<std::string, std::string> schema_of;
  for (const auto& [id, ch] : fc.scan.channels)
    schema_of[ch.topic] = fc.scan.schemas.at(ch.schema_id).name;
  EXPECT_EQ(schema_of["/tf"], "tf2_msgs/msg/TFMessage");
  EXPECT_EQ(schema_of["/tp/scene/points"], "sensor_msgs/msg/PointCloud2");
  EXPECT_EQ(schema_of["tp_regions"], "tp_dds::Region");
  EXPECT_EQ(fc.scan.profile, "ros2");

  const Json stats = ReadJsonFile(file + ".stats.json");
  EXPECT_EQ(stats["messages"], published);
  EXPECT_EQ(stats["dds_lost"], 0);
  std::printf("[ recorder ] %s\n", DumpJson(stats["per_second"], -1).c_str());
  RecordProperty("recorder_cpu_fraction",
                 std::to_string(stats["cpu_fraction_of_one_core"].get<double>()));

  if (!PeerReady())
    TP_SKIP_OR_FAIL("independent readers (mcap, mcap-ros2-support, rosbags) not installed: "
                    << PeerPython() << " is missing; run scripts/py_readers.sh BUILD_DIR (ctest's "
                    << "ros2_py_readers_setup)");
  ExpectPeerReadsAll(RunPeer(file, fc.expected, tmp), fc, true);
}

TEST(McapRecord, KilledRecordingKeepsCompleteChunksAndIsRepaired) {
  const std::string tmp = tp::testing::MakeTempDir("mcap_kill");
  const std::string partition = RecordPartition("kill");
  const std::string file = tmp + "/killed.mcap";
  std::vector<std::string> args = RecordArgs(partition, file);
  args.insert(args.end(), {"--flush", "0.2"});
  SubprocessOptions o;
  o.stdout_path = tmp + "/record.out";
  o.stderr_path = tmp + "/record.err";
  Subprocess rec(args, o);
  // Killed in the middle of the session: after the discovery wait and about half the frames.
  Session s;
  std::thread publisher([&] { s = PublishSession(partition, kFrames); });
  std::this_thread::sleep_for(
      std::chrono::duration<double>(kDiscoveryWaitS + 0.5 * kFrames / kRateHz));
  const ExitStatus st = rec.Kill();
  publisher.join();
  EXPECT_EQ(st.signal, SIGKILL);
  McapSummary summary;
  std::string why;
  EXPECT_FALSE(ReadMcapSummary(file, &summary, &why)) << "a killed recording has no summary";

  const std::string fixed = tmp + "/fixed.mcap";
  SubprocessOptions ro;
  ro.stdout_path = tmp + "/repair.out";
  ro.stderr_path = tmp + "/repair.err";
  Subprocess repair({TP_RECORD, "--repair", file, fixed}, ro);
  const ExitStatus rs = repair.Wait();
  ASSERT_TRUE(rs.exited && rs.code == 0) << rs.ToString() << ReadText(ro.stderr_path);
  const Json rep = StdoutJson(ro.stdout_path);
  const std::string report = ReadText(ro.stderr_path);
  EXPECT_NE(report.find("damage at offset"), std::string::npos) << report;
  EXPECT_NE(report.find("complete chunks"), std::string::npos) << report;
  std::printf("[ repair ] %s", report.c_str());
  // Chunks closed every 0.2 s before the kill survive; what came later did not arrive.
  EXPECT_GE(rep["chunks"].get<int64_t>(), 1);
  FileContents fc;
  ReadOurs(fixed, &fc);
  EXPECT_FALSE(fc.scan.damaged()) << fc.scan.damage;
  EXPECT_EQ(static_cast<int64_t>(fc.scan.messages), rep["messages"].get<int64_t>());
  const int64_t frames_kept = fc.counts.count("tp_status") ? fc.counts.at("tp_status") : 0;
  EXPECT_GE(frames_kept, 1) << "frames whose status survived the kill";
  EXPECT_LT(frames_kept, s.published.at("tp_status")) << "the recorder was killed mid-session";
  // The frames are written in order (regions, then status): every frame with a status has its
  // regions.
  EXPECT_GE(fc.counts["tp_regions"], kRegions * frames_kept);
  EXPECT_EQ(fc.counts["tp_rig"], 1);
  if (!PeerReady())
    TP_SKIP_OR_FAIL("independent readers (mcap, mcap-ros2-support, rosbags) not installed: "
                    << PeerPython() << " is missing; run scripts/py_readers.sh BUILD_DIR");
  ExpectPeerReadsAll(RunPeer(fixed, fc.expected, tmp), fc, true);
}

// Per topic, the payloads of a file in order.
std::map<std::string, std::vector<std::vector<uint8_t>>> Payloads(const std::string& path,
                                                                  McapScanResult* scan) {
  std::map<uint16_t, std::string> topic;
  std::map<std::string, std::vector<std::vector<uint8_t>>> out;
  *scan = ScanMcap(
      path,
      [&](const McapMessageView& m) {
        out[topic.at(m.channel_id)].emplace_back(m.data, m.data + m.size);
      },
      [&](const McapChannel& ch, const McapSchema*) { topic[ch.id] = ch.topic; });
  return out;
}

// Records with tp_record on `partition` while `tp_replay --mcap file` plays into it.
struct Replayed {
  ExitStatus replay;
  std::string replay_err;
  std::string file;
};
Replayed ReplayInto(const std::string& file, const std::string& partition, const std::string& tmp,
                    const std::string& name) {
  Replayed r;
  r.file = tmp + "/" + name + ".mcap";
  SubprocessOptions o;
  o.stdout_path = tmp + "/" + name + "_record.out";
  o.stderr_path = tmp + "/" + name + "_record.err";
  Subprocess rec(RecordArgs(partition, r.file), o);
  SubprocessOptions po;
  po.stdout_path = tmp + "/" + name + "_replay.out";
  po.stderr_path = tmp + "/" + name + "_replay.err";
  // --wait: the recorder matches the replay's writers before the first (volatile) message.
  Subprocess replay(
      {TP_REPLAY, "--mcap", file, "--partition", partition, "--ros2-partition", partition,
       "--speed", "4", "--wait", std::to_string(kDiscoveryWaitS), "--json"},
      po);
  r.replay = replay.Wait();
  r.replay_err = ReadText(po.stderr_path);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  rec.Signal(SIGINT);
  const ExitStatus st = rec.Wait();
  EXPECT_TRUE(st.exited && st.code == 0) << st.ToString() << ReadText(o.stderr_path);
  return r;
}

// Part 4: a recorded session played back by `tp_replay --mcap` and recorded again holds the same
// messages, byte for byte, topic by topic.
TEST(McapReplay, RecordedSessionReplaysByteForByte) {
  const std::string tmp = tp::testing::MakeTempDir("mcap_replay");
  const std::string p1 = RecordPartition("replay_src"), p2 = RecordPartition("replay_dst");
  const std::string file = tmp + "/session.mcap";
  {
    SubprocessOptions o;
    o.stdout_path = tmp + "/record.out";
    o.stderr_path = tmp + "/record.err";
    Subprocess rec(RecordArgs(p1, file), o);
    PublishSession(p1, kFrames);
    rec.Signal(SIGINT);
    ASSERT_EQ(rec.Wait().code, 0);
  }
  const Replayed r = ReplayInto(file, p2, tmp, "replayed");
  ASSERT_TRUE(r.replay.exited && r.replay.code == 0) << r.replay.ToString() << r.replay_err;
  McapScanResult a, b;
  const auto original = Payloads(file, &a);
  const auto replayed = Payloads(r.file, &b);
  EXPECT_GT(a.messages, 100U);
  EXPECT_EQ(b.messages, a.messages);
  for (const auto& [topic, payloads] : original) {
    ASSERT_TRUE(replayed.count(topic)) << topic << " not replayed";
    EXPECT_EQ(replayed.at(topic).size(), payloads.size()) << topic;
    EXPECT_TRUE(replayed.at(topic) == payloads) << topic << ": payloads differ";
  }
}

// A file of 60 /tf messages 10 ms apart (translation x = index), 10 per chunk; returns the
// offset where each chunk's message indexes end.
std::vector<uint64_t> WriteTfFile(const std::string& whole) {
  std::vector<uint64_t> chunk_end;
  {
    McapWriter w(whole);
    const uint16_t s = w.AddSchema("tf2_msgs/msg/TFMessage", "ros2msg",
                                   ros2::Ros2MsgSchema("tf2_msgs/msg/TFMessage"));
    const uint16_t c = w.AddChannel(s, "/tf", "cdr",
                                    {{"offered_qos_profiles",
                                      "- history: 3\n  depth: 0\n  "
                                      "reliability: 1\n  durability: 2"}});
    ros2::CdrSample msg(&tf2_msgs_msg_dds__TFMessage__desc);
    for (int k = 0; k < 60; ++k) {
      const int64_t t = 1'700'000'000'000'000'000LL + 10'000'000LL * k;
      ros2::ToTfMessage({{ros2::kWorldFrame, "robot",
                          Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(k, 0, 0))}},
                        t, &msg);
      const std::vector<uint8_t> b = ros2::SerializeCdr(msg.get(), msg.desc());
      w.AddMessage(c, static_cast<uint32_t>(k + 1), static_cast<uint64_t>(t),
                   static_cast<uint64_t>(t), b.data(), b.size());
      if (k % 10 == 9) {
        w.FlushChunk();
        chunk_end.push_back(w.stats().file_bytes);
      }
    }
    w.Close();
  }
  return chunk_end;
}

// Bad input: a file cut in the middle replays every message before the damage, then fails with
// exit code 3 and an error naming the offset and the record.
TEST(McapReplay, TruncatedFileReplaysWhatPrecedesTheDamage) {
  const std::string tmp = tp::testing::MakeTempDir("mcap_replay_cut");
  // A file of our own: 6 chunks of /tf messages (ROS 2), no DDS needed to make it.
  const std::string whole = tmp + "/whole.mcap";
  const std::vector<uint64_t> chunk_end = WriteTfFile(whole);
  // Cut in the middle of the fourth chunk: three chunks (30 messages) precede the damage.
  std::ifstream in(whole, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  const std::string cut = tmp + "/cut.mcap";
  {
    std::ofstream out(cut, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>((chunk_end[2] + chunk_end[3]) / 2));
  }
  const Replayed r = ReplayInto(cut, RecordPartition("replay_cut"), tmp, "cut_replayed");
  EXPECT_TRUE(r.replay.exited && r.replay.code == 3) << r.replay.ToString();
  const std::string offset =
      "offset " + std::to_string(chunk_end[2]) + ": Chunk record (opcode 0x06)";
  EXPECT_NE(r.replay_err.find("tp_replay: error: " + cut + ": " + offset), std::string::npos)
      << r.replay_err;
  McapScanResult got;
  const auto replayed = Payloads(r.file, &got);
  EXPECT_EQ(got.messages, 30U) << "the three complete chunks before the damage";
  // Not MCAP at all: exit 3 naming the file, nothing played.
  std::ofstream(tmp + "/text.mcap") << "not mcap";
  SubprocessOptions o;
  o.stderr_path = tmp + "/text.err";
  o.stdout_path = tmp + "/text.out";
  Subprocess bad({TP_REPLAY, "--mcap", tmp + "/text.mcap", "--wait", "0"}, o);
  EXPECT_EQ(bad.Wait().code, 3);
  EXPECT_NE(ReadText(o.stderr_path).find("text.mcap': offset 0: not an MCAP file"),
            std::string::npos)
      << ReadText(o.stderr_path);
}

// --seek skips the first 0.3 s of log time (30 of the 60 messages); --loop plays the rest again
// and again, in order, until SIGINT.
TEST(McapReplay, SeekAndLoop) {
  const std::string tmp = tp::testing::MakeTempDir("mcap_replay_loop");
  const std::string file = tmp + "/tf.mcap";
  WriteTfFile(file);
  McapScanResult a;
  const std::vector<std::vector<uint8_t>> original = Payloads(file, &a)["/tf"];
  const std::string partition = RecordPartition("replay_loop");
  const std::string out = tmp + "/looped.mcap";
  SubprocessOptions o;
  o.stdout_path = tmp + "/record.out";
  o.stderr_path = tmp + "/record.err";
  Subprocess rec(RecordArgs(partition, out), o);
  SubprocessOptions po;
  po.stdout_path = tmp + "/replay.out";
  po.stderr_path = tmp + "/replay.err";
  Subprocess replay({TP_REPLAY, "--mcap", file, "--ros2-partition", partition, "--seek", "0.3",
                     "--loop", "--wait", std::to_string(kDiscoveryWaitS), "--json"},
                    po);
  // tp_replay loads the acquisition stack's libraries first (about 1 s here); its first line comes
  // when the writers exist, then --wait, then the passes: 0.29 s of log time each at speed 1,
  // about three in 1 s.
  for (int i = 0; i < 300 && ReadText(po.stderr_path).find("looping") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::duration<double>(kDiscoveryWaitS + 1.0));
  replay.Signal(SIGINT);
  const ExitStatus rs = replay.Wait();
  EXPECT_TRUE(rs.exited && rs.code == 0) << rs.ToString() << ReadText(po.stderr_path);
  const Json rep = StdoutJson(po.stdout_path);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  rec.Signal(SIGINT);
  ASSERT_EQ(rec.Wait().code, 0);
  McapScanResult b;
  const std::vector<std::vector<uint8_t>> looped = Payloads(out, &b)["/tf"];
  EXPECT_GE(rep["loops"].get<int64_t>(), 2);
  EXPECT_EQ(static_cast<int64_t>(looped.size()), rep["messages_played"].get<int64_t>());
  EXPECT_GE(looped.size(), 60U);
  int out_of_order = 0;
  for (size_t i = 0; i < looped.size(); ++i)
    if (looped[i] != original.at(30 + i % 30)) ++out_of_order;
  EXPECT_EQ(out_of_order, 0) << "message i is the file's message 30 + (i mod 30)";
}

TEST(McapRecord, CommandLineErrors) {
  const std::string tmp = tp::testing::MakeTempDir("mcap_cli");
  auto run = [&](const std::vector<std::string>& a, std::string* err) {
    SubprocessOptions o;
    o.stdout_path = tmp + "/out";
    o.stderr_path = tmp + "/err";
    std::vector<std::string> argv = {TP_RECORD};
    argv.insert(argv.end(), a.begin(), a.end());
    Subprocess p(argv, o);
    const ExitStatus st = p.Wait();
    *err = ReadText(o.stderr_path);
    return st.exited ? st.code : -1;
  };
  std::string err;
  EXPECT_EQ(run({"--help"}, &err), 0);
  EXPECT_EQ(run({"--repair", "a.mcap"}, &err), 2);
  EXPECT_NE(err.find("--repair needs IN OUT"), std::string::npos) << err;
  EXPECT_EQ(run({"--compression", "lz4"}, &err), 2);
  EXPECT_NE(err.find("--compression 'lz4'"), std::string::npos) << err;
  {
    std::ofstream f(tmp + "/not.mcap");
    f << "plain text, not MCAP";
  }
  EXPECT_EQ(run({"--repair", tmp + "/not.mcap", tmp + "/o.mcap"}, &err), 3);
  EXPECT_NE(err.find("not.mcap': offset 0: not an MCAP file"), std::string::npos) << err;
  EXPECT_EQ(run({"--info", tmp + "/not.mcap"}, &err), 3);
  EXPECT_NE(err.find("not an MCAP file"), std::string::npos) << err;
}

}  // namespace
}  // namespace tp::transport::mcap
