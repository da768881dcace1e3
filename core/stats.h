// Summary statistics of samples (timings, errors, forces) for reports and benchmarks.
//
// Percentile(v, q) interpolates linearly between order statistics: with the sorted sample
// x_0 <= ... <= x_{n-1}, h = q (n - 1), it returns x_floor(h) + (h - floor(h)) (x_ceil(h) -
// x_floor(h)) (Hyndman and Fan's type 7, numpy's default). q = 0 is the minimum, q = 1 the maximum.
// An empty sample has no percentile: NaN (a report writes it as null). Non-finite samples are the
// caller's to filter; they are not skipped here.
#pragma once

#include <cstddef>
#include <vector>

namespace tp {

// q in [0, 1]; throws tp::InputError otherwise. NaN for an empty sample.
double Percentile(std::vector<double> v, double q);
// Arithmetic mean; NaN for an empty sample.
double Mean(const std::vector<double>& v);
// Root mean square; NaN for an empty sample.
double Rms(const std::vector<double>& v);
// Population standard deviation (divides by n); NaN for an empty sample.
double StdDev(const std::vector<double>& v);

// The usual five numbers of a sample. All NaN (and n = 0) for an empty sample.
struct Summary {
  std::size_t n = 0;
  double mean = 0, min = 0, p50 = 0, p95 = 0, max = 0;
};
Summary Summarize(const std::vector<double>& v);

}  // namespace tp
