#include "haptic_ctrl/wam_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/yaml.h"

namespace tp::haptic {
namespace {

using ::testing::HasSubstr;

// Pinocchio and WamModel evaluate the same double-precision formulas in a different order; torques
// are O(10 N m) and D entries O(1 kg m^2), so the rounding differences are ~1e-14. 1e-9 leaves five
// orders of magnitude for that while still catching any modelling difference (a misplaced com of 1
// um in link 4 changes gravity torques by ~1e-5 N m).
constexpr double kPinocchioTolerance = 1e-9;
// Central differences with step 1e-6: truncation O(h^2) ~ 1e-12 times third derivatives, rounding
// ~ eps * |f| / h ~ 1e-10 * |f|.
constexpr double kFdStep = 1e-6;
constexpr double kFdTolerance = 1e-7;

// TP_SOURCE_DIR: the repository root, a compile definition of every tp_test.
std::string SourceDir() { return TP_SOURCE_DIR; }
std::string ConfigPath() { return SourceDir() + "/haptic_ctrl/config/wam4.yaml"; }

const WamModel& Model() {
  static const WamModel model = WamModel::FromYaml(ConfigPath());
  return model;
}

WamVector RandomQ(std::mt19937* rng) {
  WamVector q;
  for (int i = 0; i < kWamDof; ++i) {
    const auto& j = Model().params().joints[i];
    q[i] = std::uniform_real_distribution<double>(j.q_min, j.q_max)(*rng);
  }
  return q;
}
WamVector RandomVec(std::mt19937* rng, double s) {
  WamVector v;
  for (int i = 0; i < kWamDof; ++i) v[i] = std::uniform_real_distribution<double>(-s, s)(*rng);
  return v;
}

struct ReferenceState {
  WamVector q, qd, qdd, gravity, coriolis, rnea;
  WamMatrix mass;
};

std::vector<ReferenceState> ReadReference() {
  const std::string path = SourceDir() + "/haptic_ctrl/testdata/wam4_pinocchio_reference.txt";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<ReferenceState> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    ReferenceState r;
    for (WamVector* v : {&r.q, &r.qd, &r.qdd, &r.gravity, &r.coriolis, &r.rnea})
      for (int i = 0; i < kWamDof; ++i) s >> (*v)[i];
    for (int i = 0; i < kWamDof; ++i)
      for (int j = 0; j < kWamDof; ++j) s >> r.mass(i, j);
    EXPECT_FALSE(s.fail()) << path << ": bad line " << line;
    out.push_back(r);
  }
  return out;
}

TEST(WamModelTest, MatchesPinocchioReference) {
  const std::vector<ReferenceState> ref = ReadReference();
  ASSERT_EQ(ref.size(), 50u);
  double max_g = 0, max_h = 0, max_tau = 0, max_d = 0, max_dc = 0, max_hc = 0, max_gc = 0,
         max_cqd = 0;
  for (const ReferenceState& r : ref) {
    const WamModel& m = Model();
    max_g = std::max(max_g, (m.Gravity(r.q) - r.gravity).cwiseAbs().maxCoeff());
    max_h = std::max(max_h, (m.Coriolis(r.q, r.qd) - r.coriolis).cwiseAbs().maxCoeff());
    max_tau =
        std::max(max_tau, (m.InverseDynamics(r.q, r.qd, r.qdd) - r.rnea).cwiseAbs().maxCoeff());
    max_d = std::max(max_d, (m.MassMatrix(r.q) - r.mass).cwiseAbs().maxCoeff());
    max_cqd =
        std::max(max_cqd, (m.CoriolisMatrix(r.q, r.qd) * r.qd - r.coriolis).cwiseAbs().maxCoeff());
    WamMatrix D;
    WamVector h, c;
    m.MassCoriolisGravityChristoffel(r.q, r.qd, &D, &h, &c);
    max_dc = std::max(max_dc, (D - r.mass).cwiseAbs().maxCoeff());
    max_hc = std::max(max_hc, (h - r.coriolis).cwiseAbs().maxCoeff());
    max_gc = std::max(max_gc, (c - r.gravity).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_g, kPinocchioTolerance);
  EXPECT_LT(max_h, kPinocchioTolerance);
  EXPECT_LT(max_tau, kPinocchioTolerance);
  EXPECT_LT(max_d, kPinocchioTolerance);
  EXPECT_LT(max_cqd, kPinocchioTolerance);
  EXPECT_LT(max_dc, kPinocchioTolerance);
  EXPECT_LT(max_hc, kPinocchioTolerance);
  EXPECT_LT(max_gc, kPinocchioTolerance);
  std::printf(
      "max |dev| vs Pinocchio: gravity %.3g, coriolis(RNEA) %.3g, C*qd %.3g, rnea %.3g, "
      "D(RNEA) %.3g, D(Jacobian) %.3g, h(Christoffel) %.3g, c(Jacobian) %.3g\n",
      max_g, max_h, max_cqd, max_tau, max_d, max_dc, max_hc, max_gc);
}

TEST(WamModelTest, InverseDynamicsIsSumOfTerms) {
  std::mt19937 rng(1);
  for (int n = 0; n < 20; ++n) {
    const WamVector q = RandomQ(&rng), qd = RandomVec(&rng, 2), qdd = RandomVec(&rng, 2);
    WamMatrix D;
    WamVector h, c;
    Model().MassCoriolisGravity(q, qd, &D, &h, &c);
    EXPECT_LT((Model().InverseDynamics(q, qd, qdd) - (D * qdd + h + c)).cwiseAbs().maxCoeff(),
              1e-12);
  }
}

TEST(WamModelTest, MassMatrixSymmetricPositiveDefinite) {
  std::mt19937 rng(2);
  for (int n = 0; n < 50; ++n) {
    const WamMatrix D = Model().MassMatrix(RandomQ(&rng));
    EXPECT_LT((D - D.transpose()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<WamMatrix>(D).eigenvalues().minCoeff(), 0.0);
  }
}

TEST(WamModelTest, DdotMinusTwoCIsSkewSymmetric) {
  std::mt19937 rng(3);
  for (int n = 0; n < 20; ++n) {
    const WamVector q = RandomQ(&rng), qd = RandomVec(&rng, 2);
    const WamMatrix Ddot =
        (Model().MassMatrix(q + kFdStep * qd) - Model().MassMatrix(q - kFdStep * qd)) /
        (2 * kFdStep);
    const WamMatrix N = Ddot - 2.0 * Model().CoriolisMatrix(q, qd);
    EXPECT_LT((N + N.transpose()).cwiseAbs().maxCoeff(), kFdTolerance);
    EXPECT_LT((Model().CoriolisMatrix(q, qd) * qd - Model().Coriolis(q, qd)).cwiseAbs().maxCoeff(),
              1e-12);
  }
}

TEST(WamModelTest, GravityIsGradientOfPotentialEnergy) {
  std::mt19937 rng(4);
  for (int n = 0; n < 20; ++n) {
    const WamVector q = RandomQ(&rng);
    WamVector grad;
    for (int i = 0; i < kWamDof; ++i) {
      const WamVector e = kFdStep * WamVector::Unit(i);
      grad[i] = (Model().PotentialEnergy(q + e) - Model().PotentialEnergy(q - e)) / (2 * kFdStep);
    }
    EXPECT_LT((grad - Model().Gravity(q)).cwiseAbs().maxCoeff(), kFdTolerance);
  }
}

TEST(WamModelTest, JacobianMatchesFiniteDifferences) {
  std::mt19937 rng(5);
  for (int n = 0; n < 20; ++n) {
    const WamVector q = RandomQ(&rng);
    const WamJacobian J = Model().Jacobian(q);
    const Eigen::Matrix4d T = Model().RobotFromTool(q);
    for (int i = 0; i < kWamDof; ++i) {
      const WamVector e = kFdStep * WamVector::Unit(i);
      const Eigen::Matrix4d Tp = Model().RobotFromTool(q + e), Tm = Model().RobotFromTool(q - e);
      const Eigen::Vector3d v =
          (Tp.topRightCorner<3, 1>() - Tm.topRightCorner<3, 1>()) / (2 * kFdStep);
      // [w]x = dR/dq R^T
      const Eigen::Matrix3d W = (Tp.topLeftCorner<3, 3>() - Tm.topLeftCorner<3, 3>()) /
                                (2 * kFdStep) * T.topLeftCorner<3, 3>().transpose();
      const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
      EXPECT_LT((J.block<3, 1>(0, i) - v).cwiseAbs().maxCoeff(), kFdTolerance);
      EXPECT_LT((J.block<3, 1>(3, i) - w).cwiseAbs().maxCoeff(), kFdTolerance);
    }
  }
}

TEST(WamModelTest, KnownZeroPose) {
  // q = 0, standard DH with the libbarrett table: the arm points straight up, tool at
  // z = d3 + d_tool = 0.55 + 0.36, x = a3 + a4 = 0 (elbow offsets cancel).
  const Eigen::Matrix4d T = Model().RobotFromTool(WamVector::Zero());
  EXPECT_NEAR(T(0, 3), 0.0, 1e-15);
  EXPECT_NEAR(T(1, 3), 0.0, 1e-15);
  EXPECT_NEAR(T(2, 3), 0.91, 1e-15);
  const Rigid3d robot_from_tool = Model().ForwardKinematics(WamVector::Zero());
  EXPECT_LT((robot_from_tool.ToMatrix4() - T).cwiseAbs().maxCoeff(), 1e-12);
}

// ---- config reader error paths ----

std::string ConfigText() { return ReadTextFile(ConfigPath()); }

std::string ReplaceFirst(std::string s, const std::string& from, const std::string& to) {
  const size_t pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

std::string ErrorOf(const std::string& text) {
  try {
    WamModel::FromYamlString(text, "bad_wam.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(WamModelConfigTest, ReadsShippedConfig) {
  const WamParams& p = Model().params();
  EXPECT_EQ(p.joints[3].name, "elbow_pitch");
  EXPECT_DOUBLE_EQ(p.joints[0].mass, 10.7677);
  EXPECT_DOUBLE_EQ(p.joints[2].d, 0.55);
  EXPECT_DOUBLE_EQ(p.j2mp(1, 2), -16.8155);
  EXPECT_DOUBLE_EQ(p.link4_from_tool(2, 3), 0.36);
}

TEST(WamModelConfigTest, MissingJoint) {
  std::string text = ConfigText();
  const size_t start = text.find("  - name: elbow_pitch");
  const size_t end = text.find("# [LB kinematics.toolplate]");
  ASSERT_NE(start, std::string::npos);
  text.erase(start, end - start);
  const std::string msg = ErrorOf(text);
  EXPECT_THAT(msg, HasSubstr("bad_wam.yaml: joints"));
  EXPECT_THAT(msg, HasSubstr("expected 4 joints, found 3 (missing joint)"));
}

TEST(WamModelConfigTest, MissingField) {
  const std::string msg = ErrorOf(ReplaceFirst(ConfigText(), "    mass: 3.8749\n", ""));
  EXPECT_THAT(msg, HasSubstr("bad_wam.yaml"));
  EXPECT_THAT(msg, HasSubstr("joints[1].mass"));
}

TEST(WamModelConfigTest, NegativeMass) {
  const std::string msg = ErrorOf(ReplaceFirst(ConfigText(), "mass: 1.8023", "mass: -1.8023"));
  EXPECT_THAT(msg, HasSubstr("bad_wam.yaml: joints[2].mass = -1.8023: mass must be positive"));
}

TEST(WamModelConfigTest, InertiaNotPositiveDefinite) {
  const std::string msg = ErrorOf(ReplaceFirst(ConfigText(), "1975.17e-6]", "-1975.17e-6]"));
  EXPECT_THAT(msg, HasSubstr("bad_wam.yaml: joints[3].inertia is not positive definite"));
  EXPECT_THAT(msg, HasSubstr("must be symmetric positive definite"));
}

TEST(WamModelConfigTest, InertiaNotSymmetric) {
  const std::string msg = ErrorOf(ReplaceFirst(ConfigText(), "inertia: [134880.33e-6, -2130.41e-6",
                                               "inertia: [134880.33e-6, -2130.0e-6"));
  EXPECT_THAT(msg, HasSubstr("bad_wam.yaml: joints[0].inertia is not symmetric"));
}

TEST(WamModelConfigTest, MissingFile) {
  EXPECT_THROW(WamModel::FromYaml("/nonexistent/wam4.yaml"), InputError);
}

}  // namespace
}  // namespace tp::haptic
