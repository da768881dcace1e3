// local_station: the user's side of the tele-presence session (station.h). Subscribes to the remote
// scene over Cyclone DDS (loopback unless CYCLONEDDS_URI or --config says otherwise), keeps the
// scene and collision models, runs the 1 kHz haptic loop against the simulated WAM with a simulated
// user docking the laptop, and (with --head) the vision loop and the HMD overlay on head-camera
// frames.
//
//   local_station --site local_station/config/docking_site.yaml --domain 3 --partition demo \
//     --out out/demo/station
//   local_station --no-haptics --head none --duration 20 --report station.json
//   local_station --site SITE --write-head-scene headcam_session.yaml   (then tp_synth it)
//
// Every second a line on stderr: regions received, model version and age, haptic ticks, overruns,
// faults, vision and overlay rates. At the end: the report (JSON) and, with --out, the Fig 9 trace
// (haptics.csv), the overlay video and snapshots.
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "core/check.h"
#include "core/cli.h"
#include "core/report_json.h"
#include "core/yaml.h"
#include "haptic_ctrl/haptic_controller.h"
#include "local_station/session_plan.h"
#include "local_station/station.h"

using namespace tp;
using namespace tp::station;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("local_station",
                 "The local station: receives the remote scene over DDS, keeps the scene and "
                 "collision models, runs "
                 "the 1 kHz haptic loop (simulated WAM and user docking the laptop), the vision "
                 "loop and the HMD "
                 "overlay.");
  StationOptions o;
  std::string site = DefaultSitePath(), write_head_scene,
              head_template = DefaultHeadSessionTemplate();
  std::string sources, out, report;
  double duration = 0, wait_model = 30, user_state_delay_ms = 0;
  int min_backgrounds = 1;
  bool no_haptics = false, hold = false, head_fast = false, json = false;
  args.AddString("--site", &site, "FILE",
                 "the site file: placement, workspace, contact, arm, hand-eye, head camera, "
                 "overlay (local_station/site.h)");
  args.AddString("--write-head-scene", &write_head_scene, "FILE",
                 "write the site's head-camera scene (the arm's simulated docking cycle as the "
                 "tool's keyframes) to FILE for tp_synth, and exit");
  args.AddString("--head-template", &head_template, "FILE",
                 "--write-head-scene: the scene template");
  args.AddString("--name", &o.name, "NAME", "station name (logs, report, file names)");
  args.AddInt("--domain", &o.dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &o.dds.partition, "NAME", "DDS partition");
  args.AddString("--config", &o.dds.config, "XML|URI",
                 "Cyclone configuration (default: $CYCLONEDDS_URI, else loopback)");
  args.AddString("--sources", &sources, "A,B", "accepted region sources (default: any)");
  args.AddDouble("--voxel", &o.voxel_m, "M", "collision-model voxel side (m)");
  args.AddInt("--min-points", &o.min_points_per_voxel, "N",
              "received points a voxel needs to enter the collision model");
  args.AddInt("--min-backgrounds", &min_backgrounds, "N",
              "backgrounds the first model must hold before haptics start");
  args.AddDouble("--wait-model", &wait_model, "S",
                 "give up (exit 1) when no model arrives within S seconds");
  args.AddFlag("--no-haptics", &no_haptics, "do not run the haptic loop");
  args.AddFlag("--hold", &hold, "the simulated user holds still instead of docking");
  args.AddString("--head", &o.head_dataset, "DIR|none",
                 "head-camera dataset instead of the site's (none: no vision loop and overlay)");
  args.AddFlag("--head-fast", &head_fast,
               "play the head-camera frames as fast as possible (default: recorded rate)");
  args.AddString("--out", &out, "DIR",
                 "write the overlay video, snapshots and the haptic trace here");
  args.AddInt("--snapshot-every", &o.snapshot_every, "N", "overlay frames between PNG snapshots");
  args.AddDouble(
      "--duration", &duration, "S",
      "run time after haptics start (0: until the docking is over, or a signal without haptics)");
  args.AddString("--report", &report, "FILE", "write the report JSON to FILE");
  args.AddFlag("--json", &json, "print the report JSON on stdout");
  args.AddDouble("--user-state-hz", &o.user_state_hz, "HZ",
                 "publish this user's state on tp_user_state and take the others' (0: off)");
  args.AddDouble("--user-state-delay-ms", &user_state_delay_ms, "MS",
                 "testing: hold every received user state MS ms before use (a one-way delay "
                 "stand-in where netem is unavailable)");
  args.AddInt("--foxglove", &o.foxglove_port, "PORT",
              "serve the Foxglove live view on ws://ADDRESS:PORT (0: any free port; -1: off)");
  args.AddString("--foxglove-address", &o.foxglove_address, "ADDR",
                 "the live view's address (loopback unless you say otherwise)");
  args.AddFlag("--quiet", &o.quiet, "no progress or event lines on stderr");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (duration < 0 || wait_model <= 0 || min_backgrounds < 0) {
    std::fprintf(
        stderr,
        "local_station: --duration must be >= 0, --wait-model > 0, --min-backgrounds >= 0\n");
    return kExitUsage;
  }
  o.sources = SplitList(sources);
  if (!write_head_scene.empty())
    return RunWithExitCodes("local_station", [&]() -> int {
      const SiteConfig s = LoadSite(site);
      WriteTextFile(write_head_scene, HeadSessionSceneYaml(s, head_template));
      std::fprintf(stderr, "local_station: head-camera scene of %s -> %s\n", site.c_str(),
                   write_head_scene.c_str());
      return kExitOk;
    });
  o.haptic_seconds = duration;
  o.user_state_delay_s = 1e-3 * user_state_delay_ms;
  o.haptics = !no_haptics;
  o.docking_user = !hold;
  o.head_realtime = !head_fast;
  o.out_dir = out;
  return RunWithExitCodes("local_station", [&]() -> int {
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    o.site = LoadSite(site);
    // The arm and the user the haptic loop drives (local_station/haptic_rig.h): the simulated WAM
    // and user here; a real arm is a factory returning its HapticDevice.
    o.haptic_rig = MakeSimulatedRig;
    Station station(o);
    station.Start();
    if (station.foxglove_port() >= 0)
      std::fprintf(stderr, "[%s] Foxglove live view: ws://%s:%d\n", o.name.c_str(),
                   o.foxglove_address.c_str(), station.foxglove_port());
    const auto t_start = std::chrono::steady_clock::now();
    auto elapsed = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    };
    if (!o.quiet)
      std::fprintf(stderr, "[%s] waiting for the remote model (domain %d, partition '%s')\n",
                   o.name.c_str(), o.dds.domain_id, o.dds.partition.c_str());
    int rc = kExitOk;
    bool have_model = false;
    while (!g_stop && elapsed() < wait_model &&
           !(have_model = station.WaitForModel(min_backgrounds, 0.2))) {
    }
    if (!have_model) {
      if (!g_stop)
        std::fprintf(stderr,
                     "local_station: no model within %.0f s (is a tp_acquire --publish running on "
                     "domain %d, partition '%s'?)\n",
                     wait_model, o.dds.domain_id, o.dds.partition.c_str());
      station.Stop();
      EmitReport(station.ReportJson(), report, false);
      return g_stop ? kExitOk : kExitFailure;
    }
    if (o.haptics) station.StartHaptics();
    const double t_run = elapsed();
    double next_line = t_run + 1.0;
    while (!g_stop) {
      const double t = elapsed() - t_run;
      if (duration > 0 && t >= duration) break;
      if (duration <= 0 && o.haptics && station.HapticsDone()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (!o.quiet && elapsed() >= next_line) {
        next_line += 1.0;
        const StationReport r = station.Report();
        const double age = r.model_age_s.empty() ? 0 : r.model_age_s.back() * 1e3;
        std::fprintf(
            stderr,
            "[%s] %.0f s: %lld regions, %lld models (%d tris, last age %.0f ms), rejected "
            "%lld+%lld, vision %lld frames "
            "(%lld skipped), overlay %lld, faults %s\n",
            o.name.c_str(), t, static_cast<long long>(r.regions_received),
            static_cast<long long>(r.models_built), r.model_triangles, age,
            static_cast<long long>(r.transport_rejected), static_cast<long long>(r.model_rejected),
            static_cast<long long>(r.vision_frames), static_cast<long long>(r.vision_skipped),
            static_cast<long long>(r.overlay_frames), haptic::FaultNames(r.faults).c_str());
      }
    }
    station.Stop();
    const Json js = station.ReportJson();
    if (!out.empty()) {
      std::filesystem::create_directories(out);
      if (o.haptics)
        station.WriteHapticCsv((std::filesystem::path(out) / (o.name + "_haptics.csv")).string());
      station.WriteModel((std::filesystem::path(out) / (o.name + "_scene.ply")).string(),
                         (std::filesystem::path(out) / (o.name + "_collision.obj")).string());
    }
    EmitReport(js, report, json);  // the reports' shared writer (core/report_json.h)
    const StationReport r = station.Report();
    if (!o.quiet)
      std::fprintf(stderr,
                   "[%s] done: %lld models, haptic ticks %ld, overruns %ld, faults %s, vision %lld "
                   "frames, overlay %lld frames\n",
                   o.name.c_str(), static_cast<long long>(r.models_built), r.loop.ticks,
                   r.loop.overruns, haptic::FaultNames(r.faults).c_str(),
                   static_cast<long long>(r.vision_frames),
                   static_cast<long long>(r.overlay_frames));
    if (r.faults != haptic::kFaultNone) rc = kExitFailure;
    return rc;
  });
}
