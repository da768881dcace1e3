// A triangle mesh with one received colour per triangle: the form in which one piece of the world
// model (world_model.h) is handed to both readers, the contact (its geometry, as an FCL BVH) and
// the overlay (its geometry and colours, in an Embree scene). Station frame (= the remote world
// frame), metres.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "haptic_ctrl/collision_model.h"

namespace tp::station {

struct ColoredMesh {
  haptic::TriangleMesh mesh;                // station frame, m
  std::vector<std::array<uint8_t, 3>> rgb;  // per triangle (same size as mesh.triangles), RGB
  bool empty() const { return mesh.triangles.empty(); }
};

}  // namespace tp::station
