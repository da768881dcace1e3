#include "local_station/overlay_model.h"

#include "core/check.h"

namespace tp::station {

bool OverlayModel::Reconcile(const std::shared_ptr<const WorldSnapshot>& w,
                             OverlayPieceSink* sink) {
  if (!w || w->version == world_v_) return false;
  world_v_ = w->version;
  world_ = w;
  std::map<PieceKey, bool> present;
  for (const WorldPiece& p : w->pieces) {
    present[p.key] = true;
    auto it = drawn_.find(p.key);
    if (!p.colored) {
      if (it != drawn_.end()) {
        sink->RemovePiece(it->second.first);
        drawn_.erase(it);
      }
      continue;
    }
    if (it != drawn_.end() && it->second.second == p.scene_version) continue;
    const uint64_t key = it != drawn_.end() ? it->second.first : next_key_++;
    try {
      sink->SetPiece(key, *p.colored);
      drawn_[p.key] = {key, p.scene_version};
      ++rebuilds_;
    } catch (const InputError&) {
      ++piece_errors_;  // the overlay keeps what it had for the piece
    }
  }
  for (auto it = drawn_.begin(); it != drawn_.end();)
    if (!present.count(it->first)) {
      sink->RemovePiece(it->second.first);
      it = drawn_.erase(it);
    } else {
      ++it;
    }
  return true;
}

bool OverlayModel::Drawn(const PieceKey& key, uint64_t* overlay_key,
                         uint64_t* scene_version) const {
  auto it = drawn_.find(key);
  if (it == drawn_.end()) return false;
  *overlay_key = it->second.first;
  *scene_version = it->second.second;
  return true;
}

bool LaptopTouches(haptic::BoxProbe* probe, const haptic::CollisionModel& model,
                   const Rigid3d& world_from_robot, const Rigid3d& robot_from_tool,
                   const Eigen::Vector3d& tool_t_object) {
  return probe->Collides(model, world_from_robot * (robot_from_tool * tool_t_object));
}

}  // namespace tp::station
