// Zero heap allocations in the 1 kHz loop (docs/STYLE.md habit 4; Drake's LimitMalloc idea): this
// binary interposes the whole malloc family (core/malloc_counter.h: operator new, Eigen's and FCL's
// aligned allocations and plain malloc all end there) and runs 10,000 loop ticks (device read,
// HapticController::Step with contact against the dock, write, and the simulated WAM's 5 kHz
// integration) through the docking path, including a model swap and pose updates in the window. The
// model swapped in is one of pieces (CollisionModel::FromPieces: the dock mesh cut into 3 pieces,
// local_station/world_model.h), so the loop runs 5,000 ticks on each kind.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdlib>
#include <vector>

#include "core/malloc_counter.h"
#include "haptic_ctrl/haptic_controller.h"
#include "haptic_ctrl/rt_loop.h"
#include "sim/docking_scenario.h"

namespace tp::haptic {
namespace {

using sim::SimulatedWamDevice;
using sim::UserHand;
using sim::UserHandConfig;

using Vec3 = Eigen::Vector3d;

using tp::testing::g_allocations;
using tp::testing::g_count_allocations;
using CountAllocations = tp::testing::MallocCounter;

TEST(HapticAllocationTest, CounterWorks) {
  CountAllocations c;
  std::vector<int>* volatile p = new std::vector<int>(100);  // two allocations, not elided
  delete p;
  EXPECT_EQ(c.count(), 2);
  // Eigen's aligned heap storage and plain malloc are seen too (the old counter missed both).
  Eigen::MatrixXd* volatile m = new Eigen::MatrixXd(8, 8);  // the object + Eigen's storage
  delete m;
  EXPECT_EQ(c.count(), 4);
  void* volatile raw = std::malloc(16);
  std::free(raw);
  EXPECT_EQ(c.count(), 5);
}

// The dock mesh cut into `n` pieces of consecutive triangles (each with its own vertices).
std::unique_ptr<CollisionModel> PiecedDock(int n) {
  const TriangleMesh dock = sim::DockMesh(sim::DefaultScenePath());
  const int nt = static_cast<int>(dock.triangles.size());
  std::vector<std::shared_ptr<const CollisionPiece>> pieces;
  for (int k = 0; k < n; ++k) {
    TriangleMesh m;
    m.vertices = dock.vertices;
    m.triangles.assign(dock.triangles.begin() + k * nt / n,
                       dock.triangles.begin() + (k + 1) * nt / n);
    pieces.push_back(CollisionPiece::FromMesh(m, "dock piece"));
  }
  return CollisionModel::FromPieces(std::move(pieces), "pieced dock");
}

TEST(HapticAllocationTest, TenThousandStepsAllocateNothing) {
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  SimulatedWamDevice device(nominal, sim::TrueArm());
  HapticControllerConfig cfg;
  cfg.contact_config = LoadContactConfig(sim::DefaultContactConfig());
  cfg.max_pose_age = 1e9;
  cfg.null_kd = 0.3;
  HapticController controller(nominal, sim::PerfectCompensation(device, nominal), cfg);
  const Rigid3d rs = sim::RobotFromStation();
  controller.SetStationPose(rs, 0.0);
  auto dock = [] {
    return CollisionModel::FromMesh(sim::DockMesh(sim::DefaultScenePath()), "dock");
  };
  controller.PublishModel(dock(), 0.0);
  device.Reset(
      SolveToolPosition(nominal, rs * sim::DockingStartInStation(), WamVector(0.0, 0.6, 0.0, 1.6)));
  UserHand hand(UserHandConfig(), rs * sim::DockingStartInStation(),
                sim::ToRobot(sim::DockingPathInStation(), rs));
  device.SetHand(&hand);
  RtLoop loop(&controller, &device);
  long contact_ticks = 0, queries = 0;
  loop.SetObserver([&](const DeviceState&, const StepOutput& o) {
    contact_ticks += o.contact.num_constraints > 0;
    queries += o.contact.queries;
  });
  loop.RunSimulated(100);     // warm-up (first model acquisition)
  auto next = PiecedDock(3);  // built outside the window; published inside it (the producer's side)
  ASSERT_EQ(next->num_pieces(), 3);
  long count = 0;
  {
    // Diagnostics: which part allocates (the loop is read + Step + write + Advance).
    const DeviceState st{0.2, device.sim().q(), device.sim().qd()};
    long before = g_allocations;
    g_count_allocations = true;
    controller.Step(st);
    const long step_allocs = g_allocations - before;
    before = g_allocations;
    device.Advance(1e-3);
    const long advance_allocs = g_allocations - before;
    g_count_allocations = false;
    EXPECT_EQ(step_allocs, 0);
    EXPECT_EQ(advance_allocs, 0);
  }
  {
    CountAllocations c;
    loop.RunSimulated(5000, 0.1);
    g_count_allocations = false;
    controller.PublishModel(std::move(next), 5.0);  // allocates: producer side, not counted
    g_count_allocations = true;
    for (int i = 0; i < 50; ++i) controller.SetStationPose(rs, 5.0);
    loop.RunSimulated(5000, 5.1);
    count = c.count();
  }
  EXPECT_EQ(count, 0);
  EXPECT_EQ(controller.model_swaps(), 2);
  EXPECT_EQ(controller.faults(), kFaultNone) << FaultNames(controller.faults());
  EXPECT_GT(contact_ticks, 2000);  // the window covers touching, sliding and inserting
  EXPECT_GT(queries, 10000);
}

}  // namespace
}  // namespace tp::haptic
