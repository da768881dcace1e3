// tp_listen: subscribes to the remote scene and prints what arrives: per source, regions per
// second, the capture age (take time minus the region's capture stamp) and the DDS latency (take
// time minus the writer's timestamp), both meaningful on one host or with synchronised clocks
// (transport/region_subscriber.h RegionInfo), sizes, rejections and drops; node liveliness changes
// as they happen. In --json: per source p50/p95/p99 of capture -> write, write -> take and
// capture -> take (ms), and the regions without a capture stamp or with one in the future.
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
  std::vector<double> latency_s;  // write -> take, every region
  // Regions with a believable capture stamp only (RegionInfo::capture_known()).
  std::vector<double> capture_to_write_s, capture_to_take_s;
  int64_t unknown_capture = 0, clock_skew = 0;
  size_t window_capture = 0;  // capture ages added since the last per-second line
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
      if (info.clock_skew) {
        ++s.clock_skew;
      } else if (!info.capture_known()) {
        ++s.unknown_capture;
      } else if (s.capture_to_take_s.size() < 1000000) {
        s.capture_to_write_s.push_back(info.capture_to_write_s);
        s.capture_to_take_s.push_back(info.capture_to_take_s());
        ++s.window_capture;
      }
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
            std::vector<double> age(
                s.capture_to_take_s.end() - std::min(s.capture_to_take_s.size(), s.window_capture),
                s.capture_to_take_s.end());
            char age_text[64] = "unknown";  // no stamped region in this second
            if (!age.empty())
              std::snprintf(age_text, sizeof(age_text), "%.3f ms", Percentile(age, 0.5) * 1e3);
            std::fprintf(stderr,
                         "tp_listen: %.1f s %s: %lld regions/s, %.2f MB/s, capture age p50 %s, "
                         "latency p50 %.3f ms, rejected %lld, lost %lld, clock skew %lld\n",
                         now - t_start, source.c_str(), static_cast<long long>(s.window_regions),
                         s.window_bytes / 1e6, age_text, Percentile(recent, 0.5) * 1e3,
                         static_cast<long long>(sub.stats().rejected_total()),
                         static_cast<long long>(sub.stats().samples_lost),
                         static_cast<long long>(s.clock_skew));
            s.window_regions = s.window_bytes = 0;
            s.window_capture = 0;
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
      j["unknown_capture"] = st.unknown_capture;
      j["clock_skew"] = st.clock_skew;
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
        // The parts of the capture age (null when no region had a believable stamp).
        auto ms = [](const std::vector<double>& v, double p) {
          return v.empty() ? Json(nullptr) : Json(Percentile(v, p) * 1e3);
        };
        o["with_capture"] = s.capture_to_take_s.size();
        o["unknown_capture"] = s.unknown_capture;
        o["clock_skew"] = s.clock_skew;
        for (const auto& [name, p] :
             {std::pair<const char*, double>{"p50", 0.5}, {"p95", 0.95}, {"p99", 0.99}}) {
          o[std::string("capture_to_write_") + name + "_ms"] = ms(s.capture_to_write_s, p);
          o[std::string("write_to_take_") + name + "_ms"] = ms(s.latency_s, p);
          o[std::string("capture_to_take_") + name + "_ms"] = ms(s.capture_to_take_s, p);
        }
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
