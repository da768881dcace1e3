// The station's incremental world model (issue 14): one piece per source's static background and
// one per live region (SceneModel pieces, scene_model.h), each built on its own from its own
// points, so that a region update rebuilds only that region's piece and the rest are reused.
//
// PIECE. points (the piece's, inside the workspace) -> OccupiedVoxels (voxel_m, min_points: the
// station's options) -> GreedyVoxelMesh -> haptic::CollisionPiece (its FCL BVH, for the contact),
// and OccupiedVoxelsColored -> GreedyVoxelMeshColored -> ColoredMesh (each triangle the mean
// received RGB of the voxel(s) it bounds, for the overlay). A piece whose points occupy no voxel
// has no geometry (null meshes) but stays listed.
// VOXELS PER PIECE. Counted per piece, a voxel holding 2 background and 2 region points is occupied
// in the whole-scene voxelisation (min 4) but in no piece. On the docking stream that loses the
// whole static background (each triple's background alone has < 4 points in every workspace
// voxel; world_model_benchmark.cc), hence two options, both on by default:
//   merge_backgrounds: all sources' backgrounds are ONE piece (key {background, source ""}),
//     rebuilt when any source's background changes;
//   regions_count_background: a region's voxel counts the background's points there too
//     (OccupiedVoxelsColored's `base`), so a region completing a background voxel gets it (a voxel
//     the background fills on its own stays the background's). A region's piece then depends on
//     the background version it was built against; a background change does not rebuild the
//     regions (they pick it up at their next update).
// Either way the pieced voxel set is a subset of the whole one (never a narrower slot; possibly a
// hole where two regions share a voxel).
//
// FAILURE. A changed piece that fails to build (more than max_voxels_per_piece voxels, an extent
// over GreedyVoxelMesh's 4096 voxels, a bad mesh) keeps its previous version (or stays absent when
// new); the failure is counted and named in the snapshot's `failed` and in stats().
//
// SNAPSHOTS. Every Update that changes anything publishes an immutable, versioned WorldSnapshot
// (pieces, a CollisionModel composed of them, what changed since the previous snapshot) with
// std::atomic_store; readers (the overlay) take it with std::atomic_load from any thread. The
// haptic loop does NOT read snapshots: it gets HapticModel() (a CollisionModel of the same pieces,
// no BVH built) through HapticController::PublishModel, whose ModelExchange hands retired models
// back to the producer to delete, so the 1 kHz loop never frees a piece and takes no lock.
// (libstdc++ implements atomic_load/store of shared_ptr with a small internal spin-lock pool: fine
// for the overlay, which is not real-time; that is why the haptic path goes through ModelExchange.)
//
// THREADS. Update, HapticModel: one builder thread (single writer). snapshot(), stats(): any
// thread.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "haptic_ctrl/collision_model.h"
#include "local_station/colored_mesh.h"
#include "local_station/scene_model.h"
#include "local_station/voxel_mesh.h"

namespace tp::station {

struct WorldModelOptions {
  VoxelSetOptions voxels{0.0025, 4};  // as StationOptions voxel_m, min_points_per_voxel
  int rgb_quantum = 16;               // colour classes for merging faces (GreedyVoxelMeshColored)
  int max_voxels_per_piece = 500000;  // a piece with more fails to build ("too large")
  bool merge_backgrounds = true;      // one background piece for all sources (see above)
  bool regions_count_background = true;  // region voxels count background points (see above)
  void Check() const;                    // throws InputError naming the field
};

struct WorldPiece {
  PieceKey key;
  uint64_t scene_version = 0;  // the SceneModel piece version it was built from
  int num_points = 0;          // inside the workspace
  int num_voxels = 0;
  double voxels_s = 0, collision_s = 0, colour_s = 0;  // build times: voxels, BVH piece, coloured
  std::shared_ptr<const haptic::CollisionPiece> collision;  // null when no voxel is occupied
  std::shared_ptr<const ColoredMesh> colored;               // null likewise
};

struct WorldSnapshot {
  uint64_t version = 0;            // 1, 2, ...: one per published snapshot
  uint64_t scene_version = 0;      // the SceneModel version it reflects
  std::vector<WorldPiece> pieces;  // key order (backgrounds first)
  // Of the pieces with geometry, in `pieces` order; null when none has any.
  std::shared_ptr<const haptic::CollisionModel> collision;
  // Since the previous snapshot: pieces rebuilt or added, removed, and changed in the scene but
  // failed to build (their previous version kept).
  std::vector<PieceKey> changed, removed, failed;
  ArrivalInfo newest;                                 // the scene's newest arrival when read
  const WorldPiece* Find(const PieceKey& key) const;  // null when absent
};

struct WorldModelStats {
  int64_t snapshots = 0, builds = 0, failures = 0;
  std::map<PieceKey, int64_t> builds_per_key;  // successful builds
  std::map<PieceKey, int64_t> failures_per_key;
  std::string last_failure;  // the exception's message
};

class WorldModel {
 public:
  explicit WorldModel(const WorldModelOptions& options = {});  // throws InputError (Check)

  // Builder thread. Reads the pieces changed since the last call (SceneModel::PiecesIfNewer),
  // rebuilds those, drops removed ones, and publishes a new snapshot when anything changed;
  // returns it (null when the scene did not change).
  std::shared_ptr<const WorldSnapshot> Update(const SceneModel& scene);
  // Any thread: the latest snapshot (null before the first).
  std::shared_ptr<const WorldSnapshot> snapshot() const;
  // Builder thread: a CollisionModel of the latest snapshot's pieces, for PublishModel (no BVH is
  // built); null when no piece has geometry.
  std::unique_ptr<haptic::CollisionModel> HapticModel() const;
  WorldModelStats stats() const;
  const WorldModelOptions& options() const { return options_; }

  // One piece from its points (pure; the benchmark times it). Throws InputError (naming the
  // piece) as described under FAILURE.
  // `base`: the background's points per voxel (regions_count_background), or null.
  static WorldPiece BuildPiece(const PiecePoints& points, const WorldModelOptions& options,
                               const VoxelCounts* base = nullptr);

 private:
  WorldModelOptions options_;
  uint64_t scene_version_ = 0;  // the last one read
  std::map<PieceKey, WorldPiece> pieces_;
  std::map<std::string, PiecePoints> backgrounds_;  // merge_backgrounds: each source's, as read
  VoxelCounts background_counts_;                   // of the background piece built last
  std::shared_ptr<const WorldSnapshot> latest_;     // std::atomic_load / std::atomic_store only
  PiecesSnapshot scratch_;
  mutable std::mutex stats_mu_;
  WorldModelStats stats_;
};

}  // namespace tp::station
