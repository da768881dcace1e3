// The builder's stage (model_builder.h) without threads: a scene model fed by hand, a fake clock,
// the loop's swaps given by hand.
#include "local_station/model_builder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace tp::station {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr double kVoxel = 0.0025;

// A region filling the voxels of the integer box [lo, hi] (2.5 mm voxels), 5 points per voxel.
acq::PointRegion Block(const std::string& source, uint32_t id, int64_t frame,
                       const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) {
  acq::PointRegion r;
  r.source = source;
  r.region_id = id;
  r.frame_index = frame;
  const float d = 0.3f * kVoxel;
  const Eigen::Vector3f off[5] = {{0, 0, 0}, {d, 0, 0}, {0, d, 0}, {0, 0, d}, {-d, -d, -d}};
  for (int x = lo.x(); x <= hi.x(); ++x)
    for (int y = lo.y(); y <= hi.y(); ++y)
      for (int z = lo.z(); z <= hi.z(); ++z)
        for (const Eigen::Vector3f& o : off) {
          r.points.push_back(Eigen::Vector3f(x, y, z) * static_cast<float>(kVoxel) + o);
          r.colors.push_back({100, 150, 200});
        }
  r.UpdateBox();
  return r;
}

// A clock that advances 0.25 s per reading: every build takes exactly 0.25 s.
std::function<double()> Ticking() {
  auto t = std::make_shared<double>(0);
  return [t] { return *t += 0.25; };
}

SceneModelOptions LargeWorkspace() {  // so that a 12 m region reaches the builder
  SceneModelOptions so;
  so.workspace_min = Eigen::Vector3f(-19, -19, -4);
  so.workspace_max = Eigen::Vector3f(19, 19, 19);
  return so;
}

const PieceKey kA{false, "t0", 1};

TEST(ModelBuilderTest, StepBuildsOnlyWhenTheSceneChangedAndCountsTheModel) {
  SceneModel scene(LargeWorkspace());
  ModelBuilder b(WorldModelOptions{}, Ticking());
  ModelBuilder::StepResult r;
  EXPECT_FALSE(b.Step(scene, &r));  // nothing yet
  EXPECT_EQ(r.snapshot, nullptr);
  scene.UpdateBackground(Block("t0", 0, 0, {-40, -40, 320}, {40, 40, 323}), {});
  scene.UpdateRegion(Block("t0", 1, 5, {-30, -20, 325}, {-5, 20, 340}), {});
  ASSERT_TRUE(b.Step(scene, &r));
  ASSERT_TRUE(r.snapshot && r.snapshot->collision);
  EXPECT_DOUBLE_EQ(r.build_s, 0.25);
  EXPECT_EQ(r.backgrounds_in_model, 1);
  const ModelBuilderStats& s = b.stats();
  EXPECT_EQ(s.models_built, 1);
  EXPECT_EQ(s.pieces, 2);
  EXPECT_EQ(s.pieces_rebuilt, 2);
  EXPECT_THAT(s.build_s, ElementsAre(0.25));
  // 81 x 81 x 4 background voxels and 26 x 41 x 16 region voxels, 5 points each; the voxels the
  // pieces' own (each piece's count, summed).
  EXPECT_EQ(s.model_points, 5 * (81 * 81 * 4 + 26 * 41 * 16));
  int voxels = 0;
  for (const WorldPiece& p : r.snapshot->pieces) voxels += p.num_voxels;
  EXPECT_EQ(s.model_voxels, voxels);
  EXPECT_GT(voxels, 0);
  EXPECT_EQ(s.model_triangles, r.snapshot->collision->num_triangles());
  EXPECT_EQ(b.last_model(), r.snapshot);
  EXPECT_NE(b.HapticModel(), nullptr);
  EXPECT_FALSE(b.Step(scene, &r));  // unchanged: no snapshot, nothing counted
  EXPECT_EQ(b.stats().build_s.size(), 1u);
  // A region update rebuilds its piece only.
  scene.UpdateRegion(Block("t0", 1, 6, {-30, -20, 325}, {-6, 20, 340}), {});
  ASSERT_TRUE(b.Step(scene, &r));
  EXPECT_EQ(b.stats().pieces_rebuilt, 3);
  EXPECT_EQ(b.stats().models_built, 2);
}

TEST(ModelBuilderTest, APieceThatFailsToBuildKeepsTheOldPieceAndIsCounted) {
  SceneModel scene(LargeWorkspace());
  ModelBuilder b(WorldModelOptions{}, Ticking());
  ModelBuilder::StepResult r;
  scene.UpdateRegion(Block("t0", 1, 5, {-30, -20, 325}, {-5, 20, 340}), {});
  ASSERT_TRUE(b.Step(scene, &r));
  const auto old_piece = r.snapshot->Find(kA)->collision;
  // The region's next version spans 12 m: over GreedyVoxelMesh's 4096-voxel extent.
  acq::PointRegion bad = Block("t0", 1, 6, {-2400, 0, 400}, {-2399, 1, 401});
  const acq::PointRegion far = Block("t0", 1, 6, {2400, 0, 400}, {2401, 1, 401});
  bad.points.insert(bad.points.end(), far.points.begin(), far.points.end());
  bad.colors.insert(bad.colors.end(), far.colors.begin(), far.colors.end());
  bad.UpdateBox();
  ASSERT_EQ(scene.UpdateRegion(bad, {}), UpdateVerdict::kAccepted);
  ASSERT_TRUE(b.Step(scene, &r));
  EXPECT_EQ(b.stats().build_failures, 1);
  EXPECT_THAT(b.stats().last_build_failure, HasSubstr("world piece t0 region 1 v2"));
  ASSERT_NE(r.snapshot->Find(kA), nullptr);
  EXPECT_EQ(r.snapshot->Find(kA)->collision, old_piece);  // the old piece is kept
  EXPECT_EQ(b.stats().pieces_rebuilt, 1);
  EXPECT_EQ(b.stats().models_built, 2);  // a model (the old piece's) is still published
}

TEST(ModelBuilderTest, ModelAgeIsCountedWhenTheLoopSwapsTheModelIn) {
  ModelBuilder b(WorldModelOptions{}, Ticking());
  ArrivalInfo a;
  a.received_s = 10.0;
  a.wire_latency_s = 0.004;
  a.capture_to_take_s = 0.030;
  b.Published(a, true);
  EXPECT_FALSE(b.ObserveSwaps(0, 99.0));  // the loop has not swapped: nothing in use
  ASSERT_TRUE(b.ObserveSwaps(1, 10.015));
  const ModelBuilderStats& s = b.stats();
  EXPECT_EQ(s.models_in_use, 1);
  ASSERT_EQ(s.station_age_s.size(), 1u);
  EXPECT_NEAR(s.station_age_s[0], 0.015, 1e-12);  // receive -> in use
  EXPECT_NEAR(s.wire_latency_s[0], 0.004, 1e-12);
  EXPECT_NEAR(s.model_age_s[0], 0.019, 1e-12);  // wire + station
  EXPECT_NEAR(s.capture_to_take_s[0], 0.030, 1e-12);
  EXPECT_NEAR(s.capture_to_in_use_s[0], 0.045, 1e-12);  // capture -> take -> in use
  EXPECT_FALSE(b.ObserveSwaps(2, 10.5));                // nothing pending
  // A model replaced before the loop took it is not counted: only the second one's age.
  ArrivalInfo first = a, second = a;
  first.received_s = 20.0;
  second.received_s = 20.1;
  second.capture_to_take_s = std::numeric_limits<double>::quiet_NaN();  // no capture stamp
  b.Published(first, true);
  b.Published(second, true);
  ASSERT_TRUE(b.ObserveSwaps(3, 20.125));
  EXPECT_EQ(s.models_in_use, 2);
  EXPECT_NEAR(s.station_age_s[1], 0.025, 1e-12);
  EXPECT_EQ(s.capture_to_in_use_s.size(), 1u);  // left out of the capture parts
  // Published while the loop is not running (count false): not counted.
  b.Published(a, false);
  EXPECT_FALSE(b.ObserveSwaps(4, 30.0));
  EXPECT_EQ(s.models_in_use, 2);
}

}  // namespace
}  // namespace tp::station
