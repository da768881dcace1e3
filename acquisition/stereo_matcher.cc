#include "acquisition/stereo_matcher.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>

#include "core/check.h"

// The kernels are compiled for AVX2 as well as the baseline; the loader picks one (GCC ifunc).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define TP_KERNEL __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define TP_KERNEL
#endif

namespace tp::acq {
namespace {

constexpr int kPhases = 8;           // 1/8-pixel phases for partner 1
constexpr float kCostScale = 256.f;  // cost units per unit of (1 - score)
constexpr uint16_t kBigCost = 16000;

int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// Horizontal window sums box[x] = cs[x] + ... + cs[x + w - 1] for n outputs, by doubling (each
// pass is a vectorised add): tmp and tmp2 need n + w entries.
TP_KERNEL void WindowSums(const int32_t* cs, int w, int n, int32_t* box, int32_t* tmp,
                          int32_t* tmp2) {
  // s holds sums of 2^k consecutive entries, valid for x < n + w - 2^k.
  const int32_t* src = cs;
  int span = 1, offset = 0, len = n + w - 1;
  bool started = false;
  int32_t* bufs[2] = {tmp, tmp2};
  int which = 0;
  for (int bits = w; bits; bits >>= 1) {
    if (bits & 1) {
      if (!started) {
        for (int x = 0; x < n; ++x) box[x] = src[x + offset];
        started = true;
      } else {
        for (int x = 0; x < n; ++x) box[x] += src[x + offset];
      }
      offset += span;
    }
    if (bits >> 1) {
      int32_t* dst = bufs[which];
      which ^= 1;
      len -= span;
      for (int x = 0; x < len; ++x) dst[x] = src[x] + src[x + span];
      src = dst;
      span *= 2;
    }
  }
}

TP_KERNEL void ToFloat(const int32_t* __restrict in, int n, float* __restrict out) {
  for (int x = 0; x < n; ++x) out[x] = static_cast<float>(in[x]);
}

// Window sums of an 8-bit image and of its square (w x w, centred), for every pixel at least w/2
// from the border (the border of the outputs is not written). Own implementation so that nothing
// is allocated per frame; col/colsq/scratch need 4 * width + 2 * w entries.
void BoxSums(const uint8_t* img, int stride, int width, int height, int w, float* sum, float* sqsum,
             int out_stride, int32_t* col, int32_t* colsq, int32_t* scratch) {
  const int h = w / 2;
  const int n = width - 2 * h;
  // The border (no full window) is zero.
  for (int y = 0; y < height; ++y) {
    float* s = sum + y * out_stride;
    float* q = sqsum + y * out_stride;
    if (y < h || y + h >= height) {
      std::fill(s, s + width, 0.f);
      std::fill(q, q + width, 0.f);
    } else {
      std::fill(s, s + std::min(h, width), 0.f);
      std::fill(q, q + std::min(h, width), 0.f);
      std::fill(s + std::max(width - h, 0), s + width, 0.f);
      std::fill(q + std::max(width - h, 0), q + width, 0.f);
    }
  }
  if (n <= 0 || height < w) return;
  std::memset(col, 0, sizeof(int32_t) * width);
  std::memset(colsq, 0, sizeof(int32_t) * width);
  for (int j = 0; j < w; ++j) {
    const uint8_t* r = img + j * stride;
    for (int x = 0; x < width; ++x) {
      col[x] += r[x];
      colsq[x] += r[x] * r[x];
    }
  }
  int32_t* box = scratch;
  int32_t* t1 = scratch + width;
  int32_t* t2 = t1 + width + w;
  for (int y = h; y + h < height; ++y) {
    if (y > h) {
      const uint8_t* add = img + (y + h) * stride;
      const uint8_t* sub = img + (y - h - 1) * stride;
      for (int x = 0; x < width; ++x) {
        col[x] += add[x] - sub[x];
        colsq[x] += add[x] * add[x] - sub[x] * sub[x];
      }
    }
    WindowSums(col, w, n, box, t1, t2);
    ToFloat(box, n, sum + y * out_stride + h);
    WindowSums(colsq, w, n, box, t1, t2);
    ToFloat(box, n, sqsum + y * out_stride + h);
  }
}

// dst(y, x) = src(y + fy/8, x + fx/8), bilinear in 1/64 fixed point.
TP_KERNEL void PhaseShift(const uint8_t* src, int stride, int width, int height, int fx, int fy,
                          uint8_t* dst, int dst_stride) {
  const int w00 = (kPhases - fx) * (kPhases - fy), w01 = fx * (kPhases - fy);
  const int w10 = (kPhases - fx) * fy, w11 = fx * fy;
  for (int y = 0; y < height; ++y) {
    const uint8_t* a = src + y * stride;
    const uint8_t* b = src + std::min(y + 1, height - 1) * stride;
    uint8_t* o = dst + y * dst_stride;
    for (int x = 0; x + 1 < width; ++x)
      o[x] = static_cast<uint8_t>(
          (w00 * a[x] + w01 * a[x + 1] + w10 * b[x] + w11 * b[x + 1] + 32) >> 6);
    o[width - 1] = a[width - 1];
  }
}

// cs[x] += sign * r[x] * p[x] over n columns.
TP_KERNEL void AccumulateProducts(const uint8_t* r, const uint8_t* p, int n, int sign,
                                  int32_t* cs) {
  if (sign > 0) {
    for (int x = 0; x < n; ++x) cs[x] += static_cast<int32_t>(r[x]) * p[x];
  } else {
    for (int x = 0; x < n; ++x) cs[x] -= static_cast<int32_t>(r[x]) * p[x];
  }
}

TP_KERNEL void UpdateProducts(const uint8_t* __restrict r_add, const uint8_t* __restrict p_add,
                              const uint8_t* __restrict r_sub, const uint8_t* __restrict p_sub,
                              int n, int32_t* __restrict cs) {
  for (int x = 0; x < n; ++x)
    cs[x] += static_cast<int32_t>(r_add[x]) * p_add[x] - static_cast<int32_t>(r_sub[x]) * p_sub[x];
}

// score[x] = NCC of one pair for n pixels from its window product sums.
TP_KERNEL void PairScore(const int32_t* __restrict box, int w, const float* __restrict sr,
                         const float* __restrict srr, const float* __restrict sp,
                         const float* __restrict spp, int n, float* __restrict score) {
  const float nw = static_cast<float>(w * w);
  for (int x = 0; x < n; ++x) {
    const float cov = nw * static_cast<float>(box[x]) - sr[x] * sp[x];
    const float den = (nw * srr[x] - sr[x] * sr[x]) + (nw * spp[x] - sp[x] * sp[x]);
    // No division under a condition (it would keep the loop scalar): divide by a safe value.
    const float s = 2.f * cov / std::max(den, 1.f);
    score[x] = den > 1.f ? s : 0.f;
  }
}

// Mean of the scores of the pairs that see the pixel at every disparity [full_lo, full_hi), so
// that every hypothesis is scored by the same cameras; the worst score (-1) where no pair does.
TP_KERNEL void CombineScores(float* __restrict sc, const float* __restrict s1, int n,
                             const int* full_lo, const int* full_hi) {
  const int a0 = full_lo[0], b0 = std::max(full_hi[0], a0), a1 = full_lo[1],
            b1 = std::max(full_hi[1], a1);
  // Pair 0 only where pair 1 does not see; pair 1 only where pair 0 does not; the mean where both
  // do.
  for (int x = 0; x < n; ++x) {
    const bool v0 = x >= a0 && x < b0;
    const bool v1 = x >= a1 && x < b1;
    if (!v0) sc[x] = v1 ? s1[x] : -1.f;
  }
  const int lo = std::max(a0, a1), hi = std::min(b0, b1);
  for (int x = lo; x < hi; ++x) sc[x] = 0.5f * (sc[x] + s1[x]);
}

// Best score per partner-0 pixel xr over disparities, from the left view's row: d at offset shift.
TP_KERNEL void UpdateRightBest(const float* __restrict sc, int shift, int d, int n,
                               float* __restrict best, int32_t* __restrict arg) {
  for (int xr = 0; xr + shift < n; ++xr) {
    const float v = sc[xr + shift];
    const bool better = v > best[xr];
    best[xr] = better ? v : best[xr];
    arg[xr] = better ? d : arg[xr];
  }
}

// Running best over disparities, vectorised over x.
TP_KERNEL void UpdateBest(const float* __restrict sc, int d, int n, float* __restrict best,
                          int32_t* __restrict arg) {
  for (int x = 0; x < n; ++x) {
    const bool better = sc[x] > best[x];
    best[x] = better ? sc[x] : best[x];
    arg[x] = better ? d : arg[x];
  }
}

// Best score of another peak: local maxima over d more than one step from the best (a second
// peak, not the best's own shoulder). prev/next: the rows of d - 1 and d + 1 (nullptr at the ends).
TP_KERNEL void UpdateSecond(const float* __restrict sc, const float* __restrict prev,
                            const float* __restrict next, int d, int n,
                            const int32_t* __restrict arg, float* __restrict second) {
  for (int x = 0; x < n; ++x) {
    const int diff = d - arg[x];
    const float p = prev ? prev[x] : -3.f, q = next ? next[x] : -3.f;
    const float ok = static_cast<float>(((diff > 1) | (diff < -1)) & (sc[x] >= p) & (sc[x] >= q));
    const float candidate = ok * (sc[x] + 3.f) - 3.f;
    second[x] = std::max(second[x], candidate);
  }
}

// One step of a semi-global path: L = C + min(Lp, Lp[d+-1] + P1, min Lp + P2) - min Lp.
// prev has one sentinel on each side (prev[-1], prev[D]); returns min over d of L.
TP_KERNEL uint16_t PathStep(const uint16_t* cost, const uint16_t* prev, uint16_t prev_min, int D,
                            int p1, int p2, uint16_t* out, uint16_t* agg) {
  const int big = prev_min + p2;
  uint16_t m = 0xFFFF;
  for (int d = 0; d < D; ++d) {
    int v = prev[d];
    const int nb = std::min(prev[d - 1], prev[d + 1]) + p1;
    v = std::min(v, nb);
    v = std::min(v, big);
    const uint16_t l = static_cast<uint16_t>(cost[d] + v - prev_min);
    out[d] = l;
    agg[d] = static_cast<uint16_t>(agg[d] + l);
    m = std::min(m, l);
  }
  return m;
}

// GCC vector extensions: 32 disparities of uint16 per operation, compiled for each clone's
// widest registers (one AVX-512 register, two AVX2 or four SSE2 ones).
// (The helpers are always inlined into the kernels, so GCC's note on the vector ABI does not
// apply; it is silenced for the whole file as GCC emits it where the clones are generated.)
#pragma GCC diagnostic ignored "-Wpsabi"
typedef uint16_t U16x32 __attribute__((vector_size(64)));
[[gnu::always_inline]] inline U16x32 Load32(const uint16_t* p) {
  U16x32 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
[[gnu::always_inline]] inline void Store32(uint16_t* p, U16x32 v) { std::memcpy(p, &v, sizeof(v)); }
[[gnu::always_inline]] inline U16x32 Min32(U16x32 a, U16x32 b) { return a < b ? a : b; }
[[gnu::always_inline]] inline uint16_t HorizontalMin32(U16x32 v) {
  typedef int16_t I16x32 __attribute__((vector_size(64)));
  const I16x32 m16 = {16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31,
                      0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  10, 11, 12, 13, 14, 15};
  const I16x32 m8 = {8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7,
                     8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7};
  const I16x32 m4 = {4, 5, 6, 7, 0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3,
                     4, 5, 6, 7, 0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3};
  const I16x32 m2 = {2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1,
                     2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1};
  const I16x32 m1 = {1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0,
                     1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0};
  v = Min32(v, __builtin_shuffle(v, m16));
  v = Min32(v, __builtin_shuffle(v, m8));
  v = Min32(v, __builtin_shuffle(v, m4));
  v = Min32(v, __builtin_shuffle(v, m2));
  v = Min32(v, __builtin_shuffle(v, m1));
  return v[0];
}

// The four paths of one pass at one pixel, fused (the cost is read and the aggregate written
// once): PathStep's rule on each path k from q[k] (sentinels at [-1] and [D]) with its previous
// minimum qm[k] and large-jump bound big[k] = qm[k] + P2, into o[k] with its minimum in mins[k].
// A path without a predecessor passes a zero row with qm = 0, which gives L = C (PathStart).
// first: the aggregate is set (the pass that visits the pixel first) rather than added to.
// The arithmetic is PathStep's in uint16 (no value exceeds kBigCost + P1).
TP_KERNEL void PathSteps4(const uint16_t* c, const uint16_t* const* q, const int* qm,
                          const int* big, int D, int p1, bool first, uint16_t* const* o,
                          uint16_t* agg, uint16_t* mins) {
  uint16_t n[4] = {0xFFFF, 0xFFFF, 0xFFFF, 0xFFFF};
  int d = 0;
  if (D >= 32) {
    U16x32 vn[4];
    for (int k = 0; k < 4; ++k) vn[k] = U16x32{} + static_cast<uint16_t>(0xFFFF);
    for (; d + 32 <= D; d += 32) {
      const U16x32 cd = Load32(c + d);
      U16x32 sum = first ? U16x32{} : Load32(agg + d);
      for (int k = 0; k < 4; ++k) {
        const uint16_t* qk = q[k] + d;
        U16x32 v =
            Min32(Load32(qk), Min32(Load32(qk - 1), Load32(qk + 1)) + static_cast<uint16_t>(p1));
        v = Min32(v, U16x32{} + static_cast<uint16_t>(big[k]));
        const U16x32 l = cd + v - static_cast<uint16_t>(qm[k]);
        Store32(o[k] + d, l);
        sum += l;
        vn[k] = Min32(vn[k], l);
      }
      Store32(agg + d, sum);
    }
    for (int k = 0; k < 4; ++k) n[k] = HorizontalMin32(vn[k]);
  }
  for (; d < D; ++d) {
    uint16_t sum = first ? 0 : agg[d];
    for (int k = 0; k < 4; ++k) {
      const uint16_t* qk = q[k];
      uint16_t v = std::min(qk[d], static_cast<uint16_t>(std::min(qk[d - 1], qk[d + 1]) + p1));
      v = std::min(v, static_cast<uint16_t>(big[k]));
      const uint16_t l = static_cast<uint16_t>(c[d] + v - qm[k]);
      o[k][d] = l;
      sum = static_cast<uint16_t>(sum + l);
      n[k] = std::min(n[k], l);
    }
    agg[d] = sum;
  }
  for (int k = 0; k < 4; ++k) mins[k] = n[k];
}

TP_KERNEL uint16_t PathStart(const uint16_t* cost, int D, uint16_t* out, uint16_t* agg) {
  uint16_t m = 0xFFFF;
  for (int d = 0; d < D; ++d) {
    out[d] = cost[d];
    agg[d] = static_cast<uint16_t>(agg[d] + cost[d]);
    m = std::min(m, cost[d]);
  }
  return m;
}

// Invalidates 4-connected blobs of similar disparity (neighbours within max_diff) smaller than
// max_size pixels inside rect: isolated wrong matches (as cv::filterSpeckles does for OpenCV's
// matchers). label and stack are caller-owned scratch (rect-sized), so nothing is allocated.
int64_t RemoveSpeckles(cv::Mat* disp, const cv::Rect& rect, int max_size, float max_diff,
                       std::vector<int32_t>* label, std::vector<int32_t>* stack) {
  const int W = rect.width, H = rect.height;
  const size_t n = static_cast<size_t>(W) * H;
  if (label->size() < n) label->resize(n);
  if (stack->size() < n) stack->resize(n);
  std::fill(label->begin(), label->begin() + n, 0);
  // Pixel i = y * W + x of the rect is base[y * stride + x] (no division per neighbour).
  float* base = disp->ptr<float>(rect.y) + rect.x;
  const ptrdiff_t stride = static_cast<ptrdiff_t>(disp->step1());
  auto at = [&](int x, int y) -> float& { return base[y * stride + x]; };
  int32_t* lab = label->data();
  int32_t* stk = stack->data();
  int32_t next = 0;
  int64_t removed = 0;
  for (int sy = 0; sy < H; ++sy) {
    for (int sx = 0; sx < W; ++sx) {
      const int start = sy * W + sx;
      if (lab[start] != 0 || at(sx, sy) < 0) continue;
      ++next;
      int top = 0, count = 0;
      stk[top++] = start;
      lab[start] = next;
      // The stack doubles as the blob's member list: entries [0, count) are visited members.
      while (count < top) {
        const int i = stk[count++];
        const int y = i / W, x = i - y * W;
        const float v = at(x, y);
        auto visit = [&](int j, int jx, int jy) {
          if (lab[j] != 0) return;
          const float u = at(jx, jy);
          if (u < 0 || std::abs(u - v) > max_diff) return;
          lab[j] = next;
          stk[top++] = j;
        };
        if (x > 0) visit(i - 1, x - 1, y);
        if (x + 1 < W) visit(i + 1, x + 1, y);
        if (y > 0) visit(i - W, x, y - 1);
        if (y + 1 < H) visit(i + W, x, y + 1);
      }
      if (count >= max_size) continue;
      removed += count;
      for (int k = 0; k < count; ++k) {
        const int i = stk[k];
        const int y = i / W;
        at(i - y * W, y) = kInvalidDisparity;
      }
    }
  }
  return removed;
}

// Line-path kernels: one pixel, all disparities (contiguous), as OpenCV's block matcher does.
// cs[d] += r * p[d].
TP_KERNEL void AccumulateLine(int r, const uint8_t* __restrict p, int D, int32_t* __restrict cs) {
  for (int d = 0; d < D; ++d) cs[d] += r * static_cast<int32_t>(p[d]);
}

// box[d] = sum of w column sums (each D long, consecutive).
TP_KERNEL void InitBox(const int32_t* __restrict cs, int w, int D, int32_t* __restrict box) {
  for (int d = 0; d < D; ++d) box[d] = cs[d];
  for (int k = 1; k < w; ++k)
    for (int d = 0; d < D; ++d) box[d] += cs[k * D + d];
}

// Mean NCC of the pairs in use, for all disparities of one pixel; -1 where no pair is in use.
// Argmax key of a score (see ArgMax).
inline int32_t ScoreKey(float score, int d, int mask) {
  const float shifted = score + 2.f;
  int32_t bits;
  std::memcpy(&bits, &shifted, sizeof(bits));
  return (bits & ~mask) | (mask - d);
}

// Returns the disparity index of the best score (ArgMax's rule) as well. var0/var1: the partner
// windows' nw * sum of squares - sum^2 (PartnerVariance). add/sub (nullptr: none): the column
// sums entering and leaving the windows, slid into box0 (add0, sub0) and box1 (add1, sub1) first.
TP_KERNEL int LineScores(int32_t* __restrict box0, int32_t* __restrict box1,
                         const int32_t* __restrict add0, const int32_t* __restrict sub0,
                         const int32_t* __restrict add1, const int32_t* __restrict sub1, float nw,
                         float sr, float srr, const float* __restrict sp0,
                         const float* __restrict var0, const float* __restrict sp1,
                         const float* __restrict var1, bool use0, bool use1, int D, int mask,
                         float* __restrict sc) {
  const float vr = nw * srr - sr * sr;
  int32_t m = 0;
  if (use0 && use1 && add0 && add1) {
    for (int d = 0; d < D; ++d) {
      const int32_t b0 = box0[d] + add0[d] - sub0[d], b1 = box1[d] + add1[d] - sub1[d];
      box0[d] = b0;
      box1[d] = b1;
      const float c0 = nw * static_cast<float>(b0) - sr * sp0[d];
      const float e0 = vr + var0[d];
      const float c1 = nw * static_cast<float>(b1) - sr * sp1[d];
      const float e1 = vr + var1[d];
      // c0 / e0 + c1 / e1 (= the mean of the two 2 cov / (var + var) scores) with one division; a
      // pair without variance contributes 0.
      const float E0 = std::max(e0, 1.f), E1 = std::max(e1, 1.f);
      const float n0 = e0 > 1.f ? c0 * E1 : 0.f, n1 = e1 > 1.f ? c1 * E0 : 0.f;
      sc[d] = (n0 + n1) / (E0 * E1);
      m = std::max(m, ScoreKey(sc[d], d, mask));
    }
    return mask - (m & mask);
  }
  if (add0)
    for (int d = 0; d < D; ++d) box0[d] += add0[d] - sub0[d];
  if (add1)
    for (int d = 0; d < D; ++d) box1[d] += add1[d] - sub1[d];
  if (use0 && use1) {
    for (int d = 0; d < D; ++d) {
      const float c0 = nw * static_cast<float>(box0[d]) - sr * sp0[d];
      const float e0 = vr + var0[d];
      const float c1 = nw * static_cast<float>(box1[d]) - sr * sp1[d];
      const float e1 = vr + var1[d];
      const float E0 = std::max(e0, 1.f), E1 = std::max(e1, 1.f);
      const float n0 = e0 > 1.f ? c0 * E1 : 0.f, n1 = e1 > 1.f ? c1 * E0 : 0.f;
      sc[d] = (n0 + n1) / (E0 * E1);
      m = std::max(m, ScoreKey(sc[d], d, mask));
    }
  } else if (use0 || use1) {
    const int32_t* box = use0 ? box0 : box1;
    const float* sp = use0 ? sp0 : sp1;
    const float* var = use0 ? var0 : var1;
    for (int d = 0; d < D; ++d) {
      const float c = nw * static_cast<float>(box[d]) - sr * sp[d];
      const float e = vr + var[d];
      sc[d] = e > 1.f ? 2.f * c / std::max(e, 1.f) : 0.f;
      m = std::max(m, ScoreKey(sc[d], d, mask));
    }
  } else {
    for (int d = 0; d < D; ++d) sc[d] = -1.f;
    return 0;
  }
  return mask - (m & mask);
}

// var[x] = nw * sqsum[x] - sum[x]^2 (in place over sqsum) for n entries: the partner's window
// variance term of the line kernels, computed once per partner pixel instead of per disparity.
TP_KERNEL void PartnerVariance(const float* __restrict sum, float nw, int n,
                               float* __restrict sqsum) {
  for (int x = 0; x < n; ++x) sqsum[x] = nw * sqsum[x] - sum[x] * sum[x];
}

// The index of the largest score is found with an integer max over keys: the scores (in [-1, 1])
// shifted to [1, 3] have order-preserving bit patterns, whose low bits are replaced by (mask - d),
// so one vectorised max finds value and index together (the smallest d among scores within 2^-14).
// Best score of another peak (a local maximum more than one step from bd). sc[-1] and sc[D] must
// be readable sentinels below any score.
TP_KERNEL float SecondPeak(const float* __restrict sc, int D, int bd) {
  float second = -3.f;
  for (int d = 0; d < D; ++d) {
    const int diff = d - bd;
    const float ok = static_cast<float>(((diff > 1) | (diff < -1)) & (sc[d] >= sc[d - 1]) &
                                        (sc[d] >= sc[d + 1]));
    second = std::max(second, ok * (sc[d] + 3.f) - 3.f);
  }
  return second;
}

// Right view, incrementally: rbv[k] / rba[k] is the best score and its d for partner pixel
// k = x + (D - 1 - d) (relative); sc is pixel x's row, read backwards.
TP_KERNEL void UpdateRightLine(const float* __restrict sc, int D, float* __restrict rbv,
                               int32_t* __restrict rba) {
  for (int k = 0; k < D; ++k) {
    const int d = D - 1 - k;
    const float v = sc[d];
    const bool better = v > rbv[k];
    rbv[k] = better ? v : rbv[k];
    rba[k] = better ? d : rba[k];
  }
}

TP_KERNEL void LineCosts(const float* __restrict sc, int D, uint16_t* __restrict cost) {
  // Round half up: the argument is >= 0 (scores <= 1), so the cast rounds correctly.
  // NOLINTBEGIN(bugprone-incorrect-roundings)
  for (int d = 0; d < D; ++d) cost[d] = static_cast<uint16_t>((1.f - sc[d]) * kCostScale + 0.5f);
  // NOLINTEND(bugprone-incorrect-roundings)
}

// Quality-mode selection kernels over one pixel's aggregated costs (uint16, D <= 1024): keys
// cost << 10 | d make one vectorised integer min find the value and (smallest) index together.
TP_KERNEL int ArgMinCost(const uint16_t* __restrict s, int D) {
  uint32_t m = 0xFFFFFFFFu;
  for (int d = 0; d < D; ++d)
    m = std::min(m, (static_cast<uint32_t>(s[d]) << 10) | static_cast<uint32_t>(d));
  return static_cast<int>(m & 0x3FF);
}

TP_KERNEL int SecondMinCost(const uint16_t* __restrict s, int D, int bd) {
  int m = 0xFFFFF;
  for (int d = 0; d < D; ++d) {
    const int diff = d - bd;
    const int v = (diff > 1) | (diff < -1) ? s[d] : 0xFFFFF;
    m = std::min(m, v);
  }
  return m;
}

// rk[k] = min over contributing pixels of (cost << 10 | d), for partner pixel k = x + D - 1 - d.
TP_KERNEL void UpdateRightMin(const uint16_t* __restrict s, int D, uint32_t* __restrict rk) {
  for (int k = 0; k < D; ++k) {
    const int d = D - 1 - k;
    rk[k] = std::min(rk[k], (static_cast<uint32_t>(s[d]) << 10) | static_cast<uint32_t>(d));
  }
}

// Row kernels of the line path: one call per image row instead of several per pixel.
// Column-sum update of one row for both pairs: pair 0's samples of column xi start at p0[-xi],
// pair 1's at p1 + xi * step1 (a, s: the entering and leaving rows).
TP_KERNEL void UpdateRowLines(const uint8_t* __restrict ref_a, const uint8_t* __restrict ref_s,
                              const uint8_t* pa0, const uint8_t* ps0, const uint8_t* pa1,
                              const uint8_t* ps1, size_t step1, int Wc, int D, bool two,
                              int32_t* __restrict cs0, int32_t* __restrict cs1) {
  for (int xi = 0; xi < Wc; ++xi) {
    const int ra = ref_a[xi], rs = ref_s[xi];
    const uint8_t* __restrict a0 = pa0 - xi;
    const uint8_t* __restrict s0 = ps0 - xi;
    int32_t* __restrict c0 = cs0 + static_cast<size_t>(xi) * D;
    for (int d = 0; d < D; ++d)
      c0[d] += ra * static_cast<int32_t>(a0[d]) - rs * static_cast<int32_t>(s0[d]);
    if (two) {
      const uint8_t* __restrict a1 = pa1 + xi * step1;
      const uint8_t* __restrict s1 = ps1 + xi * step1;
      int32_t* __restrict c1 = cs1 + static_cast<size_t>(xi) * D;
      for (int d = 0; d < D; ++d)
        c1[d] += ra * static_cast<int32_t>(a1[d]) - rs * static_cast<int32_t>(s1[d]);
    }
  }
}

// Sub-pixel offset of the extremum of the parabola through (-1, m), (0, c), (1, p), within
// [-0.5, 0.5]; 0 where the three do not bracket an extremum of the wanted kind.
inline float ParabolaOffset(float m, float c, float p, bool maximum) {
  const float den = m - 2 * c + p;
  if (maximum ? den >= 0 : den <= 0) return 0.f;
  return std::clamp(0.5f * (m - p) / den, -0.5f, 0.5f);
}

// Median of 9 by the classic 19-exchange network (Paeth, Graphics Gems).
inline float Median9(float* p) {
  auto sort2 = [](float& a, float& b) {
    const float lo = std::min(a, b), hi = std::max(a, b);
    a = lo;
    b = hi;
  };
  sort2(p[1], p[2]);
  sort2(p[4], p[5]);
  sort2(p[7], p[8]);
  sort2(p[0], p[1]);
  sort2(p[3], p[4]);
  sort2(p[6], p[7]);
  sort2(p[1], p[2]);
  sort2(p[4], p[5]);
  sort2(p[7], p[8]);
  sort2(p[0], p[3]);
  sort2(p[5], p[8]);
  sort2(p[4], p[7]);
  sort2(p[3], p[6]);
  sort2(p[1], p[4]);
  sort2(p[2], p[5]);
  sort2(p[4], p[7]);
  sort2(p[4], p[2]);
  sort2(p[6], p[4]);
  sort2(p[4], p[2]);
  return p[4];
}

// Median of 9 for n consecutive pixels of three rows (a: above, b: this, c: below, each indexed
// from the pixel left of the first), and the minimum of the 9 (negative: some neighbour invalid).
TP_KERNEL void MedianRow(const float* __restrict a, const float* __restrict b,
                         const float* __restrict c, int n, float* __restrict med,
                         float* __restrict lowest) {
  for (int x = 0; x < n; ++x) {
    float p[9] = {a[x], a[x + 1], a[x + 2], b[x], b[x + 1], b[x + 2], c[x], c[x + 1], c[x + 2]};
    float lo = p[0];
    for (int i = 1; i < 9; ++i) lo = std::min(lo, p[i]);
    lowest[x] = lo;
    med[x] = Median9(p);
  }
}

// Median of the valid values in a 3x3 neighbourhood, for valid centre pixels. Rows where the
// whole neighbourhood is valid take the vectorised network; the rest are done one by one.
void MedianValid3x3(const cv::Mat& in, cv::Mat* out, const cv::Rect& rect,
                    std::vector<float>* scratch) {
  if (scratch->size() < 2 * static_cast<size_t>(rect.width)) scratch->resize(2 * rect.width);
  float* med = scratch->data();
  float* lowest = med + rect.width;
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    float* o = out->ptr<float>(y);
    const bool inner_row = y > rect.y && y + 1 < rect.y + rect.height;
    const int n = rect.width - 2;
    if (inner_row && n > 0) {
      MedianRow(in.ptr<float>(y - 1) + rect.x, in.ptr<float>(y) + rect.x,
                in.ptr<float>(y + 1) + rect.x, n, med, lowest);
    }
    for (int x = rect.x; x < rect.x + rect.width; ++x) {
      const int i = x - rect.x - 1;
      if (inner_row && i >= 0 && i < n && lowest[i] >= 0) {
        o[x] = med[i];
        continue;
      }
      const float c = in.at<float>(y, x);
      if (c < 0) {
        o[x] = kInvalidDisparity;
        continue;
      }
      float v[9];
      int cnt = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        const int yy = y + dy;
        if (yy < rect.y || yy >= rect.y + rect.height) continue;
        const float* row = in.ptr<float>(yy);
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx;
          if (xx < rect.x || xx >= rect.x + rect.width || row[xx] < 0) continue;
          v[cnt++] = row[xx];
        }
      }
      std::nth_element(v, v + cnt / 2, v + cnt);
      o[x] = v[cnt / 2];
    }
  }
}

// The gap filling of StereoOptions::fill_gap inside rect; texture_ok: [y][x] over the rect
// (textureless pixels stay rejected). Returns the number of pixels filled.
int64_t FillGaps(cv::Mat* disp, const cv::Rect& rect, const std::vector<uint8_t>* texture_ok,
                 int max_gap, float range) {
  int64_t filled = 0;
  for (int yi = 0; yi < rect.height; ++yi) {
    float* row = disp->ptr<float>(rect.y + yi) + rect.x;
    const uint8_t* tex = texture_ok->data() + static_cast<size_t>(yi) * rect.width;
    int last = -1;  // the last accepted pixel
    for (int x = 0; x < rect.width; ++x) {
      if (row[x] < 0) {
        if (!tex[x]) last = -1;  // a textureless pixel breaks the run
        continue;
      }
      if (last >= 0 && x - last > 1 && x - last - 1 <= max_gap) {
        const float a = row[last], b = row[x];
        const bool smooth = std::abs(a - b) <= range;
        for (int k = last + 1; k < x; ++k)
          row[k] = smooth
                       ? a + (b - a) * static_cast<float>(k - last) / static_cast<float>(x - last)
                       : std::min(a, b);
        filled += x - last - 1;
      }
      last = x;
    }
  }
  return filled;
}

}  // namespace

double EstimateNoiseSigma(const cv::Mat& grey) {
  TP_THROW_UNLESS(grey.type() == CV_8UC1, "noise estimate: image must be CV_8UC1");
  // Immerkaer's Laplacian-difference operator N (its response to i.i.d. noise has std 6 sigma),
  // with the median absolute response (robust to texture and edges) instead of the mean.
  int64_t hist[4 * 255 * 4 + 1] = {0};
  int64_t count = 0;
  for (int y = 1; y + 1 < grey.rows; ++y) {
    const uint8_t* a = grey.ptr<uint8_t>(y - 1);
    const uint8_t* b = grey.ptr<uint8_t>(y);
    const uint8_t* c = grey.ptr<uint8_t>(y + 1);
    for (int x = 1; x + 1 < grey.cols; ++x) {
      const int r = a[x - 1] - 2 * a[x] + a[x + 1] - 2 * (b[x - 1] - 2 * b[x] + b[x + 1]) +
                    c[x - 1] - 2 * c[x] + c[x + 1];
      ++hist[std::min(std::abs(r), 4 * 255 * 4)];
      ++count;
    }
  }
  if (count == 0) return 0;
  int64_t acc = 0;
  int med = 0;
  while (acc + hist[med] <= count / 2) acc += hist[med++];
  return 1.4826 * med / 6.0;
}

TrinocularMatcher::TrinocularMatcher(const StereoOptions& o) : options_(o) { options_.Check(); }

size_t TrinocularMatcher::buffer_bytes() const {
  size_t b = ref_pad_.total() + (ref_sum_.total() + ref_sqsum_.total()) * 4;
  for (int k = 0; k < 2; ++k)
    for (size_t i = 0; i < phase_img_[k].size(); ++i)
      b += phase_img_[k][i].total() + (phase_sum_[k][i].total() + phase_sqsum_[k][i].total()) * 4;
  b += colsum_.capacity() * 4 + score_row_.capacity() * 4 + right_best_.capacity() * 4 +
       right_arg_.capacity() * 4 + cost_vol_.capacity() * 2 + agg_vol_.capacity() * 2 +
       texture_ok_.capacity() + raw_disp_.total() * 4;
  for (int k = 0; k < 4; ++k) b += (path_prev_[k].capacity() + path_cur_[k].capacity()) * 2;
  return b;
}

void TrinocularMatcher::Prepare(const cv::Mat& ref, const cv::Mat& p0, const cv::Mat& p1,
                                const Eigen::Vector2d& shift1) {
  TP_THROW_UNLESS(!ref.empty() && ref.type() == CV_8UC1, "stereo: reference image must be CV_8UC1");
  TP_THROW_UNLESS(p0.type() == CV_8UC1 && p0.size() == ref.size(),
                  "stereo: partner 0 image must be CV_8UC1 of the reference's size "
                      << ref.cols << "x" << ref.rows);
  const bool use1 = options_.use_partner1 && !p1.empty();
  if (use1)
    TP_THROW_UNLESS(p1.type() == CV_8UC1 && p1.size() == ref.size(),
                    "stereo: partner 1 image must be CV_8UC1 of the reference's size "
                        << ref.cols << "x" << ref.rows);
  if (use1) CheckPartnerShift(shift1);
  num_pairs_ = use1 ? 2 : 1;
  size_ = ref.size();
  const int D = options_.num_disparities, dmin = options_.min_disparity, h = options_.window / 2;
  // Per pair and disparity: phase and integer offset of the partner sample (p - d * shift).
  int max_off = dmin + D;
  for (int k = 0; k < num_pairs_; ++k) {
    const Eigen::Vector2d s = k == 0 ? Eigen::Vector2d(1, 0) : shift1;
    d_phase_[k].resize(D);
    d_ox_[k].resize(D);
    d_oy_[k].resize(D);
    phase_key_[k].clear();
    for (int d = 0; d < D; ++d) {
      const int qx8 = static_cast<int>(std::lround(-(dmin + d) * s.x() * kPhases));
      const int qy8 = static_cast<int>(std::lround(-(dmin + d) * s.y() * kPhases));
      const int ix = FloorDiv(qx8, kPhases), iy = FloorDiv(qy8, kPhases);
      const int key = (qx8 - ix * kPhases) * kPhases + (qy8 - iy * kPhases);
      auto it = std::find(phase_key_[k].begin(), phase_key_[k].end(), key);
      if (it == phase_key_[k].end()) {
        phase_key_[k].push_back(key);
        it = phase_key_[k].end() - 1;
      }
      d_phase_[k][d] = static_cast<int>(it - phase_key_[k].begin());
      d_ox_[k][d] = ix;
      d_oy_[k][d] = iy;
      max_off = std::max({max_off, std::abs(ix) + 1, std::abs(iy) + 1});
    }
  }
  pad_ = max_off + h + 2;
  const int pw = size_.width + 2 * pad_, ph = size_.height + 2 * pad_;
  std::vector<int32_t>& tmp = colsum_;  // reused as column scratch here
  if (tmp.size() < 6 * static_cast<size_t>(pw) + 64) tmp.resize(6 * pw + 64);
  auto pad_into = [&](const cv::Mat& src, cv::Mat* dst) {
    dst->create(ph, pw, CV_8UC1);
    // Zero border, image in the middle (no allocation once sized).
    for (int y = 0; y < ph; ++y) {
      uint8_t* row = dst->ptr<uint8_t>(y);
      if (y < pad_ || y >= pad_ + size_.height) {
        std::memset(row, 0, pw);
      } else {
        std::memset(row, 0, pad_);
        std::memcpy(row + pad_, src.ptr<uint8_t>(y - pad_), size_.width);
        std::memset(row + pad_ + size_.width, 0, pw - pad_ - size_.width);
      }
    }
  };
  auto sums = [&](const cv::Mat& img, cv::Mat* s, cv::Mat* q) {
    s->create(ph, pw, CV_32FC1);
    q->create(ph, pw, CV_32FC1);
    BoxSums(img.ptr<uint8_t>(), static_cast<int>(img.step), pw, ph, options_.window,
            s->ptr<float>(), q->ptr<float>(), static_cast<int>(s->step / sizeof(float)), tmp.data(),
            tmp.data() + pw, tmp.data() + 2 * pw);
  };
  use_lines_ = !options_.general_path &&
               (num_pairs_ == 1 ||
                (std::abs(shift1.x()) < 1e-9 && std::abs(std::abs(shift1.y()) - 1.0) < 1e-9));
  line_sign_ = num_pairs_ == 2 ? (shift1.y() > 0 ? 1 : -1) : 0;
  pad_into(ref, &ref_pad_);
  sums(ref_pad_, &ref_sum_, &ref_sqsum_);
  const int tw = options_.texture_window > 0 ? options_.texture_window : options_.window;
  tex_sum_.create(ph, pw, CV_32FC1);
  tex_sqsum_.create(ph, pw, CV_32FC1);
  BoxSums(ref_pad_.ptr<uint8_t>(), static_cast<int>(ref_pad_.step), pw, ph, tw,
          tex_sum_.ptr<float>(), tex_sqsum_.ptr<float>(),
          static_cast<int>(tex_sum_.step / sizeof(float)), tmp.data(), tmp.data() + pw,
          tmp.data() + 2 * pw);
  for (int k = 0; k < num_pairs_; ++k) {
    const size_t np = phase_key_[k].size();
    phase_img_[k].resize(std::max(phase_img_[k].size(), np));
    phase_sum_[k].resize(std::max(phase_sum_[k].size(), np));
    phase_sqsum_[k].resize(std::max(phase_sqsum_[k].size(), np));
    pad_into(k == 0 ? p0 : p1, &shift_tmp_);
    for (size_t i = 0; i < np; ++i) {
      const int fx = phase_key_[k][i] / kPhases, fy = phase_key_[k][i] % kPhases;
      cv::Mat& img = phase_img_[k][i];
      if (fx == 0 && fy == 0) {
        shift_tmp_.copyTo(img);
      } else {
        img.create(ph, pw, CV_8UC1);
        PhaseShift(shift_tmp_.ptr<uint8_t>(), static_cast<int>(shift_tmp_.step), pw, ph, fx, fy,
                   img.ptr<uint8_t>(), static_cast<int>(img.step));
      }
      sums(img, &phase_sum_[k][i], &phase_sqsum_[k][i]);
    }
  }
  if (use_lines_) {
    // Line images: each pixel's partner samples over the disparity range lie consecutively in
    // memory (pair 0: rows mirrored; pair 1: transposed, mirrored when it steps up), so the
    // per-pixel kernels run over d with contiguous loads.
    cv::flip(phase_img_[0][0], line0_, 1);
    cv::flip(phase_sum_[0][0], line0_sum_, 1);
    cv::flip(phase_sqsum_[0][0], line0_var_, 1);
    if (num_pairs_ == 2) {
      auto to_line = [&](const cv::Mat& src, cv::Mat* dst) {
        if (line_sign_ < 0) {
          cv::transpose(src, *dst);
        } else {
          cv::transpose(src, line_tmp_);
          cv::flip(line_tmp_, *dst, 1);
        }
      };
      to_line(phase_img_[1][0], &line1_);
      to_line(phase_sum_[1][0], &line1_sum_);
      to_line(phase_sqsum_[1][0], &line1_var_);
    }
    const float nw = static_cast<float>(options_.window * options_.window);
    auto to_var = [&](const cv::Mat& sum, cv::Mat* var) {
      for (int y = 0; y < var->rows; ++y)
        PartnerVariance(sum.ptr<float>(y), nw, var->cols, var->ptr<float>(y));
    };
    to_var(line0_sum_, &line0_var_);
    if (num_pairs_ == 2) to_var(line1_sum_, &line1_var_);
  }
}

void TrinocularMatcher::Compute(const cv::Mat& ref, const cv::Mat& partner0,
                                const cv::Mat& partner1, const Eigen::Vector2d& shift1,
                                const std::vector<cv::Rect>& rois, cv::Mat* disparity) {
  Prepare(ref, partner0, partner1, shift1);
  stats_ = StereoStats{};
  noise_sigma_ = options_.texture_noise_factor > 0 ? EstimateNoiseSigma(ref) : 0.0;
  stats_.noise_sigma = noise_sigma_;
  disparity->create(size_, CV_32FC1);
  for (int y = 0; y < size_.height; ++y) {  // (cv::Mat::setTo allocates)
    float* row = disparity->ptr<float>(y);
    std::fill(row, row + size_.width, kInvalidDisparity);
  }
  raw_disp_.create(size_, CV_32FC1);
  confidence_.create(size_, CV_32FC1);
  for (int y = 0; y < size_.height; ++y) {
    float* row = confidence_.ptr<float>(y);
    std::fill(row, row + size_.width, 0.f);
  }
  const cv::Rect image(0, 0, size_.width, size_.height);
  const int h = options_.window / 2;
  const cv::Rect inner(h, h, size_.width - 2 * h, size_.height - 2 * h);
  auto run = [&](const cv::Rect& r) {
    const cv::Rect c = r & inner;
    if (c.width <= 0 || c.height <= 0) return;
    if (use_lines_) {
      ComputeRectLines(c, &raw_disp_);
    } else {
      ComputeRect(c, &raw_disp_);
    }
    if (options_.median) {
      MedianValid3x3(raw_disp_, disparity, c, &median_scratch_);
    } else {
      raw_disp_(c).copyTo((*disparity)(c));
    }
    if (options_.speckle_size > 0) {
      // (every pixel of a removed blob was valid)
      const int64_t removed = RemoveSpeckles(disparity, c, options_.speckle_size,
                                             static_cast<float>(options_.speckle_range),
                                             &speckle_label_, &speckle_stack_);
      stats_.rejected_speckle += removed;
      stats_.valid -= removed;
    }
    if (options_.fill_gap > 0) {
      const int64_t filled = FillGaps(disparity, c, &texture_ok_, options_.fill_gap,
                                      static_cast<float>(options_.fill_range));
      stats_.filled += filled;
      stats_.valid += filled;
    }
  };
  if (rois.empty()) {
    run(image);
  } else {
    for (const cv::Rect& r : rois) run(r);
  }
}

namespace {
template <typename T>
void Grow(std::vector<T>* v, size_t n) {
  if (v->size() < n) v->resize(n);
}
}  // namespace

// Buffers both kernel families share, sized for a rect (they only grow).
void TrinocularMatcher::SizeRectBuffers(int Wr, int Hr, int D, bool quality) {
  Grow(&best_, Wr);
  Grow(&second_, Wr);
  Grow(&best_arg_, Wr);
  Grow(&right_best_, static_cast<size_t>(Wr) + D);
  Grow(&right_arg_, static_cast<size_t>(Wr) + D);
  Grow(&texture_ok_, static_cast<size_t>(Wr) * Hr);
  if (quality) {
    Grow(&cost_vol_, static_cast<size_t>(Wr) * Hr * D);
    Grow(&agg_vol_, static_cast<size_t>(Wr) * Hr * D);
  }
}

// The textureless threshold on the window variance (grey levels squared).
float TrinocularMatcher::MinTextureVariance() const {
  const double min_std =
      std::max(options_.min_texture, options_.texture_noise_factor * noise_sigma_);
  return static_cast<float>(min_std * min_std);
}

// The fast mode's checks on a pixel's best match, in order, counting the first that fails:
// partner windows outside the partner images, the score, the uniqueness against the best other
// peak (second() is evaluated only for candidates), the left-right consistency (right_arg < 0:
// the right view's answer is not known). True when the match is accepted.
template <typename SecondFn>
bool TrinocularMatcher::AcceptFastMatch(float best, int bd, SecondFn second, int right_arg) {
  const StereoOptions& o = options_;
  if (best <= -0.999f) {
    ++stats_.rejected_border;
  } else if (best < o.min_score) {
    ++stats_.rejected_score;
  } else if (best - second() < o.uniqueness) {
    ++stats_.rejected_ambiguous;
  } else if (o.max_lr_diff >= 0 && right_arg >= 0 && std::abs(right_arg - bd) > o.max_lr_diff) {
    ++stats_.rejected_consistency;
  } else {
    ++stats_.valid;
    return true;
  }
  return false;
}

void TrinocularMatcher::ComputeRect(const cv::Rect& rect, cv::Mat* disp) {
  const StereoOptions& o = options_;
  const int D = o.num_disparities, dmin = o.min_disparity, w = o.window, h = w / 2;
  const int x0 = rect.x, y0 = rect.y, Wr = rect.width, Hr = rect.height;
  const int Wc = Wr + 2 * h;  // column sums cover the window's reach left and right
  const int P = pad_;
  const bool quality = o.mode == StereoMode::kQuality;
  const size_t cs_size = static_cast<size_t>(num_pairs_) * D * Wc;
  Grow(&colsum_, cs_size);
  Grow(&score_row_, static_cast<size_t>(D) * Wr);
  Grow(&pair1_row_, Wr);
  Grow(&box_, static_cast<size_t>(3) * Wc);
  SizeRectBuffers(Wr, Hr, D, quality);
  const int tw = o.texture_window > 0 ? o.texture_window : w;
  const float inv_n2 = 1.f / static_cast<float>(tw * tw) / static_cast<float>(tw * tw);
  const float min_var = MinTextureVariance();
  auto ref_row = [&](int y) { return ref_pad_.ptr<uint8_t>(y + P) + P + x0 - h; };
  auto partner_row = [&](int k, int d, int y) {
    const cv::Mat& img = phase_img_[k][d_phase_[k][d]];
    return img.ptr<uint8_t>(y + P + d_oy_[k][d]) + P + x0 - h + d_ox_[k][d];
  };
  // Column sums for the first row.
  std::fill(colsum_.begin(), colsum_.begin() + cs_size, 0);
  for (int k = 0; k < num_pairs_; ++k)
    for (int d = 0; d < D; ++d) {
      int32_t* cs = &colsum_[(static_cast<size_t>(k) * D + d) * Wc];
      for (int j = y0 - h; j <= y0 + h; ++j)
        AccumulateProducts(ref_row(j), partner_row(k, d, j), Wc, 1, cs);
    }
  for (int y = y0; y < y0 + Hr; ++y) {
    if (y > y0)
      for (int k = 0; k < num_pairs_; ++k)
        for (int d = 0; d < D; ++d)
          UpdateProducts(ref_row(y + h), partner_row(k, d, y + h), ref_row(y - h - 1),
                         partner_row(k, d, y - h - 1), Wc,
                         &colsum_[(static_cast<size_t>(k) * D + d) * Wc]);
    const float* sr = ref_sum_.ptr<float>(y + P) + P + x0;
    const float* srr = ref_sqsum_.ptr<float>(y + P) + P + x0;
    // Per pair, the pixels whose partner window is inside the partner image at every disparity
    // [full_lo, full_hi): there the pair takes part in every hypothesis, so scores compare fairly.
    int full_lo[2] = {0, 0}, full_hi[2] = {Wr, Wr};
    for (int k = 0; k < num_pairs_; ++k)
      for (int d = 0; d < D; ++d) {
        const int ox = d_ox_[k][d], oy = d_oy_[k][d];
        const bool row_ok = y + oy - h >= 0 && y + oy + h < size_.height;
        full_lo[k] = std::max(full_lo[k], row_ok ? std::clamp(h - ox - x0, 0, Wr) : Wr);
        full_hi[k] =
            std::min(full_hi[k], row_ok ? std::clamp(size_.width - h - ox - x0, 0, Wr) : 0);
      }
    for (int d = 0; d < D; ++d) {
      float* sc = &score_row_[static_cast<size_t>(d) * Wr];
      float* s1 = &pair1_row_[0];
      for (int k = 0; k < num_pairs_; ++k) {
        const int ph = d_phase_[k][d], ox = d_ox_[k][d], oy = d_oy_[k][d];
        const float* sp = phase_sum_[k][ph].ptr<float>(y + P + oy) + P + x0 + ox;
        const float* spp = phase_sqsum_[k][ph].ptr<float>(y + P + oy) + P + x0 + ox;
        WindowSums(&colsum_[(static_cast<size_t>(k) * D + d) * Wc], w, Wr, box_.data(),
                   box_.data() + Wc, box_.data() + 2 * Wc);
        PairScore(box_.data(), w, sr, srr, sp, spp, Wr, k == 0 ? sc : s1);
      }
      if (num_pairs_ == 1) {
        // Binocular: only pixels whose whole disparity range is inside partner 0 are matched.
        for (int x = 0; x < full_lo[0]; ++x) sc[x] = -1.f;
        for (int x = std::max(full_hi[0], full_lo[0]); x < Wr; ++x) sc[x] = -1.f;
        continue;
      }
      // The pairs that see the pixel at every disparity vote (mean); where none does, those that
      // see it at this disparity; the worst score where none does.
      CombineScores(sc, s1, Wr, full_lo, full_hi);
    }
    uint8_t* tex = &texture_ok_[static_cast<size_t>(y - y0) * Wr];
    const float* ts = tex_sum_.ptr<float>(y + P) + P + x0;
    const float* tss = tex_sqsum_.ptr<float>(y + P) + P + x0;
    for (int x = 0; x < Wr; ++x) tex[x] = (tss[x] * (tw * tw) - ts[x] * ts[x]) * inv_n2 >= min_var;
    if (quality) {
      uint16_t* cv = &cost_vol_[static_cast<size_t>(y - y0) * Wr * D];
      for (int d = 0; d < D; ++d) {
        const float* sc = &score_row_[static_cast<size_t>(d) * Wr];
        for (int x = 0; x < Wr; ++x)
          cv[static_cast<size_t>(x) * D + d] = static_cast<uint16_t>(
              (1.f - sc[x]) * kCostScale + 0.5f);  // NOLINT(bugprone-incorrect-roundings): >= 0
      }
      continue;
    }
    // Fast mode: winner-take-all on this row.
    float* out = disp->ptr<float>(y) + x0;
    float* conf = confidence_.ptr<float>(y) + x0;
    std::fill(right_best_.begin(), right_best_.begin() + Wr, -2.f);
    // Right view: for partner-0 pixel xr (relative x - dmin - d), the best score over d.
    for (int d = 0; d < D; ++d)
      UpdateRightBest(&score_row_[static_cast<size_t>(d) * Wr], dmin + d, d, Wr, right_best_.data(),
                      right_arg_.data());
    std::fill(best_.begin(), best_.begin() + Wr, -3.f);
    std::fill(second_.begin(), second_.begin() + Wr, -3.f);
    std::fill(best_arg_.begin(), best_arg_.begin() + Wr, 0);
    for (int d = 0; d < D; ++d)
      UpdateBest(&score_row_[static_cast<size_t>(d) * Wr], d, Wr, best_.data(), best_arg_.data());
    for (int d = 0; d < D; ++d) {
      const float* row = &score_row_[static_cast<size_t>(d) * Wr];
      UpdateSecond(row, d > 0 ? row - Wr : nullptr, d + 1 < D ? row + Wr : nullptr, d, Wr,
                   best_arg_.data(), second_.data());
    }
    for (int x = 0; x < Wr; ++x) {
      ++stats_.computed;
      out[x] = kInvalidDisparity;
      if (!tex[x]) {
        ++stats_.rejected_texture;
        continue;
      }
      const float best = best_[x];
      const int bd = best_arg_[x];
      const int xr = x - dmin - bd;
      if (AcceptFastMatch(
              best, bd, [&] { return second_[x]; }, xr >= 0 ? right_arg_[xr] : -1)) {
        const float delta =
            bd > 0 && bd + 1 < D
                ? ParabolaOffset(score_row_[static_cast<size_t>(bd - 1) * Wr + x], best,
                                 score_row_[static_cast<size_t>(bd + 1) * Wr + x], true)
                : 0.f;
        out[x] = static_cast<float>(dmin + bd) + delta;
        conf[x] = best - second_[x];
      }
    }
  }
  if (quality) SemiGlobal(rect, disp);
}

void TrinocularMatcher::ComputeRectLines(const cv::Rect& rect, cv::Mat* disp) {
  const StereoOptions& o = options_;
  const int D = o.num_disparities, dmin = o.min_disparity, w = o.window, h = w / 2;
  const int x0 = rect.x, y0 = rect.y, Wr = rect.width, Hr = rect.height;
  const int Wc = Wr + 2 * h;
  const int P = pad_, PW = size_.width + 2 * P, PH = size_.height + 2 * P;
  const int W = size_.width, H = size_.height;
  const bool two = num_pairs_ == 2;
  const int s1 = line_sign_;
  const bool quality = o.mode == StereoMode::kQuality;
  const size_t cs_len = static_cast<size_t>(Wc) * D;
  if (colsum_.size() < 2 * cs_len + 2 * static_cast<size_t>(D)) colsum_.resize(2 * cs_len + 2 * D);
  int32_t* cs0 = colsum_.data();
  int32_t* cs1 = cs0 + cs_len;
  int32_t* box0 = cs1 + cs_len;
  int32_t* box1 = box0 + D;
  const size_t row_stride = static_cast<size_t>(D) + 2;  // [-1] and [D]: sentinels for SecondPeak
  if (score_row_.size() < row_stride * Wr) score_row_.resize(row_stride * Wr);
  for (int xo = 0; xo < Wr; ++xo) {
    score_row_[row_stride * xo] = -3.f;
    score_row_[row_stride * xo + D + 1] = -3.f;
  }
  SizeRectBuffers(Wr, Hr, D, quality);
  const int tw = o.texture_window > 0 ? o.texture_window : w;
  const float inv_n2 = 1.f / static_cast<float>(tw * tw) / static_cast<float>(tw * tw);
  const float min_var = MinTextureVariance();
  const float nw = static_cast<float>(w * w);
  int d_mask = 1;
  while (d_mask < D - 1) d_mask = d_mask * 2 + 1;
  // Partner samples for disparities dmin .. dmin + D - 1 of reference pixel (row j, column x), as
  // D consecutive entries of the line images (see Prepare).
  const int k0 = PW - 1 + dmin - P;  // pair 0: line0 row j + P, from k0 - x
  auto p0 = [&](const cv::Mat& m, int j, int x) { return m.ptr(j + P) + (k0 - x) * m.elemSize(); };
  auto p1 = [&](const cv::Mat& m, int j, int x) {
    const int k = s1 < 0 ? j + dmin + P : PH - 1 - j + dmin - P;
    return m.ptr(x + P) + k * m.elemSize();
  };
  auto ref = [&](int j, int x) { return static_cast<int>(ref_pad_.at<uint8_t>(j + P, x + P)); };
  std::fill(cs0, cs0 + 2 * cs_len, 0);
  for (int j = y0 - h; j <= y0 + h; ++j)
    for (int xi = 0; xi < Wc; ++xi) {
      const int xs = x0 - h + xi;
      AccumulateLine(ref(j, xs), p0(line0_, j, xs), D, cs0 + static_cast<size_t>(xi) * D);
      if (two) AccumulateLine(ref(j, xs), p1(line1_, j, xs), D, cs1 + static_cast<size_t>(xi) * D);
    }
  for (int y = y0; y < y0 + Hr; ++y) {
    if (y > y0) {
      const int xs = x0 - h;
      UpdateRowLines(
          ref_pad_.ptr<uint8_t>(y + h + P) + xs + P, ref_pad_.ptr<uint8_t>(y - h - 1 + P) + xs + P,
          p0(line0_, y + h, xs), p0(line0_, y - h - 1, xs), two ? p1(line1_, y + h, xs) : nullptr,
          two ? p1(line1_, y - h - 1, xs) : nullptr, line1_.step[0], Wc, D, two, cs0, cs1);
    }
    // Pair 1 takes part only where its window stays inside partner 1 at every disparity.
    const bool row1 = two && (s1 < 0 ? (y + dmin - h >= 0 && y + dmin + D - 1 + h <= H - 1)
                                     : (y - dmin - (D - 1) - h >= 0 && y - dmin + h <= H - 1));
    InitBox(cs0, w, D, box0);
    if (two) InitBox(cs1, w, D, box1);
    const float* sr = ref_sum_.ptr<float>(y + P) + P + x0;
    const float* srr = ref_sqsum_.ptr<float>(y + P) + P + x0;
    const float* ts = tex_sum_.ptr<float>(y + P) + P + x0;
    const float* tss = tex_sqsum_.ptr<float>(y + P) + P + x0;
    uint8_t* tex = &texture_ok_[static_cast<size_t>(y - y0) * Wr];
    std::fill(right_best_.begin(), right_best_.begin() + Wr + D, -3.f);
    for (int xo = 0; xo < Wr; ++xo) {
      const int x = x0 + xo;
      const bool slide = xo > 0;
      const size_t add = static_cast<size_t>(xo + w - 1) * D, sub = static_cast<size_t>(xo - 1) * D;
      const bool col0 = x - dmin - (D - 1) - h >= 0 && x - dmin + h <= W - 1;
      float* sc = &score_row_[row_stride * xo + 1];
      const int bd = LineScores(
          box0, two ? box1 : nullptr, slide ? cs0 + add : nullptr, slide ? cs0 + sub : nullptr,
          slide && two ? cs1 + add : nullptr, slide && two ? cs1 + sub : nullptr, nw, sr[xo],
          srr[xo], reinterpret_cast<const float*>(p0(line0_sum_, y, x)),
          reinterpret_cast<const float*>(p0(line0_var_, y, x)),
          two ? reinterpret_cast<const float*>(p1(line1_sum_, y, x)) : nullptr,
          two ? reinterpret_cast<const float*>(p1(line1_var_, y, x)) : nullptr, col0, row1, D,
          d_mask, sc);
      tex[xo] = (tss[xo] * (tw * tw) - ts[xo] * ts[xo]) * inv_n2 >= min_var;
      if (quality) {
        LineCosts(sc, D, &cost_vol_[(static_cast<size_t>(y - y0) * Wr + xo) * D]);
        continue;
      }
      const float best = sc[bd];
      best_[xo] = best;
      best_arg_[xo] = bd;
      UpdateRightLine(sc, D, &right_best_[xo], &right_arg_[xo]);
    }
    if (quality) continue;
    float* out = disp->ptr<float>(y) + x0;
    float* conf = confidence_.ptr<float>(y) + x0;
    for (int xo = 0; xo < Wr; ++xo) {
      ++stats_.computed;
      out[xo] = kInvalidDisparity;
      if (!tex[xo]) {
        ++stats_.rejected_texture;
        continue;
      }
      const float best = best_[xo];
      const int bd = best_arg_[xo];
      const float* sc = &score_row_[row_stride * xo + 1];
      // The right view's pixel of this match: k = xo + D - 1 - bd in UpdateRightLine's indexing,
      // complete only if every left pixel that sees it lies in the rect.
      const int k = xo + D - 1 - bd;
      const bool lr_known = k >= D - 1 && k < Wr;
      float second = -3.f;
      if (AcceptFastMatch(
              best, bd, [&] { return second = SecondPeak(sc, D, bd); },
              lr_known ? right_arg_[k] : -1)) {
        const float delta =
            bd > 0 && bd + 1 < D ? ParabolaOffset(sc[bd - 1], best, sc[bd + 1], true) : 0.f;
        out[xo] = static_cast<float>(dmin + bd) + delta;
        conf[xo] = best - second;
      }
    }
  }
  if (quality) SemiGlobal(rect, disp);
}

void TrinocularMatcher::SemiGlobal(const cv::Rect& rect, cv::Mat* disp) {
  const StereoOptions& o = options_;
  const int D = o.num_disparities, dmin = o.min_disparity;
  const int x0 = rect.x, y0 = rect.y, Wr = rect.width, Hr = rect.height;
  const int P = pad_;
  // Semi-global aggregation over the rect's cost volume [y][x][d].
  const int p1 = static_cast<int>(std::lround(o.sgm_p1 * kCostScale));
  const int p2 = static_cast<int>(std::lround(o.sgm_p2 * kCostScale));
  // Intensity-adaptive large-jump penalty (Hirschmuller 2008): jumps are cheaper across an
  // intensity edge, where depth discontinuities are. By grey step g = 0..255.
  int p2_by_step[256];
  for (int g = 0; g < 256; ++g)
    p2_by_step[g] =
        o.sgm_edge_grey > 0 ? std::max(p1 + 1, p2 * o.sgm_edge_grey / (o.sgm_edge_grey + g)) : p2;
  const bool fused = o.sgm_paths == 8;  // the four paths of a pass in one kernel
  // (the fused kernel sets the aggregate on its first visit)
  if (!fused) std::fill(agg_vol_.begin(), agg_vol_.begin() + static_cast<size_t>(Wr) * Hr * D, 0);
  const int npaths = o.sgm_paths / 2;  // per pass
  const size_t slot =
      static_cast<size_t>(D) + 3;  // [-1] sentinel, [0, D) values, [D] sentinel, [D+1] min
  const size_t row_len = static_cast<size_t>(Wr + 2) * slot;
  for (int k = 0; k < npaths; ++k) {
    if (path_prev_[k].size() < row_len) {
      path_prev_[k].resize(row_len);
      path_cur_[k].resize(row_len);
    }
  }
  // A path without predecessor steps from a zero row (L = C); D <= 1024.
  uint16_t zero_row[1024 + 3] = {0};
  const uint16_t* zero = zero_row + 1;
  Grow(&right_min_, static_cast<size_t>(Wr) + D);
  // Winner-take-all on one row's final aggregated cost, with the same checks as the fast mode.
  auto select_row = [&](int yi) {
    const int y = y0 + yi;
    float* out = disp->ptr<float>(y) + x0;
    float* conf = confidence_.ptr<float>(y) + x0;
    const uint16_t* arow = &agg_vol_[static_cast<size_t>(yi) * Wr * D];
    const uint8_t* tex = &texture_ok_[static_cast<size_t>(yi) * Wr];
    // Right view: the best d per partner pixel k = x + D - 1 - d (relative), incrementally.
    std::fill(right_min_.begin(), right_min_.begin() + Wr + D, 0xFFFFFFFFu);
    for (int x = 0; x < Wr; ++x)
      UpdateRightMin(arow + static_cast<size_t>(x) * D, D, &right_min_[x]);
    for (int x = 0; x < Wr; ++x) {
      ++stats_.computed;
      out[x] = kInvalidDisparity;
      if (!tex[x]) {
        ++stats_.rejected_texture;
        continue;
      }
      const uint16_t* s = arow + static_cast<size_t>(x) * D;
      const int bd = ArgMinCost(s, D);
      const int second = SecondMinCost(s, D, bd);
      const uint16_t* craw = &cost_vol_[(static_cast<size_t>(yi) * Wr + x) * D];
      const int k = x + D - 1 - bd;
      const bool lr_known = k >= D - 1 && k < Wr;
      if (craw[bd] >= static_cast<uint16_t>(1.999f * kCostScale)) {
        ++stats_.rejected_border;
      } else if (second - s[bd] < o.uniqueness * s[bd]) {
        ++stats_.rejected_ambiguous;
      } else if (o.max_lr_diff >= 0 && lr_known &&
                 std::abs(static_cast<int>(right_min_[k] & 0x3FF) - bd) > o.max_lr_diff) {
        ++stats_.rejected_consistency;
      } else {
        const float delta =
            bd > 0 && bd + 1 < D ? ParabolaOffset(s[bd - 1], s[bd], s[bd + 1], false) : 0.f;
        out[x] = static_cast<float>(dmin + bd) + delta;
        conf[x] = static_cast<float>(second - s[bd]) / static_cast<float>(std::max<int>(s[bd], 1));
        ++stats_.valid;
      }
    }
  };
  // Path directions per pass (dx, dy) relative to the predecessor: forward uses x-1 / y-1
  // neighbours.
  const int dirs[4][2] = {{-1, 0}, {-1, -1}, {0, -1}, {1, -1}};
  for (int pass = 0; pass < 2; ++pass) {
    const int sgn = pass == 0 ? 1 : -1;
    for (int k = 0; k < npaths; ++k) {
      std::fill(path_prev_[k].begin(), path_prev_[k].begin() + row_len, kBigCost);
      std::fill(path_cur_[k].begin(), path_cur_[k].begin() + row_len, kBigCost);
    }
    for (int yi = 0; yi < Hr; ++yi) {
      const int y = pass == 0 ? yi : Hr - 1 - yi;
      const uint8_t* grey = ref_pad_.ptr<uint8_t>(y0 + y + P) + x0 + P;
      for (int xi = 0; xi < Wr; ++xi) {
        const int x = pass == 0 ? xi : Wr - 1 - xi;
        const uint16_t* c = &cost_vol_[(static_cast<size_t>(y) * Wr + x) * D];
        uint16_t* a = &agg_vol_[(static_cast<size_t>(y) * Wr + x) * D];
        const uint16_t* q[4];
        uint16_t* cur[4];
        int qm[4], big[4];
        for (int k = 0; k < npaths; ++k) {
          // With 4 paths: horizontal and vertical only.
          const int dk = o.sgm_paths == 8 ? k : (k == 0 ? 0 : 2);
          const int px = x + sgn * dirs[dk][0], py = y + sgn * dirs[dk][1];
          cur[k] = &path_cur_[k][static_cast<size_t>(x + 1) * slot + 1];
          const bool has_prev = px >= 0 && px < Wr && py >= 0 && py < Hr;
          if (!has_prev) {
            q[k] = zero;
            qm[k] = 0;
            big[k] = p2;
            continue;
          }
          q[k] = py == y ? &path_cur_[k][static_cast<size_t>(px + 1) * slot + 1]
                         : &path_prev_[k][static_cast<size_t>(px + 1) * slot + 1];
          qm[k] = q[k][D + 1];
          const int g = std::abs(
              static_cast<int>(grey[x]) -
              static_cast<int>(
                  grey[static_cast<ptrdiff_t>(py - y) * static_cast<ptrdiff_t>(ref_pad_.step[0]) +
                       px]));
          big[k] = qm[k] + p2_by_step[g];
        }
        if (fused) {
          uint16_t mins[4];
          PathSteps4(c, q, qm, big, D, p1, pass == 0, cur, a, mins);
          for (int k = 0; k < 4; ++k) cur[k][D + 1] = mins[k];
        } else {
          for (int k = 0; k < npaths; ++k)
            cur[k][D + 1] = q[k] == zero ? PathStart(c, D, cur[k], a)
                                         : PathStep(c, q[k], static_cast<uint16_t>(qm[k]), D, p1,
                                                    big[k] - qm[k], cur[k], a);
        }
      }
      for (int k = 0; k < npaths; ++k) std::swap(path_prev_[k], path_cur_[k]);
      if (pass == 1) select_row(y);  // the row's aggregate is final
    }
  }
}

}  // namespace tp::acq
