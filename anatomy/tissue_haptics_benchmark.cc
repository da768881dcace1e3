// tp_tissue_haptics: the layered tissue haptics of issue 16 part 4, measured.
//
//   1. grids      the skin and bone signed distance grids from the head CT (or, without the CT,
//                 the sphere-in-sphere HU phantom of anatomy/tissue_model_test.cc): build time.
//   2. path       a Fig 9-like probe path: from 5 mm outside the skin along a ray towards the CT's
//                 centre at 10 mm/s, 1 kHz ticks (the renderer alone, the passivity controller on),
//                 through the skin until the probe is 0.5 mm into the bone. CSV:
//                 OUT/tissue_path.csv; the per-tick cost of the layered query
//                 (TissueRenderer::Step: two grid samples, observer, controller), p50 / p99 / max
//                 over 20 repetitions of the path.
//   3. stability  the bone press on the simulated WAM (haptic_ctrl/tissue_contact_test.cc's set-up:
//                 a layered slab, skin 8 mm over bone, the hand pushing 6 N with a 200 N/m, 10 N
//                 s/m grasp), for bone stiffnesses from 5 000 to 320 000 N/m, with and without the
//                 passivity controller, in the same run: the largest stable stiffness of each
//                 (haptic_ctrl/tissue_press.h's criterion). CSV: OUT/tissue_press.csv (the 40 000
//                 N/m presses).
// JSON on stdout and in OUT/tissue_haptics.json. Plot: scripts/plot_tissue.py OUT.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "anatomy/ct_volume.h"
#include "anatomy/tissue_model.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "haptic_ctrl/tissue_press.h"
#include "sim/docking_scenario.h"
#include "sim/simulated_wam_device.h"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using Vec3 = Eigen::Vector3d;

namespace tp {
namespace {

double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

CtVolume Phantom() {  // as anatomy/tissue_model_test.cc
  const Vec3 sp(0.957e-3, 0.957e-3, 1.5e-3);
  CtVolume v;
  v.dims = Eigen::Vector3i(110, 110, 70);
  v.spacing_m = sp;
  v.origin_m = -0.5 * sp.cwiseProduct((v.dims - Eigen::Vector3i::Ones()).cast<double>());
  v.source = "sphere-in-sphere phantom (skin r = 40 mm, bone r = 32 mm)";
  v.values.resize(v.NumVoxels());
  for (int k = 0; k < v.dims.z(); ++k)
    for (int j = 0; j < v.dims.y(); ++j)
      for (int i = 0; i < v.dims.x(); ++i) {
        const double r = v.CtFromIndex(Vec3(i, j, k)).norm();
        const double skin = std::clamp(-400 + (0.040 - r) * 6e5, -1000.0, 40.0);
        const double bone = std::clamp(300 + (0.032 - r) * 7e5, 40.0, 1000.0);
        v.values[(static_cast<std::size_t>(k) * v.dims.y() + j) * v.dims.x() + i] =
            static_cast<float>(skin < 40.0 ? skin : bone);
      }
  return v;
}

haptic::SignedDistanceGrid SlabGrid(double surface_z, const std::string& name) {
  const double h = 2e-3;
  const Eigen::Vector3i dims(151, 151, 26);
  const Vec3 origin(-0.150, -0.150, -0.030);
  std::vector<float> v(static_cast<std::size_t>(dims.prod()));
  for (int k = 0; k < dims.z(); ++k)
    for (int j = 0; j < dims.y(); ++j)
      for (int i = 0; i < dims.x(); ++i)
        v[(static_cast<std::size_t>(k) * dims.y() + j) * dims.x() + i] =
            static_cast<float>(surface_z - (origin.z() + h * k));
  return haptic::SignedDistanceFromVolume(dims, Vec3::Constant(h), origin,
                                          Eigen::Matrix3d::Identity(), v, 0.0, name);
}

std::vector<haptic::PressSample> Press(const haptic::TissueContactConfig& tc,
                                       const std::vector<const haptic::SignedDistanceGrid*>& grids,
                                       double seconds) {
  using namespace haptic;
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  sim::SimulatedWamDevice dev(nominal, sim::TrueArm());
  HapticControllerConfig hc;
  hc.max_pose_age = 1e9;
  hc.null_kd = 0.3;
  const Rigid3d rs = sim::RobotFromStation();
  const Vec3 start = rs * Vec3(0.1, -0.215, 0.86), down(0, 0, -1);
  TissueController ctl(
      nominal, sim::PerfectCompensation(dev, nominal), hc, tc, grids,
      Rigid3d(Eigen::Matrix3d::Identity(), start + (tc.probe_radius + 0.005) * down));
  ctl.base().SetStationPose(rs, 0.0);
  dev.Reset(SolveToolPosition(nominal, start, WamVector(0.0, 0.6, 0.0, 1.6)));
  sim::UserHandConfig uc;
  uc.stiffness = 200;
  uc.damping = 10;
  const Vec3 bone_top = start + 0.013 * down;
  sim::UserHand hand(uc, start, {{bone_top, 0.001, "press"}, {bone_top, seconds, "press"}});
  hand.push = 6.0 * down;
  dev.SetHand(&hand);
  std::vector<PressSample> out;
  RunTissuePress(&ctl, &dev, static_cast<long>(seconds / tc.sample_period), tc.sample_period, &out);
  return out;
}

int Main(int argc, char** argv) {
  std::string config_path = DefaultSurgeryTissueConfigPath(), ct_path, out = "out/tissue_haptics";
  double seconds = 3.0;
  bool phantom = false;
  ArgParser args("tp_tissue_haptics", "Layered tissue haptics: path force, query cost, stability.");
  args.AddString("--config", &config_path, "FILE", "surgery tissue YAML");
  args.AddString("--ct", &ct_path, "FILE",
                 "CT volume (default: $TP_DATASETS/ct_head_invesalius/head_ct_0051.mha)");
  args.AddFlag("--phantom", &phantom, "use the sphere-in-sphere phantom instead of the CT");
  args.AddString("--out", &out, "DIR", "output folder");
  args.AddDouble("--seconds", &seconds, "S", "length of each press");
  if (int code = args.Parse(argc, argv); code >= 0) return code;
  fs::create_directories(out);
  const SurgeryTissueConfig cfg = LoadSurgeryTissueConfig(config_path);
  if (ct_path.empty() && !phantom) {
    const char* env = std::getenv("TP_DATASETS");
    const std::string p = std::string(env ? env : TP_SOURCE_DIR "/../shared/datasets") +
                          "/ct_head_invesalius/head_ct_0051.mha";
    if (fs::exists(p))
      ct_path = p;
    else
      std::cerr << "tp_tissue_haptics: " << p << " not found (set TP_DATASETS): phantom\n";
  }
  Json j;
  j["config"] = config_path;
  // 1. grids
  auto t0 = Clock::now();
  const CtVolume vol = ct_path.empty() ? Phantom() : ReadCtVolume(ct_path);
  const double read_s = Seconds(t0);
  t0 = Clock::now();
  const std::vector<haptic::SignedDistanceGrid> grids = BuildTissueGrids(vol, cfg);
  const double build_s = Seconds(t0);
  std::vector<const haptic::SignedDistanceGrid*> gp;
  for (const auto& g : grids) gp.push_back(&g);
  j["volume"] = {
      {"source", vol.source},
      {"dims", {vol.dims.x(), vol.dims.y(), vol.dims.z()}},
      {"spacing_mm", {1e3 * vol.spacing_m.x(), 1e3 * vol.spacing_m.y(), 1e3 * vol.spacing_m.z()}},
      {"read_s", read_s},
      {"grids_build_s", build_s},
      {"grid_MB", 4e-6 * vol.NumVoxels() * grids.size()}};
  // 2. path: the ray from the centre along (1, 0, 0.25), bone found from outside by the grid.
  haptic::TissueRenderer r(cfg.contact, gp);
  const Vec3 centre = vol.CtFromIndex(0.5 * (vol.dims - Eigen::Vector3i::Ones()).cast<double>());
  const Vec3 d = Vec3(1, 0, 0.25).normalized();
  double s_skin = -1;
  for (double s = 0.12; s > 0; s -= 1e-4) {
    double phi;
    Vec3 g;
    if (grids[0].Sample(centre + s * d, &phi, &g) && phi <= cfg.contact.probe_radius + 0.005) {
      s_skin = s;
      break;
    }
  }
  TP_THROW_UNLESS(s_skin > 0, "tp_tissue_haptics: the path's ray never meets the skin");
  const double v = 0.010, T = cfg.contact.sample_period;
  std::vector<double> us;
  std::ofstream csv(fs::path(out) / "tissue_path.csv");
  csv << "t,travel_mm,skin_depth_mm,bone_depth_mm,force_N,passivity_force_N,layer\n";
  double travel_bone = -1, travel_skin = -1;
  for (int rep = 0; rep < 20; ++rep) {
    r.Reset();
    for (long n = 0;; ++n) {
      const double travel = v * T * n;
      const Vec3 x = centre + (s_skin - travel) * d;
      const auto a = Clock::now();
      const haptic::TissueState& st = r.Step(x, -v * d);
      us.push_back(1e6 * Seconds(a));
      if (rep == 0) {
        csv << n * T << "," << 1e3 * travel << "," << 1e3 * st.depth[0] << "," << 1e3 * st.depth[1]
            << "," << st.force.dot(d) << "," << st.passivity_force.dot(d) << "," << st.deepest_layer
            << "\n";
        if (travel_skin < 0 && st.depth[0] > 0) travel_skin = travel;
        if (travel_bone < 0 && st.depth[1] > 0) travel_bone = travel;
      }
      if (st.depth[1] > 5e-4 || travel > 0.1) break;
    }
  }
  j["path"] = {{"speed_mm_s", 1e3 * v},
               {"direction_in_ct", {d.x(), d.y(), d.z()}},
               {"probe_radius_mm", 1e3 * cfg.contact.probe_radius},
               {"skin_contact_at_travel_mm", 1e3 * travel_skin},
               {"bone_contact_at_travel_mm", 1e3 * travel_bone},
               {"soft_tissue_along_path_mm", 1e3 * (travel_bone - travel_skin)},
               {"layered_query_us",
                {{"p50", Percentile(us, 0.5)},
                 {"p99", Percentile(us, 0.99)},
                 {"max", *std::max_element(us.begin(), us.end())},
                 {"ticks", us.size()}}}};
  // 3. stability
  const haptic::SignedDistanceGrid skin = SlabGrid(0.0, "skin"), bone = SlabGrid(-0.008, "bone");
  const double ks[] = {5000, 10000, 20000, 30000, 40000, 60000, 80000, 160000, 320000};
  Json runs = Json::array();
  double best[2] = {0, 0};
  bool broken[2] = {false, false};
  std::ofstream pcsv(fs::path(out) / "tissue_press.csv");
  pcsv << "passivity,t,z_mm,force_N,bone_depth_mm,alpha\n";
  for (double k : ks) {
    for (int pc = 0; pc < 2; ++pc) {
      haptic::TissueContactConfig tc = cfg.contact;
      tc.layers[1].stiffness = k;
      tc.passivity.enabled = pc == 1;
      const auto samples = Press(tc, {&skin, &bone}, seconds);
      const haptic::PressAssessment a = haptic::AssessPress(samples, Vec3(0, 0, -1));
      if (a.stable && !broken[pc]) best[pc] = k;
      if (!a.stable) broken[pc] = true;
      runs.push_back({{"bone_stiffness", k},
                      {"passivity_controller", pc == 1},
                      {"stable", a.stable},
                      {"faulted", a.faulted},
                      {"late_peak_to_peak_mm", 1e3 * a.late_peak_to_peak},
                      {"late_max_speed_mm_s", 1e3 * a.late_max_speed},
                      {"final_bone_depth_mm", 1e3 * a.final_bone_depth},
                      {"max_energy_excess_J", a.max_energy_excess},
                      {"max_force_N", a.max_force}});
      if (k == 40000)
        for (std::size_t n = 0; n < samples.size(); n += 2)
          pcsv << pc << "," << samples[n].t << "," << 1e3 * samples[n].x_in_model.z() << ","
               << samples[n].force_in_model.z() << "," << 1e3 * samples[n].bone_depth << ","
               << samples[n].passivity_damping << "\n";
    }
  }
  j["stability"] = {
      {"plant",
       "simulated WAM (sim::TrueArm: perturbed parameters, friction, ripple, torque "
       "noise, RK4 at 5 kHz), perfect compensation, 1 kHz"},
      {"press", "layered slab (skin 8 mm over bone), hand 6 N push + 200 N/m, 10 N s/m grasp"},
      {"criterion",
       "no fault; last 0.5 s of the press: peak-to-peak along the press <= 0.05 mm "
       "and speed <= 1 mm/s"},
      {"press_s", seconds},
      {"largest_stable_bone_stiffness_without_passivity", best[0]},
      {"largest_stable_bone_stiffness_with_passivity", best[1]},
      {"gillespie_cutkosky_bound_without",
       2 * (10 + cfg.contact.layers[0].damping + cfg.contact.layers[1].damping) / T},
      {"runs", runs}};
  WriteJsonFile((fs::path(out) / "tissue_haptics.json").string(), j);
  std::cout << DumpJson(j) << "\n";
  return 0;
}

}  // namespace
}  // namespace tp

int main(int argc, char** argv) {
  try {
    return tp::Main(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "tp_tissue_haptics: " << e.what() << "\n";
    return 1;
  }
}
