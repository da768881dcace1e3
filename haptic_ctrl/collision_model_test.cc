#include "haptic_ctrl/collision_model.h"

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
