#include "haptic_ctrl/wam_model.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

#include "core/check.h"
#include "core/yaml.h"

namespace tp::haptic {
namespace {

using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Vector3d;

Matrix3d Skew(const Vector3d& v) {
  Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// Tz(d) Tx(a) Rx(alpha): the constant part of a standard DH link transform.
Matrix4d FixedDh(double a, double alpha, double d) {
  const double ca = std::cos(alpha), sa = std::sin(alpha);
  Matrix4d t;
  t << 1.0, 0.0, 0.0, a,  //
      0.0, ca, -sa, 0.0,  //
      0.0, sa, ca, d,     //
      0.0, 0.0, 0.0, 1.0;
  return t;
}

void ValidateParams(const WamParams& p, const std::string& context) {
  for (int i = 0; i < kWamDof; ++i) {
    const WamJointParams& j = p.joints[i];
    const std::string where = context + ": joints[" + std::to_string(i) + "]";
    TP_THROW_UNLESS(std::isfinite(j.a) && std::isfinite(j.alpha) && std::isfinite(j.d) &&
                        std::isfinite(j.theta_offset),
                    where << ": DH parameters must be finite");
    TP_THROW_UNLESS(j.mass > 0.0 && std::isfinite(j.mass),
                    where << ".mass = " << j.mass << ": mass must be positive");
    TP_THROW_UNLESS(j.com_in_link.allFinite(), where << ".com: must be finite");
    TP_THROW_UNLESS(j.q_min < j.q_max,
                    where << ": q_min (" << j.q_min << ") must be below q_max (" << j.q_max << ")");
    const Matrix3d& I = j.inertia_at_com;
    const double asym = (I - I.transpose()).cwiseAbs().maxCoeff();
    TP_THROW_UNLESS(I.allFinite() && asym <= 1e-12 * (1.0 + I.cwiseAbs().maxCoeff()),
                    where << ".inertia is not symmetric (max |I - I^T| = " << asym
                          << "); must be symmetric positive definite");
    const double min_eig =
        Eigen::SelfAdjointEigenSolver<Matrix3d>(I, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
    TP_THROW_UNLESS(min_eig > 0.0, where
                                       << ".inertia is not positive definite (smallest eigenvalue "
                                       << min_eig << "); must be symmetric positive definite");
  }
  const Matrix4d& t = p.link4_from_tool;
  TP_THROW_UNLESS(
      t.allFinite() && (t.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() < 1e-12,
      context << ": link4_from_tool: last row must be 0 0 0 1");
  CheckRotationMatrix(t.topLeftCorner<3, 3>(), context + ": link4_from_tool");
  TP_THROW_UNLESS(p.gravity_in_robot.allFinite(), context << ": gravity must be finite");
}

WamParams ParseParams(const YamlReader& reader) {
  const YamlNode root = YamlNode::Root(reader);
  WamParams p;
  const YamlNode joints = root.Required("joints");
  TP_THROW_UNLESS(joints.IsSeq(), joints.Location()
                                      << ": expected a list of " << kWamDof << " joints");
  TP_THROW_UNLESS(joints.size() == kWamDof,
                  joints.Location()
                      << ": expected " << kWamDof << " joints, found " << joints.size()
                      << (joints.size() < kWamDof ? " (missing joint)" : ""));
  for (int i = 0; i < kWamDof; ++i) {
    const YamlNode j = joints.At(i);
    WamJointParams& out = p.joints[i];
    out.name = j.GetString("name");
    out.a = j.GetDouble("a");
    out.alpha = j.GetDouble("alpha");
    out.d = j.GetDouble("d");
    out.theta_offset = j.GetDouble("theta_offset", 0.0);
    out.q_min = j.GetDouble("q_min");
    out.q_max = j.GetDouble("q_max");
    out.mass = j.GetDouble("mass");
    out.com_in_link = j.Required("com").AsMatrix(3, 1);
    out.inertia_at_com = j.Required("inertia").AsMatrix(3, 3);
  }
  p.link4_from_tool = root.Required("link4_from_tool").AsMatrix(4, 4);
  p.j2mp = root.Required("j2mp").AsMatrix(4, 4);
  p.gravity_in_robot = root.Required("gravity").AsMatrix(3, 1);
  ValidateParams(p, reader.path());
  return p;
}

}  // namespace

// Everything a dynamics pass needs, in the robot frame. Index i of z/o is DH frame i (joint i+1
// turns about z[i] through o[i]); com/rc/inertia index k is link k+1.
struct WamModel::Kinematics {
  std::array<Matrix3d, kWamDof + 1> R;
  std::array<Vector3d, kWamDof + 1> o;
  std::array<Vector3d, kWamDof> z;
  std::array<Vector3d, kWamDof> com;      // centre of mass of link k+1
  std::array<Vector3d, kWamDof> rc;       // com - o[k+1]
  std::array<Matrix3d, kWamDof> inertia;  // about com, robot axes
};

WamModel WamModel::FromYaml(const std::string& path) {
  return WamModel(ParseParams(YamlReader(path)), path);
}

WamModel WamModel::FromYamlString(const std::string& text, const std::string& name) {
  return WamModel(ParseParams(YamlReader::FromString(text, name)), name);
}

WamModel::WamModel(const WamParams& params, const std::string& context) : params_(params) {
  ValidateParams(params_, context);
  for (int i = 0; i < kWamDof; ++i) {
    const WamJointParams& j = params_.joints[i];
    fixed_[i] = FixedDh(j.a, j.alpha, j.d);
  }
}

WamFrames WamModel::Frames(const WamVector& q) const noexcept {
  WamFrames f;
  f.robot_from_link[0].setIdentity();
  for (int i = 0; i < kWamDof; ++i) {
    const double th = q[i] + params_.joints[i].theta_offset;
    const double c = std::cos(th), s = std::sin(th);
    Matrix4d rz = Matrix4d::Identity();
    rz(0, 0) = c;
    rz(0, 1) = -s;
    rz(1, 0) = s;
    rz(1, 1) = c;
    f.robot_from_link[i + 1] = f.robot_from_link[i] * (rz * fixed_[i]);
  }
  f.robot_from_tool = f.robot_from_link[kWamDof] * params_.link4_from_tool;
  return f;
}

Matrix4d WamModel::RobotFromTool(const WamVector& q) const noexcept {
  return Frames(q).robot_from_tool;
}

Rigid3d WamModel::ForwardKinematics(const WamVector& q) const noexcept {
  const Matrix4d t = RobotFromTool(q);
  return Rigid3d(Matrix3d(t.topLeftCorner<3, 3>()), Vector3d(t.topRightCorner<3, 1>()));
}

void WamModel::ComputeKinematics(const WamVector& q, Kinematics* k) const noexcept {
  const WamFrames f = Frames(q);
  for (int i = 0; i <= kWamDof; ++i) {
    k->R[i] = f.robot_from_link[i].topLeftCorner<3, 3>();
    k->o[i] = f.robot_from_link[i].topRightCorner<3, 1>();
  }
  for (int i = 0; i < kWamDof; ++i) {
    const WamJointParams& j = params_.joints[i];
    k->z[i] = k->R[i].col(2);
    k->rc[i] = k->R[i + 1] * j.com_in_link;
    k->com[i] = k->o[i + 1] + k->rc[i];
    k->inertia[i] = k->R[i + 1] * j.inertia_at_com * k->R[i + 1].transpose();
  }
}

WamJacobian WamModel::Jacobian(const WamVector& q) const noexcept {
  const WamFrames f = Frames(q);
  const Vector3d p = f.robot_from_tool.topRightCorner<3, 1>();
  WamJacobian J;
  for (int i = 0; i < kWamDof; ++i) {
    const Vector3d z = f.robot_from_link[i].block<3, 1>(0, 2);
    const Vector3d o = f.robot_from_link[i].topRightCorner<3, 1>();
    J.block<3, 1>(0, i) = z.cross(p - o);
    J.block<3, 1>(3, i) = z;
  }
  return J;
}

// Recursive Newton-Euler in the robot frame. Forward: angular velocity/acceleration and linear
// acceleration of each frame origin and com; base acceleration -g stands for gravity. Backward:
// force f and moment n (about o[i]) that link i exerts on link i+1; tau_i is n projected on z_i.
WamVector WamModel::Rnea(const Kinematics& k, const WamVector& qd, const WamVector& qdd,
                         bool with_gravity) const noexcept {
  std::array<Vector3d, kWamDof> F, N, r;
  Vector3d w = Vector3d::Zero(), wd = Vector3d::Zero();
  Vector3d a = with_gravity ? Vector3d(-params_.gravity_in_robot) : Vector3d::Zero();
  for (int i = 0; i < kWamDof; ++i) {
    const Vector3d& z = k.z[i];
    const Vector3d w_prev = w;
    w = w_prev + z * qd[i];
    wd = wd + z * qdd[i] + w_prev.cross(z * qd[i]);
    r[i] = k.o[i + 1] - k.o[i];
    a = a + wd.cross(r[i]) + w.cross(w.cross(r[i]));
    const Vector3d& rc = k.rc[i];
    const Vector3d ac = a + wd.cross(rc) + w.cross(w.cross(rc));
    F[i] = params_.joints[i].mass * ac;
    N[i] = k.inertia[i] * wd + w.cross(k.inertia[i] * w);
  }
  WamVector tau;
  Vector3d f = Vector3d::Zero(), n = Vector3d::Zero();
  for (int i = kWamDof - 1; i >= 0; --i) {
    n = n + r[i].cross(f) + (r[i] + k.rc[i]).cross(F[i]) + N[i];
    f = f + F[i];
    tau[i] = k.z[i].dot(n);
  }
  return tau;
}

WamMatrix WamModel::MassMatrix(const WamVector& q) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  WamMatrix D;
  for (int j = 0; j < kWamDof; ++j)
    D.col(j) = Rnea(k, WamVector::Zero(), WamVector::Unit(j), false);
  return D;
}

WamVector WamModel::Coriolis(const WamVector& q, const WamVector& qd) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  return Rnea(k, qd, WamVector::Zero(), false);
}

WamVector WamModel::Gravity(const WamVector& q) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  return Rnea(k, WamVector::Zero(), WamVector::Zero(), true);
}

WamVector WamModel::InverseDynamics(const WamVector& q, const WamVector& qd,
                                    const WamVector& qdd) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  return Rnea(k, qd, qdd, true);
}

double WamModel::PotentialEnergy(const WamVector& q) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  double v = 0.0;
  for (int i = 0; i < kWamDof; ++i)
    v -= params_.joints[i].mass * params_.gravity_in_robot.dot(k.com[i]);
  return v;
}

void WamModel::MassCoriolisGravity(const WamVector& q, const WamVector& qd, WamMatrix* D,
                                   WamVector* h, WamVector* c) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  for (int j = 0; j < kWamDof; ++j)
    D->col(j) = Rnea(k, WamVector::Zero(), WamVector::Unit(j), false);
  *h = Rnea(k, qd, WamVector::Zero(), false);
  *c = Rnea(k, WamVector::Zero(), WamVector::Zero(), true);
}

// D = sum_k m_k Jv_k^T Jv_k + Jw_k^T I_k Jw_k, with Jv_k, Jw_k the com Jacobians of link k, and its
// analytic partial derivatives. For joint i proximal to or at joint j (i <= j) a change of q_i
// rotates the column about z_i: dJv_kj = z_i x Jv_kj, dJw_kj = z_i x z_j (zero when i == j); for i
// > j (distal), dJv_kj = z_j x (z_i x (p_k - o_i)), dJw_kj = 0. dI_k = [z_i]x I_k - I_k [z_i]x (i
// <= k).
void WamModel::MassMatrixAndDerivatives(const Kinematics& k, WamMatrix* D,
                                        std::array<WamMatrix, kWamDof>* dD) const noexcept {
  using Jac3 = Eigen::Matrix<double, 3, kWamDof>;
  D->setZero();
  for (auto& m : *dD) m.setZero();
  for (int l = 0; l < kWamDof; ++l) {  // link l+1, moved by joints 0..l
    const double m = params_.joints[l].mass;
    const Matrix3d& I = k.inertia[l];
    const Vector3d& p = k.com[l];
    Jac3 Jv = Jac3::Zero(), Jw = Jac3::Zero();
    for (int j = 0; j <= l; ++j) {
      Jv.col(j) = k.z[j].cross(p - k.o[j]);
      Jw.col(j) = k.z[j];
    }
    const Jac3 IJw = I * Jw;
    D->noalias() += m * Jv.transpose() * Jv + Jw.transpose() * IJw;
    for (int i = 0; i <= l; ++i) {
      const Vector3d& zi = k.z[i];
      Jac3 dJv = Jac3::Zero(), dJw = Jac3::Zero();
      const Vector3d lever = zi.cross(p - k.o[i]);
      for (int j = 0; j <= l; ++j) {
        if (i <= j) {
          dJv.col(j) = zi.cross(Jv.col(j));
          if (i < j) dJw.col(j) = zi.cross(k.z[j]);
        } else {
          dJv.col(j) = k.z[j].cross(lever);
        }
      }
      const Matrix3d S = Skew(zi);
      const Matrix3d dI = S * I - I * S;
      const WamMatrix a = m * Jv.transpose() * dJv + Jw.transpose() * I * dJw;
      (*dD)[i].noalias() += a + a.transpose();
      (*dD)[i].noalias() += Jw.transpose() * dI * Jw;
    }
  }
}

WamMatrix WamModel::CoriolisMatrix(const WamVector& q, const WamVector& qd) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  WamMatrix D;
  std::array<WamMatrix, kWamDof> dD;
  MassMatrixAndDerivatives(k, &D, &dD);
  WamMatrix C = WamMatrix::Zero();
  for (int kk = 0; kk < kWamDof; ++kk)
    for (int j = 0; j < kWamDof; ++j)
      for (int i = 0; i < kWamDof; ++i)
        C(kk, j) += 0.5 * (dD[i](kk, j) + dD[j](kk, i) - dD[kk](i, j)) * qd[i];
  return C;
}

void WamModel::MassCoriolisGravityChristoffel(const WamVector& q, const WamVector& qd, WamMatrix* D,
                                              WamVector* h, WamVector* c) const noexcept {
  Kinematics k;
  ComputeKinematics(q, &k);
  std::array<WamMatrix, kWamDof> dD;
  MassMatrixAndDerivatives(k, D, &dD);
  // h_k = sum_ij Gamma_kij qd_i qd_j = sum_ij (dD[i](k,j) - 1/2 dD[k](i,j)) qd_i qd_j.
  for (int kk = 0; kk < kWamDof; ++kk) {
    double s = 0.0;
    for (int i = 0; i < kWamDof; ++i) s += qd[i] * (dD[i].row(kk).dot(qd));
    (*h)[kk] = s - 0.5 * qd.dot(dD[kk] * qd);
  }
  // c = dV/dq = -sum_l m_l Jv_l^T g.
  c->setZero();
  for (int l = 0; l < kWamDof; ++l) {
    const Vector3d mg = params_.joints[l].mass * params_.gravity_in_robot;
    for (int j = 0; j <= l; ++j) (*c)[j] -= k.z[j].cross(k.com[l] - k.o[j]).dot(mg);
  }
}

}  // namespace tp::haptic
