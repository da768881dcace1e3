// Contact rendering of the docking task (paper Sec. 3.2, Table 2): the laptop, a box held at the
// WAM's tool point, against the docking station's collision geometry, with FCL.
//
// FRAMES. Everything here is in the STATION frame (the frame the collision model is given in: the
// synthetic scene's world frame for the dock mesh, later the frame of the received points). The
// laptop is an axis-aligned box of the station frame centred on the device point x (the 4-DOF WAM
// cannot render torques, paper Sec. 3.2, so the laptop's orientation is not rendered). The TASK
// frame of Table 2 is station_from_task (columns: task x = insertion axis "front/back", y =
// "left/right", z = "top/bottom", in station coordinates).
//
// COLLISION MODEL. CollisionModel holds an FCL BVH (OBBRSS) of triangles, built either from a
// triangle mesh (FromMesh) or from a point set (FromPoints: points -> occupied voxels -> the
// exposed faces of one box per voxel). Models are immutable after construction, so the 1 kHz loop
// can read one while another thread builds the next (see ModelExchange in haptic_controller.h).
// Queries (BoxProbe) use FCL's own GJK (GST_INDEP), boolean collision and distance only, on
// preallocated results: no heap allocation, no EPA (tested in haptic_controller_test.cc by counting
// operator new).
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
// surface); else moved to x when x is free; else `proxy_stuck` (no force while stuck). LIMITATION:
// the models are triangle surfaces, so a box lying wholly inside a closed solid without touching
// its faces is "free". The proxy never gets there by moving (sub-steps), but a model swapped in so
// that the proxy ends up deep inside a solid is not detected (a voxel inside test would be).
// Penetration: depth = max_i n_i . (p - x) over the constraints, normal = the constraint of that
// max.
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
// Gain levels H, M, L are numbers in the config (config/contact.yaml); the table is the paper's.
//
// PASSIVITY. A sampled virtual wall K with virtual damper B on a device with physical damping b is
// passive if b > K T / 2 + |B| (Colgate & Schenkel 1997); treating the zero-order hold as a
// negative damping -K T / 2, the coupled system stays stable while b + B > K T / 2 (Gillespie &
// Cutkosky 1996). PassivityReport evaluates both for the configured levels; the eval tool shows
// stability in simulation (tp_eval_haptics, section stability).
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

namespace tp::haptic {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;   // station frame, m
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices
};

// The exposed faces of one axis-aligned box of side `voxel` per occupied voxel (voxel centres at
// integer multiples of `voxel`). Throws tp::InputError for no points, a non-finite point or a voxel
// size <= 0 or non-finite, or more than 2^20 voxels.
TriangleMesh VoxelBoxMesh(const std::vector<Eigen::Vector3d>& points, double voxel,
                          const std::string& context);

class CollisionModel {
 public:
  // Throws tp::InputError (prefixed by `context`) for an empty mesh, a non-finite vertex, a
  // triangle index out of range, or a degenerate (zero-area) triangle.
  static std::unique_ptr<CollisionModel> FromMesh(const TriangleMesh& mesh,
                                                  const std::string& context);
  // VoxelBoxMesh then FromMesh.
  static std::unique_ptr<CollisionModel> FromPoints(const std::vector<Eigen::Vector3d>& points,
                                                    double voxel, const std::string& context);
  ~CollisionModel();
  CollisionModel(const CollisionModel&) = delete;
  CollisionModel& operator=(const CollisionModel&) = delete;

  int num_triangles() const { return static_cast<int>(normals_.size()); }
  const TriangleMesh& mesh() const { return mesh_; }
  // Outward normal of triangle i by its winding (right-hand rule).
  const Eigen::Vector3d& normal(int i) const { return normals_[i]; }
  Eigen::Vector3d centroid(int i) const;

  struct Impl;  // FCL objects (kept out of this header)
  const Impl& impl() const { return *impl_; }

 private:
  CollisionModel() = default;
  TriangleMesh mesh_;
  std::vector<Eigen::Vector3d> normals_;
  std::unique_ptr<Impl> impl_;
};

// A box of fixed size, axis-aligned in the station frame, queried against a model. Owns
// preallocated FCL request/result objects: construct outside the loop; queries are noexcept and do
// not allocate. Not thread-safe (one per loop).
class BoxProbe {
 public:
  explicit BoxProbe(const Eigen::Vector3d& size);  // full side lengths, m, > 0 (tp::InputError)
  ~BoxProbe();
  BoxProbe(const BoxProbe&) = delete;
  BoxProbe& operator=(const BoxProbe&) = delete;

  const Eigen::Vector3d& size() const { return size_; }
  // True when the box centred at `center` overlaps a triangle of the model.
  bool Collides(const CollisionModel& model, const Eigen::Vector3d& center) noexcept;
  // Distance from the box at `center` to the model (<= 0 when colliding), the nearest triangle and
  // the points realising it. Returns false when FCL reports no triangle.
  bool Nearest(const CollisionModel& model, const Eigen::Vector3d& center, double* distance,
               int* triangle, Eigen::Vector3d* p_box, Eigen::Vector3d* p_model) noexcept;
  // Triangles overlapping the box at `center` (at most `max`, <= 8, FCL's traversal order); returns
  // their number (0 when free).
  int HitTriangles(const CollisionModel& model, const Eigen::Vector3d& center, int* tris,
                   int max) noexcept;
  long queries() const { return queries_; }
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  Eigen::Vector3d size_;
  long queries_ = 0;
};

enum class Region : int { kFree = 0, kTopBottom, kLeftRight, kFrontBack, kInside, kInsideBottom };
constexpr int kNumRegions = 6;
const char* RegionName(Region r);
enum class GainLevel : int { kZero = 0, kLow, kMedium, kHigh };

struct ContactConfig {
  // Gain levels (Table 2's H, M, L): stiffness N/m, damping N s/m, each >= 0.
  std::array<double, 4> stiffness{0.0, 500.0, 1000.0, 2500.0};  // indexed by GainLevel
  std::array<double, 4> damping{0.0, 2.0, 6.0, 10.0};
  // Table 2: per region, Kx Ky Kz Bx By Bz as levels. Default = the paper's table.
  std::array<std::array<GainLevel, 6>, kNumRegions> table{};
  Eigen::Vector3d laptop_size{0.30, 0.22, 0.025};                        // m, station axes
  Eigen::Matrix3d station_from_task = Eigen::Matrix3d::Identity();       // rotation
  Eigen::Vector3d slot_min_in_task{0, 0, 0}, slot_max_in_task{0, 0, 0};  // "inside" volume of x
  double max_substep = 0.005;     // m, <= laptop's smallest side / 2
  int bisection_iterations = 10;  // 1..30
  double sample_period = 1e-3;    // s, for PassivityReport

  ContactConfig();  // fills `table` with the paper's Table 2
  // Throws tp::InputError (prefixed by `context`) for a negative or non-finite gain, a
  // non-rotation, a bad laptop size, slot_min > slot_max, max_substep outside (0, smallest side /
  // 2], bad iterations.
  void Check(const std::string& context) const;
};

// Reads config/contact.yaml (see that file for the fields). Missing optional fields keep the
// defaults.
ContactConfig LoadContactConfig(const std::string& path);
ContactConfig ParseContactConfig(const std::string& yaml_text, const std::string& name);

struct PassivityReport {
  double k_high = 0, b_high_axis = 0, k_t_half = 0;  // K_H, B on the same axis, K_H T / 2
  // b_required_passive = K T/2 + B (Colgate), b_required_stable = K T/2 - B (Gillespie-Cutkosky)
  double b_required_passive = 0, b_required_stable = 0;
};
PassivityReport EvaluatePassivity(const ContactConfig& c);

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
  bool proxy_stuck = false;  // proxy found inside the model (model swap)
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
};

}  // namespace tp::haptic
