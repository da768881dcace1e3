// tp_listen: subscribes to the remote scene and prints what arrives: per source, regions per
// second, latency (take time minus the writer's timestamp; meaningful on one host or with
// synchronised clocks), sizes, rejections and drops; node liveliness changes as they happen.
// Optionally writes the received scene (backgrounds and latest regions) to a PLY file at the end.
//
//   tp_listen --duration 10
//   tp_listen --domain 3 --partition lab --sources t0,t1 --ply out/scene.ply --json
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <sstream>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "transport/region_subscriber.h"

using namespace tp;
using namespace tp::transport;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

double MonotonicNow() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

struct SourceLog {
  int64_t regions = 0, bytes = 0, points = 0, window_regions = 0, window_bytes = 0;
  std::vector<double> latency_s;
  double first_region_t = -1, last_region_t = -1, dead_t = -1, alive_t = -1;
  int dead_events = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_listen",
                 "Subscribes to the tele-presence DDS topics and reports what arrives.");
  DdsOptions dds;
  std::string sources, ply;
  double duration = 0;
  bool any_source = false, json = false, quiet = false;
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition");
  args.AddString("--config", &dds.config, "XML|URI",
                 "Cyclone configuration (default: $CYCLONEDDS_URI, else loopback)");
  args.AddString("--sources", &sources, "A,B",
                 "accepted sources (default: the triples of the received rigs)");
  args.AddFlag("--any-source", &any_source, "accept regions from every source");
  args.AddDouble("--duration", &duration, "S", "seconds to listen (0: until a signal)");
  args.AddString("--ply", &ply, "FILE", "write the received scene to this PLY file at the end");
  args.AddFlag("--json", &json,
               "print a JSON summary on stdout at the end (times are CLOCK_MONOTONIC s)");
  args.AddFlag("--quiet", &quiet, "no per-second lines on stderr");
  if (int code = args.Parse(argc, argv); code >= 0) return code;

  return RunWithExitCodes("tp_listen", [&]() -> int {
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    const double t_start = MonotonicNow();
    DdsParticipant participant(dds);
    std::map<std::string, SourceLog> log;
    double rig_t = -1, background_t = -1;
    SubscriberCallbacks chain;
    chain.on_region = [&](const acq::PointRegion& r, const RegionInfo& info) {
      SourceLog& s = log[r.source];
      const double now = MonotonicNow();
      if (s.first_region_t < 0) s.first_region_t = now;
      s.last_region_t = now;
      ++s.regions;
      ++s.window_regions;
      s.bytes += static_cast<int64_t>(info.payload_bytes);
      s.window_bytes += static_cast<int64_t>(info.payload_bytes);
      s.points += r.num_points();
      if (s.latency_s.size() < 1000000) s.latency_s.push_back(info.latency_s);
    };
    chain.on_rig = [&](const Rig& rig, const std::string& source) {
      if (rig_t < 0) rig_t = MonotonicNow();
      if (!quiet)
        std::fprintf(stderr, "tp_listen: rig '%s' from '%s' (%d cameras)\n", rig.name().c_str(),
                     source.c_str(), rig.num_cameras());
    };
    chain.on_background = [&](const acq::PointRegion& r, const RegionInfo&) {
      if (background_t < 0) background_t = MonotonicNow();
      if (!quiet)
        std::fprintf(stderr, "tp_listen: background of '%s' (%d points)\n", r.source.c_str(),
                     r.num_points());
    };
    chain.on_liveliness = [&](const std::string& source, bool alive) {
      SourceLog& s = log[source];
      const double now = MonotonicNow();
      if (alive) {
        if (s.alive_t < 0) s.alive_t = now;
      } else {
        ++s.dead_events;
        if (s.dead_t < 0) s.dead_t = now;
      }
      if (!quiet)
        std::fprintf(stderr, "tp_listen: %.3f s: node '%s' %s\n", now - t_start, source.c_str(),
                     alive ? "alive" : "DEAD");
    };
    ReceivedScene scene;
    SubscriberOptions so;
    so.sources = SplitList(sources);
    so.accept_any_source = any_source;
    RegionSubscriber sub(participant, so, scene.Callbacks(chain));
    if (!quiet)
      std::fprintf(stderr, "tp_listen: %s, domain %d, partition '%s'\n",
                   participant.config_source().c_str(), dds.domain_id, dds.partition.c_str());
    double next_print = t_start + 1.0;
    while (!g_stop && (duration <= 0 || MonotonicNow() - t_start < duration)) {
      sub.Poll(0.05);
      const double now = MonotonicNow();
      if (now >= next_print) {
        if (!quiet) {
          for (auto& [source, s] : log) {
            std::vector<double> recent(
                s.latency_s.end() - std::min<size_t>(s.latency_s.size(), s.window_regions),
                s.latency_s.end());
            std::fprintf(stderr,
                         "tp_listen: %.1f s %s: %lld regions/s, %.2f MB/s, latency p50 %.3f ms, "
                         "rejected %lld, lost %lld\n",
                         now - t_start, source.c_str(), static_cast<long long>(s.window_regions),
                         s.window_bytes / 1e6, Percentile(recent, 0.5) * 1e3,
                         static_cast<long long>(sub.stats().rejected_total()),
                         static_cast<long long>(sub.stats().samples_lost));
            s.window_regions = s.window_bytes = 0;
          }
        }
        next_print += 1.0;
      }
    }
    if (!ply.empty()) {
      std::vector<Eigen::Vector3f> points;
      std::vector<acq::Rgb8> colors;
      scene.Collect(&points, &colors);
      acq::WritePly(ply, points, colors);
      if (!quiet)
        std::fprintf(stderr, "tp_listen: wrote %zu points to %s\n", points.size(), ply.c_str());
    }
    if (json) {
      const SubscriberStats& st = sub.stats();
      Json j;
      j["start_s"] = t_start;
      j["end_s"] = MonotonicNow();
      j["rig_s"] = rig_t;
      j["background_s"] = background_t;
      j["regions"] = st.regions;
      j["removed"] = st.removed;
      j["samples_lost"] = st.samples_lost;
      j["deadline_missed"] = st.deadline_missed;
      j["nodes_lost"] = st.nodes_lost;
      Json& rejected = j["rejected"];
      for (int k = 1; k < kNumDecodeStatus; ++k)
        rejected[DecodeStatusName(static_cast<DecodeStatus>(k))] = st.rejected[k];
      j["in_scene"] = scene.regions.size();
      Json& sources_json = j["sources"];
      sources_json = Json::object();
      for (const auto& [source, s] : log) {
        Json& o = sources_json[source];
        o["regions"] = s.regions;
        o["distinct_ids"] =
            scene.region_ids_seen.count(source) ? scene.region_ids_seen.at(source).size() : 0;
        o["bytes"] = s.bytes;
        o["points"] = s.points;
        o["latency_p50_ms"] = Percentile(s.latency_s, 0.5) * 1e3;
        o["latency_p99_ms"] = Percentile(s.latency_s, 0.99) * 1e3;
        o["first_region_s"] = s.first_region_t;
        o["last_region_s"] = s.last_region_t;
        o["alive_s"] = s.alive_t;
        o["dead_s"] = s.dead_t;
        o["dead_events"] = s.dead_events;
      }
      std::printf("%s\n", DumpJson(j).c_str());
    }
    return kExitOk;
  });
}
