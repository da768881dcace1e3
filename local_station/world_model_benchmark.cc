// world_model_benchmark: a region update in the incremental world model (world_model.h: the
// changed piece rebuilt, the model composed of pieces) against today's whole rebuild
// (station.cc BuilderThread: all points -> OccupiedVoxels -> GreedyVoxelMesh ->
// CollisionModel::FromMesh) on the same scene, one thread, the same process; prints JSON.
//
// Input: a docking stream as PLY files, written by the acquisition node from the rendered docking
// dataset:
//   tp_acquire --dataset out/demo/docking_remote --ply DIR --quiet
// (30 frame sets, 7 cameras; triples t0..t2 learn the background on frames 0..4 and emit regions
// for frames 5..29): DIR/background_<triple>.ply (one background piece per triple; the fused
// background file is not what the station receives and is skipped) and
// DIR/<triple>_f<frame>_r<id>.ply (one live region). The stream is replayed in frame order into a
// SceneModel (default workspace); a triple's region absent from its next frame is removed then
// (a RegionFrame lists the regions still changed). Every region update (and every removal) is one
// event: after it, both builders are timed on the scene as it stands.
//
// Also measured per event: voxels and triangles of the whole-scene voxelisation vs the pieces
// (voxels are counted per piece: see world_model.h), the voxels the pieces lose and where (near
// the dock's slot), and the coloured meshes' triangle counts against the uncoloured ones.
//
//   world_model_benchmark --regions DIR [--out file.json] [--max_events N] [--per_piece_only]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <unordered_set>

#include "acquisition/point_region.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "haptic_ctrl/contact_config.h"
#include "local_station/world_model.h"
#include "sim/docking_scenario.h"

namespace tp::station {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

uint64_t VoxelKey(const Eigen::Vector3i& v) {
  return (static_cast<uint64_t>(v.x() + (1 << 20)) << 42) |
         (static_cast<uint64_t>(v.y() + (1 << 20)) << 21) |
         static_cast<uint64_t>(v.z() + (1 << 20));
}

acq::PointRegion Load(const fs::path& path, const std::string& source, uint32_t id, int64_t frame) {
  acq::PointRegion r;
  r.source = source;
  r.region_id = id;
  r.frame_index = frame;
  acq::ReadPly(path.string(), &r.points, &r.colors);
  r.UpdateBox();
  return r;
}

// The pieces' voxels (and mean colours) as the world model counts them (world_model.h, VOXELS PER
// PIECE): one set per piece.
struct PieceVoxels {
  std::vector<Eigen::Vector3i> voxels;
  std::vector<std::array<uint8_t, 3>> rgb;
};
std::vector<PieceVoxels> VoxelsOfPieces(const PiecesSnapshot& ps, const WorldModelOptions& wo,
                                        VoxelCounts* bg_counts) {
  std::vector<PieceVoxels> out;
  std::vector<Eigen::Vector3d> bg;
  std::vector<acq::Rgb8> bg_rgb;
  auto add = [&](const std::vector<Eigen::Vector3d>& pts, const std::vector<acq::Rgb8>& rgb,
                 const VoxelCounts* base) {
    PieceVoxels pv;
    OccupiedVoxelsColored(pts, rgb, wo.voxels, &pv.voxels, &pv.rgb, base);
    out.push_back(std::move(pv));
  };
  for (const PiecePoints& pp : ps.changed) {
    if (!pp.key.background) continue;
    bg.insert(bg.end(), pp.points.begin(), pp.points.end());
    bg_rgb.insert(bg_rgb.end(), pp.colors.begin(), pp.colors.end());
    if (!wo.merge_backgrounds) add(pp.points, pp.colors, nullptr);
  }
  if (wo.merge_backgrounds) add(bg, bg_rgb, nullptr);
  *bg_counts = CountVoxelPoints(bg, wo.voxels.voxel_m);
  for (const PiecePoints& pp : ps.changed)
    if (!pp.key.background)
      add(pp.points, pp.colors, wo.regions_count_background ? bg_counts : nullptr);
  return out;
}

struct Event {
  std::string kind;  // "region" or "remove"
  int64_t frame = 0;
  double whole_s = 0, pieced_s = 0;
  double pieced_colour_s = 0;  // of pieced_s: the coloured mesh (the overlay's; whole has none)
  int whole_voxels = 0, pieced_voxels = 0, union_voxels = 0, lost_voxels = 0, lost_near_slot = 0;
  int lost_near_slot_with_bg = 0;  // of those, voxels holding >= 1 background point
  int whole_triangles = 0, pieced_triangles = 0, rebuilt = 0;
};

int Run(const std::string& dir, const std::string& out_path, int max_events, bool per_piece_only) {
  TP_THROW_UNLESS(fs::is_directory(dir), "--regions " << dir << ": not a directory");
  std::map<std::string, fs::path> backgrounds;
  std::map<int64_t, std::map<std::string, std::map<uint32_t, fs::path>>> frames;
  const std::regex region_re(R"(([A-Za-z0-9]+)_f(\d+)_r(\d+)\.ply)");
  const std::regex bg_re(R"(background_([A-Za-z0-9]+)\.ply)");
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    std::smatch m;
    if (std::regex_match(name, m, bg_re) && m[1] != "fused") backgrounds[m[1]] = e.path();
    if (std::regex_match(name, m, region_re))
      frames[std::stoll(m[2])][m[1]][static_cast<uint32_t>(std::stoul(m[3]))] = e.path();
  }
  TP_THROW_UNLESS(!backgrounds.empty() && !frames.empty(),
                  "--regions " << dir << ": no background_<triple>.ply or region files");

  WorldModelOptions wo;  // the station's voxel_m 2.5 mm, min_points 4
  wo.merge_backgrounds = wo.regions_count_background = !per_piece_only;
  SceneModel scene;
  WorldModel world(wo);
  // The slot (the "inside" volume of the contact config, task frame -> station frame), grown by
  // 1 cm: lost voxels there would matter for the laptop's 5 mm clearance.
  const haptic::ContactConfig cc = haptic::LoadContactConfig(sim::DefaultContactConfig());
  auto near_slot = [&](const Eigen::Vector3i& v) {
    const Eigen::Vector3d p =
        cc.station_from_task.transpose() * (v.cast<double>() * wo.voxels.voxel_m);
    return ((p.array() >= cc.slot_min_in_task.array() - 0.01).all() &&
            (p.array() <= cc.slot_max_in_task.array() + 0.01).all());
  };

  std::vector<Event> events;
  PiecesSnapshot peak;
  std::shared_ptr<const haptic::CollisionModel> peak_whole, peak_pieced;
  int peak_voxels = -1;
  SceneSnapshot whole_snap;
  uint64_t whole_have = 0;
  int64_t publish_checks = 0;
  // Times both builders on the scene as it stands (after one change).
  auto measure = [&](const std::string& kind, int64_t frame) {
    Event ev;
    ev.kind = kind;
    ev.frame = frame;
    // Pieced: the changed piece(s) rebuilt, composed, and the haptic model made.
    const auto t0 = Clock::now();
    const auto snap = world.Update(scene);
    const auto haptic_model = world.HapticModel();
    const auto t1 = Clock::now();
    ev.pieced_s = Seconds(t0, t1);
    // Whole: the station's BuilderThread body.
    const auto t2 = Clock::now();
    TP_CHECK(scene.SnapshotIfNewer(whole_have, &whole_snap));
    whole_have = whole_snap.version;
    const std::vector<Eigen::Vector3i> voxels = OccupiedVoxels(whole_snap.points, wo.voxels);
    std::shared_ptr<const haptic::CollisionModel> whole = haptic::CollisionModel::FromMesh(
        GreedyVoxelMesh(voxels, wo.voxels.voxel_m, "whole"), "whole");
    const auto t3 = Clock::now();
    ev.whole_s = Seconds(t2, t3);
    publish_checks += haptic_model != nullptr;
    ev.whole_voxels = static_cast<int>(voxels.size());
    ev.whole_triangles = whole->num_triangles();
    ev.rebuilt = snap ? static_cast<int>(snap->changed.size()) : 0;
    if (snap)
      for (const PieceKey& k : snap->changed) ev.pieced_colour_s += snap->Find(k)->colour_s;
    // Voxels per piece vs over all points (recomputed outside the timing).
    std::unordered_set<uint64_t> uni, all;
    for (const auto& v : voxels) all.insert(VoxelKey(v));
    PiecesSnapshot ps;
    TP_CHECK(scene.PiecesIfNewer(0, &ps));
    VoxelCounts bg_counts;
    for (const PieceVoxels& pv : VoxelsOfPieces(ps, wo, &bg_counts))
      for (const auto& v : pv.voxels) {
        ++ev.pieced_voxels;
        uni.insert(VoxelKey(v));
        TP_CHECK(all.count(VoxelKey(v)));  // pieced voxels are a subset of the whole's
      }
    if (ev.whole_voxels > peak_voxels) {  // the fullest scene: for the colour measurement
      peak_voxels = ev.whole_voxels;
      peak = ps;
      peak_whole = whole;
      peak_pieced = world.snapshot()->collision;
    }
    ev.union_voxels = static_cast<int>(uni.size());
    for (const auto& v : voxels)
      if (!uni.count(VoxelKey(v))) {
        ++ev.lost_voxels;
        if (near_slot(v)) {
          ++ev.lost_near_slot;
          ev.lost_near_slot_with_bg += bg_counts.count(VoxelKey(v)) > 0;
        }
      }
    const auto cur = world.snapshot();
    ev.pieced_triangles = cur && cur->collision ? cur->collision->num_triangles() : 0;
    events.push_back(ev);
  };

  // The backgrounds: the first (full) build of both.
  for (const auto& [source, path] : backgrounds)
    TP_CHECK(scene.UpdateBackground(Load(path, source, 0, 0), {}) == UpdateVerdict::kAccepted);
  measure("backgrounds", 0);
  std::map<std::string, std::set<uint32_t>> live;
  for (const auto& [frame, sources] : frames) {
    for (const auto& [source, regions] : sources) {
      for (const auto& [id, path] : regions) {
        if (max_events > 0 && static_cast<int>(events.size()) > max_events) break;
        const UpdateVerdict v = scene.UpdateRegion(Load(path, source, id, frame), {});
        if (v != UpdateVerdict::kAccepted) {
          std::fprintf(stderr, "%s: %s\n", path.c_str(), VerdictName(v));
          continue;
        }
        live[source].insert(id);
        measure("region", frame);
      }
      // Regions of this triple not in this frame: removed.
      for (auto it = live[source].begin(); it != live[source].end();) {
        if (regions.count(*it) ||
            (max_events > 0 && static_cast<int>(events.size()) > max_events)) {
          ++it;
          continue;
        }
        scene.RemoveRegion(source, *it, frame);
        it = live[source].erase(it);
        measure("remove", frame);
      }
    }
  }

  // Coloured vs uncoloured triangles over the pieces of the fullest scene of the stream.
  Json colour = Json::array();
  {
    VoxelCounts bg_counts;
    const std::vector<PieceVoxels> pieces = VoxelsOfPieces(peak, wo, &bg_counts);
    for (const int q : {1, 8, 16, 32, 256}) {
      int64_t tris = 0, plain = 0;
      for (const PieceVoxels& pv : pieces) {
        if (pv.voxels.empty()) continue;
        tris += static_cast<int64_t>(
            GreedyVoxelMeshColored(pv.voxels, pv.rgb, wo.voxels.voxel_m, q, "c")
                .mesh.triangles.size());
        plain += static_cast<int64_t>(
            GreedyVoxelMesh(pv.voxels, wo.voxels.voxel_m, "p").triangles.size());
      }
      Json j;
      j["rgb_quantum"] = q;
      j["triangles_coloured"] = tris;
      j["triangles_uncoloured"] = plain;
      j["ratio"] = plain > 0 ? static_cast<double>(tris) / plain : 0.0;
      colour.push_back(j);
    }
  }

  std::vector<double> whole_region, pieced_region, pieced_region_no_colour, whole_remove,
      pieced_remove, lost_frac;
  size_t peak_event = 0;
  int max_lost = 0, max_lost_slot = 0, max_lost_slot_bg = 0, max_rebuilt = 0;
  for (const Event& e : events) {
    if (e.kind == "region") {
      whole_region.push_back(e.whole_s);
      pieced_region.push_back(e.pieced_s);
      pieced_region_no_colour.push_back(e.pieced_s - e.pieced_colour_s);
      max_rebuilt = std::max(max_rebuilt, e.rebuilt);
    } else if (e.kind == "remove") {
      whole_remove.push_back(e.whole_s);
      pieced_remove.push_back(e.pieced_s);
    }
    lost_frac.push_back(e.whole_voxels > 0 ? static_cast<double>(e.lost_voxels) / e.whole_voxels
                                           : 0.0);
    max_lost = std::max(max_lost, e.lost_voxels);
    if (e.whole_voxels > events[peak_event].whole_voxels) peak_event = &e - &events[0];
    max_lost_slot = std::max(max_lost_slot, e.lost_near_slot);
    max_lost_slot_bg = std::max(max_lost_slot_bg, e.lost_near_slot_with_bg);
  }
  const Event& last = events[peak_event];
  const WorldModelStats st = world.stats();
  Json j;
  j["benchmark"] = "world_model_benchmark";
  j["input"] = dir;
  j["backgrounds"] = static_cast<int>(backgrounds.size());
  j["frames"] = static_cast<int>(frames.size());
  j["events"] = static_cast<int>(events.size());
  j["voxel_m"] = wo.voxels.voxel_m;
  j["min_points"] = wo.voxels.min_points;
  j["rgb_quantum"] = wo.rgb_quantum;
  j["merge_backgrounds"] = wo.merge_backgrounds;
  j["regions_count_background"] = wo.regions_count_background;
  Json t;
  t["first_build_ms"] = {{"whole", events[0].whole_s * 1e3}, {"pieced", events[0].pieced_s * 1e3}};
  t["region_update_ms"] = {
      {"whole", ToJson(Summarize(whole_region), 1e3)},
      {"pieced", ToJson(Summarize(pieced_region), 1e3)},
      {"pieced_without_colour_mesh", ToJson(Summarize(pieced_region_no_colour), 1e3)}};
  t["removal_ms"] = {{"whole", ToJson(Summarize(whole_remove), 1e3)},
                     {"pieced", ToJson(Summarize(pieced_remove), 1e3)}};
  t["p50_speedup_region_update"] = Percentile(whole_region, 0.5) / Percentile(pieced_region, 0.5);
  t["p95_speedup_region_update"] = Percentile(whole_region, 0.95) / Percentile(pieced_region, 0.95);
  t["max_pieces_rebuilt_per_region_update"] = max_rebuilt;
  j["timing"] = t;
  Json v;
  v["peak_scene_event"] = static_cast<int>(peak_event);
  v["peak_scene"] = {
      {"whole_voxels", last.whole_voxels},        {"pieced_voxels_sum", last.pieced_voxels},
      {"pieced_voxels_union", last.union_voxels}, {"lost_voxels", last.lost_voxels},
      {"lost_near_slot", last.lost_near_slot},    {"whole_triangles", last.whole_triangles},
      {"pieced_triangles", last.pieced_triangles}};
  v["lost_fraction_over_events"] = ToJson(Summarize(lost_frac));
  v["max_lost_voxels"] = max_lost;
  v["max_lost_near_slot"] = max_lost_slot;
  v["max_lost_near_slot_with_background_points"] = max_lost_slot_bg;
  v["extra_voxels_in_pieces"] = 0;  // checked per event (TP_CHECK): pieced is a subset of whole
  j["voxels"] = v;
  j["colour_triangles_peak_scene"] = colour;
  j["peak_scene_whole_voxels"] = peak_voxels;
  // The laptop box (contact config size) at random places in the peak scene's bounds: where the
  // whole and the pieced model disagree on a collision (seeded).
  if (peak_whole && peak_pieced) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (int i = 0; i < peak_whole->num_triangles(); ++i)
      for (int k = 0; k < 3; ++k) {
        lo = lo.cwiseMin(peak_whole->vertex(i, k));
        hi = hi.cwiseMax(peak_whole->vertex(i, k));
      }
    std::mt19937 rng(14);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    haptic::BoxProbe pw(cc.laptop_size), pp(cc.laptop_size), p8(cc.laptop_size);
    p8.set_hit_capacity(8);  // the peer: collect 8 then stop (the behaviour before pieces)
    std::vector<double> hits8_whole_s;
    int both = 0, only_whole = 0, only_pieced = 0, neither = 0, hits_differ = 0;
    std::vector<double> collide_whole_s, collide_pieced_s, hits_whole_s, hits_pieced_s;
    const int n = 20000;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d c =
          lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
      const auto q0 = Clock::now();
      const bool a = pw.Collides(*peak_whole, c);
      const auto q1 = Clock::now();
      const bool b = pp.Collides(*peak_pieced, c);
      const auto q2 = Clock::now();
      collide_whole_s.push_back(Seconds(q0, q1));
      collide_pieced_s.push_back(Seconds(q1, q2));
      both += a && b;
      only_whole += a && !b;
      only_pieced += !a && b;
      neither += !a && !b;
      int ta[8], tb[8];
      const auto h0 = Clock::now();
      const bool ha = pw.HitTriangles(*peak_whole, c, ta, 8) > 0;
      const auto h1 = Clock::now();
      const bool hb = pp.HitTriangles(*peak_pieced, c, tb, 8) > 0;
      const auto h2 = Clock::now();
      p8.HitTriangles(*peak_whole, c, ta, 8);
      const auto h3 = Clock::now();
      if (a) {  // timed where the box overlaps the model
        hits_whole_s.push_back(Seconds(h0, h1));
        hits_pieced_s.push_back(Seconds(h1, h2));
        hits8_whole_s.push_back(Seconds(h2, h3));
      }
      hits_differ += ha != hb;
    }
    j["peak_scene_laptop_probe"] = {
        {"samples", n},
        {"laptop_size_m", {cc.laptop_size.x(), cc.laptop_size.y(), cc.laptop_size.z()}},
        {"both_collide", both},
        {"only_whole_collides", only_whole},
        {"only_pieced_collides", only_pieced},
        {"neither", neither},
        {"hit_overflows_whole", pw.hit_overflows()},
        {"hit_overflows_pieced", pp.hit_overflows()},
        {"pieces", peak_pieced->num_pieces()},
        {"hit_sets_differ_in_emptiness", hits_differ},
        {"collides_us",
         {{"whole", ToJson(Summarize(collide_whole_s), 1e6)},
          {"pieced", ToJson(Summarize(collide_pieced_s), 1e6)}}},
        {"hit_triangles_us_when_colliding",
         {{"whole", ToJson(Summarize(hits_whole_s), 1e6)},
          {"pieced", ToJson(Summarize(hits_pieced_s), 1e6)},
          {"whole_capacity_8", ToJson(Summarize(hits8_whole_s), 1e6)}}}};
  }
  Json per_event = Json::array();
  for (const Event& e : events)
    per_event.push_back({e.kind, e.frame, std::round(e.whole_s * 1e5) / 1e2,
                         std::round(e.pieced_s * 1e5) / 1e2, e.whole_voxels, e.union_voxels,
                         e.lost_near_slot, e.lost_near_slot_with_bg, e.whole_triangles,
                         e.pieced_triangles});
  j["event_table_columns"] = {"kind",           "frame",           "whole_ms",
                              "pieced_ms",      "whole_voxels",    "pieced_voxels_union",
                              "lost_near_slot", "whole_triangles", "pieced_triangles"};
  j["event_table"] = per_event;
  j["world_stats"] = {{"snapshots", st.snapshots},
                      {"builds", st.builds},
                      {"failures", st.failures},
                      {"haptic_models", publish_checks}};
  std::printf("%s\n", DumpJson(j).c_str());
  if (!out_path.empty()) WriteJsonFile(out_path, j);
  return 0;
}

}  // namespace
}  // namespace tp::station

int main(int argc, char** argv) {
  tp::ArgParser args("world_model_benchmark",
                     "A region update in the pieced world model vs the whole rebuild; JSON.");
  std::string regions, out;
  int max_events = 0;
  bool per_piece_only = false;
  args.AddFlag("--per_piece_only", &per_piece_only,
               "every piece counts its own points alone (merge_backgrounds and "
               "regions_count_background off)");
  args.AddString("--regions", &regions, "DIR", "PLY files from tp_acquire --ply (required)");
  args.AddString("--out", &out, "FILE", "also write the JSON here");
  args.AddInt("--max_events", &max_events, "N", "stop after N events (0: all)");
  if (int code = args.Parse(argc, argv); code >= 0) return code;
  try {
    TP_THROW_UNLESS(!regions.empty(), "--regions DIR is required");
    return tp::station::Run(regions, out, max_events, per_piece_only);
  } catch (const tp::InputError& e) {
    std::fprintf(stderr, "world_model_benchmark: %s\n", e.what());
    return 3;
  }
}
