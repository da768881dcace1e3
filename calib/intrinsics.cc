#include "calib/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.h"

namespace tp {
namespace {

std::vector<cv::Point3f> BoardPoints(const ChessboardOptions& o) {
  std::vector<cv::Point3f> p;
  for (int r = 0; r < o.inner_corners.height; ++r)
    for (int c = 0; c < o.inner_corners.width; ++c)
      p.emplace_back(static_cast<float>(c * o.square_m), static_cast<float>(r * o.square_m), 0.f);
  return p;
}

cv::Mat LoadGray(const std::string& path) {
  TP_THROW_UNLESS(std::filesystem::exists(path), path << ": image not found");
  cv::Mat g = cv::imread(path, cv::IMREAD_GRAYSCALE);
  TP_THROW_UNLESS(!g.empty(), path << ": cannot decode image");
  return g;
}

Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Re(i, j) = R.at<double>(i, j);
  return Rigid3d(Re, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

}  // namespace

void ChessboardOptions::Check() const {
  TP_THROW_UNLESS(inner_corners.width >= 2 && inner_corners.height >= 2,
                  "ChessboardOptions.inner_corners = " << inner_corners.width << "x"
                                                       << inner_corners.height
                                                       << ": inner corners must be at least 2x2");
  TP_THROW_UNLESS(std::isfinite(square_m) && square_m > 0,
                  "ChessboardOptions.square_m = " << square_m << ": square size must be > 0");
  TP_THROW_UNLESS(std::isfinite(max_view_rms_px) && max_view_rms_px >= 0,
                  "ChessboardOptions.max_view_rms_px = " << max_view_rms_px << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(outlier_factor) && outlier_factor >= 0,
                  "ChessboardOptions.outlier_factor = " << outlier_factor << ": must be >= 0");
  TP_THROW_UNLESS(min_views >= 3,
                  "ChessboardOptions.min_views = " << min_views << ": must be >= 3");
}

bool FindChessboard(const std::string& image, const ChessboardOptions& options,
                    std::vector<cv::Point2f>* corners, cv::Size* image_size) {
  const cv::Mat g = LoadGray(image);
  *image_size = g.size();
  const bool found =
      cv::findChessboardCorners(g, options.inner_corners, *corners,
                                cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!found) return false;
  cv::cornerSubPix(g, *corners, cv::Size(11, 11), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4));
  return true;
}

IntrinsicsResult CalibrateIntrinsics(const std::vector<std::string>& images,
                                     const ChessboardOptions& options,
                                     const std::string& camera_name) {
  options.Check();
  TP_THROW_UNLESS(!images.empty(), camera_name << ": no images given");
  IntrinsicsResult result;
  cv::Size size;
  for (const std::string& path : images) {
    ChessboardView v;
    v.image = path;
    cv::Size s;
    v.board_found = FindChessboard(path, options, &v.corners, &s);
    if (size.area() == 0) size = s;
    TP_THROW_UNLESS(s == size, path << ": image is " << s.width << "x" << s.height << " but "
                                    << images.front() << " is " << size.width << "x" << size.height
                                    << " (one camera per calibration)");
    if (!v.board_found) v.rejected_reason = "board not found";
    result.views.push_back(v);
  }
  std::vector<int> active;
  for (size_t i = 0; i < result.views.size(); ++i)
    if (result.views[i].board_found) active.push_back(static_cast<int>(i));
  if (active.empty()) {
    std::string names;
    for (const std::string& p : images) names += (names.empty() ? "" : ", ") + p;
    TP_THROW(camera_name << ": no " << options.inner_corners.width << "x"
                         << options.inner_corners.height
                         << " chessboard found in any image: " << names);
  }
  TP_THROW_UNLESS(static_cast<int>(active.size()) >= options.min_views,
                  camera_name << ": the board was found in only " << active.size()
                              << " images, need " << options.min_views);
  const std::vector<cv::Point3f> board = BoardPoints(options);
  int flags = 0;
  if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  cv::Mat K, D, std_intr, std_extr, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  for (int round = 0; round < 10; ++round) {
    std::vector<std::vector<cv::Point3f>> obj(active.size(), board);
    std::vector<std::vector<cv::Point2f>> img;
    img.reserve(active.size());
    for (int i : active) img.push_back(result.views[i].corners);
    K = cv::Mat::eye(3, 3, CV_64F);
    D = cv::Mat::zeros(1, 5, CV_64F);
    result.rms_px = cv::calibrateCamera(
        obj, img, size, K, D, rvecs, tvecs, std_intr, std_extr, per_view, flags,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
    std::vector<double> errs;
    for (size_t k = 0; k < active.size(); ++k)
      errs.push_back(per_view.at<double>(static_cast<int>(k)));
    std::vector<double> sorted = errs;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double limit = std::max(options.max_view_rms_px, options.outlier_factor * median);
    const int worst = static_cast<int>(std::max_element(errs.begin(), errs.end()) - errs.begin());
    for (size_t k = 0; k < active.size(); ++k) {
      ChessboardView& v = result.views[active[k]];
      v.rms_px = errs[k];
      v.used = true;
      v.rejected_reason.clear();
      v.cam_from_board = FromRvecTvec(rvecs[k], tvecs[k]);
    }
    // Drop the single worst view above the limit, then recalibrate.
    if (errs[worst] <= limit || static_cast<int>(active.size()) - 1 < options.min_views) break;
    ChessboardView& bad = result.views[active[worst]];
    bad.used = false;
    bad.rejected_reason = "reprojection RMS " + std::to_string(errs[worst]) + " px above " +
                          std::to_string(limit) + " px";
    active.erase(active.begin() + worst);
  }
  const Distortion d{D.at<double>(0), D.at<double>(1), D.at<double>(2), D.at<double>(3),
                     D.at<double>(4)};
  result.camera = PinholeCamera(size.width, size.height, K.at<double>(0, 0), K.at<double>(1, 1),
                                K.at<double>(0, 2), K.at<double>(1, 2), d, camera_name);
  result.views_used = static_cast<int>(active.size());
  for (int i = 0; i < std::min(9, std_intr.rows); ++i)
    result.std_dev.push_back(std_intr.at<double>(i));
  return result;
}

StereoResult CalibrateStereo(const std::vector<std::string>& left_images,
                             const std::vector<std::string>& right_images,
                             const PinholeCamera& left, const PinholeCamera& right,
                             const ChessboardOptions& options) {
  options.Check();
  TP_THROW_UNLESS(left_images.size() == right_images.size(),
                  "stereo: " << left_images.size() << " left images but " << right_images.size()
                             << " right images");
  const std::vector<cv::Point3f> board = BoardPoints(options);
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> pl, pr;
  for (size_t i = 0; i < left_images.size(); ++i) {
    std::vector<cv::Point2f> a, b;
    cv::Size sa, sb;
    const bool fa = FindChessboard(left_images[i], options, &a, &sa);
    const bool fb = FindChessboard(right_images[i], options, &b, &sb);
    TP_THROW_UNLESS(sa == cv::Size(left.width(), left.height()),
                    left_images[i] << ": image is " << sa.width << "x" << sa.height
                                   << ", the left camera is " << left.width() << "x"
                                   << left.height());
    TP_THROW_UNLESS(sb == cv::Size(right.width(), right.height()),
                    right_images[i] << ": image is " << sb.width << "x" << sb.height
                                    << ", the right camera is " << right.width() << "x"
                                    << right.height());
    if (!fa || !fb) continue;
    // The detector may number a rectangular board from either end (a 180 degree ambiguity) in the
    // two images of a pair; for cameras side by side, matching corners lie on nearly the same row.
    double dy = 0, dy_reversed = 0;
    for (size_t k = 0; k < a.size(); ++k) {
      dy += std::fabs(a[k].y - b[k].y);
      dy_reversed += std::fabs(a[k].y - b[b.size() - 1 - k].y);
    }
    if (dy_reversed < dy) std::reverse(b.begin(), b.end());
    obj.push_back(board);
    pl.push_back(a);
    pr.push_back(b);
  }
  TP_THROW_UNLESS(obj.size() >= 3, "stereo: the board was found in both images of only "
                                       << obj.size() << " pairs (need 3), first pair "
                                       << left_images.front() << " / " << right_images.front());
  // (cv::Mat(...) around the comma initialiser: returning the initialiser itself would dangle.)
  auto K = [](const PinholeCamera& c) {
    return cv::Mat((cv::Mat_<double>(3, 3) << c.fx(), 0, c.cx(), 0, c.fy(), c.cy(), 0, 0, 1));
  };
  auto D = [](const PinholeCamera& c) {
    const auto d = c.distortion();
    return cv::Mat((cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3));
  };
  cv::Mat K1 = K(left), D1 = D(left), K2 = K(right), D2 = D(right), R, T, E, F;
  const cv::Size size(left.width(), left.height());
  StereoResult out;
  out.rms_px = cv::stereoCalibrate(
      obj, pl, pr, K1, D1, K2, D2, size, R, T, E, F, cv::CALIB_FIX_INTRINSIC,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  out.pairs_used = static_cast<int>(obj.size());
  out.right_from_left = FromRvecTvec(
      [&] {
        cv::Mat rv;
        cv::Rodrigues(R, rv);
        return rv;
      }(),
      T);
  // Epipolar check after rectification: matched corners share a row.
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K1, D1, K2, D2, size, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0);
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < pl.size(); ++i) {
    std::vector<cv::Point2f> ul, ur;
    cv::undistortPoints(pl[i], ul, K1, D1, R1, P1);
    cv::undistortPoints(pr[i], ur, K2, D2, R2, P2);
    for (size_t k = 0; k < ul.size(); ++k) {
      sum += (ul[k].y - ur[k].y) * (ul[k].y - ur[k].y);
      ++n;
    }
  }
  out.rectified_epipolar_rms_px = n ? std::sqrt(sum / n) : 0;
  return out;
}

}  // namespace tp
