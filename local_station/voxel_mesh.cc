#include "local_station/voxel_mesh.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "core/check.h"

namespace tp::station {

void VoxelSetOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(voxel_m) && voxel_m > 0, "VoxelSetOptions.voxel_m must be > 0, got " << voxel_m);
  TP_THROW_UNLESS(min_points >= 1, "VoxelSetOptions.min_points must be >= 1, got " << min_points);
}

std::vector<Eigen::Vector3i> OccupiedVoxels(const std::vector<Eigen::Vector3d>& points, const VoxelSetOptions& options) {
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
    const uint64_t key = (static_cast<uint64_t>(x + (1 << 20)) << 42) | (static_cast<uint64_t>(y + (1 << 20)) << 21) |
                         static_cast<uint64_t>(z + (1 << 20));
    if (++count[key] == options.min_points) out.emplace_back(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z));
  }
  return out;
}

haptic::TriangleMesh GreedyVoxelMesh(const std::vector<Eigen::Vector3i>& voxels, double v, const std::string& context) {
  TP_THROW_UNLESS(!voxels.empty(), context << ": no voxels");
  TP_THROW_UNLESS(std::isfinite(v) && v > 0, context << ": voxel side must be > 0, got " << v);
  Eigen::Vector3i lo = voxels[0], hi = voxels[0];
  for (const Eigen::Vector3i& p : voxels) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // A one-voxel empty border so that every neighbour lookup is inside the grid.
  lo -= Eigen::Vector3i::Ones();
  hi += Eigen::Vector3i::Ones();
  const Eigen::Vector3i n = hi - lo + Eigen::Vector3i::Ones();
  TP_THROW_UNLESS(n.maxCoeff() <= 4096, context << ": voxel extent " << n.transpose() << " exceeds 4096 on an axis");
  std::vector<uint8_t> occ(static_cast<size_t>(n.x()) * n.y() * n.z(), 0);
  auto at = [&](int x, int y, int z) -> uint8_t& { return occ[(static_cast<size_t>(z) * n.y() + y) * n.x() + x]; };
  for (const Eigen::Vector3i& p : voxels) {
    const Eigen::Vector3i q = p - lo;
    at(q.x(), q.y(), q.z()) = 1;
  }
  haptic::TriangleMesh mesh;
  std::vector<uint8_t> mask;
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, w = (a + 2) % 3;  // e_u x e_w = e_a
    for (int s = -1; s <= 1; s += 2) {
      mask.assign(static_cast<size_t>(n[u]) * n[w], 0);
      for (int k = 1; k < n[a] - 1; ++k) {
        // Exposed faces of slice k towards s*e_a.
        bool any = false;
        Eigen::Vector3i c;
        for (int j = 0; j < n[w]; ++j)
          for (int i = 0; i < n[u]; ++i) {
            c[a] = k;
            c[u] = i;
            c[w] = j;
            const bool here = at(c.x(), c.y(), c.z());
            c[a] = k + s;
            const bool exposed = here && !at(c.x(), c.y(), c.z());
            mask[static_cast<size_t>(j) * n[u] + i] = exposed;
            any |= exposed;
          }
        if (!any) continue;
        for (int j = 0; j < n[w]; ++j)
          for (int i = 0; i < n[u]; ++i) {
            if (!mask[static_cast<size_t>(j) * n[u] + i]) continue;
            int i1 = i;
            while (i1 + 1 < n[u] && mask[static_cast<size_t>(j) * n[u] + i1 + 1]) ++i1;
            int j1 = j;
            for (bool full = true; full && j1 + 1 < n[w];) {
              for (int t = i; t <= i1; ++t)
                if (!mask[static_cast<size_t>(j1 + 1) * n[u] + t]) {
                  full = false;
                  break;
                }
              if (full) ++j1;
            }
            for (int jj = j; jj <= j1; ++jj)
              for (int t = i; t <= i1; ++t) mask[static_cast<size_t>(jj) * n[u] + t] = 0;
            // Rectangle [i - 0.5, i1 + 0.5] x [j - 0.5, j1 + 0.5] in the plane k + s/2 (voxel units).
            auto corner = [&](double cu, double cw) {
              Eigen::Vector3d p;
              p[a] = (k + lo[a] + 0.5 * s) * v;
              p[u] = (cu + lo[u]) * v;
              p[w] = (cw + lo[w]) * v;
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
    }
  }
  return mesh;
}

}  // namespace tp::station
