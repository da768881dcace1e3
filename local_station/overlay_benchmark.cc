// overlay_benchmark: the live overlay (LiveOverlay, overlay_live.h) against the quality path
// (OverlayRenderer::Render, overlay.h) on the same input, stereo 640x480, on ONE core; prints JSON.
//
// Input (built in the run, from the project's scene files):
//  - The received model: the docking_remote scene's three depth cameras (cam0, cam2, cam4, t = 0,
//    the arm away) rendered by the project's renderer (no noise), their pixels back-projected to
//    coloured points, those inside the station's overlay box (StationOptions' overlay_min/max)
//    voxelised at 2.5 mm (local_station/voxel_mesh.h, min_points 1 as the station's overlay), split
//    into 5 x 5 cm pieces (columns in x, y), each piece merged into rectangles (GreedyVoxelMesh),
//    each triangle coloured with the mean received RGB of the voxel just behind its centre.
//  - The head camera: --frames_in frames of headcam_docking (the HMD's 640x480 camera, with its
//    distortion) spread over the sequence, rendered once; poses from the scene (as
//    overlay_test.cc), the remote scene placed at robot_from_world = (0.55, 0.20, -0.65).
//  - The quality path gets the same model as one mesh (one solid colour: it has no per-triangle
//    colours), the same laptop and robot; the live path gets the pieces.
//
// Measured (each Render timed alone, steady clock): the quality path; the live path with each ray
// packet kind (single, 4, 8, 16, stream); the skin test over the whole image vs inside the drawn
// bounds; Telea inpainting of the robot over the whole image vs around the robot; a one-piece
// update (SetPiece + Commit) vs building the model whole (all pieces, and as one geometry).
//
//   overlay_benchmark [--frames 120] [--quality_frames 6] [--frames_in 16] [--cpu 0]
//                     [--out file.json]
// --cpu k pins the process (and every thread it starts: the quality path's and Embree's) to CPU
// k; --cpu -1 leaves the affinity alone.
#include <sched.h>
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "core/check.h"
#include "core/json.h"
#include "core/stats.h"
#include "datasets/synthetic/renderer.h"
#include "local_station/overlay.h"
#include "local_station/overlay_live.h"
#include "local_station/voxel_mesh.h"

namespace tp::station {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
// CPU time of the whole process (all its threads), ms: on a loaded machine the wall time also
// counts the time other processes held the core; this does not.
double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

constexpr double kVoxelM = 0.0025;
constexpr double kPieceM = 0.05;
// The station's overlay box (station.h StationOptions::overlay_min / overlay_max).
const Eigen::Vector3d kBoxMin(-0.30, -0.15, 0.755), kBoxMax(0.30, 0.25, 0.95);

struct Options {
  int frames = 120;        // live renders per packet kind
  int quality_frames = 6;  // quality-path renders
  int frames_in = 16;      // distinct head-camera frames cycled
  int cpu = 0;             // pinned CPU, -1 = none
  std::string out;         // JSON file (also printed)
};

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      TP_THROW_UNLESS(i + 1 < argc, "overlay_benchmark: " << a << " needs a value");
      return argv[++i];
    };
    if (a == "--frames") {
      o.frames = std::stoi(next());
    } else if (a == "--quality_frames") {
      o.quality_frames = std::stoi(next());
    } else if (a == "--frames_in") {
      o.frames_in = std::stoi(next());
    } else if (a == "--cpu") {
      o.cpu = std::stoi(next());
    } else if (a == "--out") {
      o.out = next();
    } else {
      TP_THROW("overlay_benchmark: unknown argument '" << a << "'");
    }
  }
  TP_THROW_UNLESS(o.frames >= 1 && o.quality_frames >= 1 && o.frames_in >= 1,
                  "overlay_benchmark: --frames, --quality_frames and --frames_in must be >= 1");
  return o;
}

struct VoxelKey {
  static uint64_t Of(const Eigen::Vector3i& v) {
    auto u = [](int x) { return static_cast<uint64_t>(x + (1 << 20)) & 0x1FFFFF; };
    return u(v.x()) | (u(v.y()) << 21) | (u(v.z()) << 42);
  }
};

struct ReceivedModel {
  std::map<uint64_t, ColoredMesh> pieces;
  int64_t points = 0, voxels = 0, triangles = 0;
};

// The received model of the docking scene (see the file comment).
ReceivedModel BuildReceivedModel() {
  const Scene remote = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  Renderer renderer(remote);
  renderer.SetTime(0);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3f> colours;  // RGB 0..255
  for (const std::string name : {"cam0", "cam2", "cam4"}) {
    const SceneCamera& cam = remote.camera(name);
    RenderOptions ro;
    ro.sensor_effects = false;
    ro.antialias = 1;
    RenderOutput out;
    renderer.Render(cam.camera, remote.WorldFrom(name, 0), 1, ro, 0, &out);
    const Rigid3d world_from_cam = remote.WorldFrom(name, 0);
    for (int v = 0; v < out.depth.rows; ++v)
      for (int u = 0; u < out.depth.cols; ++u) {
        const float z = out.depth.at<float>(v, u);
        if (z <= 0) continue;
        const Eigen::Vector3d p = world_from_cam * cam.camera.UnprojectDepth({u, v}, z);
        if ((p.array() < kBoxMin.array()).any() || (p.array() > kBoxMax.array()).any()) continue;
        const cv::Vec3b c = out.image.at<cv::Vec3b>(v, u);
        points.push_back(p);
        colours.emplace_back(c[2], c[1], c[0]);
      }
  }
  ReceivedModel model;
  model.points = static_cast<int64_t>(points.size());
  // Mean colour per voxel (voxel centres on integer multiples of kVoxelM, as OccupiedVoxels).
  std::unordered_map<uint64_t, std::pair<Eigen::Vector3f, int>> colour_of;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3i v = (points[i] / kVoxelM).array().round().cast<int>();
    auto& [sum, n] = colour_of[VoxelKey::Of(v)];
    if (n == 0) sum.setZero();
    sum += colours[i];
    ++n;
  }
  const std::vector<Eigen::Vector3i> voxels = OccupiedVoxels(points, {kVoxelM, 1});
  model.voxels = static_cast<int64_t>(voxels.size());
  std::map<uint64_t, std::vector<Eigen::Vector3i>> by_piece;
  const int cell = static_cast<int>(std::lround(kPieceM / kVoxelM));
  for (const Eigen::Vector3i& v : voxels) {
    const int cx = static_cast<int>(std::floor(static_cast<double>(v.x()) / cell));
    const int cy = static_cast<int>(std::floor(static_cast<double>(v.y()) / cell));
    by_piece[(static_cast<uint64_t>(cx + 1000) << 16) | static_cast<uint64_t>(cy + 1000)].push_back(
        v);
  }
  for (const auto& [key, vox] : by_piece) {
    ColoredMesh piece;
    piece.mesh = GreedyVoxelMesh(vox, kVoxelM, "overlay_benchmark piece");
    for (const Eigen::Vector3i& t : piece.mesh.triangles) {
      const Eigen::Vector3d a = piece.mesh.vertices[t[0]], b = piece.mesh.vertices[t[1]],
                            c = piece.mesh.vertices[t[2]];
      const Eigen::Vector3d n = (b - a).cross(c - a).normalized();  // outward
      const Eigen::Vector3d inside = (a + b + c) / 3 - 0.5 * kVoxelM * n;
      const Eigen::Vector3i v = (inside / kVoxelM).array().round().cast<int>();
      const auto it = colour_of.find(VoxelKey::Of(v));
      Eigen::Vector3f rgb(128, 128, 128);
      if (it != colour_of.end()) rgb = it->second.first / static_cast<float>(it->second.second);
      piece.rgb.push_back({static_cast<uint8_t>(rgb.x()), static_cast<uint8_t>(rgb.y()),
                           static_cast<uint8_t>(rgb.z())});
    }
    model.triangles += static_cast<int64_t>(piece.mesh.triangles.size());
    model.pieces[key] = std::move(piece);
  }
  return model;
}

struct HeadFrame {
  cv::Mat image;
  Rigid3d cam_from_robot, cam_from_fiducials, robot_from_tool;
};

Json SummaryMs(const std::vector<double>& ms) { return ToJson(Summarize(ms)); }

int Run(const Options& opt) {
  if (opt.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(opt.cpu, &set);
    TP_THROW_UNLESS(
        sched_setaffinity(0, sizeof(set), &set) == 0,
        "overlay_benchmark: cannot pin to CPU " << opt.cpu << ": " << std::strerror(errno));
  }
  cv::setNumThreads(1);  // OpenCV's own loops on this thread, as the station's overlay thread
  const Clock::time_point t_setup = Clock::now();
  const ReceivedModel model = BuildReceivedModel();
  const Scene head = LoadScene(std::string(TP_SCENES_DIR) + "/headcam_docking.yaml");
  const PinholeCamera& cam = head.camera("hmd").camera;
  std::vector<HeadFrame> frames;
  {
    Renderer renderer(head);
    for (int i = 0; i < opt.frames_in; ++i) {
      const int f = 5 + i * (head.num_frames - 10) / std::max(1, opt.frames_in - 1);
      const double t = head.TimeOfFrame(f);
      renderer.SetTime(t);
      RenderOutput img;
      renderer.RenderCamera("hmd", f, {}, &img);
      frames.push_back({img.image, head.Transform("hmd", "robot", t),
                        head.Transform("hmd", "fiducials", t), head.Transform("robot", "tool", t)});
    }
  }
  const double setup_s = MsSince(t_setup) / 1e3;
  OverlayOptions oo;
  oo.robot_from_world = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.55, 0.20, -0.65));
  const std::vector<SceneObject> robot = SelectObjects(head, {"robot_link"}, false);

  Json j;
  j["benchmark"] = "overlay_benchmark";
  j["image"] = {{"width", cam.width()}, {"height", cam.height()}, {"stereo", true}};
  j["cpu_pinned"] = opt.cpu;
  j["hardware_concurrency"] = std::thread::hardware_concurrency();
  j["model"] = {{"source", "docking_remote cam0/cam2/cam4 depth at t=0, station overlay box"},
                {"points", model.points},
                {"voxel_m", kVoxelM},
                {"voxels", model.voxels},
                {"piece_m", kPieceM},
                {"pieces", model.pieces.size()},
                {"triangles", model.triangles}};
  j["head_frames"] = opt.frames_in;
  j["setup_s"] = setup_s;

  // ---- Live path, each packet kind.
  LiveOverlay live(cam, robot, oo);
  for (const auto& [key, piece] : model.pieces) live.SetPiece(key, piece);
  live.Commit();
  Json live_j;
  std::map<std::string, double> mean_ms;
  OverlayFrame of;
  for (RayPacket p : {RayPacket::kSingle, RayPacket::kPacket4, RayPacket::kPacket8,
                      RayPacket::kPacket16, RayPacket::kStream}) {
    live.set_packet(p);
    for (int i = 0; i < 3; ++i) {  // warm-up
      const HeadFrame& h = frames[i % frames.size()];
      live.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, {}, &of);
    }
    std::vector<double> ms, cpu_ms, setup_ms, robot_ms, hand_ms, trace_ms, rays, virt, tiles_l,
        tiles_r, tiles_rb;
    for (int i = 0; i < opt.frames; ++i) {
      const HeadFrame& h = frames[i % frames.size()];
      LiveOverlayStats st;
      const double c0 = ProcessCpuMs();
      const Clock::time_point t0 = Clock::now();
      live.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, {}, &of, &st);
      ms.push_back(MsSince(t0));
      cpu_ms.push_back(ProcessCpuMs() - c0);
      setup_ms.push_back(st.ms_setup);
      robot_ms.push_back(st.ms_robot);
      hand_ms.push_back(st.ms_hand);
      trace_ms.push_back(st.ms_trace);
      rays.push_back(static_cast<double>(st.rays));
      virt.push_back(of.virtual_pixels);
      tiles_l.push_back(st.tiles_left);
      tiles_r.push_back(st.tiles_right);
      tiles_rb.push_back(st.tiles_robot);
    }
    const double mean = Mean(ms);
    mean_ms[RayPacketName(p)] = mean;
    live_j[RayPacketName(p)] = {{"frames", opt.frames},
                                {"stereo_fps", 1e3 / mean},
                                {"stereo_fps_cpu", 1e3 / Mean(cpu_ms)},
                                {"ms", SummaryMs(ms)},
                                {"cpu_ms", SummaryMs(cpu_ms)},
                                {"ms_setup_mean", Mean(setup_ms)},
                                {"ms_robot_mean", Mean(robot_ms)},
                                {"ms_hand_mean", Mean(hand_ms)},
                                {"ms_trace_mean", Mean(trace_ms)},
                                {"rays_mean", Mean(rays)},
                                {"mrays_per_s_trace", Mean(rays) / Mean(trace_ms) / 1e3},
                                {"virtual_pixels_left_mean", Mean(virt)},
                                {"tiles_left_mean", Mean(tiles_l)},
                                {"tiles_right_mean", Mean(tiles_r)},
                                {"tiles_robot_mean", Mean(tiles_rb)}};
  }
  j["live"] = live_j;

  // ---- The laptop-face shortcut off (every pixel traced), default packet kind.
  {
    LiveOverlayOptions lo;
    lo.laptop_face_shortcut = false;
    LiveOverlay full(cam, robot, oo, lo);
    for (const auto& [key, piece] : model.pieces) full.SetPiece(key, piece);
    full.Commit();
    std::vector<double> ms, cpu_ms, rays;
    for (int i = 0; i < opt.frames; ++i) {
      const HeadFrame& h = frames[i % frames.size()];
      LiveOverlayStats st;
      const double c0 = ProcessCpuMs();
      const Clock::time_point t0 = Clock::now();
      full.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, {}, &of, &st);
      ms.push_back(MsSince(t0));
      cpu_ms.push_back(ProcessCpuMs() - c0);
      rays.push_back(static_cast<double>(st.rays));
    }
    j["live_without_laptop_shortcut"] = {{"packet", RayPacketName(lo.packet)},
                                         {"stereo_fps", 1e3 / Mean(ms)},
                                         {"stereo_fps_cpu", 1e3 / Mean(cpu_ms)},
                                         {"ms", SummaryMs(ms)},
                                         {"rays_mean", Mean(rays)}};
  }

  // ---- What the trace costs per kind of object: the laptop alone (no pieces), the model alone
  // (the laptop out of sight), the default packet kind.
  {
    LiveOverlay laptop_only(cam, robot, oo);
    const Rigid3d behind(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -5));
    std::vector<double> l_ms, l_rays, m_ms, m_rays;
    for (int i = 0; i < opt.frames; ++i) {
      const HeadFrame& h = frames[i % frames.size()];
      LiveOverlayStats st;
      laptop_only.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, {},
                         &of, &st);
      l_ms.push_back(st.ms_trace);
      l_rays.push_back(static_cast<double>(st.rays));
      live.Render(h.image, h.cam_from_robot, behind, h.robot_from_tool, {}, &of, &st);
      m_ms.push_back(st.ms_trace);
      m_rays.push_back(static_cast<double>(st.rays));
    }
    j["trace_by_object"] = {{"laptop_only_trace_ms_mean", Mean(l_ms)},
                            {"laptop_only_rays_mean", Mean(l_rays)},
                            {"model_only_trace_ms_mean", Mean(m_ms)},
                            {"model_only_rays_mean", Mean(m_rays)}};
  }

  // ---- Quality path on the same input: the model as one mesh, one colour.
  {
    SceneObject obj;
    obj.name = "remote_model";
    obj.frame = "world";
    obj.texture.type = TextureType::kSolid;
    obj.texture.color = Eigen::Vector3f(0.55f, 0.45f, 0.35f);
    for (const auto& [key, piece] : model.pieces) {
      const int base = static_cast<int>(obj.mesh.vertices.size());
      for (const Eigen::Vector3d& v : piece.mesh.vertices) {
        obj.mesh.vertices.push_back(v.cast<float>());
        obj.mesh.uv.emplace_back(0.f, 0.f);
      }
      for (const Eigen::Vector3i& t : piece.mesh.triangles)
        obj.mesh.triangles.push_back(t + Eigen::Vector3i::Constant(base));
    }
    OverlayRenderer quality(cam, {obj}, robot, oo);
    OverlayFrame qf;
    const HeadFrame& h0 = frames[0];
    quality.Render(h0.image, h0.cam_from_robot, h0.cam_from_fiducials, h0.robot_from_tool, &qf);
    std::vector<double> ms, cpu_ms;
    for (int i = 0; i < opt.quality_frames; ++i) {
      const HeadFrame& h = frames[i % frames.size()];
      const double c0 = ProcessCpuMs();
      const Clock::time_point t0 = Clock::now();
      quality.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, &qf);
      ms.push_back(MsSince(t0));
      cpu_ms.push_back(ProcessCpuMs() - c0);
    }
    j["quality"] = {{"frames", opt.quality_frames},
                    {"stereo_fps", 1e3 / Mean(ms)},
                    {"stereo_fps_cpu", 1e3 / Mean(cpu_ms)},
                    {"ms", SummaryMs(ms)},
                    {"cpu_ms", SummaryMs(cpu_ms)},
                    {"note",
                     "OverlayRenderer::Render: 2x2 edge anti-aliasing, texture, "
                     "its own threads (all on the pinned CPU)"}};
    // Id agreement between the two paths on every head frame (both eyes).
    live.set_packet(LiveOverlayOptions().packet);
    int64_t drawn = 0, differ = 0;
    for (const HeadFrame& h : frames) {
      quality.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, &qf);
      live.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, {}, &of);
      drawn += cv::countNonZero((qf.left_ids > 0) | (of.left_ids > 0)) +
               cv::countNonZero((qf.right_ids > 0) | (of.right_ids > 0));
      differ += cv::countNonZero(qf.left_ids != of.left_ids) +
                cv::countNonZero(qf.right_ids != of.right_ids);
    }
    j["id_agreement"] = {{"drawn_pixels", drawn},
                         {"differing_pixels", differ},
                         {"fraction_differing", static_cast<double>(differ) / drawn}};
    const std::string best = RayPacketName(LiveOverlayOptions().packet);
    j["speedup_live_default_vs_quality"] = Mean(ms) / mean_ms[best];
  }

  // ---- The skin test: whole image vs inside the drawn bounds (the live path's own timing).
  {
    std::vector<double> full_ms;
    cv::Mat mask;
    for (int i = 0; i < opt.frames; ++i) {
      const HeadFrame& h = frames[i % frames.size()];
      const Clock::time_point t0 = Clock::now();
      SkinMask(h.image, oo.skin_ycrcb_min, oo.skin_ycrcb_max, &mask);
      full_ms.push_back(MsSince(t0));
    }
    j["skin_test"] = {
        {"whole_image_ms_mean", Mean(full_ms)},
        {"in_bounds_ms_mean", live_j[RayPacketName(LiveOverlayOptions().packet)]["ms_hand_mean"]}};
  }
  // ---- Robot hiding: the live path's push-pull fill vs Telea (OverlayRenderer's inpainting) on
  // the same window, and Telea over the whole image with the same hole (the quality path's way).
  {
    std::vector<double> push_ms, telea_ms, whole_ms, filled;
    cv::Mat full_hole(cam.height(), cam.width(), CV_8UC1), inpainted;
    for (int i = 0; i < std::min<int>(opt.frames, 32); ++i) {
      const HeadFrame& h = frames[i % frames.size()];
      LiveOverlayStats st;
      live.set_robot_fill(RobotFill::kPushPull);
      live.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, {}, &of, &st);
      push_ms.push_back(st.ms_robot);
      filled.push_back(st.robot_pixels_filled);
      // The hole the live path filled: the pixels it changed that no virtual object covers.
      cv::Mat diff;
      cv::absdiff(of.left, h.image, diff);
      cv::cvtColor(diff, full_hole, cv::COLOR_BGR2GRAY);
      full_hole = (full_hole > 0) & (of.left_ids == 0);
      live.set_robot_fill(RobotFill::kTelea);
      live.Render(h.image, h.cam_from_robot, h.cam_from_fiducials, h.robot_from_tool, {}, &of, &st);
      telea_ms.push_back(st.ms_robot);
      const Clock::time_point t0 = Clock::now();
      cv::inpaint(h.image, full_hole, inpainted, 5, cv::INPAINT_TELEA);
      whole_ms.push_back(MsSince(t0));
    }
    live.set_robot_fill(LiveOverlayOptions().robot_fill);
    j["robot_hiding"] = {{"robot_pixels_filled_mean", Mean(filled)},
                         {"live_robot_stage_push_pull_ms_mean", Mean(push_ms)},
                         {"live_robot_stage_telea_window_ms_mean", Mean(telea_ms)},
                         {"telea_whole_image_ms_mean", Mean(whole_ms)}};
  }

  // ---- Model updates: one piece vs the whole model.
  {
    std::vector<double> one_ms, all_ms, single_geom_ms;
    const auto mid = std::next(model.pieces.begin(), model.pieces.size() / 2);
    for (int i = 0; i < 20; ++i) {
      Clock::time_point t0 = Clock::now();
      live.SetPiece(mid->first, mid->second);
      live.Commit();
      one_ms.push_back(MsSince(t0));
    }
    ColoredMesh whole;
    for (const auto& [key, piece] : model.pieces) {
      const int base = static_cast<int>(whole.mesh.vertices.size());
      whole.mesh.vertices.insert(whole.mesh.vertices.end(), piece.mesh.vertices.begin(),
                                 piece.mesh.vertices.end());
      for (const Eigen::Vector3i& t : piece.mesh.triangles)
        whole.mesh.triangles.push_back(t + Eigen::Vector3i::Constant(base));
      whole.rgb.insert(whole.rgb.end(), piece.rgb.begin(), piece.rgb.end());
    }
    for (int i = 0; i < 5; ++i) {
      LiveOverlay fresh(cam, robot, oo);
      Clock::time_point t0 = Clock::now();
      for (const auto& [key, piece] : model.pieces) fresh.SetPiece(key, piece);
      fresh.Commit();
      all_ms.push_back(MsSince(t0));
      LiveOverlay one(cam, robot, oo);
      t0 = Clock::now();
      one.SetPiece(1, whole);
      one.Commit();
      single_geom_ms.push_back(MsSince(t0));
    }
    j["updates"] = {{"one_piece_set_and_commit_ms", SummaryMs(one_ms)},
                    {"one_piece_triangles", mid->second.mesh.triangles.size()},
                    {"all_pieces_build_ms", SummaryMs(all_ms)},
                    {"whole_model_as_one_geometry_ms", SummaryMs(single_geom_ms)}};
  }
  std::cout << DumpJson(j) << std::endl;
  if (!opt.out.empty()) WriteJsonFile(opt.out, j);
  return 0;
}

}  // namespace
}  // namespace tp::station

int main(int argc, char** argv) {
  try {
    return tp::station::Run(tp::station::Parse(argc, argv));
  } catch (const tp::InputError& e) {
    std::cerr << e.what() << std::endl;
    return 2;
  }
}
