#include "haptic_ctrl/collision_model.h"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/triangle_p.h>
#include <fcl/geometry/shape/utility.h>
#include <fcl/math/bv/AABB.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/detail/convexity_based_algorithm/gjk.h>
#include <fcl/narrowphase/detail/gjk_solver_indep.h>
#include <fcl/narrowphase/detail/traversal/collision/mesh_shape_collision_traversal_node.h>
#include <fcl/narrowphase/detail/traversal/collision_node.h>
#include <fcl/narrowphase/distance.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <type_traits>
#include <unordered_set>

#include "core/check.h"

namespace tp::haptic {

using Vec3 = Eigen::Vector3d;
using Bvh = fcl::BVHModel<fcl::OBBRSSd>;
using AabbBvh = fcl::BVHModel<fcl::AABBd>;
using Vector3l = Eigen::Matrix<long, 3, 1>;

struct CollisionPiece::Impl {
  // Box collision queries (the 1 kHz loop): an AABB tree. The box is axis-aligned in the station
  // frame, so AABB-vs-AABB node tests are exact for it and cheap; and the tree builds in a fifth
  // of the time of an OBBRSS tree (2026-12-17, a 52 160-triangle received model: 100 ms against
  // 500 ms, CPU time; queries along a docking session 5 times faster).
  std::shared_ptr<AabbBvh> aabb;
  // Distance queries (BoxProbe::Nearest, not used by the loop): FCL's mesh-mesh distance needs an
  // RSS-type tree, built on the first Nearest.
  std::once_flag distance_once;
  std::shared_ptr<Bvh> bvh;
  std::unique_ptr<fcl::CollisionObjectd> object;
};

namespace {
// Broad-phase margin, m: a piece is skipped when the box's AABB misses the piece's AABB grown by
// this. The leaf test (BoxTriangleOverlap) is exact, FCL's GJK (other shapes) reports an overlap at
// separations below its tolerance (1e-6 m), so the margin (ten times that) never skips a piece
// whose triangles the leaf test would accept.
constexpr double kBroadPhaseMargin = 1e-5;

// FCL's BVH of a (checked) triangle mesh.
template <typename BV>
std::shared_ptr<fcl::BVHModel<BV>> BuildBvh(const TriangleMesh& mesh) {
  std::vector<fcl::Triangle> tris;
  tris.reserve(mesh.triangles.size());
  for (const Eigen::Vector3i& f : mesh.triangles) tris.emplace_back(f[0], f[1], f[2]);
  auto bvh = std::make_shared<fcl::BVHModel<BV>>();
  bvh->beginModel(static_cast<int>(tris.size()), static_cast<int>(mesh.vertices.size()));
  bvh->addSubModel(mesh.vertices, tris);
  bvh->endModel();
  return bvh;
}
}  // namespace

bool BoxTriangleOverlap(const Vec3& half, const Vec3& a, const Vec3& b, const Vec3& c) noexcept {
  // The box's face normals: the triangle's bounds against the box's.
  for (int k = 0; k < 3; ++k) {
    if (std::min({a[k], b[k], c[k]}) > half[k] || std::max({a[k], b[k], c[k]}) < -half[k])
      return false;
  }
  // The triangle's plane: the box's projection radius on the normal against the plane's offset.
  const Vec3 e[3] = {b - a, c - b, a - c};
  const Vec3 n = e[0].cross(e[1]);
  if (std::abs(n.dot(a)) > half.dot(n.cwiseAbs())) return false;
  // Box axis k x edge j. The triangle projects onto the axis at two distinct values at most (the
  // edge's two ends coincide), so test all three vertices (a degenerate axis gives 0 <= 0: no
  // separation, as it must).
  for (const Vec3& d : e) {
    const Vec3 axes[3] = {Vec3(0, -d.z(), d.y()), Vec3(d.z(), 0, -d.x()), Vec3(-d.y(), d.x(), 0)};
    for (const Vec3& u : axes) {
      const double pa = u.dot(a), pb = u.dot(b), pc = u.dot(c);
      const double r = half.dot(u.cwiseAbs());
      if (std::min({pa, pb, pc}) > r || std::max({pa, pb, pc}) < -r) return false;
    }
  }
  return true;
}

// FCL's GJKSolver_indep runs EPA (which allocates) on every overlapping box-triangle pair even when
// no contact information is asked for. The traversal calls the solver's shapeTriangleIntersect by
// name (a template, not virtual), so this solver hides it with a boolean test: for a box (the
// laptop; the only shape the probe queries) the separating-axis test above, exact and about 20
// times cheaper than GJK, which on a dense received mesh was most of the haptic loop's time
// (2026-12-17: about 340 leaf tests a tick with the laptop held at the slot's mouth); GJK for
// any other shape.
struct BooleanSolver : fcl::detail::GJKSolver_indep<double> {
  template <typename Shape>
  bool shapeTriangleIntersect(const Shape& s, const fcl::Transform3d& tf1, const Vec3& P1,
                              const Vec3& P2, const Vec3& P3, const fcl::Transform3d& tf2,
                              Vec3* /*contact_points*/, double* /*penetration_depth*/,
                              Vec3* /*normal*/) const {
    if constexpr (std::is_same_v<Shape, fcl::Boxd>) {
      // The triangle in the box's frame.
      const fcl::Transform3d box_from_mesh = tf1.inverse(Eigen::Isometry) * tf2;
      return BoxTriangleOverlap(0.5 * s.side, box_from_mesh * P1, box_from_mesh * P2,
                                box_from_mesh * P3);
    } else {
      fcl::TriangleP<double> tri(P1, P2, P3);
      fcl::detail::MinkowskiDiff<double> shape;
      shape.shapes[0] = &s;
      shape.shapes[1] = &tri;
      shape.toshape1.noalias() = tf2.linear().transpose() * tf1.linear();
      shape.toshape0 = tf1.inverse(Eigen::Isometry) * tf2;
      fcl::detail::GJK<double> gjk(gjk_max_iterations, gjk_tolerance);
      return gjk.evaluate(shape, -Vec3(1, 0, 0)) == fcl::detail::GJK<double>::Inside;
    }
  }
  template <typename Shape>
  bool shapeTriangleIntersect(const Shape& s, const fcl::Transform3d& tf, const Vec3& P1,
                              const Vec3& P2, const Vec3& P3, Vec3* cp, double* depth,
                              Vec3* normal) const {
    return shapeTriangleIntersect(s, tf, P1, P2, P3, fcl::Transform3d::Identity(), cp, depth,
                                  normal);
  }
};
using Solver = BooleanSolver;
using BoxNode = fcl::detail::MeshShapeCollisionTraversalNode<fcl::AABBd, fcl::Boxd, Solver>;

struct BoxProbe::Impl {
  // Collision: FCL's mesh-vs-box traversal (AABB nodes vs the box's AABB, the separating-axis
  // test at the leaves), set up here instead of through fcl::collide, whose set-up computes the
  // box's BV from Box::getBoundVertices (a std::vector per call). The box's AABB is computed once
  // at the origin and translated per query.
  fcl::Boxd box_shape{1, 1, 1};
  fcl::AABBd aabb0;
  Solver solver;
  std::shared_ptr<Bvh> box;  // the box as 12 triangles, for distance queries
  std::unique_ptr<fcl::CollisionObjectd> object;
  fcl::CollisionRequestd creq;
  fcl::CollisionResultd cres;
  fcl::CollisionRequestd hreq;
  fcl::CollisionResultd hres;
  fcl::DistanceRequestd dreq;
  fcl::DistanceResultd dres;
};

// ---------------------------------------------------------------- meshes and models

TriangleMesh VoxelBoxMesh(const std::vector<Vec3>& points, double voxel,
                          const std::string& context) {
  TP_THROW_UNLESS(!points.empty(), context << ": no points");
  TP_THROW_UNLESS(std::isfinite(voxel) && voxel > 0,
                  context << ": voxel size " << voxel << " must be > 0");
  auto key = [](long x, long y, long z) {
    return (x & 0x1FFFFF) | ((y & 0x1FFFFF) << 21) | ((z & 0x1FFFFF) << 42);
  };
  std::unordered_set<long> occ;
  std::vector<Vector3l> cells;
  for (size_t i = 0; i < points.size(); ++i) {
    TP_THROW_UNLESS(points[i].allFinite(), context << ": point " << i << " is not finite");
    const Vector3l c(std::lround(points[i].x() / voxel), std::lround(points[i].y() / voxel),
                     std::lround(points[i].z() / voxel));
    TP_THROW_UNLESS(c.cwiseAbs().maxCoeff() < (1L << 20),
                    context << ": point " << i << " too far for voxel " << voxel);
    if (occ.insert(key(c.x(), c.y(), c.z())).second) cells.push_back(c);
  }
  TP_THROW_UNLESS(cells.size() <= (1u << 20),
                  context << ": " << cells.size() << " voxels (more than 2^20)");
  TriangleMesh m;
  const double h = 0.5 * voxel;
  for (const auto& c : cells) {
    const Vec3 ctr = c.cast<double>() * voxel;
    for (int axis = 0; axis < 3; ++axis) {
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        Vector3l nb = c;
        nb[axis] += sgn;
        if (occ.count(key(nb.x(), nb.y(), nb.z()))) continue;  // interior face
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        Vec3 n = Vec3::Zero(), eu = Vec3::Zero(), ev = Vec3::Zero();
        n[axis] = sgn;
        eu[u] = h;
        ev[v] = h;
        if (sgn < 0) std::swap(eu, ev);  // keep the winding outward (eu x ev = n)
        const int base = static_cast<int>(m.vertices.size());
        const Vec3 fc = ctr + h * n;
        m.vertices.push_back(fc - eu - ev);
        m.vertices.push_back(fc + eu - ev);
        m.vertices.push_back(fc + eu + ev);
        m.vertices.push_back(fc - eu + ev);
        m.triangles.emplace_back(base, base + 1, base + 2);
        m.triangles.emplace_back(base, base + 2, base + 3);
      }
    }
  }
  return m;
}

std::shared_ptr<const CollisionPiece> CollisionPiece::FromMesh(const TriangleMesh& mesh,
                                                               const std::string& context) {
  TP_THROW_UNLESS(!mesh.triangles.empty(), context << ": mesh has no triangles");
  const int nv = static_cast<int>(mesh.vertices.size());
  for (int i = 0; i < nv; ++i)
    TP_THROW_UNLESS(mesh.vertices[i].allFinite(), context << ": vertex " << i << " is not finite");
  std::shared_ptr<CollisionPiece> m(new CollisionPiece());
  m->mesh_ = mesh;
  m->normals_.reserve(mesh.triangles.size());
  m->box_min_ = m->box_max_ = mesh.vertices[mesh.triangles[0][0]];
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& f = mesh.triangles[t];
    TP_THROW_UNLESS(f.minCoeff() >= 0 && f.maxCoeff() < nv,
                    context << ": triangle " << t << " has a vertex index outside 0.." << nv - 1);
    const Vec3 n = (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                       .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    TP_THROW_UNLESS(n.norm() > 1e-14,
                    context << ": triangle " << t << " is degenerate (zero area)");
    m->normals_.push_back(n.normalized());
    for (int k = 0; k < 3; ++k) {
      m->box_min_ = m->box_min_.cwiseMin(mesh.vertices[f[k]]);
      m->box_max_ = m->box_max_.cwiseMax(mesh.vertices[f[k]]);
    }
  }
  m->impl_ = std::make_unique<Impl>();
  m->impl_->aabb = BuildBvh<fcl::AABBd>(mesh);
  return m;
}

const fcl::CollisionObjectd& CollisionPiece::DistanceObject() const {
  std::call_once(impl_->distance_once, [this] {
    impl_->bvh = BuildBvh<fcl::OBBRSSd>(mesh_);
    impl_->object =
        std::make_unique<fcl::CollisionObjectd>(impl_->bvh, fcl::Transform3d::Identity());
  });
  return *impl_->object;
}

CollisionPiece::~CollisionPiece() = default;

std::unique_ptr<CollisionModel> CollisionModel::FromMesh(const TriangleMesh& mesh,
                                                         const std::string& context) {
  return FromPieces({CollisionPiece::FromMesh(mesh, context)}, context);
}

std::unique_ptr<CollisionModel> CollisionModel::FromPieces(
    std::vector<std::shared_ptr<const CollisionPiece>> pieces, const std::string& context) {
  TP_THROW_UNLESS(!pieces.empty(), context << ": no pieces");
  std::unique_ptr<CollisionModel> m(new CollisionModel());
  m->offsets_.reserve(pieces.size() + 1);
  int64_t total = 0;
  for (size_t k = 0; k < pieces.size(); ++k) {
    TP_THROW_UNLESS(pieces[k] != nullptr, context << ": piece " << k << " is null");
    total += pieces[k]->num_triangles();
    TP_THROW_UNLESS(total <= std::numeric_limits<int>::max(),
                    context << ": more than 2^31 - 1 triangles in all");
    m->offsets_.push_back(static_cast<int>(total));
  }
  m->pieces_ = std::move(pieces);
  return m;
}

std::unique_ptr<CollisionModel> CollisionModel::FromPoints(const std::vector<Vec3>& points,
                                                           double voxel,
                                                           const std::string& context) {
  return FromMesh(VoxelBoxMesh(points, voxel, context), context);
}

CollisionModel::~CollisionModel() = default;

int CollisionModel::PieceOf(int i, int* local) const noexcept {
  TP_DCHECK(i >= 0 && i < num_triangles());
  int k = 0;
  if (pieces_.size() > 1)  // the last offset <= i
    k = static_cast<int>(std::upper_bound(offsets_.begin(), offsets_.end(), i) - offsets_.begin()) -
        1;
  *local = i - offsets_[k];
  return k;
}

const Vec3& CollisionModel::normal(int i) const noexcept {
  int j;
  const int k = PieceOf(i, &j);
  return pieces_[k]->normal(j);
}

const Vec3& CollisionModel::vertex(int i, int c) const noexcept {
  int j;
  const int k = PieceOf(i, &j);
  const TriangleMesh& m = pieces_[k]->mesh();
  return m.vertices[m.triangles[j][c]];
}

Vec3 CollisionModel::centroid(int i) const noexcept {
  return (vertex(i, 0) + vertex(i, 1) + vertex(i, 2)) / 3.0;
}

const TriangleMesh& CollisionModel::mesh() const {
  TP_CHECK(pieces_.size() == 1);  // a model of several pieces has no concatenated mesh
  return pieces_[0]->mesh();
}

TriangleMesh CollisionModel::ConcatenatedMesh() const {
  TriangleMesh out;
  for (const auto& p : pieces_) {
    const int base = static_cast<int>(out.vertices.size());
    out.vertices.insert(out.vertices.end(), p->mesh().vertices.begin(), p->mesh().vertices.end());
    for (const Eigen::Vector3i& t : p->mesh().triangles)
      out.triangles.push_back(t + Eigen::Vector3i::Constant(base));
  }
  return out;
}

// ---------------------------------------------------------------- probe

BoxProbe::BoxProbe(const Vec3& size) : size_(size) {
  TP_THROW_UNLESS(size.allFinite() && size.minCoeff() > 0, "BoxProbe: box size must be positive");
  impl_ = std::make_unique<Impl>();
  impl_->box_shape = fcl::Boxd(size.x(), size.y(), size.z());
  fcl::computeBV(impl_->box_shape, fcl::Transform3d::Identity(), impl_->aabb0);
  // The box as a 12-triangle BVH (distance queries): FCL's mesh-vs-primitive path allocates
  // (Box::getBoundVertices returns a std::vector on every query), mesh-vs-mesh (OBBRSS) does not.
  // Triangle-triangle tests miss only a model triangle lying wholly inside the box, which the
  // proxy's sub-steps (shorter than the box's smallest side) never let happen from a free start for
  // any surface larger than a sub-step.
  const TriangleMesh bm = [&] {
    TriangleMesh m;
    const Vec3 h = 0.5 * size;
    for (int i = 0; i < 8; ++i)
      m.vertices.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(),
                              i & 4 ? h.z() : -h.z());
    const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                          {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (const auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
    return m;
  }();
  impl_->box = BuildBvh<fcl::OBBRSSd>(bm);
  impl_->object = std::make_unique<fcl::CollisionObjectd>(impl_->box, fcl::Transform3d::Identity());
  impl_->creq.num_max_contacts = 1;
  impl_->creq.enable_contact = false;
  impl_->creq.gjk_solver_type =
      fcl::GST_INDEP;  // FCL's own GJK: no heap allocation (libccd's allocates)
  // CollisionResult keeps its contacts' capacity across clear(): grow it here, once, so that
  // queries never allocate.
  for (int i = 0; i < 16; ++i) impl_->cres.addContact(fcl::Contactd());
  impl_->cres.clear();
  impl_->hreq.num_max_contacts = kMaxHits;
  impl_->hreq.enable_contact = false;
  impl_->hreq.gjk_solver_type = fcl::GST_INDEP;
  for (int i = 0; i < kMaxHits + 16; ++i) impl_->hres.addContact(fcl::Contactd());
  impl_->hres.clear();
  impl_->dreq.enable_nearest_points = true;
  impl_->dreq.gjk_solver_type = fcl::GST_INDEP;
}

BoxProbe::~BoxProbe() = default;

namespace {
void BoxQuery(BoxProbe::Impl* im, const CollisionPiece& piece, const Vec3& c,
              const fcl::CollisionRequestd& req, fcl::CollisionResultd* res) noexcept {
  res->clear();
  const AabbBvh& m1 = *piece.impl().aabb;
  BoxNode node;
  node.model1 = &m1;
  node.tf1.setIdentity();
  node.model2 = &im->box_shape;
  node.tf2.setIdentity();
  node.tf2.translation() = c;
  node.nsolver = &im->solver;
  node.model2_bv = im->aabb0;
  node.model2_bv.min_ += c;
  node.model2_bv.max_ += c;
  node.vertices = m1.vertices;
  node.tri_indices = m1.tri_indices;
  node.request = req;
  node.result = res;
  node.cost_density = 1;
  fcl::detail::collide(&node);
}

// The broad phase: whether the box (half sides h) at c may reach the piece.
bool MayReach(const CollisionPiece& piece, const Vec3& c, const Vec3& h) noexcept {
  const Vec3 lo = c - h, hi = c + h;
  return (lo.array() <= piece.box_max().array() + kBroadPhaseMargin).all() &&
         (hi.array() >= piece.box_min().array() - kBroadPhaseMargin).all();
}

// A lower bound of the distance from the box (half sides h) at c to the piece: AABB to AABB.
double LowerBound(const CollisionPiece& piece, const Vec3& c, const Vec3& h) noexcept {
  const Vec3 gap = ((c - h) - piece.box_max()).cwiseMax(piece.box_min() - (c + h)).cwiseMax(0.0);
  return gap.norm() - kBroadPhaseMargin;
}
}  // namespace

bool BoxProbe::Collides(const CollisionModel& model, const Vec3& center) noexcept {
  ++queries_;
  const Vec3 h = 0.5 * size_;
  for (int k = 0; k < model.num_pieces(); ++k) {
    const CollisionPiece& piece = model.piece(k);
    if (!MayReach(piece, center, h)) continue;
    BoxQuery(impl_.get(), piece, center, impl_->creq, &impl_->cres);
    if (impl_->cres.isCollision()) return true;
  }
  return false;
}

int BoxProbe::HitTriangles(const CollisionModel& model, const Vec3& center, int* tris,
                           int max) noexcept {
  ++queries_;
  const Vec3 h = 0.5 * size_;
  int found[kMaxHits];
  int n = 0;
  const int cap = hit_capacity_;
  for (int k = 0; k < model.num_pieces() && n < cap; ++k) {
    const CollisionPiece& piece = model.piece(k);
    if (!MayReach(piece, center, h)) continue;
    impl_->hreq.num_max_contacts = cap - n;
    BoxQuery(impl_.get(), piece, center, impl_->hreq, &impl_->hres);
    const int nc = static_cast<int>(impl_->hres.numContacts());
    for (int i = 0; i < nc && n < cap; ++i) {
      const fcl::Contactd& c = impl_->hres.getContact(i);
      // The mesh's primitive id; the box's is NONE (-1).
      const intptr_t id = c.o1 == piece.impl().aabb.get() ? c.b1 : c.b2;
      if (id >= 0 && id < piece.num_triangles())
        found[n++] = model.offset(k) + static_cast<int>(id);
    }
  }
  if (n >= cap) ++hit_overflows_;
  // The lowest `max` indices, ascending (partial selection sort: n <= 64, max <= 8).
  const int m = std::min(std::min(max, 8), n);
  for (int i = 0; i < m; ++i) {
    int best = i;
    for (int j = i + 1; j < n; ++j)
      if (found[j] < found[best]) best = j;
    std::swap(found[i], found[best]);
    tris[i] = found[i];
  }
  return m;
}

bool BoxProbe::Nearest(const CollisionModel& model, const Vec3& center, double* distance,
                       int* triangle, Vec3* p_box, Vec3* p_model) {
  ++queries_;
  const Vec3 h = 0.5 * size_;
  impl_->object->setTranslation(center);
  bool any = false;
  for (int k = 0; k < model.num_pieces(); ++k) {
    const CollisionPiece& piece = model.piece(k);
    if (any && LowerBound(piece, center, h) > *distance) continue;
    impl_->dres.clear();
    const fcl::CollisionObjectd& other = piece.DistanceObject();
    fcl::distance(impl_->object.get(), &other, impl_->dreq, impl_->dres);
    const bool mesh_first = impl_->dres.o1 == other.collisionGeometry().get();
    const int tri = static_cast<int>(mesh_first ? impl_->dres.b1 : impl_->dres.b2);
    if (tri < 0 || tri >= piece.num_triangles()) continue;
    if (any && !(impl_->dres.min_distance < *distance)) continue;  // ties: the first piece
    any = true;
    *distance = impl_->dres.min_distance;
    *triangle = model.offset(k) + tri;
    *p_box = impl_->dres.nearest_points[mesh_first ? 1 : 0];
    *p_model = impl_->dres.nearest_points[mesh_first ? 0 : 1];
  }
  return any;
}

}  // namespace tp::haptic
