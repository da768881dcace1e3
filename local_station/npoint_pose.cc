// n-point linear pose (paper §2.5.2, Ansar & Daniilidis, PAMI 2003).
//
// Notation: s = (t_11, ..., t_nn, rho), scaled (see kappa below), is the coordinate vector of the
// kernel of M. Each off-diagonal unknown t_ij appears in exactly one row of M (the row of the pair
// (i, j)) with coefficient -2 p_ij, so M has full row rank n(n-1)/2 whenever every p_ij != 0, and
// its kernel, of dimension n(n+1)/2 + 1 - n(n-1)/2 = n + 1, has the closed-form basis
//   t_ii = s_i,  rho = s_rho,  t_ij = (p_ii s_i + p_jj s_j - c_ij s_rho) / (2 p_ij).
// That is exactly the kernel the paper obtains from the n+1 smallest right singular vectors of M
// (the same subspace; the SVD only picks another basis of it), without an SVD of the
// n(n-1)/2 x (n(n+1)/2 + 1) matrix, and with a sparse basis: each t_ab is a combination of at most
// three s entries. The paper's lambda's are our s entries.
//
// Relinearisation: every quadratic identity of the t_ab (Ansar's three families, for distinct
// indices i, j, k, l)
//   t_ii t_jj = t_ij t_ij                      (i < j)
//   t_ii t_jk = t_ij t_ik                      (j < k, both != i)
//   t_ij t_kl = t_ik t_jl = t_il t_jk          (i < j < k < l, two equations)
// is a homogeneous linear equation in the lambda_kl = s_k s_l, (n+1)(n+2)/2 unknowns. Its solution
// space is one-dimensional for points in general position; the scale is fixed by rho = 1, i.e.
// lambda_rho,rho = 1, which turns the system into an inhomogeneous least-squares problem. It is
// solved through the normal equations (assembled from the sparse rows, Cholesky, then refined
// against the true residual, which restores full accuracy on exact data), or, when that is too
// ill-conditioned to converge, by the SVD of the dense system (which also decides degeneracy). The
// paper fixes the scale after a homogeneous SVD; fixing lambda_rho,rho = 1 first is the same on
// exact data and avoids an arbitrary unit-norm weighting under noise. s is the best rank-one fit of
// the symmetric matrix [lambda_kl], scaled so that s_rho = 1; t_i = sqrt(t_ii); w_i = t_i p_i; and
// the rigid transform follows by absolute orientation.
//
// Cost: (n+1)(n+2)/2 - 1 unknowns and n(n-1)^2/2 + n(n-1)(n-2)(n-3)/12 equations, so the solve
// grows as O(n^6) (n = 20: ~13000 x 230). Intended for the handful of fiducials of a target (n <~
// 30).
#include "local_station/npoint_pose.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "core/check.h"

namespace tp::station {
namespace {

PoseEstimate Fail(PoseStatus status, const std::string& reason) {
  PoseEstimate e;
  e.status = status;
  e.reason = reason;
  return e;
}

// A linear form in s with at most three terms.
struct LinearForm {
  int size = 0;
  int index[3] = {0, 0, 0};
  double coef[3] = {0, 0, 0};
};

// Unknown numbering of lambda_kl = s_k s_l, k <= l, k, l in [0, m): all pairs except (rho, rho)
// first, (rho, rho) = m(m+1)/2 - 1 last, so the fixed unknown lambda_rho,rho = 1 splits off at the
// end.
class LambdaIndex {
 public:
  explicit LambdaIndex(int m) : m_(m), table_(static_cast<size_t>(m) * m, -1) {
    int next = 0;
    for (int k = 0; k < m; ++k) {
      for (int l = k; l < m; ++l) {
        if (k == m - 1 && l == m - 1) continue;
        table_[k * m + l] = table_[l * m + k] = next++;
      }
    }
    table_[(m - 1) * m + (m - 1)] = next++;
    count_ = next;
  }
  int operator()(int k, int l) const { return table_[k * m_ + l]; }
  int count() const { return count_; }

 private:
  int m_;
  std::vector<int> table_;
  int count_ = 0;
};

// The constraint rows of one point pair (V = 3), triple (V = 4) or quadruple (V = 5) involve only
// the lambda_kl of the V entries of s at those points' indices and rho, so they are stored as dense
// local rows of length L = V(V+1)/2 plus, per group, the global index of each local lambda. Groups
// of one block have the same number of rows.
template <int V>
struct RowBlock {
  static constexpr int L = V * (V + 1) / 2;
  using Row = Eigen::Matrix<double, L, 1>;
  int rows_per_group = 0;
  std::vector<std::array<int, L>> lambda_index;  // one per group
  std::vector<Row> rows;                         // rows_per_group consecutive rows per group

  size_t row_count() const { return rows.size(); }
  void Reserve(size_t groups, int rows_each) {
    rows_per_group = rows_each;
    lambda_index.reserve(groups);
    rows.reserve(groups * rows_each);
  }
};

// Builds the rows of one group. `vars` are the V entries of s (the point indices, increasing, then
// rho); each row is a difference of two products of t's, a b - e f, expanded in the group's
// lambdas.
template <int V>
class GroupBuilder {
 public:
  GroupBuilder(const std::array<int, V>& vars, const LambdaIndex& lambda, RowBlock<V>* block)
      : vars_(vars), block_(block) {
    std::array<int, RowBlock<V>::L> global{};
    int q = 0;
    for (int a = 0; a < V; ++a) {
      for (int b = a; b < V; ++b) {
        local_[a][b] = local_[b][a] = q;
        global[q++] = lambda(vars[a], vars[b]);
      }
    }
    block_->lambda_index.push_back(global);
  }

  void AddRow(const LinearForm& a, const LinearForm& b, const LinearForm& e, const LinearForm& f) {
    typename RowBlock<V>::Row row = RowBlock<V>::Row::Zero();
    AddProduct(a, b, 1.0, &row);
    AddProduct(e, f, -1.0, &row);
    block_->rows.push_back(row);
  }

 private:
  int Local(int var) const {
    for (int a = 0; a < V; ++a) {
      if (vars_[a] == var) return a;
    }
    return -1;  // unreachable: every form of the group only involves its variables
  }
  void AddProduct(const LinearForm& a, const LinearForm& b, double sign,
                  typename RowBlock<V>::Row* row) const {
    for (int p = 0; p < a.size; ++p) {
      const int la = Local(a.index[p]);
      for (int q = 0; q < b.size; ++q)
        (*row)(local_[la][Local(b.index[q])]) += sign * a.coef[p] * b.coef[q];
    }
  }

  std::array<int, V> vars_;
  int local_[V][V];
  RowBlock<V>* block_;
};

// The relinearised system C (columns: lambda_kl, lambda_rho,rho last) in three blocks.
struct RelinearisedSystem {
  int unknowns = 0;  // lambda_kl without lambda_rho,rho; lambda_rho,rho has index `unknowns`
  RowBlock<3> pairs;
  RowBlock<4> triples;
  RowBlock<5> quadruples;

  size_t row_count() const {
    return pairs.row_count() + triples.row_count() + quadruples.row_count();
  }

  // Calls f(row, global lambda indices) for every row.
  template <typename F>
  void ForEachRow(F&& f) const {
    ForEachRowOf(pairs, f);
    ForEachRowOf(triples, f);
    ForEachRowOf(quadruples, f);
  }

 private:
  template <int V, typename F>
  static void ForEachRowOf(const RowBlock<V>& block, F& f) {
    for (size_t r = 0; r < block.rows.size(); ++r)
      f(block.rows[r], block.lambda_index[r / block.rows_per_group]);
  }
};

// Full normal matrix C^T C, (unknowns + 1)^2, lower triangle: each row's outer product is added
// straight into it (global indices grow with the local ones, so local a >= b is the lower
// triangle).
template <int V>
void AccumulateNormal(const RowBlock<V>& block, Eigen::MatrixXd* normal) {
  constexpr int L = RowBlock<V>::L;
  double* data = normal->data();
  const Eigen::Index stride = normal->outerStride();
  for (size_t r = 0; r < block.rows.size(); ++r) {
    const auto& row = block.rows[r];
    const auto& idx = block.lambda_index[r / block.rows_per_group];
    for (int b = 0; b < L; ++b) {
      double* col = data + idx[b] * stride;
      const double rb = row(b);
      for (int a = b; a < L; ++a) col[idx[a]] += row(a) * rb;
    }
  }
}

struct RelinearisedSolution {
  Eigen::VectorXd x;        // lambda_kl except lambda_rho,rho (= 1)
  double residual_rms = 0;  // rms of C [x; 1] over the rows
};

// r = C [x; 1].
void Residual(const RelinearisedSystem& system, const Eigen::VectorXd& x_full, Eigen::VectorXd* r) {
  r->resize(static_cast<Eigen::Index>(system.row_count()));
  Eigen::Index q = 0;
  system.ForEachRow([&](const auto& row, const auto& idx) {
    double v = 0;
    for (int a = 0; a < row.size(); ++a) v += row(a) * x_full(idx[a]);
    (*r)(q++) = v;
  });
}

// Least squares min |C_x x + c_fixed|^2 (C = [C_x c_fixed], the column of lambda_rho,rho = 1 last).
//
// Fast path: normal equations C^T C assembled from the dense per-group rows, Cholesky, then
// iterative refinement against the true residual (corrected semi-normal equations); each step
// shrinks the error by ~cond(C)^2 eps, so it converges to full accuracy when cond(C) <~ 1e6-1e7,
// the usual case. Otherwise (small or far-away targets, where the weak-perspective near-ambiguity
// makes C ill-conditioned) the dense SVD of C_x decides: smallest over largest singular value below
// options.degenerate_tolerance means the kernel of C is not one-dimensional (returns false), else
// the SVD least-squares solution is used.
bool SolveRelinearised(const RelinearisedSystem& system, const NPointOptions& options,
                       RelinearisedSolution* sol, std::string* why) {
  const int u = system.unknowns;
  const double rows = static_cast<double>(system.row_count());
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(u + 1, u + 1);
  AccumulateNormal(system.pairs, &normal);
  AccumulateNormal(system.triples, &normal);
  AccumulateNormal(system.quadruples, &normal);

  Eigen::VectorXd residual;
  Eigen::VectorXd x_full(u + 1);
  const Eigen::LLT<Eigen::MatrixXd> llt(normal.topLeftCorner(u, u));
  // rcond(C^T C) ~ cond(C)^-2: below 1e-13 the refinement would converge slowly or not at all.
  constexpr double kFastPathMinRcond = 1e-13;
  if (llt.info() == Eigen::Success && llt.rcond() > kFastPathMinRcond) {
    x_full.head(u) = llt.solve(-normal.row(u).head(u).transpose());  // lower triangle holds row u
    x_full(u) = 1;
    Eigen::VectorXd g(u + 1);
    double step = INFINITY;
    for (int iter = 0; iter < options.max_refinement_steps; ++iter) {
      // g = C^T r with r = C [x; 1], one pass over the rows.
      g.setZero();
      system.ForEachRow([&](const auto& row, const auto& idx) {
        double rq = 0;
        for (int a = 0; a < row.size(); ++a) rq += row(a) * x_full(idx[a]);
        for (int a = 0; a < row.size(); ++a) g(idx[a]) += row(a) * rq;
      });
      const Eigen::VectorXd dx = llt.solve(g.head(u));
      x_full.head(u) -= dx;
      const double new_step = dx.norm() / std::max(x_full.norm(), 1e-300);
      // Converged (the error left after this step is ~new_step times the contraction factor, far
      // below new_step), or stagnated at round-off (no longer shrinking by 2x per step).
      const bool done = new_step < 1e-13 || new_step > 0.5 * step;
      step = new_step;
      if (done) break;
    }
    // The last correction bounds the remaining error: 1e-11 relative keeps the pose well inside
    // 1e-9.
    constexpr double kMaxFinalStep = 1e-11;
    if (step < kMaxFinalStep && x_full.allFinite()) {
      Residual(system, x_full, &residual);
      sol->x = x_full.head(u);
      sol->residual_rms = residual.norm() / std::sqrt(rows);
      return true;
    }
  }
  // Slow path: dense SVD of C_x.
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(system.row_count()), u + 1);
  Eigen::Index q = 0;
  system.ForEachRow([&](const auto& row, const auto& idx) {
    for (int a = 0; a < row.size(); ++a) c(q, idx[a]) += row(a);
    ++q;
  });
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(c.leftCols(u),
                                           Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  const double ratio = sv(sv.size() - 1) / sv(0);
  if (!(ratio > options.degenerate_tolerance)) {
    std::ostringstream s;
    s << "relinearised system is singular (singular-value ratio " << ratio
      << " <= " << options.degenerate_tolerance << "): its kernel is not one-dimensional";
    *why = s.str();
    return false;
  }
  x_full.head(u) = svd.solve(-c.col(u));
  x_full(u) = 1;
  Residual(system, x_full, &residual);
  sol->x = x_full.head(u);
  sol->residual_rms = residual.norm() / std::sqrt(rows);
  return true;
}

}  // namespace

void NPointOptions::Check() const {
  TP_THROW_UNLESS(
      std::isfinite(degenerate_tolerance) && degenerate_tolerance >= 0,
      "NPointOptions.degenerate_tolerance = " << degenerate_tolerance << ": must be >= 0");
  TP_THROW_UNLESS(
      std::isfinite(collinear_tolerance) && collinear_tolerance >= 0,
      "NPointOptions.collinear_tolerance = " << collinear_tolerance << ": must be >= 0");
  TP_THROW_UNLESS(
      std::isfinite(coincident_tolerance) && coincident_tolerance >= 0,
      "NPointOptions.coincident_tolerance = " << coincident_tolerance << ": must be >= 0");
  TP_THROW_UNLESS(max_refinement_steps >= 0, "NPointOptions.max_refinement_steps = "
                                                 << max_refinement_steps << ": must be >= 0");
  TP_THROW_UNLESS(
      std::isfinite(max_relative_fit_error) && max_relative_fit_error >= 0,
      "NPointOptions.max_relative_fit_error = " << max_relative_fit_error << ": must be >= 0");
}

PoseEstimate SolveNPointLinear(const std::vector<Eigen::Vector3d>& points_in_object,
                               const std::vector<Eigen::Vector2d>& normalized_image_points,
                               const NPointOptions& options) {
  options.Check();
  if (points_in_object.size() != normalized_image_points.size()) {
    std::ostringstream s;
    s << "sizes differ: " << points_in_object.size() << " object points, "
      << normalized_image_points.size() << " image points";
    return Fail(PoseStatus::kInvalidInput, s.str());
  }
  const int n = static_cast<int>(points_in_object.size());
  if (n < 4) {
    return Fail(PoseStatus::kTooFewPoints,
                "n-point pose needs at least 4 points, got " + std::to_string(n));
  }
  for (int i = 0; i < n; ++i) {
    if (!points_in_object[i].allFinite() || !normalized_image_points[i].allFinite()) {
      return Fail(PoseStatus::kInvalidInput,
                  "point " + std::to_string(i) + " has a non-finite coordinate");
    }
  }

  // --- Object geometry: coincident or collinear points leave the pose undetermined.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& w : points_in_object) centroid += w;
  centroid /= n;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& w : points_in_object)
    scatter.noalias() += (w - centroid) * (w - centroid).transpose();
  const Eigen::Vector3d extent2 =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter, Eigen::EigenvaluesOnly)
          .eigenvalues();  // ascending
  if (!(extent2(2) > 0)) return Fail(PoseStatus::kDegenerate, "all object points coincide");
  if (!(extent2(1) > options.collinear_tolerance * options.collinear_tolerance * extent2(2))) {
    return Fail(PoseStatus::kDegenerate, "object points are collinear");
  }
  const double rms_extent2 = extent2.sum() / n;  // mean squared distance to the centroid

  // --- p_ij = p_i . p_j, c_ij = |w_i - w_j|^2.
  std::vector<Eigen::Vector3d> rays(n);
  for (int i = 0; i < n; ++i) rays[i] = normalized_image_points[i].homogeneous();
  Eigen::MatrixXd p(n, n), c(n, n);
  double sum_c = 0, sum_dp = 0;
  for (int i = 0; i < n; ++i) {
    p(i, i) = rays[i].squaredNorm();
    c(i, i) = 0;
    for (int j = i + 1; j < n; ++j) {
      p(i, j) = p(j, i) = rays[i].dot(rays[j]);
      c(i, j) = c(j, i) = (points_in_object[i] - points_in_object[j]).squaredNorm();
      if (!(c(i, j) > options.coincident_tolerance * options.coincident_tolerance * rms_extent2)) {
        return Fail(PoseStatus::kDegenerate, "object points " + std::to_string(i) + " and " +
                                                 std::to_string(j) + " coincide");
      }
      sum_c += c(i, j);
      sum_dp += (rays[i] - rays[j]).squaredNorm();
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      // cos(angle between the rays) ~ 0: t_ij drops out of its equation and the kernel of M grows.
      if (!(std::abs(p(i, j)) > 1e-6 * std::sqrt(p(i, i) * p(j, j)))) {
        return Fail(PoseStatus::kDegenerate,
                    "rays " + std::to_string(i) + " and " + std::to_string(j) +
                        " are perpendicular (outside the method's field of view)");
      }
    }
  }
  if (!(sum_dp > 0)) return Fail(PoseStatus::kDegenerate, "all image points coincide");
  // Balance the unknowns: t_ii ~ depth^2 ~ kappa * O(1) when c is divided by kappa.
  const double kappa = sum_c / sum_dp;

  // --- Closed-form kernel basis of M (see the top of the file): t_ab as linear forms in s.
  const int m = n + 1, rho = n;
  std::vector<LinearForm> t(static_cast<size_t>(n) * n);
  for (int i = 0; i < n; ++i) {
    LinearForm& d = t[i * n + i];
    d.size = 1;
    d.index[0] = i;
    d.coef[0] = 1;
    for (int j = i + 1; j < n; ++j) {
      LinearForm f;
      f.size = 3;
      const double h = 0.5 / p(i, j);
      f.index[0] = i, f.coef[0] = p(i, i) * h;
      f.index[1] = j, f.coef[1] = p(j, j) * h;
      f.index[2] = rho, f.coef[2] = -(c(i, j) / kappa) * h;
      t[i * n + j] = t[j * n + i] = f;
    }
  }
  auto T = [&](int a, int b) -> const LinearForm& { return t[a * n + b]; };

  // --- Relinearised constraints, grouped by the points they involve.
  const LambdaIndex lambda(m);
  RelinearisedSystem system;
  system.unknowns = lambda.count() - 1;
  const size_t pairs = static_cast<size_t>(n) * (n - 1) / 2, triples = pairs * (n - 2) / 3,
               quadruples = triples * (n - 3) / 4;
  system.pairs.Reserve(pairs, 1);
  system.triples.Reserve(triples, 3);
  system.quadruples.Reserve(quadruples, 2);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      // t_ii t_jj = t_ij t_ij
      GroupBuilder<3>({i, j, rho}, lambda, &system.pairs)
          .AddRow(T(i, i), T(j, j), T(i, j), T(i, j));
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      for (int k = j + 1; k < n; ++k) {
        // t_aa t_bc = t_ab t_ac for each choice of a in {i, j, k}
        GroupBuilder<4> group({i, j, k, rho}, lambda, &system.triples);
        group.AddRow(T(i, i), T(j, k), T(i, j), T(i, k));
        group.AddRow(T(j, j), T(i, k), T(j, i), T(j, k));
        group.AddRow(T(k, k), T(i, j), T(k, i), T(k, j));
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      for (int k = j + 1; k < n; ++k) {
        for (int l = k + 1; l < n; ++l) {
          // t_ij t_kl = t_ik t_jl = t_il t_jk
          GroupBuilder<5> group({i, j, k, l, rho}, lambda, &system.quadruples);
          group.AddRow(T(i, j), T(k, l), T(i, k), T(j, l));
          group.AddRow(T(i, j), T(k, l), T(i, l), T(j, k));
        }
      }
    }
  }

  // --- Solve the relinearised system with lambda_rho,rho = 1.
  const int unknowns = system.unknowns;
  RelinearisedSolution sol;
  std::string why;
  if (!SolveRelinearised(system, options, &sol, &why)) return Fail(PoseStatus::kDegenerate, why);
  const Eigen::VectorXd& x = sol.x;

  // --- s from lambda: best rank-one fit of the symmetric matrix [lambda_kl], scaled to s_rho = 1.
  Eigen::MatrixXd big_lambda(m, m);
  for (int k = 0; k < m; ++k) {
    for (int l = k; l < m; ++l) {
      const int idx = lambda(k, l);
      big_lambda(k, l) = big_lambda(l, k) = idx == unknowns ? 1.0 : x(idx);
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(big_lambda);
  const Eigen::VectorXd& ev = eig.eigenvalues();  // ascending
  const int top = std::abs(ev(0)) > std::abs(ev(m - 1)) ? 0 : m - 1;
  const Eigen::VectorXd v = eig.eigenvectors().col(top);
  if (!(ev(top) > 0) || !(std::abs(v(rho)) > 1e-12)) {
    return Fail(PoseStatus::kNoSolution,
                "the relinearised solution has no admissible rank-one factor (rho = 0)");
  }
  // s = sqrt(ev) v; t_ii / rho = s_i / s_rho = v_i / v_rho (the eigenvalue cancels).

  PoseEstimate est;
  est.points_in_cam.resize(n);
  for (int i = 0; i < n; ++i) {
    const double tii = kappa * v(i) / v(rho);
    if (!(tii > 0)) {
      return Fail(PoseStatus::kNoSolution,
                  "point " + std::to_string(i) +
                      " has a negative squared depth (t_ii = " + std::to_string(tii) + ")");
    }
    est.points_in_cam[i] = std::sqrt(tii) * rays[i];
  }
  if (!AbsoluteOrientation(est.points_in_cam, points_in_object, &est.cam_from_object)) {
    return Fail(PoseStatus::kDegenerate, "absolute orientation failed on the recovered points");
  }
  double fit2 = 0;
  for (int i = 0; i < n; ++i)
    fit2 += (est.cam_from_object * points_in_object[i] - est.points_in_cam[i]).squaredNorm();
  const double fit = std::sqrt(fit2 / n / rms_extent2);
  if (!(fit <= options.max_relative_fit_error)) {
    std::ostringstream s;
    s << "recovered points are not a rigid copy of the object (rms misfit " << fit
      << " of the object's rms size): inconsistent correspondences";
    return Fail(PoseStatus::kNoSolution, s.str());
  }
  est.status = PoseStatus::kOk;
  est.residual = sol.residual_rms;
  return est;
}

}  // namespace tp::station
