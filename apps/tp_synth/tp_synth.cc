// tp_synth: renders the synthetic ground-truth world into datasets (datasets/README.md format).
//
//   tp_synth --out out/demo                         all built-in scenes
//   tp_synth --out data docking_remote              one built-in scene by name
//   tp_synth --out data my_scene.yaml --frames 10   a scene file
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/progress.h"
#include "core/yaml.h"
#include "datasets/dataset_io.h"
#include "datasets/frame_source.h"
#include "datasets/synthetic/scene.h"

namespace fs = std::filesystem;
using namespace tp;

namespace {

const char* kBuiltinScenes[] = {"docking_remote", "headcam_docking", "headcam_cube"};

std::string ResolveScene(const std::string& arg) {
  if (fs::exists(arg)) return arg;
  const fs::path builtin = fs::path(TP_SCENES_DIR) / (arg + ".yaml");
  TP_THROW_UNLESS(fs::exists(builtin),
                  "scene '" << arg << "': no such file and no built-in scene of that name "
                            << "(built-in: docking_remote, headcam_docking, headcam_cube)");
  return builtin.string();
}

std::string MarkersYaml(const Scene& scene) {
  std::ostringstream s;
  s.precision(17);
  s << "# Square colour markers (fiducials) of scene '" << scene.name
    << "': centre and unit normal in their\n"
    << "# frame (metres), side length, colour and object id in the masks.\n";
  s << "markers:\n";
  for (const Marker& m : scene.markers) {
    s << "  - {name: " << m.name << ", frame: " << m.frame << ", color: " << m.color
      << ", center: [" << m.center.x() << ", " << m.center.y() << ", " << m.center.z()
      << "], normal: [" << m.normal.x() << ", " << m.normal.y() << ", " << m.normal.z()
      << "], size: " << m.size << ", id: " << m.object_id << "}\n";
  }
  return s.str();
}

// A contact sheet of the first frame set: every camera's image, and below each its depth (false
// colour, near = warm) where depth is recorded, so a person can check a dataset at a glance.
void WritePreview(const Scene& scene, const FrameSet& set, const std::string& path) {
  const int tile_w = 320, tile_h = 240;
  const int cols = std::min<int>(4, static_cast<int>(set.frames.size()));
  const int rows_of_cams = (static_cast<int>(set.frames.size()) + cols - 1) / cols;
  cv::Mat sheet(rows_of_cams * 2 * tile_h, cols * tile_w, CV_8UC3, cv::Scalar(30, 30, 30));
  for (size_t i = 0; i < set.frames.size(); ++i) {
    const Frame& f = set.frames[i];
    const int c = static_cast<int>(i) % cols, r = static_cast<int>(i) / cols;
    cv::Mat tile;
    cv::resize(f.image, tile, cv::Size(tile_w, tile_h), 0, 0, cv::INTER_AREA);
    cv::putText(tile, f.camera_name, {6, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {255, 255, 255}, 2);
    tile.copyTo(sheet(cv::Rect(c * tile_w, 2 * r * tile_h, tile_w, tile_h)));
    if (!f.depth.empty() && scene.RecordsDepth(f.camera_name)) {
      double lo = 0, hi = 0;
      cv::Mat valid = f.depth > 0;
      cv::minMaxLoc(f.depth, &lo, &hi, nullptr, nullptr, valid);
      cv::Mat d8, colour;
      f.depth.convertTo(d8, CV_8U, -255.0 / std::max(1e-6, hi - lo),
                        255.0 * hi / std::max(1e-6, hi - lo));
      cv::applyColorMap(d8, colour, cv::COLORMAP_TURBO);
      colour.setTo(cv::Scalar(0, 0, 0), ~valid);
      cv::resize(colour, tile, cv::Size(tile_w, tile_h), 0, 0, cv::INTER_NEAREST);
      std::ostringstream label;
      label.precision(2);
      label << std::fixed << "depth " << lo << "-" << hi << " m";
      cv::putText(tile, label.str(), {6, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1);
      tile.copyTo(sheet(cv::Rect(c * tile_w, (2 * r + 1) * tile_h, tile_w, tile_h)));
    } else if (!f.mask.empty()) {
      cv::Mat m8, colour;
      f.mask.convertTo(m8, CV_8U, 7.0);
      cv::applyColorMap(m8, colour, cv::COLORMAP_JET);
      cv::resize(colour, tile, cv::Size(tile_w, tile_h), 0, 0, cv::INTER_NEAREST);
      cv::putText(tile, "object ids", {6, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1);
      tile.copyTo(sheet(cv::Rect(c * tile_w, (2 * r + 1) * tile_h, tile_w, tile_h)));
    }
  }
  TP_THROW_UNLESS(cv::imwrite(path, sheet), path << ": cannot write preview image");
}

struct Stat {
  double sum = 0, max = 0, min = 1e300;
  int64_t n = 0;
  void Add(double v) {
    sum += v;
    max = std::max(max, v);
    min = std::min(min, v);
    ++n;
  }
  double mean() const { return n ? sum / n : 0; }
};

uint64_t FolderBytes(const fs::path& p) {
  uint64_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(p))
    if (e.is_regular_file()) total += e.file_size();
  return total;
}

struct RenderSummary {
  Json json;
  std::string text;
};

RenderSummary RenderScene(const std::string& scene_path, const fs::path& out_root, int frames,
                          int threads, bool depth, bool masks, bool overwrite, bool quiet) {
  auto scene = std::make_shared<Scene>(LoadScene(scene_path));
  SyntheticSourceOptions so;
  so.depth = depth;
  so.masks = true;  // needed for the summary; written only if asked
  so.threads = threads;
  so.num_frames = frames > 0 ? std::min(frames, scene->num_frames) : scene->num_frames;
  SyntheticFrameSource source(scene, so);

  DatasetInfo info;
  info.name = scene->name;
  info.fps = scene->fps;
  for (const SceneCamera& c : scene->cameras) info.cameras.push_back(c.name);
  for (const SceneObject& o : scene->objects) info.objects.push_back({o.id, o.name});
  info.pose_streams = scene->pose_streams;
  info.description = "rendered by tp_synth from " + fs::path(scene_path).filename().string() +
                     " (seed " + std::to_string(scene->seed) + ")";
  const fs::path root = out_root / scene->name;
  DatasetWriter writer(root.string(), source.rig(), info, overwrite);
  WriteTextFile((root / "scene.yaml").string(), ReadTextFile(scene_path));
  if (!scene->markers.empty()) WriteTextFile((root / "markers.yaml").string(), MarkersYaml(*scene));
  for (const RigCamera& c : source.rig().cameras())
    WriteCameraInfo(c.name, c.camera, (root / c.name / "camera_info.yaml").string());

  // Which ids belong to moving objects (the ground truth of "changed regions").
  std::vector<bool> dynamic_id(256, false);
  for (const SceneObject& o : scene->objects) dynamic_id[o.id] = scene->IsDynamic(o.frame);

  Stat dynamic_fraction, marker_distance;
  int64_t frames_all_markers = 0, frames_some_occluded = 0;
  Progress progress("tp_synth " + scene->name, source.num_frames(), !quiet);
  FrameSet set;
  int64_t done = 0;
  while (source.Next(&set)) {
    const double t = set.timestamp_s;
    for (const Frame& f : set.frames) {
      int64_t dyn = 0;
      for (int v = 0; v < f.mask.rows; ++v) {
        const uint8_t* m = f.mask.ptr<uint8_t>(v);
        for (int u = 0; u < f.mask.cols; ++u) dyn += dynamic_id[m[u]] ? 1 : 0;
      }
      dynamic_fraction.Add(static_cast<double>(dyn) / f.mask.total());
      if (!scene->markers.empty()) {
        // A marker counts as visible when the mask at its projected centre shows it.
        const RigCamera& rc = source.rig().cameras()[f.camera.value];
        const Rigid3d cam_from_world = scene->WorldFrom(f.camera_name, t).Inverse();
        int visible = 0;
        double nearest = 1e300;
        for (const Marker& mk : scene->markers) {
          const Eigen::Vector3d p = cam_from_world * (scene->WorldFrom(mk.frame, t) * mk.center);
          nearest = std::min(nearest, p.norm());
          Eigen::Vector2d px;
          if (!rc.camera.ProjectChecked(p, &px) || !rc.camera.InImage(px)) continue;
          const int u = static_cast<int>(std::lround(px.x())),
                    v = static_cast<int>(std::lround(px.y()));
          if (u >= 0 && v >= 0 && u < f.mask.cols && v < f.mask.rows &&
              f.mask.at<uint8_t>(v, u) == mk.object_id)
            ++visible;
        }
        marker_distance.Add(nearest);
        if (visible == static_cast<int>(scene->markers.size()))
          ++frames_all_markers;
        else
          ++frames_some_occluded;
      }
    }
    for (const std::string& stream : scene->pose_streams)
      writer.AddPose(stream, {set.index, t, scene->StreamPose(stream, t)});
    if (set.index == 0) WritePreview(*scene, set, (root / "preview.png").string());
    for (Frame& f : set.frames) {
      if (!masks) f.mask.release();
      if (!scene->RecordsDepth(f.camera_name)) f.depth.release();
    }
    writer.Write(set);
    progress.Update(++done);
  }
  progress.Finish();
  writer.Close();
  const double seconds = progress.ElapsedSeconds();
  const uint64_t bytes = FolderBytes(root);
  const int64_t views = done * static_cast<int64_t>(scene->cameras.size());

  std::ostringstream text;
  text.setf(std::ios::fixed);
  text.precision(1);
  text << "  " << scene->name << ": " << done << " frames x " << scene->cameras.size()
       << " cameras (" << scene->cameras.front().camera.width() << "x"
       << scene->cameras.front().camera.height() << ") -> " << root.string() << "\n    " << seconds
       << " s render+write (" << 1000.0 * seconds / std::max<int64_t>(1, views) << " ms/view, "
       << source.rays() / 1e6 / std::max(1e-9, seconds) << " Mrays/s), " << bytes / 1e6
       << " MB on disk\n";
  text << "    moving-object pixels per view: mean " << 100 * dynamic_fraction.mean() << " %, max "
       << 100 * dynamic_fraction.max << " %\n";
  Json json;
  json["scene"] = scene->name;
  json["path"] = root.string();
  json["frames"] = done;
  json["cameras"] = scene->cameras.size();
  json["seconds"] = seconds;
  json["bytes"] = bytes;
  json["rays"] = source.rays();
  json["moving_pixel_fraction_mean"] = dynamic_fraction.mean();
  json["moving_pixel_fraction_max"] = dynamic_fraction.max;
  if (!scene->markers.empty()) {
    text << "    markers: all " << scene->markers.size() << " visible in " << frames_all_markers
         << " of " << frames_all_markers + frames_some_occluded << " frames; nearest marker "
         << marker_distance.min / 0.0254 << " to " << marker_distance.max / 0.0254
         << " in from the camera\n";
    json["frames_all_markers_visible"] = frames_all_markers;
    json["frames_some_marker_hidden"] = frames_some_occluded;
    json["nearest_marker_distance_in_min"] = marker_distance.min / 0.0254;
    json["nearest_marker_distance_in_max"] = marker_distance.max / 0.0254;
  }
  return {std::move(json), text.str()};
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args(
      "tp_synth",
      "Renders the synthetic ground-truth world (Embree ray tracer) into datasets: colour images,\n"
      "metric depth (PFM), object masks and ground-truth poses. With no SCENE, renders all "
      "built-in\n"
      "scenes (docking_remote, headcam_docking, headcam_cube). Progress goes to stderr.");
  std::string out = "out/synth";
  int frames = 0, threads = 0;
  bool no_depth = false, no_masks = false, overwrite = false, quiet = false, json = false,
       list = false;
  std::vector<std::string> scenes;
  args.AddString("--out", &out, "DIR", "output folder; each scene goes to DIR/<scene name>");
  args.AddInt("--frames", &frames, "N",
              "render at most N frames per scene (0 = the scene's count)");
  args.AddInt("--threads", &threads, "N", "rendering threads (0 = all cores)");
  args.AddFlag("--no-depth", &no_depth, "do not write depth maps");
  args.AddFlag("--no-masks", &no_masks, "do not write object masks");
  args.AddFlag("--overwrite", &overwrite, "replace existing datasets in DIR");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  args.AddFlag("--json", &json,
               "print the summary as JSON on stdout (text summary goes to stderr)");
  args.AddFlag("--list", &list, "list the built-in scenes and exit");
  args.AddPositional(&scenes, "SCENE", "built-in scene name or scene file (YAML)");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (list) {
    for (const char* s : kBuiltinScenes) std::printf("%s\t%s/%s.yaml\n", s, TP_SCENES_DIR, s);
    return kExitOk;
  }
  if (frames < 0 || threads < 0) {
    std::fprintf(stderr, "tp_synth: --frames and --threads must be >= 0\n");
    return kExitUsage;
  }
  if (scenes.empty()) scenes.assign(std::begin(kBuiltinScenes), std::end(kBuiltinScenes));
  return RunWithExitCodes("tp_synth", [&]() -> int {
    std::vector<RenderSummary> summaries;
    summaries.reserve(scenes.size());
    for (const std::string& s : scenes)
      summaries.push_back(RenderScene(ResolveScene(s), out, frames, threads, !no_depth, !no_masks,
                                      overwrite, quiet));
    std::string text = "tp_synth summary:\n";
    Json js;
    js["datasets"] = Json::array();
    for (RenderSummary& r : summaries) {
      text += r.text;
      js["datasets"].push_back(std::move(r.json));
    }
    WriteJsonFile((fs::path(out) / "synth_summary.json").string(), js);
    if (json) {
      std::fputs(text.c_str(), stderr);
      std::printf("%s\n", DumpJson(js).c_str());
    } else {
      std::fputs(text.c_str(), stdout);
    }
    return kExitOk;
  });
}
