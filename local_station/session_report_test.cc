// The report stage on synthetic traces with known answers (session_report.h).
#include "local_station/session_report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <functional>

#include "core/check.h"
#include "core/test_support.h"
#include "haptic_ctrl/haptic_controller.h"

namespace tp::station {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using Vec3 = Eigen::Vector3d;

constexpr double kRate = 100;  // ticks per second of the synthetic traces
// Float storage of the trace (HapticSample keeps floats): positions within 1e-6 m.
constexpr double kFloatTol = 1e-6;

// Two cycles of 2 s, each "approach" (1 s) then "slide_in" (1 s); docked when the laptop's world
// y got above 0.05 m. The placement has a rotation (Rz 90 deg) so that a missed transform shows.
SessionDescription TwoCycles() {
  SessionDescription d;
  d.phases = {"approach", "slide_in", "approach", "slide_in"};
  d.phase_end_s = {1, 2, 3, 4};
  d.cycles = 2;
  d.cycle_s = 2;
  d.rate_hz = kRate;
  d.robot_from_world =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ())), Vec3(0.7, 0, -0.87));
  d.docked_axis = 1;
  d.docked_above = 0.05;
  d.user_max_force = 25;
  return d;
}

// A trace of `ticks` ticks at kRate (path clock = tick clock), the laptop at world_x(t), the
// contact force force(t) along robot x, the hand's sensor 0.3 N along z.
std::vector<HapticSample> Trace(const SessionDescription& d, long ticks,
                                const std::function<Vec3(double)>& world_x,
                                const std::function<double(double)>& force,
                                haptic::Region contact_region = haptic::Region::kInside) {
  std::vector<HapticSample> v(ticks);
  for (long k = 0; k < ticks; ++k) {
    HapticSample& h = v[k];
    h.t = h.path_t = k / kRate;
    h.x_in_robot = (d.robot_from_world * world_x(h.t)).cast<float>();
    const double f = force(h.t);
    h.force_in_robot = Eigen::Vector3f(static_cast<float>(f), 0, 0);
    h.hand_force_in_robot = Eigen::Vector3f(0, 0, 0.3f);
    h.region = static_cast<int8_t>(f > 0 ? contact_region : haptic::Region::kFree);
    h.phase = -1;
    for (size_t i = 0; i < d.phase_end_s.size(); ++i)
      if (h.path_t < d.phase_end_s[i]) {
        h.phase = static_cast<int8_t>(i);
        break;
      }
  }
  return v;
}

// Cycle 1 slides to y = 0.10 (docked), cycle 2 to y = 0.03 (blocked); contact force 2 N from
// t = 0.75 s to the end of cycle 1, and 4 N from t = 2.5 s to the end of cycle 2.
Vec3 DockThenBlock(double t) {
  const double c = std::fmod(t, 2.0), top = t < 2 ? 0.10 : 0.03;
  return Vec3(0.01, -0.2 + (top + 0.2) * std::min(1.0, c / 1.5), 0.05);
}
double ForceDockThenBlock(double t) { return (t >= 0.75 && t < 2) ? 2.0 : (t >= 2.5 ? 4.0 : 0); }

TEST(SessionReportTest, DockedCycleThenBlockedCycle) {
  const SessionDescription d = TwoCycles();
  const long n = 401;  // t = 0 .. 4.00 s: both cycles complete (path_t >= 4 - 1e-3)
  const auto trace = Trace(d, n, DockThenBlock, ForceDockThenBlock);
  const TraceAnalysis a = AnalyzeTrace(trace.data(), n, -1, haptic::kFaultNone, {}, d);
  ASSERT_EQ(a.cycle_outcome.size(), 2u);
  EXPECT_THAT(a.cycle_outcome, ElementsAre(CycleOutcome::kDocked, CycleOutcome::kBlocked));
  EXPECT_THAT(a.cycle_complete, ElementsAre(true, true));
  EXPECT_NEAR(a.cycle_max_coord[0], 0.10, kFloatTol);
  EXPECT_NEAR(a.cycle_max_coord[1], 0.03, kFloatTol);
  EXPECT_NEAR(a.cycle_max_x[1].x(), 0.01, kFloatTol);
  EXPECT_EQ(a.cycle_outcome_text[0], "docked");
  EXPECT_THAT(a.cycle_outcome_text[1], HasSubstr("blocked: the laptop got no further than world"));
  EXPECT_THAT(a.cycle_outcome_text[1], HasSubstr("(y <= 0.05); the user pushed up to 25 N"));
  EXPECT_EQ(a.docked_cycles, 1);
  EXPECT_EQ(a.docking_outcome, "not docked in 1 of 2 cycles (haptics.cycles says why)");
  // Felt: the first tick above 0.5 N in each cycle.
  EXPECT_THAT(a.felt_touch_t, ElementsAre(0.75, 2.5));
  // Phases: slide_in of cycle 1 has 2 N on its 100 ticks; approach of cycle 1 on t in [0.75, 1).
  // 4 N on cycle 2's ticks from 2.5 s: 50 of its approach's, all 100 of its slide_in's.
  EXPECT_THAT(a.phase_contact_ticks, ElementsAre(25, 100, 50, 100));
  EXPECT_THAT(a.phase_max_force_n, ElementsAre(2.0, 2.0, 4.0, 4.0));
  EXPECT_EQ(a.phase_region_ticks[1][static_cast<int>(haptic::Region::kInside)], 100);
  EXPECT_EQ(a.phase_region_ticks[2][static_cast<int>(haptic::Region::kFree)], 50);
  // Where each phase ended (its last tick), back in the world frame.
  EXPECT_NEAR(a.phase_end_x_in_world[1].y(), DockThenBlock(1.99).y(), kFloatTol);
  // The final position: the last tick (t = 4.00, cycle 3's start: y = -0.2) in the world frame.
  EXPECT_NEAR((a.final_x_in_station - DockThenBlock(4.0)).norm(), 0.0, kFloatTol);
  // Free space: the ticks without force (t in [0, 0.75) and [2.0, 2.5): 75 + 50), 0.3 N each.
  ASSERT_EQ(a.free_space_hand_force_n.size(), 125u);
  EXPECT_NEAR(a.free_space_hand_force_n.front(), 0.3, 1e-6);
  EXPECT_EQ(a.fault_t, -1);
  EXPECT_EQ(a.fault_cycle, -1);
}

TEST(SessionReportTest, FaultAtAKnownTick) {
  const SessionDescription d = TwoCycles();
  const long n = 401;
  const auto trace = Trace(d, n, DockThenBlock, ForceDockThenBlock);
  const uint32_t faults = haptic::kFaultVelocityLimit;
  const TraceAnalysis a = AnalyzeTrace(trace.data(), n, 250, faults, {}, d);
  EXPECT_DOUBLE_EQ(a.fault_t, 2.5);  // tick 250 at 100 Hz
  EXPECT_EQ(a.fault_cycle, 1);       // path time 2.5 s: cycle 2
  EXPECT_THAT(a.cycle_outcome, ElementsAre(CycleOutcome::kDocked, CycleOutcome::kFault));
  EXPECT_EQ(a.cycle_outcome_text[1], "fault: " + haptic::FaultNames(faults) +
                                         " latched at t = 2.5 s; the arm stopped there");
  EXPECT_EQ(a.docking_outcome, "not docked in 1 of 2 cycles (haptics.cycles says why); fault " +
                                   haptic::FaultNames(faults) + " at t = 2.5 s");
}

TEST(SessionReportTest, GiveUpNamesItsCycleAndPhase) {
  const SessionDescription d = TwoCycles();
  const long n = 401;
  const auto trace = Trace(d, n, DockThenBlock, ForceDockThenBlock);
  sim::UserPathStats user;
  user.gave_up = true;
  user.gave_up_path_t = 3.2;  // cycle 2, phase slide_in (path time in [3, 4))
  user.longest_stall_s = 1.5;
  const TraceAnalysis a = AnalyzeTrace(trace.data(), n, -1, haptic::kFaultNone, user, d);
  EXPECT_EQ(a.gave_up_cycle, 1);
  EXPECT_THAT(a.cycle_outcome, ElementsAre(CycleOutcome::kDocked, CycleOutcome::kGaveUp));
  EXPECT_EQ(a.cycle_outcome_text[1],
            "gave up: the laptop stood still for 1.5 s (path time 3.2 s, phase slide_in); the "
            "user eased off and held the laptop there");
  EXPECT_EQ(a.docking_outcome,
            "not docked in 1 of 2 cycles (haptics.cycles says why); the user gave up in cycle 2");
}

TEST(SessionReportTest, IncompleteLastCycle) {
  const SessionDescription d = TwoCycles();
  const long n = 301;  // ends at t = 3.00 s: cycle 2 not run to its end
  const auto trace = Trace(d, n, DockThenBlock, ForceDockThenBlock);
  const TraceAnalysis a = AnalyzeTrace(trace.data(), n, -1, haptic::kFaultNone, {}, d);
  EXPECT_THAT(a.cycle_complete, ElementsAre(true, false));
  EXPECT_THAT(a.cycle_outcome, ElementsAre(CycleOutcome::kDocked, CycleOutcome::kIncomplete));
  EXPECT_EQ(a.cycle_outcome_text[1], "incomplete: the session ended before the cycle did");
  EXPECT_EQ(a.docking_outcome, "docked");  // of the one complete cycle
  // No tick at all: nothing complete.
  const TraceAnalysis none = AnalyzeTrace(trace.data(), 0, -1, haptic::kFaultNone, {}, d);
  EXPECT_EQ(none.docking_outcome, "incomplete: no docking cycle ran to its end");
  EXPECT_THAT(none.felt_touch_t, ElementsAre(-1.0, -1.0));
}

TEST(SessionReportTest, SeenFeltGapOfExactlyKFrames) {
  const double fps = 30;
  // Cycle 1: felt at 1.00 s (frame 30), seen at 1.10 s (frame 33), drawn at 0.90 s (frame 27).
  // Cycle 2: seen, not felt. Cycle 3: felt at 5.02 s (frame 150), seen at 5.00 s (frame 150).
  const auto sf = SeenFeltGaps({1.10, 2.5, 5.00}, {0.90, -1, -1}, {1.00, -1, 5.02}, fps);
  ASSERT_EQ(sf.size(), 3u);
  EXPECT_TRUE(sf[0].has_gap);
  EXPECT_EQ(sf[0].gap_frames, 3);
  EXPECT_TRUE(sf[0].has_drawn_gap);
  EXPECT_EQ(sf[0].drawn_gap_frames, -3);
  EXPECT_FALSE(sf[1].has_gap);
  EXPECT_FALSE(sf[1].has_drawn_gap);
  EXPECT_TRUE(sf[2].has_gap);
  EXPECT_EQ(sf[2].gap_frames, 0);
  long worst = 0;
  ASSERT_TRUE(WorstGap(sf, &worst));
  EXPECT_EQ(worst, 3);
  // No frame rate: no gap.
  EXPECT_FALSE(SeenFeltGaps({1.1}, {}, {1.0}, 0)[0].has_gap);
  EXPECT_FALSE(WorstGap(SeenFeltGaps({1.1}, {}, {1.0}, 0), &worst));
  // Through the JSON: the worst gap and per cycle, nulls where missing.
  StationReport r;
  r.seen_touch_t = {1.10, 2.5, 5.00};
  r.drawn_touch_t = {0.90, -1, -1};
  r.felt_touch_t = {1.00, -1, 5.02};
  r.head_fps = fps;
  const Json j = StationReportJson(r, TwoCycles());
  EXPECT_EQ(j["seen_felt_gap_frames"].get<long>(), 3);
  EXPECT_EQ(j["seen_felt"][0]["gap_frames"].get<long>(), 3);
  EXPECT_EQ(j["seen_felt"][0]["drawn_gap_frames"].get<long>(), -3);
  EXPECT_TRUE(j["seen_felt"][1]["gap_frames"].is_null());
  EXPECT_TRUE(j["seen_felt"][1]["felt_t"].is_null());
}

TEST(SessionReportTest, JsonCarriesTheAnalysisUnderTheReportsKeys) {
  const SessionDescription d = TwoCycles();
  const long n = 401;
  const auto trace = Trace(d, n, DockThenBlock, ForceDockThenBlock);
  StationReport r;
  r.haptics_ran = true;
  r.cycles = 2;
  r.phases = d.phases;
  r.phase_end_s = d.phase_end_s;
  r.build_s = {0.010, 0.020};
  r.user_states_published = 4500;
  r.user_states_received["station2"] = 4400;
  r.user_state_latency_s = {0.001, 0.002, 0.003};
  r.user_states_rejected_by_reason["non_finite_pose"] = 2;
  r.user_states_rejected = 2;
  ApplyTraceAnalysis(AnalyzeTrace(trace.data(), n, -1, haptic::kFaultNone, {}, d), &r);
  const Json j = StationReportJson(r, d);
  std::vector<std::string> top;
  for (auto it = j.begin(); it != j.end(); ++it) top.push_back(it.key());
  EXPECT_THAT(top,
              ElementsAre("name", "scene", "model", "haptics", "vision", "overlay", "seen_felt",
                          "seen_felt_gap_frames", "user_state", "user_contact", "foxglove"));
  // Collaboration (issue 19) and the live view (issue 18 part 5).
  EXPECT_EQ(j["user_state"]["published"], 4500);
  EXPECT_EQ(j["user_state"]["received"]["station2"], 4400);
  EXPECT_NEAR(j["user_state"]["latency_ms"]["p50"].get<double>(), 2.0, 1e-9);
  EXPECT_EQ(j["user_state"]["rejected_by_reason"]["non_finite_pose"], 2);
  EXPECT_EQ(j["foxglove"]["port"], -1);
  EXPECT_TRUE(j["haptics"]["fault_detail"].is_null());
  EXPECT_EQ(j["haptics"]["docking_outcome"],
            "not docked in 1 of 2 cycles (haptics.cycles says why)");
  EXPECT_EQ(j["haptics"]["docked_cycles"], 1);
  EXPECT_EQ(j["haptics"]["cycles"][1]["outcome"], r.cycle_outcome[1]);
  EXPECT_NEAR(j["haptics"]["cycles"][0]["max_coordinate_m"].get<double>(), 0.10, kFloatTol);
  EXPECT_EQ(j["haptics"]["phases"][1]["contact_ticks"], 100);
  EXPECT_EQ(j["haptics"]["phases"][1]["region_ticks"]["inside"], 100);
  EXPECT_TRUE(j["haptics"]["fault_t"].is_null());
  EXPECT_NEAR(j["model"]["build_ms"]["p50"].get<double>(), 15.0, 1e-9);
  EXPECT_EQ(j["model"]["build_ms_samples"].size(), 2u);
  EXPECT_TRUE(std::isnan(j["model"]["age_ms"]["p95"].get<double>()));  // no sample: null
  EXPECT_EQ(DumpJson(j["model"]["age_ms"], -1),
            R"({"n":0,"mean":null,"min":null,"p50":null,"p95":null,"max":null})");
  // Without a docking user the cycle keys are absent, as before.
  SessionDescription hold = d;
  hold.docking_user = false;
  EXPECT_FALSE(StationReportJson(r, hold)["haptics"].contains("cycles"));
}

// Touch between users (issue 19). The trace: the other user's laptop pushes 3 N along world z
// from t = 0.5 to 1.0 s and 6 N from 2.2 to 2.5 s (two episodes, 0.8 s, max 6 N), and 0.3 N
// (below the 0.5 N contact threshold) at t = 3.0 to 3.2 s; the dock is touched (2 N static) from
// t = 0.75 s. Known answers: the episodes, time and largest force; the felt touch of cycle 1 is the
// dock's at 0.75 s, not the user's at 0.5 s. Mismatch over the force pairs: |mine + theirs|.
TEST(SessionReportTest, ContactWithTheOtherUserAndTheForceMismatch) {
  const SessionDescription d = TwoCycles();
  auto trace = Trace(d, 401, DockThenBlock, ForceDockThenBlock);
  for (HapticSample& h : trace) {
    const double t = h.t + 1e-9;
    const double fu = (t >= 0.5 && t < 1.0)   ? 3.0
                      : (t >= 2.2 && t < 2.5) ? 6.0
                      : (t >= 3.0 && t < 3.2) ? 0.3
                                              : 0.0;
    if (fu == 0) continue;
    h.user_force_in_robot = (d.robot_from_world.RotationMatrix() * Vec3(0, 0, fu)).cast<float>();
    h.force_in_robot += h.user_force_in_robot;
    h.user_contacts = 1;
  }
  const TraceAnalysis a = AnalyzeTrace(trace.data(), static_cast<long>(trace.size()), -1, 0, {}, d);
  EXPECT_EQ(a.user_contact_episodes, 2);
  EXPECT_NEAR(a.user_contact_s, 0.8, 1e-9);
  EXPECT_NEAR(a.user_contact_max_force_n, 6.0, 1e-5);
  EXPECT_NEAR(a.user_contact_first_t, 0.5, 1e-9);
  EXPECT_NEAR(a.felt_touch_t[0], 0.75, 1e-9);  // the dock's touch, not the other user's
  StationReport r;
  ApplyTraceAnalysis(a, &r);
  // Pairs: equal and opposite (0), 1 N off in steady contact, an onset with one side only (2 N
  // vs 0: counted in "any", not in "steady"), and both below the threshold (in neither).
  r.user_force_pairs = {{0.1, "b", Vec3(0, 0, 4), Vec3(0, 0, -4)},
                        {0.2, "b", Vec3(0, 0, 4), Vec3(0, 0, -3)},
                        {0.3, "b", Vec3(0, 2, 0), Vec3(0, 0, 0)},
                        {0.4, "b", Vec3(0, 0, 0.2), Vec3(0, 0, -0.1)}};
  const Json j = StationReportJson(r, d);
  const Json& uc = j["user_contact"];
  EXPECT_EQ(uc["episodes"], 2);
  EXPECT_NEAR(uc["contact_s"].get<double>(), 0.8, 1e-9);
  EXPECT_EQ(uc["force_pairs"], 4);
  EXPECT_EQ(uc["force_mismatch_n"]["n"], 3);
  EXPECT_NEAR(uc["force_mismatch_n"]["max"].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(uc["force_mismatch_steady_n"]["n"], 2);
  EXPECT_NEAR(uc["force_mismatch_steady_n"]["max"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(uc["force_mismatch_steady_n"]["min"].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(uc["force_mismatch_steady_relative"]["max"].get<double>(), 0.25, 1e-12);
  EXPECT_EQ(uc["pairs"]["mismatch_n"].size(), 4u);
}

TEST(SessionReportTest, HapticCsvHasTheColumnsAndAnUnwritablePathIsNamed) {
  const SessionDescription d = TwoCycles();
  const auto trace = Trace(d, 10, DockThenBlock, ForceDockThenBlock);
  const std::string dir = ::testing::TempDir() + "/session_report_test";
  std::filesystem::create_directories(dir);
  WriteHapticCsv(dir + "/h.csv", trace.data(), 10, d.phases, d.robot_from_world, 5);
  std::ifstream f(dir + "/h.csv");
  std::string header, row0, row1, extra;
  std::getline(f, header);
  std::getline(f, row0);
  std::getline(f, row1);
  EXPECT_EQ(header,
            "t,wall_t,fx,fy,fz,f,x_station,y_station,z_station,depth,region,phase,path_t,f_user,"
            "user_contacts");
  EXPECT_EQ(row0,
            "0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.010000,-0.200000,0.050000,"
            "0.000000,free_space,approach,0.000000,0.000000,0");
  EXPECT_THAT(row1, ::testing::StartsWith("0.050000,"));  // every 5th tick
  EXPECT_FALSE(std::getline(f, extra));
  const std::string bad = dir + "/no_such_dir/h.csv";
  EXPECT_THAT(InputErrorMessage(
                  [&] { WriteHapticCsv(bad, trace.data(), 10, d.phases, d.robot_from_world, 5); }),
              HasSubstr(bad + ": cannot write"));
}

}  // namespace
}  // namespace tp::station
