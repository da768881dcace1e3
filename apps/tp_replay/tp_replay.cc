// tp_replay: plays a recorded dataset into the acquisition cluster (issue 8, part 4): the frame
// sets of DIR go, at their recorded rate (x --speed) or as fast as possible, from frame --start to
// --end, looping if asked, through the acquisition pipeline of the chosen triples, and the regions
// are published over DDS as a live node's would be (loopback unless CYCLONEDDS_URI or --config says
// otherwise). Run one per triple (--triples t0, t1, t2) to play a recording into a cluster of
// nodes, or one for all.
//
//   tp_replay --dataset out/demo/docking_remote --triples t0 --start 5 --loop --domain 3
//   tp_replay --dataset rec --fast --end 20 --stats-json replay.json
//
// As fast as possible (--fast), every frame set is processed (the reader waits for the triples);
// at the recorded rate, a triple that falls behind drops its oldest frame set (counted).
//
// --mcap FILE (issue 18 part 4) plays a tp_record recording back onto the domain instead: every
// recorded topic on its own writer (transport/mcap/mcap_player.h), at the recorded rate x --speed
// (ros2 bag play's --rate; --fast: as fast as possible), from --seek S seconds after its first
// message, looping with --loop. A truncated or corrupt file: the messages before the damage are
// played, then the error names the offset and the record, exit code 3.
//
//   tp_replay --mcap out/demo/session.mcap --partition lab --speed 2 --seek 10 --loop
#include <atomic>
#include <csignal>
#include <cstdio>
#include <sstream>

#include "acquisition/acquisition_node.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/yaml.h"
#include "datasets/frame_source.h"
#include "transport/dds_participant.h"
#include "transport/dds_region_sink.h"
#include "transport/mcap/mcap_player.h"

using namespace tp;

namespace {
acq::AcquisitionNode* g_node = nullptr;
std::atomic<bool> g_stop{false};
void OnSignal(int) {
  g_stop = true;
  if (g_node) g_node->Stop();
}

int ReplayMcap(const std::string& path, const transport::DdsOptions& dds,
               const transport::mcap::PlayerOptions& po, bool quiet, bool json,
               const std::string& stats_json) {
  transport::DdsParticipant participant(dds);
  transport::mcap::McapPlayer player(participant, path, po);
  const transport::mcap::McapScanResult& scan = player.scan();
  if (scan.damaged())
    std::fprintf(stderr,
                 "tp_replay: %s: damaged at %s; playing the %llu messages (%llu chunks) before "
                 "it\n",
                 path.c_str(), scan.damage.c_str(), static_cast<unsigned long long>(scan.messages),
                 static_cast<unsigned long long>(scan.chunks));
  if (!quiet)
    std::fprintf(stderr,
                 "[tp_replay] %s: %llu messages on %zu channels, domain %d, partition '%s' (ROS "
                 "2: '%s'), speed %s%s\n",
                 path.c_str(), static_cast<unsigned long long>(scan.messages), scan.channels.size(),
                 dds.domain_id, dds.partition.c_str(), po.ros2_partition.c_str(),
                 po.speed > 0 ? std::to_string(po.speed).c_str() : "as fast as possible",
                 po.loop ? ", looping" : "");
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const transport::mcap::PlayReport rep = player.Play(g_stop);
  for (const std::string& s : rep.skipped_channels)
    std::fprintf(stderr, "tp_replay: skipped channel %s\n", s.c_str());
  Json js;
  js["file"] = path;
  js["messages_played"] = rep.messages;
  js["loops"] = rep.loops;
  js["decode_errors"] = rep.decode_errors;
  js["write_errors"] = rep.write_errors;
  js["per_topic"] = rep.per_topic;
  js["complete"] = !scan.damaged();
  if (scan.damaged()) {
    js["damage_offset"] = scan.damage_offset;
    js["damage"] = scan.damage;
  }
  if (!rep.last_error.empty()) js["last_error"] = rep.last_error;
  if (!stats_json.empty()) WriteJsonFile(stats_json, js);
  if (json) std::printf("%s\n", DumpJson(js).c_str());
  if (!quiet)
    std::fprintf(stderr, "[tp_replay] %lld messages played, %lld loops, %lld decode errors\n",
                 static_cast<long long>(rep.messages), static_cast<long long>(rep.loops),
                 static_cast<long long>(rep.decode_errors));
  if (scan.damaged()) {
    std::fprintf(stderr, "tp_replay: error: %s: %s\n", path.c_str(), scan.damage.c_str());
    return kExitBadInput;
  }
  return rep.decode_errors > 0 ? kExitBadInput : kExitOk;
}
}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_replay",
                 "Plays a recorded dataset into the acquisition cluster: its frame sets at the "
                 "recorded rate (or as "
                 "fast as possible) through the triples' pipelines, regions published over DDS.");
  std::string dataset, triples, stats_json;
  transport::DdsOptions dds;
  int start = 0, end = -1, frames = -1, learn = 5;
  double speed = 1.0;
  bool fast = false, loop = false, quiet = false, json = false, preload = false;
  args.AddString("--dataset", &dataset, "DIR", "the recorded dataset (datasets/README.md)");
  args.AddString("--triples", &triples, "LIST", "triples to run (default: all of the rig's)");
  args.AddInt("--start", &start, "F", "seek: first frame set played");
  args.AddInt("--end", &end, "F", "one past the last frame set played (-1: to the end)");
  args.AddFlag("--loop", &loop, "start again at --start after the last");
  args.AddDouble("--speed", &speed, "X", "recorded-rate speed factor");
  args.AddFlag("--fast", &fast, "as fast as possible (every frame set processed)");
  args.AddFlag("--preload", &preload,
               "decode the played frame sets into memory before the run, so that they arrive "
               "as from a camera (without it they are decoded one ahead, on a thread of their "
               "own)");
  args.AddInt("--frames", &frames, "N", "stop after N frame sets (-1: no limit)");
  args.AddInt("--learn-frames", &learn, "N", "frames that learn the static background");
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition");
  args.AddString("--config", &dds.config, "XML|URI",
                 "Cyclone configuration (default: $CYCLONEDDS_URI, else loopback)");
  args.AddString("--stats-json", &stats_json, "FILE",
                 "write the node's report (timings, drops) as JSON");
  args.AddFlag("--json", &json, "print the report JSON on stdout");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  std::string mcap;
  transport::mcap::PlayerOptions po;
  double seek = 0, wait = 1.0;
  std::string topics;
  args.AddString("--mcap", &mcap, "FILE",
                 "play a tp_record MCAP recording onto the domain instead of a dataset");
  args.AddDouble("--seek", &seek, "S", "--mcap: start S seconds after the first message");
  args.AddString("--topics", &topics, "LIST", "--mcap: topics to play (default all)");
  args.AddString("--ros2-partition", &po.ros2_partition, "NAME",
                 "--mcap: partition of the ROS 2 topics (default none, as ROS 2)");
  args.AddDouble("--wait", &wait, "S",
                 "--mcap: seconds between creating the writers and the first message");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (!mcap.empty()) {
    if (!dataset.empty() || speed <= 0 || seek < 0 || wait < 0) {
      std::fprintf(stderr,
                   "tp_replay: --mcap excludes --dataset; --speed > 0, --seek >= 0, --wait >= "
                   "0\n%s",
                   args.Usage().c_str());
      return kExitUsage;
    }
    po.speed = fast ? 0.0 : speed;
    po.seek_s = seek;
    po.loop = loop;
    po.topics = SplitList(topics);
    po.wait_for_readers_s = wait;
    return RunWithExitCodes("tp_replay",
                            [&]() { return ReplayMcap(mcap, dds, po, quiet, json, stats_json); });
  }
  if (dataset.empty() || speed <= 0 || start < 0 || learn < 1) {
    std::fprintf(
        stderr,
        "tp_replay: --dataset is required; --speed > 0, --start >= 0, --learn-frames >= 1\n%s",
        args.Usage().c_str());
    return kExitUsage;
  }
  return RunWithExitCodes("tp_replay", [&]() -> int {
    RecordedSourceOptions ro;
    ro.pacing = fast ? Pacing::kAsFastAsPossible : Pacing::kRealTime;
    ro.speed = speed;
    ro.loop = loop;
    ro.start_frame = start;
    ro.end_frame = end;
    ro.preload = preload;
    ro.decode_ahead = !preload;
    ro.read.depth = false;
    ro.read.masks = false;
    RecordedFrameSource source(dataset, ro);  // throws InputError for a bad range
    if (preload && !quiet)
      std::fprintf(stderr, "[tp_replay] preloaded %lld frame sets (%.0f MB)\n",
                   static_cast<long long>(source.preloaded_frames()),
                   source.preloaded_bytes() / 1048576.0);
    if (!quiet)
      std::fprintf(stderr, "[tp_replay] %s, frames %d..%d%s, %s\n", source.Describe().c_str(),
                   start, end, loop ? ", looping" : "",
                   fast ? "as fast as possible" : "at the recorded rate");
    acq::NodeOptions no;
    no.triples = SplitList(triples);
    no.drop_when_full = !fast;
    no.max_frames = frames;
    no.progress = !quiet;
    // The pipeline as tp_acquire's defaults configure it.
    no.pipeline = acq::PipelineOptionsFor(acq::StereoMode::kFast);
    no.pipeline.change.learn_frames = learn;
    transport::DdsParticipant participant(dds);
    transport::DdsRegionSink sink(participant, transport::PublisherOptions{});
    if (!quiet)
      std::fprintf(stderr, "[tp_replay] publishing on domain %d, partition '%s' (%s)\n",
                   dds.domain_id, dds.partition.c_str(), participant.config_source().c_str());
    acq::AcquisitionNode node(&source, &sink, no);
    g_node = &node;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    const acq::NodeReport report = node.Run();
    g_node = nullptr;
    Json js = report.ToJson();
    js["source_decoding"] = {{"preload", preload},
                             {"decode_ahead", !preload},
                             {"preloaded_frames", source.preloaded_frames()},
                             {"preloaded_mb", source.preloaded_bytes() / 1048576.0}};
    if (!stats_json.empty()) WriteJsonFile(stats_json, js);
    if (json) std::printf("%s\n", DumpJson(js).c_str());
    if (!quiet)
      std::fprintf(
          stderr, "[tp_replay] %lld frame sets in %.1f s, %lld unreadable, sink drops %lld\n",
          static_cast<long long>(report.frames_read), report.wall_s,
          static_cast<long long>(report.source_skipped), static_cast<long long>(report.sink_drops));
    return kExitOk;
  });
}
