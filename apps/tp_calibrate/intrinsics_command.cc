// tp_calibrate intrinsics / stereo.
#include <cstdio>
#include <sstream>

#include "apps/tp_calibrate/commands.h"
#include "calib/intrinsics.h"
#include "calib/rig.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/yaml.h"

namespace tp {
namespace {

bool ParseBoard(const std::string& text, cv::Size* size) {
  int w = 0, h = 0;
  char x = 0;
  std::istringstream in(text);
  if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || w < 2 || h < 2) return false;
  *size = cv::Size(w, h);
  return true;
}

Json CameraJson(const PinholeCamera& c, double rms) {
  const auto d = c.distortion();
  Json j;
  j["width"] = c.width();
  j["height"] = c.height();
  j["fx"] = c.fx();
  j["fy"] = c.fy();
  j["cx"] = c.cx();
  j["cy"] = c.cy();
  j["distortion"] = {d.k1, d.k2, d.p1, d.p2, d.k3};
  j["rms_px"] = rms;
  return j;
}

}  // namespace

int RunIntrinsicsCommand(int argc, char** argv) {
  ArgParser args("tp_calibrate intrinsics",
                 "Chessboard images -> intrinsics and distortion (OpenCV k1 k2 p1 p2 k3), with "
                 "per-image reprojection\n"
                 "errors and automatic rejection of bad views. Writes a project camera file (a "
                 "one-camera rig YAML)\n"
                 "and a ROS camera_info YAML beside it (<out>.camera_info.yaml).");
  std::string board = "9x6", out = "camera.yaml", name = "camera";
  double square = 0.025, max_view_rms = 1.0;
  bool json = false, fix_aspect = false, fix_k3 = false;
  std::vector<std::string> images;
  args.AddString("--board", &board, "WxH", "inner corners per row x per column");
  args.AddDouble("--square", &square, "M", "square side in metres");
  args.AddString("--out", &out, "FILE", "camera file to write");
  args.AddString("--name", &name, "NAME", "camera name in the files");
  args.AddDouble("--max-view-rms", &max_view_rms, "PX",
                 "reject views above this reprojection RMS (and 3x the median)");
  args.AddFlag("--fix-aspect-ratio", &fix_aspect, "fx = fy");
  args.AddFlag("--fix-k3", &fix_k3, "hold k3 at 0");
  args.AddFlag("--json", &json, "print fx, fy, cx, cy, distortion and RMS as JSON on stdout");
  args.AddPositional(&images, "IMAGE", "chessboard images of one camera");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  ChessboardOptions opts;
  if (!ParseBoard(board, &opts.inner_corners)) {
    std::fprintf(stderr, "tp_calibrate intrinsics: --board must look like 9x6, got '%s'\n",
                 board.c_str());
    return kExitUsage;
  }
  if (images.empty()) {
    std::fprintf(stderr, "tp_calibrate intrinsics: no images given (see --help)\n");
    return kExitUsage;
  }
  opts.square_m = square;
  opts.max_view_rms_px = max_view_rms;
  opts.fix_aspect_ratio = fix_aspect;
  opts.fix_k3 = fix_k3;
  return RunWithExitCodes("tp_calibrate intrinsics", [&]() -> int {
    const IntrinsicsResult r = CalibrateIntrinsics(images, opts, name);
    Rig rig(name);
    rig.AddCamera({name, r.camera, Rigid3d()});
    WriteRig(rig, out);
    const std::string info = out.size() > 5 && out.substr(out.size() - 5) == ".yaml"
                                 ? out.substr(0, out.size() - 5) + ".camera_info.yaml"
                                 : out + ".camera_info.yaml";
    WriteCameraInfo(name, r.camera, info);
    std::fprintf(stderr, "%s: %d of %zu views used, RMS %.3f px\n", name.c_str(), r.views_used,
                 r.views.size(), r.rms_px);
    for (const ChessboardView& v : r.views)
      std::fprintf(stderr, "  %-40s %s %.3f px %s\n", v.image.c_str(),
                   v.used ? "used    " : "rejected", v.rms_px, v.rejected_reason.c_str());
    std::fprintf(stderr, "fx %.3f fy %.3f cx %.3f cy %.3f -> %s, %s\n", r.camera.fx(),
                 r.camera.fy(), r.camera.cx(), r.camera.cy(), out.c_str(), info.c_str());
    if (json) {
      Json js = CameraJson(r.camera, r.rms_px);
      js["views_used"] = r.views_used;
      js["views"] = Json::array();
      for (const auto& v : r.views)
        js["views"].push_back({{"image", v.image}, {"used", v.used}, {"rms_px", v.rms_px}});
      std::printf("%s\n", DumpJson(js).c_str());
    }
    return kExitOk;
  });
}

int RunStereoCommand(int argc, char** argv) {
  ArgParser args("tp_calibrate stereo",
                 "Synchronized chessboard pairs -> the right camera's pose relative to the left "
                 "(intrinsics held\n"
                 "fixed at the given camera files). Writes a two-camera rig: left at the origin.");
  std::string board = "9x6", left_file, right_file, out = "stereo_rig.yaml";
  double square = 0.025;
  bool json = false;
  std::vector<std::string> images;
  args.AddString("--board", &board, "WxH", "inner corners per row x per column");
  args.AddDouble("--square", &square, "M", "square side in metres");
  args.AddString("--left", &left_file, "FILE", "left camera file (from tp_calibrate intrinsics)");
  args.AddString("--right", &right_file, "FILE", "right camera file");
  args.AddString("--out", &out, "FILE", "rig file to write");
  args.AddFlag("--json", &json, "print the result as JSON on stdout");
  args.AddPositional(&images, "LEFT RIGHT", "image pairs, left then right, repeated");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  ChessboardOptions opts;
  if (!ParseBoard(board, &opts.inner_corners) || left_file.empty() || right_file.empty() ||
      images.empty() || images.size() % 2 != 0) {
    std::fprintf(
        stderr,
        "tp_calibrate stereo: needs --board WxH, --left, --right and an even number of images\n");
    return kExitUsage;
  }
  opts.square_m = square;
  return RunWithExitCodes("tp_calibrate stereo", [&]() -> int {
    const Rig l = ReadRig(left_file), r = ReadRig(right_file);
    TP_THROW_UNLESS(l.num_cameras() == 1, left_file << ": expected one camera");
    TP_THROW_UNLESS(r.num_cameras() == 1, right_file << ": expected one camera");
    std::vector<std::string> li, ri;
    for (size_t i = 0; i < images.size(); i += 2) {
      li.push_back(images[i]);
      ri.push_back(images[i + 1]);
    }
    const PinholeCamera& lc = l.cameras()[0].camera;
    const PinholeCamera& rc = r.cameras()[0].camera;
    const StereoResult s = CalibrateStereo(li, ri, lc, rc, opts);
    Rig rig("stereo");
    rig.AddCamera({"left", lc, Rigid3d()});
    rig.AddCamera({"right", rc, s.right_from_left.Inverse()});  // world = left camera
    WriteRig(rig, out);
    const Eigen::Vector3d t = s.right_from_left.translation;
    std::fprintf(stderr,
                 "%d pairs, RMS %.3f px, baseline %.4f m, rectified epipolar RMS %.3f px -> %s\n",
                 s.pairs_used, s.rms_px, t.norm(), s.rectified_epipolar_rms_px, out.c_str());
    if (json) {
      Json js;
      js["pairs_used"] = s.pairs_used;
      js["rms_px"] = s.rms_px;
      js["right_from_left_t"] = {t.x(), t.y(), t.z()};
      js["baseline_m"] = t.norm();
      js["rectified_epipolar_rms_px"] = s.rectified_epipolar_rms_px;
      std::printf("%s\n", DumpJson(js).c_str());
    }
    return kExitOk;
  });
}

}  // namespace tp
