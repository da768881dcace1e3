// Triangle meshes from files for the synthetic world's `shape: mesh` objects: PLY (Turk 1994's
// polygon file format: ASCII, binary little- or big-endian; the `vertex` element's x y z and the
// `face` element's vertex_indices / vertex_index list, polygons fanned into triangles, every other
// element and property skipped) and Wavefront OBJ (`v` and `f` lines, 1-based or negative indices,
// `v/vt/vn` tokens, polygons fanned). Written here, at the datasets layer, because the scene loader
// may include only core/ and calib/.
//
// Texture coordinates: a mesh file carries none that the procedural textures could use (they take
// (u, v) in metres), so BoxProjectUv gives each triangle the planar projection onto the coordinate
// plane most facing it (the largest component of its normal picks the axis; x: (y, z), y: (x, z),
// z: (x, y), in metres, shifted by a per-axis offset so that the three planes do not repeat one
// another). A vertex used by triangles of different axes is duplicated per axis, so the texture is
// continuous within each of the three regions and seams only where the region changes, like the
// faces of `shape: box`.
#pragma once

#include <string>

#include "datasets/synthetic/scene.h"

namespace tp {

struct MeshFileOptions {
  double scale = 1.0;  // multiplies every coordinate (e.g. 0.001 for a file in millimetres)
};

// Reads a .ply or .obj file (by its extension, case-insensitive) into vertices (scaled) and
// triangles; uv is left empty. Throws tp::InputError naming the file and the field or line at
// fault: a missing file, an unknown extension, a malformed header or line, a face index out of
// range, a non-finite vertex, no triangles.
Mesh ReadMeshFile(const std::string& path, const MeshFileOptions& options = {});

// The box projection described above: returns a mesh with uv per vertex (vertices duplicated where
// the projection axis changes) and the same triangles' geometry.
Mesh BoxProjectUv(const Mesh& mesh);

}  // namespace tp
