// Rate balance of quasi-static virtual links (see link_rates.h).
#include <somato/plugin/system/convert.h>
#include <somato/plugin/virtual_links/link_rates.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace somato {
namespace {

/// Solves A x = b in place (x overwrites b) for a small symmetric positive definite n x n A
/// (column-major; only the lower triangle is read, and overwritten by its Cholesky factor).
void choleskySolve(double* A, int n, double* b) {
  for (int j = 0; j < n; ++j) {
    double d = A[j + j * n];
    for (int k = 0; k < j; ++k) d -= A[j + k * n] * A[j + k * n];
    d = std::sqrt(d);
    A[j + j * n] = d;
    for (int i = j + 1; i < n; ++i) {
      double v = A[i + j * n];
      for (int k = 0; k < j; ++k) v -= A[i + k * n] * A[j + k * n];
      A[i + j * n] = v / d;
    }
  }
  for (int i = 0; i < n; ++i) {  // L y = b
    double v = b[i];
    for (int k = 0; k < i; ++k) v -= A[i + k * n] * b[k];
    b[i] = v / A[i + i * n];
  }
  for (int i = n - 1; i >= 0; --i) {  // L^T x = y
    double v = b[i];
    for (int k = i + 1; k < n; ++k) v -= A[k + i * n] * b[k];
    b[i] = v / A[i + i * n];
  }
}

}  // namespace

VirtualLinkRateBalance::VirtualLinkRateBalance(const VirtualLinkSet& set, std::vector<PathLaw> laws,
                                               LinkRateOptions options)
    : set_(set), laws_(std::move(laws)), options_(options) {
  if (static_cast<int>(laws_.size()) != set.pathCount())
    throw std::invalid_argument("virtual links: expected " + std::to_string(set.pathCount()) +
                                " path laws, got " + std::to_string(laws_.size()));
}

VirtualLinkRateWorkspace::VirtualLinkRateWorkspace(const VirtualLinkRateBalance& balance) {
  const VirtualLinkSet& set = balance.set_;
  V_FM.assign(set.linkCount(), SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  ldot = Eigen::VectorXd::Zero(set.pathCount());
  jx_.assign(set.touchCount(), SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  active_.assign(set.pathCount(), 0);
  groups_.resize(set.groups().size());
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    const int n = 6 * static_cast<int>(set.groups()[gi].links.size());
    const int m = static_cast<int>(set.groups()[gi].paths.size());
    Group& g = groups_[gi];
    g.A.resize(n * n);
    g.rhs.resize(n);
    g.xd.resize(n);
    g.R.resize(m * n);
    g.spring.resize(m);
    g.damping.resize(m);
    g.taut.resize(m);
  }
}

void VirtualLinkRateBalance::solve(const VirtualLinkFrames& frames, const std::vector<Vec3>& arm,
                                   const std::vector<Vec3>& dir, const std::vector<double>& seg,
                                   const Eigen::VectorXd& length_m,
                                   const Eigen::VectorXd& ldot0_m_per_s, const double* a,
                                   VirtualLinkRateWorkspace& ws) const {
  const Eigen::VectorXd& ldot0 = ldot0_m_per_s;
  const int np = set_.pathCount();
  // J_x rows (rotation part, translation part; in F = the parent's body frame).
  for (int i = 0; i < np; ++i) {
    const int b = set_.pathBegin(i);
    for (int t = set_.touchBegin(i); t < set_.touchEnd(i); ++t) {
      const Mat3& R_GF = frames.R_GP[set_.touchedLink(t)];
      Vec3 m, f;
      set_.linkGradient(i, t, &dir[b], &arm[b], m, f);
      ws.jx_[t] = SimTK::SpatialVec(toSimTK(Vec3(R_GF.transpose() * m)),
                                    toSimTK(Vec3(R_GF.transpose() * f)));
    }
  }
  ws.dissipation_W = 0;
  for (size_t gi = 0; gi < set_.groups().size(); ++gi) {
    const VirtualLinkSet::Group& g = set_.groups()[gi];
    const int n = 6 * static_cast<int>(g.links.size());
    const int m = static_cast<int>(g.paths.size());
    VirtualLinkRateWorkspace::Group& gs = ws.groups_[gi];
    double* A = gs.A.data();
    double* R = gs.R.data();
    double* rhs = gs.rhs.data();
    double* xd = gs.xd.data();
    double cmax = 0, rate = 0;
    for (int r = 0; r < m; ++r) {
      const int i = g.paths[r];
      const PathLaw& p = laws_[i];
      cmax = std::max(cmax, p.damping_Ns_per_m);
      if (p.damping_Ns_per_m > 0) rate = std::max(rate, p.stiffness_N_per_m / p.damping_Ns_per_m);
      double* row = R + r * n;
      std::fill(row, row + n, 0.0);
      for (int t = set_.touchBegin(i); t < set_.touchEnd(i); ++t) {
        const int o = 6 * set_.slotInGroup(set_.touchedLink(t));
        for (int k = 0; k < 3; ++k) {
          row[o + k] = ws.jx_[t][0][k];
          row[o + 3 + k] = ws.jx_[t][1][k];
        }
      }
      // Per path: the spring tension, the damping in effect, whether it can pull.
      const PathLawAtLength at = pathLawAt(p, length_m[i]);
      gs.spring[r] = at.spring_N;
      gs.damping[r] = at.damping_Ns_per_m;
      gs.taut[r] = at.engaged;
    }
    double eps = options_.drag_fraction * std::max(cmax, 1e-3);
    if (options_.drag_limits_rates && rate > 0) {
      // Lateral (geometric) stiffness of the group's points: a point of a path under
      // tension T between segments of lengths a and b resists a sideways move with
      // T (1/a + 1/b); no damper acts sideways, so with the drag alone that mode relaxes
      // at G / eps. The drag is raised to G / rate: no faster than the paths' own k/c.
      double G = 0;
      for (int r = 0; r < m; ++r) {
        const int i = g.paths[r];
        const double T = gs.spring[r] + a[i];
        if (!(T > 0)) continue;
        const int b = set_.pathBegin(i), e = set_.pathEnd(i);
        for (int j = b; j < e; ++j) {
          if (set_.point(j).link < 0) continue;
          if (j > b) G += T / std::max(seg[j - 1], kSegmentContactRadius_m);
          if (j + 1 < e) G += T / std::max(seg[j], kSegmentContactRadius_m);
        }
      }
      eps = std::max(eps, G / rate);
    }
    // Initial active set: taut paths pulling at xdot = 0 (cartilages always).
    for (int r = 0; r < m; ++r) {
      const int i = g.paths[r];
      ws.active_[i] =
          laws_[i].freeSign() || (gs.taut[r] && gs.spring[r] + gs.damping[r] * ldot0[i] > 0);
    }
    for (int iter = 0; iter < 20; ++iter) {
      std::fill(A, A + n * n, 0.0);
      for (int k = 0; k < n; ++k) A[k + k * n] = eps * (k % 6 < 3 ? 0.05 * 0.05 : 1.0);
      std::fill(rhs, rhs + n, 0.0);
      for (int r = 0; r < m; ++r) {
        const int i = g.paths[r];
        const double* row = R + r * n;
        double t0 = a[i];
        if (ws.active_[i]) {
          t0 += gs.spring[r] + gs.damping[r] * ldot0[i];
          const double c = gs.damping[r];
          for (int col = 0; col < n; ++col) {  // lower triangle of A += c row row^T
            const double cv = c * row[col];
            if (cv == 0) continue;
            for (int k = col; k < n; ++k) A[k + col * n] += cv * row[k];
          }
        }
        for (int k = 0; k < n; ++k) rhs[k] -= t0 * row[k];
      }
      std::copy(rhs, rhs + n, xd);
      choleskySolve(A, n, xd);  // A is SPD (drag > 0); reads the lower part
      bool changed = false;
      for (int r = 0; r < m; ++r) {
        const int i = g.paths[r];
        if (laws_[i].freeSign() || !gs.taut[r]) continue;
        const double* row = R + r * n;
        double jv = 0;
        for (int k = 0; k < n; ++k) jv += row[k] * xd[k];
        const double trial = gs.spring[r] + gs.damping[r] * (ldot0[i] + jv);
        const char want = trial > 0;
        if (want != ws.active_[i]) {
          ws.active_[i] = want;
          changed = true;
        }
      }
      if (!changed) break;
    }
    // The regularisation's drag eps xdot^2 is dissipated too (it closes the energy budget).
    for (int k = 0; k < n; ++k)
      ws.dissipation_W += eps * (k % 6 < 3 ? 0.05 * 0.05 : 1.0) * xd[k] * xd[k];
    for (int v : g.links) {
      const int o = 6 * set_.slotInGroup(v);
      ws.V_FM[v] = SimTK::SpatialVec(SimTK::Vec3(xd[o], xd[o + 1], xd[o + 2]),
                                     SimTK::Vec3(xd[o + 3], xd[o + 4], xd[o + 5]));
    }
  }
  for (int i = 0; i < np; ++i) {
    double ld = ldot0[i];
    for (int t = set_.touchBegin(i); t < set_.touchEnd(i); ++t)
      ld += ~ws.jx_[t][0] * ws.V_FM[set_.touchedLink(t)][0] +
            ~ws.jx_[t][1] * ws.V_FM[set_.touchedLink(t)][1];
    ws.ldot[i] = ld;
  }
}

}  // namespace somato
