#include "local_station/model_builder.h"

#include <cmath>
#include <utility>

#include "haptic_ctrl/rt_loop.h"

namespace tp::station {

ModelBuilder::ModelBuilder(const WorldModelOptions& options, std::function<double()> clock)
    : world_(options), clock_(std::move(clock)) {
  if (!clock_) clock_ = [] { return haptic::RtLoop::MonotonicSeconds(); };
}

bool ModelBuilder::Step(const SceneModel& scene, StepResult* out) {
  *out = StepResult();
  const double t_build = clock_();
  // Read before the update: a lower bound of the backgrounds the update sees.
  const int scene_backgrounds = scene.num_backgrounds();
  std::shared_ptr<const WorldSnapshot> snap;
  try {
    snap = world_.Update(scene);
  } catch (const std::exception& e) {
    out->error = e.what();
    return false;
  }
  if (!snap) return false;
  out->snapshot = snap;
  out->build_s = clock_() - t_build;
  const WorldModelStats ws = world_.stats();
  int points = 0, voxels = 0;
  bool background_geometry = false;
  for (const WorldPiece& p : snap->pieces) {
    points += p.num_points;
    voxels += p.num_voxels;
    background_geometry |= p.key.background && p.collision != nullptr;
  }
  out->backgrounds_in_model = background_geometry ? scene_backgrounds : 0;
  stats_.build_s.push_back(out->build_s);
  stats_.build_failures = ws.failures;
  if (ws.failures != failures_seen_) stats_.last_build_failure = ws.last_failure;
  failures_seen_ = ws.failures;
  stats_.pieces = static_cast<int>(snap->pieces.size());
  stats_.pieces_rebuilt += static_cast<int64_t>(snap->changed.size());
  if (snap->collision) {
    ++stats_.models_built;
    stats_.model_triangles = snap->collision->num_triangles();
    stats_.model_points = points;
    stats_.model_voxels = voxels;
    last_model_ = snap;
  }
  return true;
}

void ModelBuilder::Published(const ArrivalInfo& newest, bool count) {
  // A model still pending (the loop has not ticked since) is replaced; its age is not counted.
  pending_ = count;
  pending_arrival_ = newest;
}

bool ModelBuilder::ObserveSwaps(long swaps, double in_use) {
  bool accounted = false;
  if (swaps != swaps_known_ && pending_) {
    const ArrivalInfo& a = pending_arrival_;
    ++stats_.models_in_use;
    stats_.station_age_s.push_back(in_use - a.received_s);
    stats_.wire_latency_s.push_back(a.wire_latency_s);
    stats_.model_age_s.push_back(in_use - a.received_s + a.wire_latency_s);
    if (std::isfinite(a.capture_to_take_s)) {
      stats_.capture_to_take_s.push_back(a.capture_to_take_s);
      stats_.capture_to_in_use_s.push_back(a.capture_to_take_s + in_use - a.received_s);
    }
    pending_ = false;
    accounted = true;
  }
  swaps_known_ = swaps;
  return accounted;
}

}  // namespace tp::station
