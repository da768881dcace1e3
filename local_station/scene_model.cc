#include "local_station/scene_model.h"

#include <cmath>

#include "core/check.h"

namespace tp::station {

const char* VerdictName(UpdateVerdict v) {
  switch (v) {
    case UpdateVerdict::kAccepted:
      return "accepted";
    case UpdateVerdict::kEmpty:
      return "empty";
    case UpdateVerdict::kNonFinite:
      return "non_finite";
    case UpdateVerdict::kAbsurd:
      return "absurd";
    case UpdateVerdict::kWrongFrame:
      return "wrong_frame";
    case UpdateVerdict::kStale:
      return "stale";
  }
  return "?";
}

void SceneModelOptions::Check() const {
  TP_THROW_UNLESS(workspace_min.allFinite() && workspace_max.allFinite() &&
                      (workspace_min.array() < workspace_max.array()).all(),
                  "SceneModelOptions.workspace: min must be below max and finite");
  TP_THROW_UNLESS(
      sane_min.allFinite() && sane_max.allFinite() && (sane_min.array() < sane_max.array()).all(),
      "SceneModelOptions.sane: min must be below max and finite");
  TP_THROW_UNLESS(max_points > 0, "SceneModelOptions.max_points must be > 0, got " << max_points);
}

SceneModel::SceneModel(const SceneModelOptions& options) : options_(options) { options_.Check(); }

UpdateVerdict SceneModel::Check(const acq::PointRegion& r) const {
  if (r.points.empty()) return UpdateVerdict::kEmpty;
  if (r.frame_id != "world") return UpdateVerdict::kWrongFrame;
  if (r.num_points() > options_.max_points || r.colors.size() != r.points.size())
    return UpdateVerdict::kAbsurd;
  for (const Eigen::Vector3f& p : r.points) {
    if (!p.allFinite()) return UpdateVerdict::kNonFinite;
    if ((p.array() < options_.sane_min.array()).any() ||
        (p.array() > options_.sane_max.array()).any())
      return UpdateVerdict::kAbsurd;
  }
  return UpdateVerdict::kAccepted;
}

std::string PieceKey::ToString() const {
  if (background) return source.empty() ? "background (all sources)" : source + " background";
  return source + " region " + std::to_string(region_id);
}

std::ostream& operator<<(std::ostream& os, const PieceKey& key) { return os << key.ToString(); }

void SceneModel::Touch(const Entry& e) {
  ++version_;
  newest_ = e.arrival;
  newest_frame_ = e.region.frame_index;
}

UpdateVerdict SceneModel::UpdateRegion(const acq::PointRegion& region, const ArrivalInfo& arrival) {
  UpdateVerdict v = Check(region);
  std::lock_guard<std::mutex> lock(mu_);
  const auto key = std::make_pair(region.source, region.region_id);
  auto it = regions_.find(key);
  if (v == UpdateVerdict::kAccepted && it != regions_.end() &&
      region.frame_index < it->second.region.frame_index)
    v = UpdateVerdict::kStale;
  if (v != UpdateVerdict::kAccepted) {
    ++stats_.rejected[static_cast<int>(v)];
    return v;
  }
  Entry& e = regions_[key];
  e.region = region;
  e.arrival = arrival;
  ++stats_.accepted;
  Touch(e);
  e.version = version_;
  return v;
}

UpdateVerdict SceneModel::UpdateBackground(const acq::PointRegion& background,
                                           const ArrivalInfo& arrival) {
  const UpdateVerdict v = Check(background);
  std::lock_guard<std::mutex> lock(mu_);
  if (v != UpdateVerdict::kAccepted) {
    ++stats_.rejected[static_cast<int>(v)];
    return v;
  }
  auto held = backgrounds_.find(background.source);
  if (held != backgrounds_.end() && held->second.region.frame_index == background.frame_index &&
      held->second.region.points == background.points &&
      held->second.region.colors == background.colors) {
    // The same background again (a late-joining reader's transient-local replay, a re-publication
    // by its node): nothing changed, so no new version, and no rebuild of the merged background
    // piece downstream (about 150 ms on the demo's scene each time).
    ++stats_.background_repeats;
    return v;
  }
  Entry& e = backgrounds_[background.source];
  e.region = background;
  e.arrival = arrival;
  ++stats_.accepted;
  Touch(e);
  e.version = version_;
  return v;
}

void SceneModel::RemoveRegion(const std::string& source, uint32_t region_id, int64_t frame_index) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = regions_.find({source, region_id});
  if (it == regions_.end() || it->second.region.frame_index > frame_index)
    return;  // newer version held
  regions_.erase(it);
  ++stats_.removed;
  ++version_;
}

int SceneModel::DropSourceRegions(const std::string& source) {
  std::lock_guard<std::mutex> lock(mu_);
  int n = 0;
  for (auto it = regions_.begin(); it != regions_.end();) {
    if (it->first.first == source) {
      it = regions_.erase(it);
      ++n;
    } else {
      ++it;
    }
  }
  if (n > 0) ++version_;
  return n;
}

uint64_t SceneModel::version() const {
  std::lock_guard<std::mutex> lock(mu_);
  return version_;
}

bool SceneModel::SnapshotIfNewer(uint64_t since_version, SceneSnapshot* out) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (version_ <= since_version) return false;
  out->version = version_;
  out->points.clear();
  out->colors.clear();
  out->points_total = 0;
  const Eigen::Array3f lo = options_.workspace_min.array(), hi = options_.workspace_max.array();
  auto add = [&](const acq::PointRegion& r) {
    out->points_total += r.num_points();
    for (size_t i = 0; i < r.points.size(); ++i) {
      const Eigen::Array3f p = r.points[i].array();
      if ((p < lo).any() || (p > hi).any()) continue;
      out->points.push_back(r.points[i].cast<double>());
      out->colors.push_back(r.colors[i]);
    }
  };
  for (const auto& [source, e] : backgrounds_) add(e.region);
  for (const auto& [key, e] : regions_) add(e.region);
  out->num_regions = static_cast<int>(regions_.size());
  out->num_backgrounds = static_cast<int>(backgrounds_.size());
  out->newest = newest_;
  out->newest_frame_index = newest_frame_;
  return true;
}

bool SceneModel::PiecesIfNewer(uint64_t since_version, PiecesSnapshot* out) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (version_ <= since_version) return false;
  out->version = version_;
  out->present.clear();
  out->changed.clear();
  out->newest = newest_;
  out->newest_frame_index = newest_frame_;
  const Eigen::Array3f lo = options_.workspace_min.array(), hi = options_.workspace_max.array();
  auto add = [&](const PieceKey& key, const Entry& e) {
    out->present.push_back({key, e.version});
    if (e.version <= since_version) return;
    PiecePoints& pp = out->changed.emplace_back();
    pp.key = key;
    pp.version = e.version;
    pp.points_total = e.region.num_points();
    pp.arrival = e.arrival;
    pp.frame_index = e.region.frame_index;
    pp.points.reserve(e.region.points.size());
    pp.colors.reserve(e.region.points.size());
    for (size_t i = 0; i < e.region.points.size(); ++i) {
      const Eigen::Array3f p = e.region.points[i].array();
      if ((p < lo).any() || (p > hi).any()) continue;
      pp.points.push_back(e.region.points[i].cast<double>());
      pp.colors.push_back(e.region.colors[i]);
    }
  };
  for (const auto& [source, e] : backgrounds_) add({true, source, 0}, e);
  for (const auto& [key, e] : regions_) add({false, key.first, key.second}, e);
  return true;
}

SceneModelStats SceneModel::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

int SceneModel::num_regions() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(regions_.size());
}

int SceneModel::num_backgrounds() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(backgrounds_.size());
}

std::map<std::string, int> SceneModel::background_sizes() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::map<std::string, int> out;
  for (const auto& [source, e] : backgrounds_) out[source] = e.region.num_points();
  return out;
}

std::map<std::string, acq::PointRegion> SceneModel::backgrounds() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::map<std::string, acq::PointRegion> out;
  for (const auto& [source, e] : backgrounds_) out[source] = e.region;
  return out;
}

}  // namespace tp::station
