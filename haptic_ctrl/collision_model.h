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
// COLLISION MODEL. CollisionModel holds an FCL BVH (OBBRSS) of triangles, built either from a
// triangle mesh (FromMesh) or from a point set (FromPoints: points -> occupied voxels -> the
// exposed faces of one box per voxel). Models are immutable after construction, so the 1 kHz loop
// can read one while another thread builds the next (see ModelExchange in haptic_controller.h).
// Queries (BoxProbe) use FCL's own GJK (GST_INDEP), boolean collision and distance only, on
// preallocated results: no heap allocation, no EPA (tested in haptic_alloc_test.cc by counting
// allocations).
//
#pragma once

#include <Eigen/Core>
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

}  // namespace tp::haptic
