// tp_eval_stereo: accuracy and speed of our trinocular matcher (fast and quality modes) against
// OpenCV's StereoBM and StereoSGBM on the same images, disparity range and thread count.
//
//   pair mode (any rectified pair, Middlebury layout):
//     tp_eval_stereo --left imL.png --right imR.png [--third im3.png --shift sx,sy]
//                    --gt groundtruth.png --gt-scale 16 --ndisp 16 [--mask nonocc.png] [--json]
//     Ground truth: disparity = grey / scale, 0 unknown; mask: pixels of value 255 are evaluated.
//     Prints, per method: bad-1.0 and bad-2.0 (% of evaluated pixels that got a disparity and
//     are off by more than 1 / 2 px), the same counting missing pixels as bad, density, and the
//     median time per run over --runs runs, single thread.
//   synthetic mode (a trinocular triple of a rendered scene against its ground-truth depth):
//     tp_eval_stereo --scene datasets/synthetic/scenes/docking_remote.yaml --triple t0 --frame 8
//     Prints, per method (ours trinocular and binocular, both modes; SGBM on the binocular pair):
//     % of pixels whose depth error is under 1 % of depth (of those with ground truth, missing
//     = not under), the same over estimates only, completeness inside the changed (moving-object)
//     region; and a speed section at 640x480: ours fast with 64 disparities on the triple against
//     StereoBM with 128 on one pair, ours quality against StereoSGBM, same images.
//
// Exit codes: 0 ok, 1 failure, 2 usage, 3 bad input (a file that cannot be read, sizes that
// differ).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "acquisition/rectify.h"
#include "acquisition/stereo_matcher.h"
#include "acquisition/stereo_peers.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/yaml.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace fs = std::filesystem;
using namespace tp;
using namespace tp::acq;

namespace {

cv::Mat ReadGrey(const std::string& path, const std::string& what) {
  cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);  // expands palette PNGs (Tsukuba)
  TP_THROW_UNLESS(!m.empty(), path << ": cannot read the " << what << " image");
  return m;
}

double MedianMs(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Runs `f` `runs` times and returns the median wall time (ms).
double TimeRuns(int runs, const std::function<void()>& f) {
  std::vector<double> t;
  for (int i = 0; i < runs; ++i) {
    const auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  return MedianMs(t);
}

// OpenCV's fixed-point disparity (x16) to float, kInvalidDisparity where OpenCV gave none.
struct Method {
  std::string name;
  std::function<void(cv::Mat*)> run;  // writes a float disparity (kInvalidDisparity = none)
};

// Matcher settings from the command line (defaults: StereoOptions' own).
StereoOptions g_fast, g_quality;

void WriteDisparityPng(const std::string& path, const cv::Mat& disp, double max_d) {
  cv::Mat d8(disp.size(), CV_8UC1), colour;
  for (int y = 0; y < disp.rows; ++y)
    for (int x = 0; x < disp.cols; ++x) {
      const float v = disp.at<float>(y, x);
      d8.at<uint8_t>(y, x) =
          v < 0 ? 0 : static_cast<uint8_t>(std::clamp(v / max_d * 254.0 + 1, 1.0, 255.0));
    }
  cv::applyColorMap(d8, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), d8 == 0);
  cv::imwrite(path, colour);
}

// One method's measures on one pair: bad-1 / bad-2 over the pixels it estimates, the same with
// missing pixels counted as bad, density, and bad-1 / bad-2 after the same hole filling for every
// method (FillHolesBackground).
Json Measures(const cv::Mat& disp, const cv::Mat& G, double gt_scale, const cv::Mat& M) {
  const DisparityScore score = ScoreDisparity(disp, G, gt_scale, M);
  const DisparityScore filled = ScoreDisparity(FillHolesBackground(disp), G, gt_scale, M);
  Json m;
  m["bad1"] = score.Bad1OfEstimated();
  m["bad2"] = score.Bad2OfEstimated();
  m["bad1_missing_bad"] = score.Bad1MissingBad();
  m["bad2_missing_bad"] = score.Bad2MissingBad();
  m["density"] = score.Density();
  m["bad1_filled"] = filled.Bad1MissingBad();
  m["bad2_filled"] = filled.Bad2MissingBad();
  m["known"] = score.known;
  return m;
}

// The measures of the targets (issue 15 part 4): lower is better except density.
const char* const kMeasureKeys[] = {
    "bad1",    "bad2",        "bad1_missing_bad", "bad2_missing_bad",
    "density", "bad1_filled", "bad2_filled"};

// Per measure: ours against the better of the peers present (the lower error, the higher density).
Json TargetCheck(const Json& methods, const std::string& ours,
                 const std::vector<std::string>& peers, bool* all_met) {
  Json t;
  if (!methods.contains(ours)) return t;
  for (const char* key : kMeasureKeys) {
    const bool higher_better = std::string(key) == "density";
    double best = higher_better ? -1e9 : 1e9;
    std::string who;
    for (const std::string& p : peers) {
      if (!methods.contains(p)) continue;
      const double v = methods[p][key].get<double>();
      if (higher_better ? v > best : v < best) {
        best = v;
        who = p;
      }
    }
    if (who.empty()) continue;
    const double v = methods[ours][key].get<double>();
    const bool met = higher_better ? v >= best : v <= best;
    Json& e = t[key];
    e["ours"] = v;
    e["better_peer"] = who;
    e["peer"] = best;
    e["met"] = met;
    *all_met = *all_met && met;
  }
  return t;
}

// Error-against-density curves of the methods with a confidence, and the peers as single points,
// drawn into one PNG (x: density 0..1, y: bad-2.0 over the estimated pixels, 0..y_max %).
void WriteCurvePng(const std::string& path, const std::vector<std::string>& names,
                   const std::vector<std::vector<CurvePoint>>& curves, const Json& methods) {
  const int W = 720, H = 480, L = 60, R = 20, T = 20, B = 50;
  double y_max = 5;
  for (const auto& c : curves)
    for (const CurvePoint& p : c) y_max = std::max(y_max, p.bad2);
  for (auto it = methods.begin(); it != methods.end(); ++it)
    if (it.value().contains("bad2")) y_max = std::max(y_max, it.value()["bad2"].get<double>());
  y_max = std::ceil(y_max / 5) * 5;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](double density, double bad2) {
    return cv::Point(L + static_cast<int>(density * (W - L - R)),
                     H - B - static_cast<int>(bad2 / y_max * (H - T - B)));
  };
  cv::rectangle(img, px(0, 0), px(1, y_max), cv::Scalar(0, 0, 0));
  for (int i = 0; i <= 10; ++i) {
    const double dx = i / 10.0, by = y_max * i / 10.0;
    cv::line(img, px(dx, 0), px(dx, y_max), cv::Scalar(225, 225, 225));
    cv::line(img, px(0, by), px(1, by), cv::Scalar(225, 225, 225));
    char t[32];
    std::snprintf(t, sizeof(t), "%.1f", dx);
    cv::putText(img, t, px(dx, 0) + cv::Point(-10, 18), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0));
    std::snprintf(t, sizeof(t), "%.1f", by);
    cv::putText(img, t, px(0, by) + cv::Point(-45, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0));
  }
  cv::putText(img, "density", cv::Point(W / 2 - 30, H - 12), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0));
  cv::putText(img, "bad-2.0 of estimated (%)", cv::Point(L + 5, T + 15), cv::FONT_HERSHEY_SIMPLEX,
              0.5, cv::Scalar(0, 0, 0));
  const cv::Scalar colours[] = {cv::Scalar(200, 60, 0),  cv::Scalar(0, 140, 0),
                                cv::Scalar(0, 0, 210),   cv::Scalar(150, 0, 150),
                                cv::Scalar(0, 120, 200), cv::Scalar(90, 90, 90),
                                cv::Scalar(180, 180, 0), cv::Scalar(0, 200, 200)};
  int legend = 0;
  auto label = [&](const std::string& name, const cv::Scalar& c) {
    const cv::Point at(L + 15, T + 40 + 18 * legend++);
    cv::line(img, at + cv::Point(0, -4), at + cv::Point(20, -4), c, 2);
    cv::putText(img, name, at + cv::Point(26, 0), cv::FONT_HERSHEY_SIMPLEX, 0.45, c);
  };
  for (size_t i = 0; i < curves.size(); ++i) {
    const cv::Scalar& c = colours[i % 8];
    for (size_t k = 1; k < curves[i].size(); ++k)
      cv::line(img, px(curves[i][k - 1].density, curves[i][k - 1].bad2),
               px(curves[i][k].density, curves[i][k].bad2), c, 2, cv::LINE_AA);
    label(names[i] + " (curve)", c);
  }
  int j = static_cast<int>(curves.size());
  for (auto it = methods.begin(); it != methods.end(); ++it) {
    if (!it.value().contains("bad2")) continue;
    const cv::Scalar& c = colours[j++ % 8];
    cv::circle(img, px(it.value()["density"].get<double>(), it.value()["bad2"].get<double>()), 5, c,
               -1, cv::LINE_AA);
    label(it.key(), c);
  }
  cv::imwrite(path, img);
}

Json RunPair(const std::string& left, const std::string& right, const std::string& third,
             const std::string& shift_text, const std::string& gt_path, double gt_scale, int ndisp,
             const std::string& mask_path, int runs, const std::string& out,
             const std::string& only) {
  const cv::Mat L = ReadGrey(left, "left"), R = ReadGrey(right, "right");
  TP_THROW_UNLESS(L.size() == R.size(), right << ": size " << R.cols << "x" << R.rows
                                              << " differs from the left's " << L.cols << "x"
                                              << L.rows);
  cv::Mat T;
  Eigen::Vector2d shift(0, 0);
  if (!third.empty()) {
    T = ReadGrey(third, "third");
    TP_THROW_UNLESS(T.size() == L.size(), third << ": size differs from the left image's");
    float sx, sy;
    TP_THROW_UNLESS(std::sscanf(shift_text.c_str(), "%f,%f", &sx, &sy) == 2,
                    "--shift: expected SX,SY (the third view's offset per unit disparity), got '"
                        << shift_text << "'");
    shift = Eigen::Vector2d(sx, sy);
  }
  const cv::Mat G = ReadGrey(gt_path, "ground-truth");
  TP_THROW_UNLESS(G.size() == L.size(), gt_path << ": size differs from the left image's");
  cv::Mat M;
  if (!mask_path.empty()) {
    M = ReadGrey(mask_path, "mask");
    TP_THROW_UNLESS(M.size() == L.size(), mask_path << ": size differs from the left image's");
  }
  TP_THROW_UNLESS(gt_scale > 0, "--gt-scale must be positive");
  const int nd =
      RoundUpToMultipleOf16(ndisp);  // OpenCV needs a multiple of 16; every method gets this range
  cv::setNumThreads(1);
  StereoOptions fast = g_fast;
  fast.num_disparities = nd;
  StereoOptions quality = g_quality;
  quality.num_disparities = nd;
  TrinocularMatcher ours_fast(fast), ours_quality(quality);
  // StereoBM as today (9x9, no checks), and on our fast mode's terms (its window and checks).
  cv::Ptr<cv::StereoBM> bm = MakePeerStereoBm(0, nd, 9);
  cv::Ptr<cv::StereoBM> bm_checked = MakePeerStereoBmChecked(0, nd, fast.window);
  cv::Ptr<cv::StereoSGBM> sgbm = MakePeerStereoSgbm(0, nd, cv::StereoSGBM::MODE_SGBM);
  cv::Ptr<cv::StereoSGBM> sgbm_hh = MakePeerStereoSgbm(0, nd, cv::StereoSGBM::MODE_HH);
  auto peer = [](cv::StereoMatcher* m, const cv::Mat& a, const cv::Mat& b, cv::Mat* d) {
    cv::Mat d16;
    m->compute(a, b, d16);
    *d = PeerDisparityToFloat(d16, 0);
  };
  std::vector<Method> methods = {
      {"ours_fast", [&](cv::Mat* d) { ours_fast.Compute(L, R, T, shift, {}, d); }},
      {"ours_quality", [&](cv::Mat* d) { ours_quality.Compute(L, R, T, shift, {}, d); }},
      {"opencv_bm", [&](cv::Mat* d) { peer(bm.get(), L, R, d); }},
      {"opencv_bm_checked", [&](cv::Mat* d) { peer(bm_checked.get(), L, R, d); }},
      {"opencv_sgbm", [&](cv::Mat* d) { peer(sgbm.get(), L, R, d); }},
      {"opencv_sgbm_hh", [&](cv::Mat* d) { peer(sgbm_hh.get(), L, R, d); }},
  };
  fs::create_directories(out);
  Json js;
  js["mode"] = "pair";
  js["left"] = left;
  js["num_disparities"] = nd;
  js["third"] = !T.empty();
  js["mask"] = mask_path.empty() ? "none (every pixel with ground truth)" : mask_path;
  js["threads"] = 1;
  js["runs"] = runs;
  js["hole_filling"] =
      "each missing pixel: the lower (background) of the nearest valid disparities left and right "
      "on its scanline";
  Json& methods_json = js["methods"];
  methods_json = Json::object();
  std::vector<std::string> curve_names;
  std::vector<std::vector<CurvePoint>> curves;
  for (size_t i = 0; i < methods.size(); ++i) {
    if (!only.empty() && ("," + only + ",").find("," + methods[i].name + ",") == std::string::npos)
      continue;
    cv::Mat disp;
    const double ms = TimeRuns(runs, [&] { methods[i].run(&disp); });
    Json m = Measures(disp, G, gt_scale, M);
    TP_THROW_UNLESS(m["known"].get<int64_t>() > 0,
                    gt_path << ": no pixel with known disparity inside the mask");
    // Error image: grey = the left image, red = off by more than 2 px, blue = missing.
    cv::Mat err_img;
    cv::cvtColor(L, err_img, cv::COLOR_GRAY2BGR);
    for (int y = 0; y < L.rows; ++y)
      for (int x = 0; x < L.cols; ++x) {
        if (G.at<uint8_t>(y, x) == 0 || (!M.empty() && M.at<uint8_t>(y, x) != 255)) continue;
        const float d = disp.at<float>(y, x);
        if (d < 0)
          err_img.at<cv::Vec3b>(y, x) = cv::Vec3b(255, 0, 0);
        else if (std::abs(d - G.at<uint8_t>(y, x) / gt_scale) > 2.0)
          err_img.at<cv::Vec3b>(y, x) = cv::Vec3b(0, 0, 255);
      }
    cv::imwrite((fs::path(out) / (methods[i].name + "_errors.png")).string(), err_img);
    WriteDisparityPng((fs::path(out) / (methods[i].name + ".png")).string(), disp, nd);
    m["median_ms"] = ms;
    methods_json[methods[i].name] = m;
    if (methods[i].name.rfind("ours", 0) == 0) {
      const TrinocularMatcher& matcher = methods[i].name == "ours_fast" ? ours_fast : ours_quality;
      const StereoStats& st = matcher.stats();
      curve_names.push_back(methods[i].name);
      curves.push_back(ErrorDensityCurve(disp, matcher.confidence(), G, gt_scale, M, 20));
      Json& c = js["curves"][methods[i].name];
      for (const CurvePoint& p : curves.back()) c.push_back({p.density, p.bad2});
      Json& r = js["rejections"][methods[i].name];
      r["texture"] = st.rejected_texture;
      r["score"] = st.rejected_score;
      r["ambiguous"] = st.rejected_ambiguous;
      r["consistency"] = st.rejected_consistency;
      r["border"] = st.rejected_border;
      r["speckle"] = st.rejected_speckle;
      r["noise_sigma"] = st.noise_sigma;
      r["valid"] = st.valid;
    }
  }
  if (!curves.empty())
    WriteCurvePng((fs::path(out) / "error_density.png").string(), curve_names, curves,
                  methods_json);
  bool fast_met = true, quality_met = true;
  js["targets"]["fast_vs_better_bm"] =
      TargetCheck(methods_json, "ours_fast", {"opencv_bm", "opencv_bm_checked"}, &fast_met);
  js["targets"]["quality_vs_better_sgbm"] =
      TargetCheck(methods_json, "ours_quality", {"opencv_sgbm", "opencv_sgbm_hh"}, &quality_met);
  js["targets"]["fast_all_met"] = fast_met;
  js["targets"]["quality_all_met"] = quality_met;
  WriteJsonFile((fs::path(out) / "eval_stereo.json").string(), js);
  return js;
}

// The Middlebury suite: Tsukuba and Venus (the tuning set, non-occluded masks) and Aloe
// (validation, never tuned on; no mask is shipped, so every pixel with ground truth counts).
int RunSuite(const std::string& datasets, int runs, const std::string& out, bool json,
             const std::string& only) {
  struct Case {
    const char* name;
    const char* role;
    std::string left, right, gt, mask;
    double scale;
    int ndisp;
  };
  const std::string mb = datasets + "/middlebury2001_tsukuba_venus/";
  const std::string aloe = datasets + "/middlebury2006_aloe_opencv/";
  const std::vector<Case> cases = {
      {"tsukuba", "tuning", mb + "tsukuba/imL.png", mb + "tsukuba/imR.png",
       mb + "tsukuba/groundtruth.png", mb + "tsukuba/nonocc.png", 16, 16},
      {"venus", "tuning", mb + "venus/imL.png", mb + "venus/imR.png", mb + "venus/groundtruth.png",
       mb + "venus/nonocc.png", 8, 32},
      {"aloe", "validation (not tuned on)", aloe + "aloeL.jpg", aloe + "aloeR.jpg",
       aloe + "aloeGT.png", "", 1, 212},
  };
  Json js;
  js["mode"] = "suite";
  bool all = true;
  std::printf("%-8s %-18s %6s %6s %7s %7s %7s %7s %7s %8s\n", "scene", "method", "bad1", "bad2",
              "b1miss", "b2miss", "density", "b1fill", "b2fill", "ms");
  for (const Case& c : cases) {
    Json r = RunPair(c.left, c.right, "", "0,0", c.gt, c.scale, c.ndisp, c.mask, runs,
                     (fs::path(out) / c.name).string(), only);
    r["role"] = c.role;
    for (auto it = r["methods"].begin(); it != r["methods"].end(); ++it) {
      const Json& m = it.value();
      std::printf("%-8s %-18s %6.2f %6.2f %7.2f %7.2f %7.3f %7.2f %7.2f %8.1f\n", c.name,
                  it.key().c_str(), m["bad1"].get<double>(), m["bad2"].get<double>(),
                  m["bad1_missing_bad"].get<double>(), m["bad2_missing_bad"].get<double>(),
                  m["density"].get<double>(), m["bad1_filled"].get<double>(),
                  m["bad2_filled"].get<double>(), m["median_ms"].get<double>());
    }
    for (const char* t : {"fast_vs_better_bm", "quality_vs_better_sgbm"})
      for (auto it = r["targets"][t].begin(); it != r["targets"][t].end(); ++it)
        if (!it.value()["met"].get<bool>())
          std::printf("  %s %s: %s %.3f vs %s %.3f NOT MET\n", c.name, t, it.key().c_str(),
                      it.value()["ours"].get<double>(),
                      it.value()["better_peer"].get<std::string>().c_str(),
                      it.value()["peer"].get<double>());
    all = all && r["targets"]["fast_all_met"].get<bool>() &&
          r["targets"]["quality_all_met"].get<bool>();
    js["scenes"][c.name] = r;
  }
  js["all_targets_met"] = all;
  WriteJsonFile((fs::path(out) / "eval_stereo_suite.json").string(), js);
  if (json) std::printf("%s\n", DumpJson(js).c_str());
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------
// Synthetic trinocular scene against its ground-truth depth.

int RunSynthetic(const std::string& scene_path, const std::string& triple_name, int frame,
                 int min_d, int ndisp, int runs, const std::string& out, bool json, bool quiet) {
  const Scene scene = LoadScene(scene_path);
  const Rig rig = scene.MakeRig();
  const Triple* triple = nullptr;
  for (const Triple& t : rig.triples())
    if (t.name == triple_name) triple = &t;
  TP_THROW_UNLESS(triple, scene_path << ": no triple '" << triple_name << "'");
  TP_THROW_UNLESS(frame >= 0 && frame < scene.num_frames,
                  scene_path << ": frame " << frame << " outside 0.." << scene.num_frames - 1);
  const RectifiedTriple rect = RectifyTriple(rig, *triple);
  Renderer renderer(scene);
  renderer.SetTime(scene.TimeOfFrame(frame));
  RenderOptions ro;
  cv::Mat grey[3], gt_depth, gt_mask;
  for (int k = 0; k < 3; ++k) {
    RenderOutput o;
    if (!quiet)
      std::fprintf(stderr, "[tp_eval_stereo] rendering %s frame %d\n", rect.camera_names[k].c_str(),
                   frame);
    renderer.RenderCamera(rect.camera_names[k], frame, ro, &o);
    cv::Mat g;
    cv::cvtColor(o.image, g, cv::COLOR_BGR2GRAY);
    RectifyImage(rect, k, g, &grey[k]);
    if (k == 0) {
      // Ground truth in the rectified reference: depth and object ids by nearest neighbour.
      cv::remap(o.depth, gt_depth, rect.ref_map_x, rect.ref_map_y, cv::INTER_NEAREST,
                cv::BORDER_CONSTANT, 0);
      cv::remap(o.mask, gt_mask, rect.ref_map_x, rect.ref_map_y, cv::INTER_NEAREST,
                cv::BORDER_CONSTANT, 0);
    }
  }
  // Moving objects: those attached to a dynamic frame.
  std::vector<int> dynamic_ids;
  for (const SceneObject& o : scene.objects)
    if (scene.IsDynamic(o.frame)) dynamic_ids.push_back(o.id);
  const RigCamera& ref = rig.camera(rect.cameras[0]);
  const Eigen::Matrix3d cam_from_world = ref.world_from_cam.RotationMatrix().transpose();
  cv::setNumThreads(1);
  struct Entry {
    std::string name;
    std::function<void(cv::Mat*)> run;
  };
  auto opts = [&](StereoMode m, bool third) {
    StereoOptions o = m == StereoMode::kFast ? g_fast : g_quality;
    o.min_disparity = min_d;
    o.num_disparities = ndisp;
    o.mode = m;
    o.use_partner1 = third;
    return o;
  };
  TrinocularMatcher tf(opts(StereoMode::kFast, true)), bf(opts(StereoMode::kFast, false));
  TrinocularMatcher tq(opts(StereoMode::kQuality, true)), bq(opts(StereoMode::kQuality, false));
  cv::Ptr<cv::StereoSGBM> sgbm = MakePeerStereoSgbm(min_d, ndisp);
  cv::Ptr<cv::StereoBM> bm = MakePeerStereoBm(min_d, ndisp, 9);
  const Eigen::Vector2d s1 = rect.shift[1];
  std::vector<Entry> entries = {
      {"ours_fast_trinocular",
       [&](cv::Mat* d) { tf.Compute(grey[0], grey[1], grey[2], s1, {}, d); }},
      {"ours_fast_binocular",
       [&](cv::Mat* d) { bf.Compute(grey[0], grey[1], cv::Mat(), s1, {}, d); }},
      {"ours_quality_trinocular",
       [&](cv::Mat* d) { tq.Compute(grey[0], grey[1], grey[2], s1, {}, d); }},
      {"ours_quality_binocular",
       [&](cv::Mat* d) { bq.Compute(grey[0], grey[1], cv::Mat(), s1, {}, d); }},
      {"opencv_sgbm_binocular",
       [&](cv::Mat* d) {
         cv::Mat d16;
         sgbm->compute(grey[0], grey[1], d16);
         *d = PeerDisparityToFloat(d16, min_d);
       }},
      {"opencv_bm_binocular",
       [&](cv::Mat* d) {
         cv::Mat d16;
         bm->compute(grey[0], grey[1], d16);
         *d = PeerDisparityToFloat(d16, min_d);
       }},
  };
  fs::create_directories(out);
  Json js;
  js["mode"] = "synthetic";
  js["scene"] = scene.name;
  js["triple"] = triple_name;
  js["frame"] = frame;
  js["min_disparity"] = min_d;
  js["num_disparities"] = ndisp;
  js["shift1"] = {s1.x(), s1.y()};
  Json& methods_json = js["methods"];
  methods_json = Json::object();
  for (size_t i = 0; i < entries.size(); ++i) {
    cv::Mat disp;
    entries[i].run(&disp);
    int64_t known = 0, est = 0, good = 0, changed = 0, changed_est = 0, changed_good = 0;
    for (int v = 0; v < disp.rows; ++v)
      for (int u = 0; u < disp.cols; ++u) {
        const float z_true = gt_depth.at<float>(v, u);
        if (!(z_true > 0) || rect.valid[0].at<uint8_t>(v, u) == 0) continue;
        // Only pixels partner 0 can see at all (right of the left strip at the largest disparity).
        const bool is_changed = std::find(dynamic_ids.begin(), dynamic_ids.end(),
                                          gt_mask.at<uint8_t>(v, u)) != dynamic_ids.end();
        ++known;
        changed += is_changed;
        const float d = disp.at<float>(v, u);
        if (d <= 0) continue;
        ++est;
        changed_est += is_changed;
        const double z = (cam_from_world * (rect.WorldPoint(u, v, d) - rect.ref_center)).z();
        const bool ok = std::abs(z - z_true) < 0.01 * z_true;
        good += ok;
        changed_good += ok && is_changed;
      }
    WriteDisparityPng((fs::path(out) / (entries[i].name + ".png")).string(), disp, min_d + ndisp);
    Json& m = methods_json[entries[i].name];
    m["within_1pct"] = 100.0 * good / std::max<int64_t>(known, 1);
    m["within_1pct_of_estimates"] = 100.0 * good / std::max<int64_t>(est, 1);
    m["density"] = static_cast<double>(est) / std::max<int64_t>(known, 1);
    m["changed_completeness"] = static_cast<double>(changed_est) / std::max<int64_t>(changed, 1);
    m["changed_within_1pct"] = 100.0 * changed_good / std::max<int64_t>(changed, 1);
  }
  {
    int64_t c = 0;
    for (int v = 0; v < gt_mask.rows; ++v)
      for (int u = 0; u < gt_mask.cols; ++u)
        c += std::find(dynamic_ids.begin(), dynamic_ids.end(), gt_mask.at<uint8_t>(v, u)) !=
             dynamic_ids.end();
    js["changed_pixels"] = c;
  }
  // Speed: the comparison at 640x480, one thread, same images.
  StereoOptions f64 = opts(StereoMode::kFast, true);
  f64.num_disparities = 64;
  StereoOptions q64 = opts(StereoMode::kQuality, true);
  q64.num_disparities = 64;
  TrinocularMatcher mf(f64), mq(q64);
  cv::Ptr<cv::StereoBM> bm128 = MakePeerStereoBm(min_d, 128, 9);
  cv::Ptr<cv::StereoSGBM> sgbm64 = MakePeerStereoSgbm(min_d, 64);
  cv::Mat d, d16;
  if (!quiet) std::fprintf(stderr, "[tp_eval_stereo] timing %d runs per method\n", runs);
  const double t_fast = TimeRuns(runs, [&] { mf.Compute(grey[0], grey[1], grey[2], s1, {}, &d); });
  const double t_bm = TimeRuns(runs, [&] { bm128->compute(grey[0], grey[1], d16); });
  const double t_quality =
      TimeRuns(runs, [&] { mq.Compute(grey[0], grey[1], grey[2], s1, {}, &d); });
  const double t_sgbm = TimeRuns(runs, [&] { sgbm64->compute(grey[0], grey[1], d16); });
  const double t_fast_bino =
      TimeRuns(runs, [&] { mf.Compute(grey[0], grey[1], cv::Mat(), s1, {}, &d); });
  Json& speed = js["speed"];
  speed["size"] = {grey[0].cols, grey[0].rows};
  speed["threads"] = 1;
  speed["runs"] = runs;
  speed["ours_fast_trinocular_64_ms"] = t_fast;
  speed["ours_fast_binocular_64_ms"] = t_fast_bino;
  speed["opencv_bm_128_ms"] = t_bm;
  speed["fast_vs_bm_ratio"] = t_fast / t_bm;
  speed["ours_quality_trinocular_64_ms"] = t_quality;
  speed["opencv_sgbm_64_ms"] = t_sgbm;
  speed["quality_vs_sgbm_ratio"] = t_quality / t_sgbm;
  speed["matcher_buffer_mb"] = mq.buffer_bytes() / 1048576.0;
  WriteJsonFile((fs::path(out) / "eval_stereo_synthetic.json").string(), js);
  if (json) std::printf("%s\n", DumpJson(js).c_str());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_eval_stereo",
                 "Evaluates our trinocular matcher against OpenCV StereoBM/SGBM (see the header of "
                 "tp_eval_stereo.cc).");
  std::string left, right, third, shift = "0,-1", gt, mask, only, scene, suite, triple = "t0",
                                  out = "out/eval_stereo";
  double gt_scale = 1;
  int ndisp = 64, min_d = 40, frame = 8, runs = 5;
  bool json = false, quiet = false;
  g_fast = StereoOptions::Defaults(StereoMode::kFast);
  g_quality = StereoOptions::Defaults(StereoMode::kQuality);
  double min_texture = -1;
  args.AddInt("--window", &g_fast.window, "N", "fast mode: window (odd)");
  args.AddDouble("--min-score", &g_fast.min_score, "S", "fast mode: minimum mean NCC");
  args.AddDouble("--uniqueness", &g_fast.uniqueness, "U",
                 "fast mode: best minus second-best score");
  args.AddDouble("--min-texture", &min_texture, "G",
                 "both modes: minimum window std dev (grey levels); default per mode");
  args.AddInt("--texture-window", &g_quality.texture_window, "N",
              "quality mode: window of the texture test");
  args.AddInt("--fast-texture-window", &g_fast.texture_window, "N",
              "fast mode: window of the texture test (0 = the matching window)");
  args.AddDouble("--fast-noise-factor", &g_fast.texture_noise_factor, "K",
                 "fast mode: reject texture under K x noise sigma");
  args.AddDouble("--noise-factor", &g_quality.texture_noise_factor, "K",
                 "quality mode: reject texture under K x noise sigma");
  args.AddInt("--quality-window", &g_quality.window, "N", "quality mode: cost window (odd)");
  args.AddInt("--fill-gap", &g_fast.fill_gap, "N", "fast mode: longest gap filled (0 off)");
  args.AddDouble("--fill-range", &g_fast.fill_range, "D",
                 "fast mode: gap ends within D px are interpolated, else the lower one");
  args.AddInt("--quality-fill-gap", &g_quality.fill_gap, "N",
              "quality mode: longest gap filled (0 off)");
  args.AddDouble("--quality-fill-range", &g_quality.fill_range, "D",
                 "quality mode: gap ends within D px are interpolated, else the lower one");
  args.AddInt("--speckle", &g_fast.speckle_size, "N", "fast mode: speckle size (0 off)");
  args.AddInt("--quality-speckle", &g_quality.speckle_size, "N",
              "quality mode: speckle size (0 off)");
  args.AddInt("--lr-diff", &g_fast.max_lr_diff, "N", "fast mode: consistency tolerance (<0 off)");
  args.AddInt("--quality-lr-diff", &g_quality.max_lr_diff, "N",
              "quality mode: consistency tolerance (<0 off)");
  args.AddDouble("--p1", &g_quality.sgm_p1, "P",
                 "quality mode: SGM small-jump penalty (cost units)");
  args.AddDouble("--p2", &g_quality.sgm_p2, "P",
                 "quality mode: SGM large-jump penalty (cost units)");
  args.AddDouble("--quality-uniqueness", &g_quality.uniqueness, "U",
                 "quality mode: relative uniqueness margin");
  args.AddInt("--edge-grey", &g_quality.sgm_edge_grey, "T",
              "quality mode: intensity-adaptive P2 scale (0 off)");
  args.AddInt("--paths", &g_quality.sgm_paths, "N", "quality mode: SGM paths (4 or 8)");
  args.AddString("--left", &left, "PNG", "pair mode: rectified left (reference) image");
  args.AddString("--right", &right, "PNG",
                 "pair mode: rectified right image (x_right = x_left - d)");
  args.AddString("--third", &third, "PNG",
                 "pair mode: optional third view, rectified to the left's frame");
  args.AddString("--shift", &shift, "SX,SY",
                 "pair mode: the third view's pixel offset per unit disparity");
  args.AddString("--gt", &gt, "PNG",
                 "pair mode: ground-truth disparity of the left view (grey / scale, 0 unknown)");
  args.AddDouble("--gt-scale", &gt_scale, "S", "pair mode: grey levels per pixel of disparity");
  args.AddInt("--ndisp", &ndisp, "N",
              "number of disparities (rounded up to a multiple of 16 in pair mode)");
  args.AddString("--mask", &mask, "PNG", "pair mode: evaluate only pixels of value 255");
  args.AddString("--suite", &suite, "DIR",
                 "suite mode: Tsukuba, Venus (tuning) and Aloe (validation) under this datasets "
                 "folder, every measure and target");
  args.AddString("--scene", &scene, "YAML",
                 "synthetic mode: a scene file (datasets/synthetic/scenes)");
  args.AddString("--triple", &triple, "NAME", "synthetic mode: the triple to evaluate");
  args.AddInt("--frame", &frame, "N", "synthetic mode: the frame to render");
  args.AddInt("--min-disparity", &min_d, "D", "synthetic mode: smallest disparity searched");
  args.AddInt("--runs", &runs, "N", "timed runs per method (the median is reported)");
  args.AddString("--out", &out, "DIR", "output folder (JSON and disparity PNGs)");
  args.AddString("--methods", &only, "LIST",
                 "pair/suite mode: comma-separated subset of ours_fast,ours_quality,opencv_bm,"
                 "opencv_bm_checked,opencv_sgbm,opencv_sgbm_hh");
  args.AddFlag("--json", &json, "print the summary JSON on stdout");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (min_texture >= 0) g_fast.min_texture = g_quality.min_texture = min_texture;
  const bool pair = !left.empty() || !right.empty() || !gt.empty();
  if (!suite.empty() && (pair || !scene.empty())) {
    std::fprintf(stderr, "tp_eval_stereo: --suite runs alone (no --left/--right/--gt/--scene)\n");
    return kExitUsage;
  }
  if (suite.empty() &&
      (pair == !scene.empty() || (pair && (left.empty() || right.empty() || gt.empty())))) {
    std::fprintf(stderr,
                 "tp_eval_stereo: give either --left --right --gt (pair mode) or --scene "
                 "(synthetic mode)\n%s",
                 args.Usage().c_str());
    return kExitUsage;
  }
  if (runs < 1 || ndisp < 2) {
    std::fprintf(stderr, "tp_eval_stereo: --runs must be >= 1 and --ndisp >= 2\n");
    return kExitUsage;
  }
  return RunWithExitCodes("tp_eval_stereo", [&]() -> int {
    if (!suite.empty()) return RunSuite(suite, runs, out, json, only);
    if (pair) {
      const Json js =
          RunPair(left, right, third, shift, gt, gt_scale, ndisp, mask, runs, out, only);
      if (json) std::printf("%s\n", DumpJson(js).c_str());
      return kExitOk;
    }
    return RunSynthetic(scene, triple, frame, min_d, ndisp, runs, out, json, quiet);
  });
}
