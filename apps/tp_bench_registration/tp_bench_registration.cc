// tp_bench_registration: the CT registered to the acquired patient, ours (PCL) against Open3D in
// the same run (issue 16 part 3).
//
//   scripts/py_open3d.sh build && build/bin/tp_bench_registration --out out/registration --json
//
// The acquired patient: the CT's skin placed upright in front of the remote rig at a ground-truth
// pose (turned about the vertical axis by each of --angles angles over 360 deg, plus a translation
// that changes with the case), seen from the rig's seven cameras by ray casting (first hits only,
// 1 mm Gaussian noise along each ray, 2 % uniform outliers; anatomy/patient_view.h). Then the head
// turns by --turn-deg and moves 5 mm, and each side re-registers from its previous pose.
//
// Both sides get the same two point sets (written as PLY: OUT/case_N_observed.ply and
// OUT/ct_skin.ply), the same voxel sizes, radii and distance thresholds; Open3D runs with
// OMP_NUM_THREADS=1 (ours is single-threaded). The TRE of both is computed here, by the same code,
// on the vertices of the CT's bone surface; fitness and RMSE are ours (same definitions as
// Open3D's, on the same grid) and Open3D's own. Writes OUT/registration.json; --json prints it.
// Exit codes: 0 ok (targets met or not: the JSON says), 1 failure, 2 usage, 3 bad input.
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "anatomy/ct_registration.h"
#include "anatomy/ct_volume.h"
#include "anatomy/iso_surface.h"
#include "anatomy/patient_view.h"
#include "anatomy/surface_mesh.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "core/subprocess.h"

namespace {

Eigen::Matrix4d FromRows(const tp::Json& rows) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = rows.at(r).at(c).get<double>();
  return m;
}

tp::Rigid3d FromMatrix(const Eigen::Matrix4d& m) {
  Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return tp::Rigid3d(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()),
                     Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

std::string MatrixArg(const Eigen::Matrix4d& m) {
  std::ostringstream s;
  s.precision(17);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s << (r + c > 0 ? "," : "") << m(r, c);
  return s.str();
}

struct Side {
  std::vector<double> tre_median, tre_max, coarse_s, fine_s, refine_s, fitness, rmse;
  std::vector<double> re_tre_median, re_tre_max;
  int used = 0, re_used = 0, cases = 0;
};

tp::Json SideJson(const Side& s) {
  tp::Json j;
  auto all_max = [](const std::vector<double>& v) { return tp::Percentile(v, 1.0) * 1e3; };
  j["tre_mm"] = {{"median", tp::Percentile(s.tre_median, 0.5) * 1e3}, {"max", all_max(s.tre_max)}};
  j["re_registration_tre_mm"] = {{"median", tp::Percentile(s.re_tre_median, 0.5) * 1e3},
                                 {"max", all_max(s.re_tre_max)}};
  j["coarse_ms"] = tp::ToJson(tp::Summarize(s.coarse_s), 1e3);
  j["fine_ms"] = tp::ToJson(tp::Summarize(s.fine_s), 1e3);
  std::vector<double> total;
  for (std::size_t i = 0; i < s.coarse_s.size(); ++i) total.push_back(s.coarse_s[i] + s.fine_s[i]);
  j["coarse_plus_fine_ms"] = tp::ToJson(tp::Summarize(total), 1e3);
  j["re_registration_ms"] = tp::ToJson(tp::Summarize(s.refine_s), 1e3);
  j["fitness"] = tp::ToJson(tp::Summarize(s.fitness));
  j["inlier_rmse_mm"] = tp::ToJson(tp::Summarize(s.rmse), 1e3);
  j["used"] = s.used;
  j["re_used"] = s.re_used;
  j["cases"] = s.cases;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  std::string volume, out = "out/registration";
  std::string python = std::string(TP_BINARY_DIR) + "/pyenv_open3d/bin/python";
  int angles = 8, seed = 1;
  double turn_deg = 8;
  bool json_stdout = false, no_peer = false;
  tp::ArgParser args("tp_bench_registration",
                     "CT-to-patient registration: ours (PCL) against Open3D, same run, JSON.");
  args.AddString("--volume", &volume, "PATH",
                 "head CT (default: $TP_DATASETS or ../shared/datasets "
                 "ct_head_invesalius/head_ct_0051.mha)");
  args.AddString("--out", &out, "DIR", "output folder");
  args.AddString("--python", &python, "PATH", "python with open3d (scripts/py_open3d.sh BUILD)");
  args.AddInt("--angles", &angles, "N", "ground-truth turns about the vertical axis, over 360 deg");
  args.AddInt("--seed", &seed, "N", "noise, outliers and translations");
  args.AddDouble("--turn-deg", &turn_deg, "DEG", "head turn before the re-registration");
  tp::CtRegistrationOptions options;
  args.AddDouble("--coarse-voxel", &options.coarse_voxel_m, "M", "coarse voxel grid (both sides)");
  args.AddDouble("--normal-radius", &options.normal_radius_m, "M", "normal radius (both sides)");
  args.AddDouble("--feature-radius", &options.feature_radius_m, "M", "FPFH radius (both sides)");
  args.AddDouble("--coarse-distance", &options.coarse_max_distance_m, "M",
                 "RANSAC inlier distance (both sides)");
  args.AddInt("--ransac-iterations", &options.ransac_iterations, "N", "our RANSAC's iterations");
  args.AddDouble("--fine-voxel", &options.fine_voxel_m, "M", "ICP voxel grid (both sides)");
  args.AddDouble("--fine-distance", &options.fine_max_distance_m, "M", "ICP distance (both sides)");
  args.AddInt("--fine-iterations", &options.fine_iterations, "N", "ICP iterations (both sides)");
  args.AddFlag("--no-peer", &no_peer, "skip Open3D");
  args.AddFlag("--json", &json_stdout, "print the JSON on stdout");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (angles < 1) {
    std::fprintf(stderr, "tp_bench_registration: --angles must be >= 1\n");
    return tp::kExitUsage;
  }
  return tp::RunWithExitCodes("tp_bench_registration", [&]() {
    if (volume.empty()) {
      const char* env = std::getenv("TP_DATASETS");
      const std::string base =
          env != nullptr ? env : std::string(TP_SOURCE_DIR) + "/../shared/datasets";
      volume = base + "/ct_head_invesalius/head_ct_0051.mha";
    }
    const tp::CtVolume ct = tp::ReadCtVolume(volume);
    tp::IsoSurfaceOptions skin_options;
    skin_options.iso_value = -400;
    skin_options.name = "skin";
    skin_options.max_triangles = 0;  // the registration uses the vertices: no decimation
    const tp::SurfaceMesh skin = tp::ExtractIsoSurface(ct, skin_options);
    tp::IsoSurfaceOptions bone_options = skin_options;
    bone_options.iso_value = 300;
    bone_options.name = "bone";
    const tp::SurfaceMesh bone = tp::ExtractIsoSurface(ct, bone_options);
    std::filesystem::create_directories(out);
    const std::string target_ply = out + "/ct_skin.ply";
    tp::WritePointsPly(skin.vertices, target_ply);

    const tp::CtRegistration reg(skin.vertices, options);
    const bool peer = !no_peer && access(python.c_str(), X_OK) == 0;
    if (!no_peer && !peer) {
      std::fprintf(stderr,
                   "tp_bench_registration: no Open3D python at %s (run scripts/py_open3d.sh "
                   "BUILD); the peer is skipped\n",
                   python.c_str());
    }
    setenv("OMP_NUM_THREADS", "1", 1);  // the peer on one core, as ours
    const std::string script = std::string(TP_SOURCE_DIR) + "/scripts/open3d_register.py";
    auto run_peer = [&](const std::string& source, const std::string& json_out,
                        const std::string& init) {
      std::vector<std::string> argv = {python,
                                       script,
                                       "--source",
                                       source,
                                       "--target",
                                       target_ply,
                                       "--out",
                                       json_out,
                                       "--coarse-voxel",
                                       std::to_string(options.coarse_voxel_m),
                                       "--normal-radius",
                                       std::to_string(options.normal_radius_m),
                                       "--feature-radius",
                                       std::to_string(options.feature_radius_m),
                                       "--ransac-distance",
                                       std::to_string(options.coarse_max_distance_m),
                                       "--fine-voxel",
                                       std::to_string(options.fine_voxel_m),
                                       "--fine-distance",
                                       std::to_string(options.fine_max_distance_m),
                                       "--fine-iterations",
                                       std::to_string(options.fine_iterations)};
      // One argument "--init=...": the matrix starts with a minus sign more often than not.
      if (!init.empty()) argv.push_back("--init=" + init);
      tp::SubprocessOptions so;
      so.stdout_path = json_out + ".log";
      so.merge_stderr = true;
      tp::Subprocess p(argv, so);
      const tp::ExitStatus st = p.Wait();
      TP_THROW_UNLESS(st.exited && st.code == 0, "Open3D peer " << script << " failed ("
                                                                << st.ToString() << "), see "
                                                                << json_out << ".log");
      return tp::ReadJsonFile(json_out);
    };

    const Eigen::Vector3d ct_centre = 0.5 * (skin.BoundsMin() + skin.BoundsMax());
    auto placement = [&](double deg, const Eigen::Vector3d& t) {
      return tp::Rigid3d(Eigen::Matrix3d(
                             Eigen::AngleAxisd((180 + deg) * M_PI / 180, Eigen::Vector3d::UnitZ())),
                         t) *
             tp::Rigid3d(Eigen::Matrix3d::Identity(), -ct_centre);
    };
    auto observe = [&](const tp::Rigid3d& world_from_ct, unsigned view_seed) {
      tp::SurfaceMesh placed = skin;
      for (auto& v : placed.vertices) v = world_from_ct * v;
      tp::RigViewOptions view;
      view.seed = view_seed;
      return tp::ViewFromRig(placed, view);
    };
    auto tre = [&](const tp::Rigid3d& est, const tp::Rigid3d& truth, double* median, double* max) {
      const std::vector<double> e = tp::TargetRegistrationErrors(bone.vertices, est, truth);
      *median = tp::Percentile(e, 0.5);
      *max = tp::Percentile(e, 1.0);
    };

    Side ours, theirs;
    tp::Json cases = tp::Json::array();
    for (int k = 0; k < angles; ++k) {
      const double deg = 360.0 * k / angles;
      const Eigen::Vector3d t(0.01 * std::sin(k + seed), 0.05 + 0.01 * std::cos(2 * k + seed),
                              0.86 + 0.005 * std::sin(3 * k + seed));
      const tp::Rigid3d truth = placement(deg, t);
      const tp::Rigid3d moved = placement(deg + turn_deg, t + Eigen::Vector3d(0.005, 0, 0));
      const auto observed = observe(truth, static_cast<unsigned>(seed * 1000 + 2 * k));
      const auto observed2 = observe(moved, static_cast<unsigned>(seed * 1000 + 2 * k + 1));
      const std::string obs_ply = out + "/case_" + std::to_string(k) + "_observed.ply";
      const std::string obs2_ply = out + "/case_" + std::to_string(k) + "_moved.ply";
      tp::WritePointsPly(observed, obs_ply);
      tp::WritePointsPly(observed2, obs2_ply);
      tp::Json c;
      c["angle_deg"] = deg;
      c["observed_points"] = observed.size();

      // Ours.
      const tp::CtRegistrationResult r = reg.Register(observed);
      double med = 0, mx = 0;
      tre(r.estimate, truth, &med, &mx);
      const tp::CtRegistrationResult r2 = reg.Refine(observed2, r.world_from_ct);
      double med2 = 0, mx2 = 0;
      tre(r2.estimate, moved, &med2, &mx2);
      ++ours.cases;
      ours.used += r.used;
      ours.re_used += r2.used;
      ours.tre_median.push_back(med);
      ours.tre_max.push_back(mx);
      ours.re_tre_median.push_back(med2);
      ours.re_tre_max.push_back(mx2);
      ours.coarse_s.push_back(r.coarse_s);
      ours.fine_s.push_back(r.fine_s);
      ours.refine_s.push_back(r2.fine_s);
      ours.fitness.push_back(r.fitness);
      ours.rmse.push_back(r.inlier_rmse_m);
      c["ours"] = {{"tre_mm", {{"median", med * 1e3}, {"max", mx * 1e3}}},
                   {"re_tre_mm", {{"median", med2 * 1e3}, {"max", mx2 * 1e3}}},
                   {"used", r.used},
                   {"reason", r.reason},
                   {"re_used", r2.used},
                   {"fitness", r.fitness},
                   {"inlier_rmse_mm", r.inlier_rmse_m * 1e3},
                   {"coarse_ms", r.coarse_s * 1e3},
                   {"features_ms", r.features_s * 1e3},
                   {"ransac_ms", r.ransac_s * 1e3},
                   {"fine_prepare_ms", r.fine_prepare_s * 1e3},
                   {"icp_ms", r.icp_s * 1e3},
                   {"observed_coarse", r.observed_coarse},
                   {"observed_fine", r.observed_fine},
                   {"fine_ms", r.fine_s * 1e3},
                   {"re_registration_ms", r2.fine_s * 1e3}};
      std::fprintf(stderr,
                   "case %d (%.0f deg): ours TRE median %.2f max %.2f mm%s, %.0f+%.0f ms "
                   "(features %.0f, RANSAC %.0f, fine grid %.0f, ICP %.0f; %d/%d points), "
                   "re-registration %.0f ms; ",
                   k, deg, med * 1e3, mx * 1e3, r.used ? "" : " (not used)", r.coarse_s * 1e3,
                   r.fine_s * 1e3, r.features_s * 1e3, r.ransac_s * 1e3, r.fine_prepare_s * 1e3,
                   r.icp_s * 1e3, r.observed_coarse, r.observed_fine, r2.fine_s * 1e3);

      if (peer) {
        const tp::Json o =
            run_peer(obs_ply, out + "/case_" + std::to_string(k) + "_open3d.json", "");
        const tp::Rigid3d est = FromMatrix(FromRows(o.at("target_from_source"))).Inverse();
        tre(est, truth, &med, &mx);
        double fit = 0, rmse = 0;
        reg.Evaluate(observed, est, &fit, &rmse);
        const bool used = fit >= options.min_fitness && rmse <= options.max_rmse_m;
        const tp::Json o2 =
            run_peer(obs2_ply, out + "/case_" + std::to_string(k) + "_open3d_re.json",
                     MatrixArg(est.Inverse().ToMatrix4()));
        const tp::Rigid3d est2 = FromMatrix(FromRows(o2.at("target_from_source"))).Inverse();
        tre(est2, moved, &med2, &mx2);
        double fit2 = 0, rmse2 = 0;
        reg.Evaluate(observed2, est2, &fit2, &rmse2);
        ++theirs.cases;
        theirs.used += used;
        theirs.re_used += fit2 >= options.min_fitness && rmse2 <= options.max_rmse_m;
        theirs.tre_median.push_back(med);
        theirs.tre_max.push_back(mx);
        theirs.re_tre_median.push_back(med2);
        theirs.re_tre_max.push_back(mx2);
        theirs.coarse_s.push_back(o.at("coarse_s").get<double>());
        theirs.fine_s.push_back(o.at("fine_s").get<double>());
        theirs.refine_s.push_back(o2.at("fine_s").get<double>());
        theirs.fitness.push_back(fit);
        theirs.rmse.push_back(rmse);
        c["open3d"] = {{"tre_mm", {{"median", med * 1e3}, {"max", mx * 1e3}}},
                       {"re_tre_mm", {{"median", med2 * 1e3}, {"max", mx2 * 1e3}}},
                       {"used", used},
                       {"fitness", fit},
                       {"inlier_rmse_mm", rmse * 1e3},
                       {"open3d_fitness", o.at("fitness")},
                       {"open3d_inlier_rmse_mm", o.at("inlier_rmse_m").get<double>() * 1e3},
                       {"coarse_ms", o.at("coarse_s").get<double>() * 1e3},
                       {"fine_ms", o.at("fine_s").get<double>() * 1e3},
                       {"re_registration_ms", o2.at("fine_s").get<double>() * 1e3},
                       {"version", o.at("open3d")}};
        std::fprintf(stderr, "Open3D TRE median %.2f max %.2f mm, %.0f+%.0f ms", med * 1e3,
                     mx * 1e3, o.at("coarse_s").get<double>() * 1e3,
                     o.at("fine_s").get<double>() * 1e3);
      }
      std::fprintf(stderr, "\n");
      cases.push_back(c);
    }

    tp::Json report;
    report["scenario"] = {
        {"volume", volume},
        {"skin_vertices", skin.vertices.size()},
        {"bone_targets", bone.vertices.size()},
        {"angles", angles},
        {"turn_deg", turn_deg},
        {"noise", "1 mm Gaussian along each ray, 2 % uniform outliers, 7 cameras, 1 ray per 2 px"}};
    report["settings"] = {{"coarse_voxel_m", options.coarse_voxel_m},
                          {"normal_radius_m", options.normal_radius_m},
                          {"feature_radius_m", options.feature_radius_m},
                          {"coarse_max_distance_m", options.coarse_max_distance_m},
                          {"fine_voxel_m", options.fine_voxel_m},
                          {"fine_max_distance_m", options.fine_max_distance_m},
                          {"fine_iterations", options.fine_iterations},
                          {"min_fitness", options.min_fitness},
                          {"max_rmse_m", options.max_rmse_m},
                          {"model_setup_ms", reg.model_setup_s() * 1e3},
                          {"threads", 1}};
    // The TRE summaries: the median over cases of each case's median TRE, and the largest TRE of
    // any target in any case.
    report["ours"] = SideJson(ours);
    report["open3d"] = peer ? SideJson(theirs) : tp::Json(nullptr);
    const tp::Json& j = report["ours"];
    const double med = j["tre_mm"]["median"].get<double>(), mx = j["tre_mm"]["max"].get<double>();
    report["targets"] = {
        {"median_tre_le_2mm", med <= 2.0},
        {"max_tre_le_4mm", mx <= 4.0},
        {"coarse_plus_fine_le_1s", j["coarse_plus_fine_ms"]["max"].get<double>() <= 1000},
        {"re_registration_le_100ms", j["re_registration_ms"]["max"].get<double>() <= 100},
        {"no_worse_than_open3d",
         peer ? tp::Json(med <= report["open3d"]["tre_mm"]["median"].get<double>() &&
                         mx <= report["open3d"]["tre_mm"]["max"].get<double>())
              : tp::Json(nullptr)}};
    report["cases"] = cases;
    tp::WriteJsonFile(out + "/registration.json", report);
    if (json_stdout) std::printf("%s\n", tp::DumpJson(report).c_str());
    return tp::kExitOk;
  });
}
