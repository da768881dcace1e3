// tp_ros2_echo: what a ROS 2 machine would see of our ROS 2 topics (transport/ros2/ros2_bridge.h),
// without ROS 2: subscribes on the ROS 2 DDS names (rt/...), takes the serialised samples, decodes
// them with our ROS 2 types and prints a summary per topic. The CameraInfo topics are found from
// the camera frames that /tf_static names.
//
//   tp_ros2_echo --duration 5 --json            # domain 0, no partition (what ROS 2 uses)
//   tp_ros2_echo --duration 120 &  ...; kill -TERM $!    # SIGINT/SIGTERM: stop and print
//
// Exit codes: 0 ok (also when nothing arrived: see the counts), 1 failure (a sample that does not
// decode is counted, not fatal), 2 usage.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "transport/dds_participant.h"
#include "transport/ros2/ros2_bridge.h"
#include "transport/ros2/ros2_json.h"
#include "transport/ros2/ros2_types.h"

using namespace tp;
using namespace tp::transport;
using namespace tp::transport::ros2;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct Topic {
  std::string name, type;
  std::unique_ptr<RawCdrReader> reader;
  int64_t count = 0, bytes = 0, decode_errors = 0;
  Json last;
  std::string last_error;
};

// The message as JSON with large uint8[] fields replaced by their length.
Json Brief(const Json& msg) {
  Json j = msg;
  if (j.contains("data") && j["data"].is_string())
    j["data"] = Json{{"bytes", j["data"].get_ref<const std::string&>().size() / 2}};
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_ros2_echo",
                 "Subscribes to the tele-presence ROS 2 topics (rt/...) and prints what arrives.");
  int domain = 0;
  double duration = 5.0;
  std::string partition;
  bool json = false, quiet = false;
  args.AddInt("--domain", &domain, "ID", "DDS domain id (ROS_DOMAIN_ID)");
  args.AddString("--partition", &partition, "NAME",
                 "DDS partition (default none, as ROS 2; tests use their own)");
  args.AddDouble("--duration", &duration, "S", "listen this long (seconds)");
  args.AddFlag("--json", &json, "print the summary as JSON on stdout");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (duration <= 0) {
    std::fprintf(stderr, "tp_ros2_echo: --duration must be > 0\n");
    return kExitUsage;
  }
  return RunWithExitCodes("tp_ros2_echo", [&]() -> int {
    DdsOptions dopt;
    dopt.domain_id = domain;
    DdsParticipant participant(dopt);
    std::map<std::string, Topic> topics;
    auto add = [&](const std::string& name, const std::string& type, bool latched) {
      if (topics.count(name)) return;
      Topic& t = topics[name];
      t.name = name;
      t.type = type;
      t.reader = std::make_unique<RawCdrReader>(participant, name, type, partition, latched);
    };
    add(kTfStaticTopic, "tf2_msgs/msg/TFMessage", true);
    add(kTfTopic, "tf2_msgs/msg/TFMessage", false);
    add(kScenePointsTopic, "sensor_msgs/msg/PointCloud2", false);
    add(kSceneBackgroundTopic, "sensor_msgs/msg/PointCloud2", true);
    add(kWrenchTopic, "geometry_msgs/msg/WrenchStamped", false);
    add(kOverlayTopic, "sensor_msgs/msg/CompressedImage", false);
    std::set<std::string> frames;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    if (!quiet) std::fprintf(stderr, "[tp_ros2_echo] listening\n");
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration);
    while (std::chrono::steady_clock::now() < end) {
      std::vector<std::string> new_cameras;
      for (auto& [name, t] : topics) {
        std::vector<std::vector<uint8_t>> samples;
        t.reader->Take(0.02, &samples);
        for (const std::vector<uint8_t>& s : samples) {
          ++t.count;
          t.bytes += static_cast<int64_t>(s.size());
          try {
            CdrSample msg(t.reader->type().desc);
            DeserializeCdr(s.data(), s.size(), msg.desc(), msg.get(), "sample on " + name);
            t.last = Brief(MessageToJson(t.type, msg.get()));
            if (name == kTfStaticTopic)
              for (const Json& tr : t.last["transforms"]) {
                const std::string child = tr["child_frame_id"];
                if (frames.insert(child).second && tr["header"]["frame_id"] == kWorldFrame)
                  new_cameras.push_back(child);
              }
          } catch (const InputError& e) {
            ++t.decode_errors;
            t.last_error = e.what();
          }
        }
      }
      for (const std::string& c : new_cameras)
        add(CameraInfoTopic(c), "sensor_msgs/msg/CameraInfo", true);
      if (g_stop) break;  // after a last pass over every reader
    }
    Json out;
    out["domain"] = domain;
    out["partition"] = partition;
    int64_t errors = 0;
    for (const auto& [name, t] : topics) {
      Json j;
      j["dds_topic"] = DdsTopicName(name);
      j["dds_type"] = t.reader->type().desc->m_typename;
      j["count"] = t.count;
      j["bytes"] = t.bytes;
      j["decode_errors"] = t.decode_errors;
      if (!t.last_error.empty()) j["last_error"] = t.last_error;
      if (t.count > t.decode_errors) j["last"] = t.last;
      out["topics"][name] = j;
      errors += t.decode_errors;
      if (!quiet)
        std::fprintf(stderr, "[tp_ros2_echo] %-36s %-36s %6lld messages %10lld bytes\n",
                     name.c_str(), t.type.c_str(), static_cast<long long>(t.count),
                     static_cast<long long>(t.bytes));
    }
    out["decode_errors"] = errors;
    if (json) std::printf("%s\n", DumpJson(out).c_str());
    return kExitOk;
  });
}
