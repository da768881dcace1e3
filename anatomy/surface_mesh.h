// A triangle surface in the CT frame (metres), with PLY and OBJ writers and a PLY reader.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace tp {

struct SurfaceMesh {
  std::vector<Eigen::Vector3d> vertices;   // CT frame, metres
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise seen from outside

  // Axis-aligned bounds of the vertices; both zero for an empty mesh.
  Eigen::Vector3d BoundsMin() const;
  Eigen::Vector3d BoundsMax() const;
  // Sum of the triangles' areas, m^2.
  double Area() const;
};

// Binary little-endian PLY (float x y z; uchar-count int faces). Throws tp::InputError naming the
// path when it cannot be written.
void WritePly(const SurfaceMesh& mesh, const std::string& path);
// Wavefront OBJ (v / f lines, 1-based). Throws tp::InputError naming the path.
void WriteObj(const SurfaceMesh& mesh, const std::string& path);
// Picks PLY or OBJ by the extension of `path` (.ply, .obj); throws tp::InputError otherwise.
void WriteMesh(const SurfaceMesh& mesh, const std::string& path);
// Reads a PLY written by WritePly (binary little-endian, vertex x y z float, face list uchar int).
// Throws tp::InputError naming the path and the element or property it does not support.
SurfaceMesh ReadPly(const std::string& path);

// Binary PLY of points only (float x y z), the exchange format with the Open3D peer.
void WritePointsPly(const std::vector<Eigen::Vector3d>& points, const std::string& path);

}  // namespace tp
