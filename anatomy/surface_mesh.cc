#include "anatomy/surface_mesh.h"

#include <Eigen/Geometry>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/check.h"

namespace tp {
namespace {

std::ofstream OpenForWriting(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  std::ofstream out(path, std::ios::binary);
  TP_THROW_UNLESS(out.good(), path << ": cannot open for writing");
  return out;
}

template <typename T>
void Put(std::ofstream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace

Eigen::Vector3d SurfaceMesh::BoundsMin() const {
  if (vertices.empty()) return Eigen::Vector3d::Zero();
  Eigen::Vector3d m = vertices.front();
  for (const auto& v : vertices) m = m.cwiseMin(v);
  return m;
}

Eigen::Vector3d SurfaceMesh::BoundsMax() const {
  if (vertices.empty()) return Eigen::Vector3d::Zero();
  Eigen::Vector3d m = vertices.front();
  for (const auto& v : vertices) m = m.cwiseMax(v);
  return m;
}

double SurfaceMesh::Area() const {
  double a = 0;
  for (const auto& t : triangles) {
    a += 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
  }
  return a;
}

void WritePly(const SurfaceMesh& mesh, const std::string& path) {
  std::ofstream out = OpenForWriting(path);
  out << "ply\nformat binary_little_endian 1.0\ncomment CT frame, metres\nelement vertex "
      << mesh.vertices.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
      << "element face " << mesh.triangles.size()
      << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : mesh.vertices) {
    for (int a = 0; a < 3; ++a) Put(out, static_cast<float>(v[a]));
  }
  for (const auto& t : mesh.triangles) {
    Put(out, static_cast<std::uint8_t>(3));
    for (int a = 0; a < 3; ++a) Put(out, static_cast<std::int32_t>(t[a]));
  }
  TP_THROW_UNLESS(out.good(), path << ": write failed");
}

void WritePointsPly(const std::vector<Eigen::Vector3d>& points, const std::string& path) {
  std::ofstream out = OpenForWriting(path);
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& v : points) {
    for (int a = 0; a < 3; ++a) Put(out, static_cast<float>(v[a]));
  }
  TP_THROW_UNLESS(out.good(), path << ": write failed");
}

void WriteObj(const SurfaceMesh& mesh, const std::string& path) {
  std::ofstream out = OpenForWriting(path);
  out << "# CT frame, metres\n";
  out.precision(9);
  for (const auto& v : mesh.vertices) out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : mesh.triangles) {
    out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  }
  TP_THROW_UNLESS(out.good(), path << ": write failed");
}

void WriteMesh(const SurfaceMesh& mesh, const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".ply" || ext == ".PLY") return WritePly(mesh, path);
  if (ext == ".obj" || ext == ".OBJ") return WriteObj(mesh, path);
  TP_THROW(path << ": unknown mesh format '" << ext << "' (expected .ply or .obj)");
}

SurfaceMesh ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  TP_THROW_UNLESS(in.good(), path << ": cannot open");
  std::string line;
  std::getline(in, line);
  TP_THROW_UNLESS(line == "ply", path << ": not a PLY file");
  std::size_t n_vertices = 0, n_faces = 0;
  int vertex_props = 0;
  std::string element;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      std::string fmt;
      ls >> fmt;
      TP_THROW_UNLESS(fmt == "binary_little_endian",
                      path << ": format " << fmt << " not supported (binary_little_endian)");
    } else if (word == "element") {
      ls >> element;
      if (element == "vertex")
        ls >> n_vertices;
      else if (element == "face")
        ls >> n_faces;
      else
        TP_THROW(path << ": element " << element << " not supported");
    } else if (word == "property" && element == "vertex") {
      std::string type;
      ls >> type;
      TP_THROW_UNLESS(type == "float",
                      path << ": vertex property type " << type << " not supported (float)");
      ++vertex_props;
    }
  }
  TP_THROW_UNLESS(vertex_props == 3,
                  path << ": " << vertex_props << " vertex properties; expected x y z");
  SurfaceMesh mesh;
  mesh.vertices.resize(n_vertices);
  for (auto& v : mesh.vertices) {
    float f[3];
    in.read(reinterpret_cast<char*>(f), sizeof(f));
    v = Eigen::Vector3d(f[0], f[1], f[2]);
  }
  mesh.triangles.resize(n_faces);
  for (auto& t : mesh.triangles) {
    std::uint8_t count = 0;
    in.read(reinterpret_cast<char*>(&count), 1);
    TP_THROW_UNLESS(count == 3, path << ": a face with " << int{count} << " vertices");
    std::int32_t idx[3];
    in.read(reinterpret_cast<char*>(idx), sizeof(idx));
    t = Eigen::Vector3i(idx[0], idx[1], idx[2]);
  }
  TP_THROW_UNLESS(in.good(), path << ": truncated data");
  return mesh;
}

}  // namespace tp
