// Identification of the WAM's gravity parameters (paper Sec. 2.3) and joint friction (Sec. 2.2)
// from experiments on an arm (here the simulated SimWam).
//
// GRAVITY. c(q) = -sum_l sum_{j<=l} (z_j x (p_l - o_j)) . (m_l g), and m_l p_l = m_l o_{l+1} +
// R_{l+1} (m_l r_l), so c(q) = psi(q) K is linear in the 16 parameters K = [m_l, m_l r_l,x, m_l
// r_l,y, m_l r_l,z]_{l=1..4} (mass and first moment in DH frame l of each link). psi(q) (4 x 16) is
// built from the model's kinematics only (GravityRegressor); GravityParameters(params) gives the
// true K, and psi(q) K reproduces WamModel::Gravity (tested). Not all 16 columns can be identified:
// with gravity along z_0 (the base-yaw axis) link 1's parameters and every row-1 entry vanish,
// point masses on joint axes do nothing, and some columns are equal up to sign.
// StructuralGravityBasis finds the structural rank r by SVD of psi stacked over many random poses
// (relative tolerance 1e-9), and a minimal (base) parameter set by QR with column pivoting: r
// independent columns B, the rest D being psi_D = psi_B M, so c = psi_B beta with beta = K_B + M
// K_D (the identifiable combinations). IdentifyGravity solves the stacked least-squares problem for
// beta (paper Eq. 4, K^ = (psi^T psi)^-1 psi^T tau, on the base columns).
//
// FRICTION. Each joint in turn is driven along a ramp q_ref = q0 + v t (PD on position = PI on
// velocity, so the steady-state velocity is exactly v) while the other joints are held by PD, all
// with gravity feed-forward from a caller-supplied gravity model (identified or nominal). In steady
// state tau_i - g^_i(q) - h^_i(q, qd) = F_i(v) + (c_i - g^_i)(q); its average over a window versus
// the mean velocity is fit by least squares to V v + S sign(v) (FitViscousCoulomb). Speeds must
// exceed the stick-slip band delta.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <string>
#include <vector>

#include "haptic_ctrl/sim_wam.h"
#include "haptic_ctrl/wam_model.h"

namespace tp::haptic {

constexpr int kGravityParams = 4 * kWamDof;
using GravityRegressorMatrix = Eigen::Matrix<double, kWamDof, kGravityParams>;
using GravityParamVector = Eigen::Matrix<double, kGravityParams, 1>;
using GravityFunction = std::function<WamVector(const WamVector& q)>;

// "m1", "m1*rx1", "m1*ry1", "m1*rz1", "m2", ...
const std::array<std::string, kGravityParams>& GravityParameterNames();
GravityParamVector GravityParameters(const WamParams& params);
// Uses the model's kinematics and gravity vector only (its masses are ignored).
GravityRegressorMatrix GravityRegressor(const WamModel& model, const WamVector& q) noexcept;

struct GravityBasis {
  int rank = 0;                         // structural rank r
  std::vector<int> base_columns;        // B, r indices into K
  std::vector<int> dependent_columns;   // D, the others
  std::vector<int> zero_columns;        // subset of D with psi column identically zero
  Eigen::MatrixXd dependent_map;        // M, r x |D|: psi_D = psi_B M
  std::vector<double> singular_values;  // of the normalised stacked regressor
  // beta_k = K_{B_k} + sum_d M_kd K_{D_d}, as text, e.g. "m2*rz2 + 1*m3 ...".
  std::vector<std::string> combinations;
  GravityParamVector ToFull(const Eigen::VectorXd& beta) const;     // K with K_D = 0, K_B = beta
  Eigen::VectorXd BaseFromFull(const GravityParamVector& k) const;  // beta = K_B + M K_D
};

// Stacks psi over `num_poses` random poses within the joint limits (seeded).
GravityBasis StructuralGravityBasis(const WamModel& model, int num_poses = 64, unsigned seed = 7);

struct GravityEstimate {
  GravityBasis basis;
  Eigen::VectorXd beta;       // identified base parameters
  GravityParamVector k_full;  // basis.ToFull(beta)
  double residual_rms = 0.0;  // N m, over all 4N rows
  double condition = 0.0;     // of the stacked base regressor (column-normalised)
  WamVector Predict(const WamModel& model, const WamVector& q) const;
};

// Least squares on the base columns. Throws tp::InputError when q and tau differ in length, when
// N * 4 < r (too few poses) or when the stacked base regressor has rank < r (degenerate poses:
// smallest/largest singular value of the column-normalised regressor below 1e-8), or on
// non-finite data.
GravityEstimate IdentifyGravity(const WamModel& model, const GravityBasis& basis,
                                const std::vector<WamVector>& q, const std::vector<WamVector>& tau);

struct ControlOptions {
  double dt = 2e-4;  // s, 5 kHz
  double omega =
      40.0;  // rad/s, PD bandwidth: Kp_i = omega^2 D^_ii(q0), Kd_i = 2 zeta omega D^_ii(q0)
  double zeta = 1.0;
  void Check() const;  // throws tp::InputError naming the field
};

struct HoldOptions {
  ControlOptions control;
  double t_min = 0.1;      // s
  double t_max = 3.0;      // s; not still by then -> sample taken anyway, `settled` false
  double still_qd = 2e-5;  // rad/s, max |qd| to count as still
  double window = 0.05;    // s, averaging window after becoming still
  void Check() const;      // throws tp::InputError naming the field
};

struct StaticSample {
  WamVector q, tau;
  bool settled = false;
};

// Holds `sim` at each pose with tau = g_ff(q) + Kp (q_d - q) - Kd qd (gains from `model`'s mass
// matrix) and returns the averaged position and commanded torque.
std::vector<StaticSample> CollectStaticTorques(SimWam* sim, const WamModel& model,
                                               const GravityFunction& g_ff,
                                               const std::vector<WamVector>& poses,
                                               const HoldOptions& opt);

struct ViscousCoulombFit {
  double viscous = 0.0, coulomb = 0.0, residual_rms = 0.0;
};
// Least squares F = V v + S sign(v). Throws tp::InputError with fewer than 2 samples, sizes that
// differ, a zero or non-finite velocity, or when V and S are not separable (e.g. all samples at one
// velocity).
ViscousCoulombFit FitViscousCoulomb(const std::vector<double>& v, const std::vector<double>& f);

struct FrictionSweepOptions {
  ControlOptions control;
  std::vector<double> speeds{0.1, 0.2, 0.4, 0.8};  // rad/s, each used with both signs; > min_speed
  double min_speed = 0.05;                         // the assumed band delta
  double settle = 0.25;                            // s before averaging
  double window = 0.25;                            // s averaging
  WamVector home{0.0, 0.3, 0.0, 1.5};              // rad, centre of each sweep
  void Check() const;                              // throws tp::InputError naming the field
};

struct JointFrictionId {
  ViscousCoulombFit fit;
  std::vector<double> velocity, torque;  // samples
};

// Throws tp::InputError for an empty speed list, a speed <= min_speed, or a sweep leaving the
// limits.
std::array<JointFrictionId, kWamDof> IdentifyFriction(SimWam* sim, const WamModel& model,
                                                      const GravityFunction& g_ff,
                                                      const FrictionSweepOptions& opt);

// Uniform random poses within the joint limits shrunk by `margin` rad on each side.
std::vector<WamVector> RandomPoses(const WamModel& model, int n, unsigned seed,
                                   double margin = 0.1);

}  // namespace tp::haptic
