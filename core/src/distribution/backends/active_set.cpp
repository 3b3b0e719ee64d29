// somato's fast solver for the least-squares forms (RelaxedQP, WeightedSquares) and, by outer
// iterations on the same QP, the criteria WeightedCubes and MinMax (docs/force-distribution.md).
// The core is the box-constrained least-squares QP
//     min  sum_i h_i (T_i - c_i)^2 + sum_j Wd_j (r_j + e_j)^2,  r = tau + J^T T,  lo <= T <= up
// (Wd = w a_tau on penalised rows, 0 on ignored rows, 1 / delta_j on hard rows, whose shift e is
// updated e += r until r_j = 0: the method of multipliers on a regularised dual; delta_j =
// 1e-9 x the row's scale sum_i J_ij^2 / h_i, so a hard row without free paths keeps the dual
// matrix positive definite and the frame finite).
// On a free set F (the others at a bound, lower or upper) the stationarity conditions are solved
// in dual form: with y = Wd (r + e) (N_G),
//     M y = tau + e + J_A^T T_A + J_F^T c_F,  M = Wd^-1 + J_F^T H_F^-1 J_F,  T_F = c_F - H_F^-1 J_F y,
// H = diag(h): an N_G x N_G SPD system. Its sparsity pattern (all paths free) is
// fixed by J's; after an approximate-minimum-degree ordering the factor of human53's M has
// 7 % of the entries of a dense triangle, the synthetic human-sized model's about 75 %. So M
// is factorised either as a sparse LDL^T on the fixed symbolic pattern of all paths free
// (bound paths are explicit zeros; up-looking, Davis's LDL) or as a dense Cholesky, whichever
// the symbolic count says is cheaper. It is formed and factorised once per frame (per Newton
// iteration for the cubes); the active-set changes are applied to that factor as rank-one
// updates and downdates (a path entering / leaving F adds / removes j_i j_i^T / h_i): O(N_G^2)
// dense, along the elimination-tree path of the path's first DOF for the sparse factor.
// The free set is found by a primal-dual active-set iteration (Hintermueller-Ito-Kunisch) on
// the two-sided box, warm-started from the previous frame's set, with a monotone primal
// active-set method as fall-back if it does not settle. Each solution is polished by iterative
// refinement of the primal stationarity with a long-double residual.
// WeightedCubes: Newton outer iterations, each the QP of the second-order model (curvature of
// |x|^3 floored at 6 a 1e-2 / F^2; the fixed point is exact whatever the floor) and an Armijo
// line search on the true objective; stop when a full step moves no activation by 1e-10, or
// when the objective stalls (1e-12 relative) with the KKT measure <= tolerance.
// MinMax: phi(s) = s + Q(s), Q the QP with |x_i| <= s on criterion paths (eps quadratic);
// phi' = 1 - sum of the s-bound multipliers is monotone; its root is bracketed from the last
// frame's s and found by Illinois regula falsi (bisection while the hard rows are infeasible).
#include "distribution/backends/backend.h"

#include <Eigen/Cholesky>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace somato::distribution {
namespace {

using DF = DistributionFormulation;

/// Sparse LDL^T of the dual matrix M on a fixed symbolic pattern (that of all paths free),
/// in an approximate-minimum-degree order. Up-looking numeric factorisation (T. A. Davis,
/// "Algorithm 849: a concise sparse Cholesky factorization package", 2005) with the row
/// patterns precomputed, solves, and rank-one updates / downdates along the elimination tree
/// (Gill, Golub, Murray, Saunders 1974, method C1; Davis and Hager 1999).
class SparseLdl {
 public:
  /// Pattern of M from J's rows: every pair of DOFs touched by one path, plus the diagonal.
  /// Returns the number of entries of L (strictly lower).
  long analyse(int n, const std::vector<int>& outer, const std::vector<int>& inner) {
    n_ = n;
    const int nl = static_cast<int>(outer.size()) - 1;
    std::vector<Eigen::Triplet<double, int>> trip;
    for (int i = 0; i < nl; ++i)
      for (int a = outer[i]; a < outer[i + 1]; ++a)
        for (int b = outer[i]; b < outer[i + 1]; ++b) trip.emplace_back(inner[a], inner[b], 1.0);
    for (int j = 0; j < n; ++j) trip.emplace_back(j, j, 1.0);
    Eigen::SparseMatrix<double, Eigen::ColMajor, int> A(n, n);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> pinv;
    Eigen::AMDOrdering<int> amd;
    amd(A, pinv);
    // as Eigen's SimplicialCholesky: P = pinv^-1, the factorised matrix is P A P^T
    const Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P = pinv.inverse();
    perm_.assign(P.indices().data(), P.indices().data() + n);  // old DOF -> new position
    // upper triangle of P A P^T by columns: for new column k, rows i <= k
    std::vector<std::vector<int>> cols(n);
    for (int c = 0; c < n; ++c)
      for (Eigen::SparseMatrix<double, Eigen::ColMajor, int>::InnerIterator it(A, c); it; ++it) {
        const int i = perm_[it.row()], k = perm_[c];
        if (i <= k) cols[k].push_back(i);
      }
    Ap_.assign(n + 1, 0);
    Ai_.clear();
    for (int k = 0; k < n; ++k) {
      std::sort(cols[k].begin(), cols[k].end());
      Ai_.insert(Ai_.end(), cols[k].begin(), cols[k].end());
      Ap_[k + 1] = static_cast<int>(Ai_.size());
    }
    Ax_.assign(Ai_.size(), 0.0);
    // symbolic: elimination tree and column counts
    parent_.assign(n, -1);
    std::vector<int> flag(n), lnz(n, 0);
    for (int k = 0; k < n; ++k) {
      flag[k] = k;
      for (int p = Ap_[k]; p < Ap_[k + 1]; ++p)
        for (int i = Ai_[p]; flag[i] != k; i = parent_[i]) {
          if (parent_[i] == -1) parent_[i] = k;
          ++lnz[i];
          flag[i] = k;
        }
    }
    Lp_.assign(n + 1, 0);
    for (int k = 0; k < n; ++k) Lp_[k + 1] = Lp_[k] + lnz[k];
    Li_.assign(Lp_[n], 0);
    Lx_.assign(Lp_[n], 0.0);
    D_.assign(n, 0.0);
    // row patterns in topological order, and the slot of L(k, i) in column i
    rp_.assign(n + 1, 0);
    row_col_.clear();
    row_slot_.clear();
    std::vector<int> fill(n, 0), pattern(n);
    for (int k = 0; k < n; ++k) {
      flag[k] = k;
      int top = n;
      for (int p = Ap_[k]; p < Ap_[k + 1]; ++p) {
        int i = Ai_[p], len = 0;
        for (; flag[i] != k; i = parent_[i]) {
          pattern[len++] = i;
          flag[i] = k;
        }
        while (len > 0) pattern[--top] = pattern[--len];
      }
      for (; top < n; ++top) {
        const int i = pattern[top];
        const int slot = Lp_[i] + fill[i]++;
        Li_[slot] = k;
        row_col_.push_back(i);
        row_slot_.push_back(slot);
      }
      rp_[k + 1] = static_cast<int>(row_col_.size());
    }
    y_.assign(n, 0.0);
    w_.assign(n, 0.0);
    return Lp_[n];
  }

  /// Position in values() of M(a, b) (old DOF indices), -1 if not in the pattern.
  int slot(int a, int b) const {
    int i = perm_[a], k = perm_[b];
    if (i > k) std::swap(i, k);
    const auto first = Ai_.begin() + Ap_[k], last = Ai_.begin() + Ap_[k + 1];
    const auto it = std::lower_bound(first, last, i);
    return it != last && *it == i ? static_cast<int>(it - Ai_.begin()) : -1;
  }
  int diagonalSlot(int a) const { return slot(a, a); }
  /// Values of the upper triangle of P M P^T (fill before factorise()).
  std::vector<double>& values() { return Ax_; }

  /// LDL^T; false if a pivot is not positive (M not numerically positive definite).
  bool factorise() {
    const int n = n_;
    const double* Ax = Ax_.data();
    const int* Ai = Ai_.data();
    double* y = y_.data();
    double* Lx = Lx_.data();
    const int* Li = Li_.data();
    for (int k = 0; k < n; ++k) {
      for (int p = Ap_[k]; p < Ap_[k + 1]; ++p) y[Ai[p]] += Ax[p];
      double d = y[k];
      y[k] = 0;
      for (int r = rp_[k]; r < rp_[k + 1]; ++r) {
        const int i = row_col_[r], pos = row_slot_[r];
        const double yi = y[i];
        y[i] = 0;
        for (int p = Lp_[i]; p < pos; ++p) y[Li[p]] -= Lx[p] * yi;
        const double l = yi / D_[i];
        d -= l * yi;
        Lx[pos] = l;
      }
      if (!(d > 0)) {
        for (int r = rp_[k]; r < rp_[k + 1]; ++r) y[row_col_[r]] = 0;
        return false;
      }
      D_[k] = d;
    }
    return true;
  }

  /// x = M^-1 b (old indices; x may alias b).
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) {
    const int n = n_;
    double* t = y_.data();
    for (int j = 0; j < n; ++j) t[perm_[j]] = b[j];
    const double* Lx = Lx_.data();
    const int* Li = Li_.data();
    for (int j = 0; j < n; ++j) {
      const double tj = t[j];
      if (tj != 0)
        for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) t[Li[p]] -= Lx[p] * tj;
    }
    for (int j = 0; j < n; ++j) t[j] /= D_[j];
    for (int j = n - 1; j >= 0; --j) {
      double s = t[j];
      for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) s -= Lx[p] * t[Li[p]];
      t[j] = s;
    }
    x.resize(n);
    for (int j = 0; j < n; ++j) x[j] = t[perm_[j]];
    std::fill(y_.begin(), y_.end(), 0.0);
  }

  /// L D L^T += sigma v v^T, v given by (old DOF index, value) pairs whose DOFs form a clique
  /// of the pattern (one path's row of J). False if a downdate loses positive definiteness
  /// (the factor is then invalid).
  bool rankOne(const int* idx, const double* val, int count, double sigma) {
    if (count == 0) return true;
    int f = n_;
    for (int a = 0; a < count; ++a) {
      const int j = perm_[idx[a]];
      w_[j] = val[a];
      f = std::min(f, j);
    }
    double alpha = 1;
    bool ok = true;
    for (int j = f; j != -1; j = parent_[j]) {
      const double p = w_[j];
      w_[j] = 0;
      if (p == 0 || !ok) continue;
      const double a_new = alpha + sigma * p * p / D_[j];
      if (!(a_new > 0)) {
        ok = false;
        continue;
      }
      // a downdate that cancels a pivot to below 1e-8 of itself (the last free path of a hard
      // row) loses its digits: refactorise instead
      if (a_new < 1e-8 * alpha) {
        ok = false;
        continue;
      }
      const double gamma = sigma * p / (a_new * D_[j]);
      D_[j] *= a_new / alpha;
      alpha = a_new;
      for (int q = Lp_[j]; q < Lp_[j + 1]; ++q) {
        const int i = Li_[q];
        w_[i] -= p * Lx_[q];
        Lx_[q] += gamma * w_[i];
      }
    }
    return ok;
  }

 private:
  int n_ = 0;
  std::vector<int> perm_;     ///< old index -> position in the factor
  std::vector<int> Ap_, Ai_;  ///< upper triangle of P M P^T, by columns, rows sorted
  std::vector<double> Ax_;
  std::vector<int> parent_, Lp_, Li_, rp_, row_col_, row_slot_;
  std::vector<double> Lx_, D_, y_, w_;
};

class ActiveSetBackend : public Backend {
 public:
  ActiveSetBackend(DF f, const DistributionOptions& o) : f_(f), opt_(o) {}

  void reset() override {
    free_.clear();
    have_factor_ = false;
    y_prev_.resize(0);
    mult_prev_.resize(0);
    s_prev_ = -1;
  }

  BackendResult solve(const FrameProblem& p, Eigen::VectorXd& T) override {
    BackendResult out;
    p_ = &p;
    nl_ = p.nl();
    ng_ = p.ng();
    if (!samePattern(*p.J)) buildPattern(*p.J);
    if (static_cast<int>(free_.size()) != nl_) {
      free_.assign(nl_, 1);
      atup_.assign(nl_, 0);
    }
    q_.resize(nl_);
    lo0_.resize(nl_);
    for (int i = 0; i < nl_; ++i) lo0_[i] = lowerBound(p, i);
    up0_ = *p.upper;
    // New J: factorise once at the frame's first solve (a stale factor is a poor start).
    have_factor_ = false;
    factor_current_ = false;
    solves_ = 0;
    extended_ = false;
    bool ok = false;
    if (f_ == DF::RelaxedQP || f_ == DF::WeightedSquares) {
      leastSquaresForm(f_, p, h_, c_, w_);
      lo_ = lo0_;
      up_ = up0_;
      setWeights();
      ok = boxQP(T, out, true);
    } else if (f_ == DF::WeightedCubes) {
      w_ = p.w_residual;
      setWeights();
      ok = newtonCubes(T, out);
    } else {
      w_ = p.w_residual;
      setWeights();
      ok = minMax(T, out);
    }
    out.iterations = solves_;
    if (!ok) return out;
    if (p.has_hard) {
      out.row_multiplier.setZero(ng_);
      for (int j = 0; j < ng_; ++j)
        if ((*p.hard)[j]) out.row_multiplier[j] = 2 * mult_[j];
    }
    return out;
  }

 private:
  // ---- the box-constrained least-squares QP -------------------------------------------------
  //   min sum h_i (T_i - c_i)^2 + sum_j Wd_j (r_j + e_j)^2,  lo <= T <= up,
  // Wd = w a_tau (penalised), 0 (ignored: Dinv = 1e100), 1 / delta_j (hard rows; e the shift
  // of the method of multipliers that drives r_j to 0).

  /// Row weights of the frame (after w_ is set): Dinv = 1 / Wd, hard rows delta_j.
  void setWeights() {
    const auto& hard = *p_->hard;
    Dinv_.resize(ng_);
    Wd_.resize(ng_);
    e_.setZero(ng_);
    for (int j = 0; j < ng_; ++j) {
      const double wb = w_ * (*p_->a_tau)[j];
      Dinv_[j] = wb > 1e-100 ? 1 / wb : 1e100;
      Wd_[j] = wb;
    }
    if (!p_->has_hard) return;
    // delta_j = kHardRegularisation x (the row's scale sum_i J_ij^2 / h_i, all paths free):
    // the hard row is a penalty 1 / delta_j, whose shift e is updated until r_j = 0
    // (augmented Lagrangian); a hard row without free paths keeps M positive definite.
    const Eigen::VectorXd hs = hScale();
    const double* jv = p_->J->valuePtr();
    Eigen::VectorXd S = Eigen::VectorXd::Zero(ng_);
    for (int i = 0; i < nl_; ++i)
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a)
        S[pat_inner_[a]] += jv[a] * jv[a] / hs[i];
    const double Smax = std::max(1e-300, S.maxCoeff());
    for (int j = 0; j < ng_; ++j)
      if (hard[j]) {
        Dinv_[j] = kHardRegularisation * std::max(S[j], 1e-12 * Smax);
        Wd_[j] = 1 / Dinv_[j];
        // warm start: the previous frame's multiplier y_j = Wd_j (r_j + e_j)
        if (mult_prev_.size() == ng_) e_[j] = Dinv_[j] * mult_prev_[j];
      }
  }
  /// h of the frame's first QP (for the hard-row scale): the criterion's curvature.
  Eigen::VectorXd hScale() const {
    Eigen::VectorXd hs(nl_);
    for (int i = 0; i < nl_; ++i) {
      const double F = (*p_->F_max)[i], a = (*p_->a_f)[i];
      if (f_ == DF::RelaxedQP)
        hs[i] = a;
      else if (f_ == DF::MinMax && (*p_->criterion)[i])
        hs[i] = p_->minmax_quadratic / (F * F);
      else
        hs[i] = a / (F * F);
    }
    return hs;
  }

  /// Fixed value of a bound path.
  double boundValue(int i) const { return atup_[i] ? up_[i] : lo_[i]; }
  bool pinned(int i) const { return !(lo_[i] < up_[i]); }  // lo == up: never free

  /// Brings the state in line with the bounds (a free path stays free; a bound path moves with
  /// its bound; pinned paths fixed).
  void normaliseState() {
    for (int i = 0; i < nl_; ++i) {
      if (pinned(i)) {
        free_[i] = 0;
        atup_[i] = 0;
      } else if (!free_[i]) {
        if (atup_[i] && !std::isfinite(up_[i])) free_[i] = 1;
        if (!atup_[i] && !std::isfinite(lo_[i])) free_[i] = 1;
      }
      if (free_[i]) atup_[i] = 0;
    }
  }

  /// Solves the box QP for the current h_, c_, lo_, up_, warm-started from the state; the hard
  /// rows by shifted-penalty (augmented Lagrangian) passes. T = the solution. `accept`: own KKT
  /// test and a long-double retry (the final QP of a frame).
  bool boxQP(Eigen::VectorXd& T, BackendResult& out, bool accept) {
    hinv_ = h_.cwiseInverse();
    qp_start_ = solves_;  // max_iterations bounds the solves of each QP
    normaliseState();
    double last_hard = HUGE_VAL;
    hard_met_ = true;
    for (int attempt = 0; attempt < 2; ++attempt) {
      for (int al = 0; al < kMaxMultiplierPasses; ++al) {
        bool converged = false;
        if (!activeSet(T, out, converged)) return false;
        if (!converged) {
          out.status.code = StatusCode::IterationLimit;
          out.status.message =
              "active set: no convergence after " + std::to_string(solves_) + " solves";
          free_.clear();
          return false;
        }
        if (!p_->has_hard) break;
        // r (without the shift) on the hard rows; e += r
        residual(T, r_);
        double worst = 0, tscale = 1 + p_->tau->cwiseAbs().maxCoeff();
        for (int j = 0; j < ng_; ++j)
          if ((*p_->hard)[j]) worst = std::max(worst, std::abs(r_[j]));
        hard_met_ = worst <= 1e-9 * (1 + p_->tau->norm());  // the distributor: 1e-8 (1 + |tau|)
        // met, or no progress (infeasible: the paths at the rows are at their bounds)
        if (worst <= 1e-13 * tscale || worst > 0.9 * last_hard) break;
        last_hard = worst;
        for (int j = 0; j < ng_; ++j)
          if ((*p_->hard)[j]) e_[j] += r_[j];
      }
      // multipliers of the frame: y = Wd (r + e)
      residual(T, r_);
      mult_.resize(ng_);
      for (int j = 0; j < ng_; ++j) mult_[j] = Wd_[j] * (r_[j] + e_[j]);
      if (!accept) break;
      if (kktResidual(T) <= std::max(1e-12, 10 * opt_.tolerance) || attempt == 1) break;
      have_factor_ = false;
      extended_ = true;
    }
    mult_prev_ = mult_;
    out.status.code = StatusCode::Ok;
    return true;
  }

  /// r = tau + J^T T (no shift).
  void residual(const Eigen::VectorXd& T, Eigen::VectorXd& r) const {
    const double* jv = p_->J->valuePtr();
    r = *p_->tau;
    for (int i = 0; i < nl_; ++i)
      if (T[i] != 0)
        for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) r[pat_inner_[a]] += jv[a] * T[i];
  }

  /// PDAS, then the primal fall-back. Returns false on a numerical failure (out filled).
  bool activeSet(Eigen::VectorXd& T, BackendResult& out, bool& converged) {
    converged = false;
    const int pdas_limit = 30;
    for (int it = 0; it < pdas_limit && solves_ - qp_start_ < opt_.max_iterations; ++it) {
      if (!solveFree(T, out)) return false;
      gradientHalf(T, q_);
      // a bound violation is fixed at once (no tolerance: clamping a small violation later
      // would break stationarity by H_ii |dT_i|); a bound is released only for a clearly
      // wrong-signed multiplier, so degenerate paths cannot cycle.
      const double sG = 1e-13 * gradScale();
      int changes = 0;
      for (int i = 0; i < nl_; ++i) {
        if (pinned(i)) continue;
        if (free_[i]) {
          if (T[i] < lo_[i]) {
            free_[i] = 0;
            atup_[i] = 0;
            ++changes;
          } else if (T[i] > up_[i]) {
            free_[i] = 0;
            atup_[i] = 1;
            ++changes;
          }
        } else if (atup_[i] ? q_[i] > sG : q_[i] < -sG) {
          free_[i] = 1;
          atup_[i] = 0;
          ++changes;
        }
      }
      if (changes == 0) {
        converged = true;
        return true;
      }
      factor_current_ = false;
    }
    // monotone primal active set from the feasible projection
    factor_current_ = false;
    for (int i = 0; i < nl_; ++i) {
      if (pinned(i)) {
        T[i] = lo_[i];
        continue;
      }
      if (T[i] <= lo_[i]) {
        T[i] = lo_[i];
        free_[i] = 0;
        atup_[i] = 0;
      } else if (T[i] >= up_[i]) {
        T[i] = up_[i];
        free_[i] = 0;
        atup_[i] = 1;
      } else {
        free_[i] = 1;
        atup_[i] = 0;
      }
    }
    x_ = T;
    while (solves_ - qp_start_ < opt_.max_iterations) {
      if (!solveFree(T, out)) return false;  // T = solution on the free set
      double alpha = 1;
      int block = -1;
      for (int i = 0; i < nl_; ++i) {
        if (!free_[i]) continue;
        double a = 1;
        if (T[i] < lo_[i])
          a = (x_[i] - lo_[i]) / (x_[i] - T[i]);
        else if (T[i] > up_[i])
          a = (up_[i] - x_[i]) / (T[i] - x_[i]);
        if (a < alpha) {
          alpha = a;
          block = i;
        }
      }
      if (block >= 0) {
        x_ += alpha * (T - x_);
        for (int i = 0; i < nl_; ++i) {
          if (!free_[i]) continue;
          if (x_[i] <= lo_[i] || (i == block && T[i] < lo_[i])) {
            x_[i] = lo_[i];
            free_[i] = 0;
            atup_[i] = 0;
          } else if (x_[i] >= up_[i] || (i == block && T[i] > up_[i])) {
            x_[i] = up_[i];
            free_[i] = 0;
            atup_[i] = 1;
          }
        }
        factor_current_ = false;
        continue;
      }
      x_ = T;
      gradientHalf(T, q_);
      const double sG = 1e-13 * gradScale();
      int worst = -1;
      double most = sG;
      for (int i = 0; i < nl_; ++i) {
        if (free_[i] || pinned(i)) continue;
        const double v = atup_[i] ? q_[i] : -q_[i];
        if (v > most) {
          most = v;
          worst = i;
        }
      }
      if (worst < 0) {
        converged = true;
        return true;
      }
      free_[worst] = 1;
      atup_[worst] = 0;
      factor_current_ = false;
    }
    T = x_;
    return true;
  }

  bool samePattern(const SparseMatrixRM& J) const {
    if (J.rows() != pat_rows_ || J.cols() != pat_cols_ || J.nonZeros() != pat_nnz_ ||
        !J.isCompressed())
      return false;
    return std::memcmp(J.outerIndexPtr(), pat_outer_.data(), sizeof(int) * (J.rows() + 1)) == 0 &&
           std::memcmp(J.innerIndexPtr(), pat_inner_.data(), sizeof(int) * J.nonZeros()) == 0;
  }

  void buildPattern(const SparseMatrixRM& Jin) {
    SparseMatrixRM J = Jin;
    J.makeCompressed();
    pat_rows_ = J.rows();
    pat_cols_ = J.cols();
    pat_nnz_ = J.nonZeros();
    pat_outer_.assign(J.outerIndexPtr(), J.outerIndexPtr() + J.rows() + 1);
    pat_inner_.assign(J.innerIndexPtr(), J.innerIndexPtr() + J.nonZeros());
    // sparse LDL^T when its factor has fewer than a third of the entries of a dense
    // triangle (measured cross-over of the two on this build; the dense factor runs in
    // blocked, vectorised kernels)
    const long nnz_L = ldl_.analyse(ng_, pat_outer_, pat_inner_);
    sparse_ = nnz_L < 0.33 * 0.5 * double(ng_) * (ng_ - 1);
    if (sparse_) {
      mslot_start_.assign(pat_rows_ + 1, 0);
      mslot_.clear();
      for (Eigen::Index i = 0; i < pat_rows_; ++i) {
        for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a)
          for (int b = a; b < pat_outer_[i + 1]; ++b)
            mslot_.push_back(ldl_.slot(pat_inner_[a], pat_inner_[b]));
        mslot_start_[i + 1] = static_cast<int>(mslot_.size());
      }
      dslot_.resize(ng_);
      for (int j = 0; j < ng_; ++j) dslot_[j] = ldl_.diagonalSlot(j);
      M_.resize(0, 0);
    } else {
      M_.setZero(ng_, ng_);
      llt_ = Eigen::LLT<Eigen::MatrixXd>(ng_);
    }
    have_factor_ = false;
    y_prev_.resize(0);
    free_.clear();
  }

  /// Forms M for the current free set (lower triangle) and factorises it.
  bool factorise(BackendResult& out) {
    const double* jv = p_->J->valuePtr();
    if (sparse_) {
      std::vector<double>& mv = ldl_.values();
      std::fill(mv.begin(), mv.end(), 0.0);
      for (int i = 0; i < nl_; ++i) {
        if (!free_[i]) continue;
        const double s = hinv_[i];
        const int* slot = mslot_.data() + mslot_start_[i];
        for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) {
          const double va = s * jv[a];
          for (int b = a; b < pat_outer_[i + 1]; ++b) mv[*slot++] += va * jv[b];
        }
      }
      for (int j = 0; j < ng_; ++j) mv[dslot_[j]] += Dinv_[j];
      return factorised(ldl_.factorise(), "sparse LDL^T", out);
    }
    M_.triangularView<Eigen::Lower>().setZero();
    double* mv = M_.data();
    for (int i = 0; i < nl_; ++i) {
      if (!free_[i]) continue;
      const double s = hinv_[i];
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) {
        const double va = s * jv[a];
        const int ca = pat_inner_[a];
        for (int b = pat_outer_[i]; b < pat_outer_[i + 1]; ++b) {
          const int cb = pat_inner_[b];
          if (cb >= ca) mv[cb + static_cast<size_t>(ca) * ng_] += va * jv[b];  // (row cb, col ca)
        }
      }
    }
    for (int j = 0; j < ng_; ++j) M_(j, j) += Dinv_[j];
    llt_.compute(M_);
    return factorised(llt_.info() == Eigen::Success, "Cholesky", out);
  }

  /// Bookkeeping after a factorisation of M (`kind` names it in the failure reason).
  bool factorised(bool ok, const char* kind, BackendResult& out) {
    ++factorisations_total_;
    if (!ok) {
      out.status.code = StatusCode::NumericalFailure;
      out.status.message =
          std::string("active set: ") + kind + " factorisation of W^-1 + J_F^T H^-1 J_F failed";
      out.iterations = solves_;
      reset();
      return false;
    }
    have_factor_ = true;
    factor_current_ = true;
    factor_free_ = free_;
    return true;
  }

  /// Solves M y = b for the current free set. The factor of the frame is brought up to date
  /// by rank-one updates / downdates, one per path whose free/bound state changed since it was
  /// computed (O(N_G^2) each), or recomputed when more than kMaxUpdates paths changed or a
  /// downdate fails.
  bool solveM(const Eigen::VectorXd& b, Eigen::VectorXd& y, BackendResult& out) {
    // more changes than this refactorise (dense: an update costs ~N_G^2, a factorisation
    // ~N_G^3/3; sparse: an update touches one elimination-tree path)
    const int kMaxUpdates = sparse_ ? 64 : 24;
    ++solves_;
    if (!have_factor_ && !factorise(out)) return false;
    if (!factor_current_) {
      int changed = 0;
      for (int i = 0; i < nl_; ++i) changed += free_[i] != factor_free_[i];
      bool ok = changed <= kMaxUpdates;
      const double* jv = p_->J->valuePtr();
      // updates (paths entering F) before downdates (leaving): the intermediate matrices
      // stay as well conditioned as possible
      for (int pass = 0; pass < 2 && ok; ++pass)
        for (int i = 0; i < nl_ && ok; ++i) {
          if (free_[i] == factor_free_[i] || free_[i] != (pass == 0)) continue;
          const double s = std::sqrt(hinv_[i]);
          if (sparse_) {
            const int len = pat_outer_[i + 1] - pat_outer_[i];
            upd_val_.resize(len);
            for (int a = 0; a < len; ++a) upd_val_[a] = s * jv[pat_outer_[i] + a];
            ok = ldl_.rankOne(pat_inner_.data() + pat_outer_[i], upd_val_.data(), len,
                              free_[i] ? 1.0 : -1.0);
          } else {
            vec_.setZero(ng_);
            for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) vec_[pat_inner_[a]] = s * jv[a];
            llt_.rankUpdate(vec_, free_[i] ? 1.0 : -1.0);
            ok = llt_.info() == Eigen::Success;
          }
          ++cg_total_;
          factor_free_[i] = free_[i];
        }
      if (!ok) {
        ++cg_fail_;
        if (!factorise(out)) return false;
      }
      factor_current_ = true;
    }
    if (sparse_)
      ldl_.solve(b, y);
    else
      y = llt_.solve(b);
    return true;
  }


  /// Solves the equality-constrained problem on the free set into T (bound paths at their
  /// bound values).
  bool solveFree(Eigen::VectorXd& T, BackendResult& out) {
    const double* jv = p_->J->valuePtr();
    // rhs = tau + e + J_A^T T_A + J_F^T c_F
    rhs_ = *p_->tau + e_;
    for (int i = 0; i < nl_; ++i) {
      const double v = free_[i] ? c_[i] : boundValue(i);
      if (v != 0)
        for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) rhs_[pat_inner_[a]] += jv[a] * v;
    }
    if (y_prev_.size() == ng_)
      y_ = y_prev_;
    else
      y_.setZero(ng_);
    if (!solveM(rhs_, y_, out)) return false;
    y_prev_ = y_;
    for (int i = 0; i < nl_; ++i) {
      if (!free_[i]) {
        T[i] = boundValue(i);
        continue;
      }
      double jy = 0;
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) jy += jv[a] * y_[pat_inner_[a]];
      T[i] = c_[i] - hinv_[i] * jy;
    }
    // iterative refinement of  h_F (T_F - c_F) + J_F Wd (r + e) = 0  :
    // dT_F = -(H + J_F W J_F^T)^-1 q_F = -(u - H^-1 J_F M^-1 J_F^T u),  u = H^-1 q_F
    // Stops at 1e-12 of the gradient scale, or when a pass gains less than 2x (the floor set
    // by T's own rounding, about eps H_ii |T_i|).
    double last = HUGE_VAL;
    for (int pass = 0; pass < 8; ++pass) {
      gradientHalf(T, q_);
      double worst = 0;
      for (int i = 0; i < nl_; ++i)
        if (free_[i]) worst = std::max(worst, std::abs(q_[i]));
      if (worst <= 1e-12 * gradScale() || worst > 0.5 * last) break;
      last = worst;
      rhs_.setZero();
      for (int i = 0; i < nl_; ++i) {
        if (!free_[i]) continue;
        const double u = hinv_[i] * q_[i];
        for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) rhs_[pat_inner_[a]] += jv[a] * u;
      }
      dy_.setZero(ng_);
      if (!solveM(rhs_, dy_, out)) return false;
      for (int i = 0; i < nl_; ++i) {
        if (!free_[i]) continue;
        double jy = 0;
        for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) jy += jv[a] * dy_[pat_inner_[a]];
        T[i] -= hinv_[i] * (q_[i] - jy);
      }
    }
    return true;
  }

  /// q = gradient / 2 = h (T - c) + J Wd (r + e), r = tau + J^T T; also keeps its scale terms.
  /// r is a small difference of large torques; its rounding in double is within the KKT
  /// measure's scale (which holds the terms summed), so the refinement runs in double. If a
  /// frame is not accepted, it is redone with r and J B r accumulated in long double
  /// (mixed-precision iterative refinement, reaching KKT residuals below w |J|^2 eps).
  void gradientHalf(const Eigen::VectorXd& T, Eigen::VectorXd& q) {
    if (extended_)
      gradientHalfT<long double>(T, q, rl_);
    else
      gradientHalfT<double>(T, q, rd_);
  }
  template <class A>
  void gradientHalfT(const Eigen::VectorXd& T, Eigen::VectorXd& q, std::vector<A>& r) {
    const double* jv = p_->J->valuePtr();
    r.assign(ng_, A(0));
    for (int i = 0; i < nl_; ++i) {
      const A t = T[i];
      if (t == 0) continue;
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) r[pat_inner_[a]] += jv[a] * t;
    }
    for (int j = 0; j < ng_; ++j)
      r[j] = (r[j] + (*p_->tau)[j] + static_cast<A>(e_[j])) * static_cast<A>(Wd_[j]);
    scale_res_ = 0;
    scale_dev_ = 0;
    for (int i = 0; i < nl_; ++i) {
      A s = 0;
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) s += jv[a] * r[pat_inner_[a]];
      const A d = static_cast<A>(h_[i]) * (static_cast<A>(T[i]) - c_[i]);
      scale_res_ = std::max(scale_res_, std::abs(static_cast<double>(s)));
      scale_dev_ = std::max(scale_dev_, std::abs(static_cast<double>(d)));
      q[i] = static_cast<double>(s + d);
    }
  }
  double gradScale() const { return std::max({1.0, scale_res_, scale_dev_}); }

  /// Natural KKT residual of the current QP (two-sided bounds), relative to gradScale and the
  /// terms summed in Wd (tau + J^T T), whose rounding bounds attainable stationarity.
  double kktResidual(const Eigen::VectorXd& T) {
    gradientHalf(T, q_);
    const double* jv = p_->J->valuePtr();
    cg_r_ = p_->tau->cwiseAbs();
    for (int i = 0; i < nl_; ++i)
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a)
        cg_r_[pat_inner_[a]] += std::abs(jv[a] * T[i]);
    double terms = gradScale();
    for (int i = 0; i < nl_; ++i) {
      double t = 0;
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a)
        if (!(*p_->hard)[pat_inner_[a]]) t += std::abs(jv[a]) * Wd_[pat_inner_[a]] * cg_r_[pat_inner_[a]];
      terms = std::max(terms, t);
    }
    double worst = 0;
    for (int i = 0; i < nl_; ++i) {
      double hii = h_[i];
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a)
        if (!(*p_->hard)[pat_inner_[a]]) hii += Wd_[pat_inner_[a]] * jv[a] * jv[a];
      const double g = q_[i];
      double e = g > 0 ? std::min(g, hii * std::max(0.0, T[i] - lo_[i]))
                       : std::min(-g, hii * std::max(0.0, up_[i] - T[i]));
      worst = std::max(worst, e);
    }
    return worst / terms;
  }

  // ---- WeightedCubes: Newton outer iterations ----------------------------------------------
  /// min sum_C a |x|^3 + sum_D a x^2 + w sum b r^2 on the box. Each iteration minimises the
  /// second-order model (exact in the quadratic parts; curvature of |x|^3 floored at
  /// 6 a kCubeFloor / F^2) with the box QP warm-started from the last free set, then a
  /// backtracking (Armijo) line search on the true objective. Converged when a full step
  /// changes no activation x by more than kNewtonStep.
  double cubesObjective(const Eigen::VectorXd& T) {
    residual(T, r_);
    double v = 0;
    for (int j = 0; j < ng_; ++j) v += Wd_[j] * r_[j] * r_[j] * !(*p_->hard)[j];
    for (int i = 0; i < nl_; ++i) {
      const double x = (T[i] - (*p_->T_s)[i]) / (*p_->F_max)[i], a = (*p_->a_f)[i];
      v += (*p_->criterion)[i] ? a * std::abs(x) * x * x : a * x * x;
    }
    return v;
  }
  bool newtonCubes(Eigen::VectorXd& T, BackendResult& out) {
    const auto& Ts = *p_->T_s;
    const auto& F = *p_->F_max;
    const auto& af = *p_->a_f;
    const auto& crit = *p_->criterion;
    lo_ = lo0_;
    up_ = up0_;
    h_.resize(nl_);
    c_.resize(nl_);
    for (int i = 0; i < nl_; ++i) T[i] = std::min(std::max(T[i], lo_[i]), up_[i]);
    Eigen::VectorXd Tq(nl_), d(nl_);
    double fT = HUGE_VAL, f_before = HUGE_VAL;
    for (int k = 0; k < kMaxNewton; ++k) {
      for (int i = 0; i < nl_; ++i) {
        const double F2 = F[i] * F[i];
        if (!crit[i]) {
          h_[i] = af[i] / F2;
          c_[i] = Ts[i];
          continue;
        }
        const double x = (T[i] - Ts[i]) / F[i];
        const double d1 = 3 * af[i] * x * std::abs(x) / F[i];
        const double d2 = 6 * af[i] * std::max(std::abs(x), kCubeFloor) / F2;
        h_[i] = 0.5 * d2;
        c_[i] = T[i] - d1 / d2;
      }
      have_factor_ = false;
      factor_current_ = false;
      Tq = T;
      if (!boxQP(Tq, out, false)) return false;
      if (!hard_met_) {  // the model's QP cannot balance the hard rows: neither can the problem
        T = Tq;
        out.status.code = StatusCode::Infeasible;
        out.status.message = "active set (weighted cubes): hard rows cannot be balanced";
        return true;
      }
      d = Tq - T;
      double alpha = 1;
      if (k > 0) {  // the first step reaches the hard rows' balance: always taken
        // Armijo on the true objective (the model is exact on the quadratic parts)
        residual(T, r_);
        double slope = 0;
        const double* jv = p_->J->valuePtr();
        for (int i = 0; i < nl_; ++i) {
          if (d[i] == 0) continue;
          const double x = (T[i] - Ts[i]) / F[i];
          double g = crit[i] ? 3 * af[i] * x * std::abs(x) / F[i] : 2 * af[i] * x / F[i];
          for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) {
            const int j = pat_inner_[a];
            if (!(*p_->hard)[j]) g += 2 * Wd_[j] * jv[a] * r_[j];
          }
          slope += g * d[i];
        }
        for (int ls = 0; ls < 30; ++ls) {
          const double fn = cubesObjective(T + alpha * d);
          if (fn <= fT + 1e-4 * alpha * std::min(0.0, slope) + 1e-15 * std::abs(fT)) {
            fT = fn;
            break;
          }
          alpha *= 0.5;
        }
      }
      T += alpha * d;
      if (k == 0) fT = cubesObjective(T);
      double step = 0;
      for (int i = 0; i < nl_; ++i) step = std::max(step, std::abs(d[i]) / F[i]);
      bool done = alpha == 1 && step <= kNewtonStep;
      const double decrease = f_before - fT;
      f_before = fT;
      if (alpha == 1 && !done && k > 0 && decrease <= 1e-12 * std::abs(fT)) {
        // or stationary enough: the KKT measure of the distributor (docs/force-distribution.md)
        rho_.setZero(ng_);
        for (int j = 0; j < ng_; ++j)
          if ((*p_->hard)[j]) rho_[j] = 2 * mult_[j];
        done = frameMetrics(f_, *p_, Tq, &rho_).kkt <= std::max(1e-12, opt_.tolerance);
      }
      if (done) {
        // final pass: the QP of the converged model (exact stationarity in it) is the answer
        T = Tq;
        out.status.code = StatusCode::Ok;
        newton_last_ = k + 1;
        return true;
      }
    }
    out.status.code = StatusCode::IterationLimit;
    out.status.message = "active set (weighted cubes): Newton did not converge in " +
                         std::to_string(kMaxNewton) + " iterations";
    free_.clear();
    return false;
  }

  // ---- MinMax: 1-D convex search on s -------------------------------------------------------
  /// phi(s) = s + Q(s), Q(s) = min of eps sum_C x^2 + sum_D a x^2 + w sum b r^2 over the box
  /// with |x_i| <= s on criterion paths: convex, C^1, phi'(s) = 1 - sum of the s-bound
  /// multipliers (F_i |g_i| of the criterion paths held by s). The root of phi' (monotone,
  /// piecewise linear) is bracketed from the previous frame's s and found by Illinois
  /// regula falsi; each Q(s) is the warm-started box QP (same h: the factor is kept and updated).
  void setMinMaxBox(double s) {
    const auto& Ts = *p_->T_s;
    const auto& F = *p_->F_max;
    for (int i = 0; i < nl_; ++i) {
      if (!(*p_->criterion)[i]) continue;
      lo_[i] = std::max(lo0_[i], Ts[i] - s * F[i]);
      up_[i] = std::min(up0_[i], Ts[i] + s * F[i]);
      if (up_[i] < lo_[i]) up_[i] = lo_[i];
    }
  }
  /// phi'(s) at the QP solution T of box(s); -inf if the hard rows cannot be balanced with
  /// |x| <= s (s below the feasible range: the hard rows' shifts are then restored).
  double minMaxSlope(double s, Eigen::VectorXd& T, BackendResult& out, bool& ok) {
    setMinMaxBox(s);
    e_saved_ = e_;
    ok = boxQP(T, out, false);
    if (!ok) return 0;
    if (!hard_met_) {
      e_ = e_saved_;
      return -HUGE_VAL;
    }
    gradientHalf(T, q_);
    const auto& Ts = *p_->T_s;
    const auto& F = *p_->F_max;
    double mu = 0;
    for (int i = 0; i < nl_; ++i) {
      if (!(*p_->criterion)[i] || free_[i]) continue;
      const double g = 2 * q_[i];
      if (atup_[i] && up_[i] <= Ts[i] + s * F[i] && up_[i] < up0_[i]) mu += std::max(0.0, -g) * F[i];
      if (!atup_[i] && lo_[i] >= Ts[i] - s * F[i] && lo_[i] > lo0_[i]) mu += std::max(0.0, g) * F[i];
    }
    return 1 - mu;
  }
  bool minMax(Eigen::VectorXd& T, BackendResult& out) {
    const auto& Ts = *p_->T_s;
    const auto& F = *p_->F_max;
    h_ = hScale();
    c_ = Ts;
    lo_ = lo0_;
    up_ = up0_;
    double s_min = 0, s_warm = 0;
    for (int i = 0; i < nl_; ++i)
      if ((*p_->criterion)[i]) {
        s_min = std::max({s_min, (lo0_[i] - Ts[i]) / F[i], (Ts[i] - up0_[i]) / F[i]});
        s_warm = std::max(s_warm, std::abs(T[i] - Ts[i]) / F[i]);
      }
    double s = s_prev_ > 0 ? s_prev_ : (s_warm > 0 ? s_warm : 0.1);
    s = std::max(s, s_min);
    bool ok = true;
    int evals = 0;
    auto eval = [&](double at, Eigen::VectorXd& Tv) {
      ++evals;
      return minMaxSlope(at, Tv, out, ok);
    };
    double d = eval(s, T);
    if (!ok) return false;
    const double tol = kMinMaxSlope;
    // bracket [sa, sb]: phi'(sa) < 0 (or infeasible), phi'(sb) >= 0
    double sa = -1, da = -HUGE_VAL, sb = -1, db = 0;
    Eigen::VectorXd Tb = T;
    if (d < 0) {
      sa = s, da = d;
    } else {
      sb = s, db = d, Tb = T;
    }
    while (std::abs(d) > tol && evals < kMaxMinMax && (sa < 0 || sb < 0)) {
      if (sb < 0) {
        s = 2 * s + 1e-3;
      } else {
        if (s <= s_min + 1e-12) break;  // phi' >= 0 at the smallest admissible s: the optimum
        s = std::max(s_min, 0.5 * s);
      }
      d = eval(s, T);
      if (!ok) return false;
      if (d < 0) {
        sa = s, da = d;
      } else {
        sb = s, db = d, Tb = T;
      }
    }
    int side = 0;
    while (std::abs(d) > tol && sa >= 0 && sb >= 0 && sb - sa > 1e-13 * (1 + sb) &&
           evals < kMaxMinMax) {
      // regula falsi (Illinois) where phi'(sa) is finite, bisection while sa is infeasible
      s = std::isfinite(da) ? sb - db * (sb - sa) / (db - da) : 0.5 * (sa + sb);
      if (!(s > sa && s < sb)) s = 0.5 * (sa + sb);
      T = Tb;
      d = eval(s, T);
      if (!ok) return false;
      if (d < 0) {
        sa = s, da = d;
        if (side == -1) db *= 0.5;
        side = -1;
      } else {
        sb = s, db = d, Tb = T;
        if (side == 1 && std::isfinite(da)) da *= 0.5;
        side = 1;
      }
    }
    // the answer: the last point on the feasible side (phi' >= 0), or the root itself
    if (d < 0 && sb >= 0 && !(std::abs(d) <= tol)) {
      s = sb;
      d = db;
      T = Tb;
      setMinMaxBox(s);
    }
    if (!std::isfinite(d)) {  // never balanced: infeasible, or the multipliers too slow
      out.status.code = StatusCode::NotConverged;
      out.status.message =
          "active set (min-max): the hard rows were not balanced to 1e-9 (1 + |tau|) at any s "
          "tried (infeasible, or slow multiplier convergence; use ipopt for this frame)";
      s_prev_ = -1;
      return true;
    }
    minmax_last_ = evals;
    const bool converged = std::abs(d) <= tol || (sa >= 0 && sb - sa <= 1e-13 * (1 + sb)) ||
                           (s <= s_min + 1e-12 && d >= 0);
    if (!converged) {
      out.status.code = StatusCode::IterationLimit;
      out.status.message = "active set (min-max): search on s stopped after " +
                           std::to_string(evals) + " QPs with phi'(s) = " + std::to_string(d);
      s_prev_ = -1;
      return true;  // T = last iterate (finite)
    }
    s_prev_ = s;
    out.status.code = StatusCode::Ok;
    return true;
  }

  static constexpr double kHardRegularisation = 1e-9;
  static constexpr int kMaxMultiplierPasses = 60;
  static constexpr double kCubeFloor = 1e-2;
  static constexpr double kNewtonStep = 1e-10;
  static constexpr int kMaxNewton = 60;
  static constexpr double kMinMaxSlope = 1e-8;
  static constexpr int kMaxMinMax = 80;

  DF f_;
  DistributionOptions opt_;
  const FrameProblem* p_ = nullptr;
  int nl_ = 0, ng_ = 0;
  // pattern of J
  Eigen::Index pat_rows_ = -1, pat_cols_ = -1, pat_nnz_ = -1;
  std::vector<int> pat_outer_, pat_inner_;
  // dual system and its (possibly stale) factor
  Eigen::MatrixXd M_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  bool sparse_ = false;
  SparseLdl ldl_;
  std::vector<int> mslot_start_, mslot_, dslot_;  ///< per path: slots of its pairs in M
  std::vector<double> upd_val_;
  bool have_factor_ = false, factor_current_ = false;
  int solves_ = 0, newton_last_ = 0, minmax_last_ = 0;
  long factorisations_total_ = 0, cg_total_ = 0, cg_fail_ = 0;
  // per frame
  Eigen::VectorXd h_, hinv_, c_, Dinv_, Wd_, e_, rhs_, y_, y_prev_, dy_, q_, x_, r_;
  Eigen::VectorXd lo0_, up0_, lo_, up_, mult_, mult_prev_;
  Eigen::VectorXd cg_r_, vec_;
  std::vector<char> factor_free_;  ///< free set the current factor was computed for
  std::vector<long double> rl_;
  std::vector<double> rd_;
  bool extended_ = false;  ///< long-double residuals (the retry of a frame not accepted)
  bool hard_met_ = true;   ///< the last box QP balanced its hard rows
  int qp_start_ = 0;       ///< solves_ at the start of the current box QP
  Eigen::VectorXd e_saved_, rho_;
  double w_ = 0, scale_res_ = 0, scale_dev_ = 0, s_prev_ = -1;
  std::vector<char> free_;  ///< warm-start state: 1 = free, 0 = at a bound
  std::vector<char> atup_;  ///< bound paths: 1 = at the upper bound, 0 = at the lower
};

}  // namespace


std::unique_ptr<Backend> makeActiveSetBackend(DistributionFormulation f,
                                              const DistributionOptions& o) {
  return std::make_unique<ActiveSetBackend>(f, o);
}

}  // namespace somato::distribution
