// Colour fiducials: segmentation, run-length connected components, ordering and alpha-beta
// tracking.
//
// DetectColorBlobs makes one pass over the ROI. Per row, each pixel is classified (green, red or
// neither) with a 256-entry threshold table: for integer pixel values, "dominant - max(other) >=
// min_chroma and dominant >= min_ratio * max(other, 1)" is "dominant >= thr[max(other)]", with
// thr computed once per option set. The classified row is cut into runs; runs of the same colour
// that touch a run of the previous row (8-connectivity) are merged with union-find; the component
// statistics (pixel count, chroma sum, chroma-weighted coordinate sums, bounding box) are summed
// over their runs. Buffers live in a thread-local workspace, so a warm detector allocates nothing.
// Rows are first screened 16 pixels at a time (OpenCV universal intrinsics, SSE2 on x86-64) with a
// necessary condition of the test; only blocks that may hold a coloured pixel get the exact table
// test.
//
// FiducialTracker: whole-image detection and ordering while lost; then, per fiducial, an alpha-beta
// filter whose prediction centres the next search window. A window that cuts the blob it found is
// grown once around that blob. An unseen fiducial is carried along by the motion of the measured
// ones (option predict_unseen_from_measured); beyond max_predicted_frames unseen, or when the four
// points stop forming a convex quadrilateral of the expected orientation, the target is lost.
#include "local_station/fiducials.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/core/hal/intrin.hpp>

#include "core/check.h"

namespace tp::station {
namespace {

constexpr uint8_t kGreenBit = 1;
constexpr uint8_t kRedBit = 2;
constexpr uint16_t kNever = 256;  // a threshold no 8-bit value reaches

void CheckImage(const cv::Mat& bgr, const char* context) {
  TP_THROW_UNLESS(!bgr.empty(), context << ": empty image");
  TP_THROW_UNLESS(bgr.type() == CV_8UC3, context << ": image type " << cv::typeToString(bgr.type())
                                                 << ", expected CV_8UC3 (BGR)");
}

struct Run {
  int32_t x0, x1, y;  // full-image columns [x0, x1] of row y
  int32_t sum_w;      // chroma sum
  int64_t sum_wx;     // chroma-weighted column sum (full-image columns)
  uint8_t color;
};

struct Component {
  int64_t area, sum_w, sum_wx, sum_wy;
  int32_t x0, x1, y0, y1;
  uint8_t color;
};

struct Workspace {
  std::vector<uint8_t> cls, wt;  // one row: colour bits, chroma
  std::vector<Run> runs;
  std::vector<int32_t> parent;
  std::vector<int32_t> comp_of_root;
  std::vector<Component> comps;
  // Threshold tables for the current (min_chroma, min_ratio).
  double table_chroma = -1, table_ratio = -1;
  uint16_t thr[256];

  void BuildTable(double min_chroma, double min_ratio) {
    if (min_chroma == table_chroma && min_ratio == table_ratio) return;
    for (int o = 0; o < 256; ++o) {
      thr[o] = kNever;
      // The dominant channel must exceed the other strictly (so a pixel has at most one colour).
      for (int d = o + 1; d < 256; ++d)
        if (d - o >= min_chroma && d >= min_ratio * std::max(o, 1)) {
          thr[o] = static_cast<uint16_t>(d);
          break;
        }
    }
    table_chroma = min_chroma;
    table_ratio = min_ratio;
  }

  int32_t Find(int32_t i) {
    while (parent[i] != i) {
      parent[i] = parent[parent[i]];
      i = parent[i];
    }
    return i;
  }
  void Union(int32_t a, int32_t b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (a < b) std::swap(a, b);
    parent[a] = b;
  }
};

Workspace& ThreadWorkspace() {
  thread_local Workspace ws;
  return ws;
}

// Exact per-pixel test: colour bits (1 green, 2 red) and chroma weight of one pixel.
inline void ClassifyPixel(const uint8_t* p, const uint16_t* thr_g, const uint16_t* thr_r,
                          uint8_t* cls, uint8_t* wt) {
  const int b = p[0], g = p[1], r = p[2];
  const int mrb = r > b ? r : b;
  const int mgb = g > b ? g : b;
  const int is_g = g >= thr_g[mrb];
  const int is_r = r >= thr_r[mgb];
  *cls = static_cast<uint8_t>(is_g | (is_r << 1));
  *wt = static_cast<uint8_t>(is_g ? g - mrb : (is_r ? r - mgb : 0));
}

// A necessary condition of the exact test, for 16 pixels at a time: chroma >= min_chroma, and the
// ratio test in 16-bit fixed point with the ratio rounded down (so it never rejects a pixel that
// the exact test accepts). Blocks with no candidate are skipped; the others get the exact test.
struct Prefilter {
  int min_chroma_u8;      // 1..255, or 256 = never
  uint16_t scale, ratio;  // dominant * scale >= ratio * max(other, 1)
  bool green, red;
  Prefilter(double min_chroma, double min_ratio, uint8_t colors)
      : green(colors & kGreenBit), red(colors & kRedBit) {
    min_chroma_u8 = static_cast<int>(std::min(256.0, std::max(1.0, std::ceil(min_chroma))));
    int s = 8;
    while (s > 0 && std::floor(min_ratio * (1 << s)) > 257) --s;
    const double rq = std::floor(min_ratio * (1 << s));
    scale = static_cast<uint16_t>(1 << s);
    ratio = rq <= 257 ? static_cast<uint16_t>(rq) : 0;  // 0: no ratio prefilter (huge ratios)
  }
};

// Classifies one row; returns false when no pixel of the row has a colour (cls/wt then undefined).
bool ClassifyRow(const uint8_t* p, int w, const Prefilter& pf, const uint16_t* thr_g,
                 const uint16_t* thr_r, uint8_t* cls, uint8_t* wt) {
  bool any = false;
  int i = 0;
#if CV_SIMD128
  if (pf.min_chroma_u8 <= 255) {
    const cv::v_uint8x16 vc = cv::v_setall_u8(static_cast<uint8_t>(pf.min_chroma_u8));
    const cv::v_uint8x16 one = cv::v_setall_u8(1), zero = cv::v_setzero_u8();
    const cv::v_uint8x16 want_g = cv::v_setall_u8(pf.green ? 0xFF : 0),
                         want_r = cv::v_setall_u8(pf.red ? 0xFF : 0);
    const cv::v_uint16x8 vk = cv::v_setall_u16(pf.scale), vr = cv::v_setall_u16(pf.ratio);
    auto ratio_ok = [&](const cv::v_uint8x16& d, const cv::v_uint8x16& o) {
      cv::v_uint16x8 d0, d1, o0, o1;
      cv::v_expand(d, d0, d1);
      cv::v_expand(cv::v_max(o, one), o0, o1);
      return cv::v_pack(cv::v_mul_wrap(d0, vk) >= cv::v_mul_wrap(o0, vr),
                        cv::v_mul_wrap(d1, vk) >= cv::v_mul_wrap(o1, vr));
    };
    for (; i + 16 <= w; i += 16) {
      cv::v_uint8x16 b, g, r;
      cv::v_load_deinterleave(p + 3 * i, b, g, r);
      const cv::v_uint8x16 mrb = cv::v_max(r, b), mgb = cv::v_max(g, b);
      cv::v_uint8x16 cand_g = ((g - mrb) >= vc) & want_g;  // saturating subtraction
      cv::v_uint8x16 cand_r = ((r - mgb) >= vc) & want_r;
      if (!cv::v_check_any(cand_g | cand_r)) {
        cv::v_store(cls + i, zero);
        continue;
      }
      cand_g = cand_g & ratio_ok(g, mrb);
      cand_r = cand_r & ratio_ok(r, mgb);
      if (!cv::v_check_any(cand_g | cand_r)) {
        cv::v_store(cls + i, zero);
        continue;
      }
      for (int k = i; k < i + 16; ++k) ClassifyPixel(p + 3 * k, thr_g, thr_r, cls + k, wt + k);
      any = true;
    }
  }
#endif
  for (; i < w; ++i) {
    ClassifyPixel(p + 3 * i, thr_g, thr_r, cls + i, wt + i);
    any = any || cls[i] != 0;
  }
  return any;
}

bool HeavierBlob(const ColorBlob& a, const ColorBlob& b) {
  if (a.weight != b.weight) return a.weight > b.weight;
  if (a.centroid.y() != b.centroid.y()) return a.centroid.y() < b.centroid.y();
  return a.centroid.x() < b.centroid.x();
}

// The detector proper; `colors` selects green and/or red. Options already validated.
void Detect(const cv::Mat& bgr, const cv::Rect& roi_in, const FiducialDetectorOptions& options,
            uint8_t colors, FiducialDetections* out) {
  out->green.clear();
  out->red.clear();
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  const cv::Rect roi = roi_in.empty() ? image : (roi_in & image);
  if (roi.empty()) return;

  Workspace& ws = ThreadWorkspace();
  ws.BuildTable(options.min_chroma, options.min_ratio);
  uint16_t thr_g[256], thr_r[256];
  for (int o = 0; o < 256; ++o) {
    thr_g[o] = (colors & kGreenBit) ? ws.thr[o] : kNever;
    thr_r[o] = (colors & kRedBit) ? ws.thr[o] : kNever;
  }

  const Prefilter prefilter(options.min_chroma, options.min_ratio, colors);
  const int w = roi.width;
  ws.cls.resize(w);
  ws.wt.resize(w);
  ws.runs.clear();
  ws.parent.clear();
  uint8_t* cls = ws.cls.data();
  uint8_t* wt = ws.wt.data();
  int prev_begin = 0, prev_end = 0;

  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    if (!ClassifyRow(bgr.ptr<uint8_t>(y) + 3 * roi.x, w, prefilter, thr_g, thr_r, cls, wt)) {
      prev_begin = prev_end = static_cast<int>(ws.runs.size());  // no runs in this row
      continue;
    }
    // Runs of this row.
    const int cur_begin = static_cast<int>(ws.runs.size());
    int i = 0;
    while (i < w) {
      while (i + 8 <= w) {
        uint64_t word;
        std::memcpy(&word, cls + i, 8);
        if (word != 0) break;
        i += 8;
      }
      while (i < w && cls[i] == 0) ++i;
      if (i >= w) break;
      const uint8_t c = cls[i];
      const int start = i;
      int32_t sw = 0;
      int64_t swx = 0;
      for (; i < w && cls[i] == c; ++i) {
        sw += wt[i];
        swx += static_cast<int64_t>(wt[i]) * i;
      }
      ws.parent.push_back(static_cast<int32_t>(ws.runs.size()));
      ws.runs.push_back(
          Run{roi.x + start, roi.x + i - 1, y, sw, swx + static_cast<int64_t>(sw) * roi.x, c});
    }
    const int cur_end = static_cast<int>(ws.runs.size());
    // Merge with the touching runs of the previous row (8-connectivity).
    int k = prev_begin;
    for (int j = cur_begin; j < cur_end; ++j) {
      const Run& cr = ws.runs[j];
      while (k < prev_end && ws.runs[k].x1 < cr.x0 - 1) ++k;
      for (int m = k; m < prev_end && ws.runs[m].x0 <= cr.x1 + 1; ++m)
        if (ws.runs[m].color == cr.color) ws.Union(j, m);
    }
    prev_begin = cur_begin;
    prev_end = cur_end;
  }

  // Components: sums over their runs.
  const int n = static_cast<int>(ws.runs.size());
  ws.comp_of_root.assign(n, -1);
  ws.comps.clear();
  for (int j = 0; j < n; ++j) {
    const Run& r = ws.runs[j];
    const int32_t root = ws.Find(j);
    int32_t& ci = ws.comp_of_root[root];
    if (ci < 0) {
      ci = static_cast<int32_t>(ws.comps.size());
      ws.comps.push_back(Component{0, 0, 0, 0, r.x0, r.x1, r.y, r.y, r.color});
    }
    Component& c = ws.comps[ci];
    c.area += r.x1 - r.x0 + 1;
    c.sum_w += r.sum_w;
    c.sum_wx += r.sum_wx;
    c.sum_wy += static_cast<int64_t>(r.sum_w) * r.y;
    c.x0 = std::min(c.x0, r.x0);
    c.x1 = std::max(c.x1, r.x1);
    c.y0 = std::min(c.y0, r.y);
    c.y1 = std::max(c.y1, r.y);
  }
  for (const Component& c : ws.comps) {
    if (c.area < options.min_area_px || c.area > options.max_area_px || c.sum_w <= 0) continue;
    ColorBlob blob;
    const double sw = static_cast<double>(c.sum_w);
    blob.centroid =
        Eigen::Vector2d(static_cast<double>(c.sum_wx) / sw, static_cast<double>(c.sum_wy) / sw);
    blob.area_px = static_cast<double>(c.area);
    blob.weight = sw;
    blob.bbox = cv::Rect(c.x0, c.y0, c.x1 - c.x0 + 1, c.y1 - c.y0 + 1);
    (c.color == kGreenBit ? out->green : out->red).push_back(blob);
  }
  for (std::vector<ColorBlob>* list : {&out->green, &out->red}) {
    std::sort(list->begin(), list->end(), HeavierBlob);
    if (static_cast<int>(list->size()) > options.max_candidates)
      list->resize(options.max_candidates);
  }
}

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// True when p0-p1-p2-p3 is a strictly convex quadrilateral with negative (shoelace) orientation.
bool IsConvexNegative(const std::array<Eigen::Vector2d, 4>& p) {
  double scale = 0;
  for (int i = 0; i < 4; ++i) scale = std::max(scale, (p[(i + 1) % 4] - p[i]).squaredNorm());
  const double eps = 1e-9 * scale;
  if (scale <= 0) return false;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d e0 = p[(i + 1) % 4] - p[i];
    const Eigen::Vector2d e1 = p[(i + 2) % 4] - p[(i + 1) % 4];
    if (!(Cross(e0, e1) < -eps)) return false;
  }
  return true;
}

}  // namespace

void FiducialDetectorOptions::Check() const {
  TP_THROW_UNLESS(
      std::isfinite(min_chroma) && min_chroma >= 0,
      "FiducialDetectorOptions.min_chroma = " << min_chroma << ": must be finite and >= 0");
  TP_THROW_UNLESS(
      std::isfinite(min_ratio) && min_ratio >= 1,
      "FiducialDetectorOptions.min_ratio = " << min_ratio << ": must be finite and >= 1");
  TP_THROW_UNLESS(min_area_px >= 1,
                  "FiducialDetectorOptions.min_area_px = " << min_area_px << ": must be >= 1");
  TP_THROW_UNLESS(max_area_px >= min_area_px, "FiducialDetectorOptions.max_area_px = "
                                                  << max_area_px
                                                  << ": must be >= min_area_px = " << min_area_px);
  TP_THROW_UNLESS(max_candidates >= 1, "FiducialDetectorOptions.max_candidates = "
                                           << max_candidates << ": must be >= 1");
}

void DetectColorBlobs(const cv::Mat& bgr, const cv::Rect& roi,
                      const FiducialDetectorOptions& options, FiducialDetections* out) {
  CheckImage(bgr, "DetectColorBlobs");
  TP_THROW_UNLESS(out != nullptr, "DetectColorBlobs: null output");
  options.Check();
  Detect(bgr, roi, options, kGreenBit | kRedBit, out);
}

bool OrderTargetFiducials(const FiducialDetections& detections,
                          std::array<Eigen::Vector2d, 4>* ordered, std::string* reason) {
  TP_THROW_UNLESS(ordered != nullptr, "OrderTargetFiducials: null output");
  auto fail = [&](const std::string& why) {
    if (reason) *reason = why;
    return false;
  };
  if (detections.green.empty()) return fail("no green fiducial");
  if (detections.red.size() < 3)
    return fail("only " + std::to_string(detections.red.size()) + " red fiducials, 3 needed");
  // The largest green and the three largest reds (the lists are sorted, but do not rely on it).
  const ColorBlob* green = &detections.green[0];
  for (const ColorBlob& b : detections.green)
    if (HeavierBlob(b, *green)) green = &b;
  std::array<const ColorBlob*, 3> reds{};  // heaviest first
  for (const ColorBlob& b : detections.red) {
    const ColorBlob* x = &b;
    for (const ColorBlob*& slot : reds)
      if (slot == nullptr || HeavierBlob(*x, *slot)) std::swap(slot, x);
  }
  const Eigen::Vector2d c =
      0.25 * (green->centroid + reds[0]->centroid + reds[1]->centroid + reds[2]->centroid);
  auto angle = [&](const Eigen::Vector2d& p) { return std::atan2(p.y() - c.y(), p.x() - c.x()); };
  const double a_green = angle(green->centroid);
  // Negative shoelace area = decreasing angle: order the reds by how far their angle lies below
  // green's.
  std::array<std::pair<double, Eigen::Vector2d>, 3> by_angle;
  for (int i = 0; i < 3; ++i) {
    double d = a_green - angle(reds[i]->centroid);
    while (d <= 0) d += 2 * M_PI;
    while (d > 2 * M_PI) d -= 2 * M_PI;
    by_angle[i] = {d, reds[i]->centroid};
  }
  std::sort(by_angle.begin(), by_angle.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::array<Eigen::Vector2d, 4> p = {green->centroid, by_angle[0].second, by_angle[1].second,
                                      by_angle[2].second};
  if (!IsConvexNegative(p)) return fail("the four fiducials do not form a convex quadrilateral");
  *ordered = p;
  if (reason) reason->clear();
  return true;
}

// ---------------------------------------------------------------------------------------------------

const char* TargetStateName(TargetState s) {
  switch (s) {
    case TargetState::kLost:
      return "lost";
    case TargetState::kAcquired:
      return "acquired";
    case TargetState::kTracking:
      return "tracking";
    case TargetState::kPredicting:
      return "predicting";
  }
  return "unknown";
}

void TrackerOptions::Check() const {
  detector.Check();
  TP_THROW_UNLESS(detector.max_candidates >= 3, "TrackerOptions.detector.max_candidates = "
                                                    << detector.max_candidates
                                                    << ": must be >= 3 (three red fiducials)");
  TP_THROW_UNLESS(std::isfinite(alpha) && alpha > 0 && alpha <= 1,
                  "TrackerOptions.alpha = " << alpha << ": must be in (0, 1]");
  TP_THROW_UNLESS(std::isfinite(beta) && beta >= 0 && beta < 2,
                  "TrackerOptions.beta = " << beta << ": must be in [0, 2)");
  TP_THROW_UNLESS(max_predicted_frames >= 0, "TrackerOptions.max_predicted_frames = "
                                                 << max_predicted_frames << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(min_window_px) && min_window_px > 0,
                  "TrackerOptions.min_window_px = " << min_window_px << ": must be finite and > 0");
  TP_THROW_UNLESS(std::isfinite(window_velocity_factor) && window_velocity_factor >= 0,
                  "TrackerOptions.window_velocity_factor = " << window_velocity_factor
                                                             << ": must be finite and >= 0");
}

FiducialTracker::FiducialTracker(const TrackerOptions& options) : options_(options) {
  options_.Check();
  Reset();
}

void FiducialTracker::Reset() {
  stats_ = TrackerStats{};
  state_ = TrackerOutput{};
  frame_ = 0;
}

namespace {

// The blob of `list` whose centroid is nearest to `x`, or null.
const ColorBlob* Nearest(const std::vector<ColorBlob>& list, const Eigen::Vector2d& x) {
  const ColorBlob* best = nullptr;
  double best_d = std::numeric_limits<double>::infinity();
  for (const ColorBlob& b : list) {
    const double d = (b.centroid - x).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = &b;
    }
  }
  return best;
}

// True when `bbox` touches a side of `window` that is not a side of the image (the blob may be
// cut).
bool TouchesInnerBorder(const cv::Rect& bbox, const cv::Rect& window, const cv::Size& image) {
  return (bbox.x == window.x && window.x > 0) || (bbox.y == window.y && window.y > 0) ||
         (bbox.br().x == window.br().x && window.br().x < image.width) ||
         (bbox.br().y == window.br().y && window.br().y < image.height);
}

// The image motion of the target from the predicted to the measured fiducials, to carry an unseen
// fiducial along: affine from three points, similarity from two, translation from one.
struct MotionMap {
  bool valid = false;
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  Eigen::Vector2d Apply(const Eigen::Vector2d& p) const { return A * p + t; }
};

MotionMap FitMotion(const std::array<Eigen::Vector2d, 4>& predicted,
                    const std::array<Eigen::Vector2d, 4>& measured,
                    const std::array<bool, 4>& found) {
  MotionMap m;
  int idx[4], n = 0;
  for (int i = 0; i < 4; ++i)
    if (found[i]) idx[n++] = i;
  if (n == 0 || n == 4) return m;
  if (n == 3) {
    const Eigen::Vector2d& p0 = predicted[idx[0]];
    Eigen::Matrix2d P, Z;
    P << predicted[idx[1]] - p0, predicted[idx[2]] - p0;
    Z << measured[idx[1]] - measured[idx[0]], measured[idx[2]] - measured[idx[0]];
    const double scale = P.col(0).squaredNorm() + P.col(1).squaredNorm();
    if (std::abs(P.determinant()) > 1e-3 * scale) {
      m.A = Z * P.inverse();
      m.t = measured[idx[0]] - m.A * p0;
      m.valid = true;
      return m;
    }
  }
  if (n >= 2) {
    const Eigen::Vector2d dp = predicted[idx[1]] - predicted[idx[0]];
    const Eigen::Vector2d dz = measured[idx[1]] - measured[idx[0]];
    if (dp.squaredNorm() > 1.0) {
      // z = s p + t with s = dz / dp as complex numbers.
      const double d = dp.squaredNorm();
      const double a = (dz.x() * dp.x() + dz.y() * dp.y()) / d,
                   b = (dz.y() * dp.x() - dz.x() * dp.y()) / d;
      m.A << a, -b, b, a;
      m.t = measured[idx[0]] - m.A * predicted[idx[0]];
      m.valid = true;
      return m;
    }
  }
  m.A.setIdentity();
  m.t = measured[idx[0]] - predicted[idx[0]];
  m.valid = true;
  return m;
}

}  // namespace

void FiducialTracker::Process(const cv::Mat& bgr, TrackerOutput* out) {
  CheckImage(bgr, "FiducialTracker::Process");
  TP_THROW_UNLESS(out != nullptr, "FiducialTracker::Process: null output");
  TrackerOutput& s = state_;
  s.frame = frame_++;
  s.full_search = false;
  ++stats_.frames;
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  const cv::Size image_size(bgr.cols, bgr.rows);

  if (s.state == TargetState::kLost) {
    // Whole-image search.
    s.full_search = true;
    ++stats_.full_searches;
    Detect(bgr, image, options_.detector, kGreenBit | kRedBit, &scratch_);
    std::array<Eigen::Vector2d, 4> pts;
    if (OrderTargetFiducials(scratch_, &pts, nullptr)) {
      s.state = TargetState::kAcquired;
      for (int i = 0; i < 4; ++i) {
        FiducialTrack& f = s.fiducials[i];
        f.position = f.measurement = pts[i];
        f.velocity.setZero();
        f.measured = true;
        f.frames_unseen = 0;
        f.window = image;
        s.points[i] = pts[i];
      }
    } else {
      // Not found: the points stay at the last found position.
      for (FiducialTrack& f : s.fiducials) {
        f.measured = false;
        f.window = image;
      }
    }
  } else {
    // Windowed search around each prediction.
    std::array<Eigen::Vector2d, 4> predicted, measured;
    std::array<bool, 4> found{};
    for (int i = 0; i < 4; ++i) {
      FiducialTrack& f = s.fiducials[i];
      predicted[i] = f.position + f.velocity;
      const double half = std::min(
          1e6, options_.min_window_px + options_.window_velocity_factor * f.velocity.norm());
      const Eigen::Vector2d& xp = predicted[i];
      cv::Rect window;
      if (std::isfinite(xp.x()) && std::isfinite(xp.y()) && std::abs(xp.x()) < 1e7 &&
          std::abs(xp.y()) < 1e7) {
        const int x0 = static_cast<int>(std::floor(xp.x() - half)),
                  x1 = static_cast<int>(std::ceil(xp.x() + half));
        const int y0 = static_cast<int>(std::floor(xp.y() - half)),
                  y1 = static_cast<int>(std::ceil(xp.y() + half));
        window = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) & image;
      }
      f.window = window;
      if (window.empty()) continue;
      const uint8_t color = i == 0 ? kGreenBit : kRedBit;
      Detect(bgr, window, options_.detector, color, &scratch_);
      const std::vector<ColorBlob>& list = i == 0 ? scratch_.green : scratch_.red;
      const ColorBlob* blob = Nearest(list, xp);
      if (blob == nullptr) continue;
      if (TouchesInnerBorder(blob->bbox, window, image_size)) {
        // The window cut the blob: search again in a window that holds it with a margin.
        const int margin = std::max(blob->bbox.width, blob->bbox.height);
        const cv::Rect bigger =
            (window | cv::Rect(blob->bbox.x - margin, blob->bbox.y - margin,
                               blob->bbox.width + 2 * margin, blob->bbox.height + 2 * margin)) &
            image;
        f.window = bigger;
        Detect(bgr, bigger, options_.detector, color, &scratch_);
        blob = Nearest(i == 0 ? scratch_.green : scratch_.red, xp);
        if (blob == nullptr) continue;
      }
      measured[i] = blob->centroid;
      found[i] = true;
    }
    // Two red windows that picked the same blob: the fiducial predicted farther from it goes
    // unseen.
    for (int i = 1; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j)
        if (found[i] && found[j] && (measured[i] - measured[j]).norm() < 2.0) {
          const bool drop_i =
              (measured[i] - predicted[i]).norm() > (measured[j] - predicted[j]).norm();
          found[drop_i ? i : j] = false;
        }
    // Where the measured fiducials say an unseen one went.
    MotionMap map;
    if (options_.predict_unseen_from_measured) map = FitMotion(predicted, measured, found);
    bool all_measured = true, exceeded = false;
    for (int i = 0; i < 4; ++i) {
      FiducialTrack& f = s.fiducials[i];
      f.measured = found[i];
      if (found[i] || map.valid) {
        const Eigen::Vector2d z = found[i] ? measured[i] : map.Apply(predicted[i]);
        const Eigen::Vector2d r = z - predicted[i];
        f.position = predicted[i] + options_.alpha * r;
        f.velocity += options_.beta * r;
      } else {
        f.position = predicted[i];
      }
      if (found[i]) {
        f.measurement = measured[i];
        f.frames_unseen = 0;
      } else {
        ++f.frames_unseen;
        all_measured = false;
        if (f.frames_unseen > options_.max_predicted_frames) exceeded = true;
      }
    }
    std::array<Eigen::Vector2d, 4> pts;
    for (int i = 0; i < 4; ++i) {
      const FiducialTrack& f = s.fiducials[i];
      pts[i] = (options_.output_filtered || !f.measured) ? f.position : f.measurement;
    }
    // A quadrilateral that is not convex with the expected orientation means a fiducial was
    // confused.
    if (exceeded || !IsConvexNegative(pts)) {
      s.state = TargetState::kLost;
    } else {
      s.state = all_measured ? TargetState::kTracking : TargetState::kPredicting;
      s.points = pts;
    }
  }

  switch (s.state) {
    case TargetState::kLost:
      ++stats_.lost;
      break;
    case TargetState::kAcquired:
      ++stats_.acquired;
      break;
    case TargetState::kTracking:
      ++stats_.tracked;
      break;
    case TargetState::kPredicting:
      ++stats_.predicted;
      break;
  }
  *out = s;
}

}  // namespace tp::station
