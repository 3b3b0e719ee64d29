// Force distribution LPs (ExactLP eq. 20-24, RelaxedLP eq. 25-30) with GLPK's simplex, as the
// paper (dual simplex, falling back to the primal one). GLPK solves the equivalent split
// form (docs/force-distribution.md):
//   T = T_s + p - m,  r = r+ - r-,  p, m, r+, r- >= 0,
//   min  sum a_f,i (p_i + m_i) + w_LP sum a_tau,j (r+_j + r-_j)
//   s.t. J^T (p - m) - r+ + r- = -(tau + J^T T_s)     (N_G rows; r+- absent for ExactLP)
// with the pull-only bound T_i >= 0 written as bounds: m_i <= T_s,i if T_s,i >= 0, else
// p_i >= -T_s,i and m_i = 0 (at an optimum p_i m_i = 0, so this is the paper's LP: d = p + m).
// The problem object and its basis are kept between frames: each frame only changes the
// matrix values and bounds and the simplex starts from the previous optimal basis.
#include "fd_internal.h"

#include <glpk.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <vector>

namespace somato::fd {
namespace {

using DF = DistributionFormulation;

class GlpkBackend : public Backend {
 public:
  GlpkBackend(DF f, const DistributionOptions& o) : f_(f), opt_(o) {}
  ~GlpkBackend() override { if (lp_) glp_delete_prob(lp_); }

  void reset() override {
    if (lp_) glp_delete_prob(lp_);
    lp_ = nullptr;
  }

  BackendResult solve(const FrameProblem& p, Eigen::VectorXd& T) override {
    BackendResult out;
    const int nl = p.nl(), ng = p.ng();
    const bool relaxed = f_ == DF::RelaxedLP;
    // a DOF with a_tau = 0 (e.g. a free joint's residual rows) constrains nothing in the
    // relaxed LP: it gets no row at all (round 1 had it as a free row with r+- fixed at 0;
    // GLPK 5.0's primal simplex then ended "optimal" with reduced costs of -7 on columns at
    // their lower bound, and from that basis every rerun stopped at once)
    std::vector<int> row_of(ng);
    int nr = 0;
    for (int j = 0; j < ng; ++j) row_of[j] = relaxed && (*p.a_tau)[j] == 0 ? -1 : nr++;
    if (lp_ && (nl != nl_ || ng != ng_ || row_of != row_of_)) reset();
    const SparseMatrixRM& J = *p.J;
    const auto& Ts = *p.T_s;
    if (!lp_) {
      nl_ = nl;
      ng_ = ng;
      nr_ = nr;
      row_of_ = row_of;
      lp_ = glp_create_prob();
      glp_set_obj_dir(lp_, GLP_MIN);
      glp_add_rows(lp_, nr);
      glp_add_cols(lp_, 2 * nl + (relaxed ? 2 * nr : 0));
      if (relaxed)
        for (int j = 0; j < nr; ++j) {
          int ind[2] = {0, j + 1};
          double v[2] = {0, -1};
          glp_set_mat_col(lp_, 2 * nl + j + 1, 1, ind, v);
          v[1] = 1;
          glp_set_mat_col(lp_, 2 * nl + nr + j + 1, 1, ind, v);
          glp_set_col_bnds(lp_, 2 * nl + j + 1, GLP_LO, 0, 0);
          glp_set_col_bnds(lp_, 2 * nl + nr + j + 1, GLP_LO, 0, 0);
        }
      ind_.resize(ng + 1);
      val_.resize(ng + 1);
      have_basis_ = false;
    }
    // costs
    for (int i = 0; i < nl; ++i) {
      glp_set_obj_coef(lp_, i + 1, (*p.a_f)[i]);
      glp_set_obj_coef(lp_, nl + i + 1, (*p.a_f)[i]);
    }
    if (relaxed)
      for (int j = 0; j < ng; ++j) {
        if (row_of[j] < 0) continue;
        const double c = p.w_LP * (*p.a_tau)[j];
        glp_set_obj_coef(lp_, 2 * nl + row_of[j] + 1, c);
        glp_set_obj_coef(lp_, 2 * nl + nr + row_of[j] + 1, c);
      }
    // matrix columns p_i = J row i, m_i = -J row i; bounds
    for (int i = 0; i < nl; ++i) {
      int len = 0;
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it) {
        if (row_of[it.col()] < 0) continue;
        ++len;
        ind_[len] = row_of[it.col()] + 1;
        val_[len] = it.value();
      }
      glp_set_mat_col(lp_, i + 1, len, ind_.data(), val_.data());
      for (int k = 1; k <= len; ++k) val_[k] = -val_[k];
      glp_set_mat_col(lp_, nl + i + 1, len, ind_.data(), val_.data());
      if ((*p.pull)[i]) {
        if (Ts[i] > 0) {
          glp_set_col_bnds(lp_, i + 1, GLP_LO, 0, 0);
          glp_set_col_bnds(lp_, nl + i + 1, GLP_DB, 0, Ts[i]);
        } else {
          glp_set_col_bnds(lp_, i + 1, GLP_LO, -Ts[i], 0);
          glp_set_col_bnds(lp_, nl + i + 1, GLP_FX, 0, 0);
        }
      } else {
        glp_set_col_bnds(lp_, i + 1, GLP_LO, 0, 0);
        glp_set_col_bnds(lp_, nl + i + 1, GLP_LO, 0, 0);
      }
    }
    const Eigen::VectorXd rhs = -(*p.tau + J.transpose() * Ts);
    for (int j = 0; j < ng; ++j)
      if (row_of[j] >= 0) glp_set_row_bnds(lp_, row_of[j] + 1, GLP_FX, rhs[j], rhs[j]);
    glp_term_out(opt_.print_level > 0 ? GLP_ON : GLP_OFF);
    glp_scale_prob(lp_, GLP_SF_AUTO);
    if (!have_basis_) glp_adv_basis(lp_, 0);

    glp_smcp parm;
    glp_init_smcp(&parm);
    parm.msg_lev = opt_.print_level > 0 ? GLP_MSG_ALL : GLP_MSG_OFF;
    // Warm start: the previous frame's optimal basis stays nearly primal feasible (x_B moves
    // with tau and J), but with w_LP = 1e8 a small change of J moves the reduced costs by
    // w_LP |dJ| |y| and the basis is far from dual feasible. So a warm frame runs the primal
    // simplex (human53 motion: ~80 iterations, 8 ms, against ~950 iterations, 90 ms, with the
    // dual simplex from the same basis); a cold start the dual simplex (primal if it fails)
    // from an advanced basis.
    parm.presolve = GLP_OFF;
    parm.tol_bnd = 1e-9;  // w_LP up to 1e8 multiplies the residual's feasibility error
    // GLPK tests d_j against tol_dj relative to the largest (scaled) cost, w_LP a_tau ~ 1e8 x
    // column scale: at 1e-9 it called reduced costs of -3 on tension columns "feasible"
    // (human53, round 1). The tensions cost ~1, so the tolerance is divided by w_LP.
    parm.tol_dj = relaxed ? std::max(1e-15, 1e-7 / std::max(1.0, p.w_LP)) : 1e-9;
    // per attempt: a stalled simplex goes on to the next attempt (see the loop below)
    parm.it_lim = std::min(20000, opt_.max_iterations > 0 ? opt_.max_iterations * 100 : INT_MAX);
    parm.tm_lim = static_cast<int>(std::min(2e9, opt_.time_limit_s * 1000));
    const int it0 = glp_get_it_cnt(lp_);
    // GLPK works in double on an LP whose costs span a_f ~ 1 to w_LP a_tau ~ 1e8 and whose
    // duals y reach w_LP: its "optimal" basis can carry reduced costs wrong by ~1e-8 |J| |y|,
    // and a primal ratio test can end on a spurious "unbounded" (the LP is bounded below by
    // 0). So every end is checked here against the original data in long double (duality
    // gap and dual infeasibility with GLPK's row duals, lpOptimality) and, if the check
    // fails, the simplex is rerun from the basis it ended on -- glp_simplex refactorises and
    // recomputes x_B, y from scratch, so a wrong "optimal" or "unbounded" is continued from
    // fresh values -- alternating dual and primal, then once from the standard basis.
    const int first = have_basis_ ? GLP_PRIMAL : GLP_DUALP;
    const int methods[] = {first, GLP_DUALP, GLP_PRIMAL, GLP_DUALP, -1, GLP_DUALP, GLP_PRIMAL};
    int rc = 0, st = GLP_UNDEF;
    double kkt = HUGE_VAL;
    for (int meth : methods) {
      if (meth < 0) {  // last resort: start over from the standard (all-slack) basis
        glp_std_basis(lp_);
        continue;
      }
      parm.meth = meth;
      rc = glp_simplex(lp_, &parm);
      if (rc == GLP_EBADB || rc == GLP_ESING || rc == GLP_ECOND) {
        glp_adv_basis(lp_, 0);
        rc = glp_simplex(lp_, &parm);
      }
      if (rc == GLP_ETMLIM) break;
      if (rc == GLP_EITLIM) continue;  // stalled (the tight tol_dj can cycle): next attempt
      st = rc == 0 ? glp_get_status(lp_) : GLP_UNDEF;
      if (st == GLP_NOFEAS && !relaxed) break;  // checked below: the exact LP is infeasible
      if (st == GLP_OPT) {
        refine(p, rhs);
        kkt = lpOptimality(p, relaxed);
        if (kkt <= kAcceptKkt) break;
      }
    }
    out.iterations = glp_get_it_cnt(lp_) - it0;
    if (out.iterations < 0) out.iterations = glp_get_it_cnt(lp_);
    out.solver_kkt = std::isfinite(kkt) ? kkt : 0;
    if (rc == GLP_EITLIM || rc == GLP_ETMLIM) {
      out.status = DistributionStatus::IterationLimit;
      out.reason = rc == GLP_EITLIM ? "GLPK simplex: iteration limit" : "GLPK simplex: time limit";
    } else if (rc != 0) {
      out.status = DistributionStatus::NumericalFailure;
      out.reason = "GLPK simplex failed with code " + std::to_string(rc);
      have_basis_ = false;
      return out;
    } else if (st == GLP_OPT && kkt <= kAcceptKkt) {
      out.status = DistributionStatus::Solved;
    } else if (st == GLP_OPT) {
      out.status = DistributionStatus::NumericalFailure;
      out.reason = "GLPK simplex: optimal basis fails the optimality check (relative duality "
                   "gap / dual infeasibility " + std::to_string(kkt) + ")";
    } else if (st == GLP_NOFEAS && !relaxed) {
      out.status = DistributionStatus::Infeasible;
      out.reason = "infeasible: tau_G cannot be produced by admissible tensions (GLPK: no "
                   "primal feasible solution)";
    } else {
      out.status = DistributionStatus::NumericalFailure;
      out.reason = "GLPK simplex ended with status " + std::to_string(st);
    }
    have_basis_ = out.status == DistributionStatus::Solved;
    if (st != GLP_OPT) loadX();  // else x_ holds the refined values of the last check
    for (int i = 0; i < nl; ++i) T[i] = Ts[i] + x_[i + 1] - x_[nl + i + 1];
    return out;
  }

 private:
  static constexpr double kAcceptKkt = 1e-7;  // double T, w_LP = 1e8: floor ~1e-8

  // x_ (1-based, all columns) := GLPK's column values with the basic ones refined: GLPK's x_B
  // satisfies the rows to ~1e-10 absolute, and w_LP = 1e8 turns that into an objective error
  // of ~1e-5 relative. Two steps of iterative refinement: residual e = rhs - A x in long
  // double, B dx_B = e with GLPK's basis factorisation (glp_ftran on (I | -A): -A dx_S = e).
  void loadX() {
    const int n = glp_get_num_cols(lp_);
    x_.assign(n + 1, 0);
    for (int k = 1; k <= n; ++k) x_[k] = glp_get_col_prim(lp_, k);
  }

  void refine(const FrameProblem& p, const Eigen::VectorXd& rhs) {
    const int n = glp_get_num_cols(lp_), m = glp_get_num_rows(lp_), nl = p.nl();
    loadX();
    if (!glp_bf_exists(lp_) && glp_factorize(lp_) != 0) return;
    std::vector<double> e(m + 1);
    std::vector<long double> ax(m + 1);
    const SparseMatrixRM& J = *p.J;
    for (int step = 0; step < 2; ++step) {
      std::fill(ax.begin(), ax.end(), 0.0L);
      for (int i = 0; i < nl; ++i)
        for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
          if (row_of_[it.col()] >= 0)
            ax[row_of_[it.col()] + 1] += (long double)it.value() * (x_[i + 1] - x_[nl + i + 1]);
      for (int j = 0; j < (n - 2 * nl) / 2; ++j)
        ax[j + 1] += -(long double)x_[2 * nl + j + 1] + x_[2 * nl + (n - 2 * nl) / 2 + j + 1];
      for (int j = 0; j < p.ng(); ++j)
        if (row_of_[j] >= 0) e[row_of_[j] + 1] = static_cast<double>(rhs[j] - ax[row_of_[j] + 1]);
      glp_ftran(lp_, e.data());
      for (int k = 1; k <= m; ++k) {
        const int h = glp_get_bhead(lp_, k);
        if (h > m) x_[h - m] -= e[k];  // B column of a structural is -A_j
      }
    }
  }

  // Optimality of GLPK's current point in long double against the original data: the
  // relative duality gap |P - D(y)| / |P| between the primal objective P of the tensions
  // (recomputed from T) and the dual bound D(y) = rhs^T y + sum_k min_{l_k <= x_k <= u_k}
  // d_k x_k of GLPK's row duals y (d_k = c_k - a_k^T y), the largest dual infeasibility
  // -d_k / (|c_k| + |a_k|^T |y|) on a column without upper bound (left out of D), and for the
  // exact LP the torque rows' violation relative to 1 + |tau|. 0 at an exact optimum. (P is
  // in N for a_f = 1; below P = 1 the gap is absolute.)
  double lpOptimality(const FrameProblem& p, bool relaxed) const {
    using LD = long double;
    const int nl = p.nl(), ng = p.ng();
    const SparseMatrixRM& J = *p.J;
    const auto& Ts = *p.T_s;
    std::vector<LD> y(ng), rhs(ng), r(ng), Jy(nl, 0), Jay(nl, 0);
    for (int j = 0; j < ng; ++j) y[j] = row_of_[j] < 0 ? 0 : glp_get_row_dual(lp_, row_of_[j] + 1);
    LD P = 0, D = 0, dinf = 0;
    // tensions T = T_s + p - m, torque residual r = tau + J^T T, rhs = -(tau + J^T T_s)
    for (int j = 0; j < ng; ++j) r[j] = rhs[j] = (*p.tau)[j];
    for (int i = 0; i < nl; ++i) {
      const LD t = Ts[i] + (LD)x_[i + 1] - x_[nl + i + 1];
      P += (*p.a_f)[i] * std::fabs(t - Ts[i]);
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it) {
        r[it.col()] += (LD)it.value() * t;
        rhs[it.col()] += (LD)it.value() * Ts[i];
        Jy[i] += (LD)it.value() * y[it.col()];
        Jay[i] += std::fabs((LD)it.value() * y[it.col()]);
      }
    }
    LD pinf = 0, rmax = 0;
    for (int j = 0; j < ng; ++j) {
      rhs[j] = -rhs[j];
      rmax = std::max(rmax, std::fabs((LD)(*p.tau)[j]));
      const bool free_row = relaxed && (*p.a_tau)[j] == 0;
      if (free_row) continue;  // y_j = 0
      D += rhs[j] * y[j];
      if (relaxed) {
        const LD c = (LD)p.w_LP * (*p.a_tau)[j];
        P += c * std::fabs(r[j]);
        // r+ (column -1) and r- (column +1), both in [0, inf)
        for (LD d : {c + y[j], c - y[j]})
          if (d < 0) dinf = std::max(dinf, -d / (c + std::fabs(y[j])));
      } else {
        pinf = std::max(pinf, std::fabs(r[j]));
      }
    }
    for (int i = 0; i < nl; ++i) {
      const LD a = (*p.a_f)[i], scale = a + Jay[i];
      const LD dp = a - Jy[i], dm = a + Jy[i];
      // bounds of p and m as set in solve()
      const bool pull = (*p.pull)[i];
      const LD pl = pull && Ts[i] <= 0 ? -Ts[i] : 0;
      if (dp >= 0) D += dp * pl;
      else dinf = std::max(dinf, -dp / scale), D += dp * pl;
      if (pull && Ts[i] <= 0) continue;  // m fixed at 0
      if (dm >= 0) continue;               // m at its lower bound 0
      if (pull) D += dm * Ts[i];           // m <= T_s
      else dinf = std::max(dinf, -dm / scale);
    }
    const LD gap = std::fabs(P - D) / std::max<LD>(std::fabs(P), 1);
    LD k = std::max(gap, dinf);
    if (!relaxed) k = std::max(k, pinf / (1 + rmax));
    return static_cast<double>(k);
  }

  DF f_;
  DistributionOptions opt_;
  glp_prob* lp_ = nullptr;
  int nl_ = 0, ng_ = 0, nr_ = 0;
  std::vector<double> x_;    ///< refined column values (1-based)
  std::vector<int> row_of_;  ///< DOF -> LP row (0-based), -1: no row (a_tau = 0, relaxed)
  bool have_basis_ = false;
  std::vector<int> ind_;
  std::vector<double> val_;
};

}  // namespace

std::unique_ptr<Backend> makeGlpkBackend(DistributionFormulation f,
                                         const DistributionOptions& o) {
  return std::make_unique<GlpkBackend>(f, o);
}

}  // namespace somato::fd
