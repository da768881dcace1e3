#include "haptic_ctrl/collision_model.h"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/triangle_p.h>
#include <fcl/narrowphase/detail/gjk_solver_indep.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/check.h"
#include "haptic_ctrl/contact.h"

namespace tp::haptic {
namespace {

using Vec3 = Eigen::Vector3d;
using ::testing::HasSubstr;

// A cube of side `side` centred at `c` (one voxel).
TriangleMesh Cube(const Vec3& c, double side) {
  TriangleMesh m = VoxelBoxMesh({Vec3::Zero()}, side, "cube");
  for (auto& v : m.vertices) v += c;
  return m;
}

TEST(CollisionModelTest, BoxProbeKnownAnswers) {
  const auto model = CollisionModel::FromMesh(Cube(Vec3::Zero(), 0.1), "cube");
  EXPECT_EQ(model->num_triangles(), 12);
  BoxProbe probe(Vec3(0.02, 0.02, 0.02));
  // Faces of the cube at +-0.05, probe half side 0.01: touching at 0.06.
  EXPECT_TRUE(probe.Collides(*model, Vec3(0.0595, 0, 0)));
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.0605, 0, 0)));
  EXPECT_TRUE(probe.Collides(*model, Vec3(0, 0, -0.0595)));
  double d;
  int tri;
  Vec3 pb, pm;
  ASSERT_TRUE(probe.Nearest(*model, Vec3(0.08, 0.01, 0.0), &d, &tri, &pb, &pm));
  EXPECT_NEAR(d, 0.02, 1e-9);  // 0.08 - 0.01 - 0.05
  EXPECT_NEAR(model->normal(tri).x(), 1.0, 1e-12);
  EXPECT_NEAR(pm.x(), 0.05, 1e-9);
}

// Hand-derived cases of the separating-axis test: each separating axis kind, and touching.
TEST(CollisionModelTest, BoxTriangleOverlapKnownAnswers) {
  const Vec3 h(0.1, 0.2, 0.3);
  // Wholly inside; a big triangle through the box with no vertex inside.
  EXPECT_TRUE(BoxTriangleOverlap(h, Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(0, 0.01, 0)));
  EXPECT_TRUE(BoxTriangleOverlap(h, Vec3(-5, -5, 0), Vec3(5, -5, 0), Vec3(0, 5, 0)));
  // Separated by a box face normal (x = 0.1 + 0.001), and touching it exactly (x = 0.1).
  EXPECT_FALSE(BoxTriangleOverlap(h, Vec3(0.101, 0, 0), Vec3(0.2, 0, 0), Vec3(0.2, 0.1, 0)));
  EXPECT_TRUE(BoxTriangleOverlap(h, Vec3(0.1, 0, 0), Vec3(0.2, 0, 0), Vec3(0.2, 0.1, 0)));
  // Separated by the triangle's plane only: the plane x + y + z = d cuts the box iff
  // |d| <= 0.1 + 0.2 + 0.3 = 0.6; a big triangle in the plane d = 0.61 overlaps every box face
  // slab and every edge axis, so only the normal separates it.
  const double d = 0.61;
  EXPECT_FALSE(BoxTriangleOverlap(h, Vec3(d + 10, -10, 0), Vec3(d - 10, 10, 0),
                                  Vec3(d, 0, 0) - Vec3(10, 10, -20)));
  const double d2 = 0.59;
  EXPECT_TRUE(BoxTriangleOverlap(h, Vec3(d2 + 10, -10, 0), Vec3(d2 - 10, 10, 0),
                                 Vec3(d2, 0, 0) - Vec3(10, 10, -20)));
  // Separated by an edge axis: the edge A-B runs along x + y = 0.31 at z = 0 beside the box's edge
  // (x, y) = (0.1, 0.2) (the box reaches x + y = 0.3), and C (x + y = 1) tilts the triangle away,
  // so every point of it has x + y >= 0.31: the axis z x (B - A) = (1, 1, 0) separates. Its bounds
  // overlap the box's on every axis and its plane, x + y - 0.31 = 0.138 z, cuts the box (at
  // z = -0.3 it passes x + y = 0.269), so neither the face normals nor the plane separate it.
  EXPECT_FALSE(
      BoxTriangleOverlap(h, Vec3(-0.84, 1.15, 0), Vec3(1.16, -0.85, 0), Vec3(0.5, 0.5, 5)));
  // The same moved by 0.02 towards the box: A-B passes (0.1, 0.19, 0), inside the box.
  EXPECT_TRUE(
      BoxTriangleOverlap(h, Vec3(-0.86, 1.15, 0), Vec3(1.14, -0.85, 0), Vec3(0.48, 0.5, 5)));
}

// The distance from the box (half sides h, at the origin) to the nearest of 201 x 201 barycentric
// samples of the triangle: 0 proves an overlap (a sample inside the box).
double SampledDistance(const Vec3& h, const Vec3& a, const Vec3& b, const Vec3& c) {
  double best = 1e300;
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; i + j <= 200; ++j) {
      const Vec3 q = a + (i / 200.0) * (b - a) + (j / 200.0) * (c - a);
      best = std::min(best, (q.cwiseAbs() - h).cwiseMax(0.0).norm());
    }
  return best;
}

// Against an independent peer, FCL's GJK (the leaf test it replaces), on random boxes and
// triangles, wherever the answer is unambiguous at GJK's tolerance (the box grown and shrunk by
// 1e-5 m, ten times GJK's 1e-6, give the same answer). Measured (seed 17): 19997 pairs compared,
// 6310 overlapping, 10 disagreements, in every one GJK reports no overlap where a triangle sample
// lies inside the box (distance 0): FCL's GJK misses about 1 overlap in 2000 (its early exit);
// the separating-axis test misses none. So: every disagreement must be such a GJK miss, and they
// must stay rare (at most 1 in 1000, twice the measured rate).
TEST(CollisionModelTest, BoxTriangleOverlapAgreesWithFclGjk) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1, 1), side(0.01, 0.4);
  fcl::detail::GJKSolver_indep<double> gjk;
  int compared = 0, overlaps = 0, disagree = 0, gjk_misses = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 h(side(rng), side(rng), side(rng));
    const double scale = 0.05 + 0.5 * std::abs(u(rng));
    const Vec3 a = Vec3(u(rng), u(rng), u(rng)) * 0.4, b = a + scale * Vec3(u(rng), u(rng), u(rng)),
               c = a + scale * Vec3(u(rng), u(rng), u(rng));
    if ((b - a).cross(c - a).norm() < 1e-6) continue;
    const bool grown = BoxTriangleOverlap(h + Vec3::Constant(1e-5), a, b, c);
    const bool shrunk = BoxTriangleOverlap(h - Vec3::Constant(1e-5), a, b, c);
    if (grown != shrunk) continue;
    const bool ours = BoxTriangleOverlap(h, a, b, c);
    const fcl::Boxd box(2 * h.x(), 2 * h.y(), 2 * h.z());
    const bool peer = gjk.shapeTriangleIntersect(box, fcl::Transform3d::Identity(), a, b, c,
                                                 nullptr, nullptr, nullptr);
    ++compared;
    overlaps += ours;
    if (ours != peer) {
      ++disagree;
      gjk_misses += ours && !peer && SampledDistance(h, a, b, c) == 0.0;
    }
  }
  std::printf("compared %d, overlapping %d, disagreements %d (GJK misses %d)\n", compared, overlaps,
              disagree, gjk_misses);
  EXPECT_GT(compared, 19000);
  EXPECT_GT(overlaps, 3000);  // both answers well represented
  EXPECT_LT(overlaps, compared - 3000);
  EXPECT_EQ(disagree, gjk_misses);
  EXPECT_LE(disagree, compared / 1000);
}

TEST(CollisionModelTest, FromPointsBlocksLikeTheSurface) {
  // Points on the plane x = 0.2 (|y|, |z| <= 0.1, 5 mm apart), 1 cm voxels: a slab 1 cm thick.
  std::vector<Vec3> pts;
  for (double y = -0.1; y <= 0.1; y += 0.005)
    for (double z = -0.1; z <= 0.1; z += 0.005) pts.emplace_back(0.2, y, z);
  const auto model = CollisionModel::FromPoints(pts, 0.01, "points");
  BoxProbe probe(Vec3(0.02, 0.02, 0.02));
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.18, 0, 0)));  // 0.18 + 0.01 < 0.195
  EXPECT_TRUE(probe.Collides(*model, Vec3(0.186, 0, 0)));
  EXPECT_TRUE(probe.Collides(*model, Vec3(0.2, 0.05, 0)));  // inside the slab
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.216, 0, 0)));  // behind it
}

TEST(CollisionModelTest, BadInput) {
  TriangleMesh m = Cube(Vec3::Zero(), 0.1);
  m.vertices[3].y() = std::nan("");
  EXPECT_THAT([&] { CollisionModel::FromMesh(m, "dock.ply"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("dock.ply: vertex 3 is not finite")));
  m = Cube(Vec3::Zero(), 0.1);
  m.triangles[5][1] = 99;
  EXPECT_THAT([&] { CollisionModel::FromMesh(m, "dock.ply"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("triangle 5 has a vertex index")));
  m = Cube(Vec3::Zero(), 0.1);
  m.triangles[0] = Eigen::Vector3i(0, 0, 1);
  EXPECT_THAT([&] { CollisionModel::FromMesh(m, "dock.ply"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("degenerate")));
  EXPECT_THAT([&] { CollisionModel::FromMesh(TriangleMesh(), "empty"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("no triangles")));
  EXPECT_THAT([&] { CollisionModel::FromPoints({Vec3(0, std::nan(""), 0)}, 0.01, "pts"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("pts: point 0 is not finite")));
  EXPECT_THAT([&] { CollisionModel::FromPoints({Vec3(0, 0, 0)}, -1, "pts"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("voxel size")));
}

// ---------------------------------------------------------------- models of pieces

// The triangles [begin, end) of `m` as a mesh of their own (vertices renumbered, same coordinates).
TriangleMesh SubMesh(const TriangleMesh& m, int begin, int end) {
  TriangleMesh out;
  std::vector<int> index(m.vertices.size(), -1);
  for (int t = begin; t < end; ++t) {
    Eigen::Vector3i f;
    for (int k = 0; k < 3; ++k) {
      int& v = index[m.triangles[t][k]];
      if (v < 0) {
        v = static_cast<int>(out.vertices.size());
        out.vertices.push_back(m.vertices[m.triangles[t][k]]);
      }
      f[k] = v;
    }
    out.triangles.push_back(f);
  }
  return out;
}

// Random voxel blobs (1 cm voxels) around the origin: a few clusters of random points.
TriangleMesh RandomBlobs(std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-0.08, 0.08), r(0.01, 0.03);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Vec3> pts;
  const int blobs = 3 + static_cast<int>((*rng)() % 3);
  for (int b = 0; b < blobs; ++b) {
    const Vec3 c(u(*rng), u(*rng), u(*rng));
    const double rad = r(*rng);
    for (int i = 0; i < 60; ++i) pts.push_back(c + rad * Vec3(g(*rng), g(*rng), g(*rng)));
  }
  return VoxelBoxMesh(pts, 0.01, "blobs");
}

// `mesh` cut into `n` pieces of consecutive triangles at random places.
std::vector<std::shared_ptr<const CollisionPiece>> RandomPieces(const TriangleMesh& mesh, int n,
                                                                std::mt19937* rng) {
  const int nt = static_cast<int>(mesh.triangles.size());
  std::vector<int> cuts = {0, nt};
  while (static_cast<int>(cuts.size()) < n + 1) {
    const int c = 1 + static_cast<int>((*rng)() % (nt - 1));
    if (std::find(cuts.begin(), cuts.end(), c) == cuts.end()) cuts.push_back(c);
  }
  std::sort(cuts.begin(), cuts.end());
  std::vector<std::shared_ptr<const CollisionPiece>> pieces;
  for (int k = 0; k < n; ++k)
    pieces.push_back(CollisionPiece::FromMesh(SubMesh(mesh, cuts[k], cuts[k + 1]), "piece"));
  return pieces;
}

ContactConfig PathConfig() {
  ContactConfig c;
  c.stiffness = {0, 1000, 2000, 3000};
  c.damping = {0, 2, 4, 6};
  c.laptop_size = Vec3(0.03, 0.02, 0.015);
  c.max_substep = 0.006;
  c.swap_fade_time = 0;
  c.max_hit_triangles = BoxProbe::kMaxHits;  // canonical constraint triangles (pieces == whole)
  return c;
}

// Every field of the contact state, compared exactly (the pieced model must give bit-identical
// answers: same triangles, same normals, same vertices, same FCL leaf tests).
void ExpectSameState(const ContactState& a, const ContactState& b, int tick) {
  SCOPED_TRACE(::testing::Message() << "tick " << tick);
  ASSERT_EQ(a.proxy, b.proxy);
  ASSERT_EQ(a.force, b.force);
  ASSERT_EQ(a.normal, b.normal);
  ASSERT_EQ(a.depth, b.depth);
  ASSERT_EQ(a.num_constraints, b.num_constraints);
  for (int i = 0; i < a.num_constraints; ++i) ASSERT_EQ(a.normals[i], b.normals[i]);
  ASSERT_EQ(a.region, b.region);
  ASSERT_EQ(a.active_regions, b.active_regions);
  ASSERT_EQ(a.k_task, b.k_task);
  ASSERT_EQ(a.b_task, b.b_task);
  ASSERT_EQ(a.queries, b.queries);
  ASSERT_EQ(a.proxy_stuck, b.proxy_stuck);
}

TEST(CollisionModelTest, PiecesAnswerAsTheConcatenatedMesh) {
  std::mt19937 rng(14);
  long contact_ticks = 0, hit_queries = 0;
  for (int trial = 0; trial < 5; ++trial) {
    const TriangleMesh blobs = RandomBlobs(&rng);
    const int n = 1 + trial;  // 1..5 pieces
    SCOPED_TRACE(::testing::Message() << "trial " << trial << ", " << n << " pieces");
    const auto pieced = CollisionModel::FromPieces(RandomPieces(blobs, n, &rng), "pieced");
    ASSERT_EQ(pieced->num_pieces(), n);
    // The peer: one model (one BVH) of the pieces' meshes concatenated in order.
    const auto whole = CollisionModel::FromMesh(pieced->ConcatenatedMesh(), "whole");
    ASSERT_EQ(pieced->num_triangles(), whole->num_triangles());
    ASSERT_EQ(pieced->num_triangles(), static_cast<int>(blobs.triangles.size()));
    for (int i = 0; i < whole->num_triangles(); ++i) {
      ASSERT_EQ(pieced->normal(i), whole->normal(i));
      for (int k = 0; k < 3; ++k) ASSERT_EQ(pieced->vertex(i, k), whole->vertex(i, k));
      ASSERT_EQ(pieced->centroid(i), whole->centroid(i));
    }
    // Direct queries at random box positions.
    BoxProbe pa(PathConfig().laptop_size), pb(PathConfig().laptop_size);
    std::uniform_real_distribution<double> u(-0.12, 0.12);
    for (int q = 0; q < 200; ++q) {
      const Vec3 c(u(rng), u(rng), u(rng));
      ASSERT_EQ(pa.Collides(*pieced, c), pb.Collides(*whole, c));
      int ta[8], tb[8];
      const int na = pa.HitTriangles(*pieced, c, ta, 8), nb = pb.HitTriangles(*whole, c, tb, 8);
      ASSERT_EQ(na, nb);
      for (int i = 0; i < na; ++i) ASSERT_EQ(ta[i], tb[i]);
      hit_queries += na > 0;
      double da, db;
      int ia, ib;
      Vec3 ba, bb, ma, mb;
      ASSERT_EQ(pa.Nearest(*pieced, c, &da, &ia, &ba, &ma),
                pb.Nearest(*whole, c, &db, &ib, &bb, &mb));
      // The distance is the minimum over triangles either way; FCL evaluates each triangle pair
      // with the same arithmetic, so it agrees to rounding (kDistanceTol).
      constexpr double kDistanceTol = 1e-12;
      ASSERT_NEAR(da, db, kDistanceTol);
    }
    // The contact along a random probe path: a walk through the blobs, 2.5 mm per tick.
    ContactRenderer ra(PathConfig()), rb(PathConfig());
    Vec3 x(0.15, 0, 0);
    ra.Reset(x);
    rb.Reset(x);
    Vec3 target(u(rng), u(rng), u(rng));
    for (int tick = 0; tick < 1000; ++tick) {
      if ((target - x).norm() < 0.003 || tick % 150 == 0) target = Vec3(u(rng), u(rng), u(rng));
      const Vec3 xdot = 0.0025 * (target - x).normalized();
      x += xdot;
      const ContactState& sa = ra.Step(*pieced, x, 1000 * xdot);
      const ContactState& sb = rb.Step(*whole, x, 1000 * xdot);
      ExpectSameState(sa, sb, tick);
      contact_ticks += sa.num_constraints > 0;
    }
    EXPECT_EQ(ra.probe().hit_overflows(), 0);  // the condition for canonical HitTriangles
    EXPECT_EQ(rb.probe().hit_overflows(), 0);
  }
  std::printf("contact ticks %ld, queries with hits %ld\n", contact_ticks, hit_queries);
  EXPECT_GT(contact_ticks, 2000);  // the walks touch, slide and push into the blobs
  EXPECT_GT(hit_queries, 100);
}

TEST(CollisionModelTest, TwoPiecesKnownAnswers) {
  // Two cubes of side 0.1 at x = 0 and x = 0.3, one piece each: the second cube's triangles are
  // 12..23, its normals those of the cube.
  const auto a = CollisionPiece::FromMesh(Cube(Vec3::Zero(), 0.1), "a");
  const auto b = CollisionPiece::FromMesh(Cube(Vec3(0.3, 0, 0), 0.1), "b");
  EXPECT_EQ(a->box_min(), Vec3::Constant(-0.05));
  EXPECT_EQ(b->box_max(), Vec3(0.35, 0.05, 0.05));
  const auto model = CollisionModel::FromPieces({a, b}, "two");
  ASSERT_EQ(model->num_triangles(), 24);
  EXPECT_EQ(model->offset(1), 12);
  int local;
  EXPECT_EQ(model->PieceOf(11, &local), 0);
  EXPECT_EQ(local, 11);
  EXPECT_EQ(model->PieceOf(12, &local), 1);
  EXPECT_EQ(local, 0);
  EXPECT_EQ(model->vertex(12 + 5, 1), b->mesh().vertices[b->mesh().triangles[5][1]]);
  BoxProbe probe(Vec3(0.02, 0.02, 0.02));
  // The second cube's -x face is at x = 0.25: touching at 0.24 for the probe.
  EXPECT_TRUE(probe.Collides(*model, Vec3(0.2405, 0, 0)));
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.2395, 0, 0)));
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.15, 0, 0)));  // between the cubes
  int tris[8];
  const int n = probe.HitTriangles(*model, Vec3(0.2405, 0, 0), tris, 8);
  ASSERT_EQ(n, 2);  // the two triangles of the -x face, ascending
  EXPECT_LT(tris[0], tris[1]);
  for (int i = 0; i < n; ++i) {
    EXPECT_GE(tris[i], 12);
    EXPECT_EQ(model->normal(tris[i]), Vec3(-1, 0, 0));
  }
  double d;
  int tri;
  Vec3 pb, pm;
  ASSERT_TRUE(probe.Nearest(*model, Vec3(0.16, 0.01, 0.0), &d, &tri, &pb, &pm));
  EXPECT_NEAR(d, 0.08, 1e-9);  // 0.25 - (0.16 + 0.01): the second cube is nearer
  EXPECT_GE(tri, 12);
  EXPECT_NEAR(model->normal(tri).x(), -1.0, 1e-12);
  EXPECT_NEAR(pm.x(), 0.25, 1e-9);
  // One piece: the known answers of the one-mesh model.
  const auto one = CollisionModel::FromPieces({a}, "one");
  EXPECT_TRUE(probe.Collides(*one, Vec3(0.0595, 0, 0)));
  EXPECT_FALSE(probe.Collides(*one, Vec3(0.0605, 0, 0)));
  EXPECT_EQ(&one->mesh(), &a->mesh());
}

TEST(CollisionModelTest, PiecesBadInput) {
  EXPECT_THAT([&] { CollisionModel::FromPieces({}, "world v3"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("world v3: no pieces")));
  const auto a = CollisionPiece::FromMesh(Cube(Vec3::Zero(), 0.1), "a");
  EXPECT_THAT(
      [&] {
        CollisionModel::FromPieces({a, nullptr}, "world v3");
      },
      ::testing::ThrowsMessage<InputError>(HasSubstr("world v3: piece 1 is null")));
  EXPECT_THAT(
      [&] { CollisionPiece::FromMesh(TriangleMesh(), "region t0/7"); },
      ::testing::ThrowsMessage<InputError>(HasSubstr("region t0/7: mesh has no triangles")));
  const auto two = CollisionModel::FromPieces({a, a}, "two");
  EXPECT_DEATH(two->mesh(), "pieces_.size\\(\\) == 1");
}

}  // namespace
}  // namespace tp::haptic
