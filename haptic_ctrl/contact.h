// Contact rendering of the docking task (paper Sec. 3.2, Table 2): the laptop, a box held at the
// WAM's tool point, against the docking station's collision geometry, with FCL.
//
// FRAMES: see haptic_ctrl/collision_model.h (everything is in the station frame; the laptop is an
// axis-aligned box of that frame centred on the device point x).
//
// GOD-OBJECT (Zilles & Salisbury 1995, for a box). ContactRenderer keeps a proxy box that never
// penetrates the model. Each Step moves the proxy from where it was towards the device point x:
//   repeat up to 4 times: m = x - p, with the inward components along the constraint normals found
//   so far removed (1 plane: tangent plane; 2: their intersection line; 3: no motion); advance p
//   along m in sub-steps no longer than max_substep (<= half the laptop's smallest side, so
//   consecutive boxes overlap and the swept volume is covered: a wall of ANY thickness, even one
//   triangle, is never crossed); at the first colliding sub-step, find the time of impact: against
//   the planes of the triangles the box overlaps at the sub-step's end (exact for a face contact;
//   accepted when the box is free just before it and overlapping just after, the plane's normal
//   becoming the constraint), else by bisection (bisection_iterations) for the last free position;
//   of the triangles the box overlaps just beyond it, the one whose normal (oriented towards the
//   box) opposes the motion most becomes a new constraint.
// Fast path (what keeps sliding cheap: FCL's box-vs-mesh query costs ~1 us when it finds an overlap
// early but ~6 us near a face without one): if the last tick had constraints and the move is at
// most one sub-step, first try the whole move (free: contact released), then the move with the
// inward components along last tick's planes removed (free: slide); otherwise the general procedure
// above. After a model swap (a different model pointer) the proxy is checked: if the box overlaps
// the new model (a surface from received points moved a little under a proxy in contact), it is
// pushed out along last tick's constraint normals (up to 2 sub-steps, then bisected back to the
// surface); else moved to x when x is free; else `proxy_stuck`: no contact force, every tick,
// until x is free (the proxy then joins it) or the next swap.
// SWAP FADE: a model swap that changes the force by more than swap_fade_min_force (a spurious
// surface from stereo noise vanishing under a device pressed into it: the force would drop from
// tens of N to 0 in one tick and the user's own push would throw the arm) renders
// F = F_new + (1 - k / N) (F_old - F_new) for the next N = swap_fade_time / sample_period ticks
// (k = ticks since the swap): a convex blend of two admissible forces, so it never pulls towards a
// surface. Updating the intermediate representation at a low rate with the force blended between
// versions follows Mark et al., "Adding force feedback to graphics systems", SIGGRAPH 1996.
// LIMITATION: the models are triangle surfaces, so a box lying wholly inside a closed solid without
// touching its faces is "free". The proxy never gets there by moving (sub-steps), but a model
// swapped in so that the proxy ends up deep inside a solid is not detected (a voxel inside test
// would be). Penetration: depth = max_i n_i . (p - x) over the constraints, normal = the constraint
// of that max.
//
// FORCE (paper: F = K(X) dX + B(X) dXdot, gains constant per region, Table 2). In the task frame,
// dX = p - x (proxy minus device), and per axis a:
//   F_a = K_a dX_a - B_a xdot_a, where the damper acts on an axis with K_a > 0 only while its
//   spring is compressed (|dX_a| > 0), and is clamped so that F_a never pulls towards the surface
//   (unilateral contact); on an axis with K_a = 0 and B_a > 0 (Table 2's "inside", B_x = L) it is a
//   drag. xdot is the device velocity relative to the (static) station.
// K_a, B_a: the element-wise maximum over the regions that are active:
//   free space (none of the others), top/bottom, left/right, front/back (a constraint whose
//   normal's largest task component is z, y or x), inside (x in the slot volume, a task-frame box
//   from the config), inside-bottom (inside and a constraint along task x: the laptop touches the
//   back).
// The gains and regions: haptic_ctrl/contact_config.h; the geometry: haptic_ctrl/collision_model.h.
//
#pragma once

#include <Eigen/Core>
#include <array>

#include "haptic_ctrl/collision_model.h"
#include "haptic_ctrl/contact_config.h"

namespace tp::haptic {

struct ContactState {
  Eigen::Vector3d device = Eigen::Vector3d::Zero();  // x, station frame
  Eigen::Vector3d proxy = Eigen::Vector3d::Zero();   // p, station frame
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // on the user (device), station frame, N
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // deepest constraint's normal (0 if none)
  double depth = 0.0;                                // m, >= 0
  std::array<Eigen::Vector3d, 3> normals{};          // constraint normals this step
  int num_constraints = 0;
  Region region = Region::kFree;  // the highest active in the enum's order
  unsigned active_regions = 1;    // bit r set when Region r is active
  Eigen::Vector3d k_task = Eigen::Vector3d::Zero(), b_task = Eigen::Vector3d::Zero();
  int queries = 0;           // FCL queries this step
  bool proxy_stuck = false;  // proxy inside the model since a swap: no contact force (x not free)
  // Model-swap fade (ContactConfig::swap_fade_time): the part of `force` that is the previous
  // model's force blending out, and the ticks left of the blend (0 = none).
  Eigen::Vector3d fade_force = Eigen::Vector3d::Zero();
  int fade_ticks_left = 0;
};

class ContactRenderer {
 public:
  // Validates (throws tp::InputError) and allocates the probe.
  explicit ContactRenderer(const ContactConfig& config);
  const ContactConfig& config() const { return config_; }

  // Places the proxy at x (station frame) and forgets the constraints. Call before the first Step
  // and after a jump.
  void Reset(const Eigen::Vector3d& x) noexcept;
  // One 1 kHz tick: moves the proxy, computes the force. x, xdot: device point and velocity
  // (station frame, finite: the caller checks). noexcept, no allocation.
  const ContactState& Step(const CollisionModel& model, const Eigen::Vector3d& x,
                           const Eigen::Vector3d& xdot) noexcept;
  const ContactState& state() const { return state_; }
  BoxProbe& probe() { return probe_; }

 private:
  // The named steps of Step (the header comment above describes each).
  // After a model swap: the proxy checked against the new model, then pushed out along last
  // tick's normals, moved to x, or left stuck (state_.proxy_stuck).
  void RecoverAfterSwap(const CollisionModel& model, const Eigen::Vector3d& x,
                        const std::array<Eigen::Vector3d, 3>& prev, int n_prev,
                        Eigen::Vector3d* proxy) noexcept;
  // The fast path while sliding (a move of at most one sub-step with constraints last tick): true
  // when the move is resolved (released, or slid along last tick's planes).
  bool Slide(const CollisionModel& model, const Eigen::Vector3d& x,
             const std::array<Eigen::Vector3d, 3>& prev, int n_prev,
             Eigen::Vector3d* proxy) noexcept;
  // The general procedure: up to 4 constrained moves towards x in sub-steps, each ending at a
  // time of impact with a new constraint.
  void Sweep(const CollisionModel& model, const Eigen::Vector3d& x,
             Eigen::Vector3d* proxy) noexcept;
  // The swap fade (header comment): starts a blend when `swapped` changed the force, applies it.
  void Fade(bool swapped, const Eigen::Vector3d& last_force) noexcept;
  // Regions, gains and the spring-damper force for proxy p and device x, xdot (into state_).
  void Force(const Eigen::Vector3d& p, const Eigen::Vector3d& x,
             const Eigen::Vector3d& xdot) noexcept;
  // Adds the normal of the triangle hit at p_hit that opposes the motion m most (oriented towards
  // p).
  bool AddConstraint(const CollisionModel& model, const Eigen::Vector3d& p,
                     const Eigen::Vector3d& p_hit, const Eigen::Vector3d& m) noexcept;
  Eigen::Vector3d Project(const Eigen::Vector3d& m) const noexcept;
  bool AddNormal(const Eigen::Vector3d& n) noexcept;
  // Earliest t in [0, 1] at which the box moving by t * step from p reaches the plane of a triangle
  // it overlaps at p + step (normal towards the box in *normal); -1 if none.
  double PlaneTimeOfImpact(const CollisionModel& model, const Eigen::Vector3d& p,
                           const Eigen::Vector3d& step, Eigen::Vector3d* normal) noexcept;

  ContactConfig config_;
  BoxProbe probe_;
  Eigen::Vector3d proxy_ = Eigen::Vector3d::Zero();
  bool initialised_ = false;
  const CollisionModel* last_model_ = nullptr;
  ContactState state_;
  // The swap fade: the force rendered before the swap and the step (old - new) at the swap, blended
  // out linearly over fade_total_ ticks (Fade: kept between the old and this tick's new force).
  Eigen::Vector3d fade_from_ = Eigen::Vector3d::Zero(), fade_step_ = Eigen::Vector3d::Zero();
  int fade_total_ = 0;
};

}  // namespace tp::haptic
