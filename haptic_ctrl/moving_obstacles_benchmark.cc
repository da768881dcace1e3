// The cost of HapticController::Step with and without moving obstacles (issue 19 part 2): the
// docking path of the simulated WAM, the same ticks run by two controllers in the same process,
// one with no obstacles (the peer: the loop as before) and one with 4 other users' boxes (one in
// contact), each Step timed with steady_clock. Prints JSON (p50, p95, p99, mean in microseconds).
//   build/bin/haptic_obstacle_benchmark [ticks]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "core/json.h"
#include "core/stats.h"
#include "haptic_ctrl/haptic_controller.h"
#include "sim/docking_scenario.h"

namespace {

using tp::haptic::CollisionModel;
using tp::haptic::HapticController;
using tp::haptic::HapticControllerConfig;
using tp::haptic::ObstacleBox;
using Vec3 = Eigen::Vector3d;
namespace sim = tp::sim;

}  // namespace

int main(int argc, char** argv) {
  const long ticks = argc > 1 ? std::atol(argv[1]) : 20000;
  const tp::haptic::WamModel nominal = tp::haptic::WamModel::FromYaml(sim::DefaultWamConfig());
  sim::SimulatedWamDevice device(nominal, sim::TrueArm());
  HapticControllerConfig cfg;
  cfg.contact_config = tp::haptic::LoadContactConfig(sim::DefaultContactConfig());
  cfg.max_pose_age = 1e9;
  cfg.null_kd = 0.3;
  const auto comp = sim::PerfectCompensation(device, nominal);
  HapticController plain(nominal, comp, cfg), with(nominal, comp, cfg);
  const tp::Rigid3d rs = sim::RobotFromStation();
  for (HapticController* c : {&plain, &with}) {
    c->SetStationPose(rs, 0.0);
    c->PublishModel(CollisionModel::FromMesh(sim::DockMesh(sim::DefaultScenePath()), "dock"), 0.0);
  }
  device.Reset(tp::haptic::SolveToolPosition(nominal, rs * sim::DockingStartInStation(),
                                             tp::haptic::WamVector(0.0, 0.6, 0.0, 1.6)));
  sim::UserHand hand(sim::UserHandConfig(), rs * sim::DockingStartInStation(),
                     sim::ToRobot(sim::DockingPathInStation(), rs));
  device.SetHand(&hand);
  const Vec3 x0 = sim::DockingStartInStation();
  const Vec3 half_lap = 0.5 * cfg.contact_config.laptop_size;
  ObstacleBox boxes[4];
  for (int i = 0; i < 4; ++i) {
    boxes[i].id = i;
    boxes[i].box.half_extents = Vec3(0.05, 0.05, 0.05);
  }
  boxes[0].box.centre = x0 - Vec3(0, half_lap.y() + 0.05 - 0.005, 0);
  boxes[1].box.centre = x0 + Vec3(0, 0, 0.5);
  boxes[2].box.centre = x0 + Vec3(0.5, 0, 0);
  boxes[3].box.centre = x0 - Vec3(0.5, 0, 0);
  std::vector<double> us_plain, us_with;
  us_plain.reserve(ticks);
  us_with.reserve(ticks);
  long obstacle_contacts = 0;
  using Clock = std::chrono::steady_clock;
  for (long k = 0; k < ticks; ++k) {
    const double t = 1e-3 * k;
    if (k % 10 == 0) {
      for (ObstacleBox& b : boxes) b.stamp = t;
      with.SetObstacles(boxes, 4);
    }
    const tp::haptic::DeviceState s{t, device.sim().q(), device.sim().qd()};
    // Alternate which runs first (cache effects fall on both alike).
    auto time = [&](HapticController& c, std::vector<double>* out) {
      const auto a = Clock::now();
      const auto& o = c.Step(s);
      const auto b = Clock::now();
      out->push_back(std::chrono::duration<double, std::micro>(b - a).count());
      return &o;
    };
    const tp::haptic::StepOutput* o = nullptr;
    if (k % 2 == 0) {
      o = time(plain, &us_plain);
      time(with, &us_with);
    } else {
      time(with, &us_with);
      o = time(plain, &us_plain);
    }
    for (int i = 0; i < with.last().obstacles.count; ++i)
      obstacle_contacts += with.last().obstacles.per_obstacle[i].in_contact;
    device.Write(o->tau);  // the plain controller drives the arm; both see the same states
    device.Advance(1e-3);
  }
  tp::Json j;
  j["benchmark"] = "haptic_controller_step_moving_obstacles";
  j["ticks"] = ticks;
  j["obstacles"] = 4;
  j["obstacle_contact_ticks"] = obstacle_contacts;
  j["step_us_no_obstacles"] = tp::ToJson(tp::Summarize(us_plain));
  j["step_us_4_obstacles"] = tp::ToJson(tp::Summarize(us_with));
  j["faults_plain"] = plain.faults();
  j["faults_with"] = with.faults();
  std::printf("%s\n", tp::DumpJson(j).c_str());
  return 0;
}
