#include "haptic_ctrl/contact.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/check.h"
#include "sim/docking_scenario.h"

namespace tp::haptic {
namespace {

using Vec3 = Eigen::Vector3d;

// A cube of side `side` centred at `c` (one voxel).
TriangleMesh Cube(const Vec3& c, double side) {
  TriangleMesh m = VoxelBoxMesh({Vec3::Zero()}, side, "cube");
  for (auto& v : m.vertices) v += c;
  return m;
}

// The quad x = 0, |y|, |z| <= h: a wall of zero thickness.
TriangleMesh Quad(double h) {
  TriangleMesh m;
  m.vertices = {Vec3(0, -h, -h), Vec3(0, h, -h), Vec3(0, h, h), Vec3(0, -h, h)};
  m.triangles = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)};
  return m;
}

// Gains: one level for everything so that known answers are simple.
ContactConfig UniformConfig(double k, double b) {
  ContactConfig c;
  c.stiffness = {0, k, k, k};
  c.damping = {0, b, b, b};
  c.laptop_size = Vec3(0.02, 0.02, 0.02);
  c.max_substep = 0.01;
  c.swap_fade_time = 0;  // forces per tick (the fade has its own test)
  // Every contact region renders K on all axes (isotropic wall).
  for (int r = 1; r < kNumRegions; ++r)
    c.table[r] = {GainLevel::kHigh, GainLevel::kHigh, GainLevel::kHigh,
                  GainLevel::kHigh, GainLevel::kHigh, GainLevel::kHigh};
  return c;
}

// The proxy stops within motion / 2^iterations of the surface (bisection) when approaching.
constexpr double kBisectionTol = 0.01 / 1024 + 1e-9;

TEST(ContactRendererTest, SpringAgainstAFaceKnownAnswer) {
  const double k = 2000, b = 0;
  const auto model = CollisionModel::FromMesh(Cube(Vec3::Zero(), 0.1), "cube");
  ContactRenderer r(UniformConfig(k, b));
  r.Reset(Vec3(0.08, 0, 0));
  // Move in 1 mm ticks until the device is 3 mm inside the +x face (surface at x = 0.06 for the
  // probe).
  ContactState s;
  for (int i = 0; i <= 23; ++i) s = r.Step(*model, Vec3(0.08 - 0.001 * i, 0, 0), Vec3::Zero());
  EXPECT_NEAR(s.proxy.x(), 0.06, kBisectionTol);
  EXPECT_NEAR(s.depth, 0.003, kBisectionTol);
  EXPECT_NEAR(s.normal.x(), 1.0, 1e-12);
  EXPECT_NEAR(s.force.x(), k * 0.003, k * kBisectionTol);
  EXPECT_NEAR(s.force.y(), 0.0, 1e-9);
  EXPECT_EQ(s.num_constraints, 1);
  // Damping: pushing in at 0.1 m/s adds b v; pulling out never makes the force pull inwards.
  ContactRenderer rd(UniformConfig(k, 50));
  rd.Reset(Vec3(0.08, 0, 0));
  for (int i = 0; i <= 23; ++i) s = rd.Step(*model, Vec3(0.08 - 0.001 * i, 0, 0), Vec3::Zero());
  s = rd.Step(*model, Vec3(0.057, 0, 0), Vec3(-0.1, 0, 0));
  EXPECT_NEAR(s.force.x(), k * 0.003 + 50 * 0.1, k * kBisectionTol);
  s = rd.Step(*model, Vec3(0.057, 0, 0),
              Vec3(1.0, 0, 0));  // 6 N spring, -50 N damper: clamped to 0
  EXPECT_EQ(s.force.x(), 0.0);
}

TEST(ContactRendererTest, ThinWallNeverPopsThrough) {
  const auto model = CollisionModel::FromMesh(Quad(0.2), "quad");
  ContactRenderer r(UniformConfig(2000, 0));
  r.Reset(Vec3(-0.05, 0, 0));
  // One jump to 5 cm behind a wall of zero thickness.
  const ContactState& s = r.Step(*model, Vec3(0.05, 0, 0), Vec3::Zero());
  EXPECT_LE(s.proxy.x(), -0.01 + 1e-9);
  EXPECT_NEAR(s.proxy.x(), -0.01, 0.01 / 1024 + 1e-9);
  EXPECT_NEAR(s.force.x(), -2000 * 0.06, 2000 * 0.01 / 1024 + 1e-6);
  // Staying behind it for many ticks keeps the proxy in front.
  for (int i = 0; i < 100; ++i) r.Step(*model, Vec3(0.05 + 1e-4 * i, 0.001 * i, 0), Vec3::Zero());
  EXPECT_LT(r.state().proxy.x(), -0.0099);
  EXPECT_NEAR(r.state().proxy.y(), 0.099, 1e-6);  // slid along the wall with the device
  // Without the proxy (naive penetration), the same device position would be free space behind it.
  BoxProbe probe(Vec3(0.02, 0.02, 0.02));
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.05, 0, 0)));
}

TEST(ContactRendererTest, SlidesAlongAFaceAndIntoACorner) {
  // Two cubes side by side make an L: floor (z < 0.05 around z = 0) and a wall at x = 0.15.
  TriangleMesh floor = Cube(Vec3(0, 0, 0), 0.1), wall = Cube(Vec3(0.1, 0, 0.1), 0.1);
  TriangleMesh both = floor;
  for (const auto& t : wall.triangles)
    both.triangles.push_back(t +
                             Eigen::Vector3i::Constant(static_cast<int>(floor.vertices.size())));
  both.vertices.insert(both.vertices.end(), wall.vertices.begin(), wall.vertices.end());
  const auto model = CollisionModel::FromMesh(both, "L");
  ContactRenderer r(UniformConfig(1000, 0));
  r.Reset(Vec3(-0.02, 0, 0.07));
  // Press down 2 mm while moving along +x: slides on the floor's top (z = 0.06 for the probe).
  for (int i = 0; i <= 20; ++i) r.Step(*model, Vec3(-0.02 + 0.002 * i, 0, 0.058), Vec3::Zero());
  EXPECT_NEAR(r.state().proxy.z(), 0.06, 2e-5);
  EXPECT_NEAR(r.state().proxy.x(), 0.02, 1e-9);
  EXPECT_NEAR(r.state().force.z(), 2.0, 0.05);
  EXPECT_EQ(r.state().num_constraints, 1);
  // Further on the wall (probe surface x = 0.04) stops it: two constraints, corner force.
  for (int i = 0; i <= 10; ++i) r.Step(*model, Vec3(0.02 + 0.0025 * i, 0, 0.058), Vec3::Zero());
  EXPECT_NEAR(r.state().proxy.x(), 0.04, 2e-5);
  EXPECT_NEAR(r.state().proxy.z(), 0.06, 2e-5);
  EXPECT_NEAR(r.state().force.x(), -1000 * 0.005, 0.05);
  EXPECT_NEAR(r.state().force.z(), 1000 * 0.002, 0.05);
}

TEST(ContactRendererTest, ModelSwappedInAroundTheProxy) {
  const auto a = CollisionModel::FromMesh(Cube(Vec3::Zero(), 0.1), "a");
  // The next model's surface moved 2 mm towards the proxy (a new scan of the same object).
  const auto b = CollisionModel::FromMesh(Cube(Vec3(0.002, 0, 0), 0.1), "b");
  ContactRenderer r(UniformConfig(1000, 0));
  r.Reset(Vec3(0.08, 0, 0));
  for (int i = 0; i <= 23; ++i) r.Step(*a, Vec3(0.08 - 0.001 * i, 0, 0), Vec3::Zero());
  EXPECT_NEAR(r.state().proxy.x(), 0.06, kBisectionTol);  // pressing 3 mm into a
  // The proxy (box edge at 0.05) overlaps b (face at 0.052): pushed out to b's surface, force K * 5
  // mm.
  const ContactState& s = r.Step(*b, Vec3(0.057, 0, 0), Vec3::Zero());
  EXPECT_FALSE(s.proxy_stuck);
  EXPECT_NEAR(s.proxy.x(), 0.062, 2e-5);
  EXPECT_NEAR(s.force.x(), 1000 * 0.005, 0.05);
  // No previous contact and the device inside too: stuck, and no force from a proxy inside a model.
  const auto c = CollisionModel::FromMesh(Cube(Vec3(0.1, 0, 0), 0.1), "c");
  ContactRenderer r2(UniformConfig(1000, 0));
  r2.Reset(Vec3(0.05, 0, 0));
  const ContactState& s2 = r2.Step(*c, Vec3(0.05, 0, 0), Vec3::Zero());
  EXPECT_TRUE(s2.proxy_stuck);
  EXPECT_EQ(s2.force.norm(), 0.0);
  // It stays stuck, with no force, while the device slides 40 mm along c's face overlapping it
  // (50 ticks; a proxy swept on from inside would take the face as a constraint and render K times
  // the proxy-device distance, up to 40 N), and is released when the device is free: the proxy
  // joins it there (c's face at x = 0.05, the probe's half side 0.01: free below 0.04).
  for (int i = 1; i <= 50; ++i) {
    const ContactState& si = r2.Step(*c, Vec3(0.05, 0.0008 * i, 0), Vec3::Zero());
    ASSERT_TRUE(si.proxy_stuck) << "tick " << i;
    ASSERT_EQ(si.force.norm(), 0.0) << "tick " << i;
  }
  const ContactState& s3 = r2.Step(*c, Vec3(0.035, 0, 0), Vec3::Zero());
  EXPECT_FALSE(s3.proxy_stuck);
  EXPECT_EQ(s3.proxy.x(), 0.035);
  EXPECT_EQ(s3.force.norm(), 0.0);
  // Then contact as usual: 3 mm into the face, K * 3 mm outwards.
  const ContactState& s4 = r2.Step(*c, Vec3(0.043, 0, 0), Vec3::Zero());
  EXPECT_FALSE(s4.proxy_stuck);
  EXPECT_NEAR(s4.proxy.x(), 0.04, kBisectionTol);
  EXPECT_NEAR(s4.force.x(), -1000 * 0.003, 1000 * kBisectionTol);
}

// The swap fade: a swap that changes the force blends from the old force to the new one, linearly
// over swap_fade_time / sample_period ticks. Known answers: pressing 3 mm into `a` (K = 1000: 3 N);
// `b` moved 2 mm towards the proxy (5 N) blends 3 -> 5 N; a model far away (the surface vanished)
// blends 3 N -> 0 with the proxy at the device at once.
TEST(ContactRendererTest, SwapFadeBlendsFromTheOldForceToTheNew) {
  const auto a = CollisionModel::FromMesh(Cube(Vec3::Zero(), 0.1), "a");
  const auto b = CollisionModel::FromMesh(Cube(Vec3(0.002, 0, 0), 0.1), "b");
  const auto far = CollisionModel::FromMesh(Cube(Vec3(5, 0, 0), 0.1), "far");
  ContactConfig cfg = UniformConfig(1000, 0);
  cfg.swap_fade_time = 0.01;  // 10 ticks at 1 kHz
  for (const CollisionModel* next : {b.get(), far.get()}) {
    ContactRenderer r(cfg);
    r.Reset(Vec3(0.08, 0, 0));
    for (int i = 0; i <= 23; ++i) r.Step(*a, Vec3(0.08 - 0.001 * i, 0, 0), Vec3::Zero());
    const double f_old = r.state().force.x();
    ASSERT_NEAR(f_old, 3.0, 0.01);
    const double f_new = next == b.get() ? 1000 * 0.005 : 0.0;
    for (int k = 0; k <= 12; ++k) {
      const ContactState& s = r.Step(*next, Vec3(0.057, 0, 0), Vec3::Zero());
      const double w = std::max(0.0, 1.0 - k / 10.0);  // weight of the old force
      EXPECT_NEAR(s.force.x(), f_new + w * (f_old - f_new), 0.05) << next << " tick " << k;
      EXPECT_EQ(s.fade_ticks_left, std::max(0, 9 - k)) << k;
    }
  }
  // A swap that changes the force by less than swap_fade_min_force is rendered at once.
  ContactRenderer r(cfg);
  r.Reset(Vec3(0.08, 0, 0));
  for (int i = 0; i <= 23; ++i) r.Step(*a, Vec3(0.08 - 0.001 * i, 0, 0), Vec3::Zero());
  const auto a2 = CollisionModel::FromMesh(Cube(Vec3(0.0002, 0, 0), 0.1), "a2");  // +0.2 N
  EXPECT_NEAR(r.Step(*a2, Vec3(0.057, 0, 0), Vec3::Zero()).force.x(), 3.2, 0.01);
  EXPECT_EQ(r.state().fade_ticks_left, 0);
}

// The fade smooths the swap's step only; what changes after the swap is rendered at once. Known
// answers, pressing 3 mm into `a` (3 N), then the swap to `b2` (its face 10 mm nearer: 13 N at the
// swap tick, rendered as the old 3 N):
//  - the device then free (moved out of reach): the new force is 0, and so is the rendered one, at
//    once (kept between the new force and the old); the unclamped step rendered 0 + w (3 - 13), a
//    phantom pull of up to -10 N (the demo's velocity_limit of 2026-12-17 was the same with +35 N);
//  - the device pressing 5 mm deeper instead (18 N): rendered 18 - 10 w, the 5 N increase in full;
//    a pure blend w 3 + (1 - w) 18 let a device sink 19 cm into a face during a demo's fade.
TEST(ContactRendererTest, SwapFadeSmoothsTheStepOnlyAndFollowsLaterChanges) {
  const auto a = CollisionModel::FromMesh(Cube(Vec3::Zero(), 0.1), "a");
  const auto b2 = CollisionModel::FromMesh(Cube(Vec3(0.010, 0, 0), 0.1), "b2");
  ContactConfig cfg = UniformConfig(1000, 0);
  cfg.swap_fade_time = 0.01;  // 10 ticks at 1 kHz
  for (const bool press : {false, true}) {
    ContactRenderer r(cfg);
    r.Reset(Vec3(0.08, 0, 0));
    for (int i = 0; i <= 23; ++i) r.Step(*a, Vec3(0.08 - 0.001 * i, 0, 0), Vec3::Zero());
    ASSERT_NEAR(r.state().force.x(), 3.0, 0.01);
    const ContactState& s0 = r.Step(*b2, Vec3(0.057, 0, 0), Vec3::Zero());
    EXPECT_NEAR(s0.force.x(), 3.0, 0.01);  // the swap tick renders the old force
    for (int k = 1; k <= 12; ++k) {
      const Vec3 x = press ? Vec3(0.052, 0, 0) : Vec3(0.20, 0, 0);
      const ContactState& s = r.Step(*b2, x, Vec3::Zero());
      const double w = std::max(0.0, 1.0 - k / 10.0);
      const double want = press ? 18.0 - 10.0 * w : 0.0;
      EXPECT_NEAR(s.force.x(), want, 0.02) << (press ? "press" : "free") << " tick " << k;
    }
  }
}

class DockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = LoadContactConfig(sim::DefaultContactConfig());
    model_ = CollisionModel::FromMesh(sim::DockMesh(sim::DefaultScenePath()), "dock");
  }
  ContactConfig config_;
  std::unique_ptr<CollisionModel> model_;
};

TEST_F(DockTest, TableTwoIsThePapers) {
  const ContactConfig def;
  for (int r = 0; r < kNumRegions; ++r)
    for (int k = 0; k < 6; ++k)
      EXPECT_EQ(config_.table[r][k], def.table[r][k]) << RegionName(static_cast<Region>(r));
  EXPECT_EQ(def.table[static_cast<int>(Region::kInside)][3], GainLevel::kLow);
  EXPECT_GE(config_.stiffness[3], 2000.0);
  // Every axis with K = H carries a damper > K_H T / 2 (the stability bound the header states).
  const PassivityReport p = EvaluatePassivity(config_);
  EXPECT_GT(config_.damping[1], p.k_t_half);
  EXPECT_EQ(model_->num_triangles(), 60);  // five boxes
}

TEST_F(DockTest, RegionsAlongTheDockingPath) {
  ContactRenderer r(config_);
  const double kh = config_.stiffness[3];
  // Front face of the top block at y = -0.10: laptop centre touches at -0.21.
  r.Reset(Vec3(0.1, -0.25, 0.86));
  ContactState s;
  for (int i = 0; i <= 43; ++i)
    s = r.Step(*model_, Vec3(0.1, -0.25 + 0.001 * i, 0.86), Vec3::Zero());
  EXPECT_EQ(s.region, Region::kFrontBack);
  EXPECT_NEAR(s.normal.y(), -1.0, 1e-12);
  EXPECT_NEAR(s.depth, 0.003, 2e-6);
  EXPECT_NEAR(s.force.y(), -kh * 0.003, kh * 2e-6);
  EXPECT_NEAR(s.k_task.x(), kh, 0);
  // Aligned with the slot, slid in: inside, no force without contact; the back at y = 0.07.
  r.Reset(Vec3(0.0, -0.25, 0.7875));
  for (int i = 0; i <= 250; ++i)
    s = r.Step(*model_, Vec3(0.0, -0.25 + 0.001 * i, 0.7875), Vec3::Zero());
  EXPECT_EQ(s.region, Region::kInside);
  EXPECT_EQ(s.num_constraints, 0);
  EXPECT_EQ(s.force.norm(), 0.0);
  s = r.Step(*model_, Vec3(0.0, 0.0, 0.7875), Vec3(0, 0.1, 0));  // drag B_x = L while sliding in
  EXPECT_NEAR(s.force.y(), -config_.damping[1] * 0.1, 1e-12);
  for (int i = 0; i <= 74; ++i) s = r.Step(*model_, Vec3(0.0, 0.001 * i, 0.7875), Vec3::Zero());
  EXPECT_EQ(s.region, Region::kInsideBottom);
  EXPECT_NEAR(s.force.y(), -kh * 0.004, kh * 2e-6);
  // Pressing up against the slot's ceiling (z = 0.805 - 0.0125 = 0.7925 for the centre).
  s = r.Step(*model_, Vec3(0.0, 0.0, 0.7945), Vec3::Zero());
  EXPECT_TRUE(s.active_regions & (1u << static_cast<int>(Region::kTopBottom)));
  EXPECT_NEAR(s.force.z(), -kh * 0.002, kh * 2e-5);
}

// A stuck proxy renders no spring force, also where a region's gains are on without a constraint
// (inside the slot: Table 2's inside row has stiffness on y and z with no surface touched). The
// demo's torque_limit of 2026-12-17 (fault_detail: proxy_stuck, proxy 111 mm from the device,
// 282 N): a model swapped in around a laptop in the slot (a received block filling the slot, as
// stereo noise at the slot floor can) leaves the proxy stuck; the device then moves 40 mm deeper
// and 4 mm up, still overlapping the block. Known answer: no force while stuck (rendering K (p - x)
// there, as before the fix, gives 0.25 N by the 40th tick here, growing with the distance: 282 N
// at 111 mm in the demo); released when the device is free again, the proxy joins it.
TEST_F(DockTest, StuckProxyInsideTheSlotRendersNoSpringForce) {
  ContactRenderer r(config_);
  r.Reset(Vec3(0.0, -0.25, 0.7875));
  ContactState s;
  for (int i = 0; i <= 230; ++i)
    s = r.Step(*model_, Vec3(0.0, -0.25 + 0.001 * i, 0.7875), Vec3::Zero());
  ASSERT_EQ(s.region, Region::kInside);
  ASSERT_EQ(s.force.norm(), 0.0);
  // The dock plus a block filling the slot from y = -0.10 to 0.16 (0.30 x 0.26 x 0.03 m).
  TriangleMesh filled = sim::DockMesh(sim::DefaultScenePath());
  TriangleMesh block = VoxelBoxMesh({Vec3::Zero()}, 1.0, "block");
  for (auto& v : block.vertices) v = Vec3(0.30 * v.x(), 0.26 * v.y() + 0.03, 0.03 * v.z() + 0.7875);
  const int base = static_cast<int>(filled.vertices.size());
  filled.vertices.insert(filled.vertices.end(), block.vertices.begin(), block.vertices.end());
  for (const Eigen::Vector3i& t : block.triangles)
    filled.triangles.push_back(t + Eigen::Vector3i::Constant(base));
  const auto swapped = CollisionModel::FromMesh(filled, "filled slot");
  s = r.Step(*swapped, Vec3(0.0, -0.02, 0.7875), Vec3::Zero());
  ASSERT_TRUE(s.proxy_stuck);
  const Vec3 stuck_at = s.proxy;
  for (int i = 1; i <= 40; ++i) {
    const Vec3 x(0.0, -0.02 + 0.001 * i, 0.7875 + 0.0001 * i);
    s = r.Step(*swapped, x, Vec3::Zero());
    ASSERT_TRUE(s.proxy_stuck) << "tick " << i;
    ASSERT_TRUE(s.active_regions & (1u << static_cast<int>(Region::kInside))) << "tick " << i;
    ASSERT_NEAR(s.force.norm(), 0.0, 1e-9)
        << "tick " << i << ", proxy " << (s.proxy - x).norm() << " m from the device";
  }
  EXPECT_EQ(r.state().proxy, stuck_at);
  // The block goes again (the next model is the dock): released, the proxy joins the device.
  s = r.Step(*model_, Vec3(0.0, 0.02, 0.7875), Vec3::Zero());
  EXPECT_FALSE(s.proxy_stuck);
  EXPECT_LT((s.proxy - Vec3(0.0, 0.02, 0.7875)).norm(), 1e-9);
}

}  // namespace
}  // namespace tp::haptic
