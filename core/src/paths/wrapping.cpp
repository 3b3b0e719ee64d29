#include <somato/core/paths/wrapping.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace somato {
namespace wrapping_detail {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;
using Mat32 = Eigen::Matrix<double, 3, 2>;
constexpr double kPi = 3.14159265358979323846;

double positiveAngle(double a) {
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : a;
}

/// OpenSim's DSIGN: -1 for negative values, +1 otherwise.
int sideOf(double v) { return v < 0 ? -1 : 1; }

/// The path from p round a circle of radius r at the origin to q (2D, both outside) turning
/// counter-clockwise (dir = +1) or clockwise (-1): tangent point angles a1, a2 (rad), the arc
/// angle theta in [0, 2 pi) and the straight lengths tp, tq (m).
struct CircleArc {
  double a1 = 0, a2 = 0, theta = 0, tp = 0, tq = 0;
  int dir = 1;
  double midAngle() const { return a1 + dir * 0.5 * theta; }
};

CircleArc circleArc(const Vec2& p, const Vec2& q, double r, int dir) {
  const double dp = p.norm(), dq = q.norm();
  const double bp = std::acos(std::min(1.0, r / dp)), bq = std::acos(std::min(1.0, r / dq));
  const double fp = std::atan2(p.y(), p.x()), fq = std::atan2(q.y(), q.x());
  CircleArc c;
  c.dir = dir;
  c.tp = std::sqrt(std::max(0.0, dp * dp - r * r));
  c.tq = std::sqrt(std::max(0.0, dq * dq - r * r));
  if (dir > 0) {
    c.a1 = fp + bp;
    c.a2 = fq - bq;
    c.theta = positiveAngle(c.a2 - c.a1);
  } else {
    c.a1 = fp - bp;
    c.a2 = fq + bq;
    c.theta = positiveAngle(c.a1 - c.a2);
  }
  return c;
}

/// Line parameter of the point of p + t (q - p) closest to the origin (unclamped).
template <class V>
double closestParameter(const V& p, const V& q) {
  const V d = q - p;
  const double dd = d.squaredNorm();
  return dd > 0 ? -p.dot(d) / dd : 0.0;
}

/// True if the segment from p to q passes closer than r to the origin.
template <class V>
bool segmentHitsBall(const V& p, const V& q, double r) {
  const double t = std::clamp(closestParameter(p, q), 0.0, 1.0);
  return (p + t * (q - p)).norm() < r;
}

/// Of the two directions round a circle, the one whose arc midpoint lies on the quadrant's
/// side (mid_component(arc): the midpoint's coordinate along the quadrant axis); otherwise,
/// or without a quadrant, the shorter.
template <class MidComponent>
const CircleArc& pickArc(const CircleArc& a, const CircleArc& b, const WrapShape& s,
                         MidComponent mid_component) {
  if (s.quadrant_axis >= 0) {
    const bool ok_a = sideOf(mid_component(a)) == s.quadrant_sign;
    const bool ok_b = sideOf(mid_component(b)) == s.quadrant_sign;
    if (ok_a != ok_b) return ok_a ? a : b;
  }
  return a.theta <= b.theta ? a : b;
}

/// The sphere's great-circle plane through the centre, p and q: orthonormal e1 (towards p)
/// and e2 (q's side); a fixed perpendicular when the three are collinear.
void greatCirclePlane(const Vec3& p, const Vec3& q, Vec3& e1, Vec3& e2) {
  e1 = p.normalized();
  Vec3 w = q - q.dot(e1) * e1;
  if (w.norm() <= 1e-12 * q.norm()) {
    int k = 0;
    e1.cwiseAbs().minCoeff(&k);
    w = Vec3::Unit(k) - e1[k] * e1;
  }
  e2 = w.normalized();
}

/// Great-circle wrap of a sphere of radius r at the origin (p, q outside, the segment
/// intersecting): tangent points and arc length.
WrapSegment sphereArc(const WrapShape& s, double r, const Vec3& p, const Vec3& q, Vec3* e1_out,
                      Vec3* e2_out, CircleArc* arc_out) {
  Vec3 e1, e2;
  greatCirclePlane(p, q, e1, e2);
  const Vec2 p2(p.norm(), 0.0), q2(q.dot(e1), q.dot(e2));
  const CircleArc ccw = circleArc(p2, q2, r, +1), cw = circleArc(p2, q2, r, -1);
  const int a = std::max(0, s.quadrant_axis);
  const CircleArc& c = pickArc(ccw, cw, s, [&](const CircleArc& x) {
    return std::cos(x.midAngle()) * e1[a] + std::sin(x.midAngle()) * e2[a];
  });
  WrapSegment out;
  out.status = WrapStatus::Intersecting;
  out.t1_S_m = r * (std::cos(c.a1) * e1 + std::sin(c.a1) * e2);
  out.t2_S_m = r * (std::cos(c.a2) * e1 + std::sin(c.a2) * e2);
  out.surface_length_m = r * c.theta;
  out.dl_dp_S = (p - out.t1_S_m).normalized();
  out.dl_dq_S = (q - out.t2_S_m).normalized();
  if (e1_out) *e1_out = e1;
  if (e2_out) *e2_out = e2;
  if (arc_out) *arc_out = c;
  return out;
}

WrapSegment wrapSphere(const WrapShape& s, const Vec3& p, const Vec3& q) {
  const double r = s.dimensions_m.x();
  if (p.norm() <= r || q.norm() <= r || !segmentHitsBall(p, q, r)) return {};
  return sphereArc(s, r, p, q, nullptr, nullptr, nullptr);
}

WrapSegment wrapCylinder(const WrapShape& s, const Vec3& p, const Vec3& q) {
  const double r = s.dimensions_m.x();
  const Vec2 p2 = p.head<2>(), q2 = q.head<2>();
  if (p2.norm() <= r || q2.norm() <= r) return {};
  const bool hits = segmentHitsBall(p2, q2, r);
  WrapStatus status = WrapStatus::Intersecting;
  const int a = s.quadrant_axis;
  if (a < 0) {
    if (!hits) return {};
  } else {
    const bool p_ok = sideOf(p[a]) == s.quadrant_sign, q_ok = sideOf(q[a]) == s.quadrant_sign;
    if (p_ok || q_ok) {
      if (!hits) {
        const Vec2 c = p2 + closestParameter(p2, q2) * (q2 - p2);
        if (sideOf(p[a]) == sideOf(q[a]) || sideOf(c[a]) == s.quadrant_sign) return {};
        status = WrapStatus::Forced;
      }
    } else {
      status = hits ? WrapStatus::Intersecting : WrapStatus::Forced;
    }
  }
  const CircleArc ccw = circleArc(p2, q2, r, +1), cw = circleArc(p2, q2, r, -1);
  const CircleArc& c = pickArc(ccw, cw, s, [&](const CircleArc& x) {
    return a == 0 ? std::cos(x.midAngle()) : std::sin(x.midAngle());
  });
  // Unrolled, the path is a straight line rising q_z - p_z over H = tp + r theta + tq.
  const double arc = r * c.theta, H = c.tp + arc + c.tq, dz = q.z() - p.z();
  WrapSegment out;
  out.status = status;
  out.t1_S_m = Vec3(r * std::cos(c.a1), r * std::sin(c.a1), p.z() + dz * c.tp / H);
  out.t2_S_m = Vec3(r * std::cos(c.a2), r * std::sin(c.a2), p.z() + dz * (c.tp + arc) / H);
  out.surface_length_m = arc * std::sqrt(1 + (dz / H) * (dz / H));
  out.dl_dp_S = (p - out.t1_S_m).normalized();
  out.dl_dq_S = (q - out.t2_S_m).normalized();
  return out;
}

/// Scratch of the ellipsoid's geodesic (per thread; grows once).
struct GeodesicScratch {
  std::vector<Vec3> x, x_new, g, w, n;
  std::vector<Mat32> T;
  std::vector<Mat2> A, B, Dp;
  std::vector<Eigen::Matrix<double, 2, 2>> rhs;  // columns: -r and w~
  std::vector<Vec2> step;
  void resize(int n_nodes) {
    const size_t m = static_cast<size_t>(n_nodes);
    for (auto* v : {&x, &x_new, &g, &w, &n}) v->resize(m);
    T.resize(m);
    A.resize(m);
    B.resize(m);
    Dp.resize(m);
    rhs.resize(m);
    step.resize(m);
  }
};

/// F = |x_0 - p| + |q - x_{N-1}| + sqrt((N-1) sum |x_{j+1} - x_j|^2): the length of the
/// discretised path when its chords are equal (the minimiser makes them so).
double pathObjective(const std::vector<Vec3>& x, int n, const Vec3& p, const Vec3& q,
                     double* G_out) {
  double E = 0;
  for (int j = 0; j + 1 < n; ++j) E += (x[j + 1] - x[j]).squaredNorm();
  const double G = std::sqrt((n - 1) * E);
  if (G_out) *G_out = G;
  return (x[0] - p).norm() + (q - x[n - 1]).norm() + G;
}

/// Solves the block-tridiagonal system (2x2 blocks: diagonal A, upper B_j = M(j, j+1),
/// lower B_j^T) plus lambda I for the two columns of rhs, in place. False if not positive
/// definite.
bool solveBlockTridiagonal(GeodesicScratch& s, int n, double lambda) {
  for (int j = 0; j < n; ++j) {
    Mat2 D = s.A[j] + lambda * Mat2::Identity();
    if (j > 0) {
      const Mat2 L = s.B[j - 1].transpose() * s.Dp[j - 1].inverse();
      D -= L * s.B[j - 1];
      s.rhs[j] -= L * s.rhs[j - 1];
    }
    if (!(D(0, 0) > 0) || !(D.determinant() > 0)) return false;
    s.Dp[j] = D;
  }
  s.rhs[n - 1] = s.Dp[n - 1].inverse() * s.rhs[n - 1];
  for (int j = n - 2; j >= 0; --j)
    s.rhs[j] = s.Dp[j].inverse() * (s.rhs[j] - s.B[j] * s.rhs[j + 1]);
  return true;
}

/// An end node's constraint: on the ellipsoid and on the polar plane k . x = 1 of its wire
/// point E (k = D E), i.e. on the curve where the tangent cone from E touches the ellipsoid,
/// so the straight part from E is tangent. c0 = E / (E^T D E) is that section's centre.
struct EndConic {
  Vec3 k, c0;
};

/// The node's tangent step direction(s) in T (an end node: along its conic, second column 0).
void tangentBasis(const Vec3& x, const Vec3& d2, const EndConic* end, Mat32& T, Vec3& n) {
  n = d2.cwiseProduct(x).normalized();
  if (end) {
    T.col(0) = n.cross(end->k).normalized();
    T.col(1).setZero();
    return;
  }
  int k = 0;
  n.cwiseAbs().minCoeff(&k);
  const Vec3 t1 = n.cross(Vec3::Unit(k)).normalized();
  T.col(0) = t1;
  T.col(1) = n.cross(t1);
}

/// The retraction onto the node's constraint: radial onto the ellipsoid, or, for an end node,
/// radial about c0 within its plane onto the conic.
Vec3 retract(const Vec3& y, const Vec3& d2, const EndConic* end) {
  if (!end) return y / std::sqrt(y.dot(d2.cwiseProduct(y)));
  const Vec3 v = y - end->c0;
  const double v0 = 1 - end->c0.dot(d2.cwiseProduct(end->c0));
  return end->c0 + std::sqrt(v0 / v.dot(d2.cwiseProduct(v))) * v;
}

/// Minimises pathObjective over the nodes (interior nodes on the ellipsoid x^T D x = 1,
/// d2 = diag D; end nodes on their conics) by Newton's method on the constraint manifold:
/// tangent steps, the retractions' second-order terms in the Hessian (radial:
/// x + T delta - 1/2 (delta^T T^T D T delta) x; conic: x + t delta - 1/2 delta^2 (t^T D t /
/// v0) (x - c0)), Sherman-Morrison for sqrt's rank-one term, Levenberg damping.
void minimiseGeodesic(GeodesicScratch& s, int n, const Vec3& d2, const Vec3& p, const Vec3& q,
                      const EndConic ends[2]) {
  const double m = n - 1;
  double G = 0;
  double F = pathObjective(s.x, n, p, q, &G);
  double lambda = 0;
  auto endOf = [&](int j) -> const EndConic* {
    return j == 0 ? &ends[0] : j == n - 1 ? &ends[1] : nullptr;
  };
  for (int iter = 0; iter < 100 && G > 0; ++iter) {
    const double c = m / (2 * G);
    const Vec3 ua = (s.x[0] - p).normalized(), ub = (q - s.x[n - 1]).normalized();
    const double la = (s.x[0] - p).norm(), lb = (q - s.x[n - 1]).norm();
    double max_r = 0;
    for (int j = 0; j < n; ++j) {
      const EndConic* end = endOf(j);
      Vec3 dE = Vec3::Zero();
      if (j > 0) dE += 2 * (s.x[j] - s.x[j - 1]);
      if (j + 1 < n) dE -= 2 * (s.x[j + 1] - s.x[j]);
      s.w[j] = c * dE;
      s.g[j] = s.w[j];
      if (j == 0) s.g[j] += ua;
      if (j == n - 1) s.g[j] -= ub;
      tangentBasis(s.x[j], d2, end, s.T[j], s.n[j]);
      Mat3 H = Mat3::Identity() * (2 * c * ((j > 0) + (j + 1 < n)));
      if (j == 0) H += (Mat3::Identity() - ua * ua.transpose()) / la;
      if (j == n - 1) H += (Mat3::Identity() - ub * ub.transpose()) / lb;
      const Mat2 TDT = s.T[j].transpose() * d2.asDiagonal() * s.T[j];
      s.A[j] = s.T[j].transpose() * H * s.T[j];
      if (end) {
        const Vec3 v = s.x[j] - end->c0;
        s.A[j](0, 0) -= s.g[j].dot(v) * TDT(0, 0) / v.dot(d2.cwiseProduct(v));
        s.A[j](1, 1) = 1;  // the unused second direction
      } else {
        s.A[j] -= s.g[j].dot(s.x[j]) * TDT;
      }
      if (j > 0) s.B[j - 1] = -2 * c * s.T[j - 1].transpose() * s.T[j];
      const Vec2 r = s.T[j].transpose() * s.g[j];
      max_r = std::max(max_r, r.cwiseAbs().maxCoeff());
    }
    if (max_r < 1e-15) return;
    bool accepted = false;
    for (int attempt = 0; attempt < 40 && !accepted; ++attempt) {
      for (int j = 0; j < n; ++j) {
        s.rhs[j].col(0) = -(s.T[j].transpose() * s.g[j]);
        s.rhs[j].col(1) = s.T[j].transpose() * s.w[j];
      }
      if (!solveBlockTridiagonal(s, n, lambda)) {
        lambda = std::max(1e-6 * c, 10 * lambda);
        continue;
      }
      // Sherman-Morrison for the rank-one term -(1/G) w~ w~^T of sqrt's Hessian.
      double wy = 0, wz = 0;
      for (int j = 0; j < n; ++j) {
        const Vec2 wt = s.T[j].transpose() * s.w[j];
        wy += wt.dot(s.rhs[j].col(0));
        wz += wt.dot(s.rhs[j].col(1));
      }
      const double den = G - wz;
      if (!(den > 1e-12 * G)) {  // not positive definite with it: damp more
        lambda = std::max(1e-6 * c, 10 * lambda);
        continue;
      }
      double max_step = 0;
      for (int j = 0; j < n; ++j) {
        s.step[j] = s.rhs[j].col(0) + (wy / den) * s.rhs[j].col(1);
        s.x_new[j] = retract(s.x[j] + s.T[j] * s.step[j], d2, endOf(j));
        max_step = std::max(max_step, s.step[j].cwiseAbs().maxCoeff());
      }
      double G_new = 0;
      const double F_new = pathObjective(s.x_new, n, p, q, &G_new);
      if (F_new <= F) {
        std::swap(s.x, s.x_new);
        F = F_new;
        G = G_new;
        lambda *= 0.1;
        if (lambda < 1e-12 * c) lambda = 0;
        accepted = true;
        if (max_step < 1e-15 * std::sqrt(1 / d2.minCoeff())) return;
      } else {
        lambda = std::max(1e-6 * c, 10 * lambda);
      }
    }
    if (!accepted) return;
  }
}

/// dF*/dE for the end node j (E = its wire point): dF/dE minus the plane constraint's
/// multiplier times d(k . x - 1)/dE = D x (envelope theorem with the constraint).
Vec3 endGradient(const GeodesicScratch& s, int j, const Vec3& d2, const EndConic& end,
                 const Vec3& dF_dE) {
  const Vec3 n = d2.cwiseProduct(s.x[j]).normalized();
  const Vec3 t = n.cross(end.k).normalized();
  const Vec3 e = n.cross(t);  // on the surface, across the conic
  const double mu = s.g[j].dot(e) / end.k.dot(e);
  return dF_dE - mu * d2.cwiseProduct(s.x[j]);
}

WrapSegment ellipsoidGeodesic(const WrapShape& s, const Vec3& p, const Vec3& q, int nodes) {
  const Vec3& ax = s.dimensions_m;
  const Vec3 ph = p.cwiseQuotient(ax), qh = q.cwiseQuotient(ax);
  if (ph.norm() <= 1 || qh.norm() <= 1 || !segmentHitsBall(ph, qh, 1.0)) return {};
  // Start: the great-circle wrap of the unit sphere the ellipsoid maps to (x / ax), mapped
  // back (its tangent points are the ellipsoid's: the map keeps tangency and signs).
  Vec3 e1, e2;
  CircleArc arc;
  WrapSegment out = sphereArc(s, 1.0, ph, qh, &e1, &e2, &arc);
  out.t1_S_m = out.t1_S_m.cwiseProduct(ax);
  out.t2_S_m = out.t2_S_m.cwiseProduct(ax);
  if (arc.theta < 1e-7) {
    out.surface_length_m = (out.t2_S_m - out.t1_S_m).norm();
    return out;
  }
  thread_local GeodesicScratch scratch;
  GeodesicScratch& g = scratch;
  g.resize(nodes);
  for (int j = 0; j < nodes; ++j) {
    const double a = arc.a1 + arc.dir * arc.theta * j / (nodes - 1);
    g.x[j] = (std::cos(a) * e1 + std::sin(a) * e2).cwiseProduct(ax);
  }
  const Vec3 d2 = ax.cwiseProduct(ax).cwiseInverse();
  const EndConic ends[2] = {{d2.cwiseProduct(p), p / p.dot(d2.cwiseProduct(p))},
                            {d2.cwiseProduct(q), q / q.dot(d2.cwiseProduct(q))}};
  minimiseGeodesic(g, nodes, d2, p, q, ends);
  double G = 0;
  pathObjective(g.x, nodes, p, q, &G);
  out.t1_S_m = g.x[0];
  out.t2_S_m = g.x[nodes - 1];
  out.surface_length_m = G;
  // The gradient of the minimised length by p and q, with the nodes' final gradients.
  const int n = nodes;
  const double c = (n - 1) / (2 * G);
  const Vec3 ua = (g.x[0] - p).normalized(), ub = (q - g.x[n - 1]).normalized();
  g.g[0] = ua - 2 * c * (g.x[1] - g.x[0]);
  g.g[n - 1] = 2 * c * (g.x[n - 1] - g.x[n - 2]) - ub;
  out.dl_dp_S = endGradient(g, 0, d2, ends[0], -ua);
  out.dl_dq_S = endGradient(g, n - 1, d2, ends[1], ub);
  out.anchored_at_ends = true;
  return out;
}

}  // namespace wrapping_detail

bool parseWrapQuadrant(const std::string& text, int& axis, int& sign) {
  if (text == "all") {
    axis = -1;
    sign = 0;
    return true;
  }
  std::string t = text;
  sign = 1;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    sign = t[0] == '-' ? -1 : 1;
    t = t.substr(1);
  }
  if (t.size() != 1 || t[0] < 'x' || t[0] > 'z') return false;
  axis = t[0] - 'x';
  return true;
}

WrapSegment wrapEllipsoid(const WrapShape& shape, const Vec3& p_S_m, const Vec3& q_S_m, int nodes) {
  if (nodes < 3) throw std::invalid_argument("wrapEllipsoid: at least 3 geodesic nodes");
  return wrapping_detail::ellipsoidGeodesic(shape, p_S_m, q_S_m, nodes);
}

WrapSegment wrapSegment(const WrapShape& shape, const Vec3& p_S_m, const Vec3& q_S_m) {
  using namespace wrapping_detail;
  switch (shape.shape) {
    case WrapSurface::Shape::Sphere:
      return wrapSphere(shape, p_S_m, q_S_m);
    case WrapSurface::Shape::Cylinder:
      return wrapCylinder(shape, p_S_m, q_S_m);
    case WrapSurface::Shape::Ellipsoid:
      return ellipsoidGeodesic(shape, p_S_m, q_S_m, kEllipsoidGeodesicNodes);
    case WrapSurface::Shape::Torus:
      break;
  }
  throw std::invalid_argument("wrapSegment: torus wrapping is not supported");
}

}  // namespace somato
