#include "haptic_ctrl/compensation_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "core/check.h"
#include "core/stats.h"
#include "core/test_support.h"
#include "haptic_ctrl/identification.h"
#include "sim/docking_scenario.h"

namespace tp::haptic {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// A compensation with every field set: gravity k_i = 0.1 (i + 1), the friction of sim::TrueArm(),
// a permuted j2mp, tables of `table_size` entries on motors 1-3 (seeded), none on motor 4.
Compensation MakeCompensation(int table_size, unsigned seed) {
  Compensation c;
  for (int i = 0; i < kGravityParams; ++i) c.gravity_k[i] = 0.1 * (i + 1);
  c.friction = {FrictionParams{0.2, 0.5, 0.05}, FrictionParams{0.15, 0.4, 0.05},
                FrictionParams{0.08, 0.2, 0.05}, FrictionParams{0.03, 0.08, 0.05}};
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) c.ripple.j2mp(r, k) = r == k ? 40.0 + r : 0.5 * (k - r);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 0.01);
  for (int m = 0; m < 3; ++m) {
    std::vector<double> t(table_size);
    for (double& x : t) x = n(rng);
    c.ripple.tables[m] = RippleTable(t);
  }
  return c;
}

CompensationMetadata MakeMetadata() {
  CompensationMetadata m;
  m.command = "tp_eval_haptics identify --out 'a \"quoted\" path\\x.yaml'";
  m.date = "2026-12-16T23:00:00Z";
  m.plant = "nominal-structure";
  m.seed = 21;
  m.gravity_poses = 40;
  m.identification_seconds = 25.950883;
  m.notes = "line one\nline two\twith a tab";
  return m;
}

void ExpectIdentical(const Compensation& a, const Compensation& b) {
  for (int i = 0; i < kGravityParams; ++i) EXPECT_EQ(a.gravity_k[i], b.gravity_k[i]) << i;
  for (int i = 0; i < kWamDof; ++i) {
    EXPECT_EQ(a.friction[i].viscous, b.friction[i].viscous) << i;
    EXPECT_EQ(a.friction[i].coulomb, b.friction[i].coulomb) << i;
    EXPECT_EQ(a.friction[i].band, b.friction[i].band) << i;
    EXPECT_EQ(a.ripple.tables[i].samples(), b.ripple.tables[i].samples()) << i;
  }
  EXPECT_EQ(a.ripple.j2mp, b.ripple.j2mp);
}

// Write then Load gives the same doubles, compared with == (numbers are written with up to 17
// significant digits, which read back to the same double). The gravity vector also holds values
// at the edges of the double range and a negative zero.
TEST(CompensationIoTest, RoundTripIsBitExact) {
  Compensation c = MakeCompensation(4096, 3);
  c.gravity_k[0] = 1e-300;
  c.gravity_k[1] = 4.9406564584124654e-324;  // the smallest denormal
  c.gravity_k[2] = -1.7976931348623157e308;
  c.gravity_k[3] = 12345678901234567890.0;  // would overflow an int if written as one
  c.gravity_k[4] = -0.0;
  c.gravity_k[5] = 1.0 / 3.0;
  const std::string dir = testing::MakeTempDir("compensation_io");
  const std::string path = dir + "/sub/comp.yaml";
  WriteCompensationYaml(path, c, MakeMetadata());
  CompensationMetadata m;
  const Compensation back = LoadCompensationYaml(path, &m);
  ExpectIdentical(c, back);
  EXPECT_TRUE(std::signbit(back.gravity_k[4]));
  EXPECT_EQ(back.ripple.tables[3].size(), 0);
  const CompensationMetadata e = MakeMetadata();
  EXPECT_EQ(m.command, e.command);
  EXPECT_EQ(m.date, e.date);
  EXPECT_EQ(m.plant, e.plant);
  EXPECT_EQ(m.seed, e.seed);
  EXPECT_EQ(m.gravity_poses, e.gravity_poses);
  EXPECT_EQ(m.identification_seconds, e.identification_seconds);
  EXPECT_EQ(m.notes, e.notes);
  std::filesystem::remove_all(dir);
}

// The controller computes the same torques from the loaded file as from the original.
TEST(CompensationIoTest, LoadedFileGivesTheSameTorques) {
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  const sim::SimulatedWamDevice dev(nominal, sim::TrueArm());
  const Compensation c = sim::PerfectCompensation(dev, nominal);
  const Compensation back =
      CompensationFromYamlString(CompensationToYamlString(c, MakeMetadata()), "mem.yaml");
  HapticControllerConfig cfg;
  cfg.contact = false;
  HapticController a(nominal, c, cfg), b(nominal, back, cfg);
  a.SetStationPose(Rigid3d(), 0.0);
  b.SetStationPose(Rigid3d(), 0.0);
  DeviceState s;
  for (const WamVector& q : RandomPoses(nominal, 50, 8)) {
    s.q = q;
    s.qd = 0.1 * q;
    const WamVector ta = a.Step(s).tau;
    EXPECT_EQ(ta, b.Step(s).tau);
  }
}

// ---------------------------------------------------------------- error paths
// A valid file's text (16-entry tables) with `from` replaced by `to` (which must occur).
std::string Edited(const std::string& from, const std::string& to) {
  std::string t = CompensationToYamlString(MakeCompensation(16, 1), MakeMetadata());
  const size_t at = t.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' not in the text";
  if (at != std::string::npos) t.replace(at, from.size(), to);
  return t;
}
std::string LoadError(const std::string& text) {
  return InputErrorMessage([&] { CompensationFromYamlString(text, "w.yaml"); });
}

TEST(CompensationIoTest, TheUneditedTextLoads) {
  EXPECT_EQ(LoadError(Edited("version: 1", "version: 1")), "<no tp::InputError thrown>");
}

TEST(CompensationIoTest, MissingFileNamesThePath) {
  EXPECT_THAT(InputErrorMessage([] { LoadCompensationYaml("/nonexistent/comp.yaml"); }),
              HasSubstr("/nonexistent/comp.yaml: file not found"));
}

TEST(CompensationIoTest, MissingFieldNamesIt) {
  EXPECT_THAT(LoadError(Edited("  coulomb: [0.5, 0.4, 0.2, 0.08]\n", "")),
              HasSubstr("w.yaml: missing field 'friction.coulomb'"));
  EXPECT_THAT(LoadError(Edited("  date: ", "  dates: ")),
              HasSubstr("w.yaml: missing field 'metadata.date'"));
  EXPECT_THAT(LoadError(Edited("  motor_3: ", "  motor_x: ")),
              HasSubstr("w.yaml: missing field 'ripple.motor_3'"));
}

TEST(CompensationIoTest, WrongJointCountNamesTheField) {
  EXPECT_THAT(LoadError(Edited("viscous: [0.2, 0.15, 0.08, 0.03]", "viscous: [0.2, 0.15, 0.08]")),
              HasSubstr("w.yaml: friction.viscous: 3 values, expected 4 (one per joint)"));
  EXPECT_THAT(LoadError(Edited("table_sizes: [16, 16, 16, 0]", "table_sizes: [16, 16, 16]")),
              HasSubstr("w.yaml: ripple.table_sizes: 3 values, expected 4 (one per motor)"));
}

TEST(CompensationIoTest, WrongGravityCountNamesTheField) {
  EXPECT_THAT(LoadError(Edited("  k: [0.1, ", "  k: [")),
              HasSubstr("w.yaml: gravity.k: 15 values, expected 16 (one per gravity parameter)"));
}

TEST(CompensationIoTest, WrongTableEntryCountNamesTheMotor) {
  EXPECT_THAT(LoadError(Edited("table_sizes: [16, 16, 16, 0]", "table_sizes: [16, 32, 16, 0]")),
              HasSubstr("w.yaml: ripple.motor_2: 16 values, expected 32 (ripple.table_sizes)"));
}

TEST(CompensationIoTest, BadTableSizeNamesTheMotor) {
  EXPECT_THAT(LoadError(Edited("table_sizes: [16, 16, 16, 0]", "table_sizes: [16, 16, 24, 0]")),
              HasSubstr("w.yaml: ripple.table_sizes[2] = 24: must be 0 or a power of two >= 16"));
}

TEST(CompensationIoTest, NonFiniteValueNamesTheEntry) {
  EXPECT_THAT(LoadError(Edited("  k: [0.1, ", "  k: [.nan, ")),
              AllOf(HasSubstr("w.yaml: gravity.k[0] = "),  // OpenCV reads .nan as -nan
                    HasSubstr("nan: not a finite number")));
  EXPECT_THAT(LoadError(Edited("band: [0.05, 0.05, 0.05, 0.05]", "band: [0.05, .inf, 0.05, 0.05]")),
              HasSubstr("w.yaml: friction.band[1] = inf: not a finite number"));
}

TEST(CompensationIoTest, UnknownVersionIsRefused) {
  EXPECT_THAT(LoadError(Edited("version: 1", "version: 2")),
              HasSubstr("w.yaml: version: unknown version 2 (this reader knows version 1)"));
}

TEST(CompensationIoTest, OtherFormatIsRefused) {
  EXPECT_THAT(LoadError(Edited("format: tp_haptic_compensation", "format: camera_info")),
              HasSubstr("w.yaml: format: 'camera_info' is not 'tp_haptic_compensation'"));
}

TEST(CompensationIoTest, GravityParametersInAnotherOrderAreRefused) {
  EXPECT_THAT(LoadError(Edited("\"m1*rx1\", \"m1*ry1\"", "\"m1*ry1\", \"m1*rx1\"")),
              HasSubstr("w.yaml: gravity.parameter_names[1] = 'm1*ry1', expected 'm1*rx1'"));
}

TEST(CompensationIoTest, InvalidFrictionNamesTheJoint) {
  EXPECT_THAT(LoadError(Edited("coulomb: [0.5,", "coulomb: [-0.5,")),
              HasSubstr("w.yaml: friction.coulomb[0] = -0.5: must be >= 0"));
  EXPECT_THAT(LoadError(Edited("band: [0.05, 0.05,", "band: [0.05, 0.0,")),
              HasSubstr("w.yaml: friction.band[1] = 0: must be > 0"));
}

TEST(CompensationIoTest, WriterRefusesAnInvalidCompensation) {
  const std::string dir = testing::MakeTempDir("compensation_io_bad");
  const std::string path = dir + "/bad.yaml";
  Compensation c = MakeCompensation(16, 1);
  c.gravity_k[3] = std::nan("");
  EXPECT_THAT(InputErrorMessage([&] { WriteCompensationYaml(path, c, MakeMetadata()); }),
              HasSubstr("Compensation.gravity_k[3] = nan is not finite"));
  c = MakeCompensation(16, 1);
  c.friction[2].viscous = -1;
  EXPECT_THAT(InputErrorMessage([&] { WriteCompensationYaml(path, c, MakeMetadata()); }),
              HasSubstr("Compensation.friction: joint 2: viscous V = -1"));
  CompensationMetadata m = MakeMetadata();
  m.seed = -3;
  EXPECT_THAT(InputErrorMessage([&] { WriteCompensationYaml(path, MakeCompensation(16, 1), m); }),
              HasSubstr("CompensationMetadata.seed = -3: must be >= 0"));
  EXPECT_FALSE(std::filesystem::exists(path));
  std::filesystem::remove_all(dir);
}

// ---------------------------------------------------------------- the shipped file
// config/wam_identified.yaml (tp_eval_haptics identify, see its metadata) against the simulator's
// truth for the station's arm (sim::TrueArm()). Tolerances: the identification reaches 0.002 N m
// RMS gravity error, < 1 % friction error and a 99.7 % ripple reduction (README); the limits leave
// a factor of ~3-5 for another seed or the --quick settings (0.0054 N m, 1.7 %, 97.9 %), while a
// file from the nominal parameters (0.20 N m), a stale arm or a wrong plant fails by far.
constexpr double kGravityRmsTolerance = 0.01;     // N m, RMS over all joints and poses
constexpr double kGravityMaxTolerance = 0.04;     // N m, any joint at any pose
constexpr double kFrictionRelTolerance = 0.02;    // of the true V and S, each joint
constexpr double kRippleResidualFraction = 0.05;  // ripple RMS left, of the uncompensated RMS

TEST(CompensationIoTest, ShippedFileMatchesTheSimulatorsTruth) {
  CompensationMetadata meta;
  const Compensation c = LoadCompensationYaml(DefaultIdentifiedCompensationPath(), &meta);
  EXPECT_EQ(meta.plant, "nominal-structure");
  EXPECT_THAT(meta.command, HasSubstr("tp_eval_haptics identify --out"));
  const WamModel nominal = WamModel::FromYaml(sim::DefaultWamConfig());
  const sim::SimulatedWamDevice dev(nominal, sim::TrueArm());
  const SimWam& truth = dev.sim();

  // Gravity, at poses the identification never saw (its own seeds are 21 and 99).
  std::vector<double> err, err_nominal;
  double worst = 0;
  for (const WamVector& q : RandomPoses(nominal, 500, 2026)) {
    const WamVector g = truth.TrueGravity(q);
    const WamVector e = GravityRegressor(nominal, q) * c.gravity_k - g;
    const WamVector en = nominal.Gravity(q) - g;
    for (int i = 0; i < kWamDof; ++i) {
      err.push_back(e[i]);
      err_nominal.push_back(en[i]);
    }
    worst = std::max(worst, e.cwiseAbs().maxCoeff());
  }
  EXPECT_LE(Rms(err), kGravityRmsTolerance);
  EXPECT_LE(worst, kGravityMaxTolerance);
  EXPECT_GE(Rms(err_nominal), 10 * kGravityRmsTolerance);  // the tolerance tells them apart

  // Friction: V, S against the truth; the band is the nominal configuration's.
  const NominalFriction band = LoadNominalFriction(DefaultNominalFrictionPath());
  for (int i = 0; i < kWamDof; ++i) {
    const FrictionParams& t = truth.true_friction()[i];
    EXPECT_NEAR(c.friction[i].viscous, t.viscous, kFrictionRelTolerance * t.viscous) << i;
    EXPECT_NEAR(c.friction[i].coulomb, t.coulomb, kFrictionRelTolerance * t.coulomb) << i;
    EXPECT_EQ(c.friction[i].band, band.band[i]) << i;
  }

  // Ripple: the tables cancel the arm's true ripple at off-grid poses.
  EXPECT_EQ(c.ripple.j2mp, nominal.params().j2mp);
  std::vector<double> without, with;
  for (const WamVector& q : RandomPoses(nominal, 2000, 77)) {
    const WamVector r = dev.ripple().JointTorques(q), ff = c.ripple.JointTorques(q);
    for (int i = 0; i < kWamDof; ++i) {
      without.push_back(r[i]);
      with.push_back(r[i] + ff[i]);
    }
  }
  EXPECT_LE(Rms(with), kRippleResidualFraction * Rms(without));
  std::printf(
      "shipped file: gravity error %.5f N m RMS (max %.5f; nominal model %.4f), ripple "
      "%.5f -> %.6f N m RMS\n",
      Rms(err), worst, Rms(err_nominal), Rms(without), Rms(with));
}

}  // namespace
}  // namespace tp::haptic
