#include "local_station/scene_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/check.h"

namespace tp::station {
namespace {

acq::PointRegion Region(const std::string& source, uint32_t id, int64_t frame, int n,
                        float x = 0.1f) {
  acq::PointRegion r;
  r.source = source;
  r.region_id = id;
  r.frame_index = frame;
  for (int i = 0; i < n; ++i) {
    r.points.emplace_back(x, 0.01f * i, 0.8f);
    r.colors.push_back({10, 20, 30});
  }
  r.UpdateBox();
  return r;
}

TEST(SceneModelTest, KeepsTheLatestVersionOfEachRegionAndCropsToTheWorkspace) {
  SceneModel m;
  EXPECT_EQ(m.UpdateRegion(Region("t0", 1, 5, 10), {}), UpdateVerdict::kAccepted);
  EXPECT_EQ(m.UpdateRegion(Region("t0", 2, 5, 4), {}), UpdateVerdict::kAccepted);
  EXPECT_EQ(m.UpdateRegion(Region("t0", 1, 6, 3), {1.5, 0.002}),
            UpdateVerdict::kAccepted);  // replaces
  acq::PointRegion bg = Region("t0", 0, 0, 5);
  bg.points.emplace_back(0.0f, 3.0f, 0.0f);  // far wall: outside the workspace, kept in the model
  bg.colors.push_back({0, 0, 0});
  EXPECT_EQ(m.UpdateBackground(bg, {}), UpdateVerdict::kAccepted);
  SceneSnapshot s;
  ASSERT_TRUE(m.SnapshotIfNewer(0, &s));
  EXPECT_EQ(s.num_regions, 2);
  EXPECT_EQ(s.num_backgrounds, 1);
  EXPECT_EQ(s.points_total, 3 + 4 + 6);
  EXPECT_EQ(s.points.size(), 3u + 4u + 5u);
  EXPECT_FALSE(m.SnapshotIfNewer(s.version, &s));
  m.RemoveRegion("t0", 2, 7);
  ASSERT_TRUE(m.SnapshotIfNewer(s.version, &s));
  EXPECT_EQ(s.num_regions, 1);
  EXPECT_EQ(m.stats().removed, 1);
}

// A background received again unchanged gives no new version (no rebuild downstream); the same
// frame with other points, or a new frame, does.
TEST(SceneModelTest, AnUnchangedBackgroundAgainIsNotANewVersion) {
  SceneModel m;
  const acq::PointRegion bg = Region("t0", 0, 3, 5);
  ASSERT_EQ(m.UpdateBackground(bg, {}), UpdateVerdict::kAccepted);
  const uint64_t v = m.version();
  EXPECT_EQ(m.UpdateBackground(bg, {}), UpdateVerdict::kAccepted);
  EXPECT_EQ(m.version(), v);
  EXPECT_EQ(m.stats().background_repeats, 1);
  EXPECT_EQ(m.stats().accepted, 1);
  SceneSnapshot s;
  EXPECT_FALSE(m.SnapshotIfNewer(v, &s));
  // Another source's identical points are its own background.
  acq::PointRegion other = bg;
  other.source = "t1";
  EXPECT_EQ(m.UpdateBackground(other, {}), UpdateVerdict::kAccepted);
  EXPECT_GT(m.version(), v);
  // Same frame index, one point moved; same points, one colour changed; a new frame: new versions.
  uint64_t w = m.version();
  acq::PointRegion moved = bg;
  moved.points[2].z() += 0.001f;
  moved.UpdateBox();
  EXPECT_EQ(m.UpdateBackground(moved, {}), UpdateVerdict::kAccepted);
  EXPECT_GT(m.version(), w);
  w = m.version();
  acq::PointRegion recoloured = moved;
  recoloured.colors[0] = {1, 2, 3};
  EXPECT_EQ(m.UpdateBackground(recoloured, {}), UpdateVerdict::kAccepted);
  EXPECT_GT(m.version(), w);
  w = m.version();
  acq::PointRegion later = recoloured;
  later.frame_index = 4;
  EXPECT_EQ(m.UpdateBackground(later, {}), UpdateVerdict::kAccepted);
  EXPECT_GT(m.version(), w);
  EXPECT_EQ(m.stats().background_repeats, 1);
}

TEST(SceneModelTest, BadUpdatesAreRejectedCountedAndThePreviousVersionKept) {
  SceneModel m;
  ASSERT_EQ(m.UpdateRegion(Region("t1", 7, 10, 6), {}), UpdateVerdict::kAccepted);
  const uint64_t v = m.version();
  EXPECT_EQ(m.UpdateRegion(Region("t1", 7, 11, 0), {}), UpdateVerdict::kEmpty);
  acq::PointRegion nan = Region("t1", 7, 11, 6);
  nan.points[3].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(m.UpdateRegion(nan, {}), UpdateVerdict::kNonFinite);
  EXPECT_EQ(m.UpdateRegion(Region("t1", 7, 11, 6, 1e6f), {}),
            UpdateVerdict::kAbsurd);  // 1000 km away
  acq::PointRegion colors = Region("t1", 7, 11, 6);
  colors.colors.pop_back();
  EXPECT_EQ(m.UpdateRegion(colors, {}), UpdateVerdict::kAbsurd);
  acq::PointRegion frame = Region("t1", 7, 11, 6);
  frame.frame_id = "cam0";
  EXPECT_EQ(m.UpdateRegion(frame, {}), UpdateVerdict::kWrongFrame);
  EXPECT_EQ(m.UpdateRegion(Region("t1", 7, 9, 6), {}), UpdateVerdict::kStale);
  EXPECT_EQ(m.UpdateBackground(Region("t1", 0, 0, 0), {}), UpdateVerdict::kEmpty);
  EXPECT_EQ(m.version(), v);  // nothing changed
  SceneSnapshot s;
  ASSERT_TRUE(m.SnapshotIfNewer(0, &s));
  EXPECT_EQ(s.points.size(), 6u);
  EXPECT_EQ(s.newest_frame_index, 10);
  const SceneModelStats st = m.stats();
  EXPECT_EQ(st.rejected_total(), 7);
  EXPECT_EQ(st.rejected[static_cast<int>(UpdateVerdict::kEmpty)], 2);
  EXPECT_EQ(st.rejected[static_cast<int>(UpdateVerdict::kAbsurd)], 2);
}

TEST(SceneModelTest, ARestartedSourceStartsAfresh) {
  SceneModel m;
  ASSERT_EQ(m.UpdateRegion(Region("t0", 1, 40, 6), {}), UpdateVerdict::kAccepted);
  ASSERT_EQ(m.UpdateRegion(Region("t2", 1, 40, 6), {}), UpdateVerdict::kAccepted);
  // The node restarted: its frame indices begin again, which would be "stale" for the old entry.
  EXPECT_EQ(m.UpdateRegion(Region("t0", 1, 2, 6), {}), UpdateVerdict::kStale);
  EXPECT_EQ(m.DropSourceRegions("t0"), 1);
  EXPECT_EQ(m.UpdateRegion(Region("t0", 1, 2, 6), {}), UpdateVerdict::kAccepted);
  EXPECT_EQ(m.num_regions(), 2);
}

TEST(SceneModelTest, BadOptionsNameTheField) {
  SceneModelOptions o;
  o.workspace_min.x() = 1.0f;
  o.workspace_max.x() = 0.0f;
  EXPECT_THAT([&] { SceneModel m(o); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("workspace")));
  SceneModelOptions p;
  p.max_points = 0;
  EXPECT_THAT([&] { SceneModel m(p); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("max_points")));
}

TEST(SceneModelTest, PiecesIfNewerListsEveryPieceAndCopiesOnlyTheChangedOnes) {
  SceneModel m;
  m.UpdateRegion(Region("t0", 1, 5, 10), {});  // v1
  m.UpdateRegion(Region("t1", 2, 5, 4), {});   // v2
  acq::PointRegion bg = Region("t0", 0, 0, 5);
  bg.points.emplace_back(0.0f, 3.0f, 0.0f);  // outside the workspace: cropped
  bg.colors.push_back({0, 0, 0});
  m.UpdateBackground(bg, {});  // v3
  PiecesSnapshot s;
  ASSERT_TRUE(m.PiecesIfNewer(0, &s));
  EXPECT_EQ(s.version, 3u);
  // Key order: backgrounds first, then regions by (source, id).
  ASSERT_EQ(s.present.size(), 3u);
  EXPECT_EQ(s.present[0].key, (PieceKey{true, "t0", 0}));
  EXPECT_EQ(s.present[0].version, 3u);
  EXPECT_EQ(s.present[1].key, (PieceKey{false, "t0", 1}));
  EXPECT_EQ(s.present[1].version, 1u);
  EXPECT_EQ(s.present[2].key, (PieceKey{false, "t1", 2}));
  EXPECT_EQ(s.present[2].version, 2u);
  ASSERT_EQ(s.changed.size(), 3u);
  EXPECT_EQ(s.changed[0].points.size(), 5u);  // the background, cropped
  EXPECT_EQ(s.changed[0].points_total, 6);
  EXPECT_EQ(s.changed[0].colors.size(), 5u);
  EXPECT_EQ(s.present[0].key.ToString(), "t0 background");
  EXPECT_EQ(s.present[2].key.ToString(), "t1 region 2");
  EXPECT_FALSE(m.PiecesIfNewer(3, &s));
  // One region replaced and one removed: only the replaced one is copied; the removed one is
  // absent from `present`.
  m.UpdateRegion(Region("t0", 1, 6, 7), {});  // v4
  m.RemoveRegion("t1", 2, 6);                 // v5
  ASSERT_TRUE(m.PiecesIfNewer(3, &s));
  EXPECT_EQ(s.version, 5u);
  ASSERT_EQ(s.present.size(), 2u);
  ASSERT_EQ(s.changed.size(), 1u);
  EXPECT_EQ(s.changed[0].key, (PieceKey{false, "t0", 1}));
  EXPECT_EQ(s.changed[0].version, 4u);
  EXPECT_EQ(s.changed[0].frame_index, 6);
  EXPECT_EQ(s.changed[0].points.size(), 7u);
  // The whole-scene snapshot still sees the same points.
  SceneSnapshot w;
  ASSERT_TRUE(m.SnapshotIfNewer(0, &w));
  EXPECT_EQ(w.points.size(), 5u + 7u);
}

}  // namespace
}  // namespace tp::station
