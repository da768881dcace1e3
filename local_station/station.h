// The local station (paper Sec. 2, Fig 1; ARCHITECTURE.md "LOCAL STATION"): receives the remote
// scene over DDS, keeps the scene model, rebuilds the collision model in the background and hands
// it to the 1 kHz haptic loop, and runs the vision loop and the HMD overlay on head-camera frames.
//
// STAGES (issue 14 part 6): each thread is a small runner around a stage that owns its state, has a
// synchronous step and is unit-tested without threads: the builder around ModelBuilder
// (model_builder.h), the vision loop around PosePredictor, HeadFrameClock and FirstSeenContact
// (pose_predictor.h), the overlay around OverlayModel (overlay_model.h), and Report / ReportJson /
// WriteHapticCsv around the report stage (session_report.h: AnalyzeTrace, a pure function of the
// trace and the SessionDescription, and StationReportJson). The haptic device comes from
// StationOptions::haptic_rig (haptic_rig.h; default: the simulated WAM and user).
//
// THREADS (each its own std::thread, all stopped and joined by Stop()):
//   dds      RegionSubscriber::Poll; regions, removals and backgrounds into the SceneModel
//            (checked, bad updates rejected and counted, scene_model.h); node liveliness: a lost
//            node leaves the model as it is ("keeping the last model" on stderr,
//            stats().node_events), a node that comes back has its old regions dropped and streams
//            again (DDS rediscovers it).
//   builder  when the scene model changed: WorldModel::Update (world_model.h) rebuilds only the
//            changed pieces (merged background, one per live region: voxels, greedy mesh, FCL BVH,
//            received colours) and publishes a snapshot; the haptic loop gets a CollisionModel of
//            the same pieces through HapticController::PublishModel (ModelExchange: no lock, no
//            allocation in the loop; retired models freed here).
//   haptic   RtLoop::Run at the controller's rate against the simulated WAM and the simulated user
//            (the docking path of sim/docking_scenario.h). Its observer (on the loop's
//            thread, no allocation, no lock) writes each tick into a preallocated trace and notes
//            when a new model was swapped in.
//   vision   head-camera frames from a FrameSource (recorded dataset; RecordedFrameSource skips and
//            counts a corrupt frame), fiducial tracking and pose (VisualRegistration) with the
//            arm's forward kinematics from the loop's trace at the frame's time (ArmToolSource),
//            and the one-frame constant-velocity prediction of cam_from_fiducials that hides a
//            frame of latency (measured against the dataset's ground truth when it has
//            hmd_from_fiducials).
//   overlay  LiveOverlay (overlay_live.h, one thread): the world snapshot's pieces in their
//   received
//            colours (reconciled piece by piece), the laptop at the arm's forward kinematics of the
//            frame, the hand in front, the robot hidden, side by side; frames from poses older than
//            0.1 s marked stale; seen contact = the drawn laptop box against the snapshot's
//            CollisionModel (the one the loop touches); video (MJPG, 20 Hz) and PNG snapshots.
// SITE: everything about the site comes from StationOptions::site (site.h); the head sequence is
// played on the session clock (frame k at k / fps of tick time) when the site says sync: session.
//
// MODEL AGE (issue 8, "remote change to collision model in use"), per swapped-in model, on this
// host's clocks: wire latency of the newest region in it (DDS source timestamp to take) plus the
// station's time from that region's arrival to the loop's first tick with the model. The remote
// node's own capture-to-emit time is reported beside it (NodeStatus::mean_latency_ms).
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "calib/rigid_transform.h"
#include "core/json.h"
#include "haptic_ctrl/haptic_controller.h"
#include "haptic_ctrl/haptic_device.h"
#include "haptic_ctrl/rt_loop.h"
#include "local_station/haptic_rig.h"
#include "local_station/model_builder.h"
#include "local_station/scene_model.h"
#include "local_station/session_report.h"
#include "local_station/site.h"
#include "local_station/world_model.h"
#include "sim/simulated_wam_device.h"
#include "transport/dds_participant.h"

namespace tp::transport {
class UserStatePublisher;
namespace foxglove {
class FoxgloveLiveView;
}  // namespace foxglove
}  // namespace tp::transport

namespace tp::station {

class OtherUsers;
class UserForceBoard;

struct StationOptions {
  std::string name = "station";  // for logs and the report
  // The site (site.h: LoadSite): the remote world's one placement, workspace, contact regions,
  // arm and compensation, hand-eye, held object, target, head camera, overlay, simulated user.
  // Required: Check() refuses an options without one (site.path empty).
  SiteConfig site;
  transport::DdsOptions dds;
  std::vector<std::string> sources;  // accepted region sources; empty: any
  SceneModelOptions scene;           // its workspace is replaced by the site's
  // Collision model: voxels of side voxel_m holding at least min_points_per_voxel received points,
  // their surface merged into rectangles (voxel_mesh.h), CollisionModel::FromMesh. Defaults
  // measured on the docking stream: the slot leaves 5 mm above and below the laptop and a voxel box
  // inflates a surface by half its side. Voxels in the laptop's path through the slot (three
  // backgrounds): 402 at 5 mm / 1 point, 0 at 2.5 mm / 3 points; with the regions streaming (arm,
  // shadows), 3 points still let the laptop stick at the slot's lips in some runs, 4 did not in the
  // runs measured, while the front face keeps ~1270 voxels (of ~2270 at 3 points).
  double voxel_m = 0.0025;
  int min_points_per_voxel = 4;
  bool haptics = true;  // run the haptic loop (the rig below)
  // The arm and the user the haptic loop drives (haptic_rig.h); empty: MakeSimulatedRig (the
  // simulated WAM and user, what apps/local_station builds).
  HapticRigFactory haptic_rig;
  bool docking_user =
      true;  // the simulated user follows the site's docking cycle; else holds still
  // Haptic loop run time; 0: one docking cycle + 0.5 s. Longer: the cycle repeats (the session is
  // never idle) and the hand holds after the last whole cycle.
  double haptic_seconds = 0;
  // Head camera: "" = the site's (head_camera.dataset when its source is "dataset"); else a
  // recorded dataset with one camera. "none" turns the vision loop off.
  std::string head_dataset;
  bool head_realtime = true;  // play at the recorded rate; false: as fast as possible
  bool head_loop = true;
  std::string out_dir;       // overlay video and snapshots; empty: none written
  int snapshot_every = 120;  // overlay frames between PNG snapshots
  // Collaboration (issue 19): this user's state (head, held laptop, contact force, status, in the
  // shared world frame through the site's placement) published on tp_user_state at user_state_hz,
  // and the other stations' taken: their laptops drawn in the overlay (other_users.h), counted in
  // the report. 0: off.
  double user_state_hz = 100;
  // Testing: every received user state is held back this long (s) before it is used, a stand-in
  // for a one-way network delay (netem) on the user-state path where the kernel has no netem.
  double user_state_delay_s = 0;
  // The Foxglove live view (issue 18 part 5, transport/foxglove/foxglove_live_view.h): -1 off, 0
  // any free port, else the port; on foxglove_address (loopback unless the user says otherwise).
  int foxglove_port = -1;
  std::string foxglove_address = "127.0.0.1";
  bool quiet = false;  // no event lines on stderr
  void Check() const;  // throws InputError naming the field
  // The head dataset in effect ("" when none).
  std::string HeadDataset() const;
};

class Station {
 public:
  explicit Station(const StationOptions& options);  // validates; creates the DDS participant
  ~Station();
  Station(const Station&) = delete;
  Station& operator=(const Station&) = delete;

  // Starts the dds, builder, vision and overlay threads.
  void Start();
  // Waits until a collision model is built from at least `min_backgrounds` backgrounds; false on
  // timeout.
  bool WaitForModel(int min_backgrounds, double timeout_s);
  // Starts the haptic loop (the simulated user's path begins now). Needs a model.
  void StartHaptics();
  // True once the simulated user's path is over (plus a 0.5 s hold) and the loop stopped.
  bool HapticsDone() const { return haptics_done_.load(); }
  void Stop();

  StationReport Report() const;
  // The report as JSON (StationReportJson, session_report.h): summary statistics ({n, mean, min,
  // p50, p95, max}; null where a statistic has no samples) and the raw model-age, build and
  // vision-time samples.
  Json ReportJson() const;
  // What the report knows of the session (phases, cycles, the site's docked test, ...).
  const SessionDescription& session() const { return session_; }
  // Fig 9 trace as CSV (t, fx, fy, fz in robot frame, |F|, region, phase), every `every`-th tick.
  void WriteHapticCsv(const std::string& path, int every = 5) const;
  // The scene model's points inside the workspace (PLY), and the collision model's mesh (OBJ).
  void WriteModel(const std::string& ply_path, const std::string& obj_path) const;
  const SceneModel& scene() const { return scene_; }
  const StationOptions& options() const { return options_; }
  // The collision model mesh last built (copy), for checks.
  haptic::TriangleMesh LastModelMesh() const;
  // The Foxglove live view's port (-1 when off).
  int foxglove_port() const;

 private:
  void DdsThread();
  void BuilderThread();
  void HapticThread();
  void VisionThread();
  void OverlayThread();
  void UserStateThread();
  void LiveViewThread();
  void Event(const std::string& line);
  // Appends "t=..s line" to the report's `log` (node_events by default) and prints it unless quiet.
  void Event(const std::string& line, std::vector<std::string> StationReport::*log);
  // The arm's forward kinematics at a trace tick: robot_from_tool, the held object's axes the
  // world's (the 4-DOF arm has no wrist; the contact renders translation only).
  Rigid3d ToolPoseAt(const HapticSample& h) const;
  template <typename F>
  void PublishLive(F&& publish);
  static double Now();

  StationOptions options_;
  SceneModel scene_;
  std::unique_ptr<transport::DdsParticipant> participant_;
  std::unique_ptr<haptic::WamModel> wam_;
  HapticRig rig_;  // the device (and the simulated user, when there is one)
  std::unique_ptr<haptic::HapticController> controller_;
  sim::UserHand* hand_ = nullptr;  // rig_.hand's, or null
  std::unique_ptr<haptic::RtLoop> loop_;
  std::vector<HapticSample> trace_;  // preallocated; written by the haptic thread only
  std::atomic<long> trace_n_{0};
  std::atomic<long> fault_tick_{-1};  // the first tick with a fault latched (haptic thread)
  // What the loop saw at the tick a fault latched (written once by the haptic thread before it
  // publishes fault_tick_; read after): for the report's haptics.fault_detail.
  struct FaultSnapshot {
    haptic::DeviceState device;
    haptic::ContactState contact;
    long model_swaps = 0;
    double last_swap_t = 0;
  };
  FaultSnapshot fault_snapshot_;
  std::vector<double> phase_end_;  // hand segment ends (s)
  double run_s_ = 0;               // haptic loop run time (s of tick time)
  double cycle_s_ = 0;             // one docking cycle of the site's user path (s)

  std::atomic<bool> stop_{false}, haptics_started_{false}, haptics_done_{false};
  std::atomic<long> swaps_seen_{0};
  std::atomic<double> last_swap_t_{0};
  std::atomic<double> haptic_t0_{0};  // Now() when the haptic loop started
  std::atomic<int64_t> models_built_{0};
  std::atomic<int> backgrounds_in_model_{0};
  double t0_ = 0;

  mutable std::mutex mu_;  // guards report_ (non-RT threads only)
  std::condition_variable cv_;
  StationReport report_;
  std::unique_ptr<ModelBuilder> builder_;            // the builder thread's stage
  const WorldModel* world_ = nullptr;                // builder_'s (snapshot(): any thread)
  std::shared_ptr<const WorldSnapshot> last_world_;  // the latest with geometry (mu_)
  SessionDescription session_;

  // Vision -> overlay hand-off (non-RT).
  struct VisionResult;
  class ArmToolSource;
  std::unique_ptr<VisionResult> vision_result_;
  uint64_t vision_seq_ = 0;

  // Collaboration and the live view (non-RT threads; others_ under mu_).
  std::unique_ptr<transport::UserStatePublisher> user_pub_;
  std::unique_ptr<OtherUsers> others_;
  // The loop's forces from the other users' objects, for the user-state thread (seqlock).
  std::unique_ptr<UserForceBoard> user_forces_;
  std::unique_ptr<transport::foxglove::FoxgloveLiveView> live_view_;
  std::atomic<int64_t> live_errors_{0};

  std::thread dds_thread_, builder_thread_, haptic_thread_, vision_thread_, overlay_thread_;
  std::thread user_thread_, live_thread_;
};

}  // namespace tp::station
