#include "datasets/middlebury.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <vector>

#include "core/check.h"
#include "core/yaml.h"

namespace tp {
namespace {

namespace fs = std::filesystem;

std::string JoinPath(const std::string& a, const std::string& b) {
  return (fs::path(a) / b).string();
}

cv::Mat ReadImage(const std::string& path, int flags, const char* what) {
  TP_THROW_UNLESS(fs::exists(path), path << ": " << what << " not found");
  cv::Mat m;
  try {
    m = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    TP_THROW(path << ": cannot decode " << what << ": " << e.err);
  }
  TP_THROW_UNLESS(!m.empty(), path << ": cannot decode " << what);
  return m;
}

void CheckSameSize(const cv::Mat& m, const cv::Mat& ref, const std::string& path,
                   const std::string& ref_path) {
  TP_THROW_UNLESS(m.size() == ref.size(), path << ": is " << m.cols << "x" << m.rows << ", but "
                                               << ref_path << " is " << ref.cols << "x"
                                               << ref.rows);
}

// info.txt of the LocalExpStereo copy: line 1 = disparity scale, line 2 = search bound.
void ReadInfoTxt(const std::string& path, double* scale, int* bound) {
  std::istringstream in(ReadTextFile(path));
  std::string line1, line2;
  std::getline(in, line1);
  std::getline(in, line2);
  std::istringstream s1(line1), s2(line2);
  TP_THROW_UNLESS(
      static_cast<bool>(s1 >> *scale) && std::isfinite(*scale) && *scale > 0,
      path << ":1: expected the disparity scale (a positive number), got '" << line1 << "'");
  TP_THROW_UNLESS(static_cast<bool>(s2 >> *bound) && *bound > 0,
                  path << ":2: expected the disparity search bound (a positive integer), got '"
                       << line2 << "'");
}

struct Layout {
  std::string name, left, right, gt, info;  // info empty: scale 1
};

bool EndsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

Layout FindLayout(const std::string& folder) {
  Layout l;
  if (fs::exists(JoinPath(folder, "imL.png"))) {  // 2001, LocalExpStereo copy
    l.name = fs::path(folder).lexically_normal().filename().string();
    if (l.name.empty())
      l.name = fs::path(folder).lexically_normal().parent_path().filename().string();
    l.left = JoinPath(folder, "imL.png");
    l.right = JoinPath(folder, "imR.png");
    l.gt = JoinPath(folder, "groundtruth.png");
    l.info = JoinPath(folder, "info.txt");
    return l;
  }
  // OpenCV samples copy: <name>L.jpg (or .png), <name>R.<same>, <name>GT.png.
  std::vector<std::string> candidates;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string f = entry.path().filename().string();
    for (const char* ext : {"L.jpg", "L.png"})
      if (EndsWith(f, ext) && f.size() > 5 && !EndsWith(f, "GT.png")) candidates.push_back(f);
  }
  TP_THROW_UNLESS(
      candidates.size() == 1,
      folder << ": not a Middlebury two-view folder: expected imL.png, imR.png, groundtruth.png, "
                "info.txt "
                "or <name>L.jpg, <name>R.jpg, <name>GT.png ("
             << (candidates.empty() ? "found no left image" : "found several left images") << ")");
  const std::string& f = candidates.front();
  l.name = f.substr(0, f.size() - 5);
  l.left = JoinPath(folder, f);
  l.right = JoinPath(folder, l.name + "R" + f.substr(f.size() - 4));
  l.gt = JoinPath(folder, l.name + "GT.png");
  return l;
}

}  // namespace

double MiddleburyPair::MinDisparity() const {
  double m = std::numeric_limits<double>::infinity();
  for (int r = 0; r < gt_disparity.rows; ++r)
    for (int c = 0; c < gt_disparity.cols; ++c) {
      const float d = gt_disparity.at<float>(r, c);
      if (!std::isnan(d) && d < m) m = d;
    }
  return std::isinf(m) ? std::numeric_limits<double>::quiet_NaN() : m;
}

double MiddleburyPair::MaxDisparity() const {
  double m = -std::numeric_limits<double>::infinity();
  for (int r = 0; r < gt_disparity.rows; ++r)
    for (int c = 0; c < gt_disparity.cols; ++c) {
      const float d = gt_disparity.at<float>(r, c);
      if (!std::isnan(d) && d > m) m = d;
    }
  return std::isinf(m) ? std::numeric_limits<double>::quiet_NaN() : m;
}

void MiddleburyOptions::Check() const {
  TP_THROW_UNLESS(
      std::isfinite(focal_px) && focal_px >= 0,
      "MiddleburyOptions.focal_px = " << focal_px << ": must be >= 0 (0 = image width)");
  TP_THROW_UNLESS(std::isfinite(baseline_m) && baseline_m > 0,
                  "MiddleburyOptions.baseline_m = " << baseline_m << ": must be > 0");
}

MiddleburyPair ImportMiddleburyTwoView(const std::string& folder,
                                       const MiddleburyOptions& options) {
  options.Check();
  TP_THROW_UNLESS(fs::is_directory(folder), folder << ": Middlebury folder not found");
  const Layout layout = FindLayout(folder);

  MiddleburyPair pair;
  pair.name = layout.name;
  if (!layout.info.empty()) ReadInfoTxt(layout.info, &pair.disparity_scale, &pair.search_bound);

  const cv::Mat left = ReadImage(layout.left, cv::IMREAD_COLOR, "left image");
  const cv::Mat right = ReadImage(layout.right, cv::IMREAD_COLOR, "right image");
  CheckSameSize(right, left, layout.right, layout.left);
  // IMREAD_GRAYSCALE expands a palette PNG (Tsukuba) to its gray levels instead of raw indices.
  const cv::Mat gt8 = ReadImage(layout.gt, cv::IMREAD_GRAYSCALE, "ground-truth disparity");
  CheckSameSize(gt8, left, layout.gt, layout.left);
  TP_THROW_UNLESS(gt8.type() == CV_8UC1, layout.gt << ": expected 8-bit gray disparity");

  pair.gt_disparity.create(gt8.size(), CV_32FC1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int r = 0; r < gt8.rows; ++r)
    for (int c = 0; c < gt8.cols; ++c) {
      const uint8_t g = gt8.at<uint8_t>(r, c);
      pair.gt_disparity.at<float>(r, c) =
          g == 0 ? nan : static_cast<float>(g / pair.disparity_scale);
    }

  if (!layout.info.empty()) {
    for (auto [file, mask] : {std::pair<const char*, cv::Mat*>{"nonocc.png", &pair.nonocc_mask},
                              std::pair<const char*, cv::Mat*>{"all.png", &pair.all_mask}}) {
      const std::string path = JoinPath(folder, file);
      if (!fs::exists(path)) continue;
      *mask = ReadImage(path, cv::IMREAD_GRAYSCALE, "evaluation mask");
      CheckSameSize(*mask, left, path, layout.left);
    }
  }

  const int w = left.cols, h = left.rows;
  const double f = options.focal_px > 0 ? options.focal_px : static_cast<double>(w);
  const double cx = (w - 1) / 2.0, cy = (h - 1) / 2.0;
  pair.rig = Rig(pair.name);
  RigCamera lc{"left", PinholeCamera(w, h, f, f, cx, cy, {}, folder + ": left camera"),
               Rigid3d::Identity()};
  RigCamera rc{"right", PinholeCamera(w, h, f, f, cx, cy, {}, folder + ": right camera"),
               Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(options.baseline_m, 0, 0))};
  const CameraId left_id = pair.rig.AddCamera(lc);
  const CameraId right_id = pair.rig.AddCamera(rc);

  // Left depth from the GT: z = f * B / d; 0 where the disparity is unknown.
  cv::Mat depth(gt8.size(), CV_32FC1);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const float d = pair.gt_disparity.at<float>(r, c);
      depth.at<float>(r, c) = std::isnan(d) ? 0.f : static_cast<float>(f * options.baseline_m / d);
    }

  pair.views.index = 0;
  pair.views.timestamp_s = 0;
  Frame lf;
  lf.camera = left_id;
  lf.camera_name = "left";
  lf.frame_index = 0;
  lf.image = left;
  lf.depth = depth;
  Frame rf;
  rf.camera = right_id;
  rf.camera_name = "right";
  rf.frame_index = 0;
  rf.image = right;
  pair.views.frames = {lf, rf};
  return pair;
}

}  // namespace tp
