// tp_remote_view: the remote site sees the local users (issue 19 part 3). Subscribes to
// tp_user_state for --duration seconds, then draws every station's held object (its box, filled
// and outlined, in a colour per station, labelled with the station id) and head (marker, frustum
// and line of sight) into a rendered view of the remote scene from one of its cameras, and writes
// the PNG plus a JSON beside it (FILE with .json for .png) with each station's projected pixels.
// Poses arrive in the remote world frame (transport/user_state.h), the scene's own frame. With
// --dataset the view is a recorded camera image of a dataset (datasets/dataset_io.h) instead,
// with that camera's calibration from the dataset's rig (whose world frame must be the remote one).
//
//   tp_remote_view --duration 2 --camera cam2 --out out/remote_view.png
//   tp_remote_view --dataset out/demo/docking_remote --frame 0 --camera cam2
//   tp_remote_view --scene datasets/synthetic/scenes/docking_remote.yaml --partition lab --json
//
// Exit codes: 0 the view is written with at least --min-stations stations; 1 fewer stations were
// received (the view is still written); 2 usage; 3 bad input (scene file, dataset, camera name,
// frame, flag value: named on stderr).
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include "apps/tp_remote_view/remote_view.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "datasets/dataset_io.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"
#include "transport/user_state.h"

using namespace tp;
using namespace tp::transport;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

std::string JsonPathFor(const std::string& png) {
  std::filesystem::path p(png);
  p.replace_extension(".json");
  return p.string();
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_remote_view",
                 "Draws the local users' held objects and heads (tp_user_state) into a remote "
                 "camera's rendered view; writes a PNG and a JSON of the projected pixels.");
  DdsOptions dds;
  const std::string default_scene = std::string(TP_SCENES_DIR) + "/docking_remote.yaml";
  std::string scene_path, dataset_dir;
  std::string camera_name = "cam2", out = "out/remote_view.png", stations;
  double duration = 2.0, scene_time = 0.0;
  int min_stations = 1, threads = 2, frame = 0;
  bool json = false, quiet = false;
  args.AddString("--scene", &scene_path, "FILE",
                 "the remote scene (synthetic scene YAML) to render; default " + default_scene);
  args.AddString("--dataset", &dataset_dir, "DIR",
                 "draw into a recorded image of this dataset instead (its rig calibrates it)");
  args.AddInt("--frame", &frame, "N", "the dataset frame to draw into");
  args.AddString("--camera", &camera_name, "NAME", "the scene camera to view from");
  args.AddDouble("--time", &scene_time, "S", "scene time to render (moving objects)");
  args.AddDouble("--duration", &duration, "S", "seconds to receive user states before drawing");
  args.AddString("--out", &out, "FILE", "PNG to write (the JSON goes beside it, .json)");
  args.AddString("--stations", &stations, "A,B", "accepted station ids (default: any)");
  args.AddInt("--min-stations", &min_stations, "N", "exit 1 when fewer stations were received");
  args.AddInt("--threads", &threads, "N", "render threads (0: all cores)");
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition");
  args.AddString("--config", &dds.config, "XML|URI",
                 "Cyclone configuration (default: $CYCLONEDDS_URI, else loopback)");
  args.AddFlag("--json", &json, "also print the JSON on stdout");
  args.AddFlag("--quiet", &quiet, "nothing on stderr but errors");
  if (int code = args.Parse(argc, argv); code >= 0) return code;

  return RunWithExitCodes("tp_remote_view", [&]() -> int {
    TP_THROW_UNLESS(duration >= 0 && std::isfinite(duration),
                    "--duration = " << duration << ": must be a finite number >= 0");
    TP_THROW_UNLESS(std::isfinite(scene_time), "--time: not finite");
    TP_THROW_UNLESS(min_stations >= 0, "--min-stations = " << min_stations << ": must be >= 0");
    TP_THROW_UNLESS(threads >= 0, "--threads = " << threads << ": must be >= 0");
    TP_THROW_UNLESS(!out.empty(), "--out: empty");
    TP_THROW_UNLESS(scene_path.empty() || dataset_dir.empty(),
                    "--scene and --dataset: give one of them, not both");
    // The view's source and camera first: a bad one is reported before any waiting.
    std::unique_ptr<Scene> scene;
    std::unique_ptr<DatasetReader> dataset;
    PinholeCamera camera;
    Rigid3d world_from_cam;
    if (!dataset_dir.empty()) {
      dataset = std::make_unique<DatasetReader>(dataset_dir);
      const RigCamera& rc =
          dataset->rig().camera(dataset->rig().FindCamera(camera_name, "--camera"));
      camera = rc.camera;
      world_from_cam = rc.world_from_cam;
      TP_THROW_UNLESS(frame >= 0 && frame < dataset->num_frames(),
                      "--frame " << frame << ": dataset '" << dataset_dir << "' has frames 0.."
                                 << dataset->num_frames() - 1);
    } else {
      if (scene_path.empty()) scene_path = default_scene;
      scene = std::make_unique<Scene>(LoadScene(scene_path));
      const auto cam_it = std::find_if(scene->cameras.begin(), scene->cameras.end(),
                                       [&](const SceneCamera& c) { return c.name == camera_name; });
      if (cam_it == scene->cameras.end()) {
        std::string names;
        for (const SceneCamera& c : scene->cameras) names += (names.empty() ? "" : ", ") + c.name;
        TP_THROW("--camera '" << camera_name << "': not a camera of scene '" << scene_path
                              << "' (it has " << names << ")");
      }
      camera = cam_it->camera;
      world_from_cam = scene->WorldFrom(camera_name, scene_time);
    }

    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    DdsParticipant participant(dds);
    UserStateSubscriberOptions so;
    so.allowed_stations = SplitList(stations);
    UserStateCallbacks callbacks;
    callbacks.on_liveliness = [&](const std::string& id, bool alive) {
      if (!quiet)
        std::fprintf(stderr, "tp_remote_view: station '%s' %s\n", id.c_str(),
                     alive ? "alive" : "LOST");
    };
    UserStateSubscriber sub(participant, so, callbacks);
    if (!quiet)
      std::fprintf(stderr, "tp_remote_view: listening %.1f s (%s, domain %d, partition '%s')\n",
                   duration, participant.config_source().c_str(), dds.domain_id,
                   dds.partition.c_str());
    const int64_t end = MonotonicNs() + static_cast<int64_t>(duration * 1e9);
    while (!g_stop && MonotonicNs() < end) sub.Poll(0.02);

    // The view.
    cv::Mat image;
    if (dataset) {
      const std::string path = dataset->ImagePath(camera_name, frame);
      image = cv::imread(path, cv::IMREAD_COLOR);
      TP_THROW_UNLESS(!image.empty(), "dataset image '" << path << "': cannot be read");
      TP_THROW_UNLESS(image.cols == camera.width() && image.rows == camera.height(),
                      "dataset image '" << path << "': " << image.cols << "x" << image.rows
                                        << ", but camera '" << camera_name << "' is "
                                        << camera.width() << "x" << camera.height());
    } else {
      Renderer renderer(*scene);
      renderer.SetTime(scene_time);
      RenderOptions ro;
      ro.sensor_effects = false;
      ro.threads = threads;
      RenderOutput render;
      renderer.RenderCamera(camera_name, 0, ro, &render);
      image = render.image;
    }
    Json stations_json = Json::array();
    int index = 0;
    for (const auto& [id, r] : sub.latest()) {  // sorted by station id: stable colours
      const cv::Scalar color = remote_view::StationColor(index++);
      const remote_view::ProjectedUser p =
          remote_view::ProjectUser(r.state, r.alive, camera, world_from_cam);
      remote_view::DrawUser(r.state, p, camera, world_from_cam, color, &image);
      Json j = remote_view::ToJson(p, color);
      j["samples"] = r.samples;
      j["last_latency_ms"] = r.latency_s * 1e3;
      j["sequence"] = r.state.sequence;
      j["status"] = static_cast<int>(r.state.status);  // tp_user_state.idl UserStatusKind
      j["status_message"] = r.state.status_message;
      j["contact_force_n"] = Json::array(
          {r.state.contact_force.x(), r.state.contact_force.y(), r.state.contact_force.z()});
      stations_json.push_back(j);
    }
    const std::filesystem::path out_path(out);
    if (out_path.has_parent_path()) std::filesystem::create_directories(out_path.parent_path());
    TP_THROW_UNLESS(cv::imwrite(out, image), "--out '" << out << "': cannot write the PNG");
    Json report;
    if (dataset) {
      report["dataset"] = dataset_dir;
      report["frame"] = frame;
    } else {
      report["scene"] = scene_path;
      report["scene_time_s"] = scene_time;
    }
    report["camera"] = camera_name;
    report["image"] = out;
    report["width"] = camera.width();
    report["height"] = camera.height();
    report["duration_s"] = duration;
    report["stations"] = stations_json;
    Json rejected;
    for (int i = 1; i < kNumUserStateRejects; ++i)
      rejected[UserStateRejectName(static_cast<UserStateReject>(i))] =
          sub.stats().rejected_by_reason[i];
    report["accepted"] = sub.stats().accepted;
    report["rejected"] = rejected;
    report["stations_lost"] = sub.stats().stations_lost;
    WriteJsonFile(JsonPathFor(out), report);
    if (json) std::printf("%s\n", DumpJson(report).c_str());
    const int n = static_cast<int>(sub.latest().size());
    if (!quiet)
      std::fprintf(stderr, "tp_remote_view: %d station(s) drawn into %s (%s)\n", n, out.c_str(),
                   JsonPathFor(out).c_str());
    if (n < min_stations) {
      std::fprintf(stderr, "tp_remote_view: %d station(s) received, fewer than --min-stations %d\n",
                   n, min_stations);
      return kExitFailure;
    }
    return kExitOk;
  });
}
