#include "haptic_ctrl/contact.h"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/triangle_p.h>
#include <fcl/geometry/shape/utility.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/detail/convexity_based_algorithm/gjk.h>
#include <fcl/narrowphase/detail/gjk_solver_indep.h>
#include <fcl/narrowphase/detail/traversal/collision/mesh_shape_collision_traversal_node.h>
#include <fcl/narrowphase/detail/traversal/collision_node.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "core/check.h"
#include "core/yaml.h"

namespace tp::haptic {

using Vec3 = Eigen::Vector3d;
using Bvh = fcl::BVHModel<fcl::OBBRSSd>;
using Vector3l = Eigen::Matrix<long, 3, 1>;

struct CollisionModel::Impl {
  std::shared_ptr<Bvh> bvh;
  std::unique_ptr<fcl::CollisionObjectd> object;
};

// FCL's GJKSolver_indep runs EPA (which allocates) on every overlapping box-triangle pair even when
// no contact information is asked for. The traversal calls the solver's shapeTriangleIntersect by
// name (a template, not virtual), so this solver hides it with a boolean GJK-only test.
struct BooleanGjkSolver : fcl::detail::GJKSolver_indep<double> {
  template <typename Shape>
  bool shapeTriangleIntersect(const Shape& s, const fcl::Transform3d& tf1, const Vec3& P1,
                              const Vec3& P2, const Vec3& P3, const fcl::Transform3d& tf2,
                              Vec3* /*contact_points*/, double* /*penetration_depth*/,
                              Vec3* /*normal*/) const {
    fcl::TriangleP<double> tri(P1, P2, P3);
    fcl::detail::MinkowskiDiff<double> shape;
    shape.shapes[0] = &s;
    shape.shapes[1] = &tri;
    shape.toshape1.noalias() = tf2.linear().transpose() * tf1.linear();
    shape.toshape0 = tf1.inverse(Eigen::Isometry) * tf2;
    fcl::detail::GJK<double> gjk(gjk_max_iterations, gjk_tolerance);
    return gjk.evaluate(shape, -Vec3(1, 0, 0)) == fcl::detail::GJK<double>::Inside;
  }
  template <typename Shape>
  bool shapeTriangleIntersect(const Shape& s, const fcl::Transform3d& tf, const Vec3& P1,
                              const Vec3& P2, const Vec3& P3, Vec3* cp, double* depth,
                              Vec3* normal) const {
    return shapeTriangleIntersect(s, tf, P1, P2, P3, fcl::Transform3d::Identity(), cp, depth,
                                  normal);
  }
};
using Solver = BooleanGjkSolver;
using BoxNode = fcl::detail::MeshShapeCollisionTraversalNodeOBBRSS<fcl::Boxd, Solver>;

struct BoxProbe::Impl {
  // Collision: FCL's mesh-vs-box traversal (OBBRSS nodes vs the box's BV, box-triangle GJK at the
  // leaves), set up here instead of through fcl::collide, whose set-up computes the box's BV from
  // Box::getBoundVertices (a std::vector per call). The box's BV is computed once at the origin and
  // translated per query (a pure translation moves OBB and RSS origins only).
  fcl::Boxd box_shape{1, 1, 1};
  fcl::OBBRSSd bv0;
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

std::unique_ptr<CollisionModel> CollisionModel::FromMesh(const TriangleMesh& mesh,
                                                         const std::string& context) {
  TP_THROW_UNLESS(!mesh.triangles.empty(), context << ": mesh has no triangles");
  const int nv = static_cast<int>(mesh.vertices.size());
  for (int i = 0; i < nv; ++i)
    TP_THROW_UNLESS(mesh.vertices[i].allFinite(), context << ": vertex " << i << " is not finite");
  std::unique_ptr<CollisionModel> m(new CollisionModel());
  m->mesh_ = mesh;
  std::vector<fcl::Triangle> tris;
  tris.reserve(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& f = mesh.triangles[t];
    TP_THROW_UNLESS(f.minCoeff() >= 0 && f.maxCoeff() < nv,
                    context << ": triangle " << t << " has a vertex index outside 0.." << nv - 1);
    const Vec3 n = (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                       .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    TP_THROW_UNLESS(n.norm() > 1e-14,
                    context << ": triangle " << t << " is degenerate (zero area)");
    m->normals_.push_back(n.normalized());
    tris.emplace_back(f[0], f[1], f[2]);
  }
  m->impl_ = std::make_unique<Impl>();
  m->impl_->bvh = std::make_shared<Bvh>();
  m->impl_->bvh->beginModel(static_cast<int>(tris.size()), nv);
  m->impl_->bvh->addSubModel(mesh.vertices, tris);
  m->impl_->bvh->endModel();
  m->impl_->object =
      std::make_unique<fcl::CollisionObjectd>(m->impl_->bvh, fcl::Transform3d::Identity());
  return m;
}

std::unique_ptr<CollisionModel> CollisionModel::FromPoints(const std::vector<Vec3>& points,
                                                           double voxel,
                                                           const std::string& context) {
  return FromMesh(VoxelBoxMesh(points, voxel, context), context);
}

CollisionModel::~CollisionModel() = default;

Vec3 CollisionModel::centroid(int i) const {
  const Eigen::Vector3i& f = mesh_.triangles[i];
  return (mesh_.vertices[f[0]] + mesh_.vertices[f[1]] + mesh_.vertices[f[2]]) / 3.0;
}

// ---------------------------------------------------------------- probe

BoxProbe::BoxProbe(const Vec3& size) : size_(size) {
  TP_THROW_UNLESS(size.allFinite() && size.minCoeff() > 0, "BoxProbe: box size must be positive");
  impl_ = std::make_unique<Impl>();
  impl_->box_shape = fcl::Boxd(size.x(), size.y(), size.z());
  fcl::computeBV(impl_->box_shape, fcl::Transform3d::Identity(), impl_->bv0);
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
  std::vector<fcl::Triangle> tris;
  for (const auto& t : bm.triangles) tris.emplace_back(t[0], t[1], t[2]);
  impl_->box = std::make_shared<Bvh>();
  impl_->box->beginModel(12, 8);
  impl_->box->addSubModel(bm.vertices, tris);
  impl_->box->endModel();
  impl_->object = std::make_unique<fcl::CollisionObjectd>(impl_->box, fcl::Transform3d::Identity());
  impl_->creq.num_max_contacts = 1;
  impl_->creq.enable_contact = false;
  impl_->creq.gjk_solver_type =
      fcl::GST_INDEP;  // FCL's own GJK: no heap allocation (libccd's allocates)
  // CollisionResult keeps its contacts' capacity across clear(): grow it here, once, so that
  // queries never allocate.
  for (int i = 0; i < 16; ++i) impl_->cres.addContact(fcl::Contactd());
  impl_->cres.clear();
  impl_->hreq.num_max_contacts = 8;
  impl_->hreq.enable_contact = false;
  impl_->hreq.gjk_solver_type = fcl::GST_INDEP;
  for (int i = 0; i < 16; ++i) impl_->hres.addContact(fcl::Contactd());
  impl_->hres.clear();
  impl_->dreq.enable_nearest_points = true;
  impl_->dreq.gjk_solver_type = fcl::GST_INDEP;
}

BoxProbe::~BoxProbe() = default;

namespace {
void BoxQuery(BoxProbe::Impl* im, const CollisionModel& model, const Vec3& c,
              const fcl::CollisionRequestd& req, fcl::CollisionResultd* res) noexcept {
  res->clear();
  const Bvh& m1 = *model.impl().bvh;
  BoxNode node;
  node.model1 = &m1;
  node.tf1.setIdentity();
  node.model2 = &im->box_shape;
  node.tf2.setIdentity();
  node.tf2.translation() = c;
  node.nsolver = &im->solver;
  node.model2_bv = im->bv0;
  node.model2_bv.obb.To += c;
  node.model2_bv.rss.To += c;
  node.vertices = m1.vertices;
  node.tri_indices = m1.tri_indices;
  node.request = req;
  node.result = res;
  node.cost_density = 1;
  fcl::detail::collide(&node);
}
}  // namespace

bool BoxProbe::Collides(const CollisionModel& model, const Vec3& center) noexcept {
  ++queries_;
  BoxQuery(impl_.get(), model, center, impl_->creq, &impl_->cres);
  return impl_->cres.isCollision();
}

int BoxProbe::HitTriangles(const CollisionModel& model, const Vec3& center, int* tris,
                           int max) noexcept {
  ++queries_;
  BoxQuery(impl_.get(), model, center, impl_->hreq, &impl_->hres);
  const int n = std::min<int>(std::min(max, 8), static_cast<int>(impl_->hres.numContacts()));
  int k = 0;
  for (int i = 0; i < n; ++i) {
    const fcl::Contactd& c = impl_->hres.getContact(i);
    // The mesh's primitive id; the box's is NONE (-1).
    const intptr_t id = c.o1 == model.impl().bvh.get() ? c.b1 : c.b2;
    if (id >= 0 && id < model.num_triangles()) tris[k++] = static_cast<int>(id);
  }
  return k;
}

bool BoxProbe::Nearest(const CollisionModel& model, const Vec3& center, double* distance,
                       int* triangle, Vec3* p_box, Vec3* p_model) noexcept {
  ++queries_;
  impl_->object->setTranslation(center);
  impl_->dres.clear();
  fcl::distance(impl_->object.get(), model.impl().object.get(), impl_->dreq, impl_->dres);
  *distance = impl_->dres.min_distance;
  const bool mesh_first = impl_->dres.o1 == model.impl().bvh.get();
  *triangle = static_cast<int>(mesh_first ? impl_->dres.b1 : impl_->dres.b2);
  *p_box = impl_->dres.nearest_points[mesh_first ? 1 : 0];
  *p_model = impl_->dres.nearest_points[mesh_first ? 0 : 1];
  return *triangle >= 0 && *triangle < model.num_triangles();
}

// ---------------------------------------------------------------- config

const char* RegionName(Region r) {
  switch (r) {
    case Region::kFree:
      return "free_space";
    case Region::kTopBottom:
      return "top_bottom";
    case Region::kLeftRight:
      return "left_right";
    case Region::kFrontBack:
      return "front_back";
    case Region::kInside:
      return "inside";
    case Region::kInsideBottom:
      return "inside_bottom";
  }
  return "?";
}

namespace {
constexpr GainLevel Z = GainLevel::kZero, L = GainLevel::kLow, M = GainLevel::kMedium,
                    H = GainLevel::kHigh;

GainLevel ParseLevel(const std::string& s, const std::string& where) {
  if (s == "0") return Z;
  if (s == "L") return L;
  if (s == "M") return M;
  if (s == "H") return H;
  TP_THROW(where << ": gain level '" << s << "' is not one of 0, L, M, H");
}
}  // namespace

ContactConfig::ContactConfig() {
  // Paper, Table 2: Kx Ky Kz Bx By Bz.
  table[static_cast<int>(Region::kFree)] = {Z, Z, Z, Z, Z, Z};
  table[static_cast<int>(Region::kTopBottom)] = {Z, Z, H, Z, Z, M};
  table[static_cast<int>(Region::kLeftRight)] = {Z, H, Z, Z, M, Z};
  table[static_cast<int>(Region::kFrontBack)] = {H, Z, Z, M, Z, Z};
  table[static_cast<int>(Region::kInside)] = {Z, H, H, L, H, H};
  table[static_cast<int>(Region::kInsideBottom)] = {H, H, H, L, H, H};
}

void ContactConfig::Check(const std::string& context) const {
  for (int i = 0; i < 4; ++i) {
    TP_THROW_UNLESS(
        std::isfinite(stiffness[i]) && stiffness[i] >= 0,
        context << ": stiffness level " << i << " = " << stiffness[i] << " must be >= 0");
    TP_THROW_UNLESS(std::isfinite(damping[i]) && damping[i] >= 0,
                    context << ": damping level " << i << " = " << damping[i] << " must be >= 0");
  }
  TP_THROW_UNLESS(stiffness[0] == 0 && damping[0] == 0, context << ": level 0 must be zero");
  TP_THROW_UNLESS(laptop_size.allFinite() && laptop_size.minCoeff() > 0,
                  context << ": laptop_size must be positive");
  const Eigen::Matrix3d& R = station_from_task;
  TP_THROW_UNLESS(
      R.allFinite() &&
          (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9 &&
          std::abs(R.determinant() - 1) < 1e-9,
      context << ": station_from_task is not a rotation");
  TP_THROW_UNLESS(slot_min_in_task.allFinite() && slot_max_in_task.allFinite() &&
                      (slot_max_in_task - slot_min_in_task).minCoeff() >= 0,
                  context << ": slot_min must be <= slot_max");
  TP_THROW_UNLESS(
      std::isfinite(max_substep) && max_substep > 0 && max_substep <= 0.5 * laptop_size.minCoeff(),
      context << ": max_substep = " << max_substep << " must be in (0, "
              << 0.5 * laptop_size.minCoeff() << "] (half the laptop's smallest side)");
  TP_THROW_UNLESS(bisection_iterations >= 1 && bisection_iterations <= 30,
                  context << ": bisection_iterations must be in 1..30");
  TP_THROW_UNLESS(std::isfinite(sample_period) && sample_period > 0,
                  context << ": sample_period must be > 0");
}

namespace {
ContactConfig FromReader(const YamlReader& r, const std::string& name) {
  const YamlNode root = YamlNode::Root(r);
  ContactConfig c;
  const YamlNode lv = root.Required("levels");
  const char* names[3] = {"low", "medium", "high"};
  for (int i = 0; i < 3; ++i) {
    const YamlNode l = lv.Required(names[i]);
    c.stiffness[i + 1] = l.GetDouble("stiffness");
    c.damping[i + 1] = l.GetDouble("damping");
  }
  if (root.Has("table")) {
    const YamlNode t = root["table"];
    for (int r = 0; r < kNumRegions; ++r) {
      const std::string rn = RegionName(static_cast<Region>(r));
      const YamlNode row = t.Required(rn);
      const std::vector<std::string> s = row.AsStrings();
      TP_THROW_UNLESS(s.size() == 6, row.Location() << ": needs 6 levels (Kx Ky Kz Bx By Bz)");
      for (int k = 0; k < 6; ++k) c.table[r][k] = ParseLevel(s[k], row.Location());
    }
  }
  const YamlNode lap = root.Required("laptop_size");
  const Eigen::MatrixXd ls = lap.AsMatrix(1, 3);
  c.laptop_size = ls.row(0).transpose();
  const Eigen::MatrixXd R = root.Required("station_from_task").AsMatrix(3, 3);
  c.station_from_task = R;
  const YamlNode slot = root.Required("slot_in_task");
  c.slot_min_in_task = slot.Required("min").AsMatrix(1, 3).row(0).transpose();
  c.slot_max_in_task = slot.Required("max").AsMatrix(1, 3).row(0).transpose();
  c.max_substep = root.GetDouble("max_substep", c.max_substep);
  c.bisection_iterations = root.GetInt("bisection_iterations", c.bisection_iterations);
  c.sample_period = root.GetDouble("sample_period", c.sample_period);
  c.Check(name);
  return c;
}

}  // namespace

ContactConfig ParseContactConfig(const std::string& text, const std::string& name) {
  return FromReader(YamlReader::FromString(text, name), name);
}

ContactConfig LoadContactConfig(const std::string& path) {
  return FromReader(YamlReader(path), path);
}

PassivityReport EvaluatePassivity(const ContactConfig& c) {
  PassivityReport p;
  p.k_high = c.stiffness[3];
  // The damper used on the axis of a high-stiffness spring: largest over the table's rows with K =
  // H.
  for (const auto& row : c.table)
    for (int a = 0; a < 3; ++a)
      if (row[a] == GainLevel::kHigh)
        p.b_high_axis = std::max(p.b_high_axis, c.damping[static_cast<int>(row[3 + a])]);
  p.k_t_half = 0.5 * p.k_high * c.sample_period;
  p.b_required_passive = p.k_t_half + p.b_high_axis;
  p.b_required_stable = p.k_t_half - p.b_high_axis;
  return p;
}

// ---------------------------------------------------------------- renderer

ContactRenderer::ContactRenderer(const ContactConfig& config)
    : config_(config), probe_(config.laptop_size) {
  config_.Check("ContactConfig");
}

void ContactRenderer::Reset(const Vec3& x) noexcept {
  proxy_ = x;
  initialised_ = true;
  last_model_ = nullptr;  // check the proxy against the model at the next Step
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
    const Vec3& v0 = model.mesh().vertices[model.mesh().triangles[tris[i]][0]];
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
    if (nt.dot(p - model.mesh().vertices[model.mesh().triangles[tris[i]][0]]) < 0) nt = -nt;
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
  const ContactConfig& c = config_;
  // Constraints of the previous tick, kept only if the device still pushes into them.
  const int n_prev = state_.num_constraints;
  std::array<Vec3, 3> prev = state_.normals;
  state_.num_constraints = 0;
  state_.queries = 0;
  state_.proxy_stuck = false;
  Vec3 p = proxy_;

  // A new model may have been swapped in around the proxy: jump to x if x is free.
  if (&model != last_model_) {
    last_model_ = &model;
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
  bool done = state_.proxy_stuck;
  const Vec3 m_full = x - p;
  if (!done && m_full.norm() < 1e-12) {
    // Not moving: the constraints of the last tick still hold.
    for (int i = 0; i < n_prev; ++i) state_.normals[state_.num_constraints++] = prev[i];
    done = true;
  }
  if (!done && n_prev > 0 && m_full.norm() <= c.max_substep) {
    // Fast path while sliding: (1) the whole move is free -> contact released; (2) the move with
    // its inward components along last tick's planes removed is free -> slide, same planes.
    ++state_.queries;
    if (!probe_.Collides(model, p + m_full)) {
      p += m_full;
      done = true;
    } else {
      for (int i = 0; i < n_prev; ++i)
        if (m_full.dot(prev[i]) < 0) state_.normals[state_.num_constraints++] = prev[i];
      const Vec3 m = Project(m_full);
      if (state_.num_constraints > 0 && m.norm() <= c.max_substep) {
        ++state_.queries;
        if (m.norm() < 1e-12 || !probe_.Collides(model, p + m)) {
          p += m;
          done = true;
        }
      }
    }
  }
  for (int iter = 0; iter < 4 && !done; ++iter) {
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
  proxy_ = p;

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
  return state_;
}

}  // namespace tp::haptic
