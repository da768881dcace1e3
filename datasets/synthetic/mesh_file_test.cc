// `shape: mesh` (issue 16 part 2): PLY (ASCII, binary little- and big-endian) and OBJ readers,
// the box projection of texture coordinates, the scene loader's path resolution and scale, and
// the error paths. The known answer: a box written as a mesh file renders the same depth as
// `shape: box` of the same size, and the depth the renderer's geometry implies (camera 1 m above
// a box top at z = 0.10 m sees depth 0.90 m on its optical axis).
#include "datasets/synthetic/mesh_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>

#include "core/check.h"
#include "core/test_support.h"
#include "core/yaml.h"
#include "datasets/synthetic/renderer.h"

namespace tp {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A box of the given size centred on the origin: 8 corners, 6 faces as quads (counter-clockwise
// seen from outside).
struct QuadMesh {
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 4>> quads;
};

QuadMesh BoxQuads(const Eigen::Vector3d& size) {
  QuadMesh m;
  const Eigen::Vector3d h = size / 2;
  for (int i = 0; i < 8; ++i)
    m.v.push_back({(i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z()});
  m.quads = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  return m;
}

void WriteAsciiPly(const QuadMesh& m, const std::string& path, double unit = 1.0) {
  std::ofstream out(path);
  out.precision(17);
  // Extra vertex properties and an extra element that the reader must skip.
  out << "ply\nformat ascii 1.0\ncomment a box\nelement vertex " << m.v.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      << "element face " << m.quads.size() << "\nproperty list uchar int vertex_indices\n"
      << "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  for (const auto& p : m.v)
    out << static_cast<float>(p.x() / unit) << " " << static_cast<float>(p.y() / unit) << " "
        << static_cast<float>(p.z() / unit) << " 200\n";
  for (const auto& q : m.quads)
    out << "4 " << q[0] << " " << q[1] << " " << q[2] << " " << q[3] << "\n";
  out << "0 1\n";
}

template <typename T>
void Put(std::ofstream& out, T v, bool big_endian) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian) std::reverse(b, b + sizeof(T));  // the test machine is little-endian (x86-64)
  out.write(reinterpret_cast<const char*>(b), sizeof(T));
}

// Binary PLY with double vertices, a normal per vertex and faces as uint8-count uint32 lists
// (the types differ from the ASCII file's on purpose).
void WriteBinaryPly(const QuadMesh& m, const std::string& path, bool big_endian = false) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\r\nformat " << (big_endian ? "binary_big_endian" : "binary_little_endian")
      << " 1.0\r\nelement vertex " << m.v.size()
      << "\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nproperty float nx\r\n"
      << "element face " << m.quads.size()
      << "\r\nproperty uint8 flags\r\nproperty list uint8 uint32 vertex_index\r\nend_header\n";
  for (const auto& p : m.v) {
    for (int a = 0; a < 3; ++a) Put<double>(out, static_cast<float>(p[a]), big_endian);
    Put<float>(out, 0.5f, big_endian);
  }
  for (const auto& q : m.quads) {
    Put<uint8_t>(out, 7, big_endian);
    Put<uint8_t>(out, 4, big_endian);
    for (int k : q) Put<uint32_t>(out, static_cast<uint32_t>(k), big_endian);
  }
}

// OBJ with v/vt/vn tokens and negative (relative) indices on every other face.
void WriteObj(const QuadMesh& m, const std::string& path) {
  std::ofstream out(path);
  out.precision(17);
  out << "# a box\no box\n";
  for (const auto& p : m.v)
    out << "v " << static_cast<float>(p.x()) << " " << static_cast<float>(p.y()) << " "
        << static_cast<float>(p.z()) << "\n";
  out << "vt 0 0\nvn 0 0 1\n";
  const int n = static_cast<int>(m.v.size());
  for (size_t f = 0; f < m.quads.size(); ++f) {
    out << "f";
    for (int k : m.quads[f]) {
      if (f % 2)
        out << " " << (k - n) << "/1/1";
      else
        out << " " << (k + 1);
    }
    out << "\n";
  }
}

class MeshFileTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("mesh_file_test"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  std::string dir_;
};

const Eigen::Vector3d kBoxSize(0.30, 0.20, 0.10);

// One object (a box shape or a mesh file) at z = 0.05 (its top at z = 0.10) and one camera 1 m
// above the origin looking down, plus a tilted camera that sees three faces.
std::string SceneYaml(const std::string& object) {
  return R"(
name: mesh_vs_box
fps: 10
num_frames: 1
light: {shadows: false}
objects:
  - {name: obj, id: 1, pose: {translation: [0, 0, 0.05], rpy_deg: [0, 0, 20]},
     texture: {type: solid}, )" +
         object + R"(}
cameras:
  - {name: top, width: 161, height: 121, fx: 150, fy: 150, cx: 80, cy: 60,
     pose: {eye: [0, 0, 1.0], target: [0, 0, 0], up: [0, 1, 0]}}
  - {name: tilted, width: 160, height: 120, fx: 150, fy: 150,
     pose: {eye: [0.35, -0.45, 0.5], target: [0, 0, 0.05]}}
)";
}

struct Rendered {
  cv::Mat depth_top, depth_tilted, mask_tilted;
};

Rendered RenderScene(const Scene& scene) {
  Renderer r(scene);
  RenderOptions o;
  o.sensor_effects = false;
  o.threads = 2;
  Rendered out;
  RenderOutput ro;
  r.RenderCamera("top", 0, o, &ro);
  out.depth_top = ro.depth.clone();
  r.RenderCamera("tilted", 0, o, &ro);
  out.depth_tilted = ro.depth.clone();
  out.mask_tilted = ro.mask.clone();
  return out;
}

TEST_F(MeshFileTest, BoxMeshFilesRenderTheDepthOfShapeBox) {
  const QuadMesh box = BoxQuads(kBoxSize);
  WriteAsciiPly(box, Path("box_ascii.ply"));
  WriteBinaryPly(box, Path("box_le.ply"));
  WriteBinaryPly(box, Path("box_be.ply"), true);
  WriteObj(box, Path("box.obj"));
  WriteAsciiPly(box, Path("box_mm.ply"), 0.001);  // millimetres
  const Scene ref_scene =
      ParseScene(SceneYaml("shape: box, size: [0.30, 0.20, 0.10]"), Path("ref.yaml"));
  const Rendered ref = RenderScene(ref_scene);
  // Known answer on the optical axis of the downward camera: 1.0 - 0.10 m.
  EXPECT_NEAR(ref.depth_top.at<float>(60, 80), 0.90f, 1e-6);
  const int box_pixels = cv::countNonZero(ref.mask_tilted);
  ASSERT_GT(box_pixels, 2000);  // 2780 of 19,200 pixels
  for (const char* file : {"box_ascii.ply", "box_le.ply", "box_be.ply", "box.obj", "box_mm.ply"}) {
    SCOPED_TRACE(file);
    const std::string extra = std::string(file) == "box_mm.ply" ? ", scale: 0.001" : "";
    // The scene file lies in dir_, the mesh path is relative to it.
    const Scene s =
        ParseScene(SceneYaml("shape: mesh, file: " + std::string(file) + extra), Path("s.yaml"));
    ASSERT_EQ(s.objects.size(), 1u);
    EXPECT_EQ(s.objects[0].mesh.triangles.size(), 12u);
    const Rendered got = RenderScene(s);
    EXPECT_NEAR(got.depth_top.at<float>(60, 80), 0.90f, 1e-6);
    // Same planes, another triangulation: float rounding only (1 um at 1 m).
    cv::Mat diff;
    cv::absdiff(got.depth_top, ref.depth_top, diff);
    double max_top = 0, max_tilted = 0;
    cv::minMaxLoc(diff, nullptr, &max_top);
    cv::absdiff(got.depth_tilted, ref.depth_tilted, diff);
    cv::minMaxLoc(diff, nullptr, &max_tilted);
    EXPECT_LT(max_top, 1e-6);
    EXPECT_LT(max_tilted, 1e-6);
    EXPECT_EQ(cv::countNonZero(got.mask_tilted != ref.mask_tilted), 0);
  }
}

TEST_F(MeshFileTest, AsciiAndBinaryPlyAndObjReadTheSame) {
  const QuadMesh box = BoxQuads(kBoxSize);
  WriteAsciiPly(box, Path("a.ply"));
  WriteBinaryPly(box, Path("b.ply"));
  WriteBinaryPly(box, Path("c.ply"), true);
  WriteObj(box, Path("d.OBJ"));
  const Mesh a = ReadMeshFile(Path("a.ply"));
  ASSERT_EQ(a.vertices.size(), 8u);
  ASSERT_EQ(a.triangles.size(), 12u);  // six quads fanned
  EXPECT_TRUE(a.uv.empty());
  for (const char* other : {"b.ply", "c.ply", "d.OBJ"}) {
    SCOPED_TRACE(other);
    const Mesh b = ReadMeshFile(Path(other));
    ASSERT_EQ(b.vertices.size(), a.vertices.size());
    ASSERT_EQ(b.triangles.size(), a.triangles.size());
    for (size_t i = 0; i < a.vertices.size(); ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]) << i;
    for (size_t i = 0; i < a.triangles.size(); ++i) EXPECT_EQ(a.triangles[i], b.triangles[i]) << i;
  }
  // The first quad 0 2 3 1 fans into (0 2 3) and (0 3 1).
  EXPECT_EQ(a.triangles[0], Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(a.triangles[1], Eigen::Vector3i(0, 3, 1));
  // Corner 7 is (+x, +y, +z).
  EXPECT_EQ(a.vertices[7], Eigen::Vector3f(0.15f, 0.10f, 0.05f));
}

TEST(BoxProjectUvTest, EachTriangleProjectsOntoItsMostFacingPlaneInMetres) {
  Mesh m;
  // One triangle facing +z (uv = x, y) and one facing +x (uv = y, z), sharing vertex 0.
  m.vertices = {{0.1f, 0.2f, 0.3f}, {0.5f, 0.2f, 0.3f}, {0.1f, 0.6f, 0.3f}, {0.1f, 0.2f, 0.9f}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  const Mesh p = BoxProjectUv(m);
  ASSERT_EQ(p.vertices.size(), 6u);  // vertices 0 and 2 duplicated for the second axis
  ASSERT_EQ(p.uv.size(), p.vertices.size());
  const Eigen::Vector2f z_offset(0.74f, 1.22f);  // mesh_file.cc's per-axis offsets
  EXPECT_TRUE(p.uv[p.triangles[0][1]].isApprox(Eigen::Vector2f(0.5f, 0.2f) + z_offset));
  EXPECT_TRUE(p.uv[p.triangles[1][2]].isApprox(Eigen::Vector2f(0.2f, 0.9f)));  // x axis: no offset
  for (int t = 0; t < 2; ++t)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(p.vertices[p.triangles[t][k]], m.vertices[m.triangles[t][k]]);
}

// The shipped surgery scene: where it lies its skin mesh is missing (the error says which file);
// next to a mesh (here a box standing in for scripts/surgery_scene.sh's skin) it loads with the
// docking rig and the turning head.
TEST_F(MeshFileTest, SurgerySceneNeedsItsMeshAndCarriesTheRig) {
  const std::string shipped = std::string(TP_SCENES_DIR) + "/surgery_remote.yaml";
  EXPECT_THAT(InputErrorMessage([&] { LoadScene(shipped); }),
              HasSubstr("surgery_anatomy/skin.ply: mesh file not found"));
  fs::create_directories(Path("surgery_anatomy"));
  WriteAsciiPly(BoxQuads(kBoxSize), Path("surgery_anatomy/skin.ply"));
  std::ofstream(Path("surgery_remote.yaml")) << ReadTextFile(shipped);
  const Scene s = LoadScene(Path("surgery_remote.yaml"));
  EXPECT_EQ(s.cameras.size(), 7u);
  EXPECT_EQ(s.triples.size(), 3u);
  EXPECT_TRUE(s.IsDynamic("head"));
  // Still while the background is learned (frames 0-4), 4 degrees about z at the end.
  const Rigid3d h0 = s.WorldFrom("head", 0), h4 = s.WorldFrom("head", 0.4),
                h_end = s.WorldFrom("head", 1.5);
  EXPECT_LT((h0.ToMatrix4() - h4.ToMatrix4()).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::AngleAxisd turn(h_end.rotation * h0.rotation.inverse());
  EXPECT_NEAR(turn.angle() * 180 / M_PI, 4.0, 1e-9);
  EXPECT_NEAR(std::fabs(turn.axis().z()), 1.0, 1e-9);
  bool found = false;
  for (const SceneObject& o : s.objects)
    if (o.name == "skin") found = o.frame == "head" && o.id == 30 && o.mesh.triangles.size() == 12;
  EXPECT_TRUE(found);
}

// Each error names the file and the line, element or field at fault.
TEST_F(MeshFileTest, ErrorsNameTheFileAndTheFieldOrLine) {
  const std::string scene_file = Path("bad.yaml");
  auto scene_error = [&](const std::string& object) {
    return InputErrorMessage([&] { ParseScene(SceneYaml(object), scene_file); });
  };
  // Missing file: the scene field and the resolved path.
  std::string e = scene_error("shape: mesh, file: nothere.ply");
  EXPECT_THAT(e, HasSubstr(scene_file + ": objects[0].file"));
  EXPECT_THAT(e, HasSubstr(Path("nothere.ply") + ": mesh file not found"));
  // No file field.
  EXPECT_THAT(scene_error("shape: mesh"), HasSubstr("objects[0]"));
  EXPECT_THAT(scene_error("shape: mesh"), HasSubstr("file"));
  // Unknown extension.
  Write("m.stl", "solid x\n");
  EXPECT_THAT(scene_error("shape: mesh, file: m.stl"),
              HasSubstr(Path("m.stl") + ": unknown mesh file extension '.stl' (.ply, .obj)"));
  // Bad scale.
  WriteAsciiPly(BoxQuads(kBoxSize), Path("box.ply"));
  EXPECT_THAT(scene_error("shape: mesh, file: box.ply, scale: -1"),
              HasSubstr("objects[0].scale: must be positive"));
  // Face index out of range: ASCII names the line, binary the element.
  Write("oob.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 3\n");
  EXPECT_THAT(
      InputErrorMessage([&] { ReadMeshFile(Path("oob.ply")); }),
      HasSubstr(Path("oob.ply") + ": line 14 (face 1): vertex index 3 out of range (the file has 3 "
                                  "vertices)"));
  QuadMesh bad = BoxQuads(kBoxSize);
  bad.quads[4][2] = 8;
  WriteBinaryPly(bad, Path("oob_bin.ply"));
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("oob_bin.ply")); }),
              HasSubstr(Path("oob_bin.ply") + ": element 'face' 4: vertex index 8 out of range"));
  Write("oob.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("oob.obj")); }),
              HasSubstr(Path("oob.obj") + ": line 5: vertex index 3 out of range"));
  Write("neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("neg.obj")); }),
              HasSubstr(Path("neg.obj") + ": line 4: vertex index -1 out of range"));
  // No triangles.
  Write("empty.ply",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("empty.ply")); }),
              HasSubstr(Path("empty.ply") + ": no triangles"));
  Write("empty.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("empty.obj")); }),
              HasSubstr(Path("empty.obj") + ": no triangles"));
  // Non-finite vertex: ASCII nan (line), binary inf (element), OBJ (line).
  Write("nan.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("nan.ply")); }),
              HasSubstr(Path("nan.ply") + ": line 11 (vertex 1): non-finite coordinate"));
  QuadMesh inf = BoxQuads(kBoxSize);
  inf.v[5].z() = std::numeric_limits<double>::infinity();
  WriteBinaryPly(inf, Path("inf.ply"));
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("inf.ply")); }),
              HasSubstr(Path("inf.ply") + ": element 'vertex' 5: non-finite coordinate"));
  Write("inf.obj", "v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("inf.obj")); }),
              HasSubstr(Path("inf.obj") + ": line 2: non-finite coordinate"));
  // Malformed files: not a PLY, truncated binary body, a non-number in ASCII, a bad OBJ line.
  Write("notply.ply", "hello\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("notply.ply")); }),
              HasSubstr(Path("notply.ply") + ": line 1: not a PLY file"));
  WriteBinaryPly(BoxQuads(kBoxSize), Path("trunc.ply"));
  fs::resize_file(Path("trunc.ply"), fs::file_size(Path("trunc.ply")) - 10);
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("trunc.ply")); }),
              HasSubstr(Path("trunc.ply") + ": element 'face' 5 vertex_index: file ends early"));
  Write("word.ply",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 zero 0\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("word.ply")); }),
              HasSubstr(Path("word.ply") + ": line 8 (vertex 0): 'zero' is not a number (y)"));
  Write("novertex.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("novertex.ply")); }),
              HasSubstr(Path("novertex.ply") + ": element 'vertex' has no scalar properties x, y "
                                               "and z"));
  Write("bad.obj", "v 0 0\n");
  EXPECT_THAT(InputErrorMessage([&] { ReadMeshFile(Path("bad.obj")); }),
              HasSubstr(Path("bad.obj") + ": line 1: 'v' needs three numbers"));
}

}  // namespace
}  // namespace tp
