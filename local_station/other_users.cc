#include "local_station/other_users.h"

#include <algorithm>

namespace tp::station {

ColoredMesh BoxPiece(const Rigid3d& world_from_object, const Eigen::Vector3d& half_extents,
                     const std::array<uint8_t, 3>& rgb) {
  ColoredMesh m;
  // Corner i has x = +h.x when bit 0 is set, y with bit 1, z with bit 2.
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1) ? half_extents.x() : -half_extents.x(),
                            (i & 2) ? half_extents.y() : -half_extents.y(),
                            (i & 4) ? half_extents.z() : -half_extents.z());
    m.mesh.vertices.push_back(world_from_object * c);
  }
  // Two triangles per face; each wound counter-clockwise seen from outside (checked against the
  // centre, so the table below need not be).
  static constexpr int kFaces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                                       {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  const Eigen::Vector3d& centre = world_from_object.translation;
  const auto& v = m.mesh.vertices;
  for (const auto& f : kFaces) {
    for (const Eigen::Vector3i t :
         {Eigen::Vector3i(f[0], f[1], f[2]), Eigen::Vector3i(f[0], f[2], f[3])}) {
      const Eigen::Vector3d n = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
      const bool outward = n.dot((v[t[0]] + v[t[1]] + v[t[2]]) / 3 - centre) > 0;
      m.mesh.triangles.push_back(outward ? t : Eigen::Vector3i(t[0], t[2], t[1]));
    }
  }
  m.rgb.assign(m.mesh.triangles.size(), rgb);
  return m;
}

namespace {
// Distinct, saturated colours (RGB) for up to 6 other stations, then repeating.
constexpr std::array<std::array<uint8_t, 3>, 6> kPalette = {{
    {255, 140, 0},   // orange
    {30, 144, 255},  // blue
    {220, 20, 60},   // crimson
    {50, 205, 50},   // green
    {186, 85, 211},  // orchid
    {255, 215, 0},   // gold
}};
}  // namespace

void OtherUsers::Note(const transport::UserStateSample& state, double now_s, double measured_s) {
  auto [it, inserted] = users_.try_emplace(state.station_id);
  User& u = it->second;
  if (inserted) {
    u.key = kOtherUserKeyBit | static_cast<uint64_t>(users_.size());
    u.rgb = kPalette[(users_.size() - 1) % kPalette.size()];
    ++stats_.users_seen;
  }
  u.state = state;
  u.received_s = now_s;
  u.measured_s = measured_s;
  if (state.shape == transport::HeldShape::kBox) {
    haptic::ObstacleBox b;
    b.id = ObstacleId(u.key);
    b.box.centre = state.world_from_object.translation;
    b.stamp = measured_s;
    velocity_.Update(&b);
    u.velocity = b.velocity;
  } else {
    u.velocity.setZero();
  }
  u.alive = true;
  ++stats_.states;
  if (state.shape != transport::HeldShape::kBox) ++stats_.not_drawable;
}

void OtherUsers::SetAlive(const std::string& station, bool alive) {
  auto it = users_.find(station);
  if (it == users_.end()) return;  // never seen a state: nothing to draw or hide
  if (it->second.alive && !alive) ++stats_.users_lost;
  it->second.alive = alive;
}

std::vector<std::pair<uint64_t, ColoredMesh>> OtherUsers::Pieces(double now_s,
                                                                 double max_age_s) const {
  std::vector<std::pair<uint64_t, ColoredMesh>> out;
  for (const auto& [id, u] : users_) {
    if (!u.alive || now_s - u.received_s > max_age_s) continue;
    if (u.state.shape != transport::HeldShape::kBox) continue;
    out.emplace_back(u.key, BoxPiece(u.state.world_from_object, u.state.box_half_extents, u.rgb));
  }
  return out;
}

int OtherUsers::Obstacles(double now_s, double max_age_s, haptic::ObstacleBox* out,
                          int capacity) const {
  int n = 0;
  for (const auto& [id, u] : users_) {
    if (n >= capacity) break;
    if (!u.alive || now_s - u.received_s > max_age_s) continue;
    if (u.state.shape != transport::HeldShape::kBox) continue;
    haptic::ObstacleBox& b = out[n++];
    b.id = ObstacleId(u.key);
    b.box.centre = u.state.world_from_object.translation;
    b.box.rotation = u.state.world_from_object.RotationMatrix();
    b.box.half_extents = u.state.box_half_extents;
    b.velocity = u.velocity;
    b.stamp = u.measured_s;
  }
  return n;
}

std::string OtherUsers::StationOfObstacle(int id) const {
  for (const auto& [station, u] : users_)
    if (ObstacleId(u.key) == id) return station;
  return "";
}

double MeasuredAt(const transport::ReceivedUserState& r) {
  const double age = 1e-9 * static_cast<double>(r.receive_wall_ns - r.state.source_wall_ns);
  return 1e-9 * static_cast<double>(r.receive_mono_ns) - std::max(0.0, age);
}

void UserForceBoard::Write(const haptic::ObstacleState& s) noexcept {
  const uint32_t q = seq_.load(std::memory_order_relaxed);
  seq_.store(q + 1, std::memory_order_relaxed);  // odd: a write in progress
  std::atomic_thread_fence(std::memory_order_release);
  int n = 0;
  for (int i = 0; i < s.count && i < haptic::kMaxTracked; ++i) {
    const haptic::ObstacleForce& f = s.per_obstacle[i];
    if (!f.in_contact || f.weight <= 0) continue;
    id_[n].store(f.id, std::memory_order_relaxed);
    for (int k = 0; k < 3; ++k) force_[3 * n + k].store(f.force[k], std::memory_order_relaxed);
    ++n;
  }
  count_.store(n, std::memory_order_relaxed);
  seq_.store(q + 2, std::memory_order_release);
}

int UserForceBoard::Read(std::array<Entry, haptic::kMaxTracked>* out) const noexcept {
  for (;;) {
    const uint32_t q0 = seq_.load(std::memory_order_acquire);
    if (q0 & 1u) continue;  // a write in progress
    const int n = std::min(count_.load(std::memory_order_relaxed), haptic::kMaxTracked);
    for (int i = 0; i < n; ++i) {
      (*out)[i].id = id_[i].load(std::memory_order_relaxed);
      for (int k = 0; k < 3; ++k)
        (*out)[i].force[k] = force_[3 * i + k].load(std::memory_order_relaxed);
    }
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == q0) return n;
  }
}

std::vector<uint64_t> OtherUsers::Keys() const {
  std::vector<uint64_t> keys;
  for (const auto& [id, u] : users_) keys.push_back(u.key);
  return keys;
}

}  // namespace tp::station
