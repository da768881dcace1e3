// Other users' held objects as moving obstacles (moving_obstacles.h): the box-box separating axis
// test against hand-derived answers and an independent triangle-based overlap test, a static
// obstacle against a CollisionModel wall of the same geometry and gains, a moving obstacle pushing
// the proxy, extrapolation, the stale fade, capacity and bad input, and two users pushing each
// other's boxes through a delay line of 0, 10 and 50 ms.
#include "haptic_ctrl/moving_obstacles.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "core/check.h"
#include "haptic_ctrl/collision_model.h"
#include "haptic_ctrl/contact.h"
#include "haptic_ctrl/haptic_controller.h"
#include "sim/docking_scenario.h"

namespace tp::haptic {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

Mat3 Rot(double angle, const Vec3& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}
OrientedBox Box(const Vec3& c, const Vec3& h, const Mat3& R = Mat3::Identity()) {
  OrientedBox b;
  b.centre = c;
  b.half_extents = h;
  b.rotation = R;
  return b;
}

// Rounding of the SAT's sums (m).
constexpr double kSatTol = 1e-12;

TEST(BoxBoxPenetrationTest, FaceFaceKnownAnswer) {
  // Unit half-extent cubes 1.5 apart along x: overlap 2 - 1.5 = 0.5 along x, a pushed along -x.
  double depth = 0;
  Vec3 n;
  ASSERT_TRUE(BoxBoxPenetration(Box(Vec3::Zero(), Vec3::Ones()), Box(Vec3(1.5, 0, 0), Vec3::Ones()),
                                &depth, &n));
  EXPECT_NEAR(depth, 0.5, kSatTol);
  EXPECT_NEAR((n - Vec3(-1, 0, 0)).norm(), 0.0, kSatTol);
  // The laptop (half 0.15, 0.11, 0.0125) beside a 0.2 m cube at y = 0.2: overlap y 0.11 + 0.1 -
  // 0.2 = 0.01 (x: 0.25, z: 0.1125), pushed along -y.
  ASSERT_TRUE(BoxBoxPenetration(Box(Vec3::Zero(), Vec3(0.15, 0.11, 0.0125)),
                                Box(Vec3(0, 0.2, 0), Vec3(0.1, 0.1, 0.1)), &depth, &n));
  EXPECT_NEAR(depth, 0.01, kSatTol);
  EXPECT_NEAR((n - Vec3(0, -1, 0)).norm(), 0.0, kSatTol);
  // Touching (2.0 apart) and separated are not penetrating.
  EXPECT_FALSE(BoxBoxPenetration(Box(Vec3::Zero(), Vec3::Ones()),
                                 Box(Vec3(2.0, 0, 0), Vec3::Ones()), nullptr, nullptr));
  EXPECT_FALSE(BoxBoxPenetration(Box(Vec3::Zero(), Vec3::Ones()),
                                 Box(Vec3(0, 0, -2.01), Vec3::Ones()), nullptr, nullptr));
}

TEST(BoxBoxPenetrationTest, RotatedEdgeIntoFaceKnownAnswer) {
  // b: a unit half-extent cube turned 45 deg about z, centre at x = 2.3: its vertical edge reaches
  // x = 2.3 - sqrt(2); a's face is at x = 1: depth 1 + sqrt(2) - 2.3 along x (along b's own face
  // normals the overlap is sqrt(2) + 1 - 2.3 / sqrt(2) = 0.79, larger).
  double depth = 0;
  Vec3 n;
  ASSERT_TRUE(BoxBoxPenetration(Box(Vec3::Zero(), Vec3::Ones()),
                                Box(Vec3(2.3, 0, 0), Vec3::Ones(), Rot(M_PI / 4, Vec3::UnitZ())),
                                &depth, &n));
  EXPECT_NEAR(depth, 1 + std::sqrt(2.0) - 2.3, kSatTol);
  EXPECT_NEAR((n - Vec3(-1, 0, 0)).norm(), 0.0, kSatTol);
}

TEST(BoxBoxPenetrationTest, EdgeEdgeKnownAnswer) {
  // a turned 45 deg about y (an edge along y at x = sqrt(2)), b turned 45 deg about z (an edge
  // along z at x = d - sqrt(2)): crossed edges; the separating direction is their common
  // perpendicular y x z = x (an edge-edge axis of the test), depth 2 sqrt(2) - d.
  const double d = 2.7;
  double depth = 0;
  Vec3 n;
  ASSERT_TRUE(BoxBoxPenetration(Box(Vec3::Zero(), Vec3::Ones(), Rot(M_PI / 4, Vec3::UnitY())),
                                Box(Vec3(d, 0, 0), Vec3::Ones(), Rot(M_PI / 4, Vec3::UnitZ())),
                                &depth, &n));
  EXPECT_NEAR(depth, 2 * std::sqrt(2.0) - d, kSatTol);
  EXPECT_NEAR(std::abs(n.x()), 1.0, 1e-9);
  EXPECT_LT(n.x(), 0);
  // At d = 2 sqrt(2) + 1 mm the edges are 1 mm apart: no contact.
  EXPECT_FALSE(BoxBoxPenetration(
      Box(Vec3::Zero(), Vec3::Ones(), Rot(M_PI / 4, Vec3::UnitY())),
      Box(Vec3(2 * std::sqrt(2.0) + 1e-3, 0, 0), Vec3::Ones(), Rot(M_PI / 4, Vec3::UnitZ())),
      nullptr, nullptr));
}

// An independent overlap test for an axis-aligned a: b's 12 triangles against a's box
// (BoxTriangleOverlap, Akenine-Moller's test), or one box's centre inside the other.
bool IndependentOverlap(const OrientedBox& a, const OrientedBox& b) {
  Vec3 corner[8];
  for (int i = 0; i < 8; ++i) {
    const Vec3 s((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
    corner[i] = b.centre + b.rotation * s.cwiseProduct(b.half_extents) - a.centre;
  }
  static const int faces[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                  {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    if (BoxTriangleOverlap(a.half_extents, corner[f[0]], corner[f[1]], corner[f[2]]) ||
        BoxTriangleOverlap(a.half_extents, corner[f[0]], corner[f[2]], corner[f[3]]))
      return true;
  }
  const Vec3 bc = b.centre - a.centre;
  if ((bc.cwiseAbs().array() <= a.half_extents.array()).all()) return true;
  const Vec3 ac = b.rotation.transpose() * (a.centre - b.centre);
  return (ac.cwiseAbs().array() <= b.half_extents.array()).all();
}

TEST(BoxBoxPenetrationTest, AgreesWithIndependentOverlapAndDepthSeparates) {
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> u(-1, 1), size(0.01, 0.15);
  int overlapping = 0, checked = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const OrientedBox a = Box(Vec3::Zero(), Vec3(size(rng), size(rng), size(rng)));
    const Vec3 axis(u(rng), u(rng), u(rng));
    const OrientedBox b = Box(0.25 * Vec3(u(rng), u(rng), u(rng)),
                              Vec3(size(rng), size(rng), size(rng)), Rot(M_PI * u(rng), axis));
    double depth = 0;
    Vec3 n;
    const bool sat = BoxBoxPenetration(a, b, &depth, &n);
    if (sat && depth < 1e-6) continue;  // on the boundary: either answer is right
    ++checked;
    ASSERT_EQ(sat, IndependentOverlap(a, b)) << "trial " << trial;
    if (!sat) continue;
    ++overlapping;
    // Moving a by the depth along the normal separates the boxes; by 99% of it, not yet.
    OrientedBox moved = a;
    moved.centre = a.centre + (depth + 1e-7) * n;
    EXPECT_FALSE(IndependentOverlap(moved, b)) << "trial " << trial;
    moved.centre = a.centre + 0.99 * depth * n;
    EXPECT_TRUE(IndependentOverlap(moved, b)) << "trial " << trial;
  }
  EXPECT_GT(checked, 2900);
  EXPECT_GT(overlapping, 300);
}

// ---------------------------------------------------------------- renderer

ObstacleBox Obstacle(int id, const Vec3& c, const Vec3& h, double stamp,
                     const Vec3& v = Vec3::Zero(), const Mat3& R = Mat3::Identity()) {
  ObstacleBox o;
  o.id = id;
  o.box = Box(c, h, R);
  o.velocity = v;
  o.stamp = stamp;
  return o;
}

ObstacleSet SetOf(std::initializer_list<ObstacleBox> boxes) {
  ObstacleSet s;
  for (const ObstacleBox& b : boxes) s.boxes[s.count++] = b;
  return s;
}

// ContactRenderer's proxy stops within motion / 2^iterations of the surface (bisection, 1 mm
// moves, 10 iterations); its force within K times that.
constexpr double kBisectionTol = 0.001 / 1024 + 1e-9;

TEST(ObstacleRendererTest, StaticObstacleMatchesWallOfSameGains) {
  const double k = 500, b = 2;  // Table 2's L level
  ContactConfig cc;
  cc.stiffness = {0, k, k, k};
  cc.damping = {0, b, b, b};
  cc.laptop_size = Vec3(0.02, 0.02, 0.02);
  cc.max_substep = 0.01;
  cc.swap_fade_time = 0;
  for (int r = 1; r < kNumRegions; ++r)
    cc.table[r] = {GainLevel::kHigh, GainLevel::kHigh, GainLevel::kHigh,
                   GainLevel::kHigh, GainLevel::kHigh, GainLevel::kHigh};
  TriangleMesh cube = VoxelBoxMesh({Vec3::Zero()}, 0.1, "cube");
  const auto model = CollisionModel::FromMesh(cube, "cube");
  ContactRenderer wall(cc);
  ObstacleConfig oc;
  oc.stiffness = k;
  oc.damping = b;
  ObstacleRenderer obstacles(oc, cc.laptop_size);
  const ObstacleSet set = SetOf({Obstacle(1, Vec3::Zero(), Vec3(0.05, 0.05, 0.05), 0.0)});
  // Approach the +x face (the probe's surface at x = 0.06) in 1 mm ticks at 1 m/s, press 4 mm,
  // slide 3 cm along y and back out along z over the top (a second face).
  std::vector<std::pair<Vec3, Vec3>> path;
  for (int i = 0; i <= 24; ++i) path.push_back({Vec3(0.08 - 0.001 * i, 0, 0), Vec3(-1, 0, 0)});
  for (int i = 1; i <= 30; ++i) path.push_back({Vec3(0.056, 0.001 * i, 0), Vec3(0, 1, 0)});
  for (int i = 1; i <= 30; ++i) path.push_back({Vec3(0.056, 0.03, 0.001 * i), Vec3(0, 0, 1)});
  wall.Reset(path[0].first);
  obstacles.Reset(path[0].first);
  double t = 0, max_diff = 0, max_force = 0;
  for (const auto& [x, v] : path) {
    const ContactState& w = wall.Step(*model, x, v);
    const ObstacleState& o = obstacles.Step(&set, t == 0, t, x, x, v);
    t += 1e-3;
    if (t < oc.ramp_time + 1e-3) continue;  // the obstacle fades in over ramp_time
    max_diff = std::max(max_diff, (w.force - o.force).norm());
    max_force = std::max(max_force, w.force.norm());
    EXPECT_LE((w.force - o.force).norm(), k * kBisectionTol) << "x = " << x.transpose();
  }
  EXPECT_GT(max_force, k * 0.003);  // the path did press into the face
  std::printf("static obstacle vs wall: max |F_wall - F_obstacle| = %.3g N (max force %.3g N)\n",
              max_diff, max_force);
}

TEST(ObstacleRendererTest, MovingObstaclePushesProxyKnownForce) {
  ObstacleConfig oc;  // k = 500, b = 2, max_force 15 N
  const Vec3 laptop(0.02, 0.02, 0.02), h_obs(0.05, 0.05, 0.05);
  ObstacleRenderer r(oc, laptop);
  // The device holds still at the origin; the obstacle comes along -x at 0.1 m/s from x = 0.07
  // (its -x face at 0.02, 1 cm from the laptop's +x face at 0.01); updates at 100 Hz, extrapolated
  // in between.
  const double v = -0.1, c0 = 0.07;
  const Vec3 x = Vec3::Zero();
  r.Reset(x);
  double max_f = 0;
  int contact_ticks = 0;
  for (int k = 0; k < 400; ++k) {
    const double t = 1e-3 * k;
    const bool update = k % 10 == 0;
    const ObstacleSet set = SetOf({Obstacle(3, Vec3(c0 + v * t, 0, 0), h_obs, t, Vec3(v, 0, 0))});
    const ObstacleState& s = r.Step(&set, update, t, x, x, Vec3::Zero());
    // The proxy never ends a tick inside the obstacle where it is now.
    const OrientedBox now = Box(Vec3(c0 + v * t, 0, 0), h_obs);
    double depth = 0;
    EXPECT_FALSE(BoxBoxPenetration(Box(s.proxy, 0.5 * laptop), now, &depth, nullptr) &&
                 depth > 1e-9)
        << "t = " << t << " depth " << depth;
    // Known answer: push = 0.01 + 0.05 - c(t) where positive, force k push + b |v| along -x
    // (the obstacle closes at 0.1 m/s), at most max_force, after the fade-in.
    const double push = 0.06 - (c0 + v * t);
    if (push > 1e-9 && k >= 10) {
      ++contact_ticks;
      const double f = std::min(oc.max_force, oc.stiffness * push + oc.damping * 0.1);
      ASSERT_EQ(s.count, 1);
      EXPECT_NEAR(s.force.x(), -f, 1e-9) << "t = " << t;
      EXPECT_NEAR(s.proxy.x(), -push, 1e-12);
      max_f = std::max(max_f, s.force.norm());
    }
  }
  EXPECT_GT(contact_ticks, 250);
  EXPECT_NEAR(max_f, oc.max_force, 1e-12);  // pushed 3 cm: 15.2 N demanded, bounded to 15 N
}

TEST(ObstacleRendererTest, ThinObstacleNeverPopsThrough) {
  // A 2 mm thick plate; the device jumps 5 cm through it in one tick: the proxy stays on the side
  // it came from (the axis the laptop entered last), the force pushes back.
  ObstacleConfig oc;
  oc.max_force = 1e3;
  ObstacleRenderer r(oc, Vec3(0.02, 0.02, 0.02));
  const ObstacleSet set = SetOf({Obstacle(1, Vec3::Zero(), Vec3(0.001, 0.2, 0.2), 0.0)});
  r.Reset(Vec3(-0.03, 0, 0));
  for (int k = 0; k < 20; ++k)
    r.Step(&set, k == 0, 1e-3 * k, Vec3(-0.03, 0, 0), Vec3(-0.03, 0, 0), Vec3::Zero());
  const ObstacleState& s =
      r.Step(&set, false, 0.02, Vec3(0.02, 0, 0), Vec3(0.02, 0, 0), Vec3::Zero());
  EXPECT_NEAR(s.proxy.x(), -0.011, 1e-12);
  EXPECT_NEAR(s.force.x(), -oc.stiffness * 0.031, 1e-9);
}

TEST(ObstacleRendererTest, ExtrapolationStopsAtHorizonAndStaleFadesOut) {
  ObstacleConfig oc;  // horizon 50 ms, stale after 100 ms, ramp 10 ms
  const Vec3 laptop(0.02, 0.02, 0.02), h_obs(0.05, 0.05, 0.05);
  ObstacleRenderer r(oc, laptop);
  r.Reset(Vec3::Zero());
  // Last update at t = 0: the obstacle overlaps the laptop by 2 mm and moves -x at 0.1 m/s.
  const ObstacleSet set = SetOf({Obstacle(5, Vec3(0.058, 0, 0), h_obs, 0.0, Vec3(-0.1, 0, 0))});
  double last_f = 0, max_step = 0;
  int drop_tick = -1, first_stale = -1;
  for (int k = 0; k <= 140; ++k) {
    const double t = 1e-3 * k;
    const ObstacleState& s = r.Step(&set, k == 0, t, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
    const double f = s.force.norm();
    if (k >= 10 && k <= 100) {
      // Known answer: the centre extrapolated over min(t, 50 ms).
      const double push = 0.002 + 0.1 * std::min(t, oc.horizon);
      EXPECT_NEAR(f, oc.stiffness * push + oc.damping * 0.1, 1e-9) << "t = " << t;
    }
    if (k > 10) max_step = std::max(max_step, std::abs(f - last_f));
    if (s.count == 0 && drop_tick < 0) drop_tick = k;
    if (t > oc.stale_after && first_stale < 0) first_stale = k;
    last_f = f;
  }
  // The fade starts after 100 ms without an update and takes 10 ticks: no step larger than a
  // tenth of the force; the obstacle is gone (counted) 9 ticks after the first stale tick (weights
  // 0.9, 0.8, ..., 0).
  const double f_hold = oc.stiffness * (0.002 + 0.1 * oc.horizon) + oc.damping * 0.1;
  EXPECT_LE(max_step, f_hold / 10 + 1e-9);
  EXPECT_EQ(first_stale, 101);
  EXPECT_EQ(drop_tick, first_stale + 9);
  EXPECT_EQ(r.state().stale_drops, 1);
  EXPECT_EQ(last_f, 0.0);
  // Removal (an update without the id) fades out too, and counts as removed.
  ObstacleRenderer r2(oc, laptop);
  const ObstacleSet one = SetOf({Obstacle(5, Vec3(0.058, 0, 0), h_obs, 0.0)}), none;
  for (int k = 0; k < 20; ++k)
    r2.Step(&one, k == 0, 1e-3 * k, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  const double f0 = r2.state().force.norm();
  EXPECT_NEAR(f0, oc.stiffness * 0.002, 1e-9);
  r2.Step(&none, true, 0.02, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  EXPECT_NEAR(r2.state().force.norm(), 0.9 * f0, 1e-9);
  for (int k = 1; k < 10; ++k)
    r2.Step(&none, false, 0.02 + 1e-3 * k, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  EXPECT_EQ(r2.state().count, 0);
  EXPECT_EQ(r2.state().removed_drops, 1);
}

TEST(ObstacleExchangeTest, CapacityAndBadInputAreRefusedAndCounted) {
  ObstacleExchange ex;
  const ObstacleSet* s = nullptr;
  EXPECT_FALSE(ex.Acquire(&s));
  EXPECT_EQ(s->count, 0);
  std::vector<ObstacleBox> boxes;
  for (int i = 0; i < 10; ++i)
    boxes.push_back(Obstacle(i, Vec3(0.1 * i, 0, 0), Vec3(0.1, 0.1, 0.1), 1.0));
  EXPECT_EQ(ex.Publish(boxes.data(), 10), kMaxObstacles);
  EXPECT_EQ(ex.refused_capacity(), 2);
  ASSERT_TRUE(ex.Acquire(&s));
  ASSERT_EQ(s->count, 8);
  EXPECT_EQ(s->boxes[7].id, 7);
  EXPECT_FALSE(ex.Acquire(&s));  // nothing new
  EXPECT_EQ(s->count, 8);
  // Bad boxes: refused, counted, never used; each message names the field.
  std::vector<ObstacleBox> bad(6, Obstacle(1, Vec3::Zero(), Vec3(0.1, 0.1, 0.1), 1.0));
  bad[1].box.centre.x() = NAN;
  bad[2].box.half_extents.z() = 0.0;
  bad[3].box.half_extents.y() = 0.6;  // an edge of 1.2 m
  bad[4].box.rotation(0, 1) = 0.3;
  bad[5].id = 1;  // a duplicate of bad[0]
  EXPECT_EQ(ex.Publish(bad.data(), 6), 1);
  EXPECT_EQ(ex.rejected_invalid(), 5);
  ASSERT_TRUE(ex.Acquire(&s));
  ASSERT_EQ(s->count, 1);
  EXPECT_TRUE(s->boxes[0].box.centre.allFinite());
  EXPECT_THAT(CheckObstacle(bad[1]), ::testing::HasSubstr("box.centre"));
  EXPECT_THAT(CheckObstacle(bad[2]), ::testing::HasSubstr("box.half_extents"));
  EXPECT_THAT(CheckObstacle(bad[3]), ::testing::HasSubstr("box.half_extents"));
  EXPECT_THAT(CheckObstacle(bad[4]), ::testing::HasSubstr("box.rotation"));
  EXPECT_EQ(CheckObstacle(bad[0]), "");
  ObstacleConfig oc;
  oc.stale_after = NAN;
  EXPECT_THAT([&] { oc.Check("cfg"); },
              ::testing::ThrowsMessage<tp::InputError>(::testing::HasSubstr("cfg: stale_after")));
  // The renderer refuses more than kMaxTracked at once (8 current + 8 fading), counted.
  ObstacleRenderer r(ObstacleConfig(), Vec3(0.02, 0.02, 0.02));
  ObstacleSet first, second, third;
  for (int i = 0; i < 8; ++i) {
    first.boxes[first.count++] = Obstacle(i, Vec3(1, 0, 0), Vec3(0.1, 0.1, 0.1), 0.0);
    second.boxes[second.count++] = Obstacle(100 + i, Vec3(1, 0, 0), Vec3(0.1, 0.1, 0.1), 0.0);
    third.boxes[third.count++] = Obstacle(200 + i, Vec3(1, 0, 0), Vec3(0.1, 0.1, 0.1), 0.0);
  }
  for (int k = 0; k < 5; ++k)
    r.Step(&first, k == 0, 1e-3 * k, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  r.Step(&second, true, 0.005, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  EXPECT_EQ(r.tracked(), 16);
  r.Step(&third, true, 0.006, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  EXPECT_EQ(r.state().refused_tracking, 8);
}

TEST(ObstacleVelocityEstimatorTest, FiniteDifferenceOfSuccessiveSamples) {
  ObstacleVelocityEstimator est(0.1);
  ObstacleBox b = Obstacle(4, Vec3(0.1, 0, 0), Vec3(0.1, 0.1, 0.1), 1.00);
  est.Update(&b);
  EXPECT_EQ(b.velocity, Vec3::Zero());  // first sample
  b.box.centre = Vec3(0.1, 0.002, -0.001);
  b.stamp = 1.01;
  est.Update(&b);
  EXPECT_NEAR((b.velocity - Vec3(0, 0.2, -0.1)).norm(), 0.0, 1e-9);
  b.stamp = 1.5;  // a gap over 0.1 s: unknown
  est.Update(&b);
  EXPECT_EQ(b.velocity, Vec3::Zero());
}

// ---------------------------------------------------------------- in the controller

TEST(HapticControllerObstacleTest, ObstacleForceReachesTheTorqueAndIsExposed) {
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  sim::SimulatedWamDevice device(nominal, sim::TrueArm());
  HapticControllerConfig cfg;
  cfg.contact_config = LoadContactConfig(sim::DefaultContactConfig());
  cfg.max_pose_age = 1e9;
  HapticController c(nominal, sim::PerfectCompensation(device, nominal), cfg);
  const Rigid3d rs = sim::RobotFromStation();
  c.SetStationPose(rs, 0.0);  // no collision model: only the obstacle
  const WamVector q(0.0, 0.6, 0.0, 1.6);
  DeviceState st{0.0, q, WamVector::Zero()};
  c.Step(st);
  const Vec3 x = c.last().contact.device;  // station frame
  const Vec3 half = 0.5 * cfg.contact_config.laptop_size;
  // A box overlapping the laptop's +z face by 4 mm, updated every tick.
  ObstacleBox b = Obstacle(7, x + Vec3(0, 0, half.z() + 0.05 - 0.004), Vec3(0.05, 0.05, 0.05), 0);
  for (int k = 1; k <= 20; ++k) {
    st.t = 1e-3 * k;
    b.stamp = st.t;
    ASSERT_EQ(c.SetObstacles(&b, 1), 1);
    c.Step(st);
  }
  const StepOutput& out = c.last();
  ASSERT_EQ(out.faults, kFaultNone) << FaultNames(out.faults);
  ASSERT_EQ(out.obstacles.count, 1);
  EXPECT_EQ(out.obstacles.per_obstacle[0].id, 7);
  // Known answer: k * 4 mm along -z (the device is at rest), in the station frame.
  const ObstacleConfig oc;
  EXPECT_NEAR((out.obstacles.per_obstacle[0].force - Vec3(0, 0, -oc.stiffness * 0.004)).norm(), 0,
              1e-9);
  EXPECT_NEAR((out.force_in_robot - rs.RotationMatrix() * out.obstacles.force).norm(), 0, 1e-12);
  const Eigen::Matrix<double, 3, kWamDof> Jv = nominal.Jacobian(q).topRows<3>();
  EXPECT_NEAR((out.tau_contact - Jv.transpose() * out.force_in_robot).norm(), 0, 1e-12);
  // Beyond the capacity: refused and counted; the set keeps the first kMaxObstacles.
  std::vector<ObstacleBox> many(kMaxObstacles + 3, b);
  for (int i = 0; i < static_cast<int>(many.size()); ++i) many[i].id = i;
  EXPECT_EQ(c.SetObstacles(many.data(), static_cast<int>(many.size())), kMaxObstacles);
  EXPECT_EQ(c.obstacle_exchange().refused_capacity(), 3);
}

// ---------------------------------------------------------------- two users through a delay

// Two users, each a point mass at the grip holding a laptop (ContactConfig's default size), the
// hands springs to targets that press the laptops into each other along x (A's hand 400 N/m, B's
// 250 N/m; laptops offset 2 cm in y). Each station renders
// the other's laptop as a moving obstacle (ObstacleRenderer, default gains: Table 2's L) from the
// samples it receives: published at 100 Hz (centre, velocity, stamp; as transport/user_state does)
// and delivered `delay_s` later. Passivity: W(t) = sum of F * (x(k+1) - x(k)) over both devices,
// the work the two renderers hand out (see delayed_coupling_test.cc); passive: max_t W <= tol.
struct TwoUserResult {
  bool finite = true;
  double max_abs_x = 0, max_work_out_j = -1e300, final_work_j = 0, max_force = 0;
  Vec3 mean_fa = Vec3::Zero(), mean_fb = Vec3::Zero();  // last 0.5 s, station (= world) frame
  double kinetic_end_j = 0;
};

TwoUserResult SimulateTwoUsers(double delay_s, double hand_b, bool passivity_control,
                               int ticks = 6000) {
  constexpr double kTick = 1e-3, kMass = 1.5;  // kg: the WAM's apparent mass at the grip, ~
  // N/m: the users' hands differ (A stiffer), so equal and opposite forces are not a symmetry.
  constexpr double kHandKa = 400.0, kHandKb = 250.0;
  const int n_delay = static_cast<int>(std::lround(delay_s / kTick));
  const Vec3 laptop(0.30, 0.22, 0.025), h = 0.5 * laptop;
  ObstacleConfig oc;
  oc.passivity_control = passivity_control;
  ObstacleRenderer ra(oc, laptop), rb(oc, laptop);
  Vec3 xa(-0.17, 0.01, 0), xb(0.17, -0.01, 0), va = Vec3::Zero(), vb = Vec3::Zero();
  const Vec3 target_a(-0.13, 0.01, 0), target_b(0.13, -0.01, 0);  // 4 cm into each other
  ra.Reset(xa);
  rb.Reset(xb);
  struct Sample {
    Vec3 x, v;
    double t;
  };
  std::vector<Sample> hist_a, hist_b;  // published samples (every 10 ticks)
  int got_a = -1, got_b = -1;          // index of the sample each station last received
  TwoUserResult r;
  double work = 0;
  const int tail = 500;
  for (int k = 0; k < ticks; ++k) {
    const double t = k * kTick;
    if (k % 10 == 0) {
      hist_a.push_back({xa, va, t});
      hist_b.push_back({xb, vb, t});
    }
    // The newest sample published at or before t - delay.
    const int idx = k - n_delay < 0 ? -1 : (k - n_delay) / 10;
    ObstacleSet seen_by_a, seen_by_b;
    if (idx >= 0) {
      seen_by_a = SetOf({Obstacle(2, hist_b[idx].x, h, hist_b[idx].t, hist_b[idx].v)});
      seen_by_b = SetOf({Obstacle(1, hist_a[idx].x, h, hist_a[idx].t, hist_a[idx].v)});
    }
    const Vec3 fa = ra.Step(&seen_by_a, idx != got_a, t, xa, xa, va).force;
    const Vec3 fb = rb.Step(&seen_by_b, idx != got_b, t, xb, xb, vb).force;
    got_a = got_b = idx;
    const Vec3 ua = kHandKa * (target_a - xa) - hand_b * va;
    const Vec3 ub = kHandKb * (target_b - xb) - hand_b * vb;
    va += (ua + fa) / kMass * kTick;
    vb += (ub + fb) / kMass * kTick;
    const Vec3 xa1 = xa + va * kTick, xb1 = xb + vb * kTick;
    work += fa.dot(xa1 - xa) + fb.dot(xb1 - xb);
    xa = xa1;
    xb = xb1;
    r.finite = r.finite && xa.allFinite() && xb.allFinite();
    r.max_work_out_j = std::max(r.max_work_out_j, work);
    r.max_abs_x = std::max({r.max_abs_x, xa.cwiseAbs().maxCoeff(), xb.cwiseAbs().maxCoeff()});
    r.max_force = std::max({r.max_force, fa.norm(), fb.norm()});
    if (k >= ticks - tail) {
      r.mean_fa += fa / tail;
      r.mean_fb += fb / tail;
    }
  }
  r.final_work_j = work;
  r.kinetic_end_j = 0.5 * kMass * (va.squaredNorm() + vb.squaredNorm());
  return r;
}

// The coupling may hand out at most this much more energy than it took (J): the observer sees a
// deficit a tick late and the controller's clamps (never pull, at most max_force) may delay the
// repayment (moving_obstacles.h, DELAY); measured 11.7 mJ at 50 ms (0 at 0 and 10 ms). 15 mJ is 3%
// of the 0.52 J the two hands' springs hold at the start; the plain spring-damper hands out 4.6 J.
constexpr double kEnergyTolJ = 15e-3;
// Equal and opposite in steady contact (mean over the last 0.5 s, world frame): 1% of the ~5 N
// press.
constexpr double kForceMatchTolN = 0.05;
constexpr double kPositionBoundM = 0.3;  // "bounded": neither device leaves +-30 cm
// Settled after 6 s: kinetic energy below 1e-4 J (both speeds below 1 cm/s; the 50 ms case creeps
// at ~3 mm/s while the controller bleeds the delay's energy, then rests).
constexpr double kSettledKineticJ = 1e-4;

TEST(TwoUserObstacleTest, StablePassiveEqualAndOppositeAtZeroTenFiftyMs) {
  for (const double delay : {0.0, 0.010, 0.050}) {
    for (const bool pc : {true, false}) {
      const TwoUserResult r = SimulateTwoUsers(delay, 8.0, pc);
      std::printf(
          "two users, delay %2.0f ms, passivity control %d: max|x| %.3f m, max W_out %.4f J, "
          "final W %.4f J, max |F| %.2f N, F_a %+.3f N, F_b %+.3f N, |F_a + F_b| %.4f N, KE_end "
          "%.2e J\n",
          1e3 * delay, pc, r.max_abs_x, r.max_work_out_j, r.final_work_j, r.max_force,
          r.mean_fa.x(), r.mean_fb.x(), (r.mean_fa + r.mean_fb).norm(), r.kinetic_end_j);
      if (!pc) {
        // The peer: the plain spring-damper is active at 50 ms (what the controller is for).
        if (delay == 0.050) {
          EXPECT_GT(r.max_work_out_j, 0.1);
        }
        continue;
      }
      EXPECT_TRUE(r.finite);
      EXPECT_LE(r.max_abs_x, kPositionBoundM) << delay;
      EXPECT_LE(r.max_work_out_j, kEnergyTolJ) << delay;
      EXPECT_LE((r.mean_fa + r.mean_fb).norm(), kForceMatchTolN) << delay;
      EXPECT_GT(r.mean_fb.x(), 1.0) << delay;  // they do press on each other
      EXPECT_LT(r.kinetic_end_j, kSettledKineticJ) << delay;
      for (int ticks : {3000, 12000, 24000}) {
        const TwoUserResult q = SimulateTwoUsers(delay, 8.0, pc, ticks);
        std::printf("  ticks %d: KE %.3g W_out %.4g F %.4f %.4f\n", ticks, q.kinetic_end_j,
                    q.max_work_out_j, q.mean_fa.x(), q.mean_fb.x());
      }
    }
  }
}

}  // namespace
}  // namespace tp::haptic
