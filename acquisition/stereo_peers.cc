#include "acquisition/stereo_peers.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "acquisition/stereo_matcher.h"
#include "core/check.h"

namespace tp::acq {

cv::Ptr<cv::StereoBM> MakePeerStereoBm(int min_disparity, int ndisp, int window) {
  cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(RoundUpToMultipleOf16(ndisp), window);
  bm->setMinDisparity(min_disparity);
  return bm;
}

cv::Ptr<cv::StereoBM> MakePeerStereoBmChecked(int min_disparity, int ndisp, int window,
                                              int uniqueness, int speckle_window) {
  cv::Ptr<cv::StereoBM> bm = MakePeerStereoBm(min_disparity, ndisp, window);
  bm->setDisp12MaxDiff(1);
  bm->setUniquenessRatio(uniqueness);
  bm->setSpeckleWindowSize(speckle_window);
  bm->setSpeckleRange(2 * 16);  // StereoBM's range is in its 1/16-pixel units: 2 px
  return bm;
}

cv::Ptr<cv::StereoSGBM> MakePeerStereoSgbm(int min_disparity, int ndisp, int mode) {
  TP_THROW_UNLESS(mode == cv::StereoSGBM::MODE_SGBM || mode == cv::StereoSGBM::MODE_HH,
                  "peer SGBM: mode " << mode << " is neither MODE_SGBM nor MODE_HH");
  const int bs = 5;
  return cv::StereoSGBM::create(min_disparity, RoundUpToMultipleOf16(ndisp), bs, 8 * bs * bs,
                                32 * bs * bs, 1, 0, 10, 100, 2, mode);
}

cv::Mat PeerDisparityToFloat(const cv::Mat& d16, int min_disparity) {
  TP_THROW_UNLESS(d16.type() == CV_16SC1, "peer disparity: expected CV_16SC1");
  cv::Mat out(d16.size(), CV_32FC1);
  for (int y = 0; y < d16.rows; ++y)
    for (int x = 0; x < d16.cols; ++x) {
      const int16_t v = d16.at<int16_t>(y, x);
      out.at<float>(y, x) = v < min_disparity * 16 ? kInvalidDisparity : v / 16.f;
    }
  return out;
}

DisparityScore ScoreDisparity(const cv::Mat& disp, const cv::Mat& gt, double gt_scale,
                              const cv::Mat& mask) {
  TP_THROW_UNLESS(disp.type() == CV_32FC1, "disparity score: disparity must be CV_32FC1");
  TP_THROW_UNLESS(gt.type() == CV_8UC1 && gt.size() == disp.size(),
                  "disparity score: ground truth must be CV_8UC1 of the disparity's size");
  TP_THROW_UNLESS(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == disp.size()),
                  "disparity score: mask must be CV_8UC1 of the disparity's size");
  TP_THROW_UNLESS(gt_scale > 0, "disparity score: gt_scale must be positive");
  DisparityScore s;
  for (int y = 0; y < disp.rows; ++y)
    for (int x = 0; x < disp.cols; ++x) {
      if (gt.at<uint8_t>(y, x) == 0 || (!mask.empty() && mask.at<uint8_t>(y, x) != 255)) continue;
      ++s.known;
      const float d = disp.at<float>(y, x);
      if (d < 0) continue;
      ++s.estimated;
      const double err = std::abs(d - gt.at<uint8_t>(y, x) / gt_scale);
      s.bad1 += err > 1.0;
      s.bad2 += err > 2.0;
    }
  return s;
}

cv::Mat FillHolesBackground(const cv::Mat& disp) {
  TP_THROW_UNLESS(disp.type() == CV_32FC1, "hole filling: disparity must be CV_32FC1");
  cv::Mat out = disp.clone();
  std::vector<float> left(disp.cols);
  for (int y = 0; y < disp.rows; ++y) {
    const float* in = disp.ptr<float>(y);
    float* o = out.ptr<float>(y);
    float last = -1.f;
    for (int x = 0; x < disp.cols; ++x) {
      if (in[x] >= 0) last = in[x];
      left[x] = last;
    }
    float next = -1.f;
    for (int x = disp.cols - 1; x >= 0; --x) {
      if (in[x] >= 0) {
        next = in[x];
        continue;
      }
      const float l = left[x], r = next;
      o[x] = l >= 0 && r >= 0 ? std::min(l, r) : (l >= 0 ? l : (r >= 0 ? r : 0.f));
    }
  }
  return out;
}

std::vector<CurvePoint> ErrorDensityCurve(const cv::Mat& disp, const cv::Mat& confidence,
                                          const cv::Mat& gt, double gt_scale, const cv::Mat& mask,
                                          int steps) {
  TP_THROW_UNLESS(confidence.type() == CV_32FC1 && confidence.size() == disp.size(),
                  "error-density curve: confidence must be CV_32FC1 of the disparity's size");
  TP_THROW_UNLESS(steps >= 1, "error-density curve: steps must be >= 1");
  const DisparityScore all = ScoreDisparity(disp, gt, gt_scale, mask);  // checks the rest
  struct Px {
    float conf;
    bool bad2;
  };
  std::vector<Px> px;
  px.reserve(all.estimated);
  for (int y = 0; y < disp.rows; ++y)
    for (int x = 0; x < disp.cols; ++x) {
      if (gt.at<uint8_t>(y, x) == 0 || (!mask.empty() && mask.at<uint8_t>(y, x) != 255)) continue;
      const float d = disp.at<float>(y, x);
      if (d < 0) continue;
      px.push_back(
          {confidence.at<float>(y, x), std::abs(d - gt.at<uint8_t>(y, x) / gt_scale) > 2.0});
    }
  std::stable_sort(px.begin(), px.end(), [](const Px& a, const Px& b) { return a.conf > b.conf; });
  std::vector<CurvePoint> curve;
  int64_t bad = 0;
  size_t done = 0;
  for (int k = 1; k <= steps; ++k) {
    const size_t end = px.size() * k / steps;
    for (; done < end; ++done) bad += px[done].bad2;
    if (end == 0) continue;
    curve.push_back({static_cast<double>(end) / std::max<int64_t>(all.known, 1),
                     100.0 * bad / static_cast<double>(end)});
  }
  return curve;
}

}  // namespace tp::acq
