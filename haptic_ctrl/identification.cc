#include "haptic_ctrl/identification.h"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "core/check.h"

namespace tp::haptic {
namespace {

Eigen::MatrixXd Stack(const WamModel& model, const std::vector<WamVector>& q) {
  Eigen::MatrixXd y(kWamDof * static_cast<int>(q.size()), kGravityParams);
  for (size_t n = 0; n < q.size(); ++n)
    y.block<kWamDof, kGravityParams>(kWamDof * n, 0) = GravityRegressor(model, q[n]);
  return y;
}

struct Gains {
  WamVector kp, kd;
};
Gains MakeGains(const WamModel& model, const WamVector& q0, const ControlOptions& c) {
  const WamVector d = model.MassMatrix(q0).diagonal();
  return {c.omega * c.omega * d, 2.0 * c.zeta * c.omega * d};
}

}  // namespace

const std::array<std::string, kGravityParams>& GravityParameterNames() {
  static const std::array<std::string, kGravityParams> names = [] {
    std::array<std::string, kGravityParams> n;
    for (int l = 0; l < kWamDof; ++l) {
      const std::string s = std::to_string(l + 1);
      n[4 * l] = "m" + s;
      n[4 * l + 1] = "m" + s + "*rx" + s;
      n[4 * l + 2] = "m" + s + "*ry" + s;
      n[4 * l + 3] = "m" + s + "*rz" + s;
    }
    return n;
  }();
  return names;
}

GravityParamVector GravityParameters(const WamParams& params) {
  GravityParamVector k;
  for (int l = 0; l < kWamDof; ++l) {
    const auto& j = params.joints[l];
    k[4 * l] = j.mass;
    k.segment<3>(4 * l + 1) = j.mass * j.com_in_link;
  }
  return k;
}

GravityRegressorMatrix GravityRegressor(const WamModel& model, const WamVector& q) noexcept {
  const WamFrames f = model.Frames(q);
  const Eigen::Vector3d& g = model.params().gravity_in_robot;
  GravityRegressorMatrix psi = GravityRegressorMatrix::Zero();
  for (int l = 0; l < kWamDof; ++l) {
    const Eigen::Vector3d o_next = f.robot_from_link[l + 1].topRightCorner<3, 1>();
    const Eigen::Matrix3d R = f.robot_from_link[l + 1].topLeftCorner<3, 3>();
    for (int j = 0; j <= l; ++j) {
      const Eigen::Vector3d z = f.robot_from_link[j].block<3, 1>(0, 2);
      const Eigen::Vector3d o = f.robot_from_link[j].topRightCorner<3, 1>();
      psi(j, 4 * l) = -z.cross(o_next - o).dot(g);
      for (int k = 0; k < 3; ++k) psi(j, 4 * l + 1 + k) = -z.cross(R.col(k)).dot(g);
    }
  }
  return psi;
}

GravityParamVector GravityBasis::ToFull(const Eigen::VectorXd& beta) const {
  GravityParamVector k = GravityParamVector::Zero();
  for (int i = 0; i < rank; ++i) k[base_columns[i]] = beta[i];
  return k;
}

Eigen::VectorXd GravityBasis::BaseFromFull(const GravityParamVector& k) const {
  Eigen::VectorXd beta(rank), kd(dependent_columns.size());
  for (int i = 0; i < rank; ++i) beta[i] = k[base_columns[i]];
  for (size_t d = 0; d < dependent_columns.size(); ++d) kd[d] = k[dependent_columns[d]];
  if (kd.size() > 0) beta += dependent_map * kd;
  return beta;
}

GravityBasis StructuralGravityBasis(const WamModel& model, int num_poses, unsigned seed) {
  TP_THROW_UNLESS(num_poses >= 8,
                  "StructuralGravityBasis: num_poses = " << num_poses << " must be >= 8");
  const Eigen::MatrixXd y = Stack(model, RandomPoses(model, num_poses, seed, 0.0));
  GravityBasis b;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(y);
  const Eigen::VectorXd& sv = svd.singularValues();
  b.singular_values.assign(sv.data(), sv.data() + sv.size());
  const double tol = 1e-9 * sv[0];
  b.rank = static_cast<int>((sv.array() > tol).count());
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(y);
  qr.setThreshold(1e-9);
  TP_CHECK(qr.rank() == b.rank);
  const auto& perm = qr.colsPermutation().indices();
  for (int i = 0; i < kGravityParams; ++i)
    (i < b.rank ? b.base_columns : b.dependent_columns).push_back(perm[i]);
  const Eigen::MatrixXd R = qr.matrixR().topRows(b.rank).template triangularView<Eigen::Upper>();
  const Eigen::MatrixXd R11 = R.leftCols(b.rank);
  const Eigen::MatrixXd R12 = R.rightCols(kGravityParams - b.rank);
  b.dependent_map = R11.triangularView<Eigen::Upper>().solve(R12);
  for (double& v : b.dependent_map.reshaped())
    if (std::abs(v) < 1e-9) v = 0.0;
  for (int d : b.dependent_columns)
    if (y.col(d).norm() <= tol) b.zero_columns.push_back(d);
  const auto& names = GravityParameterNames();
  for (int i = 0; i < b.rank; ++i) {
    std::ostringstream s;
    s << names[b.base_columns[i]];
    for (size_t d = 0; d < b.dependent_columns.size(); ++d) {
      const double m = b.dependent_map(i, d);
      if (m != 0.0)
        s << (m > 0 ? " + " : " - ") << std::abs(m) << "*" << names[b.dependent_columns[d]];
    }
    b.combinations.push_back(s.str());
  }
  return b;
}

WamVector GravityEstimate::Predict(const WamModel& model, const WamVector& q) const {
  return GravityRegressor(model, q) * k_full;
}

GravityEstimate IdentifyGravity(const WamModel& model, const GravityBasis& basis,
                                const std::vector<WamVector>& q,
                                const std::vector<WamVector>& tau) {
  TP_THROW_UNLESS(q.size() == tau.size(), "IdentifyGravity: " << q.size() << " poses but "
                                                              << tau.size() << " torque vectors");
  TP_THROW_UNLESS(basis.rank > 0, "IdentifyGravity: empty parameter basis");
  const int n = static_cast<int>(q.size());
  TP_THROW_UNLESS(kWamDof * n >= basis.rank, "IdentifyGravity: too few poses ("
                                                 << n << "): " << kWamDof * n << " equations for "
                                                 << basis.rank << " base parameters");
  for (int i = 0; i < n; ++i)
    TP_THROW_UNLESS(q[i].allFinite() && tau[i].allFinite(),
                    "IdentifyGravity: pose " << i << " is not finite");
  const Eigen::MatrixXd y = Stack(model, q);
  Eigen::MatrixXd yb(y.rows(), basis.rank);
  for (int i = 0; i < basis.rank; ++i) yb.col(i) = y.col(basis.base_columns[i]);
  Eigen::VectorXd t(y.rows());
  for (int i = 0; i < n; ++i) t.segment<kWamDof>(kWamDof * i) = tau[i];
  // Column normalisation so the rank test does not depend on the parameters' units.
  Eigen::VectorXd scale = yb.colwise().norm().transpose();
  for (int i = 0; i < basis.rank; ++i) scale[i] = scale[i] > 0.0 ? scale[i] : 1.0;
  const Eigen::MatrixXd yn = yb * scale.cwiseInverse().asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(yn, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  const double ratio = sv[sv.size() - 1] / sv[0];
  TP_THROW_UNLESS(ratio > 1e-8, "IdentifyGravity: degenerate poses: stacked regressor ("
                                    << yb.rows() << " x " << yb.cols()
                                    << ") is rank deficient beyond the structural rank "
                                    << basis.rank << " (singular value ratio " << ratio << ")");
  GravityEstimate e;
  e.basis = basis;
  e.condition = 1.0 / ratio;
  e.beta = scale.cwiseInverse().asDiagonal() * svd.solve(t);
  e.k_full = basis.ToFull(e.beta);
  e.residual_rms = std::sqrt((yb * e.beta - t).squaredNorm() / static_cast<double>(t.size()));
  return e;
}

void ControlOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(dt) && dt > 0.0, "ControlOptions.dt = " << dt << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(omega) && omega > 0.0,
                  "ControlOptions.omega = " << omega << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(zeta) && zeta >= 0.0,
                  "ControlOptions.zeta = " << zeta << ": must be >= 0");
}

void HoldOptions::Check() const {
  control.Check();
  TP_THROW_UNLESS(std::isfinite(t_min) && t_min >= 0.0,
                  "HoldOptions.t_min = " << t_min << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(t_max) && t_max > t_min,
                  "HoldOptions.t_max = " << t_max << ": must be > t_min = " << t_min);
  TP_THROW_UNLESS(std::isfinite(still_qd) && still_qd >= 0.0,
                  "HoldOptions.still_qd = " << still_qd << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(window) && window > 0.0,
                  "HoldOptions.window = " << window << ": must be > 0");
}

std::vector<StaticSample> CollectStaticTorques(SimWam* sim, const WamModel& model,
                                               const GravityFunction& g_ff,
                                               const std::vector<WamVector>& poses,
                                               const HoldOptions& opt) {
  opt.Check();
  std::vector<StaticSample> out;
  out.reserve(poses.size());
  const double dt = opt.control.dt;
  for (const WamVector& qd_target : poses) {
    const Gains g = MakeGains(model, qd_target, opt.control);
    sim->Reset(qd_target);
    auto command = [&] {
      return WamVector(g_ff(sim->q()) + g.kp.cwiseProduct(qd_target - sim->q()) -
                       g.kd.cwiseProduct(sim->qd()));
    };
    StaticSample s;
    while (sim->time() < opt.t_max) {
      sim->Step(command(), dt);
      if (sim->time() >= opt.t_min && sim->qd().cwiseAbs().maxCoeff() < opt.still_qd) {
        s.settled = true;
        break;
      }
    }
    const int steps = std::max(1, static_cast<int>(std::lround(opt.window / dt)));
    WamVector qs = WamVector::Zero(), ts = WamVector::Zero();
    for (int k = 0; k < steps; ++k) {
      const WamVector tau = command();
      qs += sim->q();
      ts += tau;
      sim->Step(tau, dt);
    }
    s.q = qs / steps;
    s.tau = ts / steps;
    out.push_back(s);
  }
  return out;
}

ViscousCoulombFit FitViscousCoulomb(const std::vector<double>& v, const std::vector<double>& f) {
  TP_THROW_UNLESS(v.size() == f.size(),
                  "FitViscousCoulomb: " << v.size() << " velocities, " << f.size() << " torques");
  TP_THROW_UNLESS(v.size() >= 2, "FitViscousCoulomb: need >= 2 samples, got " << v.size());
  double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    TP_THROW_UNLESS(std::isfinite(v[i]) && std::isfinite(f[i]) && v[i] != 0.0,
                    "FitViscousCoulomb: sample " << i << " (v = " << v[i] << ", F = " << f[i]
                                                 << ") must be finite with v != 0");
    const double s = v[i] > 0 ? 1.0 : -1.0;
    a11 += v[i] * v[i];
    a12 += v[i] * s;
    a22 += 1.0;
    b1 += v[i] * f[i];
    b2 += s * f[i];
  }
  const double det = a11 * a22 - a12 * a12;
  TP_THROW_UNLESS(
      det > 1e-12 * a11 * a22,
      "FitViscousCoulomb: V and S are not separable (all samples at one |velocity|, one sign)");
  ViscousCoulombFit fit;
  fit.viscous = (a22 * b1 - a12 * b2) / det;
  fit.coulomb = (a11 * b2 - a12 * b1) / det;
  double ss = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const double r = f[i] - fit.viscous * v[i] - fit.coulomb * (v[i] > 0 ? 1.0 : -1.0);
    ss += r * r;
  }
  fit.residual_rms = std::sqrt(ss / static_cast<double>(v.size()));
  return fit;
}

void FrictionSweepOptions::Check() const {
  control.Check();
  TP_THROW_UNLESS(!speeds.empty(), "FrictionSweepOptions.speeds is empty");
  TP_THROW_UNLESS(std::isfinite(min_speed) && min_speed >= 0.0,
                  "FrictionSweepOptions.min_speed = " << min_speed << ": must be >= 0");
  for (std::size_t k = 0; k < speeds.size(); ++k)
    TP_THROW_UNLESS(std::isfinite(speeds[k]) && speeds[k] > min_speed,
                    "FrictionSweepOptions.speeds["
                        << k << "] = " << speeds[k]
                        << " rad/s: must exceed the band min_speed = " << min_speed);
  TP_THROW_UNLESS(std::isfinite(settle) && settle >= 0.0,
                  "FrictionSweepOptions.settle = " << settle << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(window) && window > 0.0,
                  "FrictionSweepOptions.window = " << window << ": must be > 0");
  TP_THROW_UNLESS(home.allFinite(), "FrictionSweepOptions.home is not finite");
}

std::array<JointFrictionId, kWamDof> IdentifyFriction(SimWam* sim, const WamModel& model,
                                                      const GravityFunction& g_ff,
                                                      const FrictionSweepOptions& opt) {
  opt.Check();
  const double duration = opt.settle + opt.window;
  std::array<JointFrictionId, kWamDof> out;
  const double dt = opt.control.dt;
  const int settle_steps = static_cast<int>(std::lround(opt.settle / dt));
  const int window_steps = std::max(1, static_cast<int>(std::lround(opt.window / dt)));
  for (int i = 0; i < kWamDof; ++i) {
    const auto& jp = model.params().joints[i];
    for (double speed : opt.speeds) {
      for (double sign : {1.0, -1.0}) {
        const double v = sign * speed;
        WamVector q0 = opt.home;
        q0[i] -= 0.5 * v * duration;
        TP_THROW_UNLESS(q0[i] >= jp.q_min && q0[i] + v * duration >= jp.q_min &&
                            q0[i] <= jp.q_max && q0[i] + v * duration <= jp.q_max,
                        "IdentifyFriction: joint " << i << " sweep at " << v
                                                   << " rad/s leaves the joint limits");
        const Gains g = MakeGains(model, q0, opt.control);
        sim->Reset(q0);
        WamVector qd_ref = WamVector::Zero();
        qd_ref[i] = v;
        double fs = 0.0, vs = 0.0;
        for (int k = 0; k < settle_steps + window_steps; ++k) {
          const WamVector q_ref = q0 + qd_ref * sim->time();
          const WamVector ff = g_ff(sim->q());
          const WamVector tau =
              ff + g.kp.cwiseProduct(q_ref - sim->q()) + g.kd.cwiseProduct(qd_ref - sim->qd());
          if (k >= settle_steps) {
            fs += tau[i] - ff[i] - model.Coriolis(sim->q(), sim->qd())[i];
            vs += sim->qd()[i];
          }
          sim->Step(tau, dt);
        }
        out[i].velocity.push_back(vs / window_steps);
        out[i].torque.push_back(fs / window_steps);
      }
    }
    out[i].fit = FitViscousCoulomb(out[i].velocity, out[i].torque);
  }
  return out;
}

std::vector<WamVector> RandomPoses(const WamModel& model, int n, unsigned seed, double margin) {
  TP_THROW_UNLESS(n >= 0, "RandomPoses: n = " << n);
  std::mt19937 rng(seed);
  std::vector<WamVector> poses(n);
  for (auto& q : poses)
    for (int i = 0; i < kWamDof; ++i) {
      const auto& j = model.params().joints[i];
      q[i] = std::uniform_real_distribution<double>(j.q_min + margin, j.q_max - margin)(rng);
    }
  return poses;
}

}  // namespace tp::haptic
