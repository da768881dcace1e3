// tp_publish_synthetic: a stand-in acquisition node for the transport's tools and tests. Publishes
// a synthetic rig (one triple named --source), a background region and, at --rate, a frame of
// --regions regions of --points points each (transport/synthetic_regions.h; region ids 1..N, seeded
// by --seed), plus a status every 0.25 s, through DdsRegionSink. Each frame's capture stamp
// (capture_wall_ns) is the wall clock when the frame is produced, before its regions are made, so
// the station's capture_to_write_s covers generating and encoding them, as a node's processing.
//
//   tp_publish_synthetic --source t0 --rate 10 --frames 50
//   tp_publish_synthetic --domain 3 --partition lab --source t1 --duration 30 --points 60000
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "transport/dds_region_sink.h"
#include "transport/qos_profiles.h"
#include "transport/synthetic_regions.h"
#include "transport/synthetic_rig.h"

using namespace tp;
using namespace tp::transport;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_publish_synthetic",
                 "Publishes synthetic regions, a rig, a background and status over DDS.");
  DdsOptions dds;
  std::string source = "t0", codec = "zstd";
  int regions = 3, points = 10000, frames = 0, background_points = 20000, seed = 1;
  double rate = 10, duration = 0, resolution = 1e-3, wait_s = 0;
  bool json = false, quiet = false;
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition");
  args.AddString("--config", &dds.config, "XML|URI",
                 "Cyclone configuration (default: $CYCLONEDDS_URI, else loopback)");
  args.AddString("--source", &source, "NAME", "source (triple) name of the regions");
  args.AddDouble("--rate", &rate, "HZ", "frames per second");
  args.AddInt("--regions", &regions, "N", "regions per frame (ids 1..N)");
  args.AddInt("--points", &points, "N", "points per region");
  args.AddInt("--background-points", &background_points, "N",
              "points of the background region (0: none)");
  args.AddInt("--frames", &frames, "N", "frames to publish (0: until --duration or a signal)");
  args.AddDouble("--duration", &duration, "S", "seconds to run (0: until --frames or a signal)");
  args.AddDouble("--wait", &wait_s, "S", "seconds to wait after the rig before the first frame");
  args.AddString("--codec", &codec, "NAME", "zstd, lz4, quant or raw");
  args.AddDouble("--resolution", &resolution, "M", "quantisation step (m)");
  args.AddInt("--seed", &seed, "N", "synthetic data seed");
  args.AddFlag("--json", &json, "print a JSON summary on stdout at the end");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  if (int code = args.Parse(argc, argv); code >= 0) return code;

  return RunWithExitCodes("tp_publish_synthetic", [&]() -> int {
    TP_THROW_UNLESS(rate > 0 && rate <= 1000, "--rate " << rate << ": must lie in (0, 1000]");
    TP_THROW_UNLESS(regions >= 0 && points >= 0 && background_points >= 0,
                    "--regions/--points: must be >= 0");
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    DdsParticipant participant(dds);
    PublisherOptions po;
    po.codec.codec = ParseCodec(codec);
    po.codec.resolution_m = resolution;
    po.node_name = source;
    DdsRegionSink sink(participant, po);
    sink.PublishRig(MakeSyntheticRig("synthetic_" + source, {source}));
    SyntheticRegionOptions so;
    so.seed = static_cast<uint64_t>(seed);
    if (background_points > 0) {
      so.num_points = background_points;
      const int64_t captured = acq::WallClockNs();
      acq::PointRegion bg = MakeSyntheticRegion(source, 0, 0, so);
      bg.capture_wall_ns = captured;
      sink.PublishBackground(bg);
    }
    if (!quiet)
      std::fprintf(stderr, "tp_publish_synthetic: %s, domain %d, partition '%s', source %s\n",
                   participant.config_source().c_str(), dds.domain_id, dds.partition.c_str(),
                   source.c_str());
    if (wait_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));

    so.num_points = points;
    const auto start = std::chrono::steady_clock::now();
    auto next_frame = start, next_status = start;
    int64_t frame = 0;
    acq::RegionFrame rf;
    rf.source = source;
    acq::NodeStatus status;
    status.source = source;
    while (!g_stop) {
      const auto now = std::chrono::steady_clock::now();
      const double elapsed = std::chrono::duration<double>(now - start).count();
      if ((frames > 0 && frame >= frames) || (duration > 0 && elapsed >= duration)) break;
      if (now >= next_status) {
        status.frames_processed = frame;
        status.frames_per_s = elapsed > 0 ? frame / elapsed : 0;
        status.regions_emitted = frame * regions;
        status.sink_drops = sink.drops();
        status.message.clear();
        sink.PublishStatus(status);
        next_status += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(kStatusPeriodS));
      }
      if (now >= next_frame) {
        ++frame;
        rf.frame_index = frame;
        rf.timestamp_s = elapsed;
        rf.capture_wall_ns = acq::WallClockNs();
        rf.regions.clear();
        for (int r = 1; r <= regions; ++r) {
          rf.regions.push_back(MakeSyntheticRegion(source, static_cast<uint32_t>(r), frame, so));
          rf.regions.back().capture_wall_ns = rf.capture_wall_ns;
        }
        sink.PublishRegions(rf);
        next_frame += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(1.0 / rate));
      }
      std::this_thread::sleep_until(std::min(next_frame, next_status));
    }
    // Tell readers the regions are gone (a killed process cannot: its lease lapses instead).
    rf.regions.clear();
    rf.removed.clear();
    for (int r = 1; r <= regions; ++r) rf.removed.push_back(static_cast<uint32_t>(r));
    sink.PublishRegions(rf);
    const PublisherStats st = sink.stats();
    if (json) {
      Json j;
      j["source"] = source;
      j["frames"] = frame;
      j["regions_written"] = st.regions_written;
      j["payload_bytes"] = st.payload_bytes;
      j["raw_bytes"] = st.raw_bytes;
      j["drops"] = st.drops;
      j["encode_s"] = st.encode_s;
      std::printf("%s\n", DumpJson(j).c_str());
    }
    if (!quiet) {
      std::fprintf(
          stderr,
          "tp_publish_synthetic: %lld frames, %lld regions, %.1f MB encoded (%.1fx smaller than "
          "raw)\n",
          static_cast<long long>(frame), static_cast<long long>(st.regions_written),
          st.payload_bytes / 1e6,
          st.payload_bytes > 0 ? static_cast<double>(st.raw_bytes) / st.payload_bytes : 0.0);
    }
    return kExitOk;
  });
}
