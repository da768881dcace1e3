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

}  // namespace
}  // namespace tp::station
