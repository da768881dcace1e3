// The collision model's surface from received points, with few triangles: occupied voxels (side v,
// centred on integer multiples of v, as haptic::VoxelBoxMesh), and their exposed faces merged into
// maximal rectangles per slice ("greedy meshing"), two triangles per rectangle, outward winding.
//
// It bounds the same solid as haptic::VoxelBoxMesh (the union of the voxel boxes) with the same
// outward normals, in far fewer triangles on flat surfaces (a face of n x m voxels: 2 triangles
// instead of 2nm), which is what the FCL BVH build and the 1 kHz contact queries cost. Measured on
// the docking stream (2.5 mm voxels): see local_station/README.md.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "haptic_ctrl/contact.h"
#include "local_station/colored_mesh.h"

namespace tp::station {

struct VoxelSetOptions {
  double voxel_m = 0.0025;  // voxel side, m, > 0
  int min_points = 3;       // points a voxel needs to count as occupied, >= 1
  void Check() const;       // throws InputError naming the field
};

// Integer voxel coordinates of the voxels holding >= min_points of `points` (station frame, m);
// each voxel once, in first-filled order. Non-finite points are skipped.
std::vector<Eigen::Vector3i> OccupiedVoxels(const std::vector<Eigen::Vector3d>& points,
                                            const VoxelSetOptions& options);

// The merged surface of `voxels` (side voxel_m). Throws InputError (prefixed by `context`) when the
// voxels' extent exceeds 4096 voxels on an axis or the set is empty.
haptic::TriangleMesh GreedyVoxelMesh(const std::vector<Eigen::Vector3i>& voxels, double voxel_m,
                                     const std::string& context);

// Points per voxel (side voxel_m, key VoxelKey of the integer coordinates; non-finite points and
// points beyond 2^20 voxels skipped).
using VoxelCounts = std::unordered_map<uint64_t, int>;
uint64_t VoxelKey(const Eigen::Vector3i& voxel);
VoxelCounts CountVoxelPoints(const std::vector<Eigen::Vector3d>& points, double voxel_m);

// COLOUR. OccupiedVoxels (same voxels, same order) and, per voxel, the mean RGB of ALL its points
// (rounded to nearest). Throws InputError when `colors` and `points` differ in size.
// With `base` (points of another set per voxel, e.g. the static background's): a voxel is occupied
// when it holds >= 1 of `points` and its points plus base's reach min_points, unless base reaches
// min_points on its own (that voxel is base's); its colour is the mean of `points` only.
void OccupiedVoxelsColored(const std::vector<Eigen::Vector3d>& points,
                           const std::vector<std::array<uint8_t, 3>>& colors,
                           const VoxelSetOptions& options, std::vector<Eigen::Vector3i>* voxels,
                           std::vector<std::array<uint8_t, 3>>* voxel_rgb,
                           const VoxelCounts* base = nullptr);

// GreedyVoxelMesh with one colour per triangle: a face takes the colour of the voxel it bounds, and
// faces merge into a rectangle only when their colours are equal after quantisation to
// `rgb_quantum` levels per step (each channel c -> c / rgb_quantum; 1: exact colours, 256: one
// class, i.e. the very triangles of GreedyVoxelMesh). A rectangle's colour is the mean (rounded)
// of its faces' voxel colours, so with rgb_quantum = 1 every triangle has exactly the mean received
// RGB of the voxel it bounds. Throws InputError as GreedyVoxelMesh, and for a colour count other
// than the voxel count or rgb_quantum outside 1..256.
ColoredMesh GreedyVoxelMeshColored(const std::vector<Eigen::Vector3i>& voxels,
                                   const std::vector<std::array<uint8_t, 3>>& voxel_rgb,
                                   double voxel_m, int rgb_quantum, const std::string& context);

}  // namespace tp::station
