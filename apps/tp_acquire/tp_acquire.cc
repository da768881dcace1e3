// tp_acquire: the remote site's acquisition node. Runs one or several triples of a calibrated rig
// (a thread each) on frames from a recorded dataset, live cameras (OpenCV VideoCapture) or the
// synthetic world, and emits textured point regions of what changed against the static background:
// over Cyclone DDS (--publish), as PLY files (--ply), or both. Prints per-stage timings and drops.
// With --ros2 it also publishes ROS 2 topics (transport/ros2/ros2_bridge.h): each region as a
// sensor_msgs/PointCloud2 on /tp/scene/points, the background on /tp/scene/background,
// world->camera on /tf_static and each camera's CameraInfo, so `ros2 topic echo` and RViz see the
// scene.
//
//   tp_acquire --dataset out/demo/docking_remote --publish --triples t0
//   tp_acquire --scene datasets/synthetic/scenes/docking_remote.yaml --ply out/regions
//   tp_acquire --rig rig.yaml --cameras 0,1,2,3,4,5,6 --publish --realtime
//
// Exit codes: 0 ok, 1 failure, 2 usage, 3 bad input (a dataset, rig or scene that cannot be used).
#include <sys/resource.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "acquisition/acquisition_node.h"
#include "acquisition/fusion.h"
#include "acquisition/point_region.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/report_json.h"
#include "core/yaml.h"
#include "datasets/frame_source.h"
#include "datasets/synthetic/scene.h"
#include "transport/dds_participant.h"
#include "transport/dds_region_sink.h"
#include "transport/ros2/ros2_bridge.h"

using namespace tp;
using namespace tp::acq;

namespace {

// User + system CPU time of this process, all threads (seconds).
double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Sends everything to several sinks (e.g. DDS and PLY files).
class FanOutSink : public RegionSink {
 public:
  void Add(RegionSink* s) { sinks_.push_back(s); }
  void PublishRig(const Rig& rig) override {
    for (RegionSink* s : sinks_) s->PublishRig(rig);
  }
  void PublishBackground(const PointRegion& b) override {
    for (RegionSink* s : sinks_) s->PublishBackground(b);
  }
  void PublishRegions(const RegionFrame& f) override {
    for (RegionSink* s : sinks_) s->PublishRegions(f);
  }
  void PublishStatus(const NodeStatus& st) override {
    for (RegionSink* s : sinks_) s->PublishStatus(st);
  }
  int64_t drops() const override {
    int64_t d = 0;
    for (RegionSink* s : sinks_) d += s->drops();
    return d;
  }

 private:
  std::vector<RegionSink*> sinks_;
};

AcquisitionNode* g_node = nullptr;
void OnSignal(int) {
  if (g_node) g_node->Stop();
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args(
      "tp_acquire",
      "Remote acquisition node: trinocular depth of changed regions, streamed as textured points.");
  std::string dataset, scene, rig_path, cameras, triples,
      mode = "fast", ply, record, stats_json, partition = "tp", background_dir, ros2_partition;
  int background_frames = 1;
  int domain = 0, frames = -1, queue = 2, stride = 1, ply_every = 1, min_d = -1, ndisp = -1,
      learn = 5;
  double speed = 1.0, max_depth = 6.0;
  bool realtime = false, loop = false, publish = false, quiet = false, json = false,
       no_background = false, ros2 = false, preload = false;
  args.AddString("--dataset", &dataset, "DIR", "source: a recorded dataset (datasets/README.md)");
  args.AddString("--scene", &scene, "YAML", "source: render the synthetic world live");
  args.AddString("--rig", &rig_path, "YAML",
                 "source: live cameras; the rig calibration (with --cameras)");
  args.AddString("--cameras", &cameras, "LIST",
                 "source: live cameras; one VideoCapture spec per rig camera (index or URL)");
  args.AddString("--triples", &triples, "LIST", "triples to run (default: all of the rig's)");
  args.AddString("--mode", &mode, "fast|quality", "matcher mode");
  args.AddInt("--min-disparity", &min_d, "D", "smallest disparity searched (default 40)");
  args.AddInt("--ndisp", &ndisp, "N", "number of disparities (default 128)");
  args.AddInt("--learn-frames", &learn, "N", "frames that learn the static background");
  args.AddInt("--stride", &stride, "N", "keep every n-th pixel's point (1 = all)");
  args.AddDouble("--max-depth", &max_depth, "M", "drop points farther than this (metres)");
  args.AddFlag("--no-background", &no_background, "do not compute the static background's points");
  args.AddString(
      "--background", &background_dir, "DIR",
      "a dataset of the empty scene: the background (else learned from the first frames)");
  args.AddInt("--background-frames", &background_frames, "N",
              "with --background: how many of its frame sets to use");
  args.AddFlag("--realtime", &realtime,
               "dataset: play at the recorded rate (default: as fast as possible)");
  args.AddDouble("--speed", &speed, "X", "dataset: real-time speed factor");
  args.AddFlag("--loop", &loop, "dataset: start again at the end");
  args.AddFlag("--preload", &preload,
               "dataset: decode the frame sets (the looped range) into memory before the run, so "
               "that they arrive as from a camera (without it they are decoded one ahead, on a "
               "thread of their own)");
  args.AddInt("--frames", &frames, "N", "stop after N frame sets");
  args.AddInt("--queue", &queue, "N", "frame sets queued per triple before the oldest is dropped");
  args.AddFlag("--publish", &publish,
               "publish over Cyclone DDS (loopback unless CYCLONEDDS_URI says otherwise)");
  args.AddInt("--domain", &domain, "ID", "DDS domain id");
  args.AddString("--partition", &partition, "NAME", "DDS partition");
  args.AddFlag("--ros2", &ros2,
               "also publish ROS 2 topics (PointCloud2 scene, /tf_static, CameraInfo) on --domain");
  args.AddString("--ros2-partition", &ros2_partition, "NAME",
                 "DDS partition of the ROS 2 topics (default none: what ROS 2 uses)");
  args.AddString("--ply", &ply, "DIR", "write regions (and backgrounds) as PLY files into DIR");
  args.AddInt("--ply-every", &ply_every, "N", "with --ply: only every n-th frame's regions");
  args.AddString("--record", &record, "DIR", "record the frame sets seen to a dataset");
  args.AddString("--stats-json", &stats_json, "FILE",
                 "write the run's report (timings, drops) as JSON");
  args.AddFlag("--json", &json, "print the report JSON on stdout");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  const int sources = !dataset.empty() + !scene.empty() + !cameras.empty();
  if (sources != 1 || (!cameras.empty() && rig_path.empty())) {
    std::fprintf(stderr,
                 "tp_acquire: give exactly one source: --dataset DIR, --scene YAML, or --rig YAML "
                 "--cameras LIST\n%s",
                 args.Usage().c_str());
    return kExitUsage;
  }
  if (mode != "fast" && mode != "quality") {
    std::fprintf(stderr, "tp_acquire: --mode must be fast or quality, got '%s'\n", mode.c_str());
    return kExitUsage;
  }
  if (queue < 1 || stride < 1 || ply_every < 1 || learn < 1 || speed <= 0) {
    std::fprintf(stderr,
                 "tp_acquire: --queue, --stride, --ply-every and --learn-frames must be >= 1, "
                 "--speed > 0\n");
    return kExitUsage;
  }
  return RunWithExitCodes("tp_acquire", [&]() -> int {
    std::unique_ptr<FrameSource> source;
    const RecordedFrameSource* recorded = nullptr;
    if (!dataset.empty()) {
      RecordedSourceOptions o;
      o.pacing = realtime ? Pacing::kRealTime : Pacing::kAsFastAsPossible;
      o.speed = speed;
      o.loop = loop;
      o.preload = preload;
      o.decode_ahead = !preload;
      o.read.depth = false;
      o.read.masks = false;
      auto rec = std::make_unique<RecordedFrameSource>(dataset, o);
      recorded = rec.get();
      if (preload && !quiet)
        std::fprintf(stderr, "[tp_acquire] preloaded %lld frame sets (%.0f MB)\n",
                     static_cast<long long>(rec->preloaded_frames()),
                     rec->preloaded_bytes() / 1048576.0);
      source = std::move(rec);
    } else if (preload) {
      std::fprintf(stderr, "tp_acquire: --preload needs --dataset\n");
      return kExitUsage;
    } else if (!scene.empty()) {
      auto sc = std::make_shared<Scene>(LoadScene(scene));
      SyntheticSourceOptions o;
      o.depth = false;
      o.masks = false;
      o.pacing = realtime ? Pacing::kRealTime : Pacing::kAsFastAsPossible;
      source = std::make_unique<SyntheticFrameSource>(sc, o);
    } else {
      VideoSourceOptions o;
      o.specs = SplitList(cameras);
      source = std::make_unique<VideoCaptureFrameSource>(ReadRig(rig_path), o);
    }
    if (!quiet) std::fprintf(stderr, "[tp_acquire] source: %s\n", source->Describe().c_str());
    NodeOptions no;
    no.triples = SplitList(triples);
    no.queue_depth = queue;
    // Live or paced sources drop the oldest frame set when a triple falls behind; offline replay as
    // fast as possible processes every frame set (the reader waits).
    no.drop_when_full = realtime || !cameras.empty();
    no.max_frames = frames;
    no.record_dir = record;
    no.progress = !quiet;
    no.pipeline = PipelineOptionsFor(mode == "quality" ? StereoMode::kQuality : StereoMode::kFast,
                                     min_d, ndisp);
    TriplePipelineOptions& po = no.pipeline;
    po.change.learn_frames = learn;
    po.point_stride = stride;
    po.max_depth_m = max_depth;
    po.background_points = !no_background;
    FanOutSink sink;
    std::unique_ptr<PlyRegionSink> ply_sink;
    std::unique_ptr<transport::DdsParticipant> participant;
    std::unique_ptr<transport::DdsRegionSink> dds_sink;
    std::unique_ptr<transport::ros2::Ros2Publisher> ros2_sink;
    if (!ply.empty()) {
      ply_sink = std::make_unique<PlyRegionSink>(ply, ply_every);
      sink.Add(ply_sink.get());
    }
    if (publish || ros2) {
      transport::DdsOptions dopt;
      dopt.domain_id = domain;
      dopt.partition = partition;
      participant = std::make_unique<transport::DdsParticipant>(dopt);
    }
    if (ros2) {
      transport::ros2::Ros2Options ro;
      ro.partition = ros2_partition;
      ros2_sink = std::make_unique<transport::ros2::Ros2Publisher>(*participant, ro);
      sink.Add(ros2_sink.get());
      if (!quiet)
        std::fprintf(stderr, "[tp_acquire] ROS 2 topics on domain %d, %s\n", domain,
                     ros2_partition.empty() ? "no partition"
                                            : ("partition '" + ros2_partition + "'").c_str());
    }
    if (publish) {
      transport::PublisherOptions popt;
      // No "starting" status under a node name: every triple publishes its own status (source = the
      // triple's name, as the subscriber expects) from the start and then every second.
      dds_sink = std::make_unique<transport::DdsRegionSink>(*participant, popt);
      sink.Add(dds_sink.get());
      if (!quiet)
        std::fprintf(stderr, "[tp_acquire] publishing on domain %d, partition '%s' (%s)\n", domain,
                     partition.c_str(), participant->config_source().c_str());
    }
    if (!background_dir.empty()) {
      RecordedFrameSource bg(background_dir);
      FrameSet fs;
      while (static_cast<int>(no.background.size()) < background_frames && bg.Next(&fs))
        no.background.push_back(fs);
      TP_THROW_UNLESS(!no.background.empty(),
                      background_dir << ": no readable frame set for the background");
    }
    AcquisitionNode node(source.get(), &sink, no);
    g_node = &node;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    const double cpu_before = ProcessCpuSeconds();
    const NodeReport report = node.Run();
    const double cpu_s = ProcessCpuSeconds() - cpu_before;
    g_node = nullptr;
    if (!ply.empty()) {
      // The triples' backgrounds fused in the world frame (PCL voxel grid and outlier removal).
      const std::vector<PointRegion> backgrounds = node.Backgrounds();
      if (!backgrounds.empty()) {
        PointRegion fused;
        const FusionReport fr = FuseRegions(backgrounds, FusionOptions{}, "fused", &fused);
        WritePly(ply + "/background_fused.ply", fused);
        if (!quiet)
          std::fprintf(
              stderr,
              "[tp_acquire] fused background: %lld points in, %lld out (%s/background_fused.ply)\n",
              static_cast<long long>(fr.input), static_cast<long long>(fr.output), ply.c_str());
      }
    }
    Json js = report.ToJson();
    // CPU time of the whole process per frame set read (load-independent, unlike the rate).
    js["cpu_s"] = cpu_s;
    js["cpu_ms_per_frame_set"] =
        report.frames_read > 0 ? 1e3 * cpu_s / static_cast<double>(report.frames_read) : 0.0;
    if (recorded != nullptr)
      js["source_decoding"] = {
          {"preload", preload},
          {"decode_ahead", !preload},
          {"preloaded_frames", recorded->preloaded_frames()},
          {"preloaded_mb", recorded->preloaded_bytes() / 1048576.0},
          {"peak_rss_beyond_preload_mb",
           (static_cast<double>(report.peak_rss_bytes) - recorded->preloaded_bytes()) / 1048576.0}};
    if (ros2_sink) {
      const transport::ros2::Ros2Stats rs = ros2_sink->stats();
      js["ros2"] = {{"clouds_written", rs.clouds_written},
                    {"backgrounds_written", rs.backgrounds_written},
                    {"regions_skipped_empty", rs.regions_skipped_empty},
                    {"regions_rejected", rs.regions_rejected},
                    {"points_dropped_nonfinite", rs.points_dropped_nonfinite},
                    {"camera_infos_written", rs.camera_infos_written},
                    {"tf_static_written", rs.tf_static_written},
                    {"write_timeouts", rs.write_timeouts},
                    {"cloud_data_bytes", rs.cloud_data_bytes},
                    {"last_error", rs.last_error}};
    }
    EmitReport(js, stats_json, json);  // the reports' shared writer (core/report_json.h)
    if (!quiet) {
      std::fprintf(stderr,
                   "[tp_acquire] %lld frame sets in %.1f s (%.1f rig frames/s), %lld unreadable, "
                   "sink drops %lld, peak RSS %.0f MB, CPU %.1f ms per frame set\n",
                   static_cast<long long>(report.frames_read), report.wall_s,
                   report.rig_frames_per_s, static_cast<long long>(report.source_skipped),
                   static_cast<long long>(report.sink_drops), report.peak_rss_bytes / 1048576.0,
                   js["cpu_ms_per_frame_set"].get<double>());
      for (const TripleReport& t : report.triples)
        std::fprintf(stderr,
                     "[tp_acquire] %s: %lld processed, %lld learning, %lld skipped, %lld dropped, "
                     "%lld regions, %lld points, %.1f %% changed; "
                     "ms p50/p95: rectify %.1f/%.1f change %.1f/%.1f stereo %.1f/%.1f points "
                     "%.1f/%.1f total %.1f/%.1f\n",
                     t.name.c_str(), static_cast<long long>(t.processed),
                     static_cast<long long>(t.learning), static_cast<long long>(t.skipped),
                     static_cast<long long>(t.dropped), static_cast<long long>(t.regions),
                     static_cast<long long>(t.points), 100.0 * t.changed_fraction, t.rectify.p50,
                     t.rectify.p95, t.change.p50, t.change.p95, t.stereo.p50, t.stereo.p95,
                     t.points_stage.p50, t.points_stage.p95, t.total.p50, t.total.p95);
    }
    return kExitOk;
  });
}
