// tp_calibrate eval-temple: structure from motion on the real Middlebury templeSparseRing views
// from the images alone (one shared camera, intrinsics estimated by COLMAP), aligned by a
// similarity to the published camera centres, then compared with the published K, R, t per image.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "apps/tp_calibrate/commands.h"
#include "calib/colmap_rig.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/progress.h"
#include "core/stats.h"
#include "core/yaml.h"

namespace fs = std::filesystem;

namespace tp {
namespace {

struct PublishedView {
  std::string name;
  Eigen::Matrix3d K;
  Rigid3d cam_from_world;  // x = K (R X + t)
};

std::vector<PublishedView> ReadPar(const std::string& path) {
  std::ifstream in(path);
  TP_THROW_UNLESS(in.good(), path << ": cannot open");
  int n = 0;
  TP_THROW_UNLESS(static_cast<bool>(in >> n) && n > 0,
                  path << ": line 1: expected the number of views");
  std::vector<PublishedView> out;
  for (int i = 0; i < n; ++i) {
    PublishedView v;
    double k[9], r[9], t[3];
    TP_THROW_UNLESS(static_cast<bool>(in >> v.name),
                    path << ": view " << i + 1 << ": missing image name");
    for (double& x : k)
      TP_THROW_UNLESS(static_cast<bool>(in >> x), path << ": view " << v.name << ": bad K");
    for (double& x : r)
      TP_THROW_UNLESS(static_cast<bool>(in >> x), path << ": view " << v.name << ": bad R");
    for (double& x : t)
      TP_THROW_UNLESS(static_cast<bool>(in >> x), path << ": view " << v.name << ": bad t");
    v.K = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(k);
    const Eigen::Matrix3d R = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r);
    CheckRotationMatrix(R, path + ": view " + v.name + " R", 1e-5);
    v.cam_from_world = Rigid3d(R, Eigen::Vector3d(t[0], t[1], t[2]));
    out.push_back(v);
  }
  return out;
}

}  // namespace

int RunEvalTempleCommand(int argc, char** argv) {
  ArgParser args("tp_calibrate eval-temple",
                 "COLMAP on the 16 real templeSparseRing views from the images alone (one shared "
                 "camera, intrinsics\n"
                 "estimated), a similarity alignment to the published camera centres, and "
                 "per-image rotation and\n"
                 "position errors against the published K, R, t. An evaluation: it prints JSON, "
                 "asserts nothing.");
  std::string dataset, work = "out/eval_temple", colmap = "colmap";
  bool json = false;
  const char* env = std::getenv("TP_DATASETS");
  dataset = std::string(env ? env : "../shared/datasets") + "/middlebury_mview_templeSparseRing";
  args.AddString("--dataset", &dataset, "DIR", "the templeSparseRing folder");
  args.AddString("--work", &work, "DIR", "COLMAP work folder (database, model, colmap.log)");
  args.AddString("--colmap", &colmap, "EXE", "COLMAP executable");
  args.AddFlag("--json", &json, "print the summary as JSON on stdout");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  return RunWithExitCodes("tp_calibrate eval-temple", [&]() -> int {
    const std::vector<PublishedView> views = ReadPar(dataset + "/templeSR_par.txt");
    fs::create_directories(work);
    const std::string db = work + "/database.db", sparse = work + "/sparse", txt = work + "/txt",
                      log = work + "/colmap.log";
    fs::remove(db);
    fs::remove_all(sparse);
    fs::remove_all(txt);
    fs::create_directories(sparse);
    fs::create_directories(txt);
    Progress progress("tp_calibrate eval-temple (COLMAP)", 4);
    RunColmapCommand(colmap, log,
                     "feature_extractor --database_path " + ShellQuote(db) + " --image_path " +
                         ShellQuote(dataset) +
                         " --ImageReader.single_camera 1 --ImageReader.camera_model SIMPLE_RADIAL "
                         "--SiftExtraction.use_gpu 0",
                     "feature_extractor");
    progress.Update(1);
    RunColmapCommand(
        colmap, log,
        "exhaustive_matcher --database_path " + ShellQuote(db) + " --SiftMatching.use_gpu 0",
        "exhaustive_matcher");
    progress.Update(2);
    RunColmapCommand(colmap, log,
                     "mapper --database_path " + ShellQuote(db) + " --image_path " +
                         ShellQuote(dataset) + " --output_path " + ShellQuote(sparse),
                     "mapper");
    progress.Update(3);
    TP_THROW_UNLESS(fs::exists(sparse + "/0"), "COLMAP registered no model; see " << log);
    int models = 0;
    for (const auto& e : fs::directory_iterator(sparse)) models += e.is_directory() ? 1 : 0;
    RunColmapCommand(colmap, log,
                     "model_converter --input_path " + ShellQuote(sparse + "/0") +
                         " --output_path " + ShellQuote(txt) + " --output_type TXT",
                     "model_converter");
    progress.Update(4);
    progress.Finish();
    const ColmapModel model = ReadColmapTextModel(txt);
    std::map<std::string, const ColmapImage*> by_name;
    for (const auto& [id, im] : model.images) by_name[im.name] = &im;
    // Similarity from COLMAP's centres to the published ones.
    std::vector<const PublishedView*> matched;
    Eigen::Matrix3Xd src(3, 0), dst(3, 0);
    for (const PublishedView& v : views) {
      const auto it = by_name.find(v.name);
      if (it == by_name.end()) continue;
      matched.push_back(&v);
      src.conservativeResize(3, src.cols() + 1);
      dst.conservativeResize(3, dst.cols() + 1);
      src.col(src.cols() - 1) = it->second->cam_from_world.Inverse().translation;
      dst.col(dst.cols() - 1) = v.cam_from_world.Inverse().translation;
    }
    std::vector<std::string> unregistered;
    for (const PublishedView& v : views)
      if (!by_name.count(v.name)) unregistered.push_back(v.name);
    TP_THROW_UNLESS(matched.size() >= 3, dataset << ": COLMAP registered only " << matched.size()
                                                 << " of the " << views.size() << " views; see "
                                                 << log);
    const Eigen::Matrix4d S = Eigen::umeyama(src, dst, true);
    const double scale = S.block<3, 3>(0, 0).col(0).norm();
    const Eigen::Matrix3d Rs = S.block<3, 3>(0, 0) / scale;
    double ring = 0;
    Eigen::Vector3d centroid = dst.rowwise().mean();
    for (int i = 0; i < dst.cols(); ++i) ring += (dst.col(i) - centroid).norm() / dst.cols();
    std::vector<double> rot_deg, pos_err;
    Json per = Json::array();
    for (size_t k = 0; k < matched.size(); ++k) {
      const ColmapImage& im = *by_name[matched[k]->name];
      // COLMAP's world -> published world: X_pub = s Rs X + t; so R_cam_pub = R_colmap Rs^T.
      const Eigen::Matrix3d R_est = im.cam_from_world.RotationMatrix() * Rs.transpose();
      const Eigen::Matrix3d R_pub = matched[k]->cam_from_world.RotationMatrix();
      const double angle = Eigen::AngleAxisd(R_est * R_pub.transpose()).angle() * 180 / M_PI;
      const Eigen::Vector3d c_est = (S * src.col(static_cast<int>(k)).homogeneous()).head<3>();
      const double e = (c_est - dst.col(static_cast<int>(k))).norm();
      rot_deg.push_back(angle);
      pos_err.push_back(e);
      per.push_back(
          {{"image", matched[k]->name}, {"rotation_error_deg", angle}, {"position_error", e}});
    }
    auto median = [](const std::vector<double>& v) { return Percentile(v, 0.5); };
    auto max = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
    const ColmapCamera& cam = model.cameras.begin()->second;
    const double focal = cam.params.empty() ? 0 : cam.params[0];
    const double pub_focal = views.front().K(0, 0);
    std::fprintf(stderr,
                 "temple: %zu of %zu views registered (%d model(s)); rotation error median %.3f "
                 "max %.3f deg; position "
                 "error median %.5f max %.5f (%.2f %% / %.2f %% of the ring radius %.4f); focal "
                 "%.1f vs published %.1f\n",
                 matched.size(), views.size(), models, median(rot_deg), max(rot_deg),
                 median(pos_err), max(pos_err), 100 * median(pos_err) / ring,
                 100 * max(pos_err) / ring, ring, focal, pub_focal);
    Json js;
    js["registered"] = matched.size();
    js["views"] = views.size();
    js["models"] = models;
    js["rotation_error_deg_median"] = median(rot_deg);
    js["rotation_error_deg_max"] = max(rot_deg);
    js["position_error_median"] = median(pos_err);
    js["position_error_max"] = max(pos_err);
    js["ring_radius"] = ring;
    js["focal_px"] = focal;
    js["published_focal_px"] = pub_focal;
    js["unregistered"] = unregistered;
    js["per_image"] = std::move(per);
    WriteJsonFile(work + "/eval_temple.json", js);
    if (json) std::printf("%s\n", DumpJson(js).c_str());
    return kExitOk;
  });
}

}  // namespace tp
