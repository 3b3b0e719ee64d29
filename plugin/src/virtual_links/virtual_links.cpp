// Balance of the virtual links (see virtual_links.h and docs/inverse-dynamics.md).
#include <somato/core/math/so3.h>
#include <somato/plugin/system/convert.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace somato {
namespace {

// The core segment rule with the contact radius r = kContactRadius_m: a segment shorter than r
// (a link reaching one of its wire's other points, e.g. a junction pulled onto a via-point)
// has the length r/2 + |d|^2/(2r): C1, so Newton converges; longer segments have their exact
// length.
constexpr double kR = VirtualLinkBalance::kContactRadius_m;
// Per-iteration step limits per link (m, rad).
constexpr double kMaxStep_m = 0.05, kMaxStep_rad = 0.5;

SimTK::Rotation toRotation(const Mat3& R) {
  // The nearest rotation to R (Simbody's setRotationFromApproximateMat33).
  return SimTK::Rotation(SimTK::Mat33(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                      R(2, 1), R(2, 2)));
}

// Cyclic Jacobi eigen-decomposition of a small symmetric matrix, in place and without
// allocation: on return A is diagonal (the eigenvalues) and A_in = Q A Q^T.
void symmetricEigen(Eigen::MatrixXd& A, Eigen::MatrixXd& Q) {
  const int n = static_cast<int>(A.rows());
  Q.setIdentity();
  for (int sweep = 0; sweep < 60; ++sweep) {
    double off = 0, diag = 0;
    for (int p = 0; p < n; ++p) {
      diag += A(p, p) * A(p, p);
      for (int q = p + 1; q < n; ++q) off += A(p, q) * A(p, q);
    }
    if (!(off > 1e-32 * diag)) break;  // also stops on NaN
    for (int p = 0; p < n; ++p)
      for (int q = p + 1; q < n; ++q) {
        const double apq = A(p, q);
        if (apq == 0) continue;
        const double theta = (A(q, q) - A(p, p)) / (2 * apq);
        const double t =
            (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < n; ++k) {
          const double akp = A(k, p), akq = A(k, q);
          A(k, p) = c * akp - s * akq;
          A(k, q) = s * akp + c * akq;
        }
        for (int k = 0; k < n; ++k) {
          const double apk = A(p, k), aqk = A(q, k);
          A(p, k) = c * apk - s * aqk;
          A(q, k) = s * apk + c * aqk;
        }
        for (int k = 0; k < n; ++k) {
          const double vkp = Q(k, p), vkq = Q(k, q);
          Q(k, p) = c * vkp - s * vkq;
          Q(k, q) = s * vkp + c * vkq;
        }
        A(p, q) = A(q, p) = 0;
      }
  }
}

}  // namespace

VirtualLinkBalance::VirtualLinkBalance(const SomatoSystem& system, VirtualLinkOptions options)
    : system_(system),
      options_(std::move(options)),
      set_(system, system.model(), LinkPoseSource::State) {
  if (options_.max_iterations < 1)
    throw std::invalid_argument("virtual links: max_iterations must be >= 1");
  if (!(options_.tolerance_N >= 0))
    throw std::invalid_argument("virtual links: tolerance_N must be >= 0");
  if (!(options_.pretension_N >= 0) || !std::isfinite(options_.pretension_N))
    throw std::invalid_argument("virtual links: pretension_N must be finite and >= 0");
  if (!(options_.slack_blend_m > 0) || !std::isfinite(options_.slack_blend_m))
    throw std::invalid_argument("virtual links: slack_blend_m must be finite and > 0");
  if (!(options_.tone_fraction >= 0) || !std::isfinite(options_.tone_fraction))
    throw std::invalid_argument("virtual links: tone_fraction must be finite and >= 0");
  if (!(options_.anchor_stiffness_N_per_m >= 0) ||
      !std::isfinite(options_.anchor_stiffness_N_per_m))
    throw std::invalid_argument("virtual links: anchor_stiffness_N_per_m must be finite and >= 0");
  const Model& model = system.model();
  const int nv = count();
  for (int v = 0; v < nv; ++v) {
    vl_link_.push_back(set_.topologyLink(v));
    const FramePose& X0 = set_.link(v).default_pose;
    R_FM0_.push_back(rotationFromVector(X0.rotation_rad));
    p_FM0_.push_back(X0.position_m);
  }
  StateWireKinematics kin(system);
  const int nl = kin.paths().size();
  const int nw = static_cast<int>(model.wires.size());
  if (options_.nominal_tension_N.size() != 0 && options_.nominal_tension_N.size() != nl)
    throw std::invalid_argument("virtual links: nominal_tension_N has " +
                                std::to_string(options_.nominal_tension_N.size()) +
                                " entries, the model has " + std::to_string(nl) + " paths");
  if (options_.nominal_tension_N.size() != 0 && !options_.nominal_tension_N.allFinite())
    throw std::invalid_argument("virtual links: nominal_tension_N has a non-finite entry");
  t_nom_.resize(nl);
  for (int i = 0; i < nl; ++i)
    t_nom_[i] = options_.nominal_tension_N.size() ? options_.nominal_tension_N[i]
                                                  : (i < nw ? options_.pretension_N : 0.0);
  if (options_.nominal_tension_N.size() == 0 && options_.tone_fraction > 0) {
    // Passive tone: a muscle's f F_max; a tendon that meets muscles at a link passes on the
    // sum of their tones, any other tendon coupled to a muscle (`muscle=`) that muscle's.
    auto tone = [&](int w) {
      return options_.tone_fraction * model.wires[w].max_isometric_force_N.value_or(0.0);
    };
    std::vector<std::vector<int>> on_link(nw);  // per wire: the links it has a point on
    for (int i = 0; i < nw; ++i)
      for (const AttachmentPoint& p : model.wires[i].points)
        for (size_t l = 0; l < model.virtual_links.size(); ++l)
          if (model.virtual_links[l].name == p.body) on_link[i].push_back(static_cast<int>(l));
    std::vector<double> muscle_tone(model.virtual_links.size(), 0.0);  // per link
    for (int i = 0; i < nw; ++i)
      if (model.wires[i].kind == WireKind::Muscle)
        for (int l : on_link[i]) muscle_tone[l] += tone(i);
    for (int i = 0; i < nw; ++i) {
      const Wire& w = model.wires[i];
      if (w.kind == WireKind::Muscle) {
        t_nom_[i] += tone(i);
        continue;
      }
      if (w.kind != WireKind::Tendon) continue;
      double sum = 0;
      for (int l : on_link[i]) sum += muscle_tone[l];
      const int m = w.muscle.empty() ? -1 : model.findWire(w.muscle);
      if (sum == 0 && m >= 0 && model.wires[m].kind == WireKind::Muscle) sum = tone(m);
      t_nom_[i] += sum;
    }
  }
  const SimTK::State s0 = system.makeDefaultState();
  kin.computeLengths(s0);
  k_.resize(nl);
  l0_.resize(nl);
  laws_.assign(nl, PathLaw{});
  for (int i = 0; i < nl; ++i) {
    double k = 0;
    std::optional<double> rest;
    if (i < nw) {
      const Wire& w = model.wires[i];
      const KindDefaults& d = w.kind == WireKind::Muscle   ? model.muscle_defaults
                              : w.kind == WireKind::Tendon ? model.tendon_defaults
                                                           : model.ligament_defaults;
      k = w.stiffness_N_per_m ? *w.stiffness_N_per_m : d.stiffness_N_per_m.value_or(0);
      rest = w.slack_length_m;
    } else {
      const Cartilage& c = model.cartilages[i - nw];
      k = c.stiffness_N_per_m;
      rest = c.rest_length_m;
      laws_[i].kind = PathKind::FreeSign;
    }
    k_[i] = k > 0 ? k : 1.0;
    l0_[i] = rest ? *rest : kin.data().length_m[i];
    laws_[i].stiffness_N_per_m = k_[i];  // no damping, no toe region
    laws_[i].slack_length_m = l0_[i];
  }
  // Unknowns per group: 6 per rotating link, 3 per point link.
  vl_offset_.assign(nv, -1);
  groups_.resize(set_.groups().size());
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    GroupInfo& g = groups_[gi];
    for (int v : set_.groups()[gi].links) {
      vl_offset_[v] = g.n;
      g.n += rotates(v) ? 6 : 3;
      g.convex = g.convex && !rotates(v);
    }
    for (int p : set_.groups()[gi].paths) g.convex = g.convex && !laws_[p].freeSign();
  }
}

VirtualLinkWorkspace::VirtualLinkWorkspace(const VirtualLinkBalance& vl) {
  const VirtualLinkSet& set = vl.set_;
  groups_.resize(vl.groups_.size());
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& g = groups_[gi];
    const int n = vl.groups_[gi].n;
    g.H.setZero(n, n);
    for (Eigen::VectorXd* v : {&g.g, &g.step, &g.dl, &g.rhs, &g.x, &g.tmp}) v->setZero(n);
    g.E.setZero(n, n);
    g.Q.setZero(n, n);
    if (n > VirtualLinkBalance::kEigenMax) {
      g.S.setZero(n, n);
      g.llt = Eigen::LLT<Eigen::MatrixXd>(n);
    }
  }
  const int nv = vl.count();
  for (VirtualLinkFrames* P : {&poses_, &trial_, &start_}) P->resize(nv);
  bodies_.X_GB.resize(set.bodyCount());
  bodies_.V_GB.resize(set.bodyCount());
  const size_t np = set.pointCount();
  for (std::vector<Vec3>* v : {&wp_, &wa_, &wu_, &fixed_v_}) v->assign(np, Vec3::Zero());
  wlen_.assign(np, 0.0);
  w_P_.assign(nv, Vec3::Zero());
  v_P_.assign(nv, Vec3::Zero());
}

void VirtualLinkBalance::law(int row, double l, double* phi, double* T, double* dT) const {
  // The core law smoothed over |s| < slack_blend_m / 2 (cartilages: exact), plus T_nom.
  const double w = 0.5 * options_.slack_blend_m, tn = t_nom_[row];
  *T = smoothedSpringTension(laws_[row], l, w, dT) + tn;
  *phi = smoothedElasticEnergy(laws_[row], l, w) + tn * l;
}

double VirtualLinkBalance::tension(int path, double length_m, double* dT_dl) const {
  if (path < 0 || path >= k_.size())
    throw std::out_of_range("virtual links: path index " + std::to_string(path) + " out of range");
  double phi, T, dT;
  law(path, length_m, &phi, &T, &dT);
  if (dT_dl) *dT_dl = dT;
  return T;
}

void VirtualLinkBalance::readState(const SimTK::State& state, bool velocities,
                                   VirtualLinkWorkspace& ws) const {
  set_.readBodies(state, velocities, ws.bodies_);
  set_.readFrames(ws.bodies_, ws.poses_);
  for (const VirtualLinkSet::Group& grp : set_.groups())
    for (int i : grp.paths)
      for (int j = set_.pathBegin(i); j < set_.pathEnd(i); ++j) {
        if (set_.point(j).link >= 0) continue;
        set_.pointPosition(j, ws.bodies_, ws.poses_, ws.wp_[j], ws.wa_[j]);
        if (velocities) ws.fixed_v_[j] = set_.pointVelocity(j, ws.wp_[j], ws.bodies_);
      }
  if (!velocities) return;
  for (int v = 0; v < count(); ++v) {
    const VirtualLinkSet::Link& L = set_.link(v);
    const SimTK::SpatialVec& V =
        ws.bodies_.V_GB[L.parent.isValid() ? L.parent : SimTK::GroundIndex];
    ws.w_P_[v] = toEigen(V[0]);
    // Velocity of the link's origin if it were fixed on its parent.
    ws.v_P_[v] = toEigen(V[1]) + ws.w_P_[v].cross(ws.poses_.o_G[v] - ws.poses_.p_GP[v]);
  }
}

void VirtualLinkBalance::writePoses(SimTK::State& state, const VirtualLinkFrames& poses) const {
  for (int v = 0; v < count(); ++v) {
    const Mat3 R_FM = poses.R_GP[v].transpose() * poses.R_G[v];
    const Vec3 p_FM = poses.R_GP[v].transpose() * (poses.o_G[v] - poses.p_GP[v]);
    system_.mobilizedBody(vl_link_[v])
        .setQToFitTransform(state, SimTK::Transform(toRotation(R_FM), toSimTK(p_FM)));
  }
}

double VirtualLinkBalance::evaluate(int gi, VirtualLinkWorkspace& ws,
                                    const VirtualLinkFrames& poses, Derivative der, bool rate,
                                    double* scale, Eigen::VectorXd& g) const {
  Group& grp = ws.groups_[gi];
  g.setZero();
  Eigen::MatrixXd& H = grp.H;
  if (der != Derivative::None) H.setZero();
  if (rate) grp.rhs.setZero();
  double V = 0, sum_T = 0;
  std::vector<Vec3>&wp = ws.wp_, &wa = ws.wa_, &wu = ws.wu_;
  // Adds B_X^T M B_Y to H for path points X, Y on virtual links, B = dp/d(dtheta, dp) =
  // [-skew(a), I] (rotating link) or [I] (point link).
  auto addBlock = [&](int X, int Y, const Mat3& M) {
    const int vx = set_.point(X).link, vy = set_.point(Y).link;
    const int ox = vl_offset_[vx], oy = vl_offset_[vy];
    const bool rx = rotates(vx), ry = rotates(vy);
    const int tx = ox + (rx ? 3 : 0), ty = oy + (ry ? 3 : 0);
    H.block<3, 3>(tx, ty) += M;
    if (!rx && !ry) return;
    const Vec3 &ax = wa[X], &ay = wa[Y];
    if (rx) H.block<3, 3>(ox, ty) += skew(ax) * M;
    if (ry) H.block<3, 3>(tx, oy) -= M * skew(ay);
    if (rx && ry) H.block<3, 3>(ox, oy) -= skew(ax) * M * skew(ay);
  };
  // Adds B_X^T w to the rows of X in v.
  auto addRows = [&](int X, const Vec3& w, Eigen::VectorXd& v) {
    const int vx = set_.point(X).link, ox = vl_offset_[vx];
    if (rotates(vx)) {
      v.segment<3>(ox) += wa[X].cross(w);
      v.segment<3>(ox + 3) += w;
    } else {
      v.segment<3>(ox) += w;
    }
  };
  for (int i : set_.groups()[gi].paths) {
    const int b = set_.pathBegin(i), e = set_.pathEnd(i);
    for (int j = b; j < e; ++j)
      if (set_.point(j).link >= 0) set_.pointPosition(j, ws.bodies_, poses, wp[j], wa[j]);
    const double l = computePathSegments(&wp[b], e - b, kR, &wu[b], &ws.wlen_[b]);
    double phi, T, dT;
    law(i, l, &phi, &T, &dT);
    V += phi;
    sum_T += std::abs(T);
    const bool second = der != Derivative::None;
    if (second) grp.dl.setZero();
    // The J_x row dl/dx of the path (VirtualLinkSet::linkGradient).
    if (second)
      for (int t = set_.touchBegin(i); t < set_.touchEnd(i); ++t) {
        const int v = set_.touchedLink(t), o = vl_offset_[v];
        Vec3 m, f;
        set_.linkGradient(i, t, &wu[b], &wa[b], m, f);
        if (rotates(v)) {
          grp.dl.segment<3>(o) += m;
          grp.dl.segment<3>(o + 3) += f;
        } else {
          grp.dl.segment<3>(o) += f;
        }
      }
    double ldot = 0;  // dl/dt from the skeletal points, links held still
    for (int j = b; j < e; ++j) {
      const int v = set_.point(j).link;
      const Vec3 e_j = lengthGradientAt(&wu[b], e - b, j - b);
      if (v < 0) {
        if (rate) ldot += e_j.dot(ws.fixed_v_[j]);
        continue;
      }
      // g += B_j^T c_j, c_j = T dl/dp_j, point by point.
      const int o = vl_offset_[v];
      const Vec3 c = T * e_j;
      if (!rotates(v)) {
        g.segment<3>(o) += c;
        continue;
      }
      g.segment<3>(o) += wa[j].cross(c);
      g.segment<3>(o + 3) += c;
      if (!second) continue;
      // d(a x c)/dtheta through a = skew(c) skew(a); V's Hessian has its symmetric part.
      const Mat3 M = skew(c) * skew(wa[j]);
      if (der == Derivative::Hessian)
        H.block<3, 3>(o, o) += 0.5 * (M + M.transpose());
      else
        H.block<3, 3>(o, o) += M;
    }
    if (!second) continue;
    H.noalias() += dT * grp.dl * grp.dl.transpose();
    if (rate) grp.rhs += (dT * ldot) * grp.dl;
    // Curvature of the segments: T (I - u u^T) / len, T I / r in contact (len < r).
    for (int j = b; j + 1 < e; ++j) {
      const int A = j, B = j + 1;
      const bool va = set_.point(A).link >= 0, vb = set_.point(B).link >= 0;
      if (!va && !vb) continue;
      const double len = ws.wlen_[j];
      const Mat3 Pm = len >= kR ? Mat3((T / len) * (Mat3::Identity() - wu[j] * wu[j].transpose()))
                                : Mat3((T / kR) * Mat3::Identity());
      if (va) addBlock(A, A, Pm);
      if (vb) addBlock(B, B, Pm);
      if (va && vb) {
        addBlock(A, B, -Pm);
        addBlock(B, A, -Pm);
      }
      if (rate) {
        if (va && !vb) addRows(A, -Pm * ws.fixed_v_[B], grp.rhs);
        if (vb && !va) addRows(B, -Pm * ws.fixed_v_[A], grp.rhs);
      }
    }
  }
  // The anchors of the group's links to their authored poses in their parents' frames.
  const double ka = options_.anchor_stiffness_N_per_m;
  // The parents' frames are those read from the state (ws.poses_; trial poses have only the
  // links' frames).
  const VirtualLinkFrames& parents = ws.poses_;
  if (ka > 0)
    for (int v : set_.groups()[gi].links) {
      const int o = vl_offset_[v], t = o + (rotates(v) ? 3 : 0);
      const Vec3 d = poses.o_G[v] - (parents.p_GP[v] + parents.R_GP[v] * p_FM0_[v]);
      V += 0.5 * ka * d.squaredNorm();
      const Vec3 gt = ka * d;
      g.segment<3>(t) += gt;
      if (der != Derivative::None) H.diagonal().segment<3>(t).array() += ka;
      // dg/dt with the link held still in G: the target moves with the parent at
      // v_P + w_P x (o0 - o); the caller adds H x_P (x_P = the link riding on its parent).
      if (rate) grp.rhs.segment<3>(t) += ws.w_P_[v].cross(gt) - ka * ws.v_P_[v];
    }
  if (scale) *scale = sum_T;
  return V;
}

void VirtualLinkBalance::solveModified(Group& grp, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                                       bool pinv) const {
  grp.E = grp.H;
  symmetricEigen(grp.E, grp.Q);
  const auto lam = grp.E.diagonal();
  const Eigen::MatrixXd& Q = grp.Q;
  const double lmax = lam.cwiseAbs().maxCoeff();
  const double floor = std::max(1e-10 * lmax, 1e-300);
  grp.tmp.noalias() = Q.transpose() * b;
  for (int i = 0; i < grp.H.rows(); ++i) {
    if (pinv)
      grp.tmp[i] = std::abs(lam[i]) > floor ? grp.tmp[i] / lam[i] : 0.0;
    else
      grp.tmp[i] /= std::max(std::abs(lam[i]), floor);
  }
  x.noalias() = Q * grp.tmp;
  x = -x;
}

double VirtualLinkBalance::solveShifted(Group& grp, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                                        double tau_min) const {
  const double dmax = std::max(grp.H.diagonal().cwiseAbs().maxCoeff(), 1e-300);
  double tau = tau_min;
  for (int k = 0; k < 60; ++k) {
    grp.S = grp.H;
    grp.S.diagonal().array() += tau;
    grp.llt.compute(grp.S);
    if (grp.llt.info() == Eigen::Success) break;
    tau = std::max(10 * tau, 1e-8 * dmax);
  }
  x = b;
  grp.llt.solveInPlace(x);
  x = -x;
  return tau;
}

bool VirtualLinkBalance::newton(int gi, VirtualLinkWorkspace& ws, VirtualLinkFrames& poses,
                                int* iterations, double* residual, const char** why) const {
  Group& grp = ws.groups_[gi];
  const GroupInfo& info = groups_[gi];
  const std::vector<int>& vls = set_.groups()[gi].links;
  VirtualLinkFrames& trial = ws.trial_;
  double scale = 0;
  double V = evaluate(gi, ws, poses, Derivative::Hessian, false, &scale, grp.g);
  int escapes = 0;
  for (int it = 0;; ++it) {
    *iterations = it;
    const double res = grp.g.lpNorm<Eigen::Infinity>();
    *residual = res;
    if (!std::isfinite(res) || !std::isfinite(V)) {
      *why = "residual is not finite";
      return false;
    }
    const bool small = res <= options_.tolerance_N + 1e-10 * scale;
    if (small && info.convex) return true;
    if (it >= options_.max_iterations) {
      *why = "no convergence";
      return false;
    }
    const bool large = info.n > kEigenMax;
    bool indefinite = false;
    if (large) {
      const double tau_min = 1e-10 * grp.H.diagonal().cwiseAbs().maxCoeff();
      indefinite = solveShifted(grp, grp.g, grp.step, tau_min) > tau_min;
      if (small && !indefinite) return true;  // a minimum: H + tau_min I is positive definite
    }
    if (!large || small) solveModified(grp, grp.g, grp.step, false);
    if (small) {
      // Stationary: a minimum unless H has a clearly negative eigenvalue (then leave the
      // saddle downhill along its eigenvector).
      int imin = 0;
      const double lmin = grp.E.diagonal().minCoeff(&imin);
      const double lmax = grp.E.diagonal().cwiseAbs().maxCoeff();
      if (!(lmin < -1e-8 * lmax) || escapes >= 5) return true;
      ++escapes;
      grp.step = grp.Q.col(imin);
      if (grp.step.dot(grp.g) > 0) grp.step = -grp.step;
      grp.step *= 1e-3 / grp.step.norm();  // 1 mm or 1 mrad, then the line search decides
    }
    double limit = 1;
    for (int v : vls) {
      const int o = vl_offset_[v];
      if (rotates(v)) {
        limit = std::min(limit, kMaxStep_rad / std::max(grp.step.segment<3>(o).norm(), 1e-300));
        limit = std::min(limit, kMaxStep_m / std::max(grp.step.segment<3>(o + 3).norm(), 1e-300));
      } else {
        limit = std::min(limit, kMaxStep_m / std::max(grp.step.segment<3>(o).norm(), 1e-300));
      }
    }
    grp.step *= limit;
    const double slope = grp.g.dot(grp.step), gnorm = grp.g.norm();
    // Round-off band of V: below it, V cannot tell better from worse and |g| decides.
    const double band = 1e-12 * (std::abs(V) + scale * 1e-2);
    double alpha = 1;
    bool accepted = false;
    for (int ls = 0; ls < 40 && !accepted; ++ls) {
      for (int v : vls) {
        const int o = vl_offset_[v];
        if (rotates(v)) {
          trial.R_G[v] = rotationFromVector(alpha * grp.step.segment<3>(o)) * poses.R_G[v];
          trial.o_G[v] = poses.o_G[v] + alpha * grp.step.segment<3>(o + 3);
        } else {
          trial.R_G[v] = poses.R_G[v];
          trial.o_G[v] = poses.o_G[v] + alpha * grp.step.segment<3>(o);
        }
      }
      double st = 0;
      const double Vt = evaluate(gi, ws, trial, Derivative::None, false, &st, grp.x);
      if (Vt <= V + 1e-4 * alpha * slope || (std::abs(Vt - V) <= band && grp.x.norm() < gnorm))
        accepted = true;
      else
        alpha *= 0.5;
    }
    if (!accepted) {
      *why = "line search failed";
      return false;
    }
    for (int v : vls) {
      poses.R_G[v] = trial.R_G[v];
      poses.o_G[v] = trial.o_G[v];
    }
    V = evaluate(gi, ws, poses, Derivative::Hessian, false, &scale, grp.g);
  }
}

VirtualLinkReport VirtualLinkBalance::solvePoses(SimTK::State& state,
                                                 VirtualLinkWorkspace& ws) const {
  VirtualLinkReport report;
  system_.system().realize(state, SimTK::Stage::Position);
  if (count() == 0) return report;
  readState(state, false, ws);
  VirtualLinkFrames& poses = ws.poses_;
  VirtualLinkFrames& start = ws.start_;
  std::string& message = report.status.message;
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& grp = ws.groups_[gi];
    const std::vector<int>& vls = set_.groups()[gi].links;
    int it = 0;
    double res = 0;
    const char* why = nullptr;
    bool ok = newton(static_cast<int>(gi), ws, poses, &it, &res, &why);
    int total = it;
    if (!ok) {
      // Restart from the default poses relative to the parents (the model's neutral).
      const double res_warm = res;
      const char* why_warm = why;
      for (int v : vls) {
        start.R_G[v] = poses.R_G[v];
        start.o_G[v] = poses.o_G[v];
        poses.R_G[v] = poses.R_GP[v] * R_FM0_[v];
        poses.o_G[v] = poses.p_GP[v] + poses.R_GP[v] * p_FM0_[v];
      }
      ++report.restarts;
      ok = newton(static_cast<int>(gi), ws, poses, &it, &res, &why);
      total += it;
      if (!ok) {
        if (res_warm < res) {  // keep the better iterate
          for (int v : vls) {
            poses.R_G[v] = start.R_G[v];
            poses.o_G[v] = start.o_G[v];
          }
          res = res_warm;
        }
        // The link with the largest unbalance in the kept iterate.
        evaluate(static_cast<int>(gi), ws, poses, Derivative::None, false, nullptr, grp.g);
        int worst_row = 0, worst = vls[0];
        grp.g.cwiseAbs().maxCoeff(&worst_row);
        for (int v : vls)
          if (vl_offset_[v] <= worst_row) worst = v;
        report.status.code = StatusCode::NotConverged;
        if (!message.empty()) message += "; ";
        const int m = static_cast<int>(vls.size());
        message += "virtual link '" + set_.link(vls[0]).name + "'" +
                   (m > 1 ? " (and " + std::to_string(m - 1) + " linked)" : "") +
                   ": warm start: " + why_warm + ", restart from the default pose: " + why +
                   " after " + std::to_string(options_.max_iterations) +
                   " iterations each (max |g| = " + std::to_string(res) + " at '" +
                   set_.link(worst).name + "')";
      }
    }
    report.iterations = std::max(report.iterations, total);
    report.max_residual = std::max(report.max_residual, res);
  }
  writePoses(state, poses);
  system_.system().realize(state, SimTK::Stage::Position);
  return report;
}

VirtualLinkReport VirtualLinkBalance::solveSpeeds(SimTK::State& state,
                                                  VirtualLinkWorkspace& ws) const {
  VirtualLinkReport report;
  system_.system().realize(state, SimTK::Stage::Velocity);
  if (count() == 0) return report;
  // Everything the solve needs is read first: writing u invalidates Stage::Velocity.
  readState(state, true, ws);
  const Topology& topo = system_.topology();
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& grp = ws.groups_[gi];
    const std::vector<int>& vls = set_.groups()[gi].links;
    double scale = 0;
    evaluate(static_cast<int>(gi), ws, ws.poses_, Derivative::Hessian, true, &scale, grp.g);
    // Links riding on their parents (u_VL = 0) move with x_P: dg/dt = rhs + H x_P.
    for (int v : vls) {
      const int o = vl_offset_[v];
      if (rotates(v)) {
        grp.x.segment<3>(o) = ws.w_P_[v];
        grp.x.segment<3>(o + 3) = ws.v_P_[v];
      } else {
        grp.x.segment<3>(o) = ws.v_P_[v];
      }
    }
    grp.rhs.noalias() += grp.H * grp.x;
    // step = relative motion (ground frame)
    if (groups_[gi].n > kEigenMax)
      solveShifted(grp, grp.rhs, grp.step, 1e-12 * grp.H.diagonal().cwiseAbs().maxCoeff());
    else
      solveModified(grp, grp.rhs, grp.step, true);
    grp.x.noalias() = grp.H * grp.step;
    grp.x += grp.rhs;
    report.max_residual = std::max(report.max_residual, grp.x.lpNorm<Eigen::Infinity>());
    if (!grp.step.allFinite()) {
      report.status.code = StatusCode::NumericalFailure;
      report.status.message +=
          "virtual link '" + set_.link(vls[0]).name + "': speeds are not finite; ";
      continue;
    }
    for (int v : vls) {
      const int o = vl_offset_[v], d = topo.links[vl_link_[v]].dof_offset;
      const Mat3& R = ws.poses_.R_GP[v];
      Vec3 w = Vec3::Zero(), p = R.transpose() * grp.step.segment<3>(rotates(v) ? o + 3 : o);
      if (rotates(v)) w = R.transpose() * grp.step.segment<3>(o);
      SimTK::Vector& u = state.updU();
      for (int i = 0; i < 3; ++i) {
        u[d + i] = w[i];
        u[d + 3 + i] = p[i];
      }
    }
  }
  system_.system().realize(state, SimTK::Stage::Velocity);
  return report;
}

VirtualLinkReport VirtualLinkBalance::solvePoses(SimTK::State& state) const {
  VirtualLinkWorkspace ws(*this);
  return solvePoses(state, ws);
}

VirtualLinkBalance::FrameReport VirtualLinkBalance::balanceFrame(
    SimTK::State& state, VirtualLinkWorkspace& ws, const Eigen::VectorXd& q,
    const Eigen::VectorXd* u, Eigen::VectorXd& q_links, Eigen::VectorXd& scratch_q) const {
  scratch_q = q;
  for (const Link& L : system_.topology().links)
    if (L.is_virtual)
      scratch_q.segment(L.coord_offset, L.coord_count) =
          q_links.segment(L.coord_offset, L.coord_count);
  system_.setCoordinates(state, scratch_q);
  FrameReport r;
  r.pose = solvePoses(state, ws);
  if (u) {
    system_.setSpeeds(state, *u);
    r.speed = solveSpeeds(state, ws);
  }
  q_links = system_.getCoordinates(state);
  return r;
}

VirtualLinkReport VirtualLinkBalance::solveSpeeds(SimTK::State& state) const {
  VirtualLinkWorkspace ws(*this);
  return solveSpeeds(state, ws);
}

void VirtualLinkBalance::residual(const SimTK::State& state, Eigen::VectorXd& g,
                                  Eigen::MatrixXd* J) const {
  VirtualLinkWorkspace ws(*this);
  readState(state, false, ws);
  const VirtualLinkFrames& poses = ws.poses_;
  g.setZero(6 * count());
  if (J) J->setZero(6 * count(), 6 * count());
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& grp = ws.groups_[gi];
    const std::vector<int>& vls = set_.groups()[gi].links;
    evaluate(static_cast<int>(gi), ws, poses, J ? Derivative::Jacobian : Derivative::None, false,
             nullptr, grp.g);
    // Group-local ground-frame layout -> 6 per link in F (point links: rotation rows 0).
    for (int a : vls) {
      const Mat3& Ra = poses.R_GP[a];
      const int oa = vl_offset_[a], ta = oa + (rotates(a) ? 3 : 0);
      if (rotates(a)) g.segment<3>(6 * a) = Ra.transpose() * grp.g.segment<3>(oa);
      g.segment<3>(6 * a + 3) = Ra.transpose() * grp.g.segment<3>(ta);
      if (!J) continue;
      for (int b : vls) {
        const Mat3& Rb = poses.R_GP[b];
        const int ob = vl_offset_[b], tb = ob + (rotates(b) ? 3 : 0);
        auto put = [&](int r, int c, int gr, int gc) {
          J->block<3, 3>(6 * a + r, 6 * b + c) = Ra.transpose() * grp.H.block<3, 3>(gr, gc) * Rb;
        };
        put(3, 3, ta, tb);
        if (rotates(a)) put(0, 3, oa, tb);
        if (rotates(b)) put(3, 0, ta, ob);
        if (rotates(a) && rotates(b)) put(0, 0, oa, ob);
      }
    }
  }
}

double VirtualLinkBalance::energy(const SimTK::State& state) const {
  VirtualLinkWorkspace ws(*this);
  readState(state, false, ws);
  double V = 0;
  for (size_t gi = 0; gi < groups_.size(); ++gi)
    V += evaluate(static_cast<int>(gi), ws, ws.poses_, Derivative::None, false, nullptr,
                  ws.groups_[gi].g);
  return V;
}

void VirtualLinkBalance::perturb(SimTK::State& state, const Eigen::VectorXd& delta) const {
  if (delta.size() != 6 * count())
    throw std::invalid_argument("virtual links: perturbation must have 6 entries per link");
  BodyMotion bodies;
  VirtualLinkFrames poses;
  poses.resize(count());
  set_.readBodies(state, false, bodies);
  set_.readFrames(bodies, poses);
  for (int v = 0; v < count(); ++v) {
    const Mat3& R = poses.R_GP[v];
    // Increments in F: R_FM <- exp(dtheta) R_FM, p_FM <- p_FM + dp.
    poses.R_G[v] = R * rotationFromVector(delta.segment<3>(6 * v)) * R.transpose() * poses.R_G[v];
    poses.o_G[v] += R * delta.segment<3>(6 * v + 3);
  }
  writePoses(state, poses);
}

}  // namespace somato
