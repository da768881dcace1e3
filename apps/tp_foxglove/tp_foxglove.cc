// tp_foxglove: what is published on a DDS domain, live in Foxglove (issue 18 part 5), over the
// Foxglove WebSocket protocol (transport/foxglove/dds_foxglove_bridge.h for the topics).
//
//   tp_foxglove                                 # ws://127.0.0.1:8765, domain 0, partition tp
//   tp_foxglove --domain 61 --partition lab --port 8765 --duration 60
//   tp_foxglove --address 0.0.0.0               # every interface (the default is loopback only)
// Then in Foxglove: "Open connection" -> Foxglove WebSocket -> ws://localhost:8765.
//
// Progress: one line per second on stderr (clients, messages forwarded, MB/s, drops, per topic).
// At the end (SIGINT/SIGTERM or --duration) a JSON summary with --json.
// Exit codes: 0 ok; 1 failure (DDS, the port is taken); 2 usage; 3 bad input (a bad option value).
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <string>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "transport/dds_participant.h"
#include "transport/foxglove/dds_foxglove_bridge.h"
#include "transport/foxglove/foxglove_live_view.h"

using namespace tp;
using namespace tp::transport;
using namespace tp::transport::foxglove;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_foxglove",
                 "Serves what is published on a DDS domain (our topics and the ROS 2 ones) to "
                 "Foxglove over the Foxglove WebSocket protocol (foxglove.websocket.v1).");
  DdsOptions dds;
  BridgeOptions bo;
  LiveViewOptions lv;
  double duration = 0;
  int max_queue = static_cast<int>(lv.server.max_queue_messages);
  bool json = false, quiet = false;
  args.AddInt("--port", &lv.server.port, "PORT", "WebSocket port (0: any free port)");
  args.AddString("--address", &lv.server.address, "IPV4",
                 "address to bind (default 127.0.0.1: this machine only)");
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition of our topics");
  args.AddString("--ros2-partition", &bo.ros2_partition, "NAME",
                 "partition of the ROS 2 topics (default none, as ROS 2)");
  args.AddString("--config", &dds.config, "XML|URI", "Cyclone DDS configuration");
  args.AddDouble("--duration", &duration, "S", "seconds to serve (0: until SIGINT/SIGTERM)");
  args.AddInt("--max-queue", &max_queue, "N",
              "messages queued per client before the oldest are dropped");
  args.AddInt("--jpeg-quality", &lv.jpeg_quality, "Q", "overlay JPEG quality, 1..100");
  args.AddFlag("--json", &json, "print the end-of-run summary JSON on stdout");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (duration < 0) {
    std::fprintf(stderr, "tp_foxglove: --duration must be >= 0\n%s", args.Usage().c_str());
    return kExitUsage;
  }
  if (max_queue < 1) {
    std::fprintf(stderr, "tp_foxglove: --max-queue must be >= 1\n%s", args.Usage().c_str());
    return kExitUsage;
  }
  lv.server.max_queue_messages = static_cast<size_t>(max_queue);
  lv.server.name = "tp_foxglove";

  return RunWithExitCodes("tp_foxglove", [&]() -> int {
    dds.Check();
    lv.Check();
    bo.Check();
    DdsParticipant participant(dds);
    FoxgloveLiveView view(lv);
    DdsFoxgloveBridge bridge(participant, view, bo);
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    if (!quiet)
      std::fprintf(stderr,
                   "[tp_foxglove] serving ws://%s:%d (Foxglove: Open connection -> Foxglove "
                   "WebSocket) from domain %d, partition '%s' (ROS 2: %s)\n",
                   lv.server.address.c_str(), view.port(), dds.domain_id, dds.partition.c_str(),
                   bo.ros2_partition.empty() ? "no partition" : bo.ros2_partition.c_str());
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    auto last_tick = t0;
    int64_t last_bytes = 0;
    auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    while (!g_stop && (duration <= 0 || elapsed() < duration)) {
      bridge.Poll(0.02);
      const auto now = Clock::now();
      const double dt = std::chrono::duration<double>(now - last_tick).count();
      if (dt >= 1.0 && !quiet) {
        const FoxgloveServerStats s = view.server().stats();
        std::string line;
        for (const BridgedTopic& t : bridge.Topics())
          line += " " + t.topic + " " + std::to_string(t.messages);
        std::fprintf(stderr,
                     "[tp_foxglove] %.0f s: %zu clients, %lld messages (%.2f MB/s in), %lld "
                     "dropped:%s\n",
                     elapsed(), s.clients.size(), static_cast<long long>(bridge.messages()),
                     1e-6 * static_cast<double>(bridge.bytes() - last_bytes) / dt,
                     static_cast<long long>(s.dropped), line.c_str());
        last_bytes = bridge.bytes();
        last_tick = now;
      }
    }
    const FoxgloveServerStats s = view.server().stats();
    if (json) {
      Json j;
      j["port"] = view.port();
      j["wall_s"] = elapsed();
      j["messages"] = bridge.messages();
      j["bytes"] = bridge.bytes();
      j["connections"] = s.connections;
      j["dropped"] = s.dropped;
      j["handshakes_rejected"] = s.handshakes_rejected;
      Json topics = Json::object();
      for (const BridgedTopic& t : bridge.Topics())
        topics[t.topic] = {{"from", t.dds_topic}, {"type", t.type}, {"messages", t.messages}};
      j["topics"] = topics;
      std::printf("%s\n", DumpJson(j).c_str());
    }
    return kExitOk;
  });
}
