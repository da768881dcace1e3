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

// The kernels are compiled for AVX-512 and AVX2 as well as the baseline; the loader picks one.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define TP_CHANGE_KERNEL __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define TP_CHANGE_KERNEL
#endif

// out[x] = OR of in[x .. x + n - 1] (0/1 bytes) for x < len, by doubling (a pass per bit of n);
// in holds len + n - 1 entries, a and b len + n scratch entries each.
TP_CHANGE_KERNEL void WindowOr(const uint8_t* in, int n, int len, uint8_t* out, uint8_t* a,
                               uint8_t* b) {
  const uint8_t* src = in;  // src[x] = OR of in[x .. x + span - 1]
  int span = 1, offset = 0, avail = len + n - 1;
  bool started = false;
  uint8_t* bufs[2] = {a, b};
  int which = 0;
  for (int bits = n; bits; bits >>= 1) {
    if (bits & 1) {
      if (!started) {
        for (int x = 0; x < len; ++x) out[x] = src[x + offset];
        started = true;
      } else {
        for (int x = 0; x < len; ++x) out[x] |= src[x + offset];
      }
      offset += span;
    }
    if (bits >> 1) {
      uint8_t* dst = bufs[which];
      which ^= 1;
      avail -= span;
      for (int x = 0; x < avail; ++x) dst[x] = src[x] | src[x + span];
      src = dst;
      span *= 2;
    }
  }
}

// line[x] = (s[x] != 0) ^ invert, as 0/1.
TP_CHANGE_KERNEL void ToBits(const uint8_t* __restrict s, int w, uint8_t invert,
                             uint8_t* __restrict line) {
  for (int x = 0; x < w; ++x) line[x] = static_cast<uint8_t>((s[x] != 0) ^ invert);
}

// cnt[x] += add[x] - sub[x] (either may be null); o[x] = 255 where (cnt[x] > 0) ^ invert.
TP_CHANGE_KERNEL void SlideCount(const uint8_t* __restrict add, const uint8_t* __restrict sub,
                                 int w, uint8_t invert, uint8_t* __restrict cnt,
                                 uint8_t* __restrict o) {
  if (add)
    for (int x = 0; x < w; ++x) cnt[x] = static_cast<uint8_t>(cnt[x] + add[x]);
  if (sub)
    for (int x = 0; x < w; ++x) cnt[x] = static_cast<uint8_t>(cnt[x] - sub[x]);
  for (int x = 0; x < w; ++x)
    o[x] = static_cast<uint8_t>(-static_cast<uint8_t>((cnt[x] != 0) ^ invert));
}

// The per-pixel test of one row: flags[3x + c] = 1 where channel c of pixel x differs from the
// gain-scaled background by more than its threshold; with r, also r[x] = 255 where any channel
// does (0 elsewhere), returning how many do.
TP_CHANGE_KERNEL int TestRow(const uint8_t* __restrict s, const float* __restrict m,
                             const float* __restrict t, int w, float g, float min_abs,
                             uint8_t* __restrict flags, uint8_t* __restrict r) {
  for (int i = 0; i < 3 * w; ++i) {
    const float d = std::fabs(static_cast<float>(s[i]) - g * m[i]);
    flags[i] = d > std::max(g * t[i], min_abs) ? 1 : 0;
  }
  if (r == nullptr) return 0;
  int count = 0;
  for (int x = 0; x < w; ++x) {
    const uint8_t any = flags[3 * x] | flags[3 * x + 1] | flags[3 * x + 2];
    r[x] = static_cast<uint8_t>(-any);  // 1 -> 255
    count += any;
  }
  return count;
}

// Number of non-zero bytes in p[0, n).
TP_CHANGE_KERNEL int CountNonZero(const uint8_t* p, int n) {
  int count = 0;
  for (int x = 0; x < n; ++x) count += p[x] != 0;
  return count;
}

// Separable square morphology: out = OR (dilate) or AND (erode) of the (2r+1) neighbours along a
// row, then along a column. Out-of-image neighbours are skipped, which is "outside = 0" for the OR
// and "outside = 1" for the AND; the AND is computed as NOT (OR of NOT), outside 0. The row pass
// takes the window OR by doubling (log2 passes), the column pass a running count of set rows
// (independent of r). `tmp` holds the row-pass result as 0/1 (rows 0..h-1) and, in rows h..h+3,
// the padded source row, doubling scratch and the counts; it only grows.
void Morph(const cv::Mat& src, int r, bool erode, cv::Mat* dst, cv::Mat* tmp) {
  TP_CHECK(src.type() == CV_8UC1 && !src.empty());
  TP_CHECK(tmp != &src && tmp != dst);
  TP_CHECK(r <= 127);  // counts of 2r + 1 rows fit a byte
  const int w = src.cols, h = src.rows;
  dst->create(src.size(), CV_8UC1);
  if (r <= 0) {
    if (dst->data != src.data) src.copyTo(*dst);
    return;
  }
  const int n = 2 * r + 1;
  if (tmp->type() != CV_8UC1 || tmp->rows < h + 4 || tmp->cols < w + n)
    tmp->create(h + 4, std::max(tmp->type() == CV_8UC1 ? tmp->cols : 0, w + n), CV_8UC1);
  const uint8_t inv = erode ? 1 : 0;
  uint8_t* line = tmp->ptr<uint8_t>(h);
  uint8_t* a = tmp->ptr<uint8_t>(h + 1);
  uint8_t* b = tmp->ptr<uint8_t>(h + 2);
  uint8_t* cnt = tmp->ptr<uint8_t>(h + 3);
  std::memset(line, 0, static_cast<size_t>(r));
  std::memset(line + r + w, 0, static_cast<size_t>(r));
  for (int y = 0; y < h; ++y) {
    ToBits(src.ptr<uint8_t>(y), w, inv, line + r);
    WindowOr(line, n, w, tmp->ptr<uint8_t>(y), a, b);
  }
  std::memset(cnt, 0, static_cast<size_t>(w));
  for (int y = 0; y < std::min(r, h); ++y)
    SlideCount(tmp->ptr<uint8_t>(y), nullptr, w, inv, cnt, dst->ptr<uint8_t>(0));
  for (int y = 0; y < h; ++y) {
    const uint8_t* add = y + r < h ? tmp->ptr<uint8_t>(y + r) : nullptr;
    const uint8_t* sub = y - r - 1 >= 0 ? tmp->ptr<uint8_t>(y - r - 1) : nullptr;
    SlideCount(add, sub, w, inv, cnt, dst->ptr<uint8_t>(y));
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
  // Run-based 8-connected labelling: the runs of each row are joined (union-find) with the runs
  // of the row above that touch them, diagonals included. Each set's root is its first run in
  // raster order, so labels are numbered by each component's first pixel in raster order.
  const int w = bin.cols, h = bin.rows;
  if (labels != nullptr) labels->create(bin.size(), CV_32SC1);
  regions->clear();
  const size_t need = static_cast<size_t>(w) * static_cast<size_t>(h) / 4 + 1;
  if (regions->capacity() < need) regions->reserve(need);  // first frame only
  const size_t max_runs = static_cast<size_t>(w / 2 + 1) * static_cast<size_t>(h);
  if (runs_.capacity() < max_runs) runs_.reserve(max_runs);
  if (run_parent_.capacity() < max_runs) run_parent_.reserve(max_runs);
  if (row_first_run_.size() < static_cast<size_t>(h) + 1) row_first_run_.resize(h + 1);
  runs_.clear();
  run_parent_.clear();
  auto find = [this](int32_t i) {
    int32_t r = i;
    while (run_parent_[r] != r) r = run_parent_[r];
    while (run_parent_[i] != r) {
      const int32_t next = run_parent_[i];
      run_parent_[i] = r;
      i = next;
    }
    return r;
  };
  for (int y = 0; y < h; ++y) {
    const uint8_t* b = bin.ptr<uint8_t>(y);
    row_first_run_[y] = static_cast<int32_t>(runs_.size());
    int x = 0;
    while (x < w) {
      // Skip zero bytes eight at a time.
      while (x + 8 <= w) {
        uint64_t word;
        std::memcpy(&word, b + x, sizeof(word));
        if (word != 0) break;
        x += 8;
      }
      while (x < w && b[x] == 0) ++x;
      if (x >= w) break;
      const int x0 = x;
      while (x < w && b[x] != 0) ++x;
      runs_.push_back(Run{y, x0, x});
      run_parent_.push_back(static_cast<int32_t>(runs_.size() - 1));
    }
    if (y == 0) continue;
    // Join with the touching runs of the row above (two sweeping indices).
    int32_t a = row_first_run_[y - 1];
    const int32_t a_end = row_first_run_[y], b_end = static_cast<int32_t>(runs_.size());
    for (int32_t r = a_end; r < b_end; ++r) {
      const Run& run = runs_[r];
      while (a < a_end && runs_[a].x1 < run.x0) ++a;  // ends before the diagonal neighbour
      for (int32_t k = a; k < a_end && runs_[k].x0 <= run.x1; ++k) {
        const int32_t ra = find(k), rb = find(r);
        if (ra != rb) run_parent_[std::max(ra, rb)] = std::min(ra, rb);
      }
    }
  }
  row_first_run_[h] = static_cast<int32_t>(runs_.size());
  // Labels in raster order of each set's first run; boxes and areas.
  const int32_t n_runs = static_cast<int32_t>(runs_.size());
  for (int32_t r = 0; r < n_runs; ++r) {
    const Run& run = runs_[r];
    const int32_t root = find(r);
    int label;
    if (root == r) {
      label = static_cast<int>(regions->size()) + 1;
      ChangeRegion region;
      region.label = label;
      region.box = cv::Rect(run.x0, run.y, run.x1 - run.x0, 1);
      region.area = 0;
      regions->push_back(region);
    } else {
      label = runs_[root].label;
    }
    runs_[r].label = label;
    ChangeRegion& region = (*regions)[label - 1];
    region.area += run.x1 - run.x0;
    const int xmin = std::min(region.box.x, run.x0);
    const int xmax = std::max(region.box.x + region.box.width, run.x1);
    region.box = cv::Rect(xmin, region.box.y, xmax - xmin, run.y - region.box.y + 1);
  }
  for (int y = 0; labels != nullptr && y < h; ++y) {
    int32_t* l = labels->ptr<int32_t>(y);
    std::memset(l, 0, sizeof(int32_t) * static_cast<size_t>(w));
    for (int32_t r = row_first_run_[y]; r < row_first_run_[y + 1]; ++r)
      std::fill(l + runs_[r].x0, l + runs_[r].x1, runs_[r].label);
  }
  if (kept != nullptr) {
    // (kept may be bin itself: bin is not read any more)
    kept->create(bin.size(), CV_8UC1);
    for (int y = 0; y < h; ++y) {
      uint8_t* k = kept->ptr<uint8_t>(y);
      std::memset(k, 0, static_cast<size_t>(w));
      for (int32_t r = row_first_run_[y]; r < row_first_run_[y + 1]; ++r)
        if ((*regions)[runs_[r].label - 1].area >= min_area)
          std::memset(k + runs_[r].x0, 255, static_cast<size_t>(runs_[r].x1 - runs_[r].x0));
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
    if (!shadows) {
      raw_pixels += TestRow(s, m, t, w, g, min_abs, flags, r);
      continue;
    }
    TestRow(s, m, t, w, g, min_abs, flags, nullptr);
    for (int x = 0; x < w; ++x) {
      bool changed = (flags[3 * x] | flags[3 * x + 1] | flags[3 * x + 2]) != 0;
      if (changed) {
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
  Label(out->mask, nullptr, options_.min_region_area, &out->mask, &cc_regions_);

  // 3. Dilation and the regions of the dilated mask.
  DilateSquare(out->mask, options_.dilate_margin, &out->dilated, &tmp_a_);
  Label(out->dilated, &out->labels, 0, nullptr, &out->regions);
  // Over the runs of the dilated mask that the labelling left (the mask lies inside them).
  int changed_pixels = 0, dilated_pixels = 0;
  for (const Run& run : runs_) {
    const uint8_t* m = out->mask.ptr<uint8_t>(run.y);
    dilated_pixels += run.x1 - run.x0;
    const int changed = CountNonZero(m + run.x0, run.x1 - run.x0);
    changed_pixels += changed;
    out->regions[run.label - 1].changed_area += changed;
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
