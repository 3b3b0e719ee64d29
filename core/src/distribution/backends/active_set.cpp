// somato's fast solver for the bound-constrained least-squares forms (RelaxedQP and
// WeightedSquares):   min  sum_i h_i (T_i - c_i)^2 + w sum_j b_j r_j^2,  r = tau + J^T T,
//                     T_i >= 0 for pull-only paths.
// On a free set F (the others at their bound T = 0) the stationarity conditions are solved in
// dual form: with y = w B r (N_G),
//     M y = tau + J_F^T c_F,   M = W^-1 + J_F^T H_F^-1 J_F,   T_F = c_F - H_F^-1 J_F y,
// W = w B, H = diag(h): an N_G x N_G SPD system. Its sparsity pattern (all paths free) is
// fixed by J's; after an approximate-minimum-degree ordering the factor of human53's M has
// 7 % of the entries of a dense triangle, the synthetic human-sized model's about 75 %. So M
// is factorised either as a sparse LDL^T on the fixed symbolic pattern of all paths free
// (bound paths are explicit zeros; up-looking, Davis's LDL) or as a dense Cholesky, whichever
// the symbolic count says is cheaper. It is formed and factorised once per frame; the
// active-set changes within the frame are applied to that factor as rank-one updates and
// downdates (a path entering / leaving F adds / removes j_i j_i^T / h_i): O(N_G^2) dense,
// along the elimination-tree path of the path's first DOF for the sparse factor.
// The free set is found by a primal-dual active-set iteration (Hintermueller-Ito-Kunisch)
// warm-started from the previous frame's set, with a monotone primal active-set method as
// fall-back if it does not settle. Each solution is polished by iterative refinement of the
// primal stationarity with a long-double residual.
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
  }

  BackendResult solve(const FrameProblem& p, Eigen::VectorXd& T) override {
    BackendResult out;
    p_ = &p;
    nl_ = p.nl();
    ng_ = p.ng();
    if (!samePattern(*p.J)) buildPattern(*p.J);
    leastSquaresForm(f_, p, h_, c_, w_);
    hinv_ = h_.cwiseInverse();
    Dinv_.resize(ng_);
    for (int j = 0; j < ng_; ++j) {
      const double wb = w_ * (*p.a_tau)[j];
      Dinv_[j] = wb > 1e-100 ? 1 / wb : 1e100;
    }
    if (static_cast<int>(free_.size()) != nl_) free_.assign(nl_, 1);
    q_.resize(nl_);
    tmp_l_.resize(nl_);
    const auto& pull = *p.pull;
    for (int i = 0; i < nl_; ++i)
      if (!pull[i]) free_[i] = 1;
    // New J: factorise once at the frame's first solve. A stale factor from the previous frame
    // is a poor preconditioner when w |J|^2 / h is large (measured: CG stalls near 1e-7), while
    // within the frame the active-set changes are low-rank and CG on the current factor
    // converges in a few iterations.
    have_factor_ = false;
    factor_current_ = false;
    solves_ = 0;

    extended_ = false;
    for (int attempt = 0; attempt < 2; ++attempt) {
      bool converged = false;
      if (!activeSet(T, out, converged)) return out;
      out.iterations = solves_;
      if (!converged) {
        out.status.code = StatusCode::IterationLimit;
        out.status.message =
            "active set: no convergence after " + std::to_string(solves_) + " solves";
        free_.clear();
        return out;
      }
      for (int i = 0; i < nl_; ++i)
        if (pull[i] && T[i] < 0) T[i] = 0;
      // own acceptance test on the natural KKT residual; a stale preconditioner that left
      // the answer short is replaced by a fresh factorisation and the frame solved again.
      if (kktResidual(T) <= std::max(1e-12, 10 * opt_.tolerance) || attempt == 1) break;
      have_factor_ = false;
      extended_ = true;
      ++accept_fail_;
    }
    out.status.code = StatusCode::Ok;
    return out;
  }

 private:
  // counters over the distributor's life (for tuning; not reported): rank updates, refactor-
  // isations forced by too many changes or a failed downdate, rejected solves
  long cg_total_ = 0, cg_fail_ = 0, accept_fail_ = 0, solves_total_ = 0, refine_total_ = 0;
  int pdas_total_ = 0;
  /// PDAS, then the primal fall-back. Returns false on a numerical failure (out filled).
  bool activeSet(Eigen::VectorXd& T, BackendResult& out, bool& converged) {
    const auto& pull = *p_->pull;
    converged = false;
    const int pdas_limit = 30;
    for (int it = 0; it < pdas_limit && solves_ < opt_.max_iterations; ++it) {
      if (!solveFree(T, out)) return false;
      ++pdas_total_;
      gradientHalf(T, q_);
      // a negative tension is fixed at once (no tolerance: clamping a tiny negative free T
      // later would break stationarity by H_ii |T_i|); a bound is released only for a clearly
      // negative multiplier, so degenerate paths (T = 0 and gradient 0) cannot cycle.
      const double sG = 1e-13 * gradScale();
      int changes = 0;
      for (int i = 0; i < nl_; ++i) {
        if (!pull[i]) continue;
        if (free_[i] && T[i] < 0) {
          free_[i] = 0;
          ++changes;
        } else if (!free_[i] && q_[i] < -sG) {
          free_[i] = 1;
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
    for (int i = 0; i < nl_; ++i)
      if (pull[i]) {
        if (T[i] <= 0) {
          T[i] = 0;
          free_[i] = 0;
        } else
          free_[i] = 1;
      }
    x_ = T;
    while (solves_ < opt_.max_iterations) {
      if (!solveFree(T, out)) return false;  // T = solution on the free set
      double alpha = 1;
      int block = -1;
      for (int i = 0; i < nl_; ++i)
        if (pull[i] && free_[i] && T[i] < 0) {
          const double a = x_[i] / (x_[i] - T[i]);
          if (a < alpha) {
            alpha = a;
            block = i;
          }
        }
      if (block >= 0) {
        x_ += alpha * (T - x_);
        for (int i = 0; i < nl_; ++i)
          if (pull[i] && free_[i] && (x_[i] <= 0 || i == block)) {
            x_[i] = 0;
            free_[i] = 0;
          }
        factor_current_ = false;
        continue;
      }
      x_ = T;
      gradientHalf(T, q_);
      const double sG = 1e-13 * gradScale();
      int worst = -1;
      double most = -sG;
      for (int i = 0; i < nl_; ++i)
        if (pull[i] && !free_[i] && q_[i] < most) {
          most = q_[i];
          worst = i;
        }
      if (worst < 0) {
        converged = true;
        return true;
      }
      free_[worst] = 1;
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
    ++solves_total_;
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

  /// Solves the equality-constrained problem on the free set into T (T_A = 0).
  bool solveFree(Eigen::VectorXd& T, BackendResult& out) {
    const double* jv = p_->J->valuePtr();
    // rhs = tau + J_F^T c_F
    rhs_ = *p_->tau;
    for (int i = 0; i < nl_; ++i)
      if (free_[i] && c_[i] != 0)
        for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a)
          rhs_[pat_inner_[a]] += jv[a] * c_[i];
    if (y_prev_.size() == ng_)
      y_ = y_prev_;
    else
      y_.setZero(ng_);
    if (!solveM(rhs_, y_, out)) return false;
    y_prev_ = y_;
    for (int i = 0; i < nl_; ++i) {
      if (!free_[i]) {
        T[i] = 0;
        continue;
      }
      double jy = 0;
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a) jy += jv[a] * y_[pat_inner_[a]];
      T[i] = c_[i] - hinv_[i] * jy;
    }
    // iterative refinement of  h_F (T_F - c_F) + w J_F B r = 0  (long-double residual):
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
      ++refine_total_;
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

  /// q = gradient / 2 = h (T - c) + w J B r, r = tau + J^T T; also keeps its scale terms.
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
      r[j] = (r[j] + (*p_->tau)[j]) * (static_cast<A>(w_) * (*p_->a_tau)[j]);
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

  /// Natural KKT residual |min(H_ii T_i, g_i)| (pull) / |g_i| (free), relative to gradScale;
  /// H_ii = h_i + w sum_j b_j J_ij^2 (everything halved like q).
  /// The scale also holds the magnitude of the terms summed in w J B (tau + J^T T), whose
  /// rounding (about eps H_ii |T_i|) bounds any attainable stationarity.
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
        t += std::abs(jv[a]) * (*p_->a_tau)[pat_inner_[a]] * cg_r_[pat_inner_[a]];
      terms = std::max(terms, w_ * t);
    }
    double worst = 0;
    for (int i = 0; i < nl_; ++i) {
      if (!(*p_->pull)[i]) {
        worst = std::max(worst, std::abs(q_[i]));
        continue;
      }
      double hii = h_[i];
      for (int a = pat_outer_[i]; a < pat_outer_[i + 1]; ++a)
        hii += w_ * (*p_->a_tau)[pat_inner_[a]] * jv[a] * jv[a];
      const double e = std::abs(std::min(hii * T[i], q_[i]));
      worst = std::max(worst, e);
    }
    return worst / terms;
  }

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
  int solves_ = 0;
  long factorisations_total_ = 0;
  // per frame
  Eigen::VectorXd h_, hinv_, c_, Dinv_, rhs_, y_, y_prev_, dy_, q_, x_, tmp_l_;
  Eigen::VectorXd cg_r_, vec_;
  std::vector<char> factor_free_;  ///< free set the current factor was computed for
  std::vector<long double> rl_;
  std::vector<double> rd_;
  bool extended_ = false;  ///< long-double residuals (the retry of a frame not accepted)
  double w_ = 0, scale_res_ = 0, scale_dev_ = 0;
  std::vector<char> free_;  ///< warm-start state: 1 = free, 0 = at T = 0
};

}  // namespace

std::unique_ptr<Backend> makeActiveSetBackend(DistributionFormulation f,
                                              const DistributionOptions& o) {
  return std::make_unique<ActiveSetBackend>(f, o);
}

}  // namespace somato::distribution
