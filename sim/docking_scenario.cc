#include "sim/docking_scenario.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/check.h"
#include "datasets/synthetic/scene.h"

namespace tp::sim {

using haptic::FrictionParams;
using haptic::RippleTable;

using Vec3 = Eigen::Vector3d;

std::string DefaultScenePath() { return std::string(TP_SCENES_DIR) + "/docking_remote.yaml"; }
std::string DefaultContactConfig() { return std::string(TP_HAPTIC_CONFIG_DIR) + "/contact.yaml"; }
std::string DefaultWamConfig() { return std::string(TP_HAPTIC_CONFIG_DIR) + "/wam4.yaml"; }

TriangleMesh DockMesh(const std::string& scene_path, const std::string& object) {
  const Scene scene = LoadScene(scene_path);
  for (const SceneObject& o : scene.objects) {
    if (o.name != object) continue;
    const Rigid3d world_from_frame = scene.WorldFrom(o.frame, 0.0);
    TriangleMesh m;
    for (const auto& v : o.mesh.vertices) m.vertices.push_back(world_from_frame * v.cast<double>());
    m.triangles = o.mesh.triangles;
    return m;
  }
  TP_THROW(scene_path << ": no object '" << object << "'");
}

Rigid3d RobotFromStation() {
  // Rz(-90 deg): station (x, y, z) -> robot (y, -x, z). Station (0, -0.15, 0.82) (in front of the
  // slot) lands at robot (0.55, 0, -0.05).
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  return Rigid3d(R, Vec3(0.70, 0.0, -0.87));
}

SimulatedWamDeviceConfig TrueArm(unsigned seed) {
  SimulatedWamDeviceConfig c;
  c.wam.mass_rel = 0.1;
  c.wam.com_rel = 0.2;
  c.wam.seed = seed;
  c.wam.torque_noise_std = 0.005;
  c.wam.friction = {FrictionParams{0.20, 0.50, 0.05}, FrictionParams{0.15, 0.40, 0.05},
                    FrictionParams{0.08, 0.20, 0.05}, FrictionParams{0.03, 0.08, 0.05}};
  c.ripple = true;
  c.sim_dt = 2e-4;
  return c;
}

Compensation PerfectCompensation(const SimulatedWamDevice& device, const WamModel& nominal) {
  Compensation c;
  c.gravity_k = GravityParameters(device.sim().true_model().params());
  c.friction = device.sim().true_friction();
  c.ripple.j2mp = nominal.params().j2mp;
  const int n = 4096;
  for (int m = 0; m < kWamDof; ++m) {
    std::vector<double> t(n);
    for (int i = 0; i < n; ++i) t[i] = -device.ripple().MotorTorque(m, 2 * M_PI * i / n);
    c.ripple.tables[m] = RippleTable(t);
  }
  return c;
}

Vec3 DockingStartInStation() { return Vec3(0.10, -0.40, 0.86); }

std::vector<HandWaypoint> DockingPathInStation() {
  // Dock (station frame): front face y = -0.10; slot x in [-0.17, 0.17], z in [0.77, 0.805]; back
  // wall's inner face y = 0.18. Laptop half sizes 0.15, 0.11, 0.0125: contact with the front at
  // centre y = -0.21, with the back at y = 0.07; aligned with the slot at x = 0, z = 0.7875.
  return {
      {Vec3(0.10, -0.235, 0.86), 2.0, "approach"},      // free space, 2.5 cm before the face
      {Vec3(0.10, -0.195, 0.86), 1.0, "touch_front"},   // hand 1.5 cm beyond the top block's face
      {Vec3(0.00, -0.195, 0.86), 2.0, "slide_face"},    // sideways along the face, pressing
      {Vec3(0.00, -0.195, 0.7875), 2.0, "align_slot"},  // down the face until the laptop drops in
      {Vec3(0.00, 0.09, 0.7875), 3.0, "slide_in"},      // into the slot
      {Vec3(0.00, 0.09, 0.7875), 1.5, "touch_back"},    // hand 2 cm beyond the back wall
  };
}

std::vector<HandWaypoint> ToRobot(const std::vector<HandWaypoint>& in_station,
                                  const Rigid3d& robot_from_station) {
  std::vector<HandWaypoint> out = in_station;
  for (auto& w : out) w.target_in_robot = robot_from_station * w.target_in_robot;
  return out;
}

std::vector<HandWaypoint> FreeSpacePath(const Vec3& s, double scale) {
  return {
      {s + scale * Vec3(0.10, 0.15, 0.10), 2.0, "a"},
      {s + scale * Vec3(0.00, 0.30, 0.00), 2.0, "b"},
      {s + scale * Vec3(-0.05, 0.15, -0.10), 2.0, "c"},
      {s, 2.0, "d"},
  };
}

std::vector<HandWaypoint> SessionPathInRobot(const UserSessionSpec& spec, int cycles) {
  TP_THROW_UNLESS(cycles >= 1, "SessionPathInRobot: cycles must be >= 1, got " << cycles);
  TP_THROW_UNLESS(!spec.cycle_in_world.empty(), "UserSessionSpec.cycle_in_world is empty");
  std::vector<HandWaypoint> out;
  for (int k = 0; k < cycles; ++k)
    for (HandWaypoint w : spec.cycle_in_world) {
      w.target_in_robot = spec.robot_from_world * w.target_in_robot;
      if (k > 0) w.phase += "#" + std::to_string(k + 1);
      out.push_back(std::move(w));
    }
  return out;
}

std::vector<TrajectorySample> SimulateUserCycle(const UserSessionSpec& spec,
                                                const TriangleMesh& world_mesh, double sample_hz) {
  TP_THROW_UNLESS(sample_hz > 0 && sample_hz <= spec.rate_hz,
                  "SimulateUserCycle: sample_hz must be in (0, rate_hz], got " << sample_hz);
  const WamModel wam = WamModel::FromYaml(spec.wam_config);
  SimulatedWamDevice device(wam, TrueArm());
  haptic::HapticControllerConfig cfg;
  cfg.rate_hz = spec.rate_hz;
  cfg.contact_config = haptic::LoadContactConfig(spec.contact_config);
  cfg.contact_config.sample_period = 1.0 / cfg.rate_hz;
  cfg.max_pose_age = 1e9;  // static placement
  cfg.max_model_age = 0.0;
  cfg.null_kd = 0.3;
  haptic::HapticController controller(wam, PerfectCompensation(device, wam), cfg);
  controller.SetStationPose(spec.robot_from_world, 0.0);
  controller.PublishModel(haptic::CollisionModel::FromMesh(world_mesh, "SimulateUserCycle"), 0.0);
  const UserHandConfig hc = spec.Hand();
  const Vec3 start = spec.robot_from_world * spec.start_in_world;
  UserHand hand(hc, start, SessionPathInRobot(spec, 1));
  device.Reset(haptic::SolveToolPosition(wam, start, haptic::WamVector(0.0, 0.6, 0.0, 1.6)));
  device.SetHand(&hand);
  const double T = 1.0 / cfg.rate_hz;
  const long ticks = static_cast<long>(std::ceil(hand.duration() / T)) + 1;
  const double every = cfg.rate_hz / sample_hz;
  std::vector<TrajectorySample> out;
  haptic::DeviceState s;
  long next = 0;
  for (long k = 0; k <= ticks; ++k) {
    s.t = k * T;
    device.Read(&s.q, &s.qd);
    const haptic::StepOutput& o = controller.Step(s);
    if (k >= next) {
      out.push_back({s.t, o.x_in_robot});
      next = static_cast<long>(std::llround(out.size() * every));
    }
    device.Write(o.tau);
    device.Advance(T);
  }
  TP_THROW_UNLESS(controller.faults() == 0, "SimulateUserCycle: the controller latched "
                                                << haptic::FaultNames(controller.faults()));
  return out;
}

UserHandConfig UserSessionSpec::Hand() const {
  UserHandConfig hc;
  hc.max_force = max_force;
  hc.lead_slow = lead_slow;
  hc.lead_stop = lead_stop;
  hc.give_up_after = give_up_after;
  hc.wiggle_m = wiggle_m;
  return hc;
}

SessionRun SimulateUserSession(const UserSessionSpec& spec, const TriangleMesh& world_mesh,
                               const SessionSimOptions& options) {
  const double sample_hz = options.sample_hz;
  const Compensation* compensation = options.compensation;
  const std::vector<TimedMesh>& swaps = options.swaps;
  TP_THROW_UNLESS(options.run_s >= 0,
                  "SimulateUserSession: run_s must be >= 0, got " << options.run_s);
  TP_THROW_UNLESS(sample_hz > 0 && sample_hz <= spec.rate_hz,
                  "SimulateUserSession: sample_hz must be in (0, rate_hz], got " << sample_hz);
  const WamModel wam = WamModel::FromYaml(spec.wam_config);
  SimulatedWamDevice device(wam, TrueArm());
  haptic::HapticControllerConfig cfg;
  cfg.rate_hz = spec.rate_hz;
  cfg.contact_config = haptic::LoadContactConfig(spec.contact_config);
  cfg.contact_config.sample_period = 1.0 / cfg.rate_hz;
  cfg.max_pose_age = 1e9;
  cfg.max_model_age = 0.0;
  cfg.null_kd = 0.3;
  haptic::HapticController controller(
      wam, compensation ? *compensation : PerfectCompensation(device, wam), cfg);
  controller.SetStationPose(spec.robot_from_world, 0.0);
  controller.PublishModel(haptic::CollisionModel::FromMesh(world_mesh, "SimulateUserSession"), 0.0);
  for (size_t i = 1; i < swaps.size(); ++i)
    TP_THROW_UNLESS(swaps[i].t_s >= swaps[i - 1].t_s,
                    "SimulateUserSession: swaps must be in time order (swap " << i << ")");
  size_t next_swap = 0;
  const UserHandConfig hc = spec.Hand();
  const Vec3 start = spec.robot_from_world * spec.start_in_world;
  SessionRun run;
  run.path = SessionPathInRobot(spec, options.cycles);
  UserHand hand(hc, start, run.path);
  device.Reset(haptic::SolveToolPosition(wam, start, haptic::WamVector(0.0, 0.6, 0.0, 1.6)));
  device.SetHand(&hand);
  const std::vector<double> ends = hand.SegmentEnds();
  const double T = 1.0 / cfg.rate_hz;
  const long ticks =
      static_cast<long>(std::ceil((options.run_s > 0 ? options.run_s : hand.duration()) / T)) + 1;
  const double every = cfg.rate_hz / sample_hz;
  haptic::DeviceState s;
  long next = 0;
  for (long k = 0; k <= ticks; ++k) {
    s.t = k * T;
    while (next_swap < swaps.size() && swaps[next_swap].t_s <= s.t) {
      controller.PublishModel(
          haptic::CollisionModel::FromMesh(swaps[next_swap].mesh,
                                           "SimulateUserSession swap " + std::to_string(next_swap)),
          s.t);
      ++next_swap;
    }
    controller.CollectRetiredModels();
    device.Read(&s.q, &s.qd);
    const haptic::StepOutput& o = controller.Step(s);
    if (controller.faults() != 0 && run.fault_t < 0) run.fault_t = s.t;
    if (k >= next) {
      SessionSample m;
      m.t = s.t;
      m.x_in_robot = o.x_in_robot;
      m.force_in_robot = o.force_in_robot;
      m.hand_force_in_robot = device.sensor().force_in_robot;
      m.region = static_cast<int>(o.contact.region);
      m.depth = o.contact.depth;
      const double tau = hand.PathTime(s.t);
      for (size_t i = 0; i < ends.size(); ++i)
        if (tau < ends[i]) {
          m.phase = static_cast<int>(i);
          break;
        }
      run.samples.push_back(m);
      next = static_cast<long>(std::llround(run.samples.size() * every));
    }
    device.Write(o.tau);
    device.Advance(T);
  }
  run.faults = controller.faults();
  run.user = hand.path_stats();
  run.path_time_end = hand.PathTime(ticks * T);
  return run;
}

}  // namespace tp::sim
