#include "acquisition/acquisition_node.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/check.h"
#include "core/progress.h"
#include "datasets/dataset_io.h"

namespace tp::acq {
namespace {

using Clock = std::chrono::steady_clock;

// The most recent kSampleWindow values of a per-frame quantity (a node may run for hours).
constexpr size_t kSampleWindow = 20000;
struct Samples {
  std::vector<double> v;
  size_t next = 0;
  void push(double x) {
    if (v.size() < kSampleWindow) {
      v.push_back(x);
    } else {
      v[next] = x;
      next = (next + 1) % kSampleWindow;
    }
  }
};

}  // namespace

size_t PeakRssBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return static_cast<size_t>(std::stoll(line.substr(6))) * 1024;
  return 0;
}

Json NodeReport::ToJson() const {
  Json j;
  j["source"] = source;
  j["frames_read"] = frames_read;
  j["source_skipped"] = source_skipped;
  j["source_last_error"] = source_last_error;
  j["frames_recorded"] = frames_recorded;
  j["sink_drops"] = sink_drops;
  j["wall_s"] = wall_s;
  j["rig_frames_per_s"] = rig_frames_per_s;
  j["peak_rss_mb"] = peak_rss_bytes / 1048576.0;
  j["triples"] = Json::array();
  for (const TripleReport& t : triples) {
    Json o;
    o["name"] = t.name;
    o["processed"] = t.processed;
    o["skipped"] = t.skipped;
    o["learning"] = t.learning;
    o["dropped"] = t.dropped;
    o["regions"] = t.regions;
    o["points"] = t.points;
    o["changed_fraction"] = t.changed_fraction;
    o["background_points"] = t.background_points;
    o["buffer_mb"] = t.buffer_bytes / 1048576.0;
    o["last_skip_reason"] = t.last_skip_reason;
    Json& ms = o["ms"];
    ms["rectify"] = tp::ToJson(t.rectify);
    ms["change"] = tp::ToJson(t.change);
    ms["stereo"] = tp::ToJson(t.stereo);
    ms["points"] = tp::ToJson(t.points_stage);
    ms["total"] = tp::ToJson(t.total);
    ms["latency"] = tp::ToJson(t.latency);
    j["triples"].push_back(std::move(o));
  }
  return j;
}

struct AcquisitionNode::TripleWorker {
  struct Item {
    std::shared_ptr<const FrameSet> frames;
    Clock::time_point read_at;
    int64_t capture_wall_ns = 0;  // WallClockNs() when the frame set entered the node
  };
  std::unique_ptr<TriplePipeline> pipeline;
  std::mutex mu;
  std::condition_variable cv, space;
  std::deque<Item> queue;
  bool done = false;
  int64_t dropped = 0;
  Samples t_rectify, t_change, t_stereo, t_points, t_total, t_latency, changed;  // recent frames
  std::thread thread;
  std::atomic<int64_t> processed{0};
  std::atomic<double> latency_avg_ms{0};  // read -> published, exponential average (for NodeStatus)
  TriplePipelineStats stats_snapshot;     // the pipeline's stats after its last frame (under mu)
};

void NodeOptions::Check() const {
  for (size_t i = 0; i < triples.size(); ++i)
    TP_THROW_UNLESS(!triples[i].empty(), "NodeOptions.triples[" << i << "] is empty");
  pipeline.Check();
  TP_THROW_UNLESS(queue_depth >= 1,
                  "NodeOptions.queue_depth = " << queue_depth << ": must be >= 1");
  TP_THROW_UNLESS(std::isfinite(status_period_s) && status_period_s >= 0,
                  "NodeOptions.status_period_s = " << status_period_s << ": must be >= 0");
}

AcquisitionNode::AcquisitionNode(FrameSource* source, RegionSink* sink, NodeOptions options)
    : source_(source), sink_(sink), options_(std::move(options)) {
  TP_THROW_UNLESS(source_ && sink_, "acquisition node: needs a source and a sink");
  options_.Check();
  const Rig& rig = source_->rig();
  std::vector<const Triple*> chosen;
  if (options_.triples.empty()) {
    for (const Triple& t : rig.triples()) chosen.push_back(&t);
  } else {
    for (const std::string& name : options_.triples) {
      const Triple* found = nullptr;
      for (const Triple& t : rig.triples())
        if (t.name == name) found = &t;
      std::string names;
      for (const Triple& t : rig.triples()) names += (names.empty() ? "" : ", ") + t.name;
      TP_THROW_UNLESS(found, "triple '" << name << "' is not in rig " << rig.name()
                                        << " (it has: " << names << ")");
      chosen.push_back(found);
    }
  }
  TP_THROW_UNLESS(!chosen.empty(), "rig " << rig.name() << " has no triples");
  for (const Triple* t : chosen) {
    auto w = std::make_unique<TripleWorker>();
    w->pipeline = std::make_unique<TriplePipeline>(rig, *t, options_.pipeline);
    if (!options_.background.empty()) w->pipeline->SetBackground(options_.background);
    workers_.push_back(std::move(w));
  }
}

std::vector<PointRegion> AcquisitionNode::Backgrounds() const {
  std::vector<PointRegion> out;
  for (const auto& w : workers_)
    if (w->pipeline->background_ready()) out.push_back(w->pipeline->background());
  return out;
}

AcquisitionNode::~AcquisitionNode() {
  for (auto& w : workers_) {
    {
      std::lock_guard<std::mutex> lock(w->mu);
      w->done = true;
    }
    w->cv.notify_all();
    if (w->thread.joinable()) w->thread.join();
  }
}

NodeReport AcquisitionNode::Run() {
  const auto start = Clock::now();
  sink_->PublishRig(source_->rig());
  for (auto& w : workers_)
    if (w->pipeline->TakeBackgroundUpdate()) sink_->PublishBackground(w->pipeline->background());
  std::atomic<int64_t> regions_total{0};
  for (auto& wp : workers_) {
    TripleWorker* w = wp.get();
    w->thread = std::thread([this, w, &regions_total] {
      RegionFrame out;
      for (;;) {
        TripleWorker::Item item;
        {
          std::unique_lock<std::mutex> lock(w->mu);
          w->cv.wait(lock, [&] { return w->done || !w->queue.empty(); });
          if (w->queue.empty()) return;
          item = std::move(w->queue.front());
          w->queue.pop_front();
        }
        w->space.notify_one();
        const bool emitted = w->pipeline->Process(*item.frames, &out, item.capture_wall_ns);
        {
          std::lock_guard<std::mutex> lock(w->mu);  // for the reader thread's status
          w->stats_snapshot = w->pipeline->stats();
        }
        if (w->pipeline->TakeBackgroundUpdate())
          sink_->PublishBackground(w->pipeline->background());
        if (!emitted) continue;
        sink_->PublishRegions(out);
        regions_total += static_cast<int64_t>(out.regions.size());
        const StageTimes& t = w->pipeline->times();
        w->t_rectify.push(t.rectify_ms);
        w->t_change.push(t.change_ms);
        w->t_stereo.push(t.stereo_ms);
        w->t_points.push(t.points_ms);
        w->t_total.push(t.total_ms);
        const ChangeResult& ch = w->pipeline->last_change();
        w->changed.push(
            ch.labels.empty() ? 0.0 : static_cast<double>(ch.dilated_pixels) / ch.labels.total());
        const double latency =
            std::chrono::duration<double, std::milli>(Clock::now() - item.read_at).count();
        w->t_latency.push(latency);
        const double prev = w->latency_avg_ms.load();
        w->latency_avg_ms.store(prev == 0 ? latency : 0.9 * prev + 0.1 * latency);
        ++w->processed;
      }
    });
  }
  std::unique_ptr<DatasetWriter> recorder;
  if (!options_.record_dir.empty()) {
    DatasetInfo info;
    info.name = source_->rig().name();
    info.fps = source_->fps() > 0 ? source_->fps() : 30;
    for (const RigCamera& c : source_->rig().cameras()) info.cameras.push_back(c.name);
    info.description = "recorded by tp_acquire from " + source_->Describe();
    recorder = std::make_unique<DatasetWriter>(options_.record_dir, source_->rig(), info);
  }
  NodeReport report;
  report.source = source_->Describe();
  Progress progress("tp_acquire", options_.max_frames, options_.progress);
  auto last_status = Clock::now();
  auto publish_status = [&](bool final_one) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    for (auto& w : workers_) {
      NodeStatus s;
      s.source = w->pipeline->name();
      TriplePipelineStats ps;
      {
        std::lock_guard<std::mutex> lock(w->mu);
        ps = w->stats_snapshot;
        s.frames_dropped = w->dropped;
      }
      s.frames_processed = ps.frames_processed;
      s.frames_skipped = ps.frames_skipped + source_->stats().skipped;
      s.frames_per_s = elapsed > 0 ? ps.frames_processed / elapsed : 0;
      s.regions_emitted = ps.regions_emitted;
      s.mean_latency_ms = w->latency_avg_ms.load();
      s.sink_drops = sink_->drops();
      s.healthy = !final_one;
      s.message = final_one ? "stopping" : ps.last_skip_reason;
      sink_->PublishStatus(s);
    }
  };
  publish_status(false);  // at once: subscribers count a node alive from its first status
  while (!stop_ && (options_.max_frames < 0 || report.frames_read < options_.max_frames)) {
    auto frames = std::make_shared<FrameSet>();
    if (!source_->Next(frames.get())) break;
    const int64_t capture_wall_ns = WallClockNs();  // the capture stamp: acquisition_node.h
    const auto read_at = Clock::now();
    ++report.frames_read;
    if (recorder) {
      recorder->Write(*frames);
      ++report.frames_recorded;
    }
    for (auto& w : workers_) {
      {
        std::unique_lock<std::mutex> lock(w->mu);
        if (!options_.drop_when_full)
          w->space.wait(lock, [&] {
            return static_cast<int>(w->queue.size()) < options_.queue_depth || stop_;
          });
        if (static_cast<int>(w->queue.size()) >= options_.queue_depth) {
          w->queue.pop_front();  // never block on a slow triple: drop the oldest
          ++w->dropped;
        }
        w->queue.push_back({frames, read_at, capture_wall_ns});
      }
      w->cv.notify_one();
    }
    progress.Update(report.frames_read);
    if (std::chrono::duration<double>(Clock::now() - last_status).count() >=
        options_.status_period_s) {
      publish_status(false);
      last_status = Clock::now();
    }
  }
  for (auto& w : workers_) {
    {
      std::lock_guard<std::mutex> lock(w->mu);
      w->done = true;
    }
    w->cv.notify_all();
  }
  for (auto& w : workers_)
    if (w->thread.joinable()) w->thread.join();
  progress.Finish();
  publish_status(true);
  if (recorder) recorder->Close();
  report.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  const FrameSourceStats ss = source_->stats();
  report.source_skipped = ss.skipped;
  report.source_last_error = ss.last_error;
  report.sink_drops = sink_->drops();
  int64_t min_processed = -1;
  for (auto& w : workers_) {
    TripleReport t;
    const TriplePipelineStats& ps = w->pipeline->stats();
    t.name = w->pipeline->name();
    t.processed = ps.frames_processed;
    t.skipped = ps.frames_skipped;
    t.learning = ps.learning_frames;
    t.dropped = w->dropped;
    t.regions = ps.regions_emitted;
    t.points = ps.points_emitted;
    t.last_skip_reason = ps.last_skip_reason;
    t.buffer_bytes = w->pipeline->buffer_bytes();
    t.background_points = w->pipeline->background().num_points();
    t.rectify = Summarize(w->t_rectify.v);
    t.change = Summarize(w->t_change.v);
    t.stereo = Summarize(w->t_stereo.v);
    t.points_stage = Summarize(w->t_points.v);
    t.total = Summarize(w->t_total.v);
    t.latency = Summarize(w->t_latency.v);
    for (double c : w->changed.v) t.changed_fraction += c / w->changed.v.size();
    min_processed = min_processed < 0 ? t.processed : std::min(min_processed, t.processed);
    report.triples.push_back(t);
  }
  report.rig_frames_per_s =
      report.wall_s > 0 ? std::max<int64_t>(min_processed, 0) / report.wall_s : 0;
  report.peak_rss_bytes = PeakRssBytes();
  return report;
}

}  // namespace tp::acq
