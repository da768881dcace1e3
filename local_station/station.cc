#include "local_station/station.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <unordered_map>

#include "calib/rig.h"
#include "core/check.h"
#include "core/stats.h"
#include "datasets/dataset_io.h"
#include "datasets/frame_source.h"
#include "datasets/synthetic/scene.h"
#include "haptic_ctrl/compensation_io.h"
#include "local_station/overlay.h"
#include "local_station/overlay_live.h"
#include "local_station/registration.h"
#include "local_station/session_plan.h"
#include "local_station/voxel_mesh.h"
#include "local_station/world_model.h"
#include "sim/docking_scenario.h"
#include "transport/region_subscriber.h"

namespace tp::station {

namespace fs = std::filesystem;
using Vec3 = Eigen::Vector3d;

namespace {

// Rotation angle between two rotations, degrees.
double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

}  // namespace

void StationOptions::Check() const {
  TP_THROW_UNLESS(!site.path.empty(),
                  "StationOptions.site: no site (load one: LoadSite, local_station --site FILE)");
  dds.Check();
  scene.Check();
  TP_THROW_UNLESS(voxel_m >= 0.001 && voxel_m <= 0.1,
                  "StationOptions.voxel_m must be in [0.001, 0.1] m, got " << voxel_m);
  TP_THROW_UNLESS(min_points_per_voxel >= 1,
                  "StationOptions.min_points_per_voxel must be >= 1, got " << min_points_per_voxel);
  TP_THROW_UNLESS(haptic_seconds >= 0,
                  "StationOptions.haptic_seconds must be >= 0, got " << haptic_seconds);
  TP_THROW_UNLESS(snapshot_every >= 1,
                  "StationOptions.snapshot_every must be >= 1, got " << snapshot_every);
  const std::string head = HeadDataset();
  TP_THROW_UNLESS(head.empty() || fs::exists(fs::path(head) / "dataset.yaml"),
                  (head_dataset.empty() ? site.path + ": head_camera.dataset: "
                                        : std::string("StationOptions.head_dataset: "))
                      << head << "/dataset.yaml not found (render it: local_station --site "
                      << site.path << " --write-head-scene F.yaml; tp_synth F.yaml)");
}

std::string StationOptions::HeadDataset() const {
  if (head_dataset == "none") return "";
  if (!head_dataset.empty()) return head_dataset;
  return site.head_source == "dataset" ? site.head_dataset : "";
}

struct Station::VisionResult {
  cv::Mat image;
  RegistrationOutput reg;
  Rigid3d
      robot_from_tool;  // the arm's at the frame's time (forward kinematics on the session clock)
  bool have_tool = false;
  int64_t frame = -1;
  double session_t = 0;   // the frame's time on the session's clock (s)
  double arm_age_s = 0;   // how much older than the frame the arm pose is (s); 0 = current
  double received_s = 0;  // when the vision thread took the frame (CLOCK_MONOTONIC s)
};

double Station::Now() { return haptic::RtLoop::MonotonicSeconds(); }

namespace {
// The head camera's calibration: the site's rig file, else the head dataset's own.
PinholeCamera HeadCamera(const SiteConfig& site, const std::string& head_dir) {
  return site.head_calibration.empty() ? DatasetReader(head_dir).rig().camera(CameraId{0}).camera
                                       : ReadRig(site.head_calibration).camera(CameraId{0}).camera;
}

SceneModelOptions WithSiteWorkspace(SceneModelOptions o, const SiteConfig& site) {
  o.workspace_min = site.workspace_min;
  o.workspace_max = site.workspace_max;
  return o;
}
}  // namespace

Station::Station(const StationOptions& options)
    : options_(options), scene_(WithSiteWorkspace(options.scene, options.site)) {
  options_.Check();
  options_.scene = WithSiteWorkspace(options_.scene, options_.site);
  WorldModelOptions wo;
  wo.voxels = {options_.voxel_m, options_.min_points_per_voxel};
  world_ = std::make_unique<WorldModel>(wo);
  participant_ = std::make_unique<transport::DdsParticipant>(options_.dds);
  vision_result_ = std::make_unique<VisionResult>();
  t0_ = Now();
  if (options_.haptics) {
    const SiteConfig& site = options_.site;
    wam_ = std::make_unique<haptic::WamModel>(haptic::WamModel::FromYaml(site.wam_config));
    device_ = std::make_unique<sim::SimulatedWamDevice>(*wam_, sim::TrueArm());
    haptic::HapticControllerConfig cfg;
    cfg.rate_hz = site.rate_hz;
    cfg.contact_config = haptic::LoadContactConfig(site.contact_config);
    cfg.contact_config.sample_period = 1.0 / cfg.rate_hz;
    // The placement is the site's, static: set once (StartHaptics); the pose watchdog guards a
    // tracked placement, which a site with a fixed robot_from_world does not have. (A starved
    // refresher thread latched pose_stale under load, with nothing wrong with the placement.)
    cfg.max_pose_age = 1e9;
    cfg.max_model_age = 0.0;  // a lost node leaves the last model in use (issue 8, bad input)
    cfg.null_kd = 0.3;
    // The compensation identified on the arm (the site's file, tp_eval_haptics identify): the
    // simulator's true parameters are never read by the controller.
    controller_ = std::make_unique<haptic::HapticController>(
        *wam_, haptic::LoadCompensationYaml(site.compensation), cfg);
    const Rigid3d& rw = site.robot_from_world;
    const sim::UserSessionSpec spec = SessionSpec(site);
    double cycle_s = 0;
    for (const SiteWaypoint& w : site.user_path) cycle_s += w.seconds;
    cycle_s_ = cycle_s;
    // As many whole cycles as the run time holds (at least one): the session is never idle.
    const int cycles =
        options_.haptic_seconds > 0
            ? std::max(1, static_cast<int>(std::floor(options_.haptic_seconds / cycle_s)))
            : 1;
    std::vector<sim::HandWaypoint> path = sim::SessionPathInRobot(spec, cycles);
    if (!options_.docking_user) path = {{rw * site.user_start, 5.0, "hold"}};
    const sim::UserHandConfig hand_config = spec.Hand();
    hand_ = std::make_unique<sim::UserHand>(hand_config, rw * site.user_start, path);
    device_->Reset(haptic::SolveToolPosition(*wam_, rw * site.user_start,
                                             haptic::WamVector(0.0, 0.6, 0.0, 1.6)));
    device_->SetHand(hand_.get());
    loop_ = std::make_unique<haptic::RtLoop>(controller_.get(), device_.get());
    phase_end_ = hand_->SegmentEnds();
    run_s_ = options_.haptic_seconds > 0 ? options_.haptic_seconds : hand_->duration() + 0.5;
    trace_.resize(static_cast<size_t>((run_s_ + 1.0) * cfg.rate_hz) + 16);
    for (const auto& w : path) report_.phases.push_back(w.phase);
    report_.phase_end_s = phase_end_;
    report_.hand_duration_s = hand_->duration();
    report_.cycles = options_.docking_user ? cycles : 0;
  }
  report_.seen_touch_t.assign(std::max(1, report_.cycles), -1.0);
  report_.drawn_touch_t.assign(std::max(1, report_.cycles), -1.0);
}

Station::~Station() { Stop(); }

void Station::Event(const std::string& line) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    char b[32];
    std::snprintf(b, sizeof b, "t=%.2fs ", Now() - t0_);
    report_.node_events.push_back(b + line);
  }
  if (!options_.quiet) std::fprintf(stderr, "[%s] %s\n", options_.name.c_str(), line.c_str());
}

void Station::Start() {
  stop_ = false;
  dds_thread_ = std::thread([this] { DdsThread(); });
  builder_thread_ = std::thread([this] { BuilderThread(); });
  if (controller_) controller_->SetStationPose(options_.site.robot_from_world, Now());
  if (!options_.HeadDataset().empty()) {
    vision_thread_ = std::thread([this] { VisionThread(); });
    overlay_thread_ = std::thread([this] { OverlayThread(); });
  }
}

bool Station::WaitForModel(int min_backgrounds, double timeout_s) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    if (models_built_.load() > 0 && backgrounds_in_model_.load() >= min_backgrounds) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

void Station::StartHaptics() {
  TP_THROW_UNLESS(options_.haptics, options_.name << ": haptics are off (StationOptions.haptics)");
  TP_THROW_UNLESS(!haptics_started_.exchange(true), options_.name << ": haptics already started");
  haptic_thread_ = std::thread([this] { HapticThread(); });
}

void Station::Stop() {
  stop_ = true;
  cv_.notify_all();
  if (loop_) loop_->Stop();
  for (std::thread* t :
       {&haptic_thread_, &vision_thread_, &overlay_thread_, &builder_thread_, &dds_thread_})
    if (t->joinable()) t->join();
  if (controller_) {
    std::lock_guard<std::mutex> lock(mu_);
    report_.faults = controller_->faults();
  }
}

// ------------------------------------------------------------------------------------------ dds

void Station::DdsThread() {
  transport::SubscriberOptions so;
  so.sources = options_.sources;
  so.accept_any_source = options_.sources.empty();
  std::map<std::string, bool> was_dead;
  transport::SubscriberCallbacks cb;
  cb.on_region = [&](const acq::PointRegion& r, const transport::RegionInfo& info) {
    scene_.UpdateRegion(r, {Now(), info.latency_s, info.capture_to_take_s()});
    std::lock_guard<std::mutex> lock(mu_);
    ++report_.regions_received;
  };
  cb.on_background = [&](const acq::PointRegion& r, const transport::RegionInfo& info) {
    const UpdateVerdict v =
        scene_.UpdateBackground(r, {Now(), info.latency_s, info.capture_to_take_s()});
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++report_.backgrounds_received;
    }
    Event("background of " + r.source + ": " + std::to_string(r.num_points()) + " points, " +
          VerdictName(v));
  };
  cb.on_removed = [&](const std::string& source, uint32_t id, int64_t frame) {
    scene_.RemoveRegion(source, id, frame);
    std::lock_guard<std::mutex> lock(mu_);
    ++report_.removed_received;
  };
  cb.on_status = [&](const acq::NodeStatus& s) {
    std::lock_guard<std::mutex> lock(mu_);
    report_.node_latency_ms[s.source] = s.mean_latency_ms;
  };
  cb.on_liveliness = [&](const std::string& source, bool alive) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      report_.nodes_alive[source] = alive;
    }
    if (!alive) {
      was_dead[source] = true;
      Event("node " + source + " lost: keeping the last model (version " +
            std::to_string(scene_.version()) + ", " + std::to_string(scene_.num_regions()) +
            " regions); haptics go on");
    } else if (was_dead[source]) {
      was_dead[source] = false;
      const int dropped = scene_.DropSourceRegions(source);
      Event("node " + source + " back: reconnected, " + std::to_string(dropped) +
            " old regions dropped");
    } else {
      Event("node " + source + " alive");
    }
  };
  transport::RegionSubscriber sub(*participant_, so, cb);
  while (!stop_) sub.Poll(0.05);
  std::lock_guard<std::mutex> lock(mu_);
  report_.transport_rejected = sub.stats().rejected_total();
}

// ------------------------------------------------------------------------------------- builder

void Station::BuilderThread() {
  long swaps_known = 0;
  struct Pending {
    bool active = false;
    ArrivalInfo arrival;
  } pending;
  // The published model was swapped in when the loop's swap count moved past the count seen just
  // before publishing; its age is then the loop's swap time minus its newest region's arrival.
  auto account = [&] {
    const long swaps = swaps_seen_.load(std::memory_order_acquire);
    if (swaps != swaps_known && pending.active) {
      const double in_use = last_swap_t_.load(std::memory_order_acquire);
      std::lock_guard<std::mutex> lock(mu_);
      ++report_.models_in_use;
      report_.station_age_s.push_back(in_use - pending.arrival.received_s);
      report_.wire_latency_s.push_back(pending.arrival.wire_latency_s);
      report_.model_age_s.push_back(in_use - pending.arrival.received_s +
                                    pending.arrival.wire_latency_s);
      if (std::isfinite(pending.arrival.capture_to_take_s)) {
        report_.capture_to_take_s.push_back(pending.arrival.capture_to_take_s);
        report_.capture_to_in_use_s.push_back(pending.arrival.capture_to_take_s + in_use -
                                              pending.arrival.received_s);
      }
      pending.active = false;
    }
    swaps_known = swaps;
  };
  int64_t failures_seen = 0;
  while (!stop_) {
    if (controller_) {
      controller_->CollectRetiredModels();
      account();
    }
    // The world model rebuilds only the pieces that changed (world_model.h) and publishes a
    // snapshot for the overlay; the haptic loop gets a model of the same pieces.
    const double t_build = Now();
    // Read before the update: a lower bound of the backgrounds the update sees.
    const int scene_backgrounds = scene_.num_backgrounds();
    std::shared_ptr<const WorldSnapshot> snap;
    try {
      snap = world_->Update(scene_);
    } catch (const std::exception& e) {
      Event(std::string("world model update failed: ") + e.what());
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    if (!snap) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    const double build_s = Now() - t_build;
    const WorldModelStats ws = world_->stats();
    int points = 0, voxels = 0;
    bool background_geometry = false;
    for (const WorldPiece& p : snap->pieces) {
      points += p.num_points;
      voxels += p.num_voxels;
      background_geometry |= p.key.background && p.collision != nullptr;
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      report_.build_s.push_back(build_s);
      report_.build_failures = ws.failures;
      if (ws.failures != failures_seen) report_.last_build_failure = ws.last_failure;
      report_.pieces = static_cast<int>(snap->pieces.size());
      report_.pieces_rebuilt += static_cast<int64_t>(snap->changed.size());
      if (snap->collision) {
        ++report_.models_built;
        report_.model_triangles = snap->collision->num_triangles();
        report_.model_points = points;
        report_.model_voxels = voxels;
        last_world_ = snap;
      }
    }
    failures_seen = ws.failures;
    if (!snap->collision) continue;
    if (controller_) {
      // A model still pending (the loop has not ticked since) is replaced; its age is not counted.
      account();  // the previous model, if it went in while this one was built
      pending = {haptics_started_.load() && !haptics_done_.load(), snap->newest};
      controller_->PublishModel(world_->HapticModel(), Now());
    }
    backgrounds_in_model_ = background_geometry ? scene_backgrounds : 0;
    models_built_.fetch_add(1);
  }
}

haptic::TriangleMesh Station::LastModelMesh() const {
  std::shared_ptr<const WorldSnapshot> w;
  {
    std::lock_guard<std::mutex> lock(mu_);
    w = last_world_;
  }
  return w && w->collision ? w->collision->ConcatenatedMesh() : haptic::TriangleMesh();
}

// -------------------------------------------------------------------------------------- haptic

void Station::HapticThread() {
  // Real-time priority when the system grants it (root or CAP_SYS_NICE); otherwise the loop runs at
  // normal priority and overruns under load are counted.
  sched_param sp{};
  sp.sched_priority = 80;
  const bool rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  const double t_start = Now();
  const double run_s = run_s_;
  const size_t cap = trace_.size();
  const int nphases = static_cast<int>(phase_end_.size());
  long last_swaps = controller_->model_swaps();
  const double period = loop_->period();
  loop_->SetObserver([&, this](const haptic::DeviceState& s, const haptic::StepOutput& o) {
    const long swaps = controller_->model_swaps();
    if (swaps != last_swaps) {
      last_swaps = swaps;
      last_swap_t_.store(s.t, std::memory_order_release);
      swaps_seen_.fetch_add(1, std::memory_order_acq_rel);
    }
    const long k = trace_n_.load(std::memory_order_relaxed);
    // The simulated arm and hand advance one period per tick (RtLoop::Run calls Advance(period)),
    // so the hand's path runs on tick time; a late tick delays it rather than skipping ahead.
    const double t = static_cast<double>(k) * period;
    if (o.faults != haptic::kFaultNone && fault_tick_.load(std::memory_order_relaxed) < 0)
      fault_tick_.store(k, std::memory_order_release);
    if (static_cast<size_t>(k) < cap) {
      HapticSample& h = trace_[k];
      h.t = t;
      h.path_t = hand_ ? hand_->PathTime(t) : t;
      h.wall_t = static_cast<float>(s.t - t_start);
      h.force_in_robot = o.force_in_robot.cast<float>();
      h.hand_force_in_robot = device_->sensor().force_in_robot.cast<float>();
      h.x_in_robot = o.x_in_robot.cast<float>();
      h.depth = static_cast<float>(o.contact.depth);
      h.region = static_cast<int8_t>(o.contact.region);
      h.constraints = static_cast<uint8_t>(o.contact.num_constraints);
      int8_t ph = -1;
      for (int i = 0; i < nphases; ++i)
        if (h.path_t < phase_end_[i]) {
          ph = static_cast<int8_t>(i);
          break;
        }
      h.phase = ph;
      trace_n_.store(k + 1, std::memory_order_release);
    }
    if (t > run_s || static_cast<size_t>(k) + 1 >= cap) loop_->Stop();
  });
  const haptic::LoopStats st = loop_->Run(0, 0.0);
  // The device's simulated time started at 0 with the hand's path; the loop's clock is monotonic.
  std::lock_guard<std::mutex> lock(mu_);
  report_.haptics_ran = true;
  report_.realtime_priority = rt;
  report_.loop = st;
  report_.faults = controller_->faults();
  if (hand_) report_.user = hand_->path_stats();
  haptics_done_ = true;
}

// -------------------------------------------------------------------------------------- vision

// The arm's forward kinematics as the registration's tool pose (ToolPoseSource): robot_from_tool
// at session time t (the haptic loop's tick clock) from the loop's trace, with the held object's
// axes the world's (the 4-DOF arm has no wrist; the contact renders translation only). Waits up to
// `max_wait_s` for the loop to reach t; later than that it answers with the newest tick and
// reports the pose's age (stale) through last_age_s().
class Station::ArmToolSource : public ToolPoseSource {
 public:
  ArmToolSource(const Station* station, double max_wait_s) : st_(station), max_wait_s_(max_wait_s) {
    R_ = st_->options_.site.robot_from_world.RotationMatrix();
    offset_ = R_ * st_->options_.site.tool_from_object.translation;
    rate_ = st_->options_.site.rate_hz;
  }
  // t: the frame's time on the user's path clock; the tick is the first whose path time reaches
  // it (path time never runs backwards).
  bool RobotFromTool(int64_t /*frame*/, double t, Rigid3d* robot_from_tool) override {
    const double give_up = Now() + max_wait_s_;
    long n = st_->trace_n_.load(std::memory_order_acquire);
    auto reached = [&] { return n > 0 && st_->trace_[n - 1].path_t >= t - 0.5 / rate_; };
    while (!reached() && !st_->haptics_done_.load() && !st_->stop_.load() && Now() < give_up) {
      std::this_thread::sleep_for(std::chrono::microseconds(500));
      n = st_->trace_n_.load(std::memory_order_acquire);
    }
    if (n <= 0) return false;
    long lo = 0, hi = n - 1;  // the first k in [0, n) with path_t >= t (n - 1 if none)
    while (lo < hi) {
      const long mid = (lo + hi) / 2;
      if (st_->trace_[mid].path_t >= t - 0.5 / rate_)
        hi = mid;
      else
        lo = mid + 1;
    }
    const long k = lo;
    last_age_s_ =
        st_->haptics_done_.load() || reached() ? 0.0 : std::max(0.0, t - st_->trace_[k].path_t);
    const Eigen::Vector3d x = st_->trace_[k].x_in_robot.cast<double>();
    *robot_from_tool = Rigid3d(R_, x - offset_);
    return true;
  }
  double last_age_s() const { return last_age_s_; }

 private:
  const Station* st_;
  double max_wait_s_, rate_ = 1000;
  Eigen::Matrix3d R_;
  Eigen::Vector3d offset_;
  double last_age_s_ = 0;
};

void Station::VisionThread() {
  const SiteConfig& site = options_.site;
  const std::string head_dir = options_.HeadDataset();
  // On the session's clock, the head sequence starts with the haptic loop (frame k at k / fps s
  // of tick time): the target it shows is where the arm holds it.
  const bool sync = site.head_sync_session && controller_ && options_.docking_user;
  if (sync) {
    while (!stop_ && trace_n_.load(std::memory_order_acquire) == 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (stop_) return;
  }
  RecordedSourceOptions ro;
  // On the session's clock the frames are taken as the user's path clock reaches them (below):
  // the source itself is not paced.
  ro.pacing = options_.head_realtime && !sync ? Pacing::kRealTime : Pacing::kAsFastAsPossible;
  ro.loop = options_.head_loop;
  ro.read.depth = false;
  ro.read.masks = false;
  RecordedFrameSource source(head_dir, ro);
  const PinholeCamera camera = HeadCamera(site, head_dir);
  RegistrationOptions rops;
  rops.fiducials_from_tool = site.tool_from_fiducials.Inverse();  // the site's hand-eye
  VisualRegistration reg(camera, MakeTargetLayout(site.fiducial_centers, site.path + ": target"),
                         rops);
  PoseStream truth;  // scoring only (the dataset's ground truth, when it has it)
  try {
    truth = source.reader().ReadPoses("hmd_from_fiducials");
  } catch (const InputError&) {
  }
  // Without the session's clock (no haptics, or a free-running sequence), the dataset's recorded
  // arm poses stand in for the arm.
  std::unique_ptr<ToolPoseSource> tool_owner;
  ArmToolSource* arm = nullptr;
  if (sync) {
    auto a = std::make_unique<ArmToolSource>(this, 0.05);
    arm = a.get();
    tool_owner = std::move(a);
  } else {
    tool_owner =
        std::make_unique<PoseStreamToolSource>(source.reader().ReadPoses("robot_from_tool"));
  }
  ToolPoseSource& tool = *tool_owner;
  const double fps = source.fps();
  const int64_t seq_frames = source.reader().info().num_frames;
  int64_t loops = 0, last_index = -1;
  FrameSet fs_in;
  RegistrationOutput out;
  std::vector<double> ms;
  int64_t frames = 0, tracked = 0, posed = 0;
  // Constant-velocity prediction of cam_from_fiducials one frame ahead (what hides a frame of
  // latency), scored against the next frame's ground truth.
  struct Last {
    bool valid = false;
    int64_t frame = -1;
    Rigid3d pose;
  } p1, p2;
  std::vector<double> e_stale_mm, e_pred_mm, e_stale_deg, e_pred_deg;
  haptic::BoxProbe seen_probe(site.object_size);
  const Rigid3d world_from_robot = site.robot_from_world.Inverse();
  int report_cycles = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    report_cycles = report_.cycles;
  }
  const double t_begin = Now();
  int64_t last_global = -1, dropped = 0, dropped_now = 0;
  while (!stop_) {
    if (sync) {
      // A live head camera on the user's clock: the newest frame at the path time the haptic loop
      // has reached (frame g at g / fps s; the one-cycle sequence repeats with the cycles). A user
      // standing still waiting for the laptop shows no new frame; frames the loop was too slow
      // for are dropped (counted), as a camera's are.
      const long n = trace_n_.load(std::memory_order_acquire);
      const int64_t g =
          n > 0 ? static_cast<int64_t>(std::floor(trace_[n - 1].path_t * fps + 1e-9)) : 0;
      if (g <= last_global) {
        if (haptics_done_.load()) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        continue;
      }
      dropped_now = last_global >= 0 ? g - last_global - 1 : 0;
      dropped += dropped_now;
      last_global = g;
      loops = g / seq_frames;
      source.Seek(g % seq_frames);
    }
    if (!source.Next(&fs_in)) break;
    const Frame& f = fs_in.frames[0];
    if (!sync && f.frame_index < last_index) ++loops;
    last_index = f.frame_index;
    // The frame's time on the session's clock (the user's path clock).
    const double session_t =
        sync ? (static_cast<double>(loops * seq_frames + f.frame_index)) / fps : f.timestamp_s;
    const double t0 = Now();
    reg.Process(f.image, f.frame_index, session_t, &tool, &out);
    ms.push_back((Now() - t0) * 1e3);
    ++frames;
    if (out.target != TargetState::kLost) ++tracked;
    if (out.pose_valid) ++posed;
    // Score the prediction made at the previous frame for this one.
    if (out.pose_valid && p1.valid && p2.valid && p1.frame == f.frame_index - 1 &&
        p2.frame == f.frame_index - 2 && f.frame_index < static_cast<int64_t>(truth.poses.size())) {
      const Rigid3d& gt = truth.poses[f.frame_index].pose;
      const Eigen::Matrix3d R1 = p1.pose.RotationMatrix(), R2 = p2.pose.RotationMatrix();
      const Eigen::Matrix3d Rp = R1 * (R2.transpose() * R1);
      const Vec3 tp = 2 * p1.pose.translation - p2.pose.translation;
      e_stale_mm.push_back((p1.pose.translation - gt.translation).norm() * 1e3);
      e_pred_mm.push_back((tp - gt.translation).norm() * 1e3);
      e_stale_deg.push_back(AngleDeg(R1, gt.RotationMatrix()));
      e_pred_deg.push_back(AngleDeg(Rp, gt.RotationMatrix()));
    }
    if (out.pose_valid) {
      p2 = p1;
      p1 = {true, f.frame_index, out.cam_from_fiducials};
    } else {
      p1.valid = p2.valid = false;
    }
    Rigid3d robot_from_tool;
    const bool have_tool = tool.RobotFromTool(f.frame_index, session_t, &robot_from_tool);
    const double arm_age_s = arm ? arm->last_age_s() : 0.0;
    // Seen contact (StationReport::seen_touch_t) at every frame the camera delivered since the
    // last one taken (those dropped too: the registration is checked, not the vision loop's
    // rate): the laptop where the overlay draws it (the arm's pose of that frame), against the
    // model it draws (the newest snapshot).
    int seen_cycle = -1;
    double seen_t = -1;
    if (have_tool && sync && cycle_s_ > 0) {
      const std::shared_ptr<const WorldSnapshot> w = world_->snapshot();
      for (int64_t h = std::max<int64_t>(0, last_global - dropped_now);
           h <= last_global && w && w->collision; ++h) {
        const double th = static_cast<double>(h) / fps;
        Rigid3d rt = robot_from_tool;
        if (h != last_global && !tool.RobotFromTool(h % seq_frames, th, &rt)) continue;
        const Vec3 centre = world_from_robot * (rt * site.tool_from_object.translation);
        if (seen_probe.Collides(*w->collision, centre)) {
          seen_cycle = std::min(std::max(1, report_cycles) - 1, static_cast<int>(th / cycle_s_));
          seen_t = th;
          break;
        }
      }
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (seen_cycle >= 0 && report_.seen_touch_t[seen_cycle] < 0)
        report_.seen_touch_t[seen_cycle] = seen_t;
      vision_result_->image = f.image.clone();
      vision_result_->reg = out;
      vision_result_->frame = f.frame_index;
      vision_result_->have_tool = have_tool;
      vision_result_->robot_from_tool = robot_from_tool;
      vision_result_->session_t = session_t;
      vision_result_->received_s = t0;
      vision_result_->arm_age_s = arm_age_s;
      ++vision_seq_;
      report_.vision_frames = frames;
      report_.vision_dropped = dropped;
      report_.vision_tracked = tracked;
      report_.vision_posed = posed;
      report_.vision_skipped = source.stats().skipped;
      report_.vision_last_skip = source.stats().last_error;
      report_.vision_seconds = Now() - t_begin;
    }
    cv_.notify_all();
  }
  std::lock_guard<std::mutex> lock(mu_);
  report_.vision_ms_mean = Mean(ms);
  report_.vision_ms = ms;
  report_.vision_ms_p95 = Percentile(ms, 0.95);
  report_.pred_err_stale_mm = e_stale_mm;
  report_.pred_err_pred_mm = e_pred_mm;
  report_.pred_err_stale_deg = e_stale_deg;
  report_.pred_err_pred_deg = e_pred_deg;
  report_.vision_skipped = source.stats().skipped;
  report_.vision_last_skip = source.stats().last_error;
}

// -------------------------------------------------------------------------------------- overlay

void Station::OverlayThread() {
  const SiteConfig& site = options_.site;
  const std::string head_dir = options_.HeadDataset();
  const PinholeCamera camera = HeadCamera(site, head_dir);
  OverlayOptions oo;
  oo.robot_from_world = site.robot_from_world;  // the one placement (the haptics' too)
  oo.laptop_size = site.object_size;
  oo.fiducials_from_laptop = site.FiducialsFromObject();
  oo.eye_offset_m = site.eye_offset_m;
  // The robot's last link, to hide: the site's cylinder along the tool's -z.
  SceneObject link;
  link.name = "robot_link";
  link.id = 11;
  link.frame = "tool";
  link.mesh.Append(
      MakeCylinder(site.robot_hide_radius, site.robot_hide_length, 24),
      Rigid3d(Eigen::Quaterniond::Identity(), Vec3(0, 0, -site.robot_hide_length / 2)));
  // The live path (overlay_live.h): the world model's pieces in their received colours, one
  // Embree geometry each, on this thread only.
  LiveOverlay overlay(camera, {link}, oo);
  const Rigid3d tool_from_fiducials = site.tool_from_fiducials;
  // Seen contact: the drawn laptop box against the drawn model (the snapshot's collision model:
  // the same pieces the haptic loop touches), at the arm's pose of the frame.
  haptic::BoxProbe probe(site.object_size);
  const Rigid3d world_from_robot = site.robot_from_world.Inverse();
  const int max_cycles = std::max(1, report_.cycles);
  const double head_fps = DatasetReader(head_dir).info().fps;
  {
    std::lock_guard<std::mutex> lock(mu_);
    report_.head_fps = head_fps;
  }
  // The overlay's pieces: world-model piece key -> (overlay key, the scene version drawn).
  std::map<PieceKey, std::pair<uint64_t, uint64_t>> drawn;
  uint64_t next_key = 1, world_v = 0, seq = 0;
  std::shared_ptr<const WorldSnapshot> world;
  cv::VideoWriter video;
  std::string video_name;
  if (!options_.out_dir.empty()) fs::create_directories(options_.out_dir);
  OverlayFrame of;
  LiveOverlayStats ls;
  VisionResult vr;
  int64_t n = 0, rebuilds = 0, stale = 0, piece_errors = 0, model_pixels = 0;
  bool contact_saved = false;
  const int video_every = std::max(1, static_cast<int>(std::lround(head_fps / 20.0)));
  const double t_begin = Now();
  while (!stop_) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(50),
                   [&] { return stop_ || vision_seq_ != seq; });
      if (stop_) break;
      if (vision_seq_ == seq) continue;
      seq = vision_seq_;
      vr.image = vision_result_->image;  // the vision thread replaces (not writes into) the Mat
      vr.reg = vision_result_->reg;
      vr.robot_from_tool = vision_result_->robot_from_tool;
      vr.have_tool = vision_result_->have_tool;
      vr.frame = vision_result_->frame;
      vr.session_t = vision_result_->session_t;
      vr.arm_age_s = vision_result_->arm_age_s;
      vr.received_s = vision_result_->received_s;
    }
    // The newest world snapshot, reconciled piece by piece (only changed pieces are rebuilt).
    if (std::shared_ptr<const WorldSnapshot> w = world_->snapshot(); w && w->version != world_v) {
      world_v = w->version;
      world = w;
      std::map<PieceKey, bool> present;
      for (const WorldPiece& p : w->pieces) {
        present[p.key] = true;
        auto it = drawn.find(p.key);
        if (!p.colored) {
          if (it != drawn.end()) {
            overlay.RemovePiece(it->second.first);
            drawn.erase(it);
          }
          continue;
        }
        if (it != drawn.end() && it->second.second == p.scene_version) continue;
        const uint64_t key = it != drawn.end() ? it->second.first : next_key++;
        try {
          overlay.SetPiece(key, *p.colored);
          drawn[p.key] = {key, p.scene_version};
          ++rebuilds;
        } catch (const InputError& e) {
          ++piece_errors;  // the overlay keeps what it had for the piece
        }
      }
      for (auto it = drawn.begin(); it != drawn.end();)
        if (!present.count(it->first)) {
          overlay.RemovePiece(it->second.first);
          it = drawn.erase(it);
        } else {
          ++it;
        }
    }
    if (!world || !vr.reg.has_robot || !vr.have_tool) continue;
    const double t0 = Now();
    // The laptop drawn where the arm holds it (forward kinematics at the frame's time: the laptop
    // felt), not where the fiducials were seen. Ages: the head pose is the frame's; the arm pose
    // is the frame's too, older by what the loop lagged.
    const Rigid3d cam_from_laptop_fiducials =
        vr.reg.cam_from_robot * vr.robot_from_tool * tool_from_fiducials;
    PoseAges ages;
    ages.head_s = std::max(0.0, t0 - vr.received_s);
    ages.arm_s = ages.head_s + vr.arm_age_s;
    overlay.Render(vr.image, vr.reg.cam_from_robot, cam_from_laptop_fiducials, vr.robot_from_tool,
                   ages, &of, &ls);
    const double frame_ms = (Now() - t0) * 1e3;
    ++n;
    stale += of.stale;
    model_pixels += cv::countNonZero(of.left_ids == LiveOverlay::kRemoteModelId);
    bool touch_first = false;
    if (world->collision && cycle_s_ > 0) {
      const Vec3 centre =
          world_from_robot * (vr.robot_from_tool * site.tool_from_object.translation);
      const int c = std::min(max_cycles - 1, static_cast<int>(vr.session_t / cycle_s_));
      if (c >= 0 && probe.Collides(*world->collision, centre)) {
        std::lock_guard<std::mutex> lock(mu_);
        if (report_.drawn_touch_t[c] < 0) {
          report_.drawn_touch_t[c] = vr.session_t;
          touch_first = c == 0;
        }
      }
    }
    if (!options_.out_dir.empty()) {
      if (!video.isOpened()) {
        video_name = options_.name + "_overlay.avi";
        video.open((fs::path(options_.out_dir) / video_name).string(),
                   cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), head_fps / video_every,
                   of.side_by_side.size());
      }
      if (video.isOpened() && n % video_every == 0) video.write(of.side_by_side);
      if (n % options_.snapshot_every == 1 || (touch_first && !contact_saved)) {
        const std::string name =
            touch_first && !contact_saved
                ? options_.name + "_contact_seen.png"
                : options_.name + "_overlay_" + std::to_string(vr.frame) + ".png";
        cv::imwrite((fs::path(options_.out_dir) / name).string(), of.side_by_side);
        std::lock_guard<std::mutex> lock(mu_);
        if (touch_first && !contact_saved) {
          report_.contact_snapshot = name;
          contact_saved = true;
        } else {
          report_.snapshots.push_back(name);
        }
      }
    }
    std::lock_guard<std::mutex> lock(mu_);
    report_.overlay_frames = n;
    report_.overlay_rebuilds = rebuilds;
    report_.overlay_stale = stale;
    report_.overlay_piece_errors = piece_errors;
    report_.overlay_model_pixels = model_pixels;
    report_.overlay_pieces = static_cast<int>(overlay.num_pieces());
    report_.overlay_triangles = overlay.num_triangles();
    report_.overlay_seconds = Now() - t_begin;
    report_.overlay_ms.push_back(frame_ms);
    report_.overlay_ms_mean += (frame_ms - report_.overlay_ms_mean) / n;  // running mean
    report_.video = video_name;
  }
}

// -------------------------------------------------------------------------------------- report

StationReport Station::Report() const {
  StationReport r;
  {
    std::lock_guard<std::mutex> lock(mu_);
    r = report_;
  }
  const SceneModelStats s = scene_.stats();
  r.model_rejected = s.rejected_total();
  for (int i = 1; i < kNumVerdicts; ++i)
    r.model_rejected_by_reason[VerdictName(static_cast<UpdateVerdict>(i))] = s.rejected[i];
  if (controller_) {
    r.faults = controller_->faults();
    r.models_swapped = controller_->model_swaps();
  }
  if (r.haptics_ran) {
    const long n = trace_n_.load(std::memory_order_acquire);
    const size_t np = r.phases.size();
    r.phase_max_force_n.assign(np, 0.0);
    r.phase_contact_ticks.assign(np, 0);
    r.phase_region_ticks.assign(np, std::array<int, haptic::kNumRegions>{});
    if (n > 0)
      r.final_x_in_station =
          options_.site.robot_from_world.Inverse() * trace_[n - 1].x_in_robot.cast<double>();
    const Rigid3d world_from_robot = options_.site.robot_from_world.Inverse();
    const int axis = options_.site.docked_axis;
    r.phase_end_x_in_world.assign(np, Eigen::Vector3d::Zero());
    // The residual free-space force: what the user's hand applies (the handle's force sensor) on
    // the ticks without contact force, with the identified compensation in use: the arm's
    // inertia plus what the compensation misses (sim/free_space_residual.h measures the parts).
    r.free_space_hand_force_n.clear();
    for (long k = 0; k < n; ++k)
      if (trace_[k].force_in_robot.norm() == 0.0f)
        r.free_space_hand_force_n.push_back(trace_[k].hand_force_in_robot.norm());
    r.felt_touch_t.assign(std::max(1, r.cycles), -1.0);
    r.cycle_max_coord.assign(r.cycles, -std::numeric_limits<double>::infinity());
    r.cycle_max_x.assign(r.cycles, Eigen::Vector3d::Zero());
    r.cycle_complete.assign(r.cycles, false);
    // Cycles on the user's path clock (a user who stood still did not start the next cycle).
    const double t_last = n > 0 ? trace_[n - 1].path_t : 0.0;
    for (int c = 0; c < r.cycles; ++c) r.cycle_complete[c] = t_last >= (c + 1) * cycle_s_ - 1e-3;
    const long fault_tick = fault_tick_.load(std::memory_order_acquire);
    r.fault_t = fault_tick >= 0 ? fault_tick / options_.site.rate_hz : -1.0;
    for (long k = 0; k < n; ++k) {
      const HapticSample& h = trace_[k];
      if (r.cycles > 0 && cycle_s_ > 0) {
        const int c = std::min(r.cycles - 1, static_cast<int>(h.path_t / cycle_s_));
        // Felt on the path clock, as the head-camera sequence (and so the seen contact) runs.
        if (r.felt_touch_t[c] < 0 && h.force_in_robot.norm() > 0.5) r.felt_touch_t[c] = h.path_t;
        const Eigen::Vector3d xw = world_from_robot * h.x_in_robot.cast<double>();
        if (xw[axis] > r.cycle_max_coord[c]) {
          r.cycle_max_coord[c] = xw[axis];
          r.cycle_max_x[c] = xw;
        }
      }
      if (h.phase < 0) continue;
      r.phase_end_x_in_world[h.phase] = world_from_robot * h.x_in_robot.cast<double>();
      ++r.phase_region_ticks[h.phase][h.region];
      const double f = h.force_in_robot.norm();
      r.phase_max_force_n[h.phase] = std::max(r.phase_max_force_n[h.phase], f);
      if (f > 0.5) ++r.phase_contact_ticks[h.phase];
    }
  }
  return r;
}

void Station::WriteHapticCsv(const std::string& path, int every) const {
  std::ofstream f(path);
  TP_THROW_UNLESS(f.good(), path << ": cannot write");
  f << "t,wall_t,fx,fy,fz,f,x_station,y_station,z_station,depth,region,phase,path_t\n";
  const Rigid3d station_from_robot = options_.site.robot_from_world.Inverse();
  f.precision(6);
  f << std::fixed;
  const long n = trace_n_.load(std::memory_order_acquire);
  for (long k = 0; k < n; k += std::max(1, every)) {
    const HapticSample& h = trace_[k];
    f << h.t << "," << h.wall_t << "," << h.force_in_robot.x() << "," << h.force_in_robot.y() << ","
      << h.force_in_robot.z() << "," << h.force_in_robot.norm() << ",";
    const Vec3 x = station_from_robot * h.x_in_robot.cast<double>();
    f << x.x() << "," << x.y() << "," << x.z() << "," << h.depth << ","
      << haptic::RegionName(static_cast<haptic::Region>(h.region)) << ","
      << (h.phase >= 0 && h.phase < static_cast<int>(report_.phases.size())
              ? report_.phases[h.phase]
              : "end")
      << "," << h.path_t << "\n";
  }
  TP_THROW_UNLESS(f.good(), path << ": write failed");
}

void Station::WriteModel(const std::string& ply_path, const std::string& obj_path) const {
  SceneSnapshot snap;
  if (!ply_path.empty() && scene_.SnapshotIfNewer(0, &snap)) {
    std::vector<Eigen::Vector3f> p;
    for (const Vec3& q : snap.points) p.push_back(q.cast<float>());
    acq::WritePly(ply_path, p, snap.colors);
  }
  if (!obj_path.empty()) {
    const haptic::TriangleMesh m = LastModelMesh();
    std::ofstream f(obj_path);
    TP_THROW_UNLESS(f.good(), obj_path << ": cannot write");
    for (const Vec3& v : m.vertices) f << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
    for (const Eigen::Vector3i& t : m.triangles)
      f << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
    TP_THROW_UNLESS(f.good(), obj_path << ": write failed");
  }
}

Json Station::ReportJson() const {
  const StationReport r = Report();
  auto dist = [](const std::vector<double>& v, double scale) {
    return ToJson(Summarize(v), scale);
  };
  auto list = [](const std::vector<double>& v, double scale) {
    Json a = Json::array();
    for (double x : v) a.push_back(x * scale);
    return a;
  };
  Json j;
  j["name"] = options_.name;
  Json& scene = j["scene"];
  scene["regions_received"] = r.regions_received;
  scene["backgrounds_received"] = r.backgrounds_received;
  scene["removed_received"] = r.removed_received;
  scene["transport_rejected"] = r.transport_rejected;
  scene["model_rejected"] = r.model_rejected;
  scene["model_rejected_by_reason"] = Json::object();
  for (const auto& [k, v] : r.model_rejected_by_reason) scene["model_rejected_by_reason"][k] = v;
  scene["nodes_alive"] = Json::object();
  for (const auto& [k, v] : r.nodes_alive) scene["nodes_alive"][k] = v;
  scene["node_capture_to_emit_ms"] = Json::object();
  for (const auto& [k, v] : r.node_latency_ms) scene["node_capture_to_emit_ms"][k] = v;
  scene["events"] = r.node_events;

  Json& model = j["model"];
  model["built"] = r.models_built;
  model["in_use"] = r.models_in_use;
  model["swapped_in"] = r.models_swapped;
  model["build_failures"] = r.build_failures;
  model["last_build_failure"] = r.last_build_failure;
  model["pieces"] = r.pieces;
  model["pieces_rebuilt"] = r.pieces_rebuilt;
  model["triangles"] = r.model_triangles;
  model["points"] = r.model_points;
  model["voxels"] = r.model_voxels;
  model["voxel_m"] = options_.voxel_m;
  model["min_points_per_voxel"] = options_.min_points_per_voxel;
  model["build_ms"] = dist(r.build_s, 1e3);
  model["age_ms"] = dist(r.model_age_s, 1e3);
  model["station_age_ms"] = dist(r.station_age_s, 1e3);
  model["wire_latency_ms"] = dist(r.wire_latency_s, 1e3);
  // The model age from capture, in its parts (issue 14 part 5): capture (the node's wall-clock
  // stamp) -> take at this station -> collision model in use in the haptic loop. Per model swapped
  // in, for its newest region; regions without a capture stamp are left out of the capture parts.
  model["capture_to_in_use_ms"] = dist(r.capture_to_in_use_s, 1e3);
  model["capture_to_take_ms"] = dist(r.capture_to_take_s, 1e3);
  model["receive_to_in_use_ms"] = dist(r.station_age_s, 1e3);
  model["age_ms_samples"] = list(r.model_age_s, 1e3);
  model["build_ms_samples"] = list(r.build_s, 1e3);

  Json& haptics = j["haptics"];
  haptics["ran"] = r.haptics_ran;
  haptics["ticks"] = r.loop.ticks;
  haptics["overruns"] = r.loop.overruns;
  haptics["realtime_priority"] = r.realtime_priority;
  haptics["period_mean_us"] = r.loop.period.mean * 1e6;
  haptics["period_max_us"] = r.loop.period.n ? r.loop.period.max * 1e6 : 0.0;
  haptics["compute_mean_us"] = r.loop.compute.mean * 1e6;
  haptics["compute_max_us"] = r.loop.compute.n ? r.loop.compute.max * 1e6 : 0.0;
  haptics["faults"] = haptic::FaultNames(r.faults);
  haptics["compensation"] = options_.site.compensation;
  haptics["free_space_hand_force_n"] = dist(r.free_space_hand_force_n, 1.0);
  Json phases = Json::array();
  for (size_t i = 0; i < r.phases.size(); ++i) {
    Json ph;
    ph["name"] = r.phases[i];
    ph["end_s"] = r.phase_end_s[i];
    if (i < r.phase_max_force_n.size()) {
      ph["max_force_n"] = r.phase_max_force_n[i];
      const Eigen::Vector3d& e = r.phase_end_x_in_world[i];
      ph["end_laptop_in_world"] = {e.x(), e.y(), e.z()};
      ph["contact_ticks"] = r.phase_contact_ticks[i];
      Json& ticks = ph["region_ticks"];
      for (int g = 0; g < haptic::kNumRegions; ++g)
        ticks[haptic::RegionName(static_cast<haptic::Region>(g))] = r.phase_region_ticks[i][g];
    }
    phases.push_back(std::move(ph));
  }
  haptics["phases"] = std::move(phases);
  haptics["final_laptop_in_station"] = {r.final_x_in_station.x(), r.final_x_in_station.y(),
                                        r.final_x_in_station.z()};
  if (options_.docking_user && r.haptics_ran) {
    // Per cycle: docked when the laptop's centre got past the site's threshold along its axis
    // (docking_site.yaml: past the slot's entrance half); else the user stopped short, and where.
    const char* axes = "xyz";
    Json cycles = Json::array();
    int docked = 0;
    // The cycle of the first faulted tick (on the path clock), and the phase at a path time.
    const long fault_tick = fault_tick_.load(std::memory_order_acquire);
    const int fault_cycle =
        fault_tick >= 0 && fault_tick < trace_n_.load() && cycle_s_ > 0
            ? std::min(r.cycles - 1, static_cast<int>(trace_[fault_tick].path_t / cycle_s_))
            : -1;
    auto PhaseAt = [&](double path_t) -> std::string {
      for (size_t i = 0; i < r.phase_end_s.size() && i < r.phases.size(); ++i)
        if (path_t < r.phase_end_s[i]) return r.phases[i];
      return "end";
    };
    const int gave_up_cycle =
        r.user.gave_up && cycle_s_ > 0 ? static_cast<int>(r.user.gave_up_path_t / cycle_s_) : -1;
    for (int c = 0; c < r.cycles; ++c) {
      const Eigen::Vector3d& x = r.cycle_max_x[c];
      std::ostringstream why;
      if (c == fault_cycle) {
        why << "fault: " << haptic::FaultNames(r.faults) << " latched at t = " << r.fault_t
            << " s; the arm stopped there";
      } else if (c == gave_up_cycle) {
        why << "gave up: the laptop stood still for " << r.user.longest_stall_s << " s (path time "
            << r.user.gave_up_path_t << " s, phase " << PhaseAt(r.user.gave_up_path_t)
            << "); the user let go";
      } else if (!r.cycle_complete[c]) {
        why << "incomplete: the session ended before the cycle did";
      } else if (r.cycle_max_coord[c] > options_.site.docked_above) {
        why << "docked";
        ++docked;
      } else {
        why << "blocked: the laptop got no further than world (" << x.x() << ", " << x.y() << ", "
            << x.z() << ") m (" << axes[options_.site.docked_axis]
            << " <= " << options_.site.docked_above << "); the user pushed up to "
            << options_.site.user_max_force << " N and stopped there";
      }
      cycles.push_back(
          {{"cycle", c + 1},
           {"max_coordinate_m",
            std::isfinite(r.cycle_max_coord[c]) ? Json(r.cycle_max_coord[c]) : Json(nullptr)},
           {"outcome", why.str()}});
    }
    haptics["cycles"] = std::move(cycles);
    haptics["docked_cycles"] = docked;
    std::ostringstream outcome;
    int complete = 0;
    for (int c = 0; c < r.cycles; ++c) complete += r.cycle_complete[c];
    if (complete == 0)
      outcome << "incomplete: no docking cycle ran to its end";
    else if (docked == complete)
      outcome << "docked";
    else
      outcome << "not docked in " << (complete - docked) << " of " << complete
              << " cycles (haptics.cycles says why)";
    if (r.faults != haptic::kFaultNone)
      outcome << "; fault " << haptic::FaultNames(r.faults) << " at t = " << r.fault_t << " s";
    else if (r.user.gave_up)
      outcome << "; the user gave up in cycle " << gave_up_cycle + 1;
    haptics["docking_outcome"] = outcome.str();
    Json& user = haptics["user"];
    user["waits_for_tool"] = std::isfinite(options_.site.user_lead_stop);
    user["stalls"] = r.user.stalls;
    user["stalled_s"] = r.user.stalled_s;
    user["longest_stall_s"] = r.user.longest_stall_s;
    user["first_stall_path_t"] =
        r.user.first_stall_path_t >= 0 ? Json(r.user.first_stall_path_t) : Json(nullptr);
    user["gave_up"] = r.user.gave_up;
    user["gave_up_path_t"] = r.user.gave_up ? Json(r.user.gave_up_path_t) : Json(nullptr);
    haptics["fault_t"] = r.fault_t >= 0 ? Json(r.fault_t) : Json(nullptr);
  }

  Json& vision = j["vision"];
  vision["frames"] = r.vision_frames;
  vision["skipped"] = r.vision_skipped;
  vision["dropped"] = r.vision_dropped;
  vision["last_skip"] = r.vision_last_skip;
  vision["tracked"] = r.vision_tracked;
  vision["posed"] = r.vision_posed;
  vision["hz"] = r.vision_seconds > 0 ? r.vision_frames / r.vision_seconds : 0.0;
  vision["ms_mean"] = r.vision_ms_mean;
  vision["ms_p95"] = r.vision_ms_p95;
  vision["ms_samples"] = list(r.vision_ms, 1);
  Json& prediction = vision["prediction"];
  prediction["stale_mm"] = dist(r.pred_err_stale_mm, 1);
  prediction["predicted_mm"] = dist(r.pred_err_pred_mm, 1);
  prediction["stale_deg"] = dist(r.pred_err_stale_deg, 1);
  prediction["predicted_deg"] = dist(r.pred_err_pred_deg, 1);

  Json& overlay = j["overlay"];
  overlay["frames"] = r.overlay_frames;
  overlay["hz"] = r.overlay_seconds > 0 ? r.overlay_frames / r.overlay_seconds : 0.0;
  overlay["ms_mean"] = r.overlay_ms_mean;
  overlay["model_rebuilds"] = r.overlay_rebuilds;
  overlay["stale_frames"] = r.overlay_stale;
  overlay["piece_errors"] = r.overlay_piece_errors;
  overlay["pieces"] = r.overlay_pieces;
  overlay["triangles"] = r.overlay_triangles;
  overlay["model_pixels_mean"] =
      r.overlay_frames > 0 ? static_cast<double>(r.overlay_model_pixels) / r.overlay_frames : 0.0;
  overlay["ms"] = dist(r.overlay_ms, 1.0);
  overlay["contact_snapshot"] = r.contact_snapshot;
  // Seen and felt: per cycle, the first contact force and the first overlay frame showing the
  // laptop touching the model, in head-camera frames of the session clock (frame = floor(t fps)).
  {
    Json cycles = Json::array();
    Json worst = nullptr;
    const size_t nc = std::min(r.seen_touch_t.size(), r.felt_touch_t.size());
    auto gap = [&](double later, double felt) -> Json {
      if (felt < 0 || later < 0 || r.head_fps <= 0) return nullptr;
      return static_cast<long>(std::floor(later * r.head_fps + 1e-9)) -
             static_cast<long>(std::floor(felt * r.head_fps + 1e-9));
    };
    for (size_t c = 0; c < nc; ++c) {
      Json e;
      e["cycle"] = static_cast<int>(c) + 1;
      const double felt = r.felt_touch_t[c], seen = r.seen_touch_t[c];
      const double drawn = c < r.drawn_touch_t.size() ? r.drawn_touch_t[c] : -1.0;
      e["felt_t"] = felt >= 0 ? Json(felt) : Json(nullptr);
      e["seen_t"] = seen >= 0 ? Json(seen) : Json(nullptr);
      e["drawn_t"] = drawn >= 0 ? Json(drawn) : Json(nullptr);
      e["gap_frames"] = gap(seen, felt);
      e["drawn_gap_frames"] = gap(drawn, felt);
      const Json& g = e["gap_frames"];
      if (!g.is_null() &&
          (worst.is_null() || std::labs(g.get<long>()) > std::labs(worst.get<long>())))
        worst = g;
      cycles.push_back(std::move(e));
    }
    j["seen_felt"] = std::move(cycles);
    j["seen_felt_gap_frames"] = worst;  // the largest |gap| over the cycles (signed); null: none
  }
  overlay["video"] = r.video;
  overlay["snapshots"] = r.snapshots;
  return j;
}

}  // namespace tp::station
