// The CT side of the layered tissue haptics (issue 16 part 4): the surgery tissue configuration and
// its errors, the force's jump from soft to stiff at the bone surface of a synthetic CT (a
// sphere-in-sphere phantom in HU, with the real CT's anisotropic voxels), and the same on the real
// head CT against the volume's own iso-crossing (skipped without TP_DATASETS).
#include "anatomy/tissue_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "anatomy/ct_volume.h"
#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::HasSubstr;
using Vec3 = Eigen::Vector3d;

// The real CT's voxel size (0.957 x 0.957 x 1.5 mm): "within one voxel" is its largest side.
const Vec3 kSpacing(0.957e-3, 0.957e-3, 1.5e-3);
constexpr double kVoxel = 1.5e-3;
constexpr double kRSkin = 0.040, kRBone = 0.032;

// HU of the phantom: air -1000 outside, soft tissue 40, bone 1000 inside; linear ramps (600 and 700
// HU per mm) crossing -400 exactly at r = kRSkin and 300 exactly at r = kRBone.
CtVolume Phantom() {
  CtVolume v;
  v.dims = Eigen::Vector3i(110, 110, 70);
  v.spacing_m = kSpacing;
  v.origin_m = -0.5 * kSpacing.cwiseProduct((v.dims - Eigen::Vector3i::Ones()).cast<double>());
  v.source = "phantom";
  v.values.resize(v.NumVoxels());
  for (int k = 0; k < v.dims.z(); ++k)
    for (int j = 0; j < v.dims.y(); ++j)
      for (int i = 0; i < v.dims.x(); ++i) {
        const double r = v.CtFromIndex(Vec3(i, j, k)).norm();
        const double skin = std::clamp(-400 + (kRSkin - r) * 6e5, -1000.0, 40.0);
        const double bone = std::clamp(300 + (kRBone - r) * 7e5, 40.0, 1000.0);
        v.values[(static_cast<std::size_t>(k) * v.dims.y() + j) * v.dims.x() + i] =
            static_cast<float>(skin < 40.0 ? skin : bone);
      }
  return v;
}

// Along the ray c + s d (s decreasing from s0 to s1), the static probe's force along d and where
// the force starts (skin) and where its slope first exceeds half the stiff one (bone).
struct Profile {
  double s_skin = -1, s_bone = -1;
};
Profile ForceProfile(const haptic::TissueRenderer& proto, const Vec3& c, const Vec3& d, double s0,
                     double s1, double k_stiff) {
  haptic::TissueRenderer r = proto;
  Profile p;
  const double ds = 2e-5;
  double prev = -1;
  for (double s = s0; s >= s1; s -= ds) {
    r.Reset();
    const double f = r.Step(c + s * d, Vec3::Zero()).force.dot(d);
    if (prev >= 0) {
      if (p.s_skin < 0 && f > 0) p.s_skin = s + ds;
      if (p.s_bone < 0 && (f - prev) / ds > 0.5 * k_stiff) p.s_bone = s + ds;
    }
    prev = f;
  }
  return p;
}

TEST(SurgeryTissueConfigTest, ShippedFileLoads) {
  const SurgeryTissueConfig c = LoadSurgeryTissueConfig(DefaultSurgeryTissueConfigPath());
  ASSERT_EQ(c.contact.layers.size(), 2u);
  EXPECT_EQ(c.contact.layers[0].name, "skin");
  EXPECT_EQ(c.contact.layers[1].name, "bone");
  EXPECT_GE(c.contact.layers[1].stiffness, 10000.0);  // the "bone felt as bone"
  EXPECT_LT(c.contact.layers[0].stiffness, c.contact.layers[1].stiffness);
  EXPECT_DOUBLE_EQ(c.iso_hu[0], -400);
  EXPECT_DOUBLE_EQ(c.iso_hu[1], 300);
  EXPECT_TRUE(c.contact.passivity.enabled);
}

TEST(SurgeryTissueConfigTest, ErrorsNameTheFileAndField) {
  const std::string ok =
      "probe_radius_m: 0.002\n"
      "layers:\n"
      "  - {name: skin, iso_hu: -400, stiffness: 500.0, damping: 2.0}\n"
      "  - {name: bone, iso_hu: 300, stiffness: 40000.0, damping: 5.0}\n"
      "passivity: {enabled: true, max_damping: 200.0}\n";
  EXPECT_NO_THROW(ParseSurgeryTissueConfig(ok, "site.yaml"));
  auto fails = [](const std::string& text, const std::string& what) {
    EXPECT_THAT([&] { ParseSurgeryTissueConfig(text, "site.yaml"); },
                ::testing::ThrowsMessage<InputError>(HasSubstr(what)))
        << text;
  };
  std::string t = ok;
  fails(t.replace(t.find("40000.0"), 7, "-40000."), "site.yaml.layers[1] ('bone').stiffness");
  t = ok;
  fails(t.replace(t.find("iso_hu: 300"), 11, "iso_hu: -500"),
        "site.yaml: layers[1].iso_hu (-500) must be above layers[0].iso_hu");
  t = ok;
  fails(t.replace(t.find("max_damping: 200.0"), 18, "max_damping: 0.0"),
        "passivity.max_damping must be > 0");
  fails("probe_radius_m: 0.002\n", "site.yaml: missing field 'layers'");
  t = ok;
  fails(t.replace(t.find("damping: 2.0"), 12, "damping: soft"), "site.yaml: layers[0].damping");
}

TEST(TissueModelTest, PhantomForceJumpsAtTheBoneSurfaceWithinOneVoxel) {
  SurgeryTissueConfig cfg = LoadSurgeryTissueConfig(DefaultSurgeryTissueConfigPath());
  const CtVolume vol = Phantom();
  const std::vector<haptic::SignedDistanceGrid> grids = BuildTissueGrids(vol, cfg);
  haptic::TissueRenderer r(cfg.contact, {&grids[0], &grids[1]});
  const double rp = cfg.contact.probe_radius, kb = cfg.contact.layers[1].stiffness;
  for (const Vec3& d : {Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0.48, -0.6, 0.64).normalized()}) {
    const Profile p =
        ForceProfile(r, Vec3::Zero(), d, kRSkin + rp + 0.004, kRBone + rp - 0.003, kb);
    EXPECT_NEAR(p.s_skin, kRSkin + rp, kVoxel) << "direction " << d.transpose();
    EXPECT_NEAR(p.s_bone, kRBone + rp, kVoxel) << "direction " << d.transpose();
  }
}

TEST(TissueModelTest, VolumeWithoutBoneIsNamed) {
  SurgeryTissueConfig cfg = LoadSurgeryTissueConfig(DefaultSurgeryTissueConfigPath());
  CtVolume vol = Phantom();
  for (float& v : vol.values) v = std::min(v, 100.0f);  // no bone
  EXPECT_THAT(
      [&] { BuildTissueGrids(vol, cfg); },
      ::testing::ThrowsMessage<InputError>(HasSubstr("phantom: tissue layer 'bone' (iso 300 HU)")));
}

// The real head CT: along rays from the volume's centre outwards, the bone force's onset (a needle
// tip, r = 0) against the volume's own first crossing of 300 HU coming from outside (trilinear
// samples of the CT every 0.02 mm): within one voxel (1.5 mm).
TEST(TissueModelTest, HeadCtBoneForceOnsetWithinOneVoxel) {
  TP_REQUIRE_DATASET(path, "ct_head_invesalius/head_ct_0051.mha");
  const CtVolume vol = ReadCtVolume(path);
  SurgeryTissueConfig cfg = LoadSurgeryTissueConfig(DefaultSurgeryTissueConfigPath());
  cfg.contact.probe_radius = 0.0;
  const std::vector<haptic::SignedDistanceGrid> grids = BuildTissueGrids(vol, cfg);
  haptic::TissueRenderer r(cfg.contact, {&grids[0], &grids[1]});
  const Vec3 centre = vol.CtFromIndex(0.5 * (vol.dims - Eigen::Vector3i::Ones()).cast<double>());
  auto hu = [&](const Vec3& x) {  // trilinear CT value (identity direction)
    const Vec3 u = (x - vol.origin_m).cwiseQuotient(vol.spacing_m);
    const int i = static_cast<int>(u.x()), j = static_cast<int>(u.y()), k = static_cast<int>(u.z());
    if (i < 0 || j < 0 || k < 0 || i >= vol.dims.x() - 1 || j >= vol.dims.y() - 1 ||
        k >= vol.dims.z() - 1)
      return -1000.0;
    const double fx = u.x() - i, fy = u.y() - j, fz = u.z() - k;
    double s = 0;
    for (int c = 0; c < 8; ++c) {
      const int a = c & 1, b = (c >> 1) & 1, e = c >> 2;
      s += (a ? fx : 1 - fx) * (b ? fy : 1 - fy) * (e ? fz : 1 - fz) * vol.At(i + a, j + b, k + e);
    }
    return s;
  };
  int rays = 0;
  for (int a = 0; a < 6; ++a) {
    const double th = a * M_PI / 3;
    const Vec3 d = Vec3(std::cos(th), std::sin(th), 0.25).normalized();
    double s_iso = -1;
    for (double s = 0.11; s > 0.0; s -= 2e-5)
      if (hu(centre + s * d) >= 300) {
        s_iso = s;
        break;
      }
    if (s_iso < 0) continue;
    const Profile p =
        ForceProfile(r, centre, d, s_iso + 0.004, s_iso - 0.0015, cfg.contact.layers[1].stiffness);
    EXPECT_NEAR(p.s_bone, s_iso, kVoxel) << "ray " << a;
    ++rays;
  }
  EXPECT_GE(rays, 5);
}

}  // namespace
}  // namespace tp
