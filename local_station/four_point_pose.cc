#include "local_station/four_point_pose.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace tp::station {
namespace {

bool AllFinite(const std::array<Eigen::Vector2d, 4>& c) {
  for (const auto& p : c)
    if (!p.allFinite()) return false;
  return true;
}

RectanglePose Fail(PoseStatus status, const std::string& reason) {
  RectanglePose r;
  r.pose.status = status;
  r.pose.reason = reason;
  return r;
}

// From the four corners in the camera frame (any common scale, positive depths) to the pose.
RectanglePose FinishRectangle(std::array<Eigen::Vector3d, 4> P, const FourPointOptions& options) {
  for (const auto& p : P)
    if (!(p.z() > 0) || !p.allFinite())
      return Fail(PoseStatus::kNoSolution, "a corner lies behind the camera");
  const Eigen::Vector3d s01 = P[1] - P[0], s12 = P[2] - P[1], s23 = P[3] - P[2], s30 = P[0] - P[3];
  double a = 0.5 * (s01.norm() + s23.norm()), b = 0.5 * (s12.norm() + s30.norm());
  if (!(a > 0) || !(b > 0)) return Fail(PoseStatus::kDegenerate, "coincident corners");
  // Corner angles.
  double worst = 0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d e1 = P[(i + 3) % 4] - P[i], e2 = P[(i + 1) % 4] - P[i];
    const double c = e1.dot(e2) / (e1.norm() * e2.norm());
    worst = std::max(worst, std::fabs(std::acos(std::clamp(c, -1.0, 1.0)) - M_PI / 2));
  }
  // Scale: least squares fit of the known side lengths, else |P_0| = 1 (t_0 = 1 on a unit ray).
  double k = 1.0 / P[0].norm();
  const double L01 = options.side_01_m, L12 = options.side_12_m;
  if (L01 > 0 && L12 > 0)
    k = (L01 * a + L12 * b) / (a * a + b * b);
  else if (L01 > 0)
    k = L01 / a;
  else if (L12 > 0)
    k = L12 / b;
  for (auto& p : P) p *= k;
  a *= k;
  b *= k;
  // Axes: the parallelogram's mean side directions, made orthonormal symmetrically about their
  // bisector.
  const Eigen::Vector3d xd = ((P[1] - P[0]) + (P[2] - P[3])).normalized();
  const Eigen::Vector3d yd = ((P[2] - P[1]) + (P[3] - P[0])).normalized();
  const Eigen::Vector3d u = (xd + yd).normalized(), w = (xd - yd).normalized();
  const Eigen::Vector3d x = (u + w).normalized(), y = (u - w).normalized();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
  RectanglePose r;
  r.pose.status = PoseStatus::kOk;
  r.pose.cam_from_object = Rigid3d(R, 0.25 * (P[0] + P[1] + P[2] + P[3]));
  r.pose.points_in_cam.assign(P.begin(), P.end());
  r.side_01 = a;
  r.side_12 = b;
  r.max_corner_angle_error_rad = worst;
  r.pose.residual = worst;
  if (worst > options.max_corner_angle_error_rad) {
    r.pose.status = PoseStatus::kNotARectangle;
    r.pose.reason = "a corner of the recovered quadrilateral is " +
                    std::to_string(worst * 180 / M_PI) + " deg from a right angle";
  }
  return r;
}

std::array<Eigen::Vector3d, 4> UnitRays(const std::array<Eigen::Vector2d, 4>& c) {
  std::array<Eigen::Vector3d, 4> v;
  for (int i = 0; i < 4; ++i) v[i] = Eigen::Vector3d(c[i].x(), c[i].y(), 1.0).normalized();
  return v;
}

// Rejects three collinear image points (no plane can be recovered).
bool HasCollinearTriple(const std::array<Eigen::Vector3d, 4>& v) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d& a = v[i];
    const Eigen::Vector3d& b = v[(i + 1) % 4];
    const Eigen::Vector3d& c = v[(i + 2) % 4];
    if (std::fabs(a.cross(b).dot(c)) < 1e-12) return true;
  }
  return false;
}

// ---- Polynomials in t1 for the paper's elimination (coefficient k multiplies t1^k). ----
struct Poly {
  std::array<double, 6> c{};
  int degree = -1;  // -1 = zero polynomial

  static Poly Constant(double a) {
    Poly p;
    p.c[0] = a;
    p.degree = 0;
    p.Trim(0);
    return p;
  }
  static Poly Linear(double a0, double a1) {
    Poly p;
    p.c[0] = a0;
    p.c[1] = a1;
    p.degree = 1;
    p.Trim(0);
    return p;
  }
  double Norm() const {
    double n = 0;
    for (int k = 0; k <= degree; ++k) n = std::max(n, std::fabs(c[k]));
    return n;
  }
  // Drops leading coefficients that are zero relative to `scale` (the paper's degenerate case).
  void Trim(double rel) {
    const double thresh = rel * Norm();
    while (degree >= 0 && std::fabs(c[degree]) <= thresh) c[degree--] = 0;
  }
  double operator()(double t) const {
    double s = 0;
    for (int k = degree; k >= 0; --k) s = s * t + c[k];
    return s;
  }
};

Poly operator*(const Poly& a, const Poly& b) {
  Poly r;
  if (a.degree < 0 || b.degree < 0) return r;
  r.degree = a.degree + b.degree;
  for (int i = 0; i <= a.degree; ++i)
    for (int j = 0; j <= b.degree; ++j) r.c[i + j] += a.c[i] * b.c[j];
  return r;
}
Poly operator*(double s, const Poly& a) {
  Poly r = a;
  for (int k = 0; k <= r.degree; ++k) r.c[k] *= s;
  return r;
}
Poly operator+(const Poly& a, const Poly& b) {
  Poly r;
  r.degree = std::max(a.degree, b.degree);
  for (int k = 0; k <= r.degree; ++k)
    r.c[k] = (k <= a.degree ? a.c[k] : 0) + (k <= b.degree ? b.c[k] : 0);
  return r;
}
Poly operator-(const Poly& a, const Poly& b) { return a + (-1.0) * b; }

// Remainder of a divided by b (deg b >= 0).
Poly Remainder(Poly a, const Poly& b) {
  while (a.degree >= b.degree && a.degree >= 0) {
    const double f = a.c[a.degree] / b.c[b.degree];
    const int shift = a.degree - b.degree;
    for (int k = 0; k <= b.degree; ++k) a.c[k + shift] -= f * b.c[k];
    a.c[a.degree] = 0;
    --a.degree;
    a.Trim(1e-13);
  }
  return a;
}

}  // namespace

std::array<Eigen::Vector3d, 4> RectangleCorners(double side_01, double side_12) {
  const double a = side_01 / 2, b = side_12 / 2;
  return {Eigen::Vector3d(-a, -b, 0), Eigen::Vector3d(a, -b, 0), Eigen::Vector3d(a, b, 0),
          Eigen::Vector3d(-a, b, 0)};
}

void FourPointOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(side_01_m) && side_01_m >= 0,
                  "FourPointOptions.side_01_m = " << side_01_m << ": must be >= 0 (0 = unknown)");
  TP_THROW_UNLESS(std::isfinite(side_12_m) && side_12_m >= 0,
                  "FourPointOptions.side_12_m = " << side_12_m << ": must be >= 0 (0 = unknown)");
  TP_THROW_UNLESS(std::isfinite(max_corner_angle_error_rad) && max_corner_angle_error_rad >= 0,
                  "FourPointOptions.max_corner_angle_error_rad = " << max_corner_angle_error_rad
                                                                   << ": must be >= 0");
}

RectanglePose SolveRectangleLinear(const std::array<Eigen::Vector2d, 4>& corners,
                                   const FourPointOptions& options) {
  options.Check();
  if (!AllFinite(corners))
    return Fail(PoseStatus::kInvalidInput, "a corner coordinate is NaN or infinite");
  const std::array<Eigen::Vector3d, 4> v = UnitRays(corners);
  if (HasCollinearTriple(v))
    return Fail(PoseStatus::kDegenerate, "three corners are collinear in the image");
  // t0 v0 - t1 v1 + t2 v2 - t3 v3 = 0 with t0 = 1:  [v1 -v2 v3] (t1 t2 t3)^T = v0.
  Eigen::Matrix3d A;
  A.col(0) = v[1];
  A.col(1) = -v[2];
  A.col(2) = v[3];
  const Eigen::Vector3d t = A.partialPivLu().solve(v[0]);
  if (!t.allFinite() || t.minCoeff() <= 0)
    return Fail(PoseStatus::kNoSolution,
                "no parallelogram with all corners in front of the camera");
  return FinishRectangle({v[0], t[0] * v[1], t[1] * v[2], t[2] * v[3]}, options);
}

RectanglePose SolveRectanglePaper(const std::array<Eigen::Vector2d, 4>& corners,
                                  const FourPointOptions& options) {
  options.Check();
  if (!AllFinite(corners))
    return Fail(PoseStatus::kInvalidInput, "a corner coordinate is NaN or infinite");
  const std::array<Eigen::Vector3d, 4> v = UnitRays(corners);
  if (HasCollinearTriple(v))
    return Fail(PoseStatus::kDegenerate, "three corners are collinear in the image");
  double p[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) p[i][j] = v[i].dot(v[j]);
  // Corner 1: t2 = t1 (t1 p11 - p01) / (t1 p12 - p02) = t1 n2 / D2.
  const Poly t1 = Poly::Linear(0, 1);
  const Poly n2 = Poly::Linear(-p[0][1], p[1][1]);
  const Poly D2 = Poly::Linear(-p[0][2], p[1][2]);
  // Corner 0: t3 = (p00 - t1 p01) / (p03 - t1 p13) = N3 / D3.
  const Poly N3 = Poly::Linear(p[0][0], -p[0][1]);
  const Poly D3 = Poly::Linear(p[0][3], -p[1][3]);
  const Poly N2 = t1 * n2;
  // Corner 2: t2 t3 p23 - t2^2 p22 - t1 t3 p13 + t1 t2 p12 = 0, times D2^2 D3 / t1.
  Poly Q2 = p[2][3] * (n2 * N3 * D2) - p[2][2] * (t1 * n2 * n2 * D3) - p[1][3] * (N3 * D2 * D2) +
            p[1][2] * (t1 * n2 * D2 * D3);
  // Corner 3: t3 p30 - t3^2 p33 - t2 p20 + t2 t3 p23 = 0, times D3^2 D2.
  Poly Q3 = p[0][3] * (N3 * D3 * D2) - p[3][3] * (N3 * N3 * D2) - p[0][2] * (N2 * D3 * D3) +
            p[2][3] * (N2 * N3 * D3);
  Q2.Trim(1e-13);
  Q3.Trim(1e-13);
  // Reduce the pair to a linear polynomial H by successive differences (Euclid's remainders).
  Poly a = Q2.degree >= Q3.degree ? Q2 : Q3, b = Q2.degree >= Q3.degree ? Q3 : Q2;
  while (b.degree > 1) {
    Poly r = Remainder(a, b);
    a = b;
    b = r;
  }
  if (b.degree < 1)
    return Fail(PoseStatus::kDegenerate, "the corner equations have no common root");
  double r1 = -b.c[0] / b.c[1];
  // The remainder sequence and the expanded quartics lose digits: the rays to a small target are
  // nearly parallel, so the p_ij are all close to 1 and the coefficients cancel. Polish the root by
  // Gauss-Newton on the corner-2 and corner-3 right-angle conditions evaluated in vector form (no
  // expansion), which keeps the common root on exact data and gives the least-squares common root
  // when noise makes them disagree.
  auto corner_residuals = [&](double x) {
    const double x2 = x * n2(x) / D2(x), x3 = N3(x) / D3(x);
    const Eigen::Vector3d& w0 = v[0];
    const Eigen::Vector3d w1 = x * v[1], w2 = x2 * v[2], w3 = x3 * v[3];
    return Eigen::Vector2d((w2 - w1).dot(w3 - w2), (w3 - w2).dot(w0 - w3));
  };
  for (int it = 0; it < 10; ++it) {
    const double h = 1e-7 * std::max(1.0, std::fabs(r1));
    const Eigen::Vector2d f = corner_residuals(r1);
    const Eigen::Vector2d g = (corner_residuals(r1 + h) - corner_residuals(r1 - h)) / (2 * h);
    const double den = g.squaredNorm();
    if (!(den > 0) || !f.allFinite()) break;
    const double step = f.dot(g) / den;
    r1 -= step;
    if (std::fabs(step) <= 1e-15 * std::fabs(r1)) break;
  }
  const double d2 = D2(r1), d3 = D3(r1);
  if (std::fabs(d2) < 1e-15 || std::fabs(d3) < 1e-15)
    return Fail(PoseStatus::kDegenerate, "a corner equation has a vanishing denominator");
  const double r2 = r1 * n2(r1) / d2, r3 = N3(r1) / d3;
  if (!(r1 > 0 && r2 > 0 && r3 > 0))
    return Fail(PoseStatus::kNoSolution, "no rectangle with all corners in front of the camera");
  return FinishRectangle({v[0], r1 * v[1], r2 * v[2], r3 * v[3]}, options);
}

}  // namespace tp::station
