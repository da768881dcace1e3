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
#include <cstdint>
#include <string>
#include <vector>

#include "haptic_ctrl/contact.h"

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

}  // namespace tp::station
