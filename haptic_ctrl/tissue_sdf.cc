#include "haptic_ctrl/tissue_sdf.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "calib/rigid_transform.h"
#include "core/check.h"

namespace tp::haptic {
namespace {

constexpr double kFar = 1e20;  // "no seed" in the squared-distance transform (finite: no inf-inf)

// One line of the squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012): for
// samples q at positions q h with values f[q], d[p] = min_q (h (p - q))^2 + f[q]. v, z: scratch
// of n and n + 1 entries.
void Transform1d(const double* f, const std::int32_t* id_in, int n, double h, double* d,
                 std::int32_t* id_out, int* v, double* z) {
  int k = 0;
  v[0] = 0;
  z[0] = -std::numeric_limits<double>::infinity();
  z[1] = std::numeric_limits<double>::infinity();
  auto meet = [&](int q, int r) {  // where the parabolas rooted at q and r intersect
    const double pq = q * h, pr = r * h;
    return ((f[q] + pq * pq) - (f[r] + pr * pr)) / (2.0 * (pq - pr));
  };
  for (int q = 1; q < n; ++q) {
    double s = meet(q, v[k]);
    while (s <= z[k]) s = meet(q, v[--k]);  // z[0] = -inf ends it
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q * h) ++k;
    const double dq = (q - v[k]) * h;
    d[q] = dq * dq + f[v[k]];
    id_out[q] = id_in[v[k]];
  }
}

// For every voxel, the index of the nearest seed voxel centre (seed[v] != 0), -1 if none.
std::vector<std::int32_t> NearestSeed(const Eigen::Vector3i& dims, const Eigen::Vector3d& spacing,
                                      const std::vector<std::uint8_t>& seed) {
  const int nx = dims.x(), ny = dims.y(), nz = dims.z();
  std::vector<double> g(seed.size());
  std::vector<std::int32_t> id(seed.size());
  for (std::size_t i = 0; i < seed.size(); ++i) {
    g[i] = seed[i] ? 0.0 : kFar;
    id[i] = seed[i] ? static_cast<std::int32_t>(i) : -1;
  }
  const int n_max = std::max({nx, ny, nz});
  std::vector<double> f(n_max), d(n_max), z(n_max + 1);
  std::vector<std::int32_t> fi(n_max), di(n_max);
  std::vector<int> v(n_max);
  auto pass = [&](int n, double h, auto index) {
    for (int q = 0; q < n; ++q) {
      f[q] = g[index(q)];
      fi[q] = id[index(q)];
    }
    Transform1d(f.data(), fi.data(), n, h, d.data(), di.data(), v.data(), z.data());
    for (int q = 0; q < n; ++q) {
      g[index(q)] = d[q];
      id[index(q)] = di[q];
    }
  };
  const std::size_t sy = nx, sz = static_cast<std::size_t>(nx) * ny;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) pass(nx, spacing.x(), [&](int q) { return k * sz + j * sy + q; });
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) pass(ny, spacing.y(), [&](int q) { return k * sz + q * sy + i; });
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) pass(nz, spacing.z(), [&](int q) { return q * sz + j * sy + i; });
  return id;
}

// One pass of the binomial filter [1 4 6 4 1] / 16 (a Gaussian of sigma = 1 sample) along each
// axis, the border samples repeated.
void SmoothBinomial(const Eigen::Vector3i& dims, std::vector<float>* phi) {
  const int n[3] = {dims.x(), dims.y(), dims.z()};
  const std::size_t stride[3] = {1, static_cast<std::size_t>(n[0]),
                                 static_cast<std::size_t>(n[0]) * n[1]};
  std::vector<float> line(std::max({n[0], n[1], n[2]}));
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    for (int ib = 0; ib < n[b]; ++ib)
      for (int ia = 0; ia < n[a]; ++ia) {
        const std::size_t base = ia * stride[a] + ib * stride[b];
        const int m = n[axis];
        for (int i = 0; i < m; ++i) line[i] = (*phi)[base + i * stride[axis]];
        auto at = [&](int i) { return line[std::clamp(i, 0, m - 1)]; };
        for (int i = 0; i < m; ++i)
          (*phi)[base + i * stride[axis]] =
              (at(i - 2) + 4 * at(i - 1) + 6 * at(i) + 4 * at(i + 1) + at(i + 2)) / 16.0f;
      }
  }
}

void CheckGeometry(const Eigen::Vector3i& dims, const Eigen::Vector3d& spacing,
                   const Eigen::Vector3d& origin, const Eigen::Matrix3d& direction,
                   const std::string& where) {
  TP_THROW_UNLESS(dims.minCoeff() >= 2,
                  where << ": dims must be >= 2 along each axis, got " << dims.transpose());
  TP_THROW_UNLESS(spacing.allFinite() && spacing.minCoeff() > 0,
                  where << ": spacing must be finite and > 0, got " << spacing.transpose());
  TP_THROW_UNLESS(origin.allFinite(), where << ": origin is not finite");
  TP_THROW_UNLESS(direction.allFinite() && IsRotationMatrix(direction),
                  where << ": direction is not a rotation");
}

}  // namespace

void SignedDistanceGrid::Check(const std::string& context) const {
  const std::string where = context + " (signed distance grid '" + name + "')";
  CheckGeometry(dims, spacing, origin, direction, where);
  TP_THROW_UNLESS(phi.size() == NumSamples(),
                  where << ": phi holds " << phi.size() << " values, dims need " << NumSamples());
  for (float p : phi) TP_THROW_UNLESS(std::isfinite(p), where << ": phi holds a non-finite value");
}

bool SignedDistanceGrid::Sample(const Eigen::Vector3d& x, double* phi_out,
                                Eigen::Vector3d* grad) const noexcept {
  const Eigen::Vector3d u = (direction.transpose() * (x - origin)).cwiseQuotient(spacing);
  if (!(u.x() >= 0 && u.y() >= 0 && u.z() >= 0 && u.x() <= dims.x() - 1 && u.y() <= dims.y() - 1 &&
        u.z() <= dims.z() - 1))
    return false;  // also false for NaN
  const int i = std::min(static_cast<int>(u.x()), dims.x() - 2);
  const int j = std::min(static_cast<int>(u.y()), dims.y() - 2);
  const int k = std::min(static_cast<int>(u.z()), dims.z() - 2);
  const double fx = u.x() - i, fy = u.y() - j, fz = u.z() - k;
  const std::size_t sx = 1, sy = dims.x(), sz = static_cast<std::size_t>(dims.x()) * dims.y();
  const std::size_t b = k * sz + j * sy + i;
  const double c000 = phi[b], c100 = phi[b + sx], c010 = phi[b + sy], c110 = phi[b + sx + sy];
  const double c001 = phi[b + sz], c101 = phi[b + sx + sz], c011 = phi[b + sy + sz],
               c111 = phi[b + sx + sy + sz];
  // Bilinear in x-y on the two z faces, then linear in z.
  const double c00 = c000 + fx * (c100 - c000), c10 = c010 + fx * (c110 - c010);
  const double c01 = c001 + fx * (c101 - c001), c11 = c011 + fx * (c111 - c011);
  const double c0 = c00 + fy * (c10 - c00), c1 = c01 + fy * (c11 - c01);
  *phi_out = c0 + fz * (c1 - c0);
  // Exact partial derivatives of the trilinear interpolant (per unit index), then metres.
  const double dx0 = (1 - fy) * (c100 - c000) + fy * (c110 - c010);
  const double dx1 = (1 - fy) * (c101 - c001) + fy * (c111 - c011);
  const double dy0 = (1 - fx) * (c010 - c000) + fx * (c110 - c100);
  const double dy1 = (1 - fx) * (c011 - c001) + fx * (c111 - c101);
  const Eigen::Vector3d g_index((1 - fz) * dx0 + fz * dx1, (1 - fz) * dy0 + fz * dy1, c1 - c0);
  *grad = direction * g_index.cwiseQuotient(spacing);
  return true;
}

SignedDistanceGrid SignedDistanceFromVolume(const Eigen::Vector3i& dims,
                                            const Eigen::Vector3d& spacing,
                                            const Eigen::Vector3d& origin,
                                            const Eigen::Matrix3d& direction,
                                            const std::vector<float>& values, double iso,
                                            const std::string& name) {
  const std::string where = "SignedDistanceFromVolume('" + name + "')";
  CheckGeometry(dims, spacing, origin, direction, where);
  TP_THROW_UNLESS(std::isfinite(iso), where << ": the iso-value is not finite");
  const std::size_t n = static_cast<std::size_t>(dims.x()) * dims.y() * dims.z();
  TP_THROW_UNLESS(values.size() == n,
                  where << ": the volume holds " << values.size() << " voxels, dims need " << n);
  const int nx = dims.x(), ny = dims.y(), nz = dims.z();
  const std::size_t sy = nx, sz = static_cast<std::size_t>(nx) * ny;
  std::vector<std::uint8_t> inside(n), seed(n, 0);
  std::size_t n_in = 0;
  for (std::size_t i = 0; i < n; ++i) {
    inside[i] = values[i] >= iso;  // NaN: outside
    n_in += inside[i];
  }
  TP_THROW_UNLESS(n_in > 0 && n_in < n, where << ": every voxel is "
                                              << (n_in == 0 ? "below" : "at or above")
                                              << " the iso-value " << iso << ": no surface");
  // Seeds: voxels with a face neighbour across the iso-value; each gets its surface point by one
  // Newton step along the values' gradient (central differences), at most one voxel long.
  std::vector<Eigen::Vector3f> surface(n);
  const double h_max = spacing.maxCoeff();
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const std::size_t v = k * sz + j * sy + i;
        const int c[3] = {i, j, k}, m[3] = {nx, ny, nz};
        const std::size_t st[3] = {1, sy, sz};
        bool across = false;
        Eigen::Vector3d grad;
        for (int a = 0; a < 3; ++a) {
          const std::size_t lo = c[a] > 0 ? v - st[a] : v, hi = c[a] < m[a] - 1 ? v + st[a] : v;
          across = across || inside[lo] != inside[v] || inside[hi] != inside[v];
          grad[a] =
              (values[hi] - values[lo]) / (spacing[a] * static_cast<double>((hi - lo) / st[a]));
        }
        if (!across) continue;
        seed[v] = 1;
        Eigen::Vector3d step = Eigen::Vector3d::Zero();
        const double g2 = grad.squaredNorm();
        if (g2 > 0 && std::isfinite(g2)) step = (iso - values[v]) / g2 * grad;
        if (!step.allFinite()) step.setZero();
        if (step.norm() > h_max) step *= h_max / step.norm();
        surface[v] = (spacing.cwiseProduct(Eigen::Vector3d(i, j, k)) + step).cast<float>();
      }
  const std::vector<std::int32_t> nearest = NearestSeed(dims, spacing, seed);
  SignedDistanceGrid g;
  g.name = name;
  g.dims = dims;
  g.spacing = spacing;
  g.origin = origin;
  g.direction = direction;
  g.phi.resize(n);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const std::size_t v = k * sz + j * sy + i;
        const Eigen::Vector3d p = spacing.cwiseProduct(Eigen::Vector3d(i, j, k));
        const double d = (p - surface[nearest[v]].cast<double>()).norm();
        g.phi[v] = static_cast<float>(inside[v] ? -d : d);
      }
  SmoothBinomial(dims, &g.phi);
  return g;
}

}  // namespace tp::haptic
