// Zero heap allocations in the 1 kHz loop with moving obstacles present (haptic_alloc_test.cc's
// method: this binary interposes the malloc family, core/malloc_counter.h): 5,000 docking ticks
// with 4 other users' boxes around the laptop, updated at 100 Hz (SetObstacles, the producer side,
// is allocation-free too and runs inside the counted window), one of them in contact.
#include <gtest/gtest.h>

#include <Eigen/Core>

#include "core/malloc_counter.h"
#include "haptic_ctrl/haptic_controller.h"
#include "haptic_ctrl/rt_loop.h"
#include "sim/docking_scenario.h"

namespace tp::haptic {
namespace {

using Vec3 = Eigen::Vector3d;

TEST(HapticObstacleAllocationTest, StepsWithObstaclesAllocateNothing) {
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  sim::SimulatedWamDevice device(nominal, sim::TrueArm());
  HapticControllerConfig cfg;
  cfg.contact_config = LoadContactConfig(sim::DefaultContactConfig());
  cfg.max_pose_age = 1e9;
  cfg.null_kd = 0.3;
  HapticController controller(nominal, sim::PerfectCompensation(device, nominal), cfg);
  const Rigid3d rs = sim::RobotFromStation();
  controller.SetStationPose(rs, 0.0);
  controller.PublishModel(CollisionModel::FromMesh(sim::DockMesh(sim::DefaultScenePath()), "dock"),
                          0.0);
  device.Reset(
      SolveToolPosition(nominal, rs * sim::DockingStartInStation(), WamVector(0.0, 0.6, 0.0, 1.6)));
  sim::UserHand hand(sim::UserHandConfig(), rs * sim::DockingStartInStation(),
                     sim::ToRobot(sim::DockingPathInStation(), rs));
  device.SetHand(&hand);
  RtLoop loop(&controller, &device);
  long obstacle_contact_ticks = 0;
  loop.SetObserver([&](const DeviceState&, const StepOutput& o) {
    for (int i = 0; i < o.obstacles.count; ++i)
      obstacle_contact_ticks += o.obstacles.per_obstacle[i].in_contact;
  });
  loop.RunSimulated(100);
  // Four boxes around where the laptop starts; the first overlaps its -y side by 5 mm.
  const Vec3 x0 = controller.last().contact.device;
  const Vec3 half_lap = 0.5 * cfg.contact_config.laptop_size;
  ObstacleBox boxes[4];
  for (int i = 0; i < 4; ++i) {
    boxes[i].id = i;
    boxes[i].box.half_extents = Vec3(0.05, 0.05, 0.05);
    boxes[i].velocity = Vec3(0, 0.01, 0);
  }
  boxes[0].box.centre = x0 - Vec3(0, half_lap.y() + 0.05 - 0.005, 0);
  boxes[1].box.centre = x0 + Vec3(0, 0, 0.5);
  boxes[2].box.centre = x0 + Vec3(0.5, 0, 0);
  boxes[3].box.centre = x0 - Vec3(0.5, 0, 0);
  long count = 0;
  double t = 0.1;
  {
    tp::testing::MallocCounter c;
    for (int k = 0; k < 500; ++k) {
      for (ObstacleBox& b : boxes) b.stamp = t;
      EXPECT_EQ(controller.SetObstacles(boxes, 4), 4);
      loop.RunSimulated(10, t);
      t += 0.01;
    }
    count = c.count();
  }
  EXPECT_EQ(count, 0);
  EXPECT_EQ(controller.faults(), kFaultNone) << FaultNames(controller.faults());
  EXPECT_GT(obstacle_contact_ticks, 100);
  EXPECT_EQ(controller.last().obstacles.count, 4);
}

}  // namespace
}  // namespace tp::haptic
