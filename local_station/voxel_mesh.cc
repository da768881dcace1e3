#include "local_station/voxel_mesh.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

#include "core/check.h"

namespace tp::station {

void VoxelSetOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(voxel_m) && voxel_m > 0,
                  "VoxelSetOptions.voxel_m must be > 0, got " << voxel_m);
  TP_THROW_UNLESS(min_points >= 1, "VoxelSetOptions.min_points must be >= 1, got " << min_points);
}

std::vector<Eigen::Vector3i> OccupiedVoxels(const std::vector<Eigen::Vector3d>& points,
                                            const VoxelSetOptions& options) {
  options.Check();
  std::unordered_map<uint64_t, int> count;
  count.reserve(points.size());
  std::vector<Eigen::Vector3i> out;
  const double inv = 1.0 / options.voxel_m;
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = p * inv;
    if (q.cwiseAbs().maxCoeff() > 1e6) continue;  // beyond the key's 21 bits per axis
    const int64_t x = std::llround(q.x()), y = std::llround(q.y()), z = std::llround(q.z());
    const uint64_t key = (static_cast<uint64_t>(x + (1 << 20)) << 42) |
                         (static_cast<uint64_t>(y + (1 << 20)) << 21) |
                         static_cast<uint64_t>(z + (1 << 20));
    if (++count[key] == options.min_points)
      out.emplace_back(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z));
  }
  return out;
}

haptic::TriangleMesh GreedyVoxelMesh(const std::vector<Eigen::Vector3i>& voxels, double v,
                                     const std::string& context) {
  TP_THROW_UNLESS(!voxels.empty(), context << ": no voxels");
  TP_THROW_UNLESS(std::isfinite(v) && v > 0, context << ": voxel side must be > 0, got " << v);
  Eigen::Vector3i lo = voxels[0], hi = voxels[0];
  for (const Eigen::Vector3i& p : voxels) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3i n = hi - lo + Eigen::Vector3i::Ones();
  TP_THROW_UNLESS(n.maxCoeff() <= 4096,
                  context << ": voxel extent " << n.transpose() << " exceeds 4096 on an axis");
  // Sparse: a hash set of the voxels (offset to >= 1 so that neighbours stay non-negative), the
  // exposed faces bucketed by (axis, side, slice), each bucket merged on a mask over its own
  // bounds.
  auto key = [](int x, int y, int z) {
    return (static_cast<uint64_t>(x) << 26) | (static_cast<uint64_t>(y) << 13) |
           static_cast<uint64_t>(z);
  };
  std::unordered_set<uint64_t> occ;
  occ.reserve(voxels.size() * 2);
  for (const Eigen::Vector3i& p : voxels) {
    const Eigen::Vector3i q = p - lo + Eigen::Vector3i::Ones();
    occ.insert(key(q.x(), q.y(), q.z()));
  }
  std::map<std::tuple<int, int, int>, std::vector<std::pair<int, int>>>
      buckets;  // (axis, side, slice) -> (u, w)
  for (const Eigen::Vector3i& p : voxels) {
    const Eigen::Vector3i q = p - lo + Eigen::Vector3i::Ones();
    for (int a = 0; a < 3; ++a)
      for (int s = -1; s <= 1; s += 2) {
        Eigen::Vector3i m = q;
        m[a] += s;
        if (occ.count(key(m.x(), m.y(), m.z()))) continue;
        buckets[{a, s, q[a]}].emplace_back(q[(a + 1) % 3], q[(a + 2) % 3]);
      }
  }
  haptic::TriangleMesh mesh;
  std::vector<uint8_t> mask;
  const Eigen::Vector3i origin = lo - Eigen::Vector3i::Ones();  // voxel coordinate of offset 0
  for (const auto& [slice, faces] : buckets) {
    // Plain copies: a lambda below captures them (C++17 cannot capture structured bindings).
    const int a = std::get<0>(slice), s = std::get<1>(slice), k = std::get<2>(slice);
    const int u = (a + 1) % 3, w = (a + 2) % 3;  // e_u x e_w = e_a
    int u0 = faces[0].first, u1 = u0, w0 = faces[0].second, w1 = w0;
    for (const auto& [fu, fw] : faces) {
      u0 = std::min(u0, fu);
      u1 = std::max(u1, fu);
      w0 = std::min(w0, fw);
      w1 = std::max(w1, fw);
    }
    const int nu = u1 - u0 + 1, nw = w1 - w0 + 1;
    mask.assign(static_cast<size_t>(nu) * nw, 0);
    for (const auto& [fu, fw] : faces) mask[static_cast<size_t>(fw - w0) * nu + (fu - u0)] = 1;
    for (int j = 0; j < nw; ++j)
      for (int i = 0; i < nu; ++i) {
        if (!mask[static_cast<size_t>(j) * nu + i]) continue;
        int i1 = i;
        while (i1 + 1 < nu && mask[static_cast<size_t>(j) * nu + i1 + 1]) ++i1;
        int j1 = j;
        for (bool full = true; full && j1 + 1 < nw;) {
          for (int t = i; t <= i1; ++t)
            if (!mask[static_cast<size_t>(j1 + 1) * nu + t]) {
              full = false;
              break;
            }
          if (full) ++j1;
        }
        for (int jj = j; jj <= j1; ++jj)
          for (int t = i; t <= i1; ++t) mask[static_cast<size_t>(jj) * nu + t] = 0;
        // Rectangle [i - 0.5, i1 + 0.5] x [j - 0.5, j1 + 0.5] (mask cells) in the plane k + s/2.
        auto corner = [&](double cu, double cw) {
          Eigen::Vector3d p;
          p[a] = (k + origin[a] + 0.5 * s) * v;
          p[u] = (cu + u0 + origin[u]) * v;
          p[w] = (cw + w0 + origin[w]) * v;
          return p;
        };
        const int base = static_cast<int>(mesh.vertices.size());
        mesh.vertices.push_back(corner(i - 0.5, j - 0.5));
        mesh.vertices.push_back(corner(i1 + 0.5, j - 0.5));
        mesh.vertices.push_back(corner(i1 + 0.5, j1 + 0.5));
        mesh.vertices.push_back(corner(i - 0.5, j1 + 0.5));
        if (s > 0) {
          mesh.triangles.emplace_back(base, base + 1, base + 2);
          mesh.triangles.emplace_back(base, base + 2, base + 3);
        } else {
          mesh.triangles.emplace_back(base, base + 2, base + 1);
          mesh.triangles.emplace_back(base, base + 3, base + 2);
        }
      }
  }
  return mesh;
}

}  // namespace tp::station
