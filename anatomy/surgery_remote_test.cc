// The remote patient reconstructed (issue 16 part 2): the head CT's skin as the surgery_remote
// scene (datasets/synthetic/scenes/surgery_remote.yaml), rendered for the seven-camera rig and run
// through the acquisition node (trinocular stereo, change detection) like any other scene, then
// measured against the renderer's ground truth and registered to the CT.
//
// Measures (the station end-to-end test's method, tests/station_e2e_test.cc: a grid of 5 mm cells,
// the fraction of one point set with a point of the other within 5 mm):
//   coverage  - of the skin the three reference cameras see at frame 0 (rendered depth where the
//               mask is the skin, every 2nd pixel), the fraction with a received background point
//               within 5 mm;
//   accuracy  - of the received background points in the head's workspace box, the fraction within
//               5 mm of the rendered surface (all objects, frame 0, every pixel);
//   density   - received points on the skin (within 5 mm of it) per cm^2 of visible skin (the skin
//               mesh's triangles whose centroid lies within 2 mm of a visible ground-truth point);
//   change    - the regions of the last frame: their points, and the fraction within 5 mm of that
//               frame's rendered surface (the turned head);
//   registration - the CT skin registered (anatomy/ct_registration.h, coarse + fine) to the
//               received points in the workspace box, TRE on the CT bone surface's vertices against
//               the scene's ground-truth placement (world_from_head(0) * head_from_ct), by the code
//               tp_bench_registration uses (TargetRegistrationErrors).
//
// SurgeryRemote.InProcessReconstruction (CTest): the CT from TP_DATASETS, no decimation (the
// renderer takes the 317k-triangle skin), the scene's first 10 frame sets (the turn starts at
// frame 5, the background is learned from frames 0-4), edge anti-aliasing off.
// SurgeryRemote.DISABLED_MeasureRenderedDataset (not in CTest; the script runs it with
// --gtest_also_run_disabled_tests): the same measures on scripts/surgery_scene.sh's outputs
// (tp_synth's dataset, tp_acquire's PLY files), named by SURGERY_MEASURE_* variables; it skips
// without them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <regex>
#include <unordered_map>

#include "acquisition/acquisition_node.h"
#include "acquisition/point_region.h"
#include "anatomy/ct_registration.h"
#include "anatomy/ct_volume.h"
#include "anatomy/iso_surface.h"
#include "anatomy/surface_mesh.h"
#include "core/json.h"
#include "core/stats.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "core/yaml.h"
#include "datasets/dataset_io.h"
#include "datasets/frame_source.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace tp {
namespace {

namespace fs = std::filesystem;
using Vec3 = Eigen::Vector3d;

constexpr int kSkinId = 30;        // the skin object's id in surgery_remote.yaml
constexpr double kRadius = 0.005;  // the 5 mm of issue 14's coverage target
// The head's workspace box (world, m): the head spans x -0.080..0.079 (the drape's face at
// x = -0.068), y -0.046..0.147, z 0.780 (headrest top)..1.002 at frame 0; the box keeps 1 cm above
// the headrest and 8 mm off the drape, and 1.5-2 cm of margin elsewhere.
const Eigen::Vector3d kBoxMin(-0.060, -0.065, 0.790), kBoxMax(0.095, 0.165, 1.020);

bool InBox(const Vec3& p) {
  return (p.array() >= kBoxMin.array()).all() && (p.array() <= kBoxMax.array()).all();
}

// Points of a cloud in a grid of cells of side `radius`: "is there a point within radius of q".
class PointGrid {
 public:
  PointGrid(const std::vector<Vec3>& cloud, double radius) : r_(radius) {
    grid_.reserve(cloud.size());
    for (const Vec3& p : cloud) grid_.emplace(Cell(p, 0, 0, 0), p);
  }
  bool Near(const Vec3& q) const {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto [b, e] = grid_.equal_range(Cell(q, dx, dy, dz));
          for (auto it = b; it != e; ++it)
            if ((it->second - q).squaredNorm() <= r_ * r_) return true;
        }
    return false;
  }

 private:
  uint64_t Cell(const Vec3& p, int dx, int dy, int dz) const {
    const auto c = [&](double v, int d) {
      return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v / r_)) + d + (1 << 20));
    };
    return (c(p.x(), dx) << 42) | (c(p.y(), dy) << 21) | c(p.z(), dz);
  }
  double r_;
  std::unordered_multimap<uint64_t, Vec3> grid_;
};

// Fraction of `query` with a point of `cloud` within `radius`.
double FractionWithin(const std::vector<Vec3>& query, const std::vector<Vec3>& cloud,
                      double radius) {
  const PointGrid grid(cloud, radius);
  int64_t hit = 0;
  for (const Vec3& q : query) hit += grid.Near(q);
  return query.empty() ? 0 : static_cast<double>(hit) / static_cast<double>(query.size());
}

std::vector<Vec3> Within(const std::vector<Vec3>& query, const std::vector<Vec3>& cloud,
                         double radius) {
  const PointGrid grid(cloud, radius);
  std::vector<Vec3> out;
  for (const Vec3& q : query)
    if (grid.Near(q)) out.push_back(q);
  return out;
}

// One reference camera's ground truth: rendered depth and object ids.
struct GtView {
  PinholeCamera camera;
  Rigid3d world_from_cam;
  cv::Mat depth, mask;
};

// World points of the views' depth, every `step`-th pixel; only object `id` when id > 0.
std::vector<Vec3> GtPoints(const std::vector<GtView>& views, int step, int id) {
  std::vector<Vec3> out;
  for (const GtView& v : views)
    for (int y = 0; y < v.depth.rows; y += step)
      for (int x = 0; x < v.depth.cols; x += step) {
        const float d = v.depth.at<float>(y, x);
        if (!(d > 0) || (id > 0 && v.mask.at<uint8_t>(y, x) != id)) continue;
        out.push_back(v.world_from_cam * v.camera.UnprojectDepth(Eigen::Vector2d(x, y), d));
      }
  return out;
}

std::vector<Vec3> ToDouble(const std::vector<Eigen::Vector3f>& p) {
  std::vector<Vec3> out;
  out.reserve(p.size());
  for (const auto& q : p) out.push_back(q.cast<double>());
  return out;
}

// The skin object's pose in its frame (head_from_ct), read from the scene file.
Rigid3d HeadFromCt(const std::string& scene_path) {
  const YamlReader reader = YamlReader::FromString(ReadTextFile(scene_path), scene_path);
  const YamlNode objects = YamlNode::Root(reader)["objects"];
  for (int i = 0; i < objects.size(); ++i)
    if (objects.At(i).GetString("name") == "skin") return ParsePose(objects.At(i)["pose"]);
  ADD_FAILURE() << scene_path << ": no object 'skin'";
  return Rigid3d();
}

struct MeasureInput {
  const Scene* scene = nullptr;
  Rigid3d head_from_ct;
  std::vector<GtView> gt_first, gt_last;  // reference cameras' truth at frame 0 and the last frame
  double t_last = 0;
  std::vector<Vec3> background;  // the triples' background points (world)
  std::vector<Vec3> regions;     // the last frame's changed regions (world)
  int num_regions = 0;
  const SurfaceMesh* skin_ct = nullptr;  // for the visible area and the registration
  const SurfaceMesh* bone_ct = nullptr;  // TRE targets
  // The Open3D peer (scripts/open3d_register.py) on the same observed points, when given: returns
  // its world_from_ct and its JSON.
  std::function<Rigid3d(const std::vector<Vec3>& observed, Json* peer_json)> peer;
};

struct Measures {
  double coverage = 0, accuracy = 0, skin_points = 0, visible_skin_cm2 = 0, density_per_cm2 = 0;
  double region_points = 0, region_accuracy = 0, region_on_skin = 0;
  double tre_median_mm = 0, tre_max_mm = 0, re_tre_median_mm = 0, re_tre_max_mm = 0;
  bool used = false, re_used = false;
  Json json;
};

Measures Measure(const MeasureInput& in) {
  Measures m;
  const std::vector<Vec3> skin_truth = GtPoints(in.gt_first, 2, kSkinId);
  const std::vector<Vec3> skin_truth_dense = GtPoints(in.gt_first, 1, kSkinId);
  const std::vector<Vec3> truth_all = GtPoints(in.gt_first, 1, 0);
  EXPECT_GT(skin_truth.size(), 2000u);
  m.coverage = FractionWithin(skin_truth, in.background, kRadius);
  std::vector<Vec3> boxed;
  for (const Vec3& p : in.background)
    if (InBox(p)) boxed.push_back(p);
  m.accuracy = FractionWithin(boxed, truth_all, kRadius);
  const std::vector<Vec3> on_skin = Within(boxed, skin_truth_dense, kRadius);
  m.skin_points = static_cast<double>(on_skin.size());
  // Visible skin area: triangles of the placed CT skin with their centroid near a visible point.
  const Rigid3d world_from_ct0 = in.scene->WorldFrom("head", 0) * in.head_from_ct;
  std::vector<Vec3> centroids;
  std::vector<double> areas;
  for (const Eigen::Vector3i& t : in.skin_ct->triangles) {
    const Vec3 a = in.skin_ct->vertices[t[0]], b = in.skin_ct->vertices[t[1]],
               c = in.skin_ct->vertices[t[2]];
    centroids.push_back(world_from_ct0 * ((a + b + c) / 3));
    areas.push_back(0.5 * (b - a).cross(c - a).norm());
  }
  double area = 0;
  const PointGrid visible(skin_truth_dense, 0.002);
  for (size_t i = 0; i < centroids.size(); ++i)
    if (visible.Near(centroids[i])) area += areas[i];
  m.visible_skin_cm2 = area * 1e4;
  m.density_per_cm2 = m.visible_skin_cm2 > 0 ? m.skin_points / m.visible_skin_cm2 : 0;
  // The changed region of the last frame against that frame's truth (the turned head).
  const std::vector<Vec3> truth_last = GtPoints(in.gt_last, 1, 0);
  const std::vector<Vec3> skin_last = GtPoints(in.gt_last, 1, kSkinId);
  m.region_points = static_cast<double>(in.regions.size());
  m.region_accuracy = FractionWithin(in.regions, truth_last, kRadius);
  m.region_on_skin = FractionWithin(in.regions, skin_last, kRadius);

  // The CT registered to the received points (no prior pose), then re-registered from that pose
  // to the turned head's points (the last frame's changed regions in the box).
  const CtRegistration reg(in.skin_ct->vertices);
  const CtRegistrationResult r = reg.Register(boxed);
  const std::vector<double> e =
      TargetRegistrationErrors(in.bone_ct->vertices, r.estimate, world_from_ct0);
  m.tre_median_mm = Percentile(e, 0.5) * 1e3;
  m.tre_max_mm = Percentile(e, 1.0) * 1e3;
  m.used = r.used;
  std::vector<Vec3> turned;
  for (const Vec3& p : in.regions)
    if (InBox(p)) turned.push_back(p);
  const Rigid3d world_from_ct_last = in.scene->WorldFrom("head", in.t_last) * in.head_from_ct;
  CtRegistrationResult r2;
  if (turned.size() >= 100) {
    r2 = reg.Refine(turned, r.estimate);
    const std::vector<double> e2 =
        TargetRegistrationErrors(in.bone_ct->vertices, r2.estimate, world_from_ct_last);
    m.re_tre_median_mm = Percentile(e2, 0.5) * 1e3;
    m.re_tre_max_mm = Percentile(e2, 1.0) * 1e3;
    m.re_used = r2.used;
  }
  const double turn_deg =
      Eigen::AngleAxisd(world_from_ct_last.rotation * world_from_ct0.rotation.inverse()).angle() *
      180 / M_PI;
  m.json = {{"coverage_5mm", m.coverage},
            {"skin_truth_points", skin_truth.size()},
            {"accuracy_5mm", m.accuracy},
            {"background_points_in_box", boxed.size()},
            {"background_points", in.background.size()},
            {"skin_points", m.skin_points},
            {"visible_skin_cm2", m.visible_skin_cm2},
            {"density_points_per_cm2", m.density_per_cm2},
            {"change",
             {{"last_frame_t_s", in.t_last},
              {"head_turn_deg", turn_deg},
              {"regions", in.num_regions},
              {"region_points", m.region_points},
              {"region_accuracy_5mm", m.region_accuracy},
              {"region_on_skin_5mm", m.region_on_skin}}},
            {"registration",
             {{"tre_mm", {{"median", m.tre_median_mm}, {"max", m.tre_max_mm}}},
              {"used", r.used},
              {"reason", r.reason},
              {"fitness", r.fitness},
              {"inlier_rmse_mm", r.inlier_rmse_m * 1e3},
              {"coarse_ms", r.coarse_s * 1e3},
              {"fine_ms", r.fine_s * 1e3},
              {"observed_points", boxed.size()},
              {"re_registration",
               {{"tre_mm", {{"median", m.re_tre_median_mm}, {"max", m.re_tre_max_mm}}},
                {"used", r2.used},
                {"reason", r2.reason},
                {"fitness", r2.fitness},
                {"inlier_rmse_mm", r2.inlier_rmse_m * 1e3},
                {"fine_ms", r2.fine_s * 1e3},
                {"observed_points", turned.size()}}}}}};
  if (in.peer) {
    Json pj;
    const Rigid3d est = in.peer(boxed, &pj);
    const std::vector<double> ep =
        TargetRegistrationErrors(in.bone_ct->vertices, est, world_from_ct0);
    double fit = 0, rmse = 0;
    reg.Evaluate(boxed, est, &fit, &rmse);
    m.json["registration_open3d"] = {
        {"tre_mm", {{"median", Percentile(ep, 0.5) * 1e3}, {"max", Percentile(ep, 1.0) * 1e3}}},
        {"used", fit >= reg.options().min_fitness && rmse <= reg.options().max_rmse_m},
        {"fitness", fit},
        {"inlier_rmse_mm", rmse * 1e3},
        {"coarse_ms", pj.at("coarse_s").get<double>() * 1e3},
        {"fine_ms", pj.at("fine_s").get<double>() * 1e3},
        {"version", pj.at("open3d")}};
  }
  std::printf("surgery_remote measures: %s\n", DumpJson(m.json).c_str());
  return m;
}

// Collects what the node emits: the backgrounds, and each triple's latest regions.
class CollectingSink : public acq::RegionSink {
 public:
  void PublishBackground(const acq::PointRegion& b) override {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& p : b.points) background.push_back(p.cast<double>());
  }
  void PublishRegions(const acq::RegionFrame& f) override {
    std::lock_guard<std::mutex> lock(mu_);
    last[f.source] = f;
  }
  std::vector<Vec3> background;
  std::map<std::string, acq::RegionFrame> last;

 private:
  std::mutex mu_;
};

SurfaceMesh Extract(const CtVolume& ct, double iso, const std::string& name) {
  IsoSurfaceOptions o;
  o.iso_value = iso;
  o.name = name;
  o.max_triangles = 0;  // the renderer and the registration take the full surface
  return ExtractIsoSurface(ct, o);
}

TEST(SurgeryRemote, InProcessReconstruction) {
  const std::string volume = testing::FindDataset("ct_head_invesalius/head_ct_0051.mha");
  if (volume.empty()) {
    TP_SKIP_OR_FAIL("no head CT under TP_DATASETS (" << testing::DatasetsDir()
                                                     << "/ct_head_invesalius/head_ct_0051.mha)");
  }
  const CtVolume ct = ReadCtVolume(volume);
  const SurfaceMesh skin = Extract(ct, -400, "skin");
  const SurfaceMesh bone = Extract(ct, 300, "bone");
  // The scene file next to its mesh, as scripts/surgery_scene.sh lays them out.
  const std::string dir = testing::MakeTempDir("surgery_remote_test");
  WritePly(skin, dir + "/surgery_anatomy/skin.ply");
  const std::string scene_path = dir + "/surgery_remote.yaml";
  WriteTextFile(scene_path, ReadTextFile(std::string(TP_SCENES_DIR) + "/surgery_remote.yaml"));
  auto scene = std::make_shared<Scene>(LoadScene(scene_path));
  scene->num_frames = 10;  // frames 0-4 learn the background, the turn starts at frame 5
  for (SceneCamera& c : scene->cameras) c.antialias = 1;
  scene->light.shadows = false;  // half the rays: the test renders 70 views

  // Ground truth: the reference cameras' depth and ids at frame 0 and frame 9.
  MeasureInput in;
  in.scene = scene.get();
  in.head_from_ct = HeadFromCt(scene_path);
  in.t_last = scene->TimeOfFrame(scene->num_frames - 1);
  {
    Renderer renderer(*scene);
    RenderOptions ro;
    ro.sensor_effects = false;
    for (double t : {0.0, in.t_last}) {
      renderer.SetTime(t);
      for (const char* cam : {"cam0", "cam2", "cam4"}) {
        RenderOutput out;
        renderer.Render(scene->camera(cam).camera, scene->WorldFrom(cam, t), 1, ro, 0, &out);
        (t == 0 ? in.gt_first : in.gt_last)
            .push_back({scene->camera(cam).camera, scene->WorldFrom(cam, t), out.depth, out.mask});
      }
    }
  }

  // The acquisition node on the live render, as tp_acquire --scene ... --mode quality runs it.
  SyntheticSourceOptions so;
  so.depth = false;
  so.masks = false;
  SyntheticFrameSource source(scene, so);
  CollectingSink sink;
  acq::NodeOptions no;
  no.drop_when_full = false;
  no.progress = false;
  no.pipeline = acq::PipelineOptionsFor(acq::StereoMode::kQuality);
  acq::AcquisitionNode node(&source, &sink, no);
  const acq::NodeReport report = node.Run();
  ASSERT_EQ(report.frames_read, 10);
  in.background = sink.background;
  for (const auto& [name, f] : sink.last) {
    EXPECT_EQ(f.frame_index, 9) << name;
    for (const acq::PointRegion& r : f.regions) {
      ++in.num_regions;
      for (const auto& p : r.points) in.regions.push_back(p.cast<double>());
    }
  }
  in.skin_ct = &skin;
  in.bone_ct = &bone;
  const Measures m = Measure(in);
  fs::remove_all(dir);

  // Known answers against the renderer's truth. Measured 2026-12-17 (repeated runs agree to
  // 1e-4 mm: the renders and the matcher are deterministic, the RANSAC seeded): coverage 0.984
  // (6,069 truth points), accuracy 0.988 (7,732 points in the box), 19.3 points per cm^2 of the
  // 397 cm^2 of visible skin, 3 regions of 5,861 points in frame 9 (2.4 degrees turned), 99.3 % of
  // them on the turned skin, TRE median 2.03 mm and max 3.96 mm.
  // Issue 14's coverage target (95 %) and the station end-to-end test's accuracy bound (0.96).
  EXPECT_GE(m.coverage, 0.95);
  EXPECT_GE(m.accuracy, 0.96);
  // A fifth below the measured density (a textureless skin still gives 17.9: shading alone carries
  // the quality matcher there; the accuracy, the regions and the TRE catch it instead).
  EXPECT_GT(m.density_per_cm2, 15.0);
  // The turn makes a changed region, and it is the head: its points lie on the turned skin.
  EXPECT_GE(in.num_regions, 1);
  EXPECT_GT(m.region_points, 3000);
  EXPECT_GE(m.region_on_skin, 0.95);
  // The CT registered to the received points, TRE on the bone (never seen by the cameras): the
  // issue's targets (2 mm median, 4 mm max) are met by the sampled patient of
  // tp_bench_registration; here the median misses by 0.03 mm (the full render of
  // scripts/surgery_scene.sh meets both: 1.96 and 3.93 mm); the bounds keep 25 % above the measured
  // values, far below a wrong coarse alignment (tens of mm).
  EXPECT_LE(m.tre_median_mm, 2.5);
  EXPECT_LE(m.tre_max_mm, 5.0);
}

// Reads PLY files written by tp_acquire --ply (acquisition/point_region.h).
std::vector<Vec3> ReadPoints(const std::string& path) {
  std::vector<Eigen::Vector3f> p;
  std::vector<acq::Rgb8> c;
  acq::ReadPly(path, &p, &c);
  return ToDouble(p);
}

TEST(SurgeryRemote, DISABLED_MeasureRenderedDataset) {
  const char* dataset = std::getenv("SURGERY_MEASURE_DATASET");
  if (dataset == nullptr)
    GTEST_SKIP() << "tool mode of scripts/surgery_scene.sh (SURGERY_MEASURE_*)";
  const std::string scene_path = std::getenv("SURGERY_MEASURE_SCENE");
  const std::string regions_dir = std::getenv("SURGERY_MEASURE_REGIONS");
  const Scene scene = LoadScene(scene_path);
  // The registration's model and the TRE targets: the CT's full skin and bone surfaces (no
  // decimation, as tp_bench_registration and the in-process test use them), not the decimated
  // mesh the scene renders.
  const char* ct_env = std::getenv("SURGERY_MEASURE_CT");
  const std::string volume =
      ct_env != nullptr ? ct_env : testing::FindDataset("ct_head_invesalius/head_ct_0051.mha");
  ASSERT_FALSE(volume.empty()) << "no head CT (SURGERY_MEASURE_CT or TP_DATASETS)";
  const CtVolume ct = ReadCtVolume(volume);
  const SurfaceMesh skin = Extract(ct, -400, "skin");
  const SurfaceMesh bone = Extract(ct, 300, "bone");
  MeasureInput in;
  in.scene = &scene;
  in.head_from_ct = HeadFromCt(scene_path);
  DatasetReader reader(dataset);
  DatasetReadOptions ro;
  ro.images = false;
  ro.depth = true;
  ro.masks = true;
  // The last frame with regions (tp_acquire writes t<k>_f<frame>_r<id>.ply).
  int64_t last = -1;
  const std::regex name(R"(t\d+_f(\d+)_r\d+\.ply)");
  for (const auto& e : fs::directory_iterator(regions_dir)) {
    std::smatch mt;
    const std::string f = e.path().filename().string();
    if (std::regex_match(f, mt, name)) last = std::max<int64_t>(last, std::stoll(mt[1]));
  }
  ASSERT_GE(last, 0) << "no region PLY files in " << regions_dir;
  for (int64_t frame : {int64_t{0}, last}) {
    FrameSet set;
    reader.Read(frame, ro, &set);
    for (const Frame& f : set.frames) {
      if (f.depth.empty()) continue;
      const RigCamera& rc = reader.rig().camera(f.camera);
      (frame == 0 ? in.gt_first : in.gt_last)
          .push_back({rc.camera, rc.world_from_cam, f.depth, f.mask});
    }
    if (frame == last) in.t_last = set.timestamp_s;
  }
  for (const auto& e : fs::directory_iterator(regions_dir)) {
    const std::string f = e.path().filename().string();
    std::smatch mt;
    if (f.rfind("background_t", 0) == 0) {
      const auto p = ReadPoints(e.path().string());
      in.background.insert(in.background.end(), p.begin(), p.end());
    } else if (std::regex_match(f, mt, name) && std::stoll(mt[1]) == last) {
      ++in.num_regions;
      const auto p = ReadPoints(e.path().string());
      in.regions.insert(in.regions.end(), p.begin(), p.end());
    }
  }
  in.skin_ct = &skin;
  in.bone_ct = &bone;
  const char* python = std::getenv("SURGERY_MEASURE_PYTHON");
  const char* out_env = std::getenv("SURGERY_MEASURE_OUT");
  if (python != nullptr && access(python, X_OK) == 0 && out_env != nullptr) {
    // As tp_bench_registration runs it: the same point sets as PLY, the same voxel sizes, radii
    // and distances, one thread.
    const std::string work = fs::path(out_env).parent_path().string() + "/surgery_open3d";
    fs::create_directories(work);
    WritePointsPly(skin.vertices, work + "/ct_skin.ply");
    in.peer = [work, python](const std::vector<Vec3>& observed, Json* pj) {
      WritePointsPly(observed, work + "/observed.ply");
      const CtRegistrationOptions o;
      setenv("OMP_NUM_THREADS", "1", 1);
      SubprocessOptions so;
      so.stdout_path = work + "/open3d.log";
      so.merge_stderr = true;
      Subprocess p({python,
                    std::string(TP_SOURCE_DIR) + "/scripts/open3d_register.py",
                    "--source",
                    work + "/observed.ply",
                    "--target",
                    work + "/ct_skin.ply",
                    "--out",
                    work + "/open3d.json",
                    "--coarse-voxel",
                    std::to_string(o.coarse_voxel_m),
                    "--normal-radius",
                    std::to_string(o.normal_radius_m),
                    "--feature-radius",
                    std::to_string(o.feature_radius_m),
                    "--ransac-distance",
                    std::to_string(o.coarse_max_distance_m),
                    "--fine-voxel",
                    std::to_string(o.fine_voxel_m),
                    "--fine-distance",
                    std::to_string(o.fine_max_distance_m),
                    "--fine-iterations",
                    std::to_string(o.fine_iterations)},
                   so);
      const ExitStatus st = p.Wait();
      EXPECT_TRUE(st.exited && st.code == 0) << "Open3D peer failed, see " << work << "/open3d.log";
      *pj = ReadJsonFile(work + "/open3d.json");
      Eigen::Matrix4d m;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
          m(r, c) = pj->at("target_from_source").at(r).at(c).get<double>();
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m.topLeftCorner<3, 3>(),
                                                  Eigen::ComputeFullU | Eigen::ComputeFullV);
      return Rigid3d(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()),
                     Eigen::Vector3d(m.topRightCorner<3, 1>()))
          .Inverse();
    };
  }
  const Measures m = Measure(in);
  if (const char* out = std::getenv("SURGERY_MEASURE_OUT")) WriteJsonFile(out, m.json);
}

}  // namespace
}  // namespace tp
