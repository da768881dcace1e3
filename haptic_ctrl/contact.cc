#include "haptic_ctrl/contact.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace tp::haptic {

using Vec3 = Eigen::Vector3d;

// ---------------------------------------------------------------- renderer

ContactRenderer::ContactRenderer(const ContactConfig& config)
    : config_(config), probe_(config.laptop_size) {
  // The constraint planes come from the first 8 triangles the box overlaps in FCL's traversal, as
  // before the world model had pieces. Collecting 64 and keeping the 8 of lowest global index
  // (BoxProbe's default, canonical across piece splits) picks planes by index, not by where the
  // box is: on the received docking model (backgrounds first, overlapping region pieces) the
  // laptop then caught on the slot's lips and both demo stations latched torque_limit (2 of 2
  // cycles blocked, 77 N); with 8 both docked every cycle, no fault (make demo, 2026-12-16).
  // Pieced and whole models then agree exactly only where at most 8 triangles overlap
  // (ContactConfig::max_hit_triangles = 64 restores the canonical choice).
  probe_.set_hit_capacity(config.max_hit_triangles);
  config_.Check("ContactConfig");
}

void ContactRenderer::Reset(const Vec3& x) noexcept {
  proxy_ = x;
  initialised_ = true;
  last_model_ = nullptr;  // check the proxy against the model at the next Step
  fade_from_.setZero();
  fade_step_.setZero();
  fade_total_ = 0;
  state_ = ContactState();
  state_.device = state_.proxy = x;
}

Vec3 ContactRenderer::Project(const Vec3& m_in) const noexcept {
  Vec3 m = m_in;
  const int n = state_.num_constraints;
  if (n == 0) return m;
  if (n >= 3) return Vec3::Zero();
  // Remove inward components; with two active planes slide along their intersection line.
  int active[2], na = 0;
  for (int i = 0; i < n; ++i)
    if (m.dot(state_.normals[i]) < 0) active[na++] = i;
  if (na == 0) return m;
  if (na == 1) {
    const Vec3& a = state_.normals[active[0]];
    m -= m.dot(a) * a;
    // The projection may now point into the other plane.
    if (n == 2) {
      const Vec3& b = state_.normals[active[0] == 0 ? 1 : 0];
      if (m.dot(b) < -1e-15) {
        const Vec3 d = a.cross(b);
        const double dn = d.norm();
        if (dn < 1e-9) return Vec3::Zero();
        const Vec3 u = d / dn;
        return m_in.dot(u) * u;
      }
    }
    return m;
  }
  const Vec3 d = state_.normals[0].cross(state_.normals[1]);
  const double dn = d.norm();
  if (dn < 1e-9) return Vec3::Zero();
  const Vec3 u = d / dn;
  return m_in.dot(u) * u;
}

bool ContactRenderer::AddNormal(const Vec3& n) noexcept {
  if (state_.num_constraints >= 3) return false;
  for (int c = 0; c < state_.num_constraints; ++c)
    if (state_.normals[c].dot(n) > 0.999) return false;
  state_.normals[state_.num_constraints++] = n;
  return true;
}

double ContactRenderer::PlaneTimeOfImpact(const CollisionModel& model, const Vec3& p,
                                          const Vec3& step, Vec3* normal) noexcept {
  int tris[8];
  ++state_.queries;
  const int n = probe_.HitTriangles(model, p + step, tris, 8);
  const Vec3 h = 0.5 * config_.laptop_size;
  double best = -1;
  for (int i = 0; i < n; ++i) {
    Vec3 nt = model.normal(tris[i]);
    const Vec3& v0 = model.vertex(tris[i], 0);
    if (nt.dot(p - v0) < 0) nt = -nt;
    const double gap =
        nt.dot(p - v0) - nt.cwiseAbs().dot(h);  // box's support plane to the triangle's plane
    const double closing = -nt.dot(step);
    if (gap < -1e-12 || closing <= 1e-15) continue;
    const double t = gap / closing;
    if (t <= 1.0 && (best < 0 || t < best)) {
      best = t;
      *normal = nt;
    }
  }
  return best;
}

bool ContactRenderer::AddConstraint(const CollisionModel& model, const Vec3& p, const Vec3& p_hit,
                                    const Vec3& m) noexcept {
  int tris[8];
  ++state_.queries;
  const int n = probe_.HitTriangles(model, p_hit, tris, 8);
  if (n == 0 || state_.num_constraints >= 3) return false;
  Vec3 best = Vec3::Zero();
  double best_dot = 1e300;
  for (int i = 0; i < n; ++i) {
    Vec3 nt = model.normal(tris[i]);
    // Orient towards the box (a mesh from received points has no reliable winding).
    if (nt.dot(p - model.vertex(tris[i], 0)) < 0) nt = -nt;
    const double d = nt.dot(m);
    bool dup = false;
    for (int c = 0; c < state_.num_constraints; ++c) dup |= state_.normals[c].dot(nt) > 0.999;
    if (!dup && d < best_dot) {
      best_dot = d;
      best = nt;
    }
  }
  if (best_dot > 1e299) return false;  // only planes we already have
  state_.normals[state_.num_constraints++] = best;
  return true;
}

const ContactState& ContactRenderer::Step(const CollisionModel& model, const Vec3& x,
                                          const Vec3& xdot) noexcept {
  if (!initialised_) Reset(x);
  // Constraints of the previous tick, kept only if the device still pushes into them.
  const int n_prev = state_.num_constraints;
  const std::array<Vec3, 3> prev = state_.normals;
  const bool was_stuck = state_.proxy_stuck;  // inside the model since a swap (Reset clears it)
  state_.num_constraints = 0;
  state_.queries = 0;
  state_.proxy_stuck = false;
  const Vec3 last_force = state_.force;  // as rendered, a fade in progress included
  Vec3 p = proxy_;
  const bool swapped = &model != last_model_ && last_model_ != nullptr;
  if (&model != last_model_) {
    last_model_ = &model;
    RecoverAfterSwap(model, x, prev, n_prev, &p);
  } else if (was_stuck) {
    // Still inside the model that a swap put around the proxy: released when the device point is
    // free (the proxy joins it there), else no contact force this tick either. Sweeping on from an
    // overlapping proxy would take the planes of the triangles around it as constraints and render
    // K times the whole proxy-device distance (2026-12-17: a swap left the proxy 90 mm from the
    // device and the next ticks' force latched torque_limit).
    ++state_.queries;
    if (!probe_.Collides(model, x))
      p = x;
    else
      state_.proxy_stuck = true;
  }
  bool done = state_.proxy_stuck;
  if (!done && (x - p).norm() < 1e-12) {
    // Not moving: the constraints of the last tick still hold.
    for (int i = 0; i < n_prev; ++i) state_.normals[state_.num_constraints++] = prev[i];
    done = true;
  }
  if (!done && n_prev > 0 && (x - p).norm() <= config_.max_substep)
    done = Slide(model, x, prev, n_prev, &p);
  if (!done) Sweep(model, x, &p);
  proxy_ = p;
  // A stuck proxy renders no spring force: in a region whose gains are on without a constraint
  // (inside the slot) K (p - x) would otherwise be rendered over the whole proxy-device distance
  // (2026-12-17: 282 N at t = 6.357 s of the demo, proxy 111 mm from the device, torque_limit).
  Force(state_.proxy_stuck ? x : p, x, xdot);
  state_.proxy = p;
  Fade(swapped, last_force);
  return state_;
}

void ContactRenderer::Fade(bool swapped, const Vec3& last_force) noexcept {
  const ContactConfig& c = config_;
  if (swapped && c.swap_fade_time > 0 &&
      (last_force - state_.force).norm() > c.swap_fade_min_force) {
    fade_from_ = last_force;
    fade_step_ = last_force - state_.force;
    fade_total_ = std::max(1, static_cast<int>(std::lround(c.swap_fade_time / c.sample_period)));
    state_.fade_ticks_left = fade_total_;
  }
  if (state_.fade_ticks_left > 0) {
    // The swap's force step (old - new at the swap) is blended out linearly, on top of the new
    // model's force of this tick, and the sum is kept, per axis, between this tick's new force and
    // the force rendered before the swap. So a change after the swap is rendered at once: a
    // deeper press stiffens the wall as without a fade, and a new force that falls away (the device
    // free the tick after a swap put a surface around it) leaves no phantom force. (2026-12-17: the
    // unclamped step rendered +35 N into the slot for a laptop that was free, velocity_limit; a
    // pure blend w F_old + (1 - w) F_new(t) instead let the device sink 19 cm into a face during
    // the 0.5 s fade, torque_limit.)
    const double w = static_cast<double>(state_.fade_ticks_left) / fade_total_;
    Vec3 f = state_.force + w * fade_step_;
    for (int a = 0; a < 3; ++a)
      f[a] = std::clamp(f[a], std::min(fade_from_[a], state_.force[a]),
                        std::max(fade_from_[a], state_.force[a]));
    state_.fade_force = f - state_.force;
    state_.force = f;
    --state_.fade_ticks_left;
  } else {
    state_.fade_force.setZero();
  }
}

void ContactRenderer::RecoverAfterSwap(const CollisionModel& model, const Vec3& x,
                                       const std::array<Vec3, 3>& prev, int n_prev,
                                       Vec3* proxy) noexcept {
  const ContactConfig& c = config_;
  Vec3& p = *proxy;
  ++state_.queries;
  if (probe_.Collides(model, p)) {
    // The usual case with models from received points: the surface moved a little under a proxy
    // in contact. Push the proxy out along last tick's normals (up to 2 sub-steps), then back
    // towards the surface by bisection; else jump to x if x is free; else stuck.
    bool fixed = false;
    for (int i = 0; i < n_prev && !fixed; ++i) {
      for (int k = 1; k <= 8 && !fixed; ++k) {
        const Vec3 out = p + (0.25 * k * c.max_substep) * prev[i];
        ++state_.queries;
        if (probe_.Collides(model, out)) continue;
        double lo = 0, hi = 1;  // lo: colliding (p), hi: free (out)
        for (int b = 0; b < c.bisection_iterations; ++b) {
          const double mid = 0.5 * (lo + hi);
          ++state_.queries;
          if (probe_.Collides(model, p + mid * (out - p)))
            lo = mid;
          else
            hi = mid;
        }
        p += hi * (out - p);
        fixed = true;
      }
    }
    ++state_.queries;
    if (!fixed && !probe_.Collides(model, x)) {
      p = x;
      fixed = true;
    }
    state_.proxy_stuck = !fixed;
  }
}

bool ContactRenderer::Slide(const CollisionModel& model, const Vec3& x,
                            const std::array<Vec3, 3>& prev, int n_prev, Vec3* proxy) noexcept {
  Vec3& p = *proxy;
  const Vec3 m_full = x - p;
  // (1) The whole move is free: contact released.
  ++state_.queries;
  if (!probe_.Collides(model, p + m_full)) {
    p += m_full;
    return true;
  }
  // (2) The move with its inward components along last tick's planes removed is free: slide, same
  // planes. Otherwise those planes stay as the constraints the sweep starts from.
  for (int i = 0; i < n_prev; ++i)
    if (m_full.dot(prev[i]) < 0) state_.normals[state_.num_constraints++] = prev[i];
  const Vec3 m = Project(m_full);
  if (state_.num_constraints == 0 || m.norm() > config_.max_substep) return false;
  ++state_.queries;
  if (m.norm() < 1e-12 || !probe_.Collides(model, p + m)) {
    p += m;
    return true;
  }
  return false;
}

void ContactRenderer::Sweep(const CollisionModel& model, const Vec3& x, Vec3* proxy) noexcept {
  const ContactConfig& c = config_;
  Vec3& p = *proxy;
  for (int iter = 0; iter < 4; ++iter) {
    const Vec3 m = Project(x - p);
    const double len = m.norm();
    if (len < 1e-12) break;
    const int nsub = std::max(1, static_cast<int>(std::ceil(len / c.max_substep)));
    const Vec3 step = m / nsub;
    Vec3 p_hit = p;
    bool hit = false, by_toi = false;
    for (int s = 0; s < nsub; ++s) {
      ++state_.queries;
      if (!probe_.Collides(model, p + step)) {
        p += step;
        continue;
      }
      double lo = 0, hi = 1;
      // Time of impact against the planes of the triangles the box overlaps at the end of the
      // sub-step: exact for a face contact; verified (free just before, overlapping just after),
      // else bisection.
      Vec3 toi_normal;
      const double t_toi = PlaneTimeOfImpact(model, p, step, &toi_normal);
      if (t_toi >= 0) {
        const double eps = 1e-9 / step.norm();
        const double t_free = std::max(0.0, t_toi - eps), t_hit = std::min(1.0, t_toi + eps);
        state_.queries += 2;
        if (!probe_.Collides(model, p + t_free * step) &&
            probe_.Collides(model, p + t_hit * step)) {
          p += t_free * step;
          hit = true;
          by_toi = true;
          if (!AddNormal(toi_normal)) iter = 4;  // nothing new to slide along: stay here
          break;
        }
      }
      for (int k = 0; k < c.bisection_iterations; ++k) {
        const double mid = 0.5 * (lo + hi);
        ++state_.queries;
        if (probe_.Collides(model, p + mid * step))
          hi = mid;
        else
          lo = mid;
      }
      p_hit = p + hi * step;
      p += lo * step;
      hit = true;
      break;
    }
    if (!hit || iter >= 4) break;
    if (by_toi) continue;                           // the constraint came with the time of impact
    if (!AddConstraint(model, p, p_hit, m)) break;  // nothing new to slide along: stay here
  }
}

void ContactRenderer::Force(const Vec3& p, const Vec3& x, const Vec3& xdot) noexcept {
  const ContactConfig& c = config_;
  // Regions.
  const Eigen::Matrix3d& Rst = c.station_from_task;
  const Vec3 x_task = Rst.transpose() * x, dx_task = Rst.transpose() * (p - x),
             v_task = Rst.transpose() * xdot;
  unsigned active = 0;
  const bool inside = (x_task.array() >= c.slot_min_in_task.array()).all() &&
                      (x_task.array() <= c.slot_max_in_task.array()).all();
  state_.depth = 0;
  state_.normal.setZero();
  for (int i = 0; i < state_.num_constraints; ++i) {
    const Vec3 nt = Rst.transpose() * state_.normals[i];
    int axis;
    nt.cwiseAbs().maxCoeff(&axis);
    if (axis == 0)
      active |= 1u << static_cast<int>(inside ? Region::kInsideBottom : Region::kFrontBack);
    if (axis == 1) active |= 1u << static_cast<int>(Region::kLeftRight);
    if (axis == 2) active |= 1u << static_cast<int>(Region::kTopBottom);
    const double d = state_.normals[i].dot(p - x);
    if (d > state_.depth) {
      state_.depth = d;
      state_.normal = state_.normals[i];
    }
  }
  if (inside) active |= 1u << static_cast<int>(Region::kInside);
  if (active == 0) active = 1u << static_cast<int>(Region::kFree);
  Vec3 k = Vec3::Zero(), b = Vec3::Zero();
  Region top = Region::kFree;
  for (int r = 0; r < kNumRegions; ++r) {
    if (!(active & (1u << r))) continue;
    top = static_cast<Region>(r);
    for (int a = 0; a < 3; ++a) {
      k[a] = std::max(k[a], c.stiffness[static_cast<int>(c.table[r][a])]);
      b[a] = std::max(b[a], c.damping[static_cast<int>(c.table[r][3 + a])]);
    }
  }
  // Inside-bottom outranks left/right etc. in the report even though it is earlier... keep enum
  // order: the enum is ordered free < top/bottom < left/right < front/back < inside <
  // inside-bottom.
  Vec3 f_task = Vec3::Zero();
  for (int a = 0; a < 3; ++a) {
    if (k[a] > 0) {
      if (std::abs(dx_task[a]) > 1e-12) {
        const double spring = k[a] * dx_task[a];
        double fa = spring - b[a] * v_task[a];
        if (fa * spring < 0) fa = 0;  // unilateral: never pull towards the surface
        f_task[a] = fa;
      }
    } else if (b[a] > 0) {
      f_task[a] = -b[a] * v_task[a];
    }
  }
  state_.device = x;
  state_.proxy = p;
  state_.force = Rst * f_task;
  state_.region = top;
  state_.active_regions = active;
  state_.k_task = k;
  state_.b_task = b;
}

}  // namespace tp::haptic
