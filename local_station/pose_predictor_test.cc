// The vision loop's stage (pose_predictor.h) without threads: known answers by construction.
#include "local_station/pose_predictor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/check.h"
#include "core/test_support.h"

namespace tp::station {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using Vec3 = Eigen::Vector3d;

// A head moving at constant velocity: R_k = R0 D^k, t_k = t0 + k v, with a 0.5 deg step about an
// oblique axis and 4 mm per frame. The constant-velocity prediction is then exact (to rounding,
// 1e-9), and the stale pose is off by one step (4 mm, 0.5 deg).
Rigid3d Head(int64_t k) {
  const Eigen::Matrix3d R0 = Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix3d D =
      Eigen::AngleAxisd(0.5 * M_PI / 180, Vec3(0, 1, 1).normalized()).toRotationMatrix();
  Eigen::Matrix3d R = R0;
  for (int64_t i = 0; i < k; ++i) R = R * D;
  return Rigid3d(R, Vec3(0.1, -0.05, 0.6) + static_cast<double>(k) * Vec3(0.004, 0, 0));
}

PoseStream Truth(int64_t frames) {
  PoseStream s;
  s.name = "hmd_from_fiducials";
  for (int64_t k = 0; k < frames; ++k) s.poses.push_back({k, k / 30.0, Head(k)});
  return s;
}

TEST(PosePredictorTest, ConstantVelocityIsPredictedExactly) {
  const PoseStream truth = Truth(10);
  PosePredictor p;
  for (int64_t k = 0; k < 10; ++k) p.Observe(k, true, Head(k), &truth);
  const PredictionErrors& e = p.errors();
  ASSERT_EQ(e.pred_mm.size(), 8u);  // frames 2..9 (two previous poses needed)
  for (size_t i = 0; i < e.pred_mm.size(); ++i) {
    EXPECT_NEAR(e.pred_mm[i], 0.0, 1e-9);
    EXPECT_NEAR(e.pred_deg[i], 0.0, 1e-5);  // acos near 1: 1e-5 deg resolves 1e-16 rounding
    EXPECT_NEAR(e.stale_mm[i], 4.0, 1e-9);
    EXPECT_NEAR(e.stale_deg[i], 0.5, 1e-6);
  }
  Rigid3d next;
  ASSERT_TRUE(p.Predict(&next));
  EXPECT_NEAR((next.translation - Head(10).translation).norm(), 0.0, 1e-12);
  EXPECT_NEAR(AngleDeg(next.RotationMatrix(), Head(10).RotationMatrix()), 0.0, 1e-5);
}

TEST(PosePredictorTest, ScoresOnlyAfterTwoConsecutivePosedFramesWithTruth) {
  const PoseStream truth = Truth(6);
  PosePredictor p;
  p.Observe(0, true, Head(0), &truth);
  p.Observe(1, true, Head(1), &truth);
  p.Observe(3, true, Head(3), &truth);  // frame 2 missing: not scored
  EXPECT_TRUE(p.errors().pred_mm.empty());
  p.Observe(4, false, Rigid3d(), &truth);  // lost: the history resets
  p.Observe(5, true, Head(5), &truth);
  EXPECT_TRUE(p.errors().pred_mm.empty());
  Rigid3d next;
  EXPECT_FALSE(p.Predict(&next));
  // No truth, or truth too short: predicted but not scored.
  PosePredictor q;
  for (int64_t k = 0; k < 4; ++k) q.Observe(k, true, Head(k), nullptr);
  EXPECT_TRUE(q.errors().pred_mm.empty());
  EXPECT_TRUE(q.Predict(&next));
  PosePredictor r;
  const PoseStream short_truth = Truth(3);
  for (int64_t k = 0; k < 5; ++k) r.Observe(k, true, Head(k), &short_truth);
  EXPECT_EQ(r.errors().pred_mm.size(), 1u);  // frame 2 only
}

TEST(HeadFrameClockTest, NewestFrameOnThePathClockDropsAndRepeats) {
  HeadFrameClock c(30, 90);  // a 3 s sequence at 30 frames/s
  HeadFrameClock::Choice ch;
  ASSERT_TRUE(c.Next(0.0, &ch));
  EXPECT_EQ(ch.global, 0);
  EXPECT_EQ(ch.dropped_now, 0);
  EXPECT_FALSE(c.Next(0.02, &ch));  // still frame 0 (the user stood still): nothing new
  ASSERT_TRUE(c.Next(0.1, &ch));    // frame 3: 1 and 2 were dropped
  EXPECT_EQ(ch.global, 3);
  EXPECT_EQ(ch.dropped_now, 2);
  EXPECT_EQ(ch.first_delivered, 1);
  ASSERT_TRUE(c.Next(3.05, &ch));  // frame 91: the second loop's frame 1
  EXPECT_EQ(ch.global, 91);
  EXPECT_EQ(ch.index, 1);
  EXPECT_EQ(ch.loop, 1);
  EXPECT_EQ(ch.dropped_now, 87);
  EXPECT_EQ(c.dropped(), 89);
  EXPECT_THAT(InputErrorMessage([] { HeadFrameClock(0, 90); }), HasSubstr("fps must be > 0"));
  EXPECT_THAT(InputErrorMessage([] { HeadFrameClock(30, 0); }), HasSubstr("has no frames"));
}

TEST(FirstSeenContactTest, FirstDeliveredFrameThatTouches) {
  // The arm at x = 0.04 h m at frame h; the laptop touches from x >= 0.5 m: frame 13 first.
  auto pose = [](int64_t h, double, Rigid3d* rt) {
    *rt = Rigid3d(Eigen::Matrix3d::Identity(), Vec3(0.04 * h, 0, 0));
    return true;
  };
  auto touches = [](const Rigid3d& rt) { return rt.translation.x() >= 0.5; };
  EXPECT_EQ(FirstSeenContact(10, 20, 30, pose, touches), 13);
  EXPECT_EQ(FirstSeenContact(14, 20, 30, pose, touches), 14);
  EXPECT_EQ(FirstSeenContact(0, 12, 30, pose, touches), -1);
  // No arm pose at frame 13: the next one.
  auto gap = [&](int64_t h, double t, Rigid3d* rt) { return h != 13 && pose(h, t, rt); };
  EXPECT_EQ(FirstSeenContact(10, 20, 30, gap, touches), 14);
  // The time passed is the frame's on the path clock.
  double t13 = -1;
  FirstSeenContact(
      13, 13, 30,
      [&](int64_t, double t, Rigid3d* rt) {
        t13 = t;
        return pose(13, t, rt);
      },
      touches);
  EXPECT_DOUBLE_EQ(t13, 13 / 30.0);
}

TEST(CycleTouchesTest, FirstTouchPerCycle) {
  CycleTouches t(2, 2.0);
  EXPECT_TRUE(t.Note(0.5));
  EXPECT_FALSE(t.Note(0.7));  // cycle 1 has one
  EXPECT_TRUE(t.Note(2.1));
  EXPECT_FALSE(t.Note(7.0));  // past the last cycle: the last one's
  EXPECT_THAT(t.times(), ElementsAre(0.5, 2.1));
  CycleTouches none(0, 2.0);  // no docking cycles: one entry all the same
  EXPECT_THAT(none.times(), ElementsAre(-1.0));
  CycleTouches no_clock(2, 0.0);  // no cycle length: nothing noted
  EXPECT_FALSE(no_clock.Note(1.0));
}

}  // namespace
}  // namespace tp::station
