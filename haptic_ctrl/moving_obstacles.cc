#include "haptic_ctrl/moving_obstacles.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/check.h"

namespace tp::haptic {

using Vec3 = Eigen::Vector3d;

// ---------------------------------------------------------------- separating axis test

void ComputeSatAxes(const OrientedBox& a, const OrientedBox& b, SatAxes* out) noexcept {
  const Vec3 d = a.centre - b.centre;
  int k = 0;
  auto add = [&](const Vec3& axis_in, bool cross) {
    Vec3 axis = axis_in;
    bool ok = true;
    if (cross) {
      const double n = axis.norm();
      ok = n > 1e-6;  // near-parallel edges: the face axes cover that case
      axis = ok ? Vec3(axis / n) : Vec3::Zero();
    }
    double ra = 0, rb = 0;
    for (int i = 0; i < 3; ++i) {
      ra += a.half_extents[i] * std::abs(a.rotation.col(i).dot(axis));
      rb += b.half_extents[i] * std::abs(b.rotation.col(i).dot(axis));
    }
    out->axis[k] = axis;
    out->valid[k] = ok;
    out->overlap[k] = ok ? ra + rb - std::abs(axis.dot(d)) : 0.0;
    ++k;
  };
  for (int i = 0; i < 3; ++i) add(a.rotation.col(i), false);
  for (int j = 0; j < 3; ++j) add(b.rotation.col(j), false);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) add(a.rotation.col(i).cross(b.rotation.col(j)), true);
}

namespace {
bool AllOverlap(const SatAxes& s) {
  for (int k = 0; k < 15; ++k)
    if (s.valid[k] && s.overlap[k] <= 0) return false;
  return true;
}
int MinOverlapAxis(const SatAxes& s) {
  int best = -1;
  for (int k = 0; k < 15; ++k)
    if (s.valid[k] && (best < 0 || s.overlap[k] < s.overlap[best] - 1e-12)) best = k;
  return best;
}
// R_k = ra + rb along axis k (independent of the centres' offset d).
double Reach(const SatAxes& s, int k, const Vec3& d) {
  return s.overlap[k] + std::abs(s.axis[k].dot(d));
}

// In contact along (axis, sign) with the laptop at offset d from the obstacle: behind the contact
// face (sign * L . d < R, even past the obstacle's centre: never popped through) and overlapping
// along every axis not parallel to it (still over the face).
bool StillBehind(const SatAxes& s, int axis, double sign, const Vec3& d) {
  if (sign * s.axis[axis].dot(d) >= Reach(s, axis, d)) return false;
  for (int k = 0; k < 15; ++k) {
    if (!s.valid[k] || k == axis || std::abs(s.axis[k].dot(s.axis[axis])) > 1 - 1e-9) continue;
    if (s.overlap[k] <= 0) return false;
  }
  return true;
}

// The laptop translating from offset d0 to d1 (from the obstacle's centre): the axis whose overlap
// begins last, when all overlap at once at some t in (0, 1], and in *sign the side it came from;
// -1 when the sweep misses or starts overlapping.
int SweepEntryAxis(const SatAxes& s, const Vec3& d0, const Vec3& d1, double* sign) {
  double t_in = -1e300, t_out = 1e300;
  int entry = -1;
  for (int k = 0; k < 15; ++k) {
    if (!s.valid[k]) continue;
    const double R = Reach(s, k, d1), a0 = s.axis[k].dot(d0), da = s.axis[k].dot(d1) - a0;
    double lo, hi;
    if (std::abs(da) < 1e-15) {
      if (std::abs(a0) >= R) return -1;  // never overlaps along k
      continue;
    }
    lo = (-R - a0) / da;
    hi = (R - a0) / da;
    if (lo > hi) std::swap(lo, hi);
    if (lo > t_in) {
      t_in = lo;
      entry = k;
    }
    t_out = std::min(t_out, hi);
  }
  // Missed, overlapping from the start (t_in < 0), or not yet reached this tick.
  if (entry < 0 || t_in >= t_out || t_in < 0 || t_in > 1) return -1;
  *sign = s.axis[entry].dot(d0) >= 0 ? 1.0 : -1.0;
  return entry;
}
}  // namespace

bool BoxBoxPenetration(const OrientedBox& a, const OrientedBox& b, double* depth,
                       Vec3* normal) noexcept {
  SatAxes s;
  ComputeSatAxes(a, b, &s);
  if (!AllOverlap(s)) return false;
  const int k = MinOverlapAxis(s);
  if (depth) *depth = s.overlap[k];
  if (normal) *normal = s.axis[k].dot(a.centre - b.centre) >= 0 ? s.axis[k] : Vec3(-s.axis[k]);
  return true;
}

// ---------------------------------------------------------------- exchange

namespace {
bool IsRotation(const Eigen::Matrix3d& R) {
  return R.allFinite() && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 &&
         R.determinant() > 0;
}
// The first problem with `b`, or nullptr.
const char* ObstacleProblem(const ObstacleBox& b) {
  if (!b.box.centre.allFinite()) return "box.centre is not finite";
  if (!IsRotation(b.box.rotation)) return "box.rotation is not a rotation matrix";
  if (!b.box.half_extents.allFinite() || (b.box.half_extents.array() <= 0).any() ||
      (b.box.half_extents.array() > 0.5).any())
    return "box.half_extents must be in (0, 0.5] m";
  if (!b.velocity.allFinite()) return "velocity is not finite";
  if (!std::isfinite(b.stamp)) return "stamp is not finite";
  return nullptr;
}
}  // namespace

std::string CheckObstacle(const ObstacleBox& b) {
  const char* p = ObstacleProblem(b);
  if (p == nullptr) return "";
  std::ostringstream s;
  s << "obstacle " << b.id << ": " << p;
  return s.str();
}

int ObstacleExchange::Publish(const ObstacleBox* boxes, int n) noexcept {
  ObstacleSet& s = slots_[back_];
  s.count = 0;
  for (int i = 0; i < n; ++i) {
    bool ok = ObstacleProblem(boxes[i]) == nullptr;
    for (int j = 0; j < s.count && ok; ++j) ok = s.boxes[j].id != boxes[i].id;  // duplicate id
    if (!ok) {
      rejected_invalid_.fetch_add(1);
      continue;
    }
    if (s.count >= kMaxObstacles) {
      refused_capacity_.fetch_add(1);
      continue;
    }
    s.boxes[s.count++] = boxes[i];
  }
  back_ = middle_.exchange(back_ | kNew, std::memory_order_acq_rel) & 3u;
  publishes_.fetch_add(1);
  return s.count;
}

bool ObstacleExchange::Acquire(const ObstacleSet** set) noexcept {
  bool changed = false;
  if (middle_.load(std::memory_order_acquire) & kNew) {
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & 3u;
    changed = true;
  }
  *set = &slots_[front_];
  return changed;
}

// ---------------------------------------------------------------- velocity

void ObstacleVelocityEstimator::Update(ObstacleBox* b) noexcept {
  Last* slot = nullptr;
  for (Last& l : last_)
    if (l.used && l.id == b->id) slot = &l;
  b->velocity.setZero();
  if (slot != nullptr) {
    const double dt = b->stamp - slot->stamp;
    if (dt > 0 && dt <= max_gap_) b->velocity = (b->box.centre - slot->centre) / dt;
  } else {
    for (Last& l : last_)
      if (!l.used && slot == nullptr) slot = &l;
    if (slot == nullptr) slot = &last_[static_cast<std::size_t>(b->id) % last_.size()];
  }
  slot->used = true;
  slot->id = b->id;
  slot->centre = b->box.centre;
  slot->stamp = b->stamp;
}

// ---------------------------------------------------------------- renderer

void ObstacleConfig::Check(const std::string& ctx) const {
  TP_THROW_UNLESS(std::isfinite(stiffness) && stiffness >= 0, ctx << ": stiffness must be >= 0");
  TP_THROW_UNLESS(std::isfinite(damping) && damping >= 0, ctx << ": damping must be >= 0");
  TP_THROW_UNLESS(std::isfinite(max_force) && max_force > 0, ctx << ": max_force must be > 0");
  TP_THROW_UNLESS(std::isfinite(horizon) && horizon >= 0 && horizon <= 1,
                  ctx << ": horizon must be in [0, 1] s");
  TP_THROW_UNLESS(std::isfinite(sample_period) && sample_period > 0 && sample_period <= 0.01,
                  ctx << ": sample_period must be in (0, 0.01] s");
  TP_THROW_UNLESS(std::isfinite(stale_after) && stale_after > sample_period,
                  ctx << ": stale_after must be > sample_period");
  TP_THROW_UNLESS(std::isfinite(ramp_time) && ramp_time >= sample_period,
                  ctx << ": ramp_time must be >= sample_period");
}

ObstacleRenderer::ObstacleRenderer(const ObstacleConfig& config, const Vec3& laptop_size)
    : config_(config), half_(0.5 * laptop_size) {
  config_.Check("ObstacleConfig");
  TP_THROW_UNLESS(laptop_size.allFinite() && (laptop_size.array() > 0).all(),
                  "ObstacleRenderer: laptop_size must be > 0");
}

void ObstacleRenderer::Reset(const Vec3& proxy) noexcept {
  last_proxy_ = proxy;
  have_last_ = false;  // the next Step takes x as the last device position
  for (Tracked& tr : tracked_) {
    tr.in_contact = false;
    tr.axis = -1;
  }
}

const ObstacleState& ObstacleRenderer::Step(const ObstacleSet* set, bool changed, double t,
                                            const Vec3& p_static, const Vec3& x,
                                            const Vec3& xdot) noexcept {
  const ObstacleConfig& c = config_;
  if (set != nullptr && changed) {
    for (Tracked& tr : tracked_) tr.present = false;
    for (int i = 0; i < set->count; ++i) {
      const ObstacleBox& b = set->boxes[i];
      Tracked* slot = nullptr;
      for (Tracked& tr : tracked_)
        if (tr.used && tr.box.id == b.id) slot = &tr;
      if (slot == nullptr) {
        for (Tracked& tr : tracked_)
          if (!tr.used && slot == nullptr) slot = &tr;
        if (slot == nullptr) {
          ++state_.refused_tracking;
          continue;
        }
        *slot = Tracked();
        slot->used = true;
      }
      slot->box = b;
      slot->present = true;
    }
  }
  if (!have_last_) {
    last_proxy_ = p_static;
    last_x_ = x;
    have_last_ = true;
  }
  const Vec3 dx = x - last_x_;  // the displacement last tick's forces acted over
  last_x_ = x;
  const double dw = c.sample_period / c.ramp_time;
  Vec3 p = p_static;
  Vec3 total = Vec3::Zero();
  int n_out = 0;
  for (Tracked& tr : tracked_) {
    if (!tr.used) continue;
    const double age = t - tr.box.stamp;
    const bool fresh = tr.present && age <= c.stale_after;
    tr.weight = fresh ? std::min(1.0, tr.weight + dw) : std::max(0.0, tr.weight - dw);
    if (tr.weight < 1e-9) tr.weight = 0.0;  // rounding of the ramp's sums
    if (!fresh && tr.weight <= 0.0) {
      if (tr.present)
        ++state_.stale_drops;
      else
        ++state_.removed_drops;
      tr = Tracked();
      continue;
    }
    tr.energy -= tr.last_force.dot(dx);
    tr.last_force.setZero();
    OrientedBox obs = tr.box.box;
    obs.centre += std::clamp(age, 0.0, c.horizon) * tr.box.velocity;
    OrientedBox lap;
    lap.centre = p;
    lap.half_extents = half_;
    SatAxes now;
    ComputeSatAxes(lap, obs, &now);
    ObstacleForce& out = state_.per_obstacle[n_out++];
    out = ObstacleForce();
    out.id = tr.box.id;
    out.weight = tr.weight;
    out.fading_out = !fresh;
    out.energy = tr.energy;
    // The push axis (header comment): kept while in contact, else the axis entered last on the
    // sweep from last tick's proxy (exact for a translation), else the SAT's minimum.
    int axis = -1;
    double sign = 1;
    if (tr.in_contact && tr.axis >= 0 && now.valid[tr.axis]) {
      if (StillBehind(now, tr.axis, tr.sign, p - obs.centre)) {
        axis = tr.axis;
        sign = tr.sign;
      }
    } else {
      axis = SweepEntryAxis(now, last_proxy_ - obs.centre, p - obs.centre, &sign);
      if (axis < 0 && AllOverlap(now)) {
        axis = MinOverlapAxis(now);
        sign = now.axis[axis].dot(p - obs.centre) >= 0 ? 1.0 : -1.0;
      }
    }
    if (axis < 0) {
      tr.in_contact = false;
      tr.axis = -1;
      continue;
    }
    const Vec3 n = sign * now.axis[axis];
    const double along = now.axis[axis].dot(p - obs.centre);
    // ra + rb - sign * along: the push that separates the boxes along n, even past the centre.
    const double push = now.overlap[axis] + std::abs(along) - sign * along;
    p += push * n;
    tr.in_contact = true;
    tr.axis = axis;
    tr.sign = sign;
    const double spring = c.stiffness * push;
    double f = spring - c.damping * n.dot(xdot - tr.box.velocity);
    f = tr.weight * std::clamp(f, 0.0, c.max_force);
    // Passivity controller: while the observer shows a deficit, a damper on the device's normal
    // velocity, alpha = min(passivity_damping, -E / (v^2 T)) (the damping that would repay the
    // deficit in one tick), the force kept in [0, max_force]: it only ever takes energy out.
    if (c.passivity_control && tr.energy < 0) {
      const double vn = n.dot(xdot);
      const double alpha =
          std::min(c.passivity_damping, -tr.energy / (vn * vn * c.sample_period + 1e-300));
      f = std::clamp(f - alpha * vn, 0.0, c.max_force * tr.weight);
      out.pc_active = true;
      ++state_.pc_ticks;
    }
    tr.last_force = f * n;
    out.force = tr.last_force;
    out.normal = n;
    out.depth = push;
    out.in_contact = true;
    total += out.force;
  }
  (void)x;  // the spring is between the pushed proxy and the static proxy (== x when free)
  state_.count = n_out;
  tracked_count_ = n_out;
  state_.proxy = p;
  state_.force = total;
  last_proxy_ = p;
  return state_;
}

}  // namespace tp::haptic
