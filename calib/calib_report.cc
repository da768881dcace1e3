#include "calib/calib_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/check.h"
#include "core/stats.h"

namespace tp {
namespace {

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat o;
  cv::eigen2cv(m, o);
  return o;
}

cv::Mat DistortionMat(const PinholeCamera& c) {
  const auto d = c.distortion().ToArray();
  return (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
}

cv::Mat Grey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat g;
  cv::cvtColor(image, g, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

Json StatsJson(const RobustStats& s) {
  Json j;
  j["count"] = s.count;
  j["median"] = s.median;
  j["p90"] = s.p90;
  j["mean"] = s.mean;
  j["max"] = s.max;
  j["within_2px"] = s.within_2px;
  return j;
}

std::string StatsText(const RobustStats& s) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "n %6d  median %7.3f  p90 %7.3f  mean %7.3f px  <=2px %5.1f%%",
                s.count, s.median, s.p90, s.mean, 100 * s.within_2px);
  return buf;
}

void CheckSize(const RigCamera& c, const cv::Mat& image, const char* what) {
  TP_THROW_UNLESS(image.cols == c.camera.width() && image.rows == c.camera.height(),
                  "camera " << c.name << ": " << what << " is " << image.cols << "x" << image.rows
                            << ", the rig says " << c.camera.width() << "x" << c.camera.height());
}

}  // namespace

RobustStats ComputeRobustStats(std::vector<double> v) {
  RobustStats s;
  s.count = static_cast<int>(v.size());
  if (v.empty()) return s;
  for (double& x : v) x = std::abs(x);
  s.median = Percentile(v, 0.5);
  s.p90 = Percentile(v, 0.9);
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / v.size();
  s.max = v.back();
  s.within_2px =
      static_cast<double>(std::upper_bound(v.begin(), v.end(), 2.0) - v.begin()) / v.size();
  return s;
}

void CalibReportOptions::Check() const {
  TP_THROW_UNLESS(max_features >= 0, "CalibReportOptions.max_features = "
                                         << max_features << ": must be >= 0 (0 = all)");
  TP_THROW_UNLESS(std::isfinite(ratio) && ratio > 0,
                  "CalibReportOptions.ratio = " << ratio << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(gate_px) && gate_px >= 0,
                  "CalibReportOptions.gate_px = " << gate_px << ": must be >= 0");
}

void MeasurePair(const Rig& rig, CameraId reference, CameraId partner,
                 const cv::Mat& reference_image, const cv::Mat& partner_image,
                 const CalibReportOptions& options, PairReport* pair) {
  options.Check();
  const RigCamera& a = rig.camera(reference);
  const RigCamera& b = rig.camera(partner);
  CheckSize(a, reference_image, "image");
  CheckSize(b, partner_image, "image");

  // Features and ratio-test matches.
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(options.max_features);
  std::vector<cv::KeyPoint> ka, kb;
  cv::Mat da, db;
  sift->detectAndCompute(Grey(reference_image), cv::noArray(), ka, da);
  sift->detectAndCompute(Grey(partner_image), cv::noArray(), kb, db);
  if (ka.size() < 2 || kb.size() < 2) return;
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(da, db, knn, 2);
  // Mutual best matches only (the reverse nearest neighbour of the partner's feature).
  std::vector<cv::DMatch> back;
  matcher.match(db, da, back);
  std::vector<cv::Point2f> pa, pb;
  for (const auto& m : knn) {
    if (m.size() < 2 || m[0].distance >= options.ratio * m[1].distance) continue;
    if (back[m[0].trainIdx].trainIdx != m[0].queryIdx) continue;
    pa.push_back(ka[m[0].queryIdx].pt);
    pb.push_back(kb[m[0].trainIdx].pt);
  }
  if (pa.empty()) return;
  pair->matches += static_cast<int>(pa.size());

  // Relative pose and intrinsics from the rig.
  const Rigid3d b_from_a = b.cam_from_world() * a.world_from_cam;
  const cv::Mat Ka = ToCv(a.camera.K()), Kb = ToCv(b.camera.K());
  const cv::Mat Da = DistortionMat(a.camera), Db = DistortionMat(b.camera);
  const cv::Mat R = ToCv(b_from_a.RotationMatrix());
  const cv::Mat T = (cv::Mat_<double>(3, 1) << b_from_a.translation.x(), b_from_a.translation.y(),
                     b_from_a.translation.z());

  // Rectified residual across the baseline.
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(Ka, Da, Kb, Db, cv::Size(a.camera.width(), a.camera.height()), R, T, R1, R2, P1,
                    P2, Q, cv::CALIB_ZERO_DISPARITY, -1);
  pair->vertical = std::abs(P2.at<double>(1, 3)) > std::abs(P2.at<double>(0, 3));
  std::vector<cv::Point2f> ra, rb;
  cv::undistortPoints(pa, ra, Ka, Da, R1, P1);
  cv::undistortPoints(pb, rb, Kb, Db, R2, P2);
  for (size_t i = 0; i < ra.size(); ++i)
    pair->rectified_values.push_back(pair->vertical ? ra[i].x - rb[i].x : ra[i].y - rb[i].y);

  // Sampson distance on undistorted pixels.
  std::vector<cv::Point2f> ua, ub;
  cv::undistortPoints(pa, ua, Ka, Da, cv::noArray(), Ka);
  cv::undistortPoints(pb, ub, Kb, Db, cv::noArray(), Kb);
  const Eigen::Vector3d t = b_from_a.translation;
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d F =
      b.camera.K().inverse().transpose() * tx * b_from_a.RotationMatrix() * a.camera.K().inverse();
  for (size_t i = 0; i < ua.size(); ++i) {
    const Eigen::Vector3d x1(ua[i].x, ua[i].y, 1), x2(ub[i].x, ub[i].y, 1);
    const Eigen::Vector3d Fx1 = F * x1, Ftx2 = F.transpose() * x2;
    const double e = x2.dot(Fx1);
    const double den =
        Fx1.x() * Fx1.x() + Fx1.y() * Fx1.y() + Ftx2.x() * Ftx2.x() + Ftx2.y() * Ftx2.y();
    if (den > 0) pair->sampson_values.push_back(std::abs(e) / std::sqrt(den));
  }
}

CalibrationReport BuildCalibrationReport(const Rig& rig, const std::vector<ReportFrame>& frames,
                                         const Rig* reference_rig,
                                         const CalibReportOptions& options) {
  options.Check();
  CalibrationReport report;
  report.rig_name = rig.name();
  report.frames = static_cast<int>(frames.size());
  for (const Triple& t : rig.triples()) {
    for (const CameraId p : t.partners) {
      PairReport pr;
      pr.triple = t.name;
      pr.reference = rig.camera(t.reference).name;
      pr.partner = rig.camera(p).name;
      for (const ReportFrame& f : frames) {
        const auto ia = f.images.find(pr.reference), ib = f.images.find(pr.partner);
        if (ia == f.images.end() || ib == f.images.end()) continue;
        MeasurePair(rig, t.reference, p, ia->second, ib->second, options, &pr);
      }
      pr.rectified_px = ComputeRobustStats(pr.rectified_values);
      pr.sampson_px = ComputeRobustStats(pr.sampson_values);
      std::vector<double> gated;
      for (double v : pr.rectified_values)
        if (std::abs(v) <= options.gate_px) gated.push_back(v);
      pr.rectified_gated_px = ComputeRobustStats(gated);
      report.pairs.push_back(std::move(pr));
    }
  }

  std::vector<std::vector<double>> reproj(rig.num_cameras());
  std::vector<bool> has_reproj(rig.num_cameras(), false);
  if (reference_rig) {
    const int stride = std::max(1, options.depth_stride);
    for (const ReportFrame& f : frames) {
      for (const auto& [src_name, depth] : f.depths) {
        const auto src = rig.TryFindCamera(src_name);
        const auto src_ref = reference_rig->TryFindCamera(src_name);
        if (!src || !src_ref || depth.empty()) continue;
        const RigCamera& s = rig.camera(*src);
        const RigCamera& sr = reference_rig->camera(*src_ref);
        CheckSize(sr, depth, "depth");
        TP_THROW_UNLESS(depth.type() == CV_32FC1,
                        "camera " << src_name << ": depth is not CV_32FC1");
        for (int j = 0; j < rig.num_cameras(); ++j) {
          if (j == src->value) continue;
          const RigCamera& d = rig.cameras()[j];
          const auto dst_ref = reference_rig->TryFindCamera(d.name);
          if (!dst_ref) continue;
          const RigCamera& dr = reference_rig->camera(*dst_ref);
          has_reproj[j] = true;
          const Rigid3d d_from_s = d.cam_from_world() * s.world_from_cam;
          const Rigid3d dr_from_sr = dr.cam_from_world() * sr.world_from_cam;
          for (int y = stride / 2; y < depth.rows; y += stride) {
            for (int x = stride / 2; x < depth.cols; x += stride) {
              const float z = depth.at<float>(y, x);
              if (!(z > 0) || !std::isfinite(z)) continue;
              const Eigen::Vector2d px(x, y);
              Eigen::Vector2d u_true, u_rep;
              if (!dr.camera.ProjectChecked(dr_from_sr * sr.camera.UnprojectDepth(px, z), &u_true,
                                            1e-3))
                continue;
              if (!dr.camera.InImage(u_true)) continue;
              if (!d.camera.ProjectChecked(d_from_s * s.camera.UnprojectDepth(px, z), &u_rep, 1e-3))
                continue;
              reproj[j].push_back((u_rep - u_true).norm());
            }
          }
        }
      }
    }
  }

  for (int c = 0; c < rig.num_cameras(); ++c) {
    CameraReport cr;
    cr.camera = rig.cameras()[c].name;
    std::vector<double> samp, rect;
    for (const PairReport& p : report.pairs) {
      if (p.reference != cr.camera && p.partner != cr.camera) continue;
      samp.insert(samp.end(), p.sampson_values.begin(), p.sampson_values.end());
      rect.insert(rect.end(), p.rectified_values.begin(), p.rectified_values.end());
    }
    cr.sampson_px = ComputeRobustStats(samp);
    cr.rectified_px = ComputeRobustStats(rect);
    cr.has_reprojection = has_reproj[c];
    if (cr.has_reprojection) {
      cr.reprojection_px = ComputeRobustStats(reproj[c]);
      report.has_reprojection = true;
    }
    report.cameras.push_back(std::move(cr));
  }
  return report;
}

std::string CalibrationReportToText(const CalibrationReport& r) {
  std::ostringstream o;
  o << "calibration report: rig " << r.rig_name << ", " << r.frames << " frame(s)\n\n"
    << "pairs (SIFT ratio-test matches, no RANSAC; robust statistics):\n";
  char buf[256];
  for (const PairReport& p : r.pairs) {
    std::snprintf(buf, sizeof buf, "  %-4s %-6s-%-6s %-10s rectified %s\n", p.triple.c_str(),
                  p.reference.c_str(), p.partner.c_str(), p.vertical ? "(vertical)" : "(horiz.)",
                  StatsText(p.rectified_px).c_str());
    o << buf;
    std::snprintf(buf, sizeof buf, "  %-4s %-13s %-10s gated     %s\n", "", "", "",
                  StatsText(p.rectified_gated_px).c_str());
    o << buf;
    std::snprintf(buf, sizeof buf, "  %-4s %-13s %-10s sampson   %s\n", "", "", "",
                  StatsText(p.sampson_px).c_str());
    o << buf;
  }
  o << "\ncameras (pooled over the pairs that involve each camera):\n";
  for (const CameraReport& c : r.cameras) {
    std::snprintf(buf, sizeof buf, "  %-6s rectified    %s\n", c.camera.c_str(),
                  StatsText(c.rectified_px).c_str());
    o << buf;
    std::snprintf(buf, sizeof buf, "  %-6s sampson      %s\n", "", StatsText(c.sampson_px).c_str());
    o << buf;
    if (c.has_reprojection) {
      std::snprintf(buf, sizeof buf, "  %-6s reprojection %s\n", "",
                    StatsText(c.reprojection_px).c_str());
      o << buf;
    }
  }
  if (r.has_reprojection)
    o << "\nreprojection: depth pixels of the depth cameras projected with this rig vs the "
         "dataset's rig\n";
  o << "rectified: |y_ref - y_partner| after cv::stereoRectify (|x_ref - x_partner| for vertical "
       "pairs);\n"
    << "gated: the rectified residuals <= the gate (10 px by default), i.e. without the false "
       "matches\n";
  return o.str();
}

Json CalibrationReportToJson(const CalibrationReport& r) {
  Json j;
  j["rig"] = r.rig_name;
  j["frames"] = r.frames;
  j["has_reprojection"] = r.has_reprojection;
  j["pairs"] = Json::array();
  for (const PairReport& p : r.pairs) {
    Json o;
    o["triple"] = p.triple;
    o["reference"] = p.reference;
    o["partner"] = p.partner;
    o["vertical"] = p.vertical;
    o["matches"] = p.matches;
    o["rectified_px"] = StatsJson(p.rectified_px);
    o["rectified_gated_px"] = StatsJson(p.rectified_gated_px);
    o["sampson_px"] = StatsJson(p.sampson_px);
    j["pairs"].push_back(std::move(o));
  }
  j["cameras"] = Json::array();
  for (const CameraReport& c : r.cameras) {
    Json o;
    o["camera"] = c.camera;
    o["rectified_px"] = StatsJson(c.rectified_px);
    o["sampson_px"] = StatsJson(c.sampson_px);
    if (c.has_reprojection) o["reprojection_px"] = StatsJson(c.reprojection_px);
    j["cameras"].push_back(std::move(o));
  }
  return j;
}

cv::Mat DrawCalibrationReport(const CalibrationReport& r) {
  struct Bar {
    std::string label;
    RobustStats s;
    cv::Scalar color;
  };
  std::vector<Bar> bars;
  for (const PairReport& p : r.pairs)
    bars.push_back({p.reference + "-" + p.partner, p.rectified_gated_px, {200, 120, 40}});
  for (const CameraReport& c : r.cameras)
    if (c.has_reprojection) bars.push_back({c.camera + " rp", c.reprojection_px, {40, 140, 220}});
  const int W = std::max(400, 60 + 90 * static_cast<int>(bars.size())), H = 420, top = 50,
            bottom = 360;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double vmax = 1.0;
  for (const Bar& b : bars) vmax = std::max(vmax, b.s.p90);
  vmax *= 1.1;
  auto ypix = [&](double v) {
    return static_cast<int>(bottom - (bottom - top) * std::min(v, vmax) / vmax);
  };
  cv::putText(img, "calibration report: " + r.rig_name + "  (bar: median, tick: p90, px)", {10, 25},
              cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  cv::line(img, {50, bottom}, {W - 10, bottom}, {0, 0, 0});
  cv::line(img, {50, top}, {50, bottom}, {0, 0, 0});
  for (int k = 0; k <= 4; ++k) {
    const double v = vmax * k / 4;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    cv::putText(img, buf, {5, ypix(v) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1,
                cv::LINE_AA);
    cv::line(img, {48, ypix(v)}, {W - 10, ypix(v)}, {220, 220, 220});
  }
  for (size_t i = 0; i < bars.size(); ++i) {
    const int x0 = 65 + 90 * static_cast<int>(i), x1 = x0 + 50;
    cv::rectangle(img, {x0, ypix(bars[i].s.median)}, {x1, bottom}, bars[i].color, cv::FILLED);
    cv::line(img, {x0 - 5, ypix(bars[i].s.p90)}, {x1 + 5, ypix(bars[i].s.p90)}, {0, 0, 200}, 2);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", bars[i].s.median);
    cv::putText(img, buf, {x0, ypix(bars[i].s.median) - 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img, bars[i].label, {x0 - 10, bottom + 18 + 14 * static_cast<int>(i % 2)},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::putText(img,
              "blue: rectified cross-baseline residual per pair (gated); orange: depth "
              "reprojection per camera",
              {10, H - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {60, 60, 60}, 1, cv::LINE_AA);
  return img;
}

}  // namespace tp
