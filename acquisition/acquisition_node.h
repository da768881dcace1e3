// The acquisition node: runs one or several triples (a thread each) from any FrameSource, at the
// source's pace or as fast as possible, and hands every triple's output to a RegionSink (DDS, PLY
// files, or a test's recorder). It never blocks on a slow triple or consumer: each triple has a
// bounded queue that drops its oldest frame set when full (counted), and sinks drop rather than
// wait. It can record what it sees to the dataset format, and reports per-stage timings, rates and
// drops.
//
// Capture stamp: every region, background and removal notice carries capture_wall_ns
// (point_region.h), the wall clock (WallClockNs()) read once per frame set right after
// FrameSource::Next() returns it, before it is recorded or queued, so the whole of the node's
// queueing and processing lies after it. That is the earliest point the node sees: for a live
// camera (VideoCaptureFrameSource) it follows the grab and the decode (retrieve) of every camera,
// so the stamp is late by those (a few ms; a driver's exposure time would need a stamp inside the
// frame source, datasets/); for the synthetic rig it is when rendering finished; for a recorded
// replay, when the frame set was read (after the pacing sleep), not when it was recorded.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "acquisition/point_region.h"
#include "acquisition/triple_pipeline.h"
#include "core/json.h"
#include "core/stats.h"
#include "datasets/frame_source.h"

namespace tp::acq {

struct NodeOptions {
  std::vector<std::string> triples;  // names; empty = every triple of the rig
  TriplePipelineOptions pipeline;
  int queue_depth = 2;         // frame sets waiting per triple; beyond it the oldest is dropped
  bool drop_when_full = true;  // false: the reader waits instead (offline replay, every frame)
  int64_t max_frames = -1;     // stop after this many frame sets from the source (-1 = all)
  std::string record_dir;      // non-empty: record the frame sets seen (dataset format)
  std::vector<FrameSet>
      background;                // non-empty: the static background (else learned from the stream)
  double status_period_s = 1.0;  // NodeStatus to the sink this often
  bool progress = true;          // progress lines on stderr
  void Check() const;            // throws tp::InputError naming the field (pipeline included)
};

struct TripleReport {
  std::string name;
  int64_t processed = 0, skipped = 0, learning = 0, dropped = 0, regions = 0, points = 0;
  // Distribution of each stage's time (ms) over the processed frames (the most recent 20,000);
  // latency: read -> published. NaN statistics (null in JSON) before the first frame.
  Summary rectify, change, stereo, points_stage, total, latency;
  double changed_fraction = 0;  // mean share of the reference image in the dilated change mask
  std::string last_skip_reason;
  size_t buffer_bytes = 0;
  int64_t background_points = 0;
};

struct NodeReport {
  std::string source;
  int64_t frames_read = 0;
  int64_t source_skipped = 0;  // unreadable frame sets (the source's count)
  std::string source_last_error;
  int64_t frames_recorded = 0;
  int64_t sink_drops = 0;
  double wall_s = 0;
  double rig_frames_per_s = 0;  // frame sets fully processed by every triple, per second
  size_t peak_rss_bytes = 0;
  std::vector<TripleReport> triples;
  Json ToJson() const;
};

class AcquisitionNode {
 public:
  // Builds the triples' pipelines (throws InputError naming a triple not in the rig).
  AcquisitionNode(FrameSource* source, RegionSink* sink, NodeOptions options);
  ~AcquisitionNode();
  // Runs until the source ends, max_frames is reached, or Stop() is called (from any thread).
  NodeReport Run();
  // The triples' background points (after Run()).
  std::vector<PointRegion> Backgrounds() const;
  void Stop() { stop_ = true; }

 private:
  struct TripleWorker;
  FrameSource* source_;
  RegionSink* sink_;
  NodeOptions options_;
  std::vector<std::unique_ptr<TripleWorker>> workers_;
  std::atomic<bool> stop_{false};
};

// Peak resident memory of this process (bytes; from /proc/self/status VmHWM), 0 if unknown.
size_t PeakRssBytes();

}  // namespace tp::acq
