#include "acquisition/change_detector.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "core/check.h"

namespace tp::acq {

namespace {
// Shadow test only where the background is bright enough for a ratio to mean something:
// |g mu|^2 >= 3 * 20^2 (grey levels).
constexpr float kMinShadowBackground2 = 3 * 20.0f * 20.0f;
}  // namespace

void ChangeDetectorOptions::Check() const {
  TP_THROW_UNLESS(learn_frames >= 1,
                  "change detector: learn_frames must be >= 1, got " << learn_frames);
  TP_THROW_UNLESS(std::isfinite(k_sigma) && k_sigma > 0,
                  "change detector: k_sigma must be > 0, got " << k_sigma);
  TP_THROW_UNLESS(std::isfinite(min_abs) && min_abs >= 0,
                  "change detector: min_abs must be >= 0, got " << min_abs);
  TP_THROW_UNLESS(std::isfinite(sigma_floor) && sigma_floor > 0,
                  "change detector: sigma_floor must be > 0, got " << sigma_floor);
  TP_THROW_UNLESS(std::isfinite(max_gain) && max_gain >= 1,
                  "change detector: max_gain must be >= 1, got " << max_gain);
  TP_THROW_UNLESS(gain_grid_step >= 1,
                  "change detector: gain_grid_step must be >= 1, got " << gain_grid_step);
  TP_THROW_UNLESS(std::isfinite(shadow_min_ratio) && std::isfinite(shadow_max_ratio) &&
                      shadow_min_ratio > 0 && shadow_min_ratio <= shadow_max_ratio &&
                      shadow_max_ratio <= 1,
                  "change detector: need 0 < shadow_min_ratio <= shadow_max_ratio <= 1, got "
                      << shadow_min_ratio << ", " << shadow_max_ratio);
  TP_THROW_UNLESS(open_radius >= 0,
                  "change detector: open_radius must be >= 0, got " << open_radius);
  TP_THROW_UNLESS(close_radius >= 0,
                  "change detector: close_radius must be >= 0, got " << close_radius);
  TP_THROW_UNLESS(min_region_area >= 1,
                  "change detector: min_region_area must be >= 1, got " << min_region_area);
  TP_THROW_UNLESS(dilate_margin >= 0,
                  "change detector: dilate_margin must be >= 0, got " << dilate_margin);
}

// ---------------------------------------------------------------------------------------------------
// BackgroundModel

BackgroundModel::BackgroundModel(std::string camera, int width, int height)
    : camera_(std::move(camera)), size_(width, height) {
  TP_THROW_UNLESS(!camera_.empty(), "background model: empty camera name");
  TP_THROW_UNLESS(
      width > 0 && height > 0 && width < 65536 && height < 65536,
      "background model for camera '" << camera_ << "': bad size " << width << "x" << height);
  mean_.create(size_, CV_32FC3);
  m2_.create(size_, CV_32FC3);
  Reset();
}

void BackgroundModel::Reset() {
  count_ = 0;
  mean_.setTo(cv::Scalar::all(0));
  m2_.setTo(cv::Scalar::all(0));
}

void BackgroundModel::Add(const cv::Mat& bgr) {
  TP_THROW_UNLESS(!bgr.empty() && bgr.type() == CV_8UC3 && bgr.size() == size_,
                  "background model for camera '" << camera_ << "': expected a " << size_.width
                                                  << "x" << size_.height << " CV_8UC3 image, got "
                                                  << bgr.cols << "x" << bgr.rows << " type "
                                                  << bgr.type());
  ++count_;
  const float inv_n = 1.0f / static_cast<float>(count_);
  const int n = size_.width * 3;
  for (int y = 0; y < size_.height; ++y) {
    const uint8_t* s = bgr.ptr<uint8_t>(y);
    float* m = mean_.ptr<float>(y);
    float* q = m2_.ptr<float>(y);
    for (int i = 0; i < n; ++i) {
      const float x = s[i];
      const float delta = x - m[i];
      m[i] += delta * inv_n;
      q[i] += delta * (x - m[i]);
    }
  }
}

// ---------------------------------------------------------------------------------------------------
// Morphology: separable OR/AND over the square.

namespace {

// Separable square morphology: out = OR (dilate) or AND (erode) of the (2r+1) neighbours along a
// row, then along a column. Out-of-image neighbours are skipped, which is "outside = 0" for the OR
// and "outside = 1" for the AND. Loops are arranged so the compiler vectorises them (inner loop
// over contiguous bytes). `tmp` holds the row-pass result (rows 0..h-1, columns 0..w-1) and, in row
// h, a padded copy of the current source row; it only grows.
void Morph(const cv::Mat& src, int r, bool erode, cv::Mat* dst, cv::Mat* tmp) {
  TP_CHECK(src.type() == CV_8UC1 && !src.empty());
  TP_CHECK(tmp != &src && tmp != dst);
  const int w = src.cols, h = src.rows;
  dst->create(src.size(), CV_8UC1);
  if (r <= 0) {
    if (dst->data != src.data) src.copyTo(*dst);
    return;
  }
  if (tmp->type() != CV_8UC1 || tmp->rows < h + 1 || tmp->cols < w + 2 * r)
    tmp->create(h + 1, std::max(tmp->type() == CV_8UC1 ? tmp->cols : 0, w + 2 * r), CV_8UC1);
  const uint8_t pad = erode ? 255 : 0;
  uint8_t* line = tmp->ptr<uint8_t>(h);
  std::memset(line, pad, static_cast<size_t>(r));
  std::memset(line + r + w, pad, static_cast<size_t>(r));
  for (int y = 0; y < h; ++y) {
    const uint8_t* s = src.ptr<uint8_t>(y);
    for (int x = 0; x < w; ++x) line[r + x] = s[x] ? 255 : 0;
    uint8_t* t = tmp->ptr<uint8_t>(y);
    std::memcpy(t, line, static_cast<size_t>(w));
    if (erode) {
      for (int d = 1; d <= 2 * r; ++d) {
        const uint8_t* l = line + d;
        for (int x = 0; x < w; ++x) t[x] &= l[x];
      }
    } else {
      for (int d = 1; d <= 2 * r; ++d) {
        const uint8_t* l = line + d;
        for (int x = 0; x < w; ++x) t[x] |= l[x];
      }
    }
  }
  for (int y = 0; y < h; ++y) {
    const int y0 = std::max(0, y - r), y1 = std::min(h - 1, y + r);
    uint8_t* o = dst->ptr<uint8_t>(y);
    std::memcpy(o, tmp->ptr<uint8_t>(y0), static_cast<size_t>(w));
    if (erode) {
      for (int yy = y0 + 1; yy <= y1; ++yy) {
        const uint8_t* t = tmp->ptr<uint8_t>(yy);
        for (int x = 0; x < w; ++x) o[x] &= t[x];
      }
    } else {
      for (int yy = y0 + 1; yy <= y1; ++yy) {
        const uint8_t* t = tmp->ptr<uint8_t>(yy);
        for (int x = 0; x < w; ++x) o[x] |= t[x];
      }
    }
  }
}

}  // namespace

void DilateSquare(const cv::Mat& src, int radius, cv::Mat* dst, cv::Mat* tmp) {
  Morph(src, radius, /*erode=*/false, dst, tmp);
}
void ErodeSquare(const cv::Mat& src, int radius, cv::Mat* dst, cv::Mat* tmp) {
  Morph(src, radius, /*erode=*/true, dst, tmp);
}

// ---------------------------------------------------------------------------------------------------
// ChangeDetector

ChangeDetector::ChangeDetector(std::string camera, int width, int height,
                               ChangeDetectorOptions options)
    : options_(options), model_(std::move(camera), width, height) {
  options_.Check();
  const cv::Size sz = model_.size();
  inv_thresh_base_.create(sz, CV_32FC3);
  tmp_a_.create(sz, CV_8UC1);
  tmp_b_.create(sz, CV_8UC1);
  cc_labels_.create(sz, CV_32SC1);
  stack_.reserve(static_cast<size_t>(sz.area()));
  row_flags_.resize(static_cast<size_t>(sz.width) * 3);
  // At most one 8-connected component per 2x2 cell.
  cc_regions_.reserve(static_cast<size_t>(sz.area()) / 4 + 1);
  gain_samples_.reserve(
      static_cast<size_t>(sz.area() / (options_.gain_grid_step * options_.gain_grid_step)) +
      static_cast<size_t>(sz.width + sz.height + 1));
}

void ChangeDetector::CheckImage(const cv::Mat& bgr, const char* what) const {
  const cv::Size sz = model_.size();
  TP_THROW_UNLESS(!bgr.empty() && bgr.type() == CV_8UC3 && bgr.size() == sz,
                  "change detector for camera '"
                      << camera() << "': " << what << ": expected a " << sz.width << "x"
                      << sz.height << " CV_8UC3 (BGR) image, got " << bgr.cols << "x" << bgr.rows
                      << " type " << bgr.type());
}

bool ChangeDetector::LearnBackground(const cv::Mat& bgr) {
  CheckImage(bgr, "LearnBackground");
  if (model_.frames() < options_.learn_frames) {
    model_.Add(bgr);
    thresholds_ready_ = false;
  }
  return ready();
}

void ChangeDetector::SetBackground(const std::vector<cv::Mat>& frames) {
  TP_THROW_UNLESS(!frames.empty(),
                  "change detector for camera '" << camera() << "': empty background frame set");
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string what = "background frame " + std::to_string(i);
    CheckImage(frames[i], what.c_str());
  }
  model_.Reset();
  for (const cv::Mat& f : frames) model_.Add(f);
  given_background_ = true;
  thresholds_ready_ = false;
}

bool ChangeDetector::ready() const {
  return model_.frames() >= 1 && (given_background_ || model_.frames() >= options_.learn_frames);
}

void ChangeDetector::PrepareThresholds() {
  const int n = model_.frames();
  const float inv_nm1 = n >= 2 ? 1.0f / static_cast<float>(n - 1) : 0.0f;
  const float floor_var = static_cast<float>(options_.sigma_floor * options_.sigma_floor);
  const float k = static_cast<float>(options_.k_sigma);
  const cv::Size sz = model_.size();
  for (int y = 0; y < sz.height; ++y) {
    const float* q = model_.m2().ptr<float>(y);
    float* t = inv_thresh_base_.ptr<float>(y);
    for (int i = 0; i < sz.width * 3; ++i)
      t[i] = k * std::sqrt(std::max(q[i] * inv_nm1, floor_var));
  }
  thresholds_ready_ = true;
}

double ChangeDetector::EstimateGain(const cv::Mat& bgr) {
  if (!options_.normalise_gain) return 1.0;
  // Pixels whose background is this dark say little about a gain (ratio of small numbers).
  constexpr float kMinBackgroundSum = 60.0f;  // sum of three channels, grey levels
  gain_samples_.clear();
  const int step = options_.gain_grid_step;
  const cv::Size sz = model_.size();
  for (int y = step / 2; y < sz.height; y += step) {
    const uint8_t* s = bgr.ptr<uint8_t>(y);
    const float* m = model_.mean().ptr<float>(y);
    for (int x = step / 2; x < sz.width; x += step) {
      const float mu = m[3 * x] + m[3 * x + 1] + m[3 * x + 2];
      if (mu < kMinBackgroundSum) continue;
      const float v = static_cast<float>(s[3 * x]) + s[3 * x + 1] + s[3 * x + 2];
      gain_samples_.push_back(v / mu);
    }
  }
  if (gain_samples_.empty()) return 1.0;
  auto mid = gain_samples_.begin() + static_cast<std::ptrdiff_t>(gain_samples_.size() / 2);
  std::nth_element(gain_samples_.begin(), mid, gain_samples_.end());
  const double g = *mid;
  return std::clamp(g, 1.0 / options_.max_gain, options_.max_gain);
}

void ChangeDetector::Label(const cv::Mat& bin, cv::Mat* labels, int min_area, cv::Mat* kept,
                           std::vector<ChangeRegion>* regions) {
  const int w = bin.cols, h = bin.rows;
  labels->create(bin.size(), CV_32SC1);
  for (int y = 0; y < h; ++y)
    std::memset(labels->ptr<int32_t>(y), 0, sizeof(int32_t) * static_cast<size_t>(w));
  regions->clear();
  const size_t need = static_cast<size_t>(w) * static_cast<size_t>(h) / 4 + 1;
  if (regions->capacity() < need) regions->reserve(need);  // first frame only
  if (stack_.capacity() < static_cast<size_t>(w) * h) stack_.reserve(static_cast<size_t>(w) * h);
  for (int y0 = 0; y0 < h; ++y0) {
    const uint8_t* b0 = bin.ptr<uint8_t>(y0);
    int32_t* l0 = labels->ptr<int32_t>(y0);
    for (int x0 = 0; x0 < w; ++x0) {
      if (b0[x0] == 0 || l0[x0] != 0) continue;
      const int label = static_cast<int>(regions->size()) + 1;
      int xmin = x0, xmax = x0, ymin = y0, ymax = y0, area = 0;
      stack_.clear();
      stack_.push_back(static_cast<uint32_t>(y0) << 16 | static_cast<uint32_t>(x0));
      l0[x0] = label;
      while (!stack_.empty()) {
        const uint32_t p = stack_.back();
        stack_.pop_back();
        const int x = static_cast<int>(p & 0xffffu), y = static_cast<int>(p >> 16);
        ++area;
        xmin = std::min(xmin, x);
        xmax = std::max(xmax, x);
        ymin = std::min(ymin, y);
        ymax = std::max(ymax, y);
        for (int dy = -1; dy <= 1; ++dy) {
          const int yy = y + dy;
          if (yy < 0 || yy >= h) continue;
          const uint8_t* b = bin.ptr<uint8_t>(yy);
          int32_t* l = labels->ptr<int32_t>(yy);
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx;
            if (xx < 0 || xx >= w || b[xx] == 0 || l[xx] != 0) continue;
            l[xx] = label;
            stack_.push_back(static_cast<uint32_t>(yy) << 16 | static_cast<uint32_t>(xx));
          }
        }
      }
      ChangeRegion r;
      r.label = label;
      r.box = cv::Rect(xmin, ymin, xmax - xmin + 1, ymax - ymin + 1);
      r.area = area;
      regions->push_back(r);
    }
  }
  if (kept != nullptr) {
    kept->create(bin.size(), CV_8UC1);
    for (int y = 0; y < h; ++y) {
      const int32_t* l = labels->ptr<int32_t>(y);
      uint8_t* k = kept->ptr<uint8_t>(y);
      for (int x = 0; x < w; ++x)
        k[x] = (l[x] > 0 && (*regions)[l[x] - 1].area >= min_area) ? 255 : 0;
    }
  }
}

void ChangeDetector::Detect(const cv::Mat& bgr, ChangeResult* out) {
  TP_CHECK(out != nullptr);
  CheckImage(bgr, "Detect");
  TP_THROW_UNLESS(ready(), "change detector for camera '"
                               << camera() << "': Detect before the background is known (learned "
                               << model_.frames() << " of " << options_.learn_frames
                               << " frames; call LearnBackground or SetBackground first)");
  if (!thresholds_ready_) PrepareThresholds();
  const cv::Size sz = model_.size();
  const int w = sz.width, h = sz.height;

  // 1. Per-pixel test against the gain-scaled background.
  const double gain = EstimateGain(bgr);
  const float g = static_cast<float>(gain);
  const float min_abs = static_cast<float>(options_.min_abs);
  const bool shadows = options_.suppress_shadows;
  const float a_min = static_cast<float>(options_.shadow_min_ratio);
  const float a_max = static_cast<float>(options_.shadow_max_ratio);
  out->raw.create(sz, CV_8UC1);
  int raw_pixels = 0, shadow_pixels = 0;
  uint8_t* __restrict flags = row_flags_.data();
  for (int y = 0; y < h; ++y) {
    const uint8_t* __restrict s = bgr.ptr<uint8_t>(y);
    const float* __restrict m = model_.mean().ptr<float>(y);
    const float* __restrict t = inv_thresh_base_.ptr<float>(y);
    uint8_t* __restrict r = out->raw.ptr<uint8_t>(y);
    // Per channel value (contiguous, vectorised), then per pixel.
    for (int i = 0; i < 3 * w; ++i) {
      const float d = std::fabs(static_cast<float>(s[i]) - g * m[i]);
      flags[i] = d > std::max(g * t[i], min_abs) ? 1 : 0;
    }
    for (int x = 0; x < w; ++x) {
      bool changed = (flags[3 * x] | flags[3 * x + 1] | flags[3 * x + 2]) != 0;
      if (changed && shadows) {
        float im = 0, mm = 0;
        for (int c = 0; c < 3; ++c) {
          const float mu = g * m[3 * x + c];
          im += static_cast<float>(s[3 * x + c]) * mu;
          mm += mu * mu;
        }
        const float alpha = mm > 0 ? im / mm : 0.0f;
        if (mm >= kMinShadowBackground2 && alpha >= a_min && alpha <= a_max) {
          bool explained = true;
          for (int c = 0; c < 3; ++c) {
            const int i = 3 * x + c;
            const float d = std::fabs(static_cast<float>(s[i]) - alpha * g * m[i]);
            explained &= d <= std::max(alpha * g * t[i], min_abs);
          }
          if (explained) {
            changed = false;
            ++shadow_pixels;
          }
        }
      }
      r[x] = changed ? 255 : 0;
      raw_pixels += changed;
    }
  }

  // 2. Opening, closing, minimum area.
  out->mask.create(sz, CV_8UC1);
  ErodeSquare(out->raw, options_.open_radius, &tmp_b_, &tmp_a_);
  DilateSquare(tmp_b_, options_.open_radius, &out->mask, &tmp_a_);
  DilateSquare(out->mask, options_.close_radius, &tmp_b_, &tmp_a_);
  ErodeSquare(tmp_b_, options_.close_radius, &out->mask, &tmp_a_);
  Label(out->mask, &cc_labels_, options_.min_region_area, &out->mask, &cc_regions_);

  // 3. Dilation and the regions of the dilated mask.
  DilateSquare(out->mask, options_.dilate_margin, &out->dilated, &tmp_a_);
  Label(out->dilated, &out->labels, 0, nullptr, &out->regions);
  int changed_pixels = 0, dilated_pixels = 0;
  for (int y = 0; y < h; ++y) {
    const uint8_t* m = out->mask.ptr<uint8_t>(y);
    const int32_t* l = out->labels.ptr<int32_t>(y);
    for (int x = 0; x < w; ++x) {
      if (l[x] == 0) continue;
      ++dilated_pixels;
      if (m[x] != 0) {
        ++changed_pixels;
        ++out->regions[l[x] - 1].changed_area;
      }
    }
  }
  out->gain = gain;
  out->raw_pixels = raw_pixels;
  out->shadow_pixels = shadow_pixels;
  out->changed_pixels = changed_pixels;
  out->dilated_pixels = dilated_pixels;
}

// ---------------------------------------------------------------------------------------------------

void RemapMask(const cv::Mat& mask, const cv::Mat& map1, const cv::Mat& map2, cv::Mat* out) {
  TP_CHECK(out != nullptr);
  TP_THROW_UNLESS(!mask.empty() && (mask.type() == CV_8UC1 || mask.type() == CV_32SC1),
                  "RemapMask: expected a non-empty CV_8UC1 mask or CV_32SC1 label image, got "
                      << mask.cols << "x" << mask.rows << " type " << mask.type());
  TP_THROW_UNLESS(!map1.empty(), "RemapMask: empty map1");
  TP_THROW_UNLESS(map2.empty() || map2.size() == map1.size(),
                  "RemapMask: map1 is " << map1.cols << "x" << map1.rows << " but map2 is "
                                        << map2.cols << "x" << map2.rows);
  TP_THROW_UNLESS(out->data == nullptr || out->data != mask.data,
                  "RemapMask: output must not be the input mask");
  cv::remap(mask, *out, map1, map2, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
}

// ---------------------------------------------------------------------------------------------------
// RegionTracker

void RegionTrackerOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(min_iou) && min_iou > 0 && min_iou <= 1,
                  "region tracker: min_iou must be in (0, 1], got " << min_iou);
  TP_THROW_UNLESS(reserve_regions >= 0,
                  "region tracker: reserve_regions must be >= 0, got " << reserve_regions);
}

RegionTracker::RegionTracker(RegionTrackerOptions options) : options_(options) {
  options_.Check();
  const size_t n = static_cast<size_t>(options_.reserve_regions);
  prev_.reserve(n);
  next_.reserve(n);
  candidates_.reserve(n * n);
  prev_used_.reserve(n);
  cur_used_.reserve(n);
}

void RegionTracker::Reset() {
  // Keep the previous tracks so the next Update reports them all removed.
  for (Track& t : prev_) t.box = cv::Rect();
}

void RegionTracker::Update(std::vector<ChangeRegion>* regions, std::vector<uint32_t>* removed) {
  TP_CHECK(regions != nullptr && removed != nullptr);
  removed->clear();
  const int np = static_cast<int>(prev_.size());
  const int nc = static_cast<int>(regions->size());
  candidates_.clear();
  for (int p = 0; p < np; ++p) {
    const cv::Rect& a = prev_[p].box;
    if (a.area() <= 0) continue;
    for (int c = 0; c < nc; ++c) {
      const cv::Rect& b = (*regions)[c].box;
      const double inter = (a & b).area();
      if (inter <= 0) continue;
      const double iou = inter / (static_cast<double>(a.area()) + b.area() - inter);
      if (iou >= options_.min_iou) candidates_.push_back({iou, p, c});
    }
  }
  std::sort(candidates_.begin(), candidates_.end(), [](const Candidate& x, const Candidate& y) {
    if (x.iou != y.iou) return x.iou > y.iou;
    if (x.prev != y.prev) return x.prev < y.prev;
    return x.cur < y.cur;
  });
  prev_used_.assign(static_cast<size_t>(np), 0);
  cur_used_.assign(static_cast<size_t>(nc), 0);
  for (ChangeRegion& r : *regions) r.id = 0;
  for (const Candidate& k : candidates_) {
    if (prev_used_[k.prev] || cur_used_[k.cur]) continue;
    prev_used_[k.prev] = 1;
    cur_used_[k.cur] = 1;
    (*regions)[k.cur].id = prev_[k.prev].id;
  }
  for (int p = 0; p < np; ++p)
    if (!prev_used_[p]) removed->push_back(prev_[p].id);
  next_.clear();
  for (ChangeRegion& r : *regions) {
    if (r.id == 0) r.id = next_id_++;
    next_.push_back({r.id, r.box});
  }
  std::swap(prev_, next_);
}

}  // namespace tp::acq
