// The simulated user's session against models that change under the laptop (issue 14: `make demo`
// failed when a remote person's forearm, a live region, appeared in front of the slot while the
// laptop was sliding out: the laptop stopped, the time-driven hand ran on 20 cm ahead and pulled
// with its whole 25 N, and when the region went away the arm flew after the hand and latched
// velocity_limit). A user who waits for the tool (UserHandConfig::lead_stop) stops the hand's
// path instead; these tests replay that moment offline (SimulateUserSession with timed swaps).
#include "sim/docking_scenario.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "core/check.h"
#include "sim/simulated_wam_device.h"

namespace tp::sim {
namespace {

using Vec3 = Eigen::Vector3d;

// An axis-aligned box's 12 triangles, outward.
TriangleMesh Box(const Vec3& lo, const Vec3& hi) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                            i & 4 ? hi.z() : lo.z());
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
  return m;
}

TriangleMesh Concat(TriangleMesh a, const TriangleMesh& b) {
  const int n = static_cast<int>(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const Eigen::Vector3i& t : b.triangles)
    a.triangles.push_back(t + Eigen::Vector3i::Constant(n));
  return a;
}

// The docking site's cycle (local_station/config/docking_site.yaml; site_test ties the first six
// waypoints to DockingPathInStation), in the world frame.
UserSessionSpec DockingSpec() {
  UserSessionSpec s;
  s.robot_from_world = RobotFromStation();
  s.start_in_world = DockingStartInStation();
  s.cycle_in_world = DockingPathInStation();
  s.cycle_in_world.push_back({Vec3(0.00, -0.25, 0.7875), 2.5, "slide_out"});
  s.cycle_in_world.push_back({DockingStartInStation(), 2.0, "return"});
  s.wam_config = DefaultWamConfig();
  s.contact_config = DefaultContactConfig();
  s.max_force = 25.0;
  return s;
}
// The site's waits_for_tool.
UserSessionSpec Waiting(UserSessionSpec s) {
  s.lead_slow = 0.03;
  s.lead_stop = 0.05;
  s.give_up_after = 6.0;
  return s;
}

// slide_out runs from 11.5 s to 14 s: the laptop's centre leaves y = 0.09 towards -0.25. A
// forearm-sized box in its way 2 cm in front of the dock's face (the laptop's leading face is
// 0.11 m ahead of its centre: contact at centre y = -0.11, 1 cm out of the slot).
const double kObstacleOn = 12.0;
TriangleMesh Obstacle() { return Box(Vec3(-0.06, -0.25, 0.76), Vec3(0.06, -0.22, 0.82)); }

double MaxForce(const SessionRun& r, double t0, double t1) {
  double f = 0;
  for (const SessionSample& s : r.samples)
    if (s.t >= t0 && s.t < t1) f = std::max(f, s.force_in_robot.norm());
  return f;
}

struct Replayed {
  SessionRun run;
  Vec3 end_in_world;
};
Replayed Replay(const UserSessionSpec& spec, double obstacle_off_s) {
  const TriangleMesh dock = DockMesh(DefaultScenePath());
  std::vector<TimedMesh> swaps = {{kObstacleOn, Concat(dock, Obstacle())}};
  if (obstacle_off_s > 0) swaps.push_back({obstacle_off_s, dock});
  SessionSimOptions o;
  o.swaps = swaps;
  o.run_s = 22.0;  // the path's 16 s, and time to stand still and go on
  Replayed r{SimulateUserSession(spec, dock, o), Vec3::Zero()};
  r.end_in_world = spec.robot_from_world.Inverse() * r.run.samples.back().x_in_robot;
  std::printf(
      "obstacle off at %.1f s: faults %s (t %.3f), stalls %d (%.2f s), gave up %d, path "
      "time at the end %.2f s, laptop ends at (%.3f, %.3f, %.3f)\n",
      obstacle_off_s, haptic::FaultNames(r.run.faults).c_str(), r.run.fault_t, r.run.user.stalls,
      r.run.user.stalled_s, r.run.user.gave_up, r.run.path_time_end, r.end_in_world.x(),
      r.end_in_world.y(), r.end_in_world.z());
  return r;
}

// The demo's failure, reproduced: the time-driven hand (the old user) pulls the laptop against
// the obstacle with its whole max_force and, when the obstacle goes 3 s later, the arm follows the
// hand's target 20 cm away faster than the joints' velocity limit. If this stops latching, the
// scenario no longer reproduces the failure and the next test proves nothing.
TEST(DockingSessionTest, TimeDrivenHandLatchesVelocityLimitWhenTheObstacleGoes) {
  const Replayed r = Replay(DockingSpec(), 15.0);
  EXPECT_GT(MaxForce(r.run, kObstacleOn, 15.0), 20.0);  // pulled with (nearly) max_force
  EXPECT_NE(r.run.faults & haptic::kFaultVelocityLimit, 0u);
}

// The user who waits: the hand's path stops while the laptop is held (the force stays near
// lead_stop * 400 N/m = 20 N, under max_force), resumes when the obstacle goes, and the cycle
// completes without a fault, the laptop back at the start within the 1 cm the hand's spring
// leaves under gravity-compensation error.
TEST(DockingSessionTest, WaitingHandStopsAndResumesWithoutFault) {
  const Replayed r = Replay(Waiting(DockingSpec()), 15.0);
  EXPECT_EQ(r.run.faults, 0u) << haptic::FaultNames(r.run.faults);
  EXPECT_GE(r.run.user.stalls, 1);
  EXPECT_GT(r.run.user.stalled_s, 1.0);  // it stood still while the obstacle was there
  EXPECT_FALSE(r.run.user.gave_up);
  // The path finished (the run gives it 6 s more than its 16 s), the laptop back at the start.
  EXPECT_GE(r.run.path_time_end, 16.0);
  EXPECT_LT((r.end_in_world - DockingStartInStation()).norm(), 0.01);
  EXPECT_LT(MaxForce(r.run, kObstacleOn, 22.0), 25.0);
}

// An obstacle that stays: the user gives up after give_up_after s stopped, eases off and holds;
// no fault, and the stats say when and where (in slide_out).
TEST(DockingSessionTest, WaitingHandGivesUpOnAPermanentObstacle) {
  const Replayed r = Replay(Waiting(DockingSpec()), -1);
  EXPECT_EQ(r.run.faults, 0u) << haptic::FaultNames(r.run.faults);
  ASSERT_TRUE(r.run.user.gave_up);
  EXPECT_GT(r.run.user.gave_up_path_t, 11.5);  // in slide_out
  EXPECT_LT(r.run.user.gave_up_path_t, 14.0);
  EXPECT_NEAR(r.run.user.longest_stall_s, 6.0, 1e-3);  // give_up_after, to the tick
  // Eased off and holding: the hand's force at the end is what holds the laptop against the
  // obstacle's spring at the hand's stiffness, a few N, not the 20 N pull (and no fault: letting go
  // outright threw the arm, velocity_limit, in a demo run).
  EXPECT_LT(r.run.samples.back().hand_force_in_robot.norm(), 5.0);
}

// A session with no obstacle is the same with either user, to the tick, while the lag stays under
// lead_slow: the clock is the session's.
TEST(DockingSessionTest, WaitingHandWithoutObstacleKeepsTheSessionClock) {
  const TriangleMesh dock = DockMesh(DefaultScenePath());
  const SessionRun a = SimulateUserSession(DockingSpec(), dock, {});
  const SessionRun b = SimulateUserSession(Waiting(DockingSpec()), dock, {});
  EXPECT_EQ(a.faults, 0u);
  EXPECT_EQ(b.faults, 0u);
  EXPECT_EQ(b.user.stalls, 0);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  double d = 0;
  for (size_t i = 0; i < a.samples.size(); ++i)
    d = std::max(d, (a.samples[i].x_in_robot - b.samples[i].x_in_robot).norm());
  std::printf("largest difference of the two users' paths: %.3g m; path time %.3f s of %.3f\n", d,
              b.path_time_end, a.path_time_end);
  EXPECT_LT(d, 0.01);  // slowed only where the lag passed lead_slow (pressing phases)
}

// A lip 3 mm above the laptop's underside (a received surface that moved while the laptop was in
// the slot: a rebuilt background piece), just inside the slot's mouth: pulled straight out, the
// laptop catches on it. The user who only waits gives up; the one who jiggles (wiggle_m = 3 mm,
// the site's) lifts it over and completes the cycle. Laptop underside at the path's z:
// 0.7875 - 0.0125 = 0.775; the slot's ceiling 0.805 leaves 5 mm above its top. (Measured: the
// contact's proxy climbs a 2 mm lip by itself; 5 mm stops both users.)
TEST(DockingSessionTest, JigglingFreesTheLaptopFromALip) {
  const TriangleMesh dock = DockMesh(DefaultScenePath());
  SessionSimOptions o;
  o.swaps = {{10.5, Concat(dock, Box(Vec3(-0.17, -0.09, 0.765), Vec3(0.17, -0.06, 0.778)))}};
  o.run_s = 24.0;
  UserSessionSpec still = Waiting(DockingSpec());
  UserSessionSpec jiggle = still;
  jiggle.wiggle_m = 0.003;
  const SessionRun a = SimulateUserSession(still, dock, o);
  const SessionRun b = SimulateUserSession(jiggle, dock, o);
  const Rigid3d world_from_robot = still.robot_from_world.Inverse();
  const Vec3 end_b = world_from_robot * b.samples.back().x_in_robot;
  std::printf(
      "lip: still: gave up %d at path time %.2f; jiggling: stalls %d (%.2f s), gave up %d, "
      "path time %.2f, ends at (%.3f, %.3f, %.3f), faults %s\n",
      a.user.gave_up, a.user.gave_up_path_t, b.user.stalls, b.user.stalled_s, b.user.gave_up,
      b.path_time_end, end_b.x(), end_b.y(), end_b.z(), haptic::FaultNames(b.faults).c_str());
  EXPECT_EQ(a.faults, 0u);
  EXPECT_TRUE(a.user.gave_up);  // caught for good without the jiggle
  EXPECT_GT(a.user.gave_up_path_t, 11.5);
  EXPECT_EQ(b.faults, 0u) << haptic::FaultNames(b.faults);
  EXPECT_GE(b.user.stalls, 1);
  EXPECT_FALSE(b.user.gave_up);
  EXPECT_GE(b.path_time_end, 16.0);
  EXPECT_LT((end_b - DockingStartInStation()).norm(), 0.01);
}

TEST(DockingSessionTest, BadHandConfigIsRefused) {
  UserHandConfig c;
  c.lead_slow = 0.05;
  c.lead_stop = 0.03;
  EXPECT_THROW(c.Check(), InputError);
  c.lead_stop = 0.08;
  c.give_up_after = 0;
  EXPECT_THROW(c.Check(), InputError);
  c.give_up_after = 6;
  c.wiggle_m = -0.001;
  EXPECT_THROW(c.Check(), InputError);
}

}  // namespace
}  // namespace tp::sim
