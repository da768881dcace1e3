// The station's report stage (issue 14 part 6): what the session traced, analysed and written.
//
//   HapticSample   one haptic tick as the loop's observer traces it (preallocated, Fig 9 data);
//   StationReport  the whole session's counts and samples (the stages' and the runners');
//   AnalyzeTrace   a PURE function of the trace and the session's description: per phase (max
//                  force, contact ticks, region ticks, where the laptop ended), per cycle on the
//                  user's path clock (furthest point along the site's docked axis, complete or
//                  not, the outcome: docked / blocked / fault / gave up / incomplete), the felt
//                  contact per cycle, the residual free-space hand force, the fault's time;
//   SeenFeltGaps   per cycle, the seen / drawn contact against the felt one in head-camera frames;
//   StationReportJson  the report as JSON (station.json; scripts/make_report.py reads it), with
//                  the shared distribution / sample writers of core/report_json.h;
//   WriteHapticCsv the trace as CSV (t, wall_t, forces, laptop in station frame, region, phase).
// No threads, no clocks: the tests feed synthetic traces with known answers.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "calib/rigid_transform.h"
#include "core/json.h"
#include "haptic_ctrl/contact_config.h"
#include "haptic_ctrl/rt_loop.h"
#include "sim/docking_scenario.h"

namespace tp::station {

// One haptic tick as traced (Fig 9 data).
struct HapticSample {
  double t = 0;  // s of simulated time (ticks x period) since the loop started
  // s on the user's path clock (sim::UserHand::PathTime: = t unless the user stood still waiting
  // for the laptop); phases, cycles and the head-camera sequence run on it.
  double path_t = 0;
  float wall_t = 0;  // s of CLOCK_MONOTONIC since the loop started
  Eigen::Vector3f force_in_robot = Eigen::Vector3f::Zero();
  Eigen::Vector3f x_in_robot = Eigen::Vector3f::Zero();
  Eigen::Vector3f hand_force_in_robot = Eigen::Vector3f::Zero();  // the handle's force sensor
  // The part of force_in_robot from the other users' objects (moving obstacles, issue 19).
  Eigen::Vector3f user_force_in_robot = Eigen::Vector3f::Zero();
  float depth = 0;
  int8_t region = 0;  // haptic::Region
  int8_t phase = -1;  // index into the hand's path (-1 after its end)
  uint8_t constraints = 0;
  uint8_t user_contacts = 0;  // other users' objects in contact
};

struct StationReport {
  // Scene and transport.
  int64_t regions_received = 0, backgrounds_received = 0, removed_received = 0;
  int64_t transport_rejected = 0, model_rejected = 0;
  int64_t background_repeats = 0;  // backgrounds received again unchanged (no rebuild)
  std::map<std::string, int64_t> model_rejected_by_reason;
  std::map<std::string, bool> nodes_alive;
  std::vector<std::string> node_events;           // "t=..s t0 lost (keeping model v12)", "t0 back"
  std::map<std::string, double> node_latency_ms;  // remote capture -> emit (NodeStatus)
  // Builder.
  int64_t models_built = 0, models_in_use = 0, build_failures = 0, models_swapped = 0;
  std::vector<double> build_s, model_age_s, station_age_s, wire_latency_s;
  std::vector<double> capture_to_take_s, capture_to_in_use_s;  // regions with a capture stamp
  int model_triangles = 0, model_points = 0, model_voxels = 0;
  int pieces = 0;              // world-model pieces (backgrounds + live regions)
  int64_t pieces_rebuilt = 0;  // piece builds over the session (a region update rebuilds one)
  std::string last_build_failure;
  // Haptics.
  bool haptics_ran = false;
  haptic::LoopStats loop;
  bool realtime_priority = false;  // SCHED_FIFO granted to the haptic thread
  uint32_t faults = 0;
  std::vector<std::string> phases;  // the hand's path phases
  std::vector<double> phase_end_s;
  std::vector<double> phase_max_force_n;        // per phase, max |F| while in it
  std::vector<int> phase_contact_ticks;         // ticks with |F| > 0.5 N
  std::vector<double> free_space_hand_force_n;  // |hand force| on ticks without contact force
  std::vector<std::array<int, haptic::kNumRegions>>
      phase_region_ticks;                                        // per phase, ticks per region
  Eigen::Vector3d final_x_in_station = Eigen::Vector3d::Zero();  // the laptop centre at the end
  // Per phase: the laptop centre (world frame) at the phase's last tick.
  std::vector<Eigen::Vector3d> phase_end_x_in_world;
  int cycles = 0;  // docking cycles in the user's path
  // Per cycle: the laptop centre's furthest world coordinate along the site's docked axis, and
  // where it was then (world frame).
  std::vector<double> cycle_max_coord;
  std::vector<Eigen::Vector3d> cycle_max_x;
  std::vector<bool> cycle_complete;  // the loop ran to the cycle's end
  // The user's path clock (sim::UserPathStats): stalls, and the give-up if any.
  sim::UserPathStats user;
  // The first tick with a fault latched (s of session time; -1: none), and its cycle.
  double fault_t = -1;
  int fault_cycle = -1;    // on the path clock; -1: none
  int gave_up_cycle = -1;  // the cycle the user gave up in; -1: none
  // Per cycle, the outcome as the report writes it ("docked", "blocked: ...", "fault: ...",
  // "gave up: ...", "incomplete: ..."), the docked count and the session's outcome.
  std::vector<std::string> cycle_outcome;
  int docked_cycles = 0;
  std::string docking_outcome;
  double hand_duration_s = 0;
  // Vision and overlay.
  int64_t vision_frames = 0, vision_skipped = 0, vision_tracked = 0, vision_posed = 0;
  int64_t vision_dropped = 0;  // head frames the vision loop was too slow for (session clock)
  std::string vision_last_skip;
  double vision_seconds = 0, vision_ms_mean = 0, vision_ms_p95 = 0;
  std::vector<double> vision_ms;  // per frame: tracking + pose
  std::vector<double> pred_err_stale_mm, pred_err_pred_mm, pred_err_stale_deg, pred_err_pred_deg;
  int64_t overlay_frames = 0, overlay_rebuilds = 0, overlay_stale = 0, overlay_piece_errors = 0;
  std::vector<double> overlay_ms;    // per stereo frame (live path)
  int64_t overlay_model_pixels = 0;  // left-eye pixels showing the remote model, summed
  int overlay_pieces = 0;
  int64_t overlay_triangles = 0;
  std::string contact_snapshot;  // the first overlay frame showing contact (cycle 1)
  // Seen and felt (issue 14 part 3), per docking cycle, on the user's path clock: the time of the
  // first tick with contact force (|F| > 0.5 N); of the first head-camera frame in which the
  // laptop as the overlay draws it (the arm's pose of that frame) overlaps the model as the
  // overlay draws it (the newest world snapshot: the pieces the haptic loop touches); and of the
  // first overlay frame actually drawn so (the overlay draws a subset of the head frames when it
  // runs slower than the camera). -1 where none.
  std::vector<double> seen_touch_t;   // filled by the vision thread, every frame it takes
  std::vector<double> drawn_touch_t;  // filled by the overlay thread
  std::vector<double> felt_touch_t;   // from the trace (Report)
  double head_fps = 0;
  double overlay_seconds = 0, overlay_ms_mean = 0;
  std::vector<std::string> snapshots;  // file names in out_dir
  std::string video;
  // Collaboration (issue 19): this user's state published on tp_user_state, the other users'
  // taken (publish -> take on this host's monotonic clock), rejected per reason, and their
  // liveliness events; the other users' boxes drawn in the overlay.
  int64_t user_states_published = 0, user_states_refused = 0;
  std::map<std::string, int64_t> user_states_received;  // per other station
  std::vector<double> user_state_latency_s;
  int64_t user_states_rejected = 0;
  double user_state_delay_s = 0;  // injected hold-back (StationOptions::user_state_delay_s)
  std::map<std::string, int64_t> user_states_rejected_by_reason;
  std::vector<std::string> user_events;  // "t=3.2s station2 seen", "t=40.1s station2 lost"
  int64_t other_users_drawn_frames = 0;  // overlay frames that drew at least one other user
  // Touch (the trace analysis: TraceAnalysis's fields of the same names).
  int user_contact_episodes = 0;
  double user_contact_s = 0, user_contact_max_force_n = 0, user_contact_first_t = -1;
  // Equal and opposite: per state received from another station while either touches the other,
  // the force this user's object felt from it and the force that station's object felt from this
  // one (its user_contacts), at that station's measured time (this side's force interpolated
  // between its own published states), world frame.
  struct ForcePair {
    double t = 0;  // s since the haptic loop started (HapticSample::wall_t's clock)
    std::string station;
    Eigen::Vector3d mine = Eigen::Vector3d::Zero(), theirs = Eigen::Vector3d::Zero();
  };
  std::vector<ForcePair> user_force_pairs;
  int64_t user_force_pairs_unmatched = 0;  // a state outside this side's history (not paired)
  // The controller's moving obstacles (moving_obstacles.h): ticks its passivity controller acted
  // (summed over obstacles), obstacles dropped stale or absent, boxes refused (capacity, invalid).
  int64_t obstacle_pc_ticks = 0, obstacle_stale_drops = 0, obstacle_removed_drops = 0;
  int64_t obstacles_refused = 0;
  // The Foxglove live view (issue 18 part 5): port served (-1: off), messages published, errors.
  int foxglove_port = -1;
  Json fault_detail;  // the tick a fault latched (Station::Report); null when none
  int64_t foxglove_published = 0, foxglove_errors = 0;
};

// What the trace analysis and the report need to know about the session (from the site and the
// station's options; SessionDescriptionOf in station.cc).
struct SessionDescription {
  std::string name = "station";
  std::vector<std::string> phases;   // the user's path phases
  std::vector<double> phase_end_s;   // on the path clock
  int cycles = 0;                    // docking cycles in the path (0: no docking user)
  double cycle_s = 0;                // one cycle's length on the path clock
  double rate_hz = 1000;             // haptic ticks per second (fault tick -> time)
  Rigid3d robot_from_world;          // the site's one placement
  int docked_axis = 1;               // the site's docked test: coordinate `axis` of the laptop's
  double docked_above = 0;           //   centre (world frame) above `docked_above`
  double user_max_force = 25;        // N, for the blocked outcome's text
  bool user_waits_for_tool = false;  // the site's user_lead_stop is finite
  bool docking_user = true;
  std::string compensation;  // the identified compensation's file
  double voxel_m = 0.0025;
  int min_points_per_voxel = 4;
};

enum class CycleOutcome { kDocked, kBlocked, kFault, kGaveUp, kIncomplete };
const char* CycleOutcomeName(CycleOutcome o);

// The trace analysis (AnalyzeTrace); the fields are StationReport's of the same names.
struct TraceAnalysis {
  std::vector<double> phase_max_force_n;
  std::vector<int> phase_contact_ticks;
  std::vector<std::array<int, haptic::kNumRegions>> phase_region_ticks;
  std::vector<Eigen::Vector3d> phase_end_x_in_world;
  std::vector<double> free_space_hand_force_n;
  Eigen::Vector3d final_x_in_station = Eigen::Vector3d::Zero();
  std::vector<double> felt_touch_t;  // per cycle (at least one entry), -1 where none
  std::vector<double> cycle_max_coord;
  std::vector<Eigen::Vector3d> cycle_max_x;
  std::vector<bool> cycle_complete;
  std::vector<CycleOutcome> cycle_outcome;
  std::vector<std::string> cycle_outcome_text;  // the report's "outcome" strings
  int docked_cycles = 0;
  std::string docking_outcome;  // the report's haptics.docking_outcome
  double fault_t = -1;          // s of tick time; -1: none
  int fault_cycle = -1;         // on the path clock; -1: none
  int gave_up_cycle = -1;
  // The other users' objects (issue 19): ticks with one in contact and more than kContactForceN
  // from them; episodes are runs of such ticks.
  int user_contact_episodes = 0;
  double user_contact_s = 0, user_contact_max_force_n = 0;
  double user_contact_first_t = -1;  // s of tick time; -1: none
};

// Contact force threshold of the analysis (N): a tick with |F| above it is in contact.
constexpr double kContactForceN = 0.5;

// The trace's first `n` ticks. `fault_tick`: the first tick with a fault latched (-1: none);
// `faults` the latched mask; `user` the user's path statistics (the give-up).
TraceAnalysis AnalyzeTrace(const HapticSample* trace, long n, long fault_tick, uint32_t faults,
                           const sim::UserPathStats& user, const SessionDescription& session);
// Copies the analysis into the report's fields of the same names.
void ApplyTraceAnalysis(const TraceAnalysis& a, StationReport* r);

// Seen and felt per cycle: frames = floor(t fps + 1e-9); gap = frame(seen) - frame(felt), null
// (nullopt here: has_* false) where either is missing or fps <= 0.
struct SeenFelt {
  double felt_t = -1, seen_t = -1, drawn_t = -1;
  bool has_gap = false, has_drawn_gap = false;
  long gap_frames = 0, drawn_gap_frames = 0;
};
std::vector<SeenFelt> SeenFeltGaps(const std::vector<double>& seen_t,
                                   const std::vector<double>& drawn_t,
                                   const std::vector<double>& felt_t, double fps);
// The largest |gap_frames| over the cycles (signed); false when no cycle has one.
bool WorstGap(const std::vector<SeenFelt>& cycles, long* gap);

// The report as JSON (station.json). `r` has the trace analysis applied.
Json StationReportJson(const StationReport& r, const SessionDescription& session);

// The trace as CSV, every `every`-th tick (Fig 9):
// t,wall_t,fx,fy,fz,f,x_station,y_station,z_station,depth,region,phase,path_t,f_user,user_contacts
// (f_user: |the other users' part of the force|, user_contacts: their objects in contact)
void WriteHapticCsv(const std::string& path, const HapticSample* trace, long n,
                    const std::vector<std::string>& phases, const Rigid3d& robot_from_world,
                    int every = 5);

}  // namespace tp::station
