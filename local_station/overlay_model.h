// The overlay's stage (issue 14 part 6): which world-model pieces the overlay draws, kept in step
// with the newest world snapshot, and the drawn contact; no threads.
//
//   OverlayModel  reconciles the snapshot's pieces with the overlay's (the `drawn` map: world
//                 piece key -> overlay key and the scene version drawn). A piece whose scene
//                 version is the one drawn is left as it is; a changed or new one is set (only
//                 changed pieces are rebuilt, counted in rebuilds()); one without coloured
//                 geometry, or gone from the snapshot, is removed. A piece the overlay refuses
//                 (InputError from SetPiece) is counted (piece_errors()) and the overlay keeps
//                 what it had for it; it is tried again at the next snapshot.
//   LaptopTouches the contact check of the seen and drawn contacts: the laptop's box (the site's
//                 object size) centred where the arm holds it, against a collision model.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <utility>

#include "calib/rigid_transform.h"
#include "haptic_ctrl/collision_model.h"
#include "local_station/colored_mesh.h"
#include "local_station/overlay_live.h"
#include "local_station/world_model.h"

namespace tp::station {

// What OverlayModel draws into (LiveOverlay's piece interface; a test's recorder).
class OverlayPieceSink {
 public:
  virtual ~OverlayPieceSink() = default;
  virtual void SetPiece(uint64_t key, const ColoredMesh& piece) = 0;  // may throw InputError
  virtual bool RemovePiece(uint64_t key) = 0;
};

// A LiveOverlay as a sink.
class LiveOverlaySink : public OverlayPieceSink {
 public:
  explicit LiveOverlaySink(LiveOverlay* overlay) : overlay_(overlay) {}
  void SetPiece(uint64_t key, const ColoredMesh& piece) override { overlay_->SetPiece(key, piece); }
  bool RemovePiece(uint64_t key) override { return overlay_->RemovePiece(key); }

 private:
  LiveOverlay* overlay_;
};

class OverlayModel {
 public:
  // Brings `sink` to the snapshot `w` when it is newer than the one reconciled last (by version);
  // true when it was. Null `w`: nothing.
  bool Reconcile(const std::shared_ptr<const WorldSnapshot>& w, OverlayPieceSink* sink);
  // The snapshot reconciled last (null before the first).
  const std::shared_ptr<const WorldSnapshot>& world() const { return world_; }
  int64_t rebuilds() const { return rebuilds_; }
  int64_t piece_errors() const { return piece_errors_; }
  size_t num_drawn() const { return drawn_.size(); }
  // The overlay key and scene version drawn for a world piece; false when not drawn.
  bool Drawn(const PieceKey& key, uint64_t* overlay_key, uint64_t* scene_version) const;

 private:
  std::map<PieceKey, std::pair<uint64_t, uint64_t>> drawn_;
  uint64_t next_key_ = 1, world_v_ = 0;
  std::shared_ptr<const WorldSnapshot> world_;
  int64_t rebuilds_ = 0, piece_errors_ = 0;
};

// True when the box `probe` centred at world_from_robot * (robot_from_tool * tool_t_object)
// collides with `model`.
bool LaptopTouches(haptic::BoxProbe* probe, const haptic::CollisionModel& model,
                   const Rigid3d& world_from_robot, const Rigid3d& robot_from_tool,
                   const Eigen::Vector3d& tool_t_object);

}  // namespace tp::station
