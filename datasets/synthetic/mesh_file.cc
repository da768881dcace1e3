#include "datasets/synthetic/mesh_file.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "core/check.h"

namespace tp {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string StripCr(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  return s;
}

// PLY scalar types (both the classic and the sized names).
enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool ParsePlyType(const std::string& name, PlyType* t) {
  static const std::map<std::string, PlyType> kTypes = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  const auto it = kTypes.find(name);
  if (it == kTypes.end()) return false;
  *t = it->second;
  return true;
}

int PlySize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // lists only
  PlyType type = PlyType::kFloat32;      // the value (or the list items') type
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

// Reads scalars from the binary body, checking for truncation.
class BinaryReader {
 public:
  BinaryReader(std::istream& in, bool big_endian, const std::string& path)
      : in_(in), big_(big_endian), path_(path) {}

  double Read(PlyType t, const std::string& what) {
    unsigned char b[8];
    const int n = PlySize(t);
    in_.read(reinterpret_cast<char*>(b), n);
    TP_THROW_UNLESS(in_.gcount() == n,
                    path_ << ": " << what << ": file ends early (truncated binary PLY body)");
    const bool host_little = [] {
      const uint16_t one = 1;
      unsigned char c;
      std::memcpy(&c, &one, 1);
      return c == 1;
    }();
    if (big_ == host_little) std::reverse(b, b + n);
    switch (t) {
      case PlyType::kInt8: {
        int8_t v;
        std::memcpy(&v, b, 1);
        return v;
      }
      case PlyType::kUint8:
        return b[0];
      case PlyType::kInt16: {
        int16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      case PlyType::kUint16: {
        uint16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      case PlyType::kInt32: {
        int32_t v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case PlyType::kUint32: {
        uint32_t v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case PlyType::kFloat32: {
        float v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case PlyType::kFloat64: {
        double v;
        std::memcpy(&v, b, 8);
        return v;
      }
    }
    return 0;
  }

 private:
  std::istream& in_;
  bool big_;
  std::string path_;
};

// Appends the fan triangulation of `poly` (vertex indices) after checking them against the vertex
// count; `where` names the face for messages.
void AddPolygon(const std::vector<int64_t>& poly, int64_t num_vertices, const std::string& where,
                std::vector<Eigen::Vector3i>* triangles) {
  TP_THROW_UNLESS(poly.size() >= 3,
                  where << ": a face needs at least 3 vertices, got " << poly.size());
  for (int64_t i : poly)
    TP_THROW_UNLESS(i >= 0 && i < num_vertices, where << ": vertex index " << i
                                                      << " out of range (the file has "
                                                      << num_vertices << " vertices)");
  for (size_t k = 1; k + 1 < poly.size(); ++k)
    triangles->push_back(Eigen::Vector3i(static_cast<int>(poly[0]), static_cast<int>(poly[k]),
                                         static_cast<int>(poly[k + 1])));
}

void CheckVertex(const Eigen::Vector3d& v, const std::string& where) {
  TP_THROW_UNLESS(v.allFinite(), where << ": non-finite coordinate (" << v.x() << ", " << v.y()
                                       << ", " << v.z() << ")");
}

Mesh ReadPly(const std::string& path, double scale) {
  std::ifstream in(path, std::ios::binary);
  TP_THROW_UNLESS(in.good(), path << ": cannot open mesh file");
  std::string line;
  int line_no = 0;
  auto next_line = [&]() -> bool {
    if (!std::getline(in, line)) return false;
    ++line_no;
    line = StripCr(line);
    return true;
  };
  TP_THROW_UNLESS(next_line() && line == "ply",
                  path << ": line 1: not a PLY file (no 'ply' magic)");
  PlyFormat format = PlyFormat::kAscii;
  bool have_format = false, ended = false;
  std::vector<PlyElement> elements;
  while (next_line()) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word.empty() || word == "comment" || word == "obj_info") continue;
    const std::string at = path + ": header line " + std::to_string(line_no);
    if (word == "format") {
      std::string f, version;
      ls >> f >> version;
      if (f == "ascii")
        format = PlyFormat::kAscii;
      else if (f == "binary_little_endian")
        format = PlyFormat::kBinaryLittle;
      else if (f == "binary_big_endian")
        format = PlyFormat::kBinaryBig;
      else
        TP_THROW(at << ": unknown format '" << f
                    << "' (ascii, binary_little_endian, binary_big_endian)");
      have_format = true;
    } else if (word == "element") {
      PlyElement e;
      ls >> e.name >> e.count;
      TP_THROW_UNLESS(!ls.fail() && e.count >= 0, at << ": expected 'element NAME COUNT'");
      elements.push_back(e);
    } else if (word == "property") {
      TP_THROW_UNLESS(!elements.empty(), at << ": property before any element");
      PlyProperty p;
      std::string type;
      ls >> type;
      if (type == "list") {
        std::string count_type, item_type;
        ls >> count_type >> item_type >> p.name;
        p.is_list = true;
        TP_THROW_UNLESS(ParsePlyType(count_type, &p.count_type) && ParsePlyType(item_type, &p.type),
                        at << ": unknown list types '" << count_type << " " << item_type << "'");
      } else {
        ls >> p.name;
        TP_THROW_UNLESS(ParsePlyType(type, &p.type),
                        at << ": unknown property type '" << type << "'");
      }
      TP_THROW_UNLESS(!p.name.empty(), at << ": property without a name");
      elements.back().properties.push_back(p);
    } else if (word == "end_header") {
      ended = true;
      break;
    } else {
      TP_THROW(at << ": unexpected '" << word << "' in the header");
    }
  }
  TP_THROW_UNLESS(ended, path << ": no 'end_header' line");
  TP_THROW_UNLESS(have_format, path << ": no 'format' line in the header");

  Mesh mesh;
  int64_t num_vertices = -1;
  std::vector<std::pair<std::vector<int64_t>, std::string>> faces;  // checked after all elements
  BinaryReader bin(in, format == PlyFormat::kBinaryBig, path);
  // Element data, in header order.
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, iface = -1;
    for (size_t k = 0; k < e.properties.size(); ++k) {
      const PlyProperty& p = e.properties[k];
      if (is_vertex && !p.is_list) {
        if (p.name == "x") ix = static_cast<int>(k);
        if (p.name == "y") iy = static_cast<int>(k);
        if (p.name == "z") iz = static_cast<int>(k);
      }
      if (is_face && p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index"))
        iface = static_cast<int>(k);
    }
    if (is_vertex) {
      TP_THROW_UNLESS(ix >= 0 && iy >= 0 && iz >= 0,
                      path << ": element 'vertex' has no scalar properties x, y and z");
      TP_THROW_UNLESS(e.count <= std::numeric_limits<int>::max(),
                      path << ": element 'vertex': " << e.count << " vertices is too many");
      num_vertices = e.count;
      mesh.vertices.reserve(static_cast<size_t>(std::min<int64_t>(e.count, 1 << 24)));
    }
    if (is_face)
      TP_THROW_UNLESS(iface >= 0, path
                                      << ": element 'face' has no list property vertex_indices (or "
                                         "vertex_index)");
    for (int64_t i = 0; i < e.count; ++i) {
      const std::string where = path + ": element '" + e.name + "' " + std::to_string(i);
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      std::vector<int64_t> poly;
      if (format == PlyFormat::kAscii) {
        TP_THROW_UNLESS(next_line(), where << ": file ends early (expected " << e.count << ")");
        std::istringstream ls(line);
        const std::string at = path + ": line " + std::to_string(line_no) + " (" + e.name + " " +
                               std::to_string(i) + ")";
        for (size_t k = 0; k < e.properties.size(); ++k) {
          const PlyProperty& p = e.properties[k];
          std::string tok;
          auto number = [&](const std::string& what) {
            TP_THROW_UNLESS(static_cast<bool>(ls >> tok),
                            at << ": missing value of '" << what << "'");
            char* end = nullptr;
            const double d = std::strtod(tok.c_str(), &end);
            TP_THROW_UNLESS(end != tok.c_str() && *end == '\0',
                            at << ": '" << tok << "' is not a number (" << what << ")");
            return d;
          };
          if (p.is_list) {
            const double n = number(p.name + " count");
            TP_THROW_UNLESS(n >= 0 && n == std::floor(n) && n < 1e6,
                            at << ": bad list count " << n << " of '" << p.name << "'");
            for (int j = 0; j < static_cast<int>(n); ++j) {
              const double idx = number(p.name);
              if (static_cast<int>(k) == iface) poly.push_back(static_cast<int64_t>(idx));
            }
          } else {
            const double d = number(p.name);
            if (static_cast<int>(k) == ix) v.x() = d;
            if (static_cast<int>(k) == iy) v.y() = d;
            if (static_cast<int>(k) == iz) v.z() = d;
          }
        }
        if (is_face) faces.emplace_back(std::move(poly), at);
      } else {
        for (size_t k = 0; k < e.properties.size(); ++k) {
          const PlyProperty& p = e.properties[k];
          if (p.is_list) {
            const double n = bin.Read(p.count_type, where + " " + p.name + " count");
            TP_THROW_UNLESS(n >= 0 && n < 1e6,
                            where << ": bad list count " << n << " of '" << p.name << "'");
            for (int j = 0; j < static_cast<int>(n); ++j) {
              const double idx = bin.Read(p.type, where + " " + p.name);
              if (static_cast<int>(k) == iface) poly.push_back(static_cast<int64_t>(idx));
            }
          } else {
            const double d = bin.Read(p.type, where + " " + p.name);
            if (static_cast<int>(k) == ix) v.x() = d;
            if (static_cast<int>(k) == iy) v.y() = d;
            if (static_cast<int>(k) == iz) v.z() = d;
          }
        }
        if (is_face) faces.emplace_back(std::move(poly), where);
      }
      if (is_vertex) {
        CheckVertex(v, format == PlyFormat::kAscii ? path + ": line " + std::to_string(line_no) +
                                                         " (vertex " + std::to_string(i) + ")"
                                                   : where);
        mesh.vertices.push_back((scale * v).cast<float>());
      }
    }
  }
  TP_THROW_UNLESS(num_vertices >= 0, path << ": no 'vertex' element");
  for (const auto& [poly, where] : faces) AddPolygon(poly, num_vertices, where, &mesh.triangles);
  TP_THROW_UNLESS(!mesh.triangles.empty(), path << ": no triangles (element 'face' is missing or "
                                                   "empty)");
  return mesh;
}

Mesh ReadObj(const std::string& path, double scale) {
  std::ifstream in(path);
  TP_THROW_UNLESS(in.good(), path << ": cannot open mesh file");
  Mesh mesh;
  std::vector<std::pair<std::vector<int64_t>, std::string>> faces;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    const std::string at = path + ": line " + std::to_string(line_no);
    if (word == "v") {
      Eigen::Vector3d v;
      std::string tok[3];
      ls >> tok[0] >> tok[1] >> tok[2];
      for (int a = 0; a < 3; ++a) {
        char* end = nullptr;
        v[a] = std::strtod(tok[a].c_str(), &end);
        TP_THROW_UNLESS(!tok[a].empty() && *end == '\0',
                        at << ": 'v' needs three numbers, got '" << StripCr(line) << "'");
      }
      CheckVertex(v, at);
      mesh.vertices.push_back((scale * v).cast<float>());
    } else if (word == "f") {
      std::vector<int64_t> poly;
      std::string tok;
      while (ls >> tok) {
        // v, v/vt, v//vn or v/vt/vn: the vertex index comes first.
        const std::string first = tok.substr(0, tok.find('/'));
        char* end = nullptr;
        const long long idx = std::strtoll(first.c_str(), &end, 10);
        TP_THROW_UNLESS(!first.empty() && *end == '\0' && idx != 0,
                        at << ": bad face vertex '" << tok << "' (1-based or negative index)");
        // Negative indices count back from the vertices read so far.
        poly.push_back(idx > 0 ? idx - 1 : static_cast<int64_t>(mesh.vertices.size()) + idx);
      }
      faces.emplace_back(std::move(poly), at);
    }
    // vt, vn, g, o, s, usemtl, mtllib, comments: not needed.
  }
  const auto n = static_cast<int64_t>(mesh.vertices.size());
  for (const auto& [poly, where] : faces) AddPolygon(poly, n, where, &mesh.triangles);
  TP_THROW_UNLESS(!mesh.triangles.empty(), path << ": no triangles (no 'f' lines)");
  return mesh;
}

}  // namespace

Mesh ReadMeshFile(const std::string& path, const MeshFileOptions& options) {
  TP_THROW_UNLESS(std::isfinite(options.scale) && options.scale > 0,
                  path << ": mesh scale must be positive, got " << options.scale);
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  TP_THROW_UNLESS(ext == ".ply" || ext == ".obj",
                  path << ": unknown mesh file extension '" << ext << "' (.ply, .obj)");
  std::error_code ec;
  TP_THROW_UNLESS(std::filesystem::is_regular_file(path, ec), path << ": mesh file not found");
  return ext == ".ply" ? ReadPly(path, options.scale) : ReadObj(path, options.scale);
}

Mesh BoxProjectUv(const Mesh& mesh) {
  // Offsets per projection axis (metres), as MakeBox shifts its faces, so that the x, y and z
  // regions do not show the same texture patch.
  const Eigen::Vector2f kOffset[3] = {{0.0f, 0.0f}, {0.37f, 0.61f}, {0.74f, 1.22f}};
  Mesh out;
  std::vector<std::array<int, 3>> copy(mesh.vertices.size(), {-1, -1, -1});
  out.triangles.reserve(mesh.triangles.size());
  for (const Eigen::Vector3i& tri : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices[tri[0]];
    const Eigen::Vector3f n =
        (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a).cwiseAbs();
    int axis = 0;
    if (n.y() > n[axis]) axis = 1;
    if (n.z() > n[axis]) axis = 2;
    Eigen::Vector3i t;
    for (int k = 0; k < 3; ++k) {
      int& c = copy[tri[k]][axis];
      if (c < 0) {
        const Eigen::Vector3f& p = mesh.vertices[tri[k]];
        c = static_cast<int>(out.vertices.size());
        out.vertices.push_back(p);
        const Eigen::Vector2f uv = axis == 0   ? Eigen::Vector2f(p.y(), p.z())
                                   : axis == 1 ? Eigen::Vector2f(p.x(), p.z())
                                               : Eigen::Vector2f(p.x(), p.y());
        out.uv.push_back(uv + kOffset[axis]);
      }
      t[k] = c;
    }
    out.triangles.push_back(t);
  }
  return out;
}

}  // namespace tp
