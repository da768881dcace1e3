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
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>
#include <sstream>
#include <unordered_map>

#include "calib/rig.h"
#include "core/check.h"
#include "core/stats.h"
#include "datasets/dataset_io.h"
#include "datasets/frame_source.h"
#include "datasets/synthetic/scene.h"
#include "haptic_ctrl/compensation_io.h"
#include "local_station/other_users.h"
#include "local_station/overlay.h"
#include "local_station/overlay_live.h"
#include "local_station/overlay_model.h"
#include "local_station/pose_predictor.h"
#include "local_station/registration.h"
#include "local_station/session_plan.h"
#include "local_station/voxel_mesh.h"
#include "local_station/world_model.h"
#include "sim/docking_scenario.h"
#include "transport/foxglove/foxglove_live_view.h"
#include "transport/region_subscriber.h"
#include "transport/user_state.h"

namespace tp::station {

namespace fs = std::filesystem;
using Vec3 = Eigen::Vector3d;

namespace {
// Another user whose newest state is older than this is not drawn: ten periods at 100 Hz, so a
// late sample or two never makes the laptop flicker, while a station that stopped publishing
// without dying (its liveliness still asserted) is off the overlay within a quarter second.
constexpr double kOtherUserMaxAgeS = 0.25;
// Samples of the user-state latency kept for the report (10 minutes of one other user at 100 Hz).
constexpr size_t kMaxUserStateSamples = 60000;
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
  TP_THROW_UNLESS(
      user_state_hz == 0 || (user_state_hz >= 1 && user_state_hz <= 1000),
      "StationOptions.user_state_hz must be 0 (off) or in [1, 1000], got " << user_state_hz);
  TP_THROW_UNLESS(
      std::isfinite(user_state_delay_s) && user_state_delay_s >= 0 && user_state_delay_s <= 1.0,
      "StationOptions.user_state_delay_s must be in [0, 1] s, got " << user_state_delay_s);
  TP_THROW_UNLESS(
      foxglove_port >= -1 && foxglove_port <= 65535,
      "StationOptions.foxglove_port must be -1 (off) or in [0, 65535], got " << foxglove_port);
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
  builder_ = std::make_unique<ModelBuilder>(wo, [] { return Now(); });
  world_ = &builder_->world();
  participant_ = std::make_unique<transport::DdsParticipant>(options_.dds);
  vision_result_ = std::make_unique<VisionResult>();
  others_ = std::make_unique<OtherUsers>();
  user_forces_ = std::make_unique<UserForceBoard>();
  report_.user_state_delay_s = options_.user_state_delay_s;
  if (options_.user_state_hz > 0)
    user_pub_ = std::make_unique<transport::UserStatePublisher>(
        *participant_, transport::UserStatePublisherOptions{options_.name});
  if (options_.foxglove_port >= 0) {
    transport::foxglove::LiveViewOptions lv;
    lv.server.port = options_.foxglove_port;
    lv.server.address = options_.foxglove_address;
    lv.server.name = options_.name;
    live_view_ = std::make_unique<transport::foxglove::FoxgloveLiveView>(lv);
  }
  t0_ = Now();
  if (options_.haptics) {
    const SiteConfig& site = options_.site;
    wam_ = std::make_unique<haptic::WamModel>(haptic::WamModel::FromYaml(site.wam_config));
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
    cfg.obstacle_config.stiffness = site.other_user_stiffness;
    cfg.obstacle_config.damping = site.other_user_damping;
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
    // The device and the user (haptic_rig.h): the options' factory, else the simulated ones.
    HapticRigRequest request;
    request.site = &site;
    request.wam = wam_.get();
    request.path = path;
    request.start_in_robot = rw * site.user_start;
    request.hand = spec.Hand();
    rig_ = options_.haptic_rig ? options_.haptic_rig(request) : MakeSimulatedRig(request);
    TP_THROW_UNLESS(rig_.device != nullptr,
                    options_.name << ": StationOptions.haptic_rig returned no device");
    hand_ = rig_.hand.get();
    loop_ = std::make_unique<haptic::RtLoop>(controller_.get(), rig_.device.get());
    // The phases on the user's path clock: the simulated user's, else the path's own (a real
    // user's path clock is the tick clock).
    double hand_duration = 0;
    if (hand_) {
      phase_end_ = hand_->SegmentEnds();
      hand_duration = hand_->duration();
    } else {
      for (const auto& w : path) phase_end_.push_back(hand_duration += w.duration);
    }
    run_s_ = options_.haptic_seconds > 0 ? options_.haptic_seconds : hand_duration + 0.5;
    trace_.resize(static_cast<size_t>((run_s_ + 1.0) * cfg.rate_hz) + 16);
    for (const auto& w : path) report_.phases.push_back(w.phase);
    report_.phase_end_s = phase_end_;
    report_.hand_duration_s = hand_duration;
    // Cycles judged docked or not: a docking user's (a user whose task is a path is not judged).
    report_.cycles = options_.docking_user && site.user_docks ? cycles : 0;
  }
  report_.seen_touch_t.assign(std::max(1, report_.cycles), -1.0);
  report_.drawn_touch_t.assign(std::max(1, report_.cycles), -1.0);
  // What the report stage knows of the session (session_report.h).
  const SiteConfig& site = options_.site;
  session_.name = options_.name;
  session_.phases = report_.phases;
  session_.phase_end_s = report_.phase_end_s;
  session_.cycles = report_.cycles;
  session_.cycle_s = cycle_s_;
  session_.rate_hz = site.rate_hz;
  session_.robot_from_world = site.robot_from_world;
  session_.docked_axis = site.docked_axis;
  session_.docked_above = site.docked_above;
  session_.user_max_force = site.user_max_force;
  session_.user_waits_for_tool = std::isfinite(site.user_lead_stop);
  session_.docking_user = options_.docking_user && site.user_docks;
  session_.compensation = site.compensation;
  session_.voxel_m = options_.voxel_m;
  session_.min_points_per_voxel = options_.min_points_per_voxel;
}

Station::~Station() { Stop(); }

void Station::Event(const std::string& line) { Event(line, &StationReport::node_events); }

void Station::Event(const std::string& line, std::vector<std::string> StationReport::*log) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    char b[32];
    std::snprintf(b, sizeof b, "t=%.2fs ", Now() - t0_);
    (report_.*log).push_back(b + line);
  }
  if (!options_.quiet) std::fprintf(stderr, "[%s] %s\n", options_.name.c_str(), line.c_str());
}

Rigid3d Station::ToolPoseAt(const HapticSample& h) const {
  const SiteConfig& site = options_.site;
  const Eigen::Matrix3d R = site.robot_from_world.RotationMatrix();
  return Rigid3d(R, h.x_in_robot.cast<double>() - R * site.tool_from_object.translation);
}

int Station::foxglove_port() const { return live_view_ ? live_view_->port() : -1; }

void Station::Start() {
  stop_ = false;
  dds_thread_ = std::thread([this] { DdsThread(); });
  builder_thread_ = std::thread([this] { BuilderThread(); });
  if (controller_) controller_->SetStationPose(options_.site.robot_from_world, Now());
  if (!options_.HeadDataset().empty()) {
    vision_thread_ = std::thread([this] { VisionThread(); });
    overlay_thread_ = std::thread([this] { OverlayThread(); });
  }
  if (user_pub_) user_thread_ = std::thread([this] { UserStateThread(); });
  if (live_view_) live_thread_ = std::thread([this] { LiveViewThread(); });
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
  for (std::thread* t : {&haptic_thread_, &vision_thread_, &overlay_thread_, &builder_thread_,
                         &dds_thread_, &user_thread_, &live_thread_})
    if (t->joinable()) t->join();
  if (controller_) {
    std::lock_guard<std::mutex> lock(mu_);
    report_.faults = controller_->faults();
  }
}

// ------------------------------------------------------------------------------------------ dds

// Calls `publish` when the live view is on; a message it refuses (tp::InputError: a region without
// a finite point, an image of the wrong type) is counted, never fatal to the calling thread.
template <typename F>
void Station::PublishLive(F&& publish) {
  if (!live_view_) return;
  try {
    publish();
  } catch (const InputError&) {
    live_errors_.fetch_add(1, std::memory_order_relaxed);
  }
}

void Station::DdsThread() {
  transport::SubscriberOptions so;
  so.sources = options_.sources;
  so.accept_any_source = options_.sources.empty();
  std::map<std::string, bool> was_dead;
  transport::SubscriberCallbacks cb;
  cb.on_region = [&](const acq::PointRegion& r, const transport::RegionInfo& info) {
    scene_.UpdateRegion(r, {Now(), info.latency_s, info.capture_to_take_s()});
    PublishLive([&] { live_view_->PublishRegion(r); });
    std::lock_guard<std::mutex> lock(mu_);
    ++report_.regions_received;
  };
  cb.on_background = [&](const acq::PointRegion& r, const transport::RegionInfo& info) {
    const UpdateVerdict v =
        scene_.UpdateBackground(r, {Now(), info.latency_s, info.capture_to_take_s()});
    PublishLive([&] { live_view_->PublishRegion(r, 0, /*background=*/true); });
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

// The runner around ModelBuilder (model_builder.h): collects the models the loop retired, tells
// the stage when the loop swapped a model in, steps it, publishes its model to the loop and copies
// its statistics into the report.
namespace {
void CopyBuilderStats(const ModelBuilderStats& b, StationReport* r) {
  r->models_built = b.models_built;
  r->models_in_use = b.models_in_use;
  r->build_failures = b.build_failures;
  r->build_s = b.build_s;
  r->model_age_s = b.model_age_s;
  r->station_age_s = b.station_age_s;
  r->wire_latency_s = b.wire_latency_s;
  r->capture_to_take_s = b.capture_to_take_s;
  r->capture_to_in_use_s = b.capture_to_in_use_s;
  r->model_triangles = b.model_triangles;
  r->model_points = b.model_points;
  r->model_voxels = b.model_voxels;
  r->pieces = b.pieces;
  r->pieces_rebuilt = b.pieces_rebuilt;
  r->last_build_failure = b.last_build_failure;
}
}  // namespace

void Station::BuilderThread() {
  ModelBuilder& builder = *builder_;
  // The published model was swapped in when the loop's swap count moved past the count seen just
  // before publishing; its age is then the loop's swap time minus its newest region's arrival.
  auto account = [&] {
    if (builder.ObserveSwaps(swaps_seen_.load(std::memory_order_acquire),
                             last_swap_t_.load(std::memory_order_acquire))) {
      std::lock_guard<std::mutex> lock(mu_);
      CopyBuilderStats(builder.stats(), &report_);
    }
  };
  while (!stop_) {
    if (controller_) {
      controller_->CollectRetiredModels();
      account();
    }
    // The world model rebuilds only the pieces that changed (world_model.h) and publishes a
    // snapshot for the overlay; the haptic loop gets a model of the same pieces.
    ModelBuilder::StepResult step;
    const bool published = builder.Step(scene_, &step);
    if (!step.error.empty()) {
      Event("world model update failed: " + step.error);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    if (!published) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    const std::shared_ptr<const WorldSnapshot>& snap = step.snapshot;
    {
      std::lock_guard<std::mutex> lock(mu_);
      CopyBuilderStats(builder.stats(), &report_);
      if (snap->collision) last_world_ = snap;
    }
    if (!snap->collision) continue;
    if (controller_) {
      account();  // the previous model, if it went in while this one was built
      builder.Published(snap->newest, haptics_started_.load() && !haptics_done_.load());
      controller_->PublishModel(builder.HapticModel(), Now());
    }
    backgrounds_in_model_ = step.backgrounds_in_model;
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
  haptic_t0_.store(t_start, std::memory_order_release);
  const double run_s = run_s_;
  const size_t cap = trace_.size();
  const int nphases = static_cast<int>(phase_end_.size());
  long last_swaps = controller_->model_swaps();
  const double period = loop_->period();
  const std::function<Eigen::Vector3d()>& hand_force = rig_.hand_force_in_robot;
  const bool has_hand_force = static_cast<bool>(hand_force);
  const Eigen::Matrix3d R_rw = options_.site.robot_from_world.RotationMatrix();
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
    if (o.faults != haptic::kFaultNone && fault_tick_.load(std::memory_order_relaxed) < 0) {
      fault_snapshot_.device = s;  // copies of fixed-size state: no allocation
      fault_snapshot_.contact = o.contact;
      fault_snapshot_.model_swaps = swaps;
      fault_snapshot_.last_swap_t = last_swap_t_.load(std::memory_order_relaxed);
      fault_tick_.store(k, std::memory_order_release);
    }
    user_forces_->Write(o.obstacles);  // for the user-state thread (seqlock: no wait, no lock)
    if (static_cast<size_t>(k) < cap) {
      HapticSample& h = trace_[k];
      h.t = t;
      h.path_t = hand_ ? hand_->PathTime(t) : t;
      h.wall_t = static_cast<float>(s.t - t_start);
      h.force_in_robot = o.force_in_robot.cast<float>();
      h.hand_force_in_robot =
          has_hand_force ? Eigen::Vector3f(hand_force().cast<float>()) : Eigen::Vector3f::Zero();
      h.x_in_robot = o.x_in_robot.cast<float>();
      h.depth = static_cast<float>(o.contact.depth);
      h.region = static_cast<int8_t>(o.contact.region);
      h.constraints = static_cast<uint8_t>(o.contact.num_constraints);
      // The other users' part (moving obstacles), station (= world) frame to robot.
      h.user_force_in_robot = (R_rw * o.obstacles.force).cast<float>();
      uint8_t in_contact = 0;
      for (int i = 0; i < o.obstacles.count; ++i)
        in_contact += o.obstacles.per_obstacle[i].in_contact ? 1 : 0;
      h.user_contacts = in_contact;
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
  // The moving obstacles' counters, once the loop is over (its last output; no per-tick copy).
  const haptic::ObstacleState& obstacles = controller_->last().obstacles;
  const haptic::ObstacleExchange& exchange = controller_->obstacle_exchange();
  report_.obstacle_pc_ticks = obstacles.pc_ticks;
  report_.obstacle_stale_drops = obstacles.stale_drops;
  report_.obstacle_removed_drops = obstacles.removed_drops;
  report_.obstacles_refused = exchange.refused_capacity() + exchange.rejected_invalid();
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
    *robot_from_tool = st_->ToolPoseAt(st_->trace_[k]);
    return true;
  }
  double last_age_s() const { return last_age_s_; }

 private:
  const Station* st_;
  double max_wait_s_, rate_ = 1000;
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
  // The stages (pose_predictor.h): the one-frame constant-velocity prediction of
  // cam_from_fiducials scored against the dataset's truth, the head-frame choice on the user's
  // path clock, and the seen contact at every delivered head frame.
  PosePredictor predictor;
  HeadFrameClock clock(fps, seq_frames);
  HeadFrameClock::Choice choice;
  haptic::BoxProbe seen_probe(site.object_size);
  const Rigid3d world_from_robot = site.robot_from_world.Inverse();
  int report_cycles = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    report_cycles = report_.cycles;
  }
  CycleTouches seen(report_cycles, cycle_s_);
  const double t_begin = Now();
  while (!stop_) {
    if (sync) {
      // A live head camera on the user's clock: the newest frame at the path time the haptic loop
      // has reached (frame g at g / fps s; the one-cycle sequence repeats with the cycles). A user
      // standing still waiting for the laptop shows no new frame; frames the loop was too slow
      // for are dropped (counted), as a camera's are.
      const long n = trace_n_.load(std::memory_order_acquire);
      if (!clock.Next(n > 0 ? trace_[n - 1].path_t : 0.0, &choice)) {
        if (haptics_done_.load()) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        continue;
      }
      loops = choice.loop;
      source.Seek(choice.index);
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
    predictor.Observe(f.frame_index, out.pose_valid, out.cam_from_fiducials, &truth);
    Rigid3d robot_from_tool;
    const bool have_tool = tool.RobotFromTool(f.frame_index, session_t, &robot_from_tool);
    const double arm_age_s = arm ? arm->last_age_s() : 0.0;
    // Seen contact (StationReport::seen_touch_t) at every frame the camera delivered since the
    // last one taken (those dropped too: the registration is checked, not the vision loop's
    // rate): the laptop where the overlay draws it (the arm's pose of that frame), against the
    // model it draws (the newest snapshot).
    bool seen_first = false;
    if (have_tool && sync && cycle_s_ > 0) {
      const std::shared_ptr<const WorldSnapshot> w = world_->snapshot();
      if (w && w->collision) {
        const int64_t h = FirstSeenContact(
            choice.first_delivered, choice.global, fps,
            [&](int64_t k, double tk, Rigid3d* rt) {
              if (k == choice.global) {
                *rt = robot_from_tool;
                return true;
              }
              return tool.RobotFromTool(k % seq_frames, tk, rt);
            },
            [&](const Rigid3d& rt) {
              return LaptopTouches(&seen_probe, *w->collision, world_from_robot, rt,
                                   site.tool_from_object.translation);
            });
        if (h >= 0) seen_first = seen.Note(static_cast<double>(h) / fps);
      }
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (seen_first) report_.seen_touch_t = seen.times();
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
      report_.vision_dropped = clock.dropped();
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
  const PredictionErrors& pe = predictor.errors();
  report_.pred_err_stale_mm = pe.stale_mm;
  report_.pred_err_pred_mm = pe.pred_mm;
  report_.pred_err_stale_deg = pe.stale_deg;
  report_.pred_err_pred_deg = pe.pred_deg;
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
  // The overlay's stage (overlay_model.h): the world snapshot's pieces reconciled with the
  // overlay's, and the drawn contact per cycle.
  OverlayModel model;
  LiveOverlaySink sink(&overlay);
  CycleTouches drawn(max_cycles, cycle_s_);
  uint64_t seq = 0;
  cv::VideoWriter video;
  std::string video_name;
  if (!options_.out_dir.empty()) fs::create_directories(options_.out_dir);
  OverlayFrame of;
  LiveOverlayStats ls;
  VisionResult vr;
  std::set<uint64_t> others_drawn;  // other users' pieces in the overlay now
  int64_t other_frames = 0, other_piece_errors = 0;
  int64_t n = 0, stale = 0, model_pixels = 0;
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
    model.Reconcile(world_->snapshot(), &sink);
    const std::shared_ptr<const WorldSnapshot>& world = model.world();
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
    // The other users' laptops (issue 19), where their stations last said they hold them: one
    // small piece each, replaced every frame; a user lost or silent for kOtherUserMaxAgeS is
    // removed.
    {
      std::vector<std::pair<uint64_t, ColoredMesh>> pieces;
      {
        std::lock_guard<std::mutex> lock(mu_);
        pieces = others_->Pieces(t0, kOtherUserMaxAgeS);
      }
      std::set<uint64_t> now_drawn;
      for (const auto& [key, piece] : pieces) {
        try {
          overlay.SetPiece(key, piece);
          now_drawn.insert(key);
        } catch (const InputError&) {
          ++other_piece_errors;
        }
      }
      for (const uint64_t key : others_drawn)
        if (!now_drawn.count(key)) overlay.RemovePiece(key);
      others_drawn = std::move(now_drawn);
      if (!others_drawn.empty()) ++other_frames;
    }
    overlay.Render(vr.image, vr.reg.cam_from_robot, cam_from_laptop_fiducials, vr.robot_from_tool,
                   ages, &of, &ls);
    const double frame_ms = (Now() - t0) * 1e3;
    PublishLive([&] { live_view_->PublishOverlay(of.side_by_side, "hmd"); });
    ++n;
    stale += of.stale;
    model_pixels += cv::countNonZero(of.left_ids == LiveOverlay::kRemoteModelId);
    bool touch_first = false;
    if (world->collision && cycle_s_ > 0 &&
        LaptopTouches(&probe, *world->collision, world_from_robot, vr.robot_from_tool,
                      site.tool_from_object.translation) &&
        drawn.Note(vr.session_t)) {
      std::lock_guard<std::mutex> lock(mu_);
      report_.drawn_touch_t = drawn.times();
      touch_first = drawn.CycleOf(vr.session_t) == 0;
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
    report_.overlay_rebuilds = model.rebuilds();
    report_.overlay_stale = stale;
    report_.overlay_piece_errors = model.piece_errors() + other_piece_errors;
    report_.other_users_drawn_frames = other_frames;
    report_.overlay_model_pixels = model_pixels;
    report_.overlay_pieces = static_cast<int>(overlay.num_pieces());
    report_.overlay_triangles = overlay.num_triangles();
    report_.overlay_seconds = Now() - t_begin;
    report_.overlay_ms.push_back(frame_ms);
    report_.overlay_ms_mean += (frame_ms - report_.overlay_ms_mean) / n;  // running mean
    report_.video = video_name;
  }
}

// ------------------------------------------------------------------------------- collaboration

// This user's state at user_state_hz, and the other users' taken in between (issue 19). The held
// laptop is where the arm holds it (the loop's newest tick: the forward kinematics the haptics and
// the overlay use), the head where the vision loop last registered the head camera, the force the
// one the loop rendered; all through the site's one placement into the shared world frame.
void Station::UserStateThread() {
  const SiteConfig& site = options_.site;
  const Rigid3d& robot_from_world = site.robot_from_world;
  const Rigid3d world_from_robot = robot_from_world.Inverse();
  transport::UserStateSubscriberOptions so;
  so.own_station_id = options_.name;
  // The other users' objects as the haptic loop's moving obstacles: the controller's station frame
  // is the world frame (SetStationPose(robot_from_world)), so their world poses go in unchanged,
  // stamped on the loop's clock (Now) at their measured times. Sent on every accepted state and
  // liveliness change (under mu_); an obstacle absent from a set, or older than the controller's
  // stale_after, fades out there.
  std::array<haptic::ObstacleBox, haptic::kMaxObstacles> boxes;
  auto update_obstacles = [&] {
    if (!controller_) return;
    const int n = others_->Obstacles(Now(), kOtherUserMaxAgeS, boxes.data(), haptic::kMaxObstacles);
    controller_->SetObstacles(boxes.data(), n);
  };
  // Equal and opposite: this user's published forces from the others (own, by wall time), paired
  // with what each other station says its object feels from this one at its measured time.
  struct OwnForces {
    int64_t wall_ns = 0;
    std::vector<transport::UserStateSample::Contact> contacts;
  };
  std::deque<OwnForces> own;
  struct Theirs {
    std::string station;
    int64_t wall_ns = 0;
    Eigen::Vector3d force = Eigen::Vector3d::Zero();  // on their object from this user's
  };
  std::deque<Theirs> pending;
  auto own_force = [&](const OwnForces& o, const std::string& station) {
    for (const auto& c : o.contacts)
      if (c.station_id == station) return c.force;
    return Eigen::Vector3d(Eigen::Vector3d::Zero());
  };
  // Pairs what can be paired (under mu_): a state measured within this side's history; one older
  // than it is dropped (counted), one newer waits for this side's next state.
  auto pair_pending = [&] {
    while (!pending.empty()) {
      const Theirs& p = pending.front();
      if (own.empty() || p.wall_ns > own.back().wall_ns) break;
      if (p.wall_ns < own.front().wall_ns) {
        ++report_.user_force_pairs_unmatched;
      } else {
        size_t i = 1;
        while (i < own.size() && own[i].wall_ns < p.wall_ns) ++i;
        const OwnForces& b = own[std::min(i, own.size() - 1)];
        const OwnForces& a = own[i < own.size() ? i - 1 : own.size() - 1];
        const double span = static_cast<double>(b.wall_ns - a.wall_ns);
        const double w = span > 0 ? static_cast<double>(p.wall_ns - a.wall_ns) / span : 1.0;
        const Eigen::Vector3d mine =
            (1 - w) * own_force(a, p.station) + w * own_force(b, p.station);
        if (std::max(mine.norm(), p.force.norm()) > 0 &&
            report_.user_force_pairs.size() < kMaxUserStateSamples)
          report_.user_force_pairs.push_back(
              {Now() - haptic_t0_.load(std::memory_order_acquire), p.station, mine, p.force});
      }
      pending.pop_front();
    }
  };
  // An accepted state in use (held_s: how long it was held back, user_state_delay_s).
  auto use_state = [&](const transport::ReceivedUserState& r, double held_s) {
    std::lock_guard<std::mutex> lock(mu_);
    others_->Note(r.state, Now(), MeasuredAt(r));
    update_obstacles();
    ++report_.user_states_received[r.state.station_id];
    if (report_.user_state_latency_s.size() < kMaxUserStateSamples)
      report_.user_state_latency_s.push_back(r.latency_s + held_s);
    Theirs t{r.state.station_id, r.state.source_wall_ns, Eigen::Vector3d::Zero()};
    for (const auto& c : r.state.user_contacts)
      if (c.station_id == options_.name) t.force = c.force;
    // A state in which neither side touches the other pairs as two zeros: skipped in pair_pending.
    if (pending.size() < 1000) pending.push_back(std::move(t));
    pair_pending();
  };
  // The injected delay (StationOptions::user_state_delay_s): states held back in arrival order.
  const double hold_s = options_.user_state_delay_s;
  std::deque<transport::ReceivedUserState> held;
  auto release_at = [&](const transport::ReceivedUserState& r) {
    return 1e-9 * static_cast<double>(r.receive_mono_ns) + hold_s;
  };
  auto release_held = [&] {
    while (!held.empty() && release_at(held.front()) <= Now()) {
      use_state(held.front(), Now() - 1e-9 * static_cast<double>(held.front().receive_mono_ns));
      held.pop_front();
    }
  };
  transport::UserStateCallbacks cb;
  cb.on_state = [&](const transport::ReceivedUserState& r) {
    if (hold_s > 0 && held.size() < 10000)
      held.push_back(r);
    else
      use_state(r, 0.0);
  };
  cb.on_liveliness = [&](const std::string& station, bool alive) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      others_->SetAlive(station, alive);
      update_obstacles();
    }
    Event("user " + station + (alive ? " seen" : " lost"), &StationReport::user_events);
  };
  transport::UserStateSubscriber sub(*participant_, so, cb);
  std::array<UserForceBoard::Entry, haptic::kMaxTracked> forces;
  const double period = 1.0 / options_.user_state_hz;
  double next = Now();
  while (!stop_) {
    double wait = std::min(next - Now(), 0.05);
    if (!held.empty()) wait = std::min(wait, release_at(held.front()) - Now());
    sub.Poll(std::max(0.0, wait));
    release_held();
    if (Now() < next) continue;
    next += period;
    if (next < Now()) next = Now() + period;  // after a stall: no burst of late states
    transport::UserStateSample s;
    s.shape = transport::HeldShape::kBox;
    s.box_half_extents = 0.5 * site.object_size;
    const long n = trace_n_.load(std::memory_order_acquire);
    if (n > 0) {
      const HapticSample& h = trace_[n - 1];
      const Rigid3d robot_from_tool = ToolPoseAt(h);
      s.world_from_object =
          transport::ToWorld(robot_from_world, robot_from_tool * site.tool_from_object);
      s.contact_force = transport::ForceToWorld(robot_from_world, h.force_in_robot.cast<double>());
      // Per other user, the force from its object (the loop's newest: station frame = world).
      const int nf = user_forces_->Read(&forces);
      for (int i = 0; i < nf && s.user_contacts.size() < transport::kMaxUserContacts; ++i) {
        std::lock_guard<std::mutex> lock(mu_);
        const std::string station = others_->StationOfObstacle(forces[i].id);
        if (!station.empty()) s.user_contacts.push_back({station, forces[i].force});
      }
      if (fault_tick_.load(std::memory_order_acquire) >= 0) {
        s.status = transport::UserStatus::kFault;
        s.status_message = "fault latched";
      } else if (haptics_done_.load()) {
        s.status = transport::UserStatus::kIdle;
        s.status_message = "session over";
      } else {
        s.status = h.force_in_robot.norm() > 0.5f ? transport::UserStatus::kContact
                                                  : transport::UserStatus::kHolding;
      }
    } else {
      s.shape = transport::HeldShape::kNone;
      s.status = transport::UserStatus::kIdle;
      s.status_message = "haptics not started";
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      s.head_known = vision_result_->reg.has_robot;
      if (s.head_known)
        s.world_from_head = world_from_robot * vision_result_->reg.cam_from_robot.Inverse();
    }
    s.source_wall_ns = transport::RealtimeNs();
    if (user_pub_->Publish(s) == transport::UserStateReject::kOk) {
      std::lock_guard<std::mutex> lock(mu_);
      own.push_back({s.source_wall_ns, s.user_contacts});
      while (own.size() > 1 && own.back().wall_ns - own.front().wall_ns > 2'000'000'000)
        own.pop_front();
      pair_pending();
    }
  }
  const transport::UserStatePublisherStats ps = user_pub_->stats();
  std::lock_guard<std::mutex> lock(mu_);
  report_.user_states_published = ps.published;
  report_.user_states_refused = ps.refused;
  report_.user_states_rejected = sub.stats().rejected;
  for (int i = 1; i < transport::kNumUserStateRejects; ++i)
    if (sub.stats().rejected_by_reason[i] > 0)
      report_.user_states_rejected_by_reason[transport::UserStateRejectName(
          static_cast<transport::UserStateReject>(i))] = sub.stats().rejected_by_reason[i];
}

// The live view's slow streams at 20 Hz (issue 18 part 5): the frames (world -> robot, robot ->
// tool from the loop's newest tick, world -> hmd from the vision loop), the force the loop
// renders, and the station's status once a second. Regions and overlay frames are published
// where they arise (DdsThread, OverlayThread). Never from the haptic thread.
void Station::LiveViewThread() {
  const SiteConfig& site = options_.site;
  const Rigid3d world_from_robot = site.robot_from_world.Inverse();
  PublishLive([&] { live_view_->PublishStaticTransforms({{"world", "robot", world_from_robot}}); });
  int64_t ticks = 0;
  while (!stop_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::vector<transport::ros2::FrameTransform> tf;
    const long n = trace_n_.load(std::memory_order_acquire);
    if (n > 0) {
      const HapticSample& h = trace_[n - 1];
      tf.push_back({"robot", "tool", ToolPoseAt(h)});
      PublishLive([&] {
        live_view_->PublishWrench(h.force_in_robot.cast<double>(), Eigen::Vector3d::Zero(),
                                  "robot");
      });
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (vision_result_->reg.has_robot)
        tf.push_back({"robot", "hmd", vision_result_->reg.cam_from_robot.Inverse()});
    }
    if (!tf.empty()) PublishLive([&] { live_view_->PublishTransforms(tf); });
    if (++ticks % 20 == 0) {
      Json status;
      status["station"] = options_.name;
      status["t_s"] = Now() - t0_;
      status["haptic_ticks"] = static_cast<int64_t>(n);
      status["fault"] = fault_tick_.load(std::memory_order_acquire) >= 0;
      status["models_built"] = models_built_.load();
      {
        std::lock_guard<std::mutex> lock(mu_);
        status["regions_received"] = report_.regions_received;
        status["overlay_frames"] = report_.overlay_frames;
        status["other_users"] = static_cast<int64_t>(others_->users().size());
      }
      PublishLive([&] { live_view_->PublishStatus(status); });
    }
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
  r.background_repeats = s.background_repeats;
  for (int i = 1; i < kNumVerdicts; ++i)
    r.model_rejected_by_reason[VerdictName(static_cast<UpdateVerdict>(i))] = s.rejected[i];
  if (controller_) {
    r.faults = controller_->faults();
    r.models_swapped = controller_->model_swaps();
  }
  if (user_pub_) {
    const transport::UserStatePublisherStats ps = user_pub_->stats();
    r.user_states_published = ps.published;
    r.user_states_refused = ps.refused;
  }
  if (live_view_) {
    const transport::foxglove::LiveViewStats ls = live_view_->stats();
    r.foxglove_port = live_view_->port();
    r.foxglove_published =
        ls.clouds + ls.backgrounds + ls.tf + ls.tf_static + ls.images + ls.wrenches + ls.statuses;
    r.foxglove_errors = live_errors_.load();
  }
  // The tick a fault latched, for diagnosis: the contact state (the force is the static model's,
  // before the fallback zeroed the command), the joints, the model swaps, and the 50 ticks before
  // it at full rate (the CSV keeps every 5th).
  const long fk = fault_tick_.load(std::memory_order_acquire);
  if (fk >= 0) {
    const FaultSnapshot& f = fault_snapshot_;
    const double period = 1.0 / options_.site.rate_hz;
    Json d;
    d["tick"] = static_cast<int64_t>(fk);
    d["t"] = static_cast<double>(fk) * period;
    d["q"] = Json::array();
    d["qd"] = Json::array();
    for (int i = 0; i < haptic::kWamDof; ++i) {
      d["q"].push_back(f.device.q[i]);
      d["qd"].push_back(f.device.qd[i]);
    }
    auto vec = [](const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); };
    d["contact_force"] = vec(f.contact.force);
    d["proxy"] = vec(f.contact.proxy);
    d["device"] = vec(f.contact.device);
    d["depth"] = f.contact.depth;
    d["constraints"] = f.contact.num_constraints;
    d["region"] = haptic::RegionName(f.contact.region);
    d["proxy_stuck"] = f.contact.proxy_stuck;
    d["fade_force"] = vec(f.contact.fade_force);
    d["model_swaps"] = static_cast<int64_t>(f.model_swaps);
    d["last_swap_t"] = f.last_swap_t;
    Json w = Json::array();
    for (long k = std::max(0L, fk - 50); k <= fk; ++k) {
      const HapticSample& h = trace_[k];
      w.push_back(Json::array({h.t, h.force_in_robot.norm(), h.x_in_robot.x(), h.x_in_robot.y(),
                               h.x_in_robot.z(), h.depth, static_cast<int>(h.region),
                               static_cast<int>(h.constraints)}));
    }
    d["window_columns"] = Json::array({"t", "f", "x", "y", "z", "depth", "region", "constraints"});
    d["window"] = std::move(w);
    r.fault_detail = std::move(d);
  }
  // The report stage (session_report.h): the trace analysed against the session's description.
  if (r.haptics_ran)
    ApplyTraceAnalysis(
        AnalyzeTrace(trace_.data(), trace_n_.load(std::memory_order_acquire),
                     fault_tick_.load(std::memory_order_acquire), r.faults, r.user, session_),
        &r);
  return r;
}

void Station::WriteHapticCsv(const std::string& path, int every) const {
  station::WriteHapticCsv(path, trace_.data(), trace_n_.load(std::memory_order_acquire),
                          report_.phases, options_.site.robot_from_world, every);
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

Json Station::ReportJson() const { return StationReportJson(Report(), session_); }

}  // namespace tp::station
