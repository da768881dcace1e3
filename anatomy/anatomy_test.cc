#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "anatomy/ct_volume.h"
#include "anatomy/iso_surface.h"
#include "anatomy/surface_mesh.h"
#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

// Removes a test's scratch directory when the test ends, passed or failed.
struct RemoveOnExit {
  std::string dir;
  ~RemoveOnExit() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

// A volume holding a sphere: value = kSlope * (radius - distance from the centre), in "HU", so the
// iso-value 0 is the sphere and the field is linear across it (trilinear interpolation of a
// linear field is exact up to the sphere's curvature within one voxel).
CtVolume SphereVolume(double radius_m, const Eigen::Vector3d& centre_m) {
  CtVolume v;
  v.dims = Eigen::Vector3i(48, 44, 32);
  v.spacing_m = Eigen::Vector3d(1.0e-3, 1.1e-3, 1.5e-3);  // anisotropic, as a CT
  v.origin_m = Eigen::Vector3d(-0.020, 0.010, 0.300);     // not zero: the CT frame is tested
  v.values.resize(v.NumVoxels());
  constexpr double kSlope = 1e5;  // HU per metre
  for (int k = 0; k < v.dims.z(); ++k)
    for (int j = 0; j < v.dims.y(); ++j)
      for (int i = 0; i < v.dims.x(); ++i) {
        const Eigen::Vector3d p = v.CtFromIndex(Eigen::Vector3d(i, j, k));
        v.values[(static_cast<std::size_t>(k) * v.dims.y() + j) * v.dims.x() + i] =
            static_cast<float>(kSlope * (radius_m - (p - centre_m).norm()));
      }
  v.source = "sphere";
  return v;
}

TEST(IsoSurface, SphereWithinHalfAVoxel) {
  const double radius = 0.015;
  const Eigen::Vector3d centre(0.004, 0.034, 0.324);
  const CtVolume volume = SphereVolume(radius, centre);
  // Through a file too: the MetaImage writer and reader keep the CT frame.
  const std::string dir = testing::MakeTempDir("anatomy_sphere");
  const RemoveOnExit cleanup{dir};
  WriteCtVolumeMha(volume, dir + "/sphere.mha", /*compress=*/true);
  const CtVolume read = ReadCtVolume(dir + "/sphere.mha");
  ASSERT_EQ(read.dims, volume.dims);
  EXPECT_NEAR((read.origin_m - volume.origin_m).norm(), 0, 1e-9);
  EXPECT_NEAR((read.spacing_m - volume.spacing_m).norm(), 0, 1e-9);

  IsoSurfaceOptions options;
  options.iso_value = 0;
  options.max_triangles = 4000;  // decimated (from about 9000) and smoothed: the full pipeline
  IsoSurfaceReport report;
  const SurfaceMesh mesh = ExtractIsoSurface(read, options, &report);
  EXPECT_GT(report.triangles_iso, options.max_triangles);
  EXPECT_LE(report.triangles_final, options.max_triangles);
  EXPECT_EQ(report.pieces, 1);
  // Half the smallest voxel side: the bound.
  const double kHalfVoxel = 0.5 * volume.spacing_m.minCoeff();
  double worst = 0;
  for (const auto& p : mesh.vertices)
    worst = std::max(worst, std::abs((p - centre).norm() - radius));
  EXPECT_LT(worst, kHalfVoxel) << "worst radial error " << worst * 1e3 << " mm";
  // The surface is closed around the centre: its area is the sphere's within the same tolerance.
  const double area_lo = 4 * M_PI * std::pow(radius - kHalfVoxel, 2);
  const double area_hi = 4 * M_PI * std::pow(radius + kHalfVoxel, 2);
  EXPECT_GT(mesh.Area(), area_lo);
  EXPECT_LT(mesh.Area(), area_hi);
  // Outward winding: the normals point away from the centre.
  int outward = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                  .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    if (n.dot(mesh.vertices[t[0]] - centre) > 0) ++outward;
  }
  EXPECT_EQ(outward, static_cast<int>(mesh.triangles.size()));

  // PLY round trip.
  WritePly(mesh, dir + "/sphere.ply");
  const SurfaceMesh back = ReadPly(dir + "/sphere.ply");
  ASSERT_EQ(back.vertices.size(), mesh.vertices.size());
  ASSERT_EQ(back.triangles.size(), mesh.triangles.size());
  EXPECT_NEAR((back.vertices[7] - mesh.vertices[7]).norm(), 0, 1e-7);  // float precision
}

// --- Bad volumes: each gives its named error. -------------------------------------------------

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string MhaHeader(const std::string& dims, const std::string& spacing) {
  return "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
         "CompressedData = False\nDimSize = " +
         dims + "\nElementSpacing = " + spacing +
         "\nOffset = 0 0 0\nElementType = MET_SHORT\nElementDataFile = LOCAL\n";
}

TEST(ReadCtVolume, HeaderDimensionsDoNotMatchTheData) {
  const std::string dir = testing::MakeTempDir("anatomy_bad");
  const RemoveOnExit cleanup{dir};
  const std::string path = dir + "/short.mha";
  // 10 x 10 x 10 int16 needs 2000 bytes; the file holds 500.
  WriteText(path, MhaHeader("10 10 10", "1 1 1") + std::string(500, '\0'));
  const std::string msg = InputErrorMessage([&] { ReadCtVolume(path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("DimSize"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2000 bytes"), std::string::npos) << msg;
}

TEST(ReadCtVolume, NonPositiveSpacing) {
  const std::string dir = testing::MakeTempDir("anatomy_bad");
  const RemoveOnExit cleanup{dir};
  for (const std::string spacing : {"1 0 1", "1 1 -1.5"}) {
    const std::string path = dir + "/spacing.mha";
    WriteText(path, MhaHeader("4 4 4", spacing) + std::string(128, '\0'));
    const std::string msg = InputErrorMessage([&] { ReadCtVolume(path); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("ElementSpacing"), std::string::npos) << msg;
    EXPECT_NE(msg.find("positive"), std::string::npos) << msg;
  }
}

TEST(ReadCtVolume, NoSurfaceAtTheIsoValue) {
  CtVolume v = SphereVolume(0.015, Eigen::Vector3d(0.004, 0.034, 0.324));
  v.source = "flat.mha";
  for (float& x : v.values) x = -1000;  // air only
  IsoSurfaceOptions options;
  options.name = "skin";
  const std::string msg = InputErrorMessage([&] { ExtractIsoSurface(v, options); });
  EXPECT_NE(msg.find("flat.mha: no skin surface at iso-value -400"), std::string::npos) << msg;
}

TEST(ReadCtVolume, MissingAndUnknownFiles) {
  EXPECT_NE(InputErrorMessage([] { ReadCtVolume("/nonexistent/x.mha"); }).find("no such file"),
            std::string::npos);
  const std::string dir = testing::MakeTempDir("anatomy_bad");
  const RemoveOnExit cleanup{dir};
  WriteText(dir + "/x.tif", "x");
  EXPECT_NE(InputErrorMessage([&] { ReadCtVolume(dir + "/x.tif"); }).find("unknown volume format"),
            std::string::npos);
}

// --- The real head CT (../shared/datasets/ct_head_invesalius). --------------------------------

TEST(IsoSurface, RealHeadCtSkinAndBone) {
  TP_REQUIRE_DATASET(path, "ct_head_invesalius/head_ct_0051.mha");
  const CtVolume ct = ReadCtVolume(path);
  EXPECT_EQ(ct.dims, Eigen::Vector3i(256, 256, 108));
  EXPECT_NEAR(ct.spacing_m.x(), 0.9570312e-3, 1e-9);
  EXPECT_NEAR(ct.spacing_m.z(), 1.5e-3, 1e-9);
  IsoSurfaceOptions skin_options;
  skin_options.iso_value = -400;
  skin_options.name = "skin";
  IsoSurfaceReport skin_report;
  const SurfaceMesh skin = ExtractIsoSurface(ct, skin_options, &skin_report);
  IsoSurfaceOptions bone_options = skin_options;
  bone_options.iso_value = 300;
  bone_options.name = "bone";
  bone_options.max_triangles = 0;  // the skin's decimation is tested; this saves ~10 s
  const SurfaceMesh bone = ExtractIsoSurface(ct, bone_options);
  EXPECT_GT(skin_report.pieces, 1);  // the headrest arc is separate and dropped
  EXPECT_LE(skin_report.triangles_final, skin_options.max_triangles);

  // Head-sized: an adult head is about 14-16 cm wide and 18-21 cm deep; the volume holds 16.2 cm
  // of height (108 x 1.5 mm), vertex to maxilla. Measured here: see the README (printed below).
  const Eigen::Vector3d size = skin.BoundsMax() - skin.BoundsMin();
  std::printf("skin bbox %.1f x %.1f x %.1f mm, %zu triangles\n", size.x() * 1e3, size.y() * 1e3,
              size.z() * 1e3, skin.triangles.size());
  EXPECT_GT(size.x(), 0.12);
  EXPECT_LT(size.x(), 0.20);
  EXPECT_GT(size.y(), 0.15);
  EXPECT_LT(size.y(), 0.245);  // the field of view is 256 x 0.957 = 245 mm
  EXPECT_GT(size.z(), 0.10);
  EXPECT_LE(size.z(), 0.1615);
  // The bone lies inside the skin: its box inside the skin's box (1 mm of slack for the smoothing
  // at the volume's cut faces, where both surfaces end).
  constexpr double kCutSlack = 1e-3;
  for (int a = 0; a < 3; ++a) {
    EXPECT_GE(bone.BoundsMin()[a], skin.BoundsMin()[a] - kCutSlack) << "axis " << a;
    EXPECT_LE(bone.BoundsMax()[a], skin.BoundsMax()[a] + kCutSlack) << "axis " << a;
  }
  // And strictly inside horizontally: the bone's extent is at least 5 mm (soft tissue) smaller
  // than the skin's along x and y.
  const Eigen::Vector3d bone_size = bone.BoundsMax() - bone.BoundsMin();
  std::printf("bone bbox %.1f x %.1f x %.1f mm, %zu triangles\n", bone_size.x() * 1e3,
              bone_size.y() * 1e3, bone_size.z() * 1e3, bone.triangles.size());
  EXPECT_LT(bone_size.x(), size.x() - 0.005);
  EXPECT_LT(bone_size.y(), size.y() - 0.005);
}

}  // namespace
}  // namespace tp
