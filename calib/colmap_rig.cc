// Rig calibration through COLMAP, then a rigid-rig Ceres bundle adjustment. See colmap_rig.h.
//
// Layout of work_dir:
//   images/<camera name>/shot<S>.png   the input images (re-encoded as PNG after validation)
//   database.db, sparse/<k>/, sparse_txt/<k>/   COLMAP's database, binary and text models
//   colmap.log                         everything COLMAP printed (appended)
// COLMAP gets one feature_extractor run per camera folder (one COLMAP camera per rig camera, with
// that camera's own intrinsics as OPENCV or FULL_OPENCV parameters), then exhaustive_matcher,
// mapper and model_converter.
//
// Alignment: with known centres (>= 3, not collinear) a similarity (Umeyama, with scale) maps the
// reconstructed shot-0 camera centres onto them. With only a distance between two cameras, the
// world is camera 0's frame at shot 0 (COLMAP's own orientation is arbitrary) scaled so that the
// two centres are `distance_m` apart. The bundle adjustment holds camera 0's pose in the rig (6 dof
// gauge) and the same anchoring is applied again afterwards (it fixes the remaining scale gauge and
// any drift).
#include "calib/colmap_rig.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "core/check.h"
#include "core/progress.h"

namespace fs = std::filesystem;

namespace tp {

std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

namespace {

// ---------------------------------------------------------------------------------------------
// Text model parsing

// Lines of a COLMAP text file without comments and blank lines, with their 1-based line numbers.
std::vector<std::pair<int, std::string>> DataLines(const std::string& path,
                                                   bool keep_blank_after_header) {
  std::ifstream in(path);
  TP_THROW_UNLESS(in, "COLMAP model: cannot open '" << path << "'");
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty() && line[0] == '#') continue;
    if (line.find_first_not_of(" \t") == std::string::npos && !keep_blank_after_header) continue;
    lines.emplace_back(n, line);
  }
  return lines;
}

std::map<int, ColmapCamera> ReadCamerasText(const std::string& path) {
  std::map<int, ColmapCamera> cameras;
  for (const auto& [n, line] : DataLines(path, false)) {
    std::istringstream s(line);
    ColmapCamera c;
    s >> c.id >> c.model >> c.width >> c.height;
    TP_THROW_UNLESS(s, path << ":" << n << ": expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    double p;
    while (s >> p) c.params.push_back(p);
    TP_THROW_UNLESS(!c.params.empty(),
                    path << ":" << n << ": camera " << c.id << " has no parameters");
    TP_THROW_UNLESS(!cameras.count(c.id), path << ":" << n << ": duplicate camera id " << c.id);
    cameras[c.id] = c;
  }
  return cameras;
}

std::map<int, ColmapImage> ReadImagesText(const std::string& path) {
  std::map<int, ColmapImage> images;
  // Every image takes two lines; the second (points) may be empty, so blank lines are kept.
  auto lines = DataLines(path, true);
  // Drop trailing blank lines only after a complete pair.
  size_t i = 0;
  while (i < lines.size()) {
    const auto& [n, line] = lines[i];
    if (line.find_first_not_of(" \t") == std::string::npos) {  // stray blank line between pairs
      ++i;
      continue;
    }
    std::istringstream s(line);
    ColmapImage im;
    double qw, qx, qy, qz, tx, ty, tz;
    s >> im.id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> im.camera_id;
    TP_THROW_UNLESS(s,
                    path << ":" << n << ": expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    std::getline(s >> std::ws, im.name);
    TP_THROW_UNLESS(!im.name.empty(), path << ":" << n << ": image " << im.id << " has no name");
    const double qn = std::sqrt(qw * qw + qx * qx + qy * qy + qz * qz);
    TP_THROW_UNLESS(
        std::isfinite(qn) && std::abs(qn - 1) < 1e-3,
        path << ":" << n << ": image '" << im.name << "': quaternion norm " << qn << " is not 1");
    im.cam_from_world = Rigid3d(Eigen::Quaterniond(qw, qx, qy, qz), Eigen::Vector3d(tx, ty, tz));
    TP_THROW_UNLESS(i + 1 < lines.size(),
                    path << ":" << n << ": image '" << im.name << "' has no POINTS2D line");
    const auto& [n2, pts] = lines[i + 1];
    std::istringstream p(pts);
    std::vector<std::string> tok;
    for (std::string t; p >> t;) tok.push_back(t);
    TP_THROW_UNLESS(tok.size() % 3 == 0, path << ":" << n2 << ": image '" << im.name
                                              << "': POINTS2D must be X Y POINT3D_ID triples");
    for (size_t k = 0; k < tok.size(); k += 3) {
      std::istringstream v(tok[k] + " " + tok[k + 1] + " " + tok[k + 2]);
      double x, y;
      int64_t id;
      v >> x >> y >> id;
      TP_THROW_UNLESS(v && (v >> std::ws).eof(), path << ":" << n2 << ": image '" << im.name
                                                      << "': bad point '" << tok[k] << " "
                                                      << tok[k + 1] << " " << tok[k + 2] << "'");
      im.xy.emplace_back(x, y);
      im.point3d_ids.push_back(id);
    }
    TP_THROW_UNLESS(!images.count(im.id), path << ":" << n << ": duplicate image id " << im.id);
    images[im.id] = std::move(im);
    i += 2;
  }
  return images;
}

std::map<int64_t, ColmapPoint> ReadPointsText(const std::string& path) {
  std::map<int64_t, ColmapPoint> points;
  for (const auto& [n, line] : DataLines(path, false)) {
    std::istringstream s(line);
    ColmapPoint p;
    int r, g, b;
    s >> p.id >> p.xyz.x() >> p.xyz.y() >> p.xyz.z() >> r >> g >> b >> p.error;
    TP_THROW_UNLESS(s, path << ":" << n << ": expected POINT3D_ID X Y Z R G B ERROR TRACK[]");
    points[p.id] = p;
  }
  return points;
}

// ---------------------------------------------------------------------------------------------
// Running COLMAP

bool ExecutableExists(const std::string& exe) {
  if (exe.find('/') != std::string::npos) return access(exe.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::stringstream ss(path);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) dir = ".";
    if (access((dir + "/" + exe).c_str(), X_OK) == 0) return true;
  }
  return false;
}

void RunColmap(const RigCalibrationOptions& options, const std::string& log,
               const std::string& args, const std::string& step) {
  {
    std::ofstream l(log, std::ios::app);
    l << "\n==== " << options.colmap << " " << args << "\n";
  }
  const std::string cmd =
      ShellQuote(options.colmap) + " " + args + " >> " + ShellQuote(log) + " 2>&1";
  const int status = std::system(cmd.c_str());
  TP_THROW_UNLESS(status != -1, "cannot run a shell for COLMAP (" << step << ")");
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  TP_THROW_UNLESS(code != 127,
                  "colmap not found: cannot run '" << options.colmap << "' (set --colmap or PATH)");
  TP_THROW_UNLESS(code == 0,
                  "COLMAP " << step << " failed with exit code " << code << "; see " << log);
}

// ---------------------------------------------------------------------------------------------
// Bundle adjustment

// Intrinsics block: fx fy cx cy k1 k2 p1 p2 k3 (OpenCV convention).
constexpr int kIntrinsics = 9;

template <typename T>
void ProjectOpenCv(const T* intr, const T* p, T* uv) {
  const T x = p[0] / p[2], y = p[1] / p[2];
  const T r2 = x * x + y * y;
  const T radial = T(1) + r2 * (intr[4] + r2 * (intr[5] + r2 * intr[8]));
  const T xd = x * radial + T(2) * intr[6] * x * y + intr[7] * (r2 + T(2) * x * x);
  const T yd = y * radial + intr[6] * (r2 + T(2) * y * y) + T(2) * intr[7] * x * y;
  uv[0] = intr[0] * xd + intr[2];
  uv[1] = intr[1] * yd + intr[3];
}

// cam_from_world = cam_from_rig * shot_from_world (both angle-axis + translation); shot_from_world
// is null for shot 0 (identity).
struct ReprojectionCost {
  Eigen::Vector2d obs;
  template <typename T>
  bool operator()(const T* intr, const T* cam_from_rig, const T* shot_from_world, const T* point,
                  T* r) const {
    T p_shot[3], p_cam[3];
    if (shot_from_world) {
      ceres::AngleAxisRotatePoint(shot_from_world, point, p_shot);
      for (int k = 0; k < 3; ++k) p_shot[k] += shot_from_world[3 + k];
    } else {
      for (int k = 0; k < 3; ++k) p_shot[k] = point[k];
    }
    ceres::AngleAxisRotatePoint(cam_from_rig, p_shot, p_cam);
    for (int k = 0; k < 3; ++k) p_cam[k] += cam_from_rig[3 + k];
    if (p_cam[2] < T(1e-6)) p_cam[2] = T(1e-6);
    T uv[2];
    ProjectOpenCv(intr, p_cam, uv);
    r[0] = uv[0] - T(obs.x());
    r[1] = uv[1] - T(obs.y());
    return true;
  }
};
struct ReprojectionCostShot0 {
  ReprojectionCost c;
  template <typename T>
  bool operator()(const T* intr, const T* cam_from_rig, const T* point, T* r) const {
    return c(intr, cam_from_rig, static_cast<const T*>(nullptr), point, r);
  }
};

// Centre of a camera (cam_from_rig as angle-axis + translation) in the rig frame.
template <typename T>
void CenterOf(const T* cam_from_rig, T* c) {
  const T minus_aa[3] = {-cam_from_rig[0], -cam_from_rig[1], -cam_from_rig[2]};
  ceres::AngleAxisRotatePoint(minus_aa, cam_from_rig + 3, c);
  for (int k = 0; k < 3; ++k) c[k] = -c[k];
}
// Soft gauge prior: a camera centre near its known position (sigma in metres).
struct CenterPrior {
  Eigen::Vector3d known;
  double sigma;
  template <typename T>
  bool operator()(const T* cam_from_rig, T* r) const {
    T c[3];
    CenterOf(cam_from_rig, c);
    for (int k = 0; k < 3; ++k) r[k] = (c[k] - T(known[k])) / T(sigma);
    return true;
  }
};
// Soft scale prior: the distance between two camera centres.
struct DistancePrior {
  double distance, sigma;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    T ca[3], cb[3];
    CenterOf(a, ca);
    CenterOf(b, cb);
    const T d = ceres::sqrt((ca[0] - cb[0]) * (ca[0] - cb[0]) + (ca[1] - cb[1]) * (ca[1] - cb[1]) +
                            (ca[2] - cb[2]) * (ca[2] - cb[2]));
    r[0] = (d - T(distance)) / T(sigma);
    return true;
  }
};

std::array<double, 6> ToAngleAxis(const Rigid3d& t) {
  Eigen::AngleAxisd aa(t.rotation);
  Eigen::Vector3d v = aa.axis() * aa.angle();
  return {v.x(), v.y(), v.z(), t.translation.x(), t.translation.y(), t.translation.z()};
}
Rigid3d FromAngleAxis(const std::array<double, 6>& p) {
  Eigen::Vector3d v(p[0], p[1], p[2]);
  const double a = v.norm();
  Eigen::Quaterniond q =
      a < 1e-15 ? Eigen::Quaterniond::Identity() : Eigen::Quaterniond(Eigen::AngleAxisd(a, v / a));
  return Rigid3d(q, Eigen::Vector3d(p[3], p[4], p[5]));
}

struct Similarity {
  double s = 1;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return s * (R * p) + t; }
  // cam_from_world' for world' = this * world.
  Rigid3d Apply(const Rigid3d& cam_from_world) const {
    const Eigen::Vector3d c =
        (*this) * (-(cam_from_world.rotation.conjugate() * cam_from_world.translation));
    const Eigen::Matrix3d Rc = cam_from_world.RotationMatrix() * R.transpose();
    return Rigid3d(Rc, -(Rc * c));
  }
};

Eigen::Vector3d Center(const Rigid3d& cam_from_world) {
  return -(cam_from_world.rotation.conjugate() * cam_from_world.translation);
}

// The anchoring similarity from shot-0 poses (cam_from_world per rig camera index, where known).
Similarity Anchor(const Rig& rig, const std::map<int, Rigid3d>& shot0,
                  const RigCalibrationOptions& o) {
  Similarity sim;
  if (!o.known_centers.empty()) {
    std::vector<Eigen::Vector3d> src, dst;
    std::vector<std::string> missing;
    for (const auto& [name, pos] : o.known_centers) {
      const CameraId id = rig.FindCamera(name, "known centres");
      auto it = shot0.find(id.value);
      if (it == shot0.end()) {
        missing.push_back(name);
        continue;
      }
      src.push_back(Center(it->second));
      dst.push_back(pos);
    }
    std::string miss;
    for (const auto& m : missing) miss += " " + m;
    TP_THROW_UNLESS(src.size() >= 3,
                    "alignment needs >= 3 known camera centres registered in shot 0, have "
                        << src.size()
                        << (missing.empty() ? "" : "; unregistered in shot 0:" + miss));
    Eigen::Matrix3Xd S(3, src.size()), D(3, dst.size());
    for (size_t i = 0; i < src.size(); ++i) S.col(i) = src[i], D.col(i) = dst[i];
    // Non-collinear: the second singular value of the centred known positions.
    Eigen::Matrix3Xd Dc = D.colwise() - D.rowwise().mean();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Dc);
    TP_THROW_UNLESS(svd.singularValues()(1) > 1e-6 * std::max(1.0, svd.singularValues()(0)),
                    "alignment: the known camera centres are collinear");
    const Eigen::Matrix4d T = Eigen::umeyama(S, D, true);
    sim.s = T.block<3, 1>(0, 0).norm();
    sim.R = T.block<3, 3>(0, 0) / sim.s;
    sim.t = T.block<3, 1>(0, 3);
    return sim;
  }
  TP_THROW_UNLESS(
      !o.distance_camera_a.empty() && !o.distance_camera_b.empty() && o.distance_m > 0,
      "no alignment reference: give known camera centres or a distance (> 0) between two cameras");
  const CameraId a = rig.FindCamera(o.distance_camera_a, "distance"),
                 b = rig.FindCamera(o.distance_camera_b, "distance");
  TP_THROW_UNLESS(shot0.count(a.value) && shot0.count(b.value) && shot0.count(0),
                  "alignment by distance needs "
                      << o.distance_camera_a << ", " << o.distance_camera_b << " and "
                      << rig.cameras()[0].name << " registered in shot 0");
  const double d = (Center(shot0.at(a.value)) - Center(shot0.at(b.value))).norm();
  TP_THROW_UNLESS(d > 0, "alignment: cameras " << o.distance_camera_a << " and "
                                               << o.distance_camera_b
                                               << " coincide in the reconstruction");
  // world' = s * cam0_from_world (camera 0 at the origin with its axes).
  const Rigid3d& c0 = shot0.at(0);
  sim.s = o.distance_m / d;
  sim.R = c0.RotationMatrix();
  sim.t = sim.s * c0.translation;
  return sim;
}

struct ColmapRun {
  ColmapModel model;
  std::string txt_dir;
};

}  // namespace

void RunColmapCommand(const std::string& colmap, const std::string& log, const std::string& args,
                      const std::string& step) {
  RigCalibrationOptions options;
  options.colmap = colmap;
  RunColmap(options, log, args, step);
}

ColmapModel ReadColmapTextModel(const std::string& dir) {
  ColmapModel m;
  m.cameras = ReadCamerasText(dir + "/cameras.txt");
  m.images = ReadImagesText(dir + "/images.txt");
  m.points = ReadPointsText(dir + "/points3D.txt");
  for (const auto& [id, im] : m.images) {
    TP_THROW_UNLESS(m.cameras.count(im.camera_id), dir << "/images.txt: image '" << im.name
                                                       << "' refers to unknown camera "
                                                       << im.camera_id);
    for (int64_t pid : im.point3d_ids)
      TP_THROW_UNLESS(pid == -1 || m.points.count(pid), dir << "/images.txt: image '" << im.name
                                                            << "' refers to unknown 3D point "
                                                            << pid);
  }
  return m;
}

void RigCalibrationOptions::Check() const {
  TP_THROW_UNLESS(!colmap.empty(),
                  "RigCalibrationOptions.colmap is empty: name the COLMAP executable");
  TP_THROW_UNLESS(min_registered_images >= 0,
                  "RigCalibrationOptions.min_registered_images = " << min_registered_images
                                                                   << ": must be >= 0 (0 = all)");
  for (size_t i = 0; i < known_centers.size(); ++i) {
    TP_THROW_UNLESS(!known_centers[i].first.empty(),
                    "RigCalibrationOptions.known_centers[" << i << "]: empty camera name");
    TP_THROW_UNLESS(known_centers[i].second.allFinite(), "RigCalibrationOptions.known_centers["
                                                             << i << "] (" << known_centers[i].first
                                                             << "): position is not finite");
  }
  TP_THROW_UNLESS(
      std::isfinite(distance_m) && distance_m >= 0,
      "RigCalibrationOptions.distance_m = " << distance_m << ": must be >= 0 (0 = unset)");
  TP_THROW_UNLESS(max_features >= 1,
                  "RigCalibrationOptions.max_features = " << max_features << ": must be >= 1");
  TP_THROW_UNLESS(ba_max_iterations >= 0, "RigCalibrationOptions.ba_max_iterations = "
                                              << ba_max_iterations << ": must be >= 0");
}

RigCalibrationReport CalibrateRigWithColmap(const Rig& initial,
                                            const std::vector<std::vector<std::string>>& images,
                                            const RigCalibrationOptions& options) {
  options.Check();
  const int N = initial.num_cameras();
  const int S = static_cast<int>(images.size());
  TP_THROW_UNLESS(N >= 1, "rig calibration: the initial rig has no cameras");
  TP_THROW_UNLESS(S >= 1, "rig calibration: no shots given");
  TP_THROW_UNLESS(!options.work_dir.empty(), "rig calibration: no work folder given");
  for (int s = 0; s < S; ++s)
    TP_THROW_UNLESS(static_cast<int>(images[s].size()) == N,
                    "rig calibration: shot " << s << " has " << images[s].size()
                                             << " images, the rig has " << N << " cameras");

  // Validate every image before anything runs.
  std::vector<std::vector<cv::Mat>> mats(S, std::vector<cv::Mat>(N));
  for (int s = 0; s < S; ++s) {
    for (int c = 0; c < N; ++c) {
      const RigCamera& cam = initial.cameras()[c];
      TP_THROW_UNLESS(fs::is_regular_file(images[s][c]), "image '" << images[s][c] << "' (shot "
                                                                   << s << ", camera " << cam.name
                                                                   << ") does not exist");
      cv::Mat m = cv::imread(images[s][c], cv::IMREAD_COLOR);
      TP_THROW_UNLESS(!m.empty(), "image '" << images[s][c] << "' (shot " << s << ", camera "
                                            << cam.name << ") cannot be read");
      TP_THROW_UNLESS(m.cols == cam.camera.width() && m.rows == cam.camera.height(),
                      "image '" << images[s][c] << "' (shot " << s << ", camera " << cam.name
                                << ") is " << m.cols << "x" << m.rows << ", camera " << cam.name
                                << " is " << cam.camera.width() << "x" << cam.camera.height());
      mats[s][c] = m;
    }
  }
  TP_THROW_UNLESS(ExecutableExists(options.colmap),
                  "colmap not found: cannot run '" << options.colmap << "' (set --colmap or PATH)");

  const fs::path work(options.work_dir);
  fs::create_directories(work);
  const std::string log = (work / "colmap.log").string();
  const std::string db = (work / "database.db").string();
  const std::string image_dir = (work / "images").string();
  for (const char* stale :
       {"database.db", "database.db-shm", "database.db-wal", "images", "sparse", "sparse_txt"})
    fs::remove_all(work / stale);
  fs::create_directories(work / "sparse");

  // Image name in COLMAP <-> (shot, camera).
  std::map<std::string, std::pair<int, int>> by_name;
  auto colmap_name = [&](int s, int c) {
    return initial.cameras()[c].name + "/shot" + std::to_string(s) + ".png";
  };
  for (int c = 0; c < N; ++c) {
    fs::create_directories(work / "images" / initial.cameras()[c].name);
    for (int s = 0; s < S; ++s) {
      const std::string name = colmap_name(s, c);
      TP_THROW_UNLESS(cv::imwrite((work / "images" / name).string(), mats[s][c]),
                      "cannot write '" << (work / "images" / name).string() << "'");
      by_name[name] = {s, c};
    }
  }
  mats.clear();
  auto describe = [&](const std::string& name) {
    const auto [s, c] = by_name.at(name);
    return images[s][c] + " (shot " + std::to_string(s) + ", " + initial.cameras()[c].name + ")";
  };

  const int steps = N + 3;
  Progress progress("rig: COLMAP", steps, options.verbose);
  auto say = [&](const std::string& what) {
    if (options.verbose) std::fprintf(stderr, "rig: %s\n", what.c_str());
  };
  int done = 0;
  for (int c = 0; c < N; ++c) {
    const RigCamera& rc = initial.cameras()[c];
    const std::string list = (work / ("image_list_" + rc.name + ".txt")).string();
    {
      std::ofstream l(list);
      for (int s = 0; s < S; ++s) l << colmap_name(s, c) << "\n";
    }
    const PinholeCamera& k = rc.camera;
    const Distortion& d = k.distortion();
    std::ostringstream params;
    params.precision(17);
    // COLMAP's pixel centre of the top-left pixel is (0.5, 0.5).
    params << k.fx() << "," << k.fy() << "," << k.cx() + 0.5 << "," << k.cy() + 0.5 << "," << d.k1
           << "," << d.k2 << "," << d.p1 << "," << d.p2;
    const bool full = d.k3 != 0;
    if (full) params << "," << d.k3 << ",0,0,0";
    say("feature_extractor " + rc.name + " (" + std::to_string(S) + " images)");
    RunColmap(options, log,
              "feature_extractor --database_path " + ShellQuote(db) + " --image_path " +
                  ShellQuote(image_dir) + " --image_list_path " + ShellQuote(list) +
                  " --ImageReader.single_camera 1 --ImageReader.camera_model " +
                  (full ? "FULL_OPENCV" : "OPENCV") + " --ImageReader.camera_params " +
                  ShellQuote(params.str()) +
                  " --SiftExtraction.use_gpu 0 --SiftExtraction.max_num_features " +
                  std::to_string(options.max_features),
              "feature_extractor (" + rc.name + ")");
    progress.Update(++done);
  }
  say("exhaustive_matcher");
  RunColmap(options, log,
            "exhaustive_matcher --database_path " + ShellQuote(db) + " --SiftMatching.use_gpu 0",
            "exhaustive_matcher");
  progress.Update(++done);
  say("mapper");
  std::string mapper = "mapper --database_path " + ShellQuote(db) + " --image_path " +
                       ShellQuote(image_dir) + " --output_path " +
                       ShellQuote((work / "sparse").string());
  if (options.fixed_intrinsics)
    mapper +=
        " --Mapper.ba_refine_focal_length 0 --Mapper.ba_refine_principal_point 0 "
        "--Mapper.ba_refine_extra_params 0";
  RunColmap(options, log, mapper, "mapper");
  progress.Update(++done);

  std::vector<std::string> models;
  for (const auto& e : fs::directory_iterator(work / "sparse"))
    if (e.is_directory()) models.push_back(e.path().filename().string());
  std::sort(models.begin(), models.end());
  TP_THROW_UNLESS(!models.empty(),
                  "COLMAP produced no model (no initial image pair found); see " << log);
  say("model_converter");
  std::vector<ColmapModel> imported;
  for (const auto& m : models) {
    const std::string txt = (work / "sparse_txt" / m).string();
    fs::create_directories(txt);
    RunColmap(options, log,
              "model_converter --input_path " + ShellQuote((work / "sparse" / m).string()) +
                  " --output_path " + ShellQuote(txt) + " --output_type TXT",
              "model_converter");
    imported.push_back(ReadColmapTextModel(txt));
  }
  progress.Update(++done);
  progress.Finish();
  if (imported.size() > 1) {
    std::ostringstream msg;
    msg << "COLMAP produced " << imported.size() << " disconnected models:";
    for (size_t k = 0; k < imported.size(); ++k) {
      msg << " model " << k << ":";
      for (const auto& [id, im] : imported[k].images)
        msg << " " << (by_name.count(im.name) ? describe(im.name) : im.name) << ";";
    }
    msg << " take more overlapping shots";
    TP_THROW(msg.str());
  }
  const ColmapModel& model = imported[0];

  RigCalibrationReport report;
  report.log_path = log;
  report.total_images = N * S;
  // registered[s][c] = COLMAP image id
  std::vector<std::vector<int>> reg(S, std::vector<int>(N, -1));
  std::vector<int> colmap_cam_of(N, -1);
  for (const auto& [id, im] : model.images) {
    auto it = by_name.find(im.name);
    TP_THROW_UNLESS(it != by_name.end(),
                    "COLMAP model has an unexpected image '" << im.name << "'");
    reg[it->second.first][it->second.second] = id;
    colmap_cam_of[it->second.second] = im.camera_id;
  }
  for (int s = 0; s < S; ++s)
    for (int c = 0; c < N; ++c)
      if (reg[s][c] < 0) report.unregistered.push_back(images[s][c]);
  report.registered_images = report.total_images - static_cast<int>(report.unregistered.size());
  const int needed =
      options.min_registered_images > 0 ? options.min_registered_images : report.total_images;
  if (report.registered_images < needed) {
    std::ostringstream msg;
    msg << "COLMAP registered " << report.registered_images << " of " << report.total_images
        << " images (need " << needed << "); unregistered:";
    for (int s = 0; s < S; ++s)
      for (int c = 0; c < N; ++c)
        if (reg[s][c] < 0) msg << " " << describe(colmap_name(s, c)) << ";";
    TP_THROW(msg.str());
  }
  for (int c = 0; c < N; ++c)
    TP_THROW_UNLESS(colmap_cam_of[c] >= 0, "camera "
                                               << initial.cameras()[c].name
                                               << ": none of its images registered in COLMAP");
  {
    double sum = 0;
    for (const auto& [id, p] : model.points) sum += p.error;
    report.colmap_reprojection_px = model.points.empty() ? 0 : sum / model.points.size();
    report.points = static_cast<int>(model.points.size());
  }

  // ---- Initial rig from COLMAP poses.
  std::map<int, Rigid3d> shot0;
  for (int c = 0; c < N; ++c)
    if (reg[0][c] >= 0) shot0[c] = model.images.at(reg[0][c]).cam_from_world;
  Similarity sim = Anchor(initial, shot0, options);
  auto pose = [&](int s, int c) { return sim.Apply(model.images.at(reg[s][c]).cam_from_world); };
  std::vector<std::optional<Rigid3d>> cam_from_rig(N);
  std::vector<std::optional<Rigid3d>> shot_from_world(S);
  shot_from_world[0] = Rigid3d::Identity();
  for (int pass = 0; pass < S + N; ++pass) {
    for (int s = 0; s < S; ++s)
      for (int c = 0; c < N; ++c) {
        if (reg[s][c] < 0) continue;
        if (shot_from_world[s] && !cam_from_rig[c])
          cam_from_rig[c] = pose(s, c) * shot_from_world[s]->Inverse();
        if (cam_from_rig[c] && !shot_from_world[s])
          shot_from_world[s] = cam_from_rig[c]->Inverse() * pose(s, c);
      }
  }
  for (int c = 0; c < N; ++c)
    TP_THROW_UNLESS(cam_from_rig[c],
                    "camera " << initial.cameras()[c].name << ": not linked to shot 0 by any shot");
  for (int s = 0; s < S; ++s)
    TP_THROW_UNLESS(shot_from_world[s], "shot " << s << ": no image linked to the rig");

  // ---- Bundle adjustment.
  std::vector<std::array<double, kIntrinsics>> intr(N);
  for (int c = 0; c < N; ++c) {
    const ColmapCamera& cc = model.cameras.at(colmap_cam_of[c]);
    const PinholeCamera& k = initial.cameras()[c].camera;
    std::array<double, kIntrinsics> v = {k.fx(),
                                         k.fy(),
                                         k.cx(),
                                         k.cy(),
                                         k.distortion().k1,
                                         k.distortion().k2,
                                         k.distortion().p1,
                                         k.distortion().p2,
                                         k.distortion().k3};
    if (!options.fixed_intrinsics && (cc.model == "OPENCV" || cc.model == "FULL_OPENCV") &&
        cc.params.size() >= 8) {
      v = {cc.params[0],       cc.params[1], cc.params[2] - 0.5,
           cc.params[3] - 0.5, cc.params[4], cc.params[5],
           cc.params[6],       cc.params[7], cc.model == "FULL_OPENCV" ? cc.params[8] : 0.0};
    }
    intr[c] = v;
  }
  std::vector<std::array<double, 6>> cam_params(N), shot_params(S);
  for (int c = 0; c < N; ++c) cam_params[c] = ToAngleAxis(*cam_from_rig[c]);
  for (int s = 0; s < S; ++s) shot_params[s] = ToAngleAxis(*shot_from_world[s]);
  std::map<int64_t, std::array<double, 3>> pts;
  for (const auto& [id, p] : model.points) {
    const Eigen::Vector3d q = sim * p.xyz;
    pts[id] = {q.x(), q.y(), q.z()};
  }
  ceres::Problem problem;
  struct Obs {
    int s, c;
    int64_t pid;
    Eigen::Vector2d uv;
  };
  std::vector<Obs> obs;
  const double kShift = 0.5;  // COLMAP pixel coordinates -> OpenCV's
  for (int s = 0; s < S; ++s)
    for (int c = 0; c < N; ++c) {
      if (reg[s][c] < 0) continue;
      const ColmapImage& im = model.images.at(reg[s][c]);
      for (size_t k = 0; k < im.xy.size(); ++k)
        if (im.point3d_ids[k] >= 0)
          obs.push_back({s, c, im.point3d_ids[k], im.xy[k] - Eigen::Vector2d(kShift, kShift)});
    }
  auto rms = [&]() {
    double sum = 0;
    for (const auto& o : obs) {
      double r[2];
      ReprojectionCost cost{o.uv};
      cost(intr[o.c].data(), cam_params[o.c].data(), o.s == 0 ? nullptr : shot_params[o.s].data(),
           pts.at(o.pid).data(), r);
      sum += r[0] * r[0] + r[1] * r[1];
    }
    return obs.empty() ? 0.0 : std::sqrt(sum / obs.size());
  };
  report.ba_initial_rms_px = rms();
  for (const auto& o : obs) {
    ceres::LossFunction* loss = new ceres::HuberLoss(1.0);
    if (o.s == 0) {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCostShot0, 2, kIntrinsics, 6, 3>(
          new ReprojectionCostShot0{ReprojectionCost{o.uv}});
      problem.AddResidualBlock(cost, loss, intr[o.c].data(), cam_params[o.c].data(),
                               pts.at(o.pid).data());
    } else {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, kIntrinsics, 6, 6, 3>(
          new ReprojectionCost{o.uv});
      problem.AddResidualBlock(cost, loss, intr[o.c].data(), cam_params[o.c].data(),
                               shot_params[o.s].data(), pts.at(o.pid).data());
    }
  }
  for (int c = 0; c < N; ++c) {
    if (!problem.HasParameterBlock(intr[c].data())) continue;
    if (options.fixed_intrinsics) {
      problem.SetParameterBlockConstant(intr[c].data());
    } else if (intr[c][8] == 0) {
      problem.SetManifold(intr[c].data(),
                          new ceres::SubsetManifold(kIntrinsics, {8}));  // no k3 unless given
    }
  }
  // Gauge: with known centres, a weak prior (10 mm) on each of them (the images carry no
  // information on the 7 gauge directions, so this fixes them without bending the reconstruction);
  // with a distance, camera 0 held and a prior on the distance. The anchoring similarity is applied
  // again afterwards.
  if (!options.known_centers.empty()) {
    for (const auto& [name, pos] : options.known_centers) {
      const int c = initial.FindCamera(name).value;
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<CenterPrior, 3, 6>(new CenterPrior{pos, 0.01}), nullptr,
          cam_params[c].data());
    }
  } else {
    problem.SetParameterBlockConstant(cam_params[0].data());
    const int a = initial.FindCamera(options.distance_camera_a).value;
    const int b = initial.FindCamera(options.distance_camera_b).value;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DistancePrior, 1, 6, 6>(
                                 new DistancePrior{options.distance_m, 1e-3 * options.distance_m}),
                             nullptr, cam_params[a].data(), cam_params[b].data());
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_SCHUR;
  so.max_num_iterations = options.ba_max_iterations;
  so.num_threads = 2;
  so.function_tolerance = 1e-7;
  so.parameter_tolerance = 1e-9;
  so.minimizer_progress_to_stdout = false;
  if (options.verbose)
    std::fprintf(stderr,
                 "rig: bundle adjustment: %d cameras, %d shots, %zu points, %zu observations\n", N,
                 S, pts.size(), obs.size());
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  report.ba_final_rms_px = rms();
  if (options.verbose)
    std::fprintf(stderr, "rig: bundle adjustment: rms %.3f -> %.3f px (%d iterations, %s)\n",
                 report.ba_initial_rms_px, report.ba_final_rms_px,
                 static_cast<int>(summary.iterations.size()),
                 ceres::TerminationTypeToString(summary.termination_type));

  // ---- Re-anchor and fill the rig (rig frame = world at shot 0).
  std::map<int, Rigid3d> shot0_ba;
  for (int c = 0; c < N; ++c) shot0_ba[c] = FromAngleAxis(cam_params[c]);
  const Similarity sim2 = Anchor(initial, shot0_ba, options);
  Rig rig(initial.name());
  for (int c = 0; c < N; ++c) {
    RigCamera rc = initial.cameras()[c];
    const auto& v = intr[c];
    rc.camera =
        PinholeCamera(rc.camera.width(), rc.camera.height(), v[0], v[1], v[2], v[3],
                      Distortion{v[4], v[5], v[6], v[7], v[8]}, "calibrated camera " + rc.name);
    rc.world_from_cam = sim2.Apply(shot0_ba[c]).Inverse();
    rig.AddCamera(rc);
  }
  for (const Triple& t : initial.triples())
    rig.AddTriple(t.name, initial.cameras()[t.reference.value].name,
                  initial.cameras()[t.partners[0].value].name,
                  initial.cameras()[t.partners[1].value].name);
  report.rig = std::move(rig);
  return report;
}

}  // namespace tp
