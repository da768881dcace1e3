#include "core/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/check.h"

namespace tp {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Type-7 percentile of an already sorted, non-empty sample.
double SortedPercentile(const std::vector<double>& s, double q) {
  const double h = q * static_cast<double>(s.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(s.size() - 1, lo + 1);
  return s[lo] + (h - static_cast<double>(lo)) * (s[hi] - s[lo]);
}
}  // namespace

double Percentile(std::vector<double> v, double q) {
  TP_THROW_UNLESS(q >= 0.0 && q <= 1.0, "Percentile: q = " << q << " is outside [0, 1]");
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  return SortedPercentile(v, q);
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double Rms(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

double StdDev(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size()));
}

Summary Summarize(const std::vector<double>& v) {
  Summary r;
  r.n = v.size();
  if (v.empty()) {
    r.mean = r.min = r.p50 = r.p95 = r.max = kNaN;
    return r;
  }
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  r.mean = Mean(s);
  r.min = s.front();
  r.max = s.back();
  r.p50 = SortedPercentile(s, 0.5);
  r.p95 = SortedPercentile(s, 0.95);
  return r;
}

}  // namespace tp
