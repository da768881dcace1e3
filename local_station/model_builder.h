// The builder's stage (issue 14 part 6): the world model kept up to date from the scene model,
// the model handed to the haptic loop, and the model-age accounting; no threads of its own.
//
//   Step(scene)   WorldModel::Update (world_model.h): only the changed pieces are rebuilt; a piece
//                 that fails to build keeps its old version and is counted (build_failures, the
//                 last failure's message). Each snapshot published counts its build time; one
//                 with geometry counts as a model built (triangles, points, voxels).
//   Published()   the runner handed HapticModel() to the loop (HapticController::PublishModel);
//                 when `count` (the loop is running) the model's age is counted once it is in use.
//   ObserveSwaps  the loop's swap count and the time of its last swap (the haptic observer's,
//                 CLOCK_MONOTONIC s): when the count moved past the one seen before, the pending
//                 model is in use since then. Its newest region's ages: station (receive -> in
//                 use), wire (DDS source stamp -> take), age = the two; with a capture stamp,
//                 capture -> take and capture -> in use. A model replaced before the loop took it
//                 is not counted.
// The runner (Station's builder thread) collects retired models and copies stats() into the
// report; one thread calls the stage.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "haptic_ctrl/collision_model.h"
#include "local_station/scene_model.h"
#include "local_station/world_model.h"

namespace tp::station {

struct ModelBuilderStats {
  int64_t models_built = 0, models_in_use = 0, build_failures = 0;
  std::vector<double> build_s, model_age_s, station_age_s, wire_latency_s;
  std::vector<double> capture_to_take_s, capture_to_in_use_s;
  int model_triangles = 0, model_points = 0, model_voxels = 0;
  int pieces = 0;
  int64_t pieces_rebuilt = 0;
  std::string last_build_failure;
};

class ModelBuilder {
 public:
  // `clock` (s) times the builds; default CLOCK_MONOTONIC.
  explicit ModelBuilder(const WorldModelOptions& options, std::function<double()> clock = {});

  struct StepResult {
    std::shared_ptr<const WorldSnapshot> snapshot;  // null: the scene did not change
    double build_s = 0;
    // The backgrounds the snapshot reflects (a lower bound, read before the update) when a
    // background piece has geometry, else 0.
    int backgrounds_in_model = 0;
    std::string error;  // Update threw (nothing changed): its message
  };
  // One update from `scene`. True when a snapshot was published (result.snapshot).
  bool Step(const SceneModel& scene, StepResult* result);
  // The model of the latest snapshot for the haptic loop (null when none has geometry).
  std::unique_ptr<haptic::CollisionModel> HapticModel() const { return world_.HapticModel(); }
  // The runner published HapticModel() for the latest snapshot (see above).
  void Published(const ArrivalInfo& newest, bool count);
  // True when a pending model was accounted as in use.
  bool ObserveSwaps(long swaps, double last_swap_t);

  const ModelBuilderStats& stats() const { return stats_; }
  const WorldModel& world() const { return world_; }
  // The latest snapshot with geometry (null before the first).
  const std::shared_ptr<const WorldSnapshot>& last_model() const { return last_model_; }

 private:
  WorldModel world_;
  std::function<double()> clock_;
  ModelBuilderStats stats_;
  std::shared_ptr<const WorldSnapshot> last_model_;
  int64_t failures_seen_ = 0;
  long swaps_known_ = 0;
  bool pending_ = false;
  ArrivalInfo pending_arrival_;
};

}  // namespace tp::station
