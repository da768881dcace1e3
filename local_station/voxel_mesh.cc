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
    const uint64_t key =
        VoxelKey(Eigen::Vector3i(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z)));
    if (++count[key] == options.min_points)
      out.emplace_back(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z));
  }
  return out;
}

namespace {

// The greedy mesher of GreedyVoxelMesh and GreedyVoxelMeshColored: faces merge only within one
// colour class (`cls`, one per voxel; null: all one class); with `rgb` (one per voxel) the mean
// colour of each rectangle's faces goes to *out_rgb (one per triangle).
haptic::TriangleMesh Greedy(const std::vector<Eigen::Vector3i>& voxels, double v,
                            const std::vector<int>* cls,
                            const std::vector<std::array<uint8_t, 3>>* rgb,
                            std::vector<std::array<uint8_t, 3>>* out_rgb,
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
  struct Face {
    int u, w, voxel;
  };
  std::map<std::tuple<int, int, int>, std::vector<Face>> buckets;  // (axis, side, slice) -> faces
  for (int vi = 0; vi < static_cast<int>(voxels.size()); ++vi) {
    const Eigen::Vector3i q = voxels[vi] - lo + Eigen::Vector3i::Ones();
    for (int a = 0; a < 3; ++a)
      for (int s = -1; s <= 1; s += 2) {
        Eigen::Vector3i m = q;
        m[a] += s;
        if (occ.count(key(m.x(), m.y(), m.z()))) continue;
        buckets[{a, s, q[a]}].push_back({q[(a + 1) % 3], q[(a + 2) % 3], vi});
      }
  }
  haptic::TriangleMesh mesh;
  std::vector<int> mask;   // 0: no face; else the face's colour class + 1
  std::vector<int> owner;  // the voxel of each face

  const Eigen::Vector3i origin = lo - Eigen::Vector3i::Ones();  // voxel coordinate of offset 0
  for (const auto& [slice, faces] : buckets) {
    // Plain copies: a lambda below captures them (C++17 cannot capture structured bindings).
    const int a = std::get<0>(slice), s = std::get<1>(slice), k = std::get<2>(slice);
    const int u = (a + 1) % 3, w = (a + 2) % 3;  // e_u x e_w = e_a
    int u0 = faces[0].u, u1 = u0, w0 = faces[0].w, w1 = w0;
    for (const Face& f : faces) {
      u0 = std::min(u0, f.u);
      u1 = std::max(u1, f.u);
      w0 = std::min(w0, f.w);
      w1 = std::max(w1, f.w);
    }
    const int nu = u1 - u0 + 1, nw = w1 - w0 + 1;
    mask.assign(static_cast<size_t>(nu) * nw, 0);
    if (rgb) owner.assign(static_cast<size_t>(nu) * nw, -1);
    for (const Face& f : faces) {
      const size_t c = static_cast<size_t>(f.w - w0) * nu + (f.u - u0);
      mask[c] = cls ? (*cls)[f.voxel] + 1 : 1;
      if (rgb) owner[c] = f.voxel;
    }
    for (int j = 0; j < nw; ++j)
      for (int i = 0; i < nu; ++i) {
        const int label = mask[static_cast<size_t>(j) * nu + i];
        if (!label) continue;
        int i1 = i;
        while (i1 + 1 < nu && mask[static_cast<size_t>(j) * nu + i1 + 1] == label) ++i1;
        int j1 = j;
        for (bool full = true; full && j1 + 1 < nw;) {
          for (int t = i; t <= i1; ++t)
            if (mask[static_cast<size_t>(j1 + 1) * nu + t] != label) {
              full = false;
              break;
            }
          if (full) ++j1;
        }
        std::array<int64_t, 3> sum = {0, 0, 0};
        for (int jj = j; jj <= j1; ++jj)
          for (int t = i; t <= i1; ++t) {
            const size_t c = static_cast<size_t>(jj) * nu + t;
            mask[c] = 0;
            if (rgb)
              for (int ch = 0; ch < 3; ++ch) sum[ch] += (*rgb)[owner[c]][ch];
          }
        if (rgb) {
          const int64_t cells = static_cast<int64_t>(j1 - j + 1) * (i1 - i + 1);
          std::array<uint8_t, 3> mean;
          for (int ch = 0; ch < 3; ++ch)
            mean[ch] = static_cast<uint8_t>((sum[ch] + cells / 2) / cells);  // rounded
          out_rgb->push_back(mean);
          out_rgb->push_back(mean);
        }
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

}  // namespace

haptic::TriangleMesh GreedyVoxelMesh(const std::vector<Eigen::Vector3i>& voxels, double v,
                                     const std::string& context) {
  return Greedy(voxels, v, nullptr, nullptr, nullptr, context);
}

uint64_t VoxelKey(const Eigen::Vector3i& v) {
  return (static_cast<uint64_t>(v.x() + (1 << 20)) << 42) |
         (static_cast<uint64_t>(v.y() + (1 << 20)) << 21) |
         static_cast<uint64_t>(v.z() + (1 << 20));
}

VoxelCounts CountVoxelPoints(const std::vector<Eigen::Vector3d>& points, double voxel_m) {
  TP_THROW_UNLESS(std::isfinite(voxel_m) && voxel_m > 0,
                  "CountVoxelPoints: voxel_m must be > 0, got " << voxel_m);
  VoxelCounts out;
  out.reserve(points.size());
  const double inv = 1.0 / voxel_m;
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = p * inv;
    if (q.cwiseAbs().maxCoeff() > 1e6) continue;
    ++out[VoxelKey(Eigen::Vector3i(static_cast<int>(std::llround(q.x())),
                                   static_cast<int>(std::llround(q.y())),
                                   static_cast<int>(std::llround(q.z()))))];
  }
  return out;
}

void OccupiedVoxelsColored(const std::vector<Eigen::Vector3d>& points,
                           const std::vector<std::array<uint8_t, 3>>& colors,
                           const VoxelSetOptions& options, std::vector<Eigen::Vector3i>* voxels,
                           std::vector<std::array<uint8_t, 3>>* voxel_rgb,
                           const VoxelCounts* base) {
  options.Check();
  TP_THROW_UNLESS(
      colors.size() == points.size(),
      "OccupiedVoxelsColored: " << colors.size() << " colours for " << points.size() << " points");
  struct Cell {
    int count = 0;
    int base = 0;    // base's points here
    int index = -1;  // into *voxels once occupied
    std::array<int64_t, 3> sum = {0, 0, 0};
  };
  std::unordered_map<uint64_t, Cell> cells;
  cells.reserve(points.size());
  std::vector<uint64_t> order;  // keys of the occupied cells, in first-filled order
  voxels->clear();
  voxel_rgb->clear();
  const double inv = 1.0 / options.voxel_m;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = p * inv;
    if (q.cwiseAbs().maxCoeff() > 1e6) continue;  // beyond the key's 21 bits per axis
    const int64_t x = std::llround(q.x()), y = std::llround(q.y()), z = std::llround(q.z());
    const uint64_t key =
        VoxelKey(Eigen::Vector3i(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z)));
    auto [it, fresh] = cells.try_emplace(key);
    Cell& c = it->second;
    if (fresh && base) {  // the points base holds here
      const auto b = base->find(key);
      c.base = b == base->end() ? 0 : b->second;
    }
    for (int ch = 0; ch < 3; ++ch) c.sum[ch] += colors[i][ch];
    if (c.base >= options.min_points) continue;      // base's own voxel
    if (++c.count + c.base == options.min_points) {  // base < min_points: reached once
      c.index = static_cast<int>(voxels->size());
      voxels->emplace_back(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z));
      order.push_back(key);
    }
  }
  voxel_rgb->resize(voxels->size());
  for (const uint64_t key : order) {
    const Cell& c = cells[key];
    for (int ch = 0; ch < 3; ++ch)
      (*voxel_rgb)[c.index][ch] = static_cast<uint8_t>((c.sum[ch] + c.count / 2) / c.count);
  }
}

ColoredMesh GreedyVoxelMeshColored(const std::vector<Eigen::Vector3i>& voxels,
                                   const std::vector<std::array<uint8_t, 3>>& voxel_rgb,
                                   double voxel_m, int rgb_quantum, const std::string& context) {
  TP_THROW_UNLESS(voxel_rgb.size() == voxels.size(), context << ": " << voxel_rgb.size()
                                                             << " colours for " << voxels.size()
                                                             << " voxels");
  TP_THROW_UNLESS(rgb_quantum >= 1 && rgb_quantum <= 256,
                  context << ": rgb_quantum must be in 1..256, got " << rgb_quantum);
  std::vector<int> cls(voxels.size());
  for (size_t i = 0; i < voxels.size(); ++i)
    cls[i] = (voxel_rgb[i][0] / rgb_quantum) * 65536 + (voxel_rgb[i][1] / rgb_quantum) * 256 +
             voxel_rgb[i][2] / rgb_quantum;
  ColoredMesh out;
  out.mesh = Greedy(voxels, voxel_m, &cls, &voxel_rgb, &out.rgb, context);
  return out;
}

}  // namespace tp::station
