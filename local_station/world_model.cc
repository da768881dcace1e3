#include "local_station/world_model.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <utility>

#include "core/check.h"

namespace tp::station {

void WorldModelOptions::Check() const {
  voxels.Check();
  TP_THROW_UNLESS(rgb_quantum >= 1 && rgb_quantum <= 256,
                  "WorldModelOptions.rgb_quantum must be in 1..256, got " << rgb_quantum);
  TP_THROW_UNLESS(
      max_voxels_per_piece >= 1,
      "WorldModelOptions.max_voxels_per_piece must be >= 1, got " << max_voxels_per_piece);
}

const WorldPiece* WorldSnapshot::Find(const PieceKey& key) const {
  for (const WorldPiece& p : pieces)
    if (p.key == key) return &p;
  return nullptr;
}

WorldModel::WorldModel(const WorldModelOptions& options) : options_(options) { options_.Check(); }

WorldPiece WorldModel::BuildPiece(const PiecePoints& in, const WorldModelOptions& options,
                                  const VoxelCounts* base) {
  const std::string ctx = "world piece " + in.key.ToString() + " v" + std::to_string(in.version);
  WorldPiece out;
  out.key = in.key;
  out.scene_version = in.version;
  out.num_points = static_cast<int>(in.points.size());
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  auto t = Clock::now();
  std::vector<Eigen::Vector3i> voxels;
  std::vector<std::array<uint8_t, 3>> rgb;
  OccupiedVoxelsColored(in.points, in.colors, options.voxels, &voxels, &rgb, base);
  out.voxels_s = since(t);
  out.num_voxels = static_cast<int>(voxels.size());
  TP_THROW_UNLESS(out.num_voxels <= options.max_voxels_per_piece,
                  ctx << ": " << out.num_voxels << " voxels, more than max_voxels_per_piece "
                      << options.max_voxels_per_piece << " (region too large)");
  if (voxels.empty()) return out;
  t = Clock::now();
  out.collision =
      haptic::CollisionPiece::FromMesh(GreedyVoxelMesh(voxels, options.voxels.voxel_m, ctx), ctx);
  out.collision_s = since(t);
  t = Clock::now();
  out.colored = std::make_shared<const ColoredMesh>(
      GreedyVoxelMeshColored(voxels, rgb, options.voxels.voxel_m, options.rgb_quantum, ctx));
  out.colour_s = since(t);
  return out;
}

std::shared_ptr<const WorldSnapshot> WorldModel::Update(const SceneModel& scene) {
  if (!scene.PiecesIfNewer(scene_version_, &scratch_)) return nullptr;
  scene_version_ = scratch_.version;
  auto snap = std::make_shared<WorldSnapshot>();
  // Removed: held, no longer present (present is in key order, as pieces_).
  {
    auto it = scratch_.present.begin();
    for (auto p = pieces_.begin(); p != pieces_.end();) {
      if (options_.merge_backgrounds && p->first.background) {  // backgrounds are never removed
        ++p;
        continue;
      }
      while (it != scratch_.present.end() && it->key < p->first) ++it;
      if (it == scratch_.present.end() || it->key != p->first) {
        snap->removed.push_back(p->first);
        p = pieces_.erase(p);
      } else {
        ++p;
      }
    }
  }
  auto build = [&](const PiecePoints& pp, const VoxelCounts* base) {
    try {
      pieces_[pp.key] = BuildPiece(pp, options_, base);
      snap->changed.push_back(pp.key);
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.builds;
      ++stats_.builds_per_key[pp.key];
      return true;
    } catch (const std::exception& e) {
      snap->failed.push_back(pp.key);  // the previous version (if any) stays in pieces_
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.failures;
      ++stats_.failures_per_key[pp.key];
      stats_.last_failure = e.what();
      return false;
    }
  };
  // Backgrounds first (key order): the regions below count the new background's points.
  bool background_changed = false;
  for (PiecePoints& pp : scratch_.changed) {
    if (!pp.key.background) continue;
    if (!options_.merge_backgrounds) {
      if (build(pp, nullptr) && options_.regions_count_background)
        background_changed = true;  // counts rebuilt below from every background piece's points
      continue;
    }
    backgrounds_[pp.key.source] = std::move(pp);
    background_changed = true;
  }
  if (background_changed && options_.merge_backgrounds) {
    PiecePoints all;
    all.key = PieceKey{true, "", 0};
    for (const auto& [source, bg] : backgrounds_) {
      all.version = std::max(all.version, bg.version);
      all.points.insert(all.points.end(), bg.points.begin(), bg.points.end());
      all.colors.insert(all.colors.end(), bg.colors.begin(), bg.colors.end());
    }
    if (build(all, nullptr) && options_.regions_count_background)
      background_counts_ = CountVoxelPoints(all.points, options_.voxels.voxel_m);
  } else if (background_changed) {
    // Separate background pieces: the counts of all their points (kept with the scene's copy).
    PiecesSnapshot every;
    if (scene.PiecesIfNewer(0, &every)) {
      std::vector<Eigen::Vector3d> pts;
      for (const PiecePoints& pp : every.changed)
        if (pp.key.background) pts.insert(pts.end(), pp.points.begin(), pp.points.end());
      background_counts_ = CountVoxelPoints(pts, options_.voxels.voxel_m);
    }
  }
  const VoxelCounts* base = options_.regions_count_background ? &background_counts_ : nullptr;
  for (const PiecePoints& pp : scratch_.changed)
    if (!pp.key.background) build(pp, base);
  const std::shared_ptr<const WorldSnapshot> prev = snapshot();
  snap->version = prev ? prev->version + 1 : 1;
  snap->scene_version = scene_version_;
  snap->newest = scratch_.newest;
  std::vector<std::shared_ptr<const haptic::CollisionPiece>> geometry;
  snap->pieces.reserve(pieces_.size());
  for (const auto& [key, piece] : pieces_) {
    snap->pieces.push_back(piece);
    if (piece.collision) geometry.push_back(piece.collision);
  }
  if (!geometry.empty())
    snap->collision = haptic::CollisionModel::FromPieces(std::move(geometry),
                                                         "world v" + std::to_string(snap->version));
  std::shared_ptr<const WorldSnapshot> out = std::move(snap);
  std::atomic_store(&latest_, out);
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.snapshots;
  return out;
}

std::shared_ptr<const WorldSnapshot> WorldModel::snapshot() const {
  return std::atomic_load(&latest_);
}

std::unique_ptr<haptic::CollisionModel> WorldModel::HapticModel() const {
  const std::shared_ptr<const WorldSnapshot> s = snapshot();
  if (!s || !s->collision) return nullptr;
  return haptic::CollisionModel::FromPieces(s->collision->pieces(),
                                            "world v" + std::to_string(s->version));
}

WorldModelStats WorldModel::stats() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return stats_;
}

}  // namespace tp::station
