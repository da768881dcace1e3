#include "local_station/world_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <tuple>

#include "core/check.h"
#include "haptic_ctrl/contact.h"

namespace tp::station {
namespace {

using Vec3 = Eigen::Vector3d;
using ::testing::HasSubstr;
using Rgb = std::array<uint8_t, 3>;

constexpr double kVoxel = 0.0025;  // the station's voxel_m

// A region whose points fill the voxels of the integer box [lo, hi] (2.5 mm voxels), `per_voxel`
// (<= 5) points per voxel (min_points 4) at offsets well inside the voxel, one colour.
acq::PointRegion VoxelBlock(const std::string& source, uint32_t id, int64_t frame,
                            const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, Rgb rgb,
                            int per_voxel = 5) {
  acq::PointRegion r;
  r.source = source;
  r.region_id = id;
  r.frame_index = frame;
  const float d = 0.3f * kVoxel;
  const Eigen::Vector3f off[5] = {{0, 0, 0}, {d, 0, 0}, {0, d, 0}, {0, 0, d}, {-d, -d, -d}};
  for (int x = lo.x(); x <= hi.x(); ++x)
    for (int y = lo.y(); y <= hi.y(); ++y)
      for (int z = lo.z(); z <= hi.z(); ++z)
        for (int k = 0; k < per_voxel; ++k) {
          const Eigen::Vector3f& o = off[k];
          r.points.push_back(Eigen::Vector3f(x, y, z) * static_cast<float>(kVoxel) + o);
          r.colors.push_back(rgb);
        }
  r.UpdateBox();
  return r;
}

// Voxel boxes inside the default workspace (x in [-0.36, 0.36], y in [-0.55, 0.30], z in
// [0.762, 1.10] m; voxel index = metres / 2.5 mm).
const Eigen::Vector3i kFloorLo(-40, -40, 320), kFloorHi(40, 40, 323);  // a slab, z 0.80..0.81
// Two blocks on it, each one empty voxel above the floor and two apart: no voxel gets points
// from two pieces, and no two pieces' voxels touch.
const Eigen::Vector3i kALo(-30, -20, 325), kAHi(-5, 20, 340);
const Eigen::Vector3i kBLo(-2, -20, 325), kBHi(25, 5, 345);

haptic::ContactConfig PathConfig() {
  haptic::ContactConfig c;
  c.stiffness = {0, 1000, 2000, 3000};
  c.damping = {0, 2, 4, 6};
  c.laptop_size = Vec3(0.03, 0.02, 0.015);
  c.max_substep = 0.006;
  c.swap_fade_time = 0;
  return c;
}

struct Scene {
  SceneModel scene;
  WorldModel world;
  Scene() {
    scene.UpdateBackground(VoxelBlock("t0", 0, 0, kFloorLo, kFloorHi, {90, 90, 90}), {});
    scene.UpdateRegion(VoxelBlock("t0", 1, 5, kALo, kAHi, {255, 0, 0}), {});
    scene.UpdateRegion(VoxelBlock("t1", 7, 5, kBLo, kBHi, {0, 0, 255}), {});
  }
};

// The background piece (merge_backgrounds: one for all sources).
const PieceKey kBg{true, "", 0}, kA{false, "t0", 1}, kB{false, "t1", 7};

TEST(WorldModelTest, PiecedModelIsTheWholeModelWhenNoVoxelMixesPieces) {
  Scene s;
  const auto snap = s.world.Update(s.scene);
  ASSERT_TRUE(snap && snap->collision);
  ASSERT_EQ(snap->pieces.size(), 3u);
  EXPECT_EQ(snap->collision->num_pieces(), 3);
  // The peer: today's station build over all points at once.
  SceneSnapshot all;
  ASSERT_TRUE(s.scene.SnapshotIfNewer(0, &all));
  const auto voxels = OccupiedVoxels(all.points, {kVoxel, 4});
  const auto whole =
      haptic::CollisionModel::FromMesh(GreedyVoxelMesh(voxels, kVoxel, "whole"), "whole");
  // Same voxels, same number of triangles (the pieces' rectangles are the whole mesh's: no slice
  // run crosses from one piece into another).
  int piece_voxels = 0;
  for (const WorldPiece& p : snap->pieces) piece_voxels += p.num_voxels;
  EXPECT_EQ(piece_voxels, static_cast<int>(voxels.size()));
  EXPECT_EQ(snap->collision->num_triangles(), whole->num_triangles());
  auto tri_set = [](const haptic::CollisionModel& m) {
    std::set<std::tuple<double, double, double, double, double, double>> out;
    for (int i = 0; i < m.num_triangles(); ++i) {
      const Vec3 c = m.centroid(i), n = m.normal(i);
      out.emplace(c.x(), c.y(), c.z(), n.x(), n.y(), n.z());
    }
    return out;
  };
  EXPECT_EQ(tri_set(*snap->collision), tri_set(*whole));
  // The contact along a probe path over and between the blocks: identical states, exactly (the
  // same triangles, in another order: the renderer's choices depend only on the set, barring
  // exact ties, which this path does not produce).
  haptic::ContactRenderer ra(PathConfig()), rb(PathConfig());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-0.1, 0.08), uy(-0.07, 0.07), uz(0.80, 0.89);
  Vec3 x(0, 0, 0.95), target(ux(rng), uy(rng), uz(rng));
  ra.Reset(x);
  rb.Reset(x);
  long contact_ticks = 0;
  for (int tick = 0; tick < 2000; ++tick) {
    if ((target - x).norm() < 0.003 || tick % 200 == 0) target = Vec3(ux(rng), uy(rng), uz(rng));
    const Vec3 xdot = 0.0025 * (target - x).normalized();
    x += xdot;
    const haptic::ContactState& a = ra.Step(*snap->collision, x, 1000 * xdot);
    const haptic::ContactState& b = rb.Step(*whole, x, 1000 * xdot);
    SCOPED_TRACE(::testing::Message() << "tick " << tick);
    ASSERT_EQ(a.proxy, b.proxy);
    ASSERT_EQ(a.force, b.force);
    ASSERT_EQ(a.num_constraints, b.num_constraints);
    for (int i = 0; i < a.num_constraints; ++i) ASSERT_EQ(a.normals[i], b.normals[i]);
    ASSERT_EQ(a.region, b.region);
    ASSERT_EQ(a.active_regions, b.active_regions);
    ASSERT_EQ(a.depth, b.depth);
    ASSERT_EQ(a.queries, b.queries);
    contact_ticks += a.num_constraints > 0;
  }
  EXPECT_GT(contact_ticks, 500);
  EXPECT_EQ(ra.probe().hit_overflows(), 0);
  EXPECT_EQ(rb.probe().hit_overflows(), 0);
}

TEST(WorldModelTest, ARegionUpdateRebuildsOnlyItsPiece) {
  Scene s;
  const auto first = s.world.Update(s.scene);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->version, 1u);
  EXPECT_EQ(first->changed.size(), 3u);
  EXPECT_EQ(s.world.Update(s.scene), nullptr);  // nothing changed
  // Region A moves up by 2 voxels.
  s.scene.UpdateRegion(VoxelBlock("t0", 1, 6, kALo + Eigen::Vector3i(0, 0, 2),
                                  kAHi + Eigen::Vector3i(0, 0, 2), {255, 0, 0}),
                       {});
  const auto second = s.world.Update(s.scene);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->version, 2u);
  EXPECT_THAT(second->changed, ::testing::ElementsAre(kA));
  EXPECT_TRUE(second->removed.empty());
  const WorldModelStats st = s.world.stats();
  EXPECT_EQ(st.builds, 4);
  EXPECT_EQ(st.builds_per_key.at(kA), 2);
  EXPECT_EQ(st.builds_per_key.at(kB), 1);
  EXPECT_EQ(st.builds_per_key.at(kBg), 1);
  // The other pieces are the very same objects (their BVHs were not rebuilt).
  EXPECT_EQ(second->Find(kB)->collision, first->Find(kB)->collision);
  EXPECT_EQ(second->Find(kBg)->collision, first->Find(kBg)->collision);
  EXPECT_NE(second->Find(kA)->collision, first->Find(kA)->collision);
  EXPECT_EQ(second->Find(kA)->collision->box_min().z(), (kALo.z() + 2 - 0.5) * kVoxel);
  // The haptic model shares the snapshot's pieces.
  const auto haptic_model = s.world.HapticModel();
  ASSERT_TRUE(haptic_model);
  ASSERT_EQ(haptic_model->num_pieces(), 3);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(haptic_model->pieces()[k], second->collision->pieces()[k]);
  EXPECT_EQ(s.world.snapshot(), second);
}

TEST(WorldModelTest, RemovalRemovesItsPieceAndABackgroundChangeRebuildsOnlyTheBackground) {
  Scene s;
  const auto first = s.world.Update(s.scene);
  ASSERT_TRUE(first);
  const int b_tris = first->Find(kB)->collision->num_triangles();
  s.scene.RemoveRegion("t1", 7, 6);
  const auto second = s.world.Update(s.scene);
  ASSERT_TRUE(second);
  EXPECT_THAT(second->removed, ::testing::ElementsAre(kB));
  EXPECT_TRUE(second->changed.empty());
  EXPECT_EQ(second->Find(kB), nullptr);
  EXPECT_EQ(second->collision->num_pieces(), 2);
  EXPECT_EQ(second->collision->num_triangles(), first->collision->num_triangles() - b_tris);
  // A new background version (a thicker floor): only the background is rebuilt.
  s.scene.UpdateBackground(
      VoxelBlock("t0", 0, 1, kFloorLo - Eigen::Vector3i(0, 0, 2), kFloorHi, {90, 90, 90}), {});
  const auto third = s.world.Update(s.scene);
  ASSERT_TRUE(third);
  EXPECT_THAT(third->changed, ::testing::ElementsAre(kBg));
  const WorldModelStats st = s.world.stats();
  EXPECT_EQ(st.builds_per_key.at(kBg), 2);
  EXPECT_EQ(st.builds_per_key.at(kA), 1);
  EXPECT_EQ(third->Find(kA)->collision, first->Find(kA)->collision);
  EXPECT_EQ(third->Find(kBg)->num_voxels, 81 * 81 * 6);
}

TEST(WorldModelTest, EveryTriangleKeepsTheReceivedColour) {
  Scene s;
  const auto snap = s.world.Update(s.scene);
  ASSERT_TRUE(snap);
  const ColoredMesh& red = *snap->Find(kA)->colored;
  ASSERT_FALSE(red.empty());
  ASSERT_EQ(red.rgb.size(), red.mesh.triangles.size());
  for (const Rgb& c : red.rgb) EXPECT_EQ(c, (Rgb{255, 0, 0}));
  for (const Rgb& c : snap->Find(kB)->colored->rgb) EXPECT_EQ(c, (Rgb{0, 0, 255}));
  // The coloured mesh bounds the same solid as the collision piece (one colour: same triangles).
  EXPECT_EQ(red.mesh.triangles.size(),
            static_cast<size_t>(snap->Find(kA)->collision->num_triangles()));
  // A mixed region: each voxel's colour is the mean of its points (here 3 red + 2 blue per voxel
  // in the left half: (153, 0, 102); pure green on the right): exact colours (rgb_quantum 1).
  WorldModelOptions o;
  o.rgb_quantum = 1;
  acq::PointRegion mixed = VoxelBlock("t2", 3, 1, {0, 0, 330}, {3, 3, 333}, {0, 255, 0});
  for (size_t i = 0; i < mixed.points.size(); ++i)
    if (mixed.points[i].x() < 1.5f * kVoxel)
      mixed.colors[i] = (i % 5 < 3) ? Rgb{255, 0, 0} : Rgb{0, 0, 255};
  PiecePoints pp;
  pp.key = {false, "t2", 3};
  for (size_t i = 0; i < mixed.points.size(); ++i) {
    pp.points.push_back(mixed.points[i].cast<double>());
    pp.colors.push_back(mixed.colors[i]);
  }
  const WorldPiece piece = WorldModel::BuildPiece(pp, o);
  int left = 0, right = 0;
  for (size_t t = 0; t < piece.colored->rgb.size(); ++t) {
    const auto& f = piece.colored->mesh.triangles[t];
    const Vec3 c = (piece.colored->mesh.vertices[f[0]] + piece.colored->mesh.vertices[f[1]] +
                    piece.colored->mesh.vertices[f[2]]) /
                   3.0;
    if (c.x() < 1.5 * kVoxel) {
      EXPECT_EQ(piece.colored->rgb[t], (Rgb{153, 0, 102})) << "triangle " << t;
      ++left;
    } else {
      EXPECT_EQ(piece.colored->rgb[t], (Rgb{0, 255, 0})) << "triangle " << t;
      ++right;
    }
  }
  EXPECT_GT(left, 0);
  EXPECT_GT(right, 0);
}

TEST(WorldModelTest, APieceThatFailsToBuildKeepsItsPreviousVersionAndIsCounted) {
  SceneModelOptions so;
  so.workspace_min = Eigen::Vector3f(-19, -19, -4);  // so that a huge region reaches the builder
  so.workspace_max = Eigen::Vector3f(19, 19, 19);
  SceneModel scene(so);
  WorldModel world;
  scene.UpdateRegion(VoxelBlock("t0", 1, 5, kALo, kAHi, {255, 0, 0}), {});
  const auto first = world.Update(scene);
  ASSERT_TRUE(first);
  // The next version of the region spans 12 m (two clusters 4800 voxels apart): over
  // GreedyVoxelMesh's 4096-voxel extent, so its build throws.
  acq::PointRegion bad = VoxelBlock("t0", 1, 6, {-2400, 0, 400}, {-2399, 1, 401}, {1, 2, 3});
  const acq::PointRegion far = VoxelBlock("t0", 1, 6, {2400, 0, 400}, {2401, 1, 401}, {1, 2, 3});
  bad.points.insert(bad.points.end(), far.points.begin(), far.points.end());
  bad.colors.insert(bad.colors.end(), far.colors.begin(), far.colors.end());
  bad.UpdateBox();
  ASSERT_EQ(scene.UpdateRegion(bad, {}), UpdateVerdict::kAccepted);
  const auto second = world.Update(scene);
  ASSERT_TRUE(second);
  EXPECT_THAT(second->failed, ::testing::ElementsAre(kA));
  EXPECT_TRUE(second->changed.empty());
  ASSERT_NE(second->Find(kA), nullptr) << "the old piece must stay";
  EXPECT_EQ(second->Find(kA)->collision, first->Find(kA)->collision);  // the old piece
  EXPECT_EQ(second->Find(kA)->scene_version, first->Find(kA)->scene_version);
  const WorldModelStats st = world.stats();
  EXPECT_EQ(st.failures, 1);
  EXPECT_EQ(st.failures_per_key.at(kA), 1);
  EXPECT_EQ(st.builds, 1);
  EXPECT_THAT(st.last_failure, HasSubstr("world piece t0 region 1 v2"));
  EXPECT_THAT(st.last_failure, HasSubstr("exceeds 4096"));
  // Too many voxels for the options: the same, with its own message.
  WorldModelOptions small;
  small.max_voxels_per_piece = 100;
  PiecePoints pp;
  pp.key = kA;
  const acq::PointRegion big = VoxelBlock("t0", 1, 7, {0, 0, 330}, {9, 9, 339}, {1, 2, 3});
  for (size_t i = 0; i < big.points.size(); ++i) {
    pp.points.push_back(big.points[i].cast<double>());
    pp.colors.push_back(big.colors[i]);
  }
  EXPECT_THAT([&] { WorldModel::BuildPiece(pp, small); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("1000 voxels, more than")));
}

// Voxels whose points come from several pieces (the docking stream's case: each triple's background
// alone has < 4 points per voxel): kept by the merged background and by regions counting the
// background's points; lost when every piece counts alone.
TEST(WorldModelTest, VoxelsSharedWithTheBackgroundAreKeptByDefault) {
  const Eigen::Vector3i slab_lo(-10, -10, 320), slab_hi(10, 10, 321);  // 2 + 2 background points
  const Eigen::Vector3i top_lo(-5, -5, 322), top_hi(5, 5, 322);        // 2 bg + 2 region points
  auto fill = [&](SceneModel* scene) {
    scene->UpdateBackground(VoxelBlock("t0", 0, 0, slab_lo, slab_hi, {90, 90, 90}, 2), {});
    scene->UpdateBackground(VoxelBlock("t1", 0, 0, slab_lo, slab_hi, {90, 90, 90}, 2), {});
    scene->UpdateBackground(VoxelBlock("t2", 0, 0, top_lo, top_hi, {90, 90, 90}, 2), {});
    scene->UpdateRegion(VoxelBlock("t0", 1, 5, top_lo, top_hi, {255, 0, 0}, 2), {});
  };
  const int slab = 21 * 21 * 2, top = 11 * 11;
  SceneModel scene;
  fill(&scene);
  SceneSnapshot all;
  ASSERT_TRUE(scene.SnapshotIfNewer(0, &all));
  EXPECT_EQ(OccupiedVoxels(all.points, {kVoxel, 4}).size(), static_cast<size_t>(slab + top));
  WorldModel merged;
  const auto a = merged.Update(scene);
  ASSERT_TRUE(a);
  ASSERT_EQ(a->pieces.size(), 2u);
  EXPECT_EQ(a->Find(kBg)->num_voxels, slab);
  EXPECT_EQ(a->Find(kA)->num_voxels, top);
  // Every piece alone: nothing reaches 4 points.
  WorldModelOptions alone;
  alone.merge_backgrounds = false;
  alone.regions_count_background = false;
  SceneModel scene2;
  fill(&scene2);
  WorldModel separate(alone);
  const auto b = separate.Update(scene2);
  ASSERT_TRUE(b);
  ASSERT_EQ(b->pieces.size(), 4u);
  for (const WorldPiece& p : b->pieces) EXPECT_EQ(p.num_voxels, 0) << p.key.ToString();
  EXPECT_EQ(b->collision, nullptr);
  EXPECT_EQ(separate.HapticModel(), nullptr);
}

TEST(WorldModelTest, BadOptionsNameTheField) {
  WorldModelOptions o;
  o.rgb_quantum = 0;
  EXPECT_THAT([&] { WorldModel w(o); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("WorldModelOptions.rgb_quantum")));
  o = WorldModelOptions();
  o.voxels.min_points = 0;
  EXPECT_THAT([&] { WorldModel w(o); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("VoxelSetOptions.min_points")));
}

}  // namespace
}  // namespace tp::station
