// The collision geometry of the contact rendering (haptic_ctrl/contact.h): triangle meshes, the
// FCL model built from them, and the box probe that queries it from the 1 kHz loop.
//
// FRAMES. Everything here is in the STATION frame (the frame the collision model is given in: the
// synthetic scene's world frame for the dock mesh, later the frame of the received points). The
// laptop is an axis-aligned box of the station frame centred on the device point x (the 4-DOF WAM
// cannot render torques, paper Sec. 3.2, so the laptop's orientation is not rendered). The TASK
// frame of Table 2 is station_from_task (columns: task x = insertion axis "front/back", y =
// "left/right", z = "top/bottom", in station coordinates).
//
// COLLISION MODEL. CollisionModel holds an FCL BVH (AABB) of triangles, built either from a
// triangle mesh (FromMesh) or from a point set (FromPoints: points -> occupied voxels -> the
// exposed faces of one box per voxel). Models are immutable after construction, so the 1 kHz loop
// can read one while another thread builds the next (see ModelExchange in haptic_controller.h).
// Collision queries (BoxProbe) run FCL's BVH traversal with an exact separating-axis box-triangle
// test at the leaves (BoxTriangleOverlap), boolean only, on preallocated results: no heap
// allocation (tested in haptic_alloc_test.cc by counting allocations). Distance queries (Nearest,
// off the loop) use FCL's own GJK (GST_INDEP) on an OBBRSS tree built on first use. PIECES: a model
// may be composed of independently built CollisionPieces (one per received region,
// local_station/world_model.h); a query visits the pieces whose bounds the box reaches (a broad
// phase over per-piece AABBs) and answers as the model of the concatenated mesh.
//
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace fcl {
template <typename S>
class CollisionObject;
}  // namespace fcl

namespace tp::haptic {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;   // station frame, m
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices
};

// Whether the axis-aligned box of half sides `half` centred at the origin and the triangle (a, b,
// c) overlap (touching counts), by the separating-axis test of Akenine-Moller, "Fast 3D
// triangle-box overlap testing", J. Graphics Tools 6(1), 2001: the box's 3 face normals, the
// triangle's normal and the 9 cross products of the box's axes with the triangle's edges. Exact up
// to rounding (FCL's GJK, which it replaces at the leaves of the box queries, reports overlap up to
// its tolerance, 1e-6 m), and about 20 times cheaper. noexcept, no allocation.
bool BoxTriangleOverlap(const Eigen::Vector3d& half, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b, const Eigen::Vector3d& c) noexcept;

// The exposed faces of one axis-aligned box of side `voxel` per occupied voxel (voxel centres at
// integer multiples of `voxel`). Throws tp::InputError for no points, a non-finite point or a voxel
// size <= 0 or non-finite, or more than 2^20 voxels.
TriangleMesh VoxelBoxMesh(const std::vector<Eigen::Vector3d>& points, double voxel,
                          const std::string& context);

// One immutable piece of a collision model: a triangle mesh, its outward normals, its FCL BVH
// (AABB, for the box queries) and its axis-aligned bounds. Built once (the BVH build is the cost;
// the OBBRSS tree of the distance queries is built on the first Nearest), then shared by
// every CollisionModel composed of it (FromPieces) through shared_ptr<const>: a model of pieces
// never rebuilds a piece's BVH. Thread-safe to read from any number of threads.
class CollisionPiece {
 public:
  // Throws tp::InputError (prefixed by `context`) as CollisionModel::FromMesh.
  static std::shared_ptr<const CollisionPiece> FromMesh(const TriangleMesh& mesh,
                                                        const std::string& context);
  ~CollisionPiece();
  CollisionPiece(const CollisionPiece&) = delete;
  CollisionPiece& operator=(const CollisionPiece&) = delete;

  int num_triangles() const { return static_cast<int>(normals_.size()); }
  const TriangleMesh& mesh() const { return mesh_; }
  const Eigen::Vector3d& normal(int i) const { return normals_[i]; }
  // Bounds of the vertices, station frame, m.
  const Eigen::Vector3d& box_min() const { return box_min_; }
  const Eigen::Vector3d& box_max() const { return box_max_; }

  struct Impl;  // FCL objects (kept out of this header)
  const Impl& impl() const { return *impl_; }
  // The piece's FCL object for distance queries: built on the first call (allocates; thread-safe).
  const fcl::CollisionObject<double>& DistanceObject() const;

 private:
  CollisionPiece() = default;
  TriangleMesh mesh_;
  std::vector<Eigen::Vector3d> normals_;
  Eigen::Vector3d box_min_ = Eigen::Vector3d::Zero(), box_max_ = Eigen::Vector3d::Zero();
  std::unique_ptr<Impl> impl_;
};

// The collision model the contact queries: an ordered list of pieces. Triangle indices are GLOBAL:
// piece k's local triangle j is triangle offset(k) + j, offset(k) = the triangles of pieces 0..k-1,
// so a model of pieces answers every query (BoxProbe, normal, vertex, centroid) as one model
// FromMesh of the pieces' meshes concatenated in order (tested in collision_model_test.cc, exact).
// FromMesh builds a model of one piece.
// LIFETIME. A model holds shared references to its pieces; destroying it may free a piece (the
// last reference), so the 1 kHz loop never destroys one: it gets models through ModelExchange
// (haptic_controller.h), which hands retired models back to the producer to delete.
class CollisionModel {
 public:
  // Throws tp::InputError (prefixed by `context`) for an empty mesh, a non-finite vertex, a
  // triangle index out of range, or a degenerate (zero-area) triangle.
  static std::unique_ptr<CollisionModel> FromMesh(const TriangleMesh& mesh,
                                                  const std::string& context);
  // VoxelBoxMesh then FromMesh.
  static std::unique_ptr<CollisionModel> FromPoints(const std::vector<Eigen::Vector3d>& points,
                                                    double voxel, const std::string& context);
  // A model of already built pieces, in this order: no BVH is built (O(number of pieces)). Throws
  // tp::InputError (prefixed by `context`) for no pieces, a null piece, or more than 2^31 - 1
  // triangles in all.
  static std::unique_ptr<CollisionModel> FromPieces(
      std::vector<std::shared_ptr<const CollisionPiece>> pieces, const std::string& context);
  ~CollisionModel();
  CollisionModel(const CollisionModel&) = delete;
  CollisionModel& operator=(const CollisionModel&) = delete;

  int num_triangles() const { return offsets_.back(); }
  int num_pieces() const { return static_cast<int>(pieces_.size()); }
  const CollisionPiece& piece(int k) const { return *pieces_[k]; }
  const std::vector<std::shared_ptr<const CollisionPiece>>& pieces() const { return pieces_; }
  // Global index of piece k's first triangle (offset(num_pieces()) = num_triangles()).
  int offset(int k) const { return offsets_[k]; }
  // The piece holding global triangle i (0 <= i < num_triangles()) and its local index there.
  // O(log pieces), no allocation.
  int PieceOf(int i, int* local) const noexcept;
  // Outward normal of triangle i by its winding (right-hand rule).
  const Eigen::Vector3d& normal(int i) const noexcept;
  // Vertex k (0..2) of triangle i, station frame, m.
  const Eigen::Vector3d& vertex(int i, int k) const noexcept;
  Eigen::Vector3d centroid(int i) const noexcept;
  // The mesh of a model of ONE piece (FromMesh). A model of several pieces has no concatenated
  // mesh (aborts: a programming error; use vertex/normal, or ConcatenatedMesh off the loop).
  const TriangleMesh& mesh() const;
  // The pieces' meshes concatenated in order (global triangle order). Allocates.
  TriangleMesh ConcatenatedMesh() const;

 private:
  CollisionModel() = default;
  std::vector<std::shared_ptr<const CollisionPiece>> pieces_;
  std::vector<int> offsets_{0};  // size num_pieces() + 1
};

// A box of fixed size, axis-aligned in the station frame, queried against a model. Owns
// preallocated FCL request/result objects: construct outside the loop; the collision queries
// (Collides, HitTriangles) are noexcept and do not allocate. Not thread-safe (one per loop).
class BoxProbe {
 public:
  explicit BoxProbe(const Eigen::Vector3d& size);  // full side lengths, m, > 0 (tp::InputError)
  ~BoxProbe();
  BoxProbe(const BoxProbe&) = delete;
  BoxProbe& operator=(const BoxProbe&) = delete;

  const Eigen::Vector3d& size() const { return size_; }
  // True when the box centred at `center` overlaps a triangle of the model.
  bool Collides(const CollisionModel& model, const Eigen::Vector3d& center) noexcept;
  // Distance from the box at `center` to the model (<= 0 when colliding), the nearest triangle
  // (global index) and the points realising it. Returns false when FCL reports no triangle. A
  // model of pieces: the minimum over its pieces (the first piece on a tie), so the distance is
  // that of the concatenated model; where two triangles are equally near, which one is reported
  // depends on the BVH. NOT for the 1 kHz loop: the first Nearest on a piece builds its distance
  // tree (allocates, may throw std::bad_alloc).
  bool Nearest(const CollisionModel& model, const Eigen::Vector3d& center, double* distance,
               int* triangle, Eigen::Vector3d* p_box, Eigen::Vector3d* p_model);
  // Triangles overlapping the box at `center`: the `max` (<= 8) of lowest global index, ascending;
  // returns their number (0 when free). Canonical (independent of how the model is split into
  // pieces and of FCL's traversal order) as long as at most hit capacity (kMaxHits unless set)
  // triangles overlap the box; beyond that the first found are ranked and hit_overflows() counts
  // the query.
  static constexpr int kMaxHits = 64;
  int HitTriangles(const CollisionModel& model, const Eigen::Vector3d& center, int* tris,
                   int max) noexcept;
  long queries() const { return queries_; }
  long hit_overflows() const { return hit_overflows_; }
  // How many overlapping triangles HitTriangles collects before ranking (1..kMaxHits, default
  // kMaxHits): fewer is cheaper where many overlap (each is a leaf test) but canonical only up to
  // that many. Not thread-safe; set outside the loop.
  void set_hit_capacity(int n) { hit_capacity_ = n < 1 ? 1 : (n > kMaxHits ? kMaxHits : n); }
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  Eigen::Vector3d size_;
  long queries_ = 0;
  long hit_overflows_ = 0;
  int hit_capacity_ = kMaxHits;
};

}  // namespace tp::haptic
