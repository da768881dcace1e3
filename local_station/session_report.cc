#include "local_station/session_report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/check.h"
#include "core/report_json.h"
#include "haptic_ctrl/haptic_controller.h"

namespace tp::station {

const char* CycleOutcomeName(CycleOutcome o) {
  switch (o) {
    case CycleOutcome::kDocked:
      return "docked";
    case CycleOutcome::kBlocked:
      return "blocked";
    case CycleOutcome::kFault:
      return "fault";
    case CycleOutcome::kGaveUp:
      return "gave up";
    case CycleOutcome::kIncomplete:
      return "incomplete";
  }
  return "?";
}

namespace {

// The phase at a path time (the first whose end lies after it), "end" past the last.
std::string PhaseAt(const SessionDescription& d, double path_t) {
  for (size_t i = 0; i < d.phase_end_s.size() && i < d.phases.size(); ++i)
    if (path_t < d.phase_end_s[i]) return d.phases[i];
  return "end";
}

}  // namespace

TraceAnalysis AnalyzeTrace(const HapticSample* trace, long n, long fault_tick, uint32_t faults,
                           const sim::UserPathStats& user, const SessionDescription& d) {
  TraceAnalysis a;
  const size_t np = d.phases.size();
  a.phase_max_force_n.assign(np, 0.0);
  a.phase_contact_ticks.assign(np, 0);
  a.phase_region_ticks.assign(np, std::array<int, haptic::kNumRegions>{});
  a.phase_end_x_in_world.assign(np, Eigen::Vector3d::Zero());
  const Rigid3d world_from_robot = d.robot_from_world.Inverse();
  if (n > 0) a.final_x_in_station = world_from_robot * trace[n - 1].x_in_robot.cast<double>();
  const int axis = d.docked_axis;
  // The residual free-space force: what the user's hand applies (the handle's force sensor) on
  // the ticks without contact force, with the identified compensation in use: the arm's
  // inertia plus what the compensation misses (sim/free_space_residual.h measures the parts).
  for (long k = 0; k < n; ++k)
    if (trace[k].force_in_robot.norm() == 0.0f)
      a.free_space_hand_force_n.push_back(trace[k].hand_force_in_robot.norm());
  const int cycles = d.cycles;
  a.felt_touch_t.assign(std::max(1, cycles), -1.0);
  a.cycle_max_coord.assign(cycles, -std::numeric_limits<double>::infinity());
  a.cycle_max_x.assign(cycles, Eigen::Vector3d::Zero());
  a.cycle_complete.assign(cycles, false);
  // Cycles on the user's path clock (a user who stood still did not start the next cycle).
  const double t_last = n > 0 ? trace[n - 1].path_t : 0.0;
  for (int c = 0; c < cycles; ++c) a.cycle_complete[c] = t_last >= (c + 1) * d.cycle_s - 1e-3;
  a.fault_t = fault_tick >= 0 ? fault_tick / d.rate_hz : -1.0;
  bool in_user_contact = false;
  for (long k = 0; k < n; ++k) {
    const HapticSample& h = trace[k];
    // Contact with the other users' objects (issue 19): episodes, time and the largest force.
    const double fu = h.user_force_in_robot.norm();
    const bool touching = h.user_contacts > 0 && fu > kContactForceN;
    if (touching) {
      if (!in_user_contact) {
        ++a.user_contact_episodes;
        if (a.user_contact_first_t < 0) a.user_contact_first_t = h.t;
      }
      a.user_contact_s += 1.0 / d.rate_hz;
      a.user_contact_max_force_n = std::max(a.user_contact_max_force_n, fu);
    }
    in_user_contact = touching;
    if (cycles > 0 && d.cycle_s > 0) {
      const int c = std::min(cycles - 1, static_cast<int>(h.path_t / d.cycle_s));
      // Felt on the path clock, as the head-camera sequence (and so the seen contact) runs.
      // The remote scene's part only: a touch of another user's object is not the dock's.
      if (a.felt_touch_t[c] < 0 &&
          (h.force_in_robot - h.user_force_in_robot).norm() > kContactForceN)
        a.felt_touch_t[c] = h.path_t;
      const Eigen::Vector3d xw = world_from_robot * h.x_in_robot.cast<double>();
      if (xw[axis] > a.cycle_max_coord[c]) {
        a.cycle_max_coord[c] = xw[axis];
        a.cycle_max_x[c] = xw;
      }
    }
    if (h.phase < 0 || static_cast<size_t>(h.phase) >= np) continue;
    a.phase_end_x_in_world[h.phase] = world_from_robot * h.x_in_robot.cast<double>();
    ++a.phase_region_ticks[h.phase][h.region];
    const double f = h.force_in_robot.norm();
    a.phase_max_force_n[h.phase] = std::max(a.phase_max_force_n[h.phase], f);
    if (f > kContactForceN) ++a.phase_contact_ticks[h.phase];
  }
  // Outcomes. The cycle of the first faulted tick (on the path clock) and of the give-up.
  a.fault_cycle = fault_tick >= 0 && fault_tick < n && d.cycle_s > 0 && cycles > 0
                      ? std::min(cycles - 1, static_cast<int>(trace[fault_tick].path_t / d.cycle_s))
                      : -1;
  a.gave_up_cycle =
      user.gave_up && d.cycle_s > 0 ? static_cast<int>(user.gave_up_path_t / d.cycle_s) : -1;
  const char* axes = "xyz";
  const std::string fault_names = haptic::FaultNames(faults);
  for (int c = 0; c < cycles; ++c) {
    const Eigen::Vector3d& x = a.cycle_max_x[c];
    std::ostringstream why;
    CycleOutcome o;
    if (c == a.fault_cycle) {
      o = CycleOutcome::kFault;
      why << "fault: " << fault_names << " latched at t = " << a.fault_t
          << " s; the arm stopped there";
    } else if (c == a.gave_up_cycle) {
      o = CycleOutcome::kGaveUp;
      why << "gave up: the laptop stood still for " << user.longest_stall_s << " s (path time "
          << user.gave_up_path_t << " s, phase " << PhaseAt(d, user.gave_up_path_t)
          << "); the user eased off and held the laptop there";
    } else if (!a.cycle_complete[c]) {
      o = CycleOutcome::kIncomplete;
      why << "incomplete: the session ended before the cycle did";
    } else if (a.cycle_max_coord[c] > d.docked_above) {
      o = CycleOutcome::kDocked;
      why << "docked";
      ++a.docked_cycles;
    } else {
      o = CycleOutcome::kBlocked;
      why << "blocked: the laptop got no further than world (" << x.x() << ", " << x.y() << ", "
          << x.z() << ") m (" << axes[std::clamp(d.docked_axis, 0, 2)] << " <= " << d.docked_above
          << "); the user pushed up to " << d.user_max_force << " N and stopped there";
    }
    a.cycle_outcome.push_back(o);
    a.cycle_outcome_text.push_back(why.str());
  }
  std::ostringstream outcome;
  int complete = 0;
  for (int c = 0; c < cycles; ++c) complete += a.cycle_complete[c];
  if (complete == 0)
    outcome << "incomplete: no docking cycle ran to its end";
  else if (a.docked_cycles == complete)
    outcome << "docked";
  else
    outcome << "not docked in " << (complete - a.docked_cycles) << " of " << complete
            << " cycles (haptics.cycles says why)";
  if (faults != haptic::kFaultNone)
    outcome << "; fault " << fault_names << " at t = " << a.fault_t << " s";
  else if (user.gave_up)
    outcome << "; the user gave up in cycle " << a.gave_up_cycle + 1;
  a.docking_outcome = outcome.str();
  return a;
}

void ApplyTraceAnalysis(const TraceAnalysis& a, StationReport* r) {
  r->phase_max_force_n = a.phase_max_force_n;
  r->phase_contact_ticks = a.phase_contact_ticks;
  r->phase_region_ticks = a.phase_region_ticks;
  r->phase_end_x_in_world = a.phase_end_x_in_world;
  r->free_space_hand_force_n = a.free_space_hand_force_n;
  r->final_x_in_station = a.final_x_in_station;
  r->felt_touch_t = a.felt_touch_t;
  r->cycle_max_coord = a.cycle_max_coord;
  r->cycle_max_x = a.cycle_max_x;
  r->cycle_complete = a.cycle_complete;
  r->fault_t = a.fault_t;
  r->fault_cycle = a.fault_cycle;
  r->gave_up_cycle = a.gave_up_cycle;
  r->cycle_outcome = a.cycle_outcome_text;
  r->docked_cycles = a.docked_cycles;
  r->docking_outcome = a.docking_outcome;
  r->user_contact_episodes = a.user_contact_episodes;
  r->user_contact_s = a.user_contact_s;
  r->user_contact_max_force_n = a.user_contact_max_force_n;
  r->user_contact_first_t = a.user_contact_first_t;
}

std::vector<SeenFelt> SeenFeltGaps(const std::vector<double>& seen_t,
                                   const std::vector<double>& drawn_t,
                                   const std::vector<double>& felt_t, double fps) {
  auto frame = [&](double t) { return static_cast<long>(std::floor(t * fps + 1e-9)); };
  std::vector<SeenFelt> out;
  const size_t nc = std::min(seen_t.size(), felt_t.size());
  for (size_t c = 0; c < nc; ++c) {
    SeenFelt e;
    e.felt_t = felt_t[c];
    e.seen_t = seen_t[c];
    e.drawn_t = c < drawn_t.size() ? drawn_t[c] : -1.0;
    const bool felt = e.felt_t >= 0 && fps > 0;
    e.has_gap = felt && e.seen_t >= 0;
    if (e.has_gap) e.gap_frames = frame(e.seen_t) - frame(e.felt_t);
    e.has_drawn_gap = felt && e.drawn_t >= 0;
    if (e.has_drawn_gap) e.drawn_gap_frames = frame(e.drawn_t) - frame(e.felt_t);
    out.push_back(e);
  }
  return out;
}

bool WorstGap(const std::vector<SeenFelt>& cycles, long* gap) {
  bool any = false;
  for (const SeenFelt& e : cycles)
    if (e.has_gap && (!any || std::labs(e.gap_frames) > std::labs(*gap))) {
      *gap = e.gap_frames;
      any = true;
    }
  return any;
}

Json StationReportJson(const StationReport& r, const SessionDescription& d) {
  Json j;
  j["name"] = d.name;
  Json& scene = j["scene"];
  scene["regions_received"] = r.regions_received;
  scene["backgrounds_received"] = r.backgrounds_received;
  scene["removed_received"] = r.removed_received;
  scene["transport_rejected"] = r.transport_rejected;
  scene["model_rejected"] = r.model_rejected;
  scene["background_repeats"] = r.background_repeats;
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
  model["voxel_m"] = d.voxel_m;
  model["min_points_per_voxel"] = d.min_points_per_voxel;
  model["build_ms"] = SummaryJson(r.build_s, 1e3);
  model["age_ms"] = SummaryJson(r.model_age_s, 1e3);
  model["station_age_ms"] = SummaryJson(r.station_age_s, 1e3);
  model["wire_latency_ms"] = SummaryJson(r.wire_latency_s, 1e3);
  // The model age from capture, in its parts (issue 14 part 5): capture (the node's wall-clock
  // stamp) -> take at this station -> collision model in use in the haptic loop. Per model swapped
  // in, for its newest region; regions without a capture stamp are left out of the capture parts.
  model["capture_to_in_use_ms"] = SummaryJson(r.capture_to_in_use_s, 1e3);
  model["capture_to_take_ms"] = SummaryJson(r.capture_to_take_s, 1e3);
  model["receive_to_in_use_ms"] = SummaryJson(r.station_age_s, 1e3);
  model["age_ms_samples"] = SamplesJson(r.model_age_s, 1e3);
  model["build_ms_samples"] = SamplesJson(r.build_s, 1e3);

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
  haptics["fault_detail"] = r.fault_detail;
  haptics["compensation"] = d.compensation;
  haptics["free_space_hand_force_n"] = SummaryJson(r.free_space_hand_force_n, 1.0);
  Json phases = Json::array();
  for (size_t i = 0; i < r.phases.size(); ++i) {
    Json ph;
    ph["name"] = r.phases[i];
    ph["end_s"] = r.phase_end_s[i];
    if (i < r.phase_max_force_n.size()) {
      ph["max_force_n"] = r.phase_max_force_n[i];
      ph["end_laptop_in_world"] = Vec3Json(r.phase_end_x_in_world[i]);
      ph["contact_ticks"] = r.phase_contact_ticks[i];
      Json& ticks = ph["region_ticks"];
      for (int g = 0; g < haptic::kNumRegions; ++g)
        ticks[haptic::RegionName(static_cast<haptic::Region>(g))] = r.phase_region_ticks[i][g];
    }
    phases.push_back(std::move(ph));
  }
  haptics["phases"] = std::move(phases);
  haptics["final_laptop_in_station"] = Vec3Json(r.final_x_in_station);
  if (d.docking_user && r.haptics_ran) {
    // Per cycle: docked when the laptop's centre got past the site's threshold along its axis
    // (docking_site.yaml: past the slot's entrance half); else the user stopped short, and why.
    Json cycles = Json::array();
    for (int c = 0; c < r.cycles && c < static_cast<int>(r.cycle_outcome.size()); ++c)
      cycles.push_back(
          {{"cycle", c + 1},
           {"max_coordinate_m", OrNull(std::isfinite(r.cycle_max_coord[c]), r.cycle_max_coord[c])},
           {"outcome", r.cycle_outcome[c]}});
    haptics["cycles"] = std::move(cycles);
    haptics["docked_cycles"] = r.docked_cycles;
    haptics["docking_outcome"] = r.docking_outcome;
    Json& user = haptics["user"];
    user["waits_for_tool"] = d.user_waits_for_tool;
    user["stalls"] = r.user.stalls;
    user["stalled_s"] = r.user.stalled_s;
    user["longest_stall_s"] = r.user.longest_stall_s;
    user["first_stall_path_t"] = OrNull(r.user.first_stall_path_t >= 0, r.user.first_stall_path_t);
    user["gave_up"] = r.user.gave_up;
    user["gave_up_path_t"] = OrNull(r.user.gave_up, r.user.gave_up_path_t);
    haptics["fault_t"] = OrNull(r.fault_t >= 0, r.fault_t);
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
  vision["ms_samples"] = SamplesJson(r.vision_ms, 1);
  Json& prediction = vision["prediction"];
  prediction["stale_mm"] = SummaryJson(r.pred_err_stale_mm, 1);
  prediction["predicted_mm"] = SummaryJson(r.pred_err_pred_mm, 1);
  prediction["stale_deg"] = SummaryJson(r.pred_err_stale_deg, 1);
  prediction["predicted_deg"] = SummaryJson(r.pred_err_pred_deg, 1);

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
  overlay["ms"] = SummaryJson(r.overlay_ms, 1.0);
  overlay["contact_snapshot"] = r.contact_snapshot;
  // Seen and felt: per cycle, the first contact force and the first overlay frame showing the
  // laptop touching the model, in head-camera frames of the session clock (frame = floor(t fps)).
  {
    const std::vector<SeenFelt> sf =
        SeenFeltGaps(r.seen_touch_t, r.drawn_touch_t, r.felt_touch_t, r.head_fps);
    Json cycles = Json::array();
    for (size_t c = 0; c < sf.size(); ++c) {
      const SeenFelt& s = sf[c];
      Json e;
      e["cycle"] = static_cast<int>(c) + 1;
      e["felt_t"] = OrNull(s.felt_t >= 0, s.felt_t);
      e["seen_t"] = OrNull(s.seen_t >= 0, s.seen_t);
      e["drawn_t"] = OrNull(s.drawn_t >= 0, s.drawn_t);
      e["gap_frames"] = s.has_gap ? Json(s.gap_frames) : Json(nullptr);
      e["drawn_gap_frames"] = s.has_drawn_gap ? Json(s.drawn_gap_frames) : Json(nullptr);
      cycles.push_back(std::move(e));
    }
    j["seen_felt"] = std::move(cycles);
    long worst = 0;
    // The largest |gap| over the cycles (signed); null: none.
    j["seen_felt_gap_frames"] = WorstGap(sf, &worst) ? Json(worst) : Json(nullptr);
  }
  overlay["video"] = r.video;
  overlay["snapshots"] = r.snapshots;
  overlay["other_users_drawn_frames"] = r.other_users_drawn_frames;

  Json& users = j["user_state"];
  users["published"] = r.user_states_published;
  users["refused"] = r.user_states_refused;
  users["received"] = Json::object();
  for (const auto& [k, v] : r.user_states_received) users["received"][k] = v;
  // Publish to use (the injected hold-back included).
  users["latency_ms"] = SummaryJson(r.user_state_latency_s, 1e3);
  users["injected_delay_ms"] = 1e3 * r.user_state_delay_s;
  users["rejected"] = r.user_states_rejected;
  users["rejected_by_reason"] = Json::object();
  for (const auto& [k, v] : r.user_states_rejected_by_reason) users["rejected_by_reason"][k] = v;
  users["events"] = r.user_events;
  // Touch between the users (issue 19 parts 2 and 4).
  Json& uc = j["user_contact"];
  uc["episodes"] = r.user_contact_episodes;
  uc["contact_s"] = r.user_contact_s;
  uc["max_force_n"] = r.user_contact_max_force_n;
  uc["first_t"] = OrNull(r.user_contact_first_t >= 0, r.user_contact_first_t);
  uc["passivity_controller_ticks"] = r.obstacle_pc_ticks;
  uc["obstacles_stale_dropped"] = r.obstacle_stale_drops;
  uc["obstacles_removed"] = r.obstacle_removed_drops;
  uc["obstacles_refused"] = r.obstacles_refused;
  {
    // Mismatch |F_mine + F_theirs| (equal and opposite: 0) over the pairs in which either side
    // feels more than kContactForceN, and over those in which both do (steady contact, where the
    // delay's onset and release transients are left out); relative to the larger force there.
    std::vector<double> any, both, relative, t, mine, theirs, mismatch;
    for (const StationReport::ForcePair& p : r.user_force_pairs) {
      const double a = p.mine.norm(), b = p.theirs.norm(), m = (p.mine + p.theirs).norm();
      t.push_back(p.t);
      mine.push_back(a);
      theirs.push_back(b);
      mismatch.push_back(m);
      if (std::max(a, b) <= kContactForceN) continue;
      any.push_back(m);
      if (std::min(a, b) > kContactForceN) {
        both.push_back(m);
        relative.push_back(m / std::max(a, b));
      }
    }
    uc["force_pairs"] = static_cast<int64_t>(r.user_force_pairs.size());
    uc["force_pairs_unmatched"] = r.user_force_pairs_unmatched;
    uc["force_mismatch_n"] = SummaryJson(any);
    uc["force_mismatch_steady_n"] = SummaryJson(both);
    uc["force_mismatch_steady_relative"] = SummaryJson(relative);
    uc["pairs"]["t"] = SamplesJson(t);
    uc["pairs"]["mine_n"] = SamplesJson(mine);
    uc["pairs"]["theirs_n"] = SamplesJson(theirs);
    uc["pairs"]["mismatch_n"] = SamplesJson(mismatch);
  }
  Json& live = j["foxglove"];
  live["port"] = r.foxglove_port;
  live["published"] = r.foxglove_published;
  live["errors"] = r.foxglove_errors;
  return j;
}

void WriteHapticCsv(const std::string& path, const HapticSample* trace, long n,
                    const std::vector<std::string>& phases, const Rigid3d& robot_from_world,
                    int every) {
  std::ofstream f(path);
  TP_THROW_UNLESS(f.good(), path << ": cannot write");
  f << "t,wall_t,fx,fy,fz,f,x_station,y_station,z_station,depth,region,phase,path_t,f_user,"
       "user_contacts\n";
  const Rigid3d station_from_robot = robot_from_world.Inverse();
  f.precision(6);
  f << std::fixed;
  for (long k = 0; k < n; k += std::max(1, every)) {
    const HapticSample& h = trace[k];
    f << h.t << "," << h.wall_t << "," << h.force_in_robot.x() << "," << h.force_in_robot.y() << ","
      << h.force_in_robot.z() << "," << h.force_in_robot.norm() << ",";
    const Eigen::Vector3d x = station_from_robot * h.x_in_robot.cast<double>();
    f << x.x() << "," << x.y() << "," << x.z() << "," << h.depth << ","
      << haptic::RegionName(static_cast<haptic::Region>(h.region)) << ","
      << (h.phase >= 0 && h.phase < static_cast<int>(phases.size()) ? phases[h.phase] : "end")
      << "," << h.path_t << "," << h.user_force_in_robot.norm() << ","
      << static_cast<int>(h.user_contacts) << "\n";
  }
  TP_THROW_UNLESS(f.good(), path << ": write failed");
}

}  // namespace tp::station
