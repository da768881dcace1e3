// The local station's scene model (ARCHITECTURE.md: DDS -> SceneModel -> CollisionModel): the
// latest version of every received region, keyed by (source, region id), plus each source's static
// background; snapshots of it feed the collision-model builder and the overlay.
//
// FRAMES. Received points are in the remote `world` frame (PointRegion::frame_id). The station
// frame of the haptic controller is that world frame (sim/docking_scenario.h), so points
// are kept as they come; `workspace_min/max` (station = world frame, m) is the box of the local
// workspace the collision model covers (the room's far walls and floor stay out of it).
//
// BAD INPUT. An update is checked before it replaces anything; a rejected update is counted by
// reason and the previous version of that region (or background) is kept:
//   empty       no points (a removal is a separate message, on_removed);
//   non_finite  a NaN or infinite coordinate;
//   absurd      a point outside the sanity box `sane_min/max`, more than `max_points` points, or a
//               colour count that differs from the point count;
//   wrong_frame frame_id other than "world";
//   stale       an older frame_index than the version held (out-of-order delivery).
// Node death does not change the model (the station keeps the last one and says so); a source's
// regions go only when it removes them.
//
// THREADS. All members lock one mutex; none of this is called from the 1 kHz loop.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <map>
#include <mutex>
#include <ostream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "acquisition/point_region.h"

namespace tp::station {

enum class UpdateVerdict : int { kAccepted = 0, kEmpty, kNonFinite, kAbsurd, kWrongFrame, kStale };
constexpr int kNumVerdicts = 6;
const char* VerdictName(UpdateVerdict v);

struct SceneModelOptions {
  // m, station frame: what the collision model covers. Default: where the laptop goes in the
  // docking scenario (the dock, the space in front of and above it); the table top (z = 0.75),
  // the mug and the book, the floor and the walls stay out.
  Eigen::Vector3f workspace_min{-0.36f, -0.55f, 0.762f};
  Eigen::Vector3f workspace_max{0.36f, 0.30f, 1.10f};
  Eigen::Vector3f sane_min{-20.f, -20.f,
                           -5.f};  // m: a point outside this box makes an update absurd
  Eigen::Vector3f sane_max{20.f, 20.f, 20.f};
  int max_points = 2000000;  // per region or background
  // Throws InputError naming the field.
  void Check() const;
};

// When and how a region arrived (for the model-age measurement).
struct ArrivalInfo {
  double received_s = 0;      // station's CLOCK_MONOTONIC at on_region
  double wire_latency_s = 0;  // DDS take time minus the writer's source timestamp
  // Capture (the node's wall-clock stamp) to take, s; NaN when the region carries no stamp
  // (transport/region_subscriber.h RegionInfo::capture_to_take_s).
  double capture_to_take_s = std::numeric_limits<double>::quiet_NaN();
};

// What the builder and overlay read: all points inside the workspace.
struct SceneSnapshot {
  uint64_t version = 0;                 // increases with every accepted change
  std::vector<Eigen::Vector3d> points;  // station frame, m, inside the workspace
  std::vector<acq::Rgb8> colors;
  int num_regions = 0, num_backgrounds = 0;
  int64_t points_total = 0;  // before the workspace crop
  ArrivalInfo newest;        // of the most recently received region or background
  int64_t newest_frame_index = -1;
};

// PIECES (local_station/world_model.h): one piece per source's background and per live region,
// each with its own version (the model version at which it was last replaced), so that a reader
// rebuilds only what changed.
struct PieceKey {
  bool background = false;  // a source's background (region_id unused, 0)
  std::string source;
  uint32_t region_id = 0;
  std::string ToString() const;  // "t0 background", "t0 region 7" ("" source: all sources)
  friend bool operator<(const PieceKey& a, const PieceKey& b) {
    // Backgrounds first, then regions, each by source then id.
    return std::tie(b.background, a.source, a.region_id) <
           std::tie(a.background, b.source, b.region_id);
  }
  friend bool operator==(const PieceKey& a, const PieceKey& b) {
    return a.background == b.background && a.source == b.source && a.region_id == b.region_id;
  }
  friend bool operator!=(const PieceKey& a, const PieceKey& b) { return !(a == b); }
};

std::ostream& operator<<(std::ostream& os, const PieceKey& key);  // ToString (test messages)

struct PieceVersion {
  PieceKey key;
  uint64_t version = 0;  // model version at which this piece was last replaced
};

// One piece's points inside the workspace (as SceneSnapshot crops them).
struct PiecePoints {
  PieceKey key;
  uint64_t version = 0;
  std::vector<Eigen::Vector3d> points;  // station frame, m, inside the workspace
  std::vector<acq::Rgb8> colors;
  int64_t points_total = 0;  // before the workspace crop
  ArrivalInfo arrival;
  int64_t frame_index = -1;
};

// What PiecesIfNewer returns: every piece held (key and version) and the points of those changed
// since the caller's version. A piece the caller holds that is not in `present` was removed.
struct PiecesSnapshot {
  uint64_t version = 0;               // the model's version
  std::vector<PieceVersion> present;  // every background and region held, in key order
  std::vector<PiecePoints> changed;   // present pieces with version > since_version, key order
  ArrivalInfo newest;                 // of the most recently received region or background
  int64_t newest_frame_index = -1;
};

struct SceneModelStats {
  int64_t accepted = 0, removed = 0;
  // Backgrounds received again unchanged (same frame, points and colours): accepted, no new
  // version.
  int64_t background_repeats = 0;
  int64_t rejected[kNumVerdicts] = {};
  int64_t rejected_total() const {
    int64_t n = 0;
    for (int i = 1; i < kNumVerdicts; ++i) n += rejected[i];
    return n;
  }
};

class SceneModel {
 public:
  explicit SceneModel(const SceneModelOptions& options = {});

  // The checks in the header comment; on kAccepted the region replaces its previous version.
  UpdateVerdict UpdateRegion(const acq::PointRegion& region, const ArrivalInfo& arrival);
  UpdateVerdict UpdateBackground(const acq::PointRegion& background, const ArrivalInfo& arrival);
  void RemoveRegion(const std::string& source, uint32_t region_id, int64_t frame_index);
  // Drops every region of `source` (its background stays until a new one arrives); returns how
  // many. For a node that restarted: its region ids and frame indices start again.
  int DropSourceRegions(const std::string& source);

  uint64_t version() const;
  // Fills `out` when the model changed since `since_version`; returns false (out untouched)
  // otherwise.
  bool SnapshotIfNewer(uint64_t since_version, SceneSnapshot* out) const;
  // Fills `out` when the model changed since `since_version` (returns false, out untouched,
  // otherwise): copies only the changed pieces' points.
  bool PiecesIfNewer(uint64_t since_version, PiecesSnapshot* out) const;
  SceneModelStats stats() const;
  int num_regions() const;
  int num_backgrounds() const;
  // Points of each source's background held.
  std::map<std::string, int> background_sizes() const;
  // Copies of each source's background held, as received (not cropped to the workspace).
  std::map<std::string, acq::PointRegion> backgrounds() const;
  const SceneModelOptions& options() const { return options_; }

 private:
  struct Entry {
    acq::PointRegion region;
    ArrivalInfo arrival;
    uint64_t version = 0;  // model version when this entry was last replaced
  };
  UpdateVerdict Check(const acq::PointRegion& r) const;
  void Touch(const Entry& e);

  SceneModelOptions options_;
  mutable std::mutex mu_;
  std::map<std::pair<std::string, uint32_t>, Entry> regions_;
  std::map<std::string, Entry> backgrounds_;
  uint64_t version_ = 0;
  ArrivalInfo newest_;
  int64_t newest_frame_ = -1;
  SceneModelStats stats_;
};

}  // namespace tp::station
