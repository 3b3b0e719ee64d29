// Force distribution LPs (ExactLP eq. 20-24, RelaxedLP eq. 25-30) with GLPK's simplex, as the
// paper (dual simplex, falling back to the primal one). GLPK solves the equivalent split
// form (docs/force-distribution.md):
//   T = T_s + p - m,  r = r+ - r-,  p, m, r+, r- >= 0,
//   min  sum a_f,i (p_i + m_i) + w_LP sum a_tau,j (r+_j + r-_j)
//   s.t. J^T (p - m) - r+ + r- = -(tau + J^T T_s)     (N_G rows; r+- absent for ExactLP)
// with the pull-only bound T_i >= 0 written as bounds: m_i <= T_s,i if T_s,i >= 0, else
// p_i >= -T_s,i and m_i = 0 (at an optimum p_i m_i = 0, so this is the paper's LP: d = p + m).
// The problem object and its basis are kept between frames: each frame only changes the
// matrix values and bounds and the simplex starts from the previous optimal basis, with the
// costs shifted by the previous frame's duals (setShiftedCosts). Every end is verified in long
// double against the original data (lpOptimality); a failing frame falls back to GLPK's
// rational simplex on an exactly row-scaled copy (solveExact).
#include "distribution/backends/backend.h"

#include <glpk.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <vector>

namespace somato::distribution {
namespace {

using DF = DistributionFormulation;

class GlpkBackend : public Backend {
 public:
  GlpkBackend(DF f, const DistributionOptions& o) : f_(f), opt_(o) {}
  ~GlpkBackend() override {
    if (lp_) glp_delete_prob(lp_);
  }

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
    // Dual estimate mu (LP row duals): the previous frame's optimum on a warm start, else 0.
    // GLPK then solves the same LP with costs c - A^T mu (setShiftedCosts), whose duals are
    // the small corrections y - mu instead of y itself (|y| reaches w_LP = 1e8).
    if (!have_basis_ || static_cast<int>(mu_.size()) != nr_) mu_.assign(nr_, 0.0L);
    setShiftedCosts(p, relaxed);

    glp_smcp parm;
    glp_init_smcp(&parm);
    parm.msg_lev = opt_.print_level > 0 ? GLP_MSG_ALL : GLP_MSG_OFF;
    // Warm start: the previous frame's optimal basis stays nearly primal feasible (x_B moves
    // with tau and J) but far from dual feasible, so a warm frame runs the primal simplex; a
    // cold start the dual simplex (primal if it fails) from an advanced basis.
    parm.presolve = GLP_OFF;
    parm.tol_bnd = 1e-9;  // w_LP up to 1e8 multiplies the residual's feasibility error
    // GLPK scales the costs to max |c| = 1000 and tests d_j against tol_dj: with costs from
    // a_f ~ 1 to w_LP a_tau ~ 1e8 the tolerance is divided by w_LP (at 1e-9 it called reduced
    // costs of -3 on tension columns "feasible", human53 round 1)
    parm.tol_dj = relaxed ? std::max(1e-15, 1e-7 / std::max(1.0, p.w_LP)) : 1e-9;
    // per attempt: a stalled simplex (the tight tol_dj can cycle) goes on to the next one
    parm.it_lim = std::min(2500, opt_.max_iterations > 0 ? opt_.max_iterations * 100 : INT_MAX);
    parm.tm_lim = static_cast<int>(std::min(2e9, opt_.time_limit_s * 1000));
    const int it0 = glp_get_it_cnt(lp_);
    // GLPK works in double; its "optimal" basis can be wrong (the kick: 7-10 of 109 frames
    // with a relative gap of 1e-4 to 0.06, reduced costs of -4e-3 on tension columns that its
    // ratio test rejects). So every end is checked against the original data in long double
    // (lpOptimality), after iterative refinement of x_B. Two double attempts: the second
    // from the basis the first ended on, with mu moved to the first one's duals. If neither
    // passes, the exact fallback: glp_exact (rational simplex) from that basis (solveExact).
    int rc = 0, st = GLP_UNDEF;
    double kkt = HUGE_VAL;
    int meth = have_basis_ ? GLP_PRIMAL : GLP_DUALP;
    for (int attempt = 0; attempt < 2; ++attempt) {
      parm.meth = meth;
      rc = glp_simplex(lp_, &parm);
      if (rc == GLP_EBADB || rc == GLP_ESING || rc == GLP_ECOND) {
        glp_adv_basis(lp_, 0);
        rc = glp_simplex(lp_, &parm);
      }
      st = rc == 0 ? glp_get_status(lp_) : GLP_UNDEF;
      if (rc == GLP_ETMLIM) break;
      if (st == GLP_NOFEAS && !relaxed) break;  // checked below: the exact LP is infeasible
      if (rc == 0 || rc == GLP_EITLIM) {
        for (int r = 0; r < nr_; ++r) mu_[r] += glp_get_row_dual(lp_, r + 1);
        if (st == GLP_OPT) {
          refine(p, rhs);
          kkt = lpOptimality(p, relaxed);
          if (kkt <= kAcceptKkt) break;
        }
        setShiftedCosts(p, relaxed);
        meth = GLP_PRIMAL;
      } else {  // GLPK failed: start over cold
        mu_.assign(nr_, 0.0L);
        setShiftedCosts(p, relaxed);
        glp_adv_basis(lp_, 0);
        meth = GLP_DUALP;
      }
    }
    if (!(st == GLP_OPT && kkt <= kAcceptKkt) && !(st == GLP_NOFEAS && !relaxed) &&
        rc != GLP_ETMLIM) {
      const int erc = solveExact(p, relaxed, rhs, parm);
      rc = erc == GLP_EITLIM || erc == GLP_ETMLIM ? erc : 0;
      if (erc == 0) {
        st = GLP_OPT;
        refine(p, rhs, false);
        kkt = lpOptimality(p, relaxed);
      } else {
        st = erc == GLP_EITLIM || erc == GLP_ETMLIM ? GLP_UNDEF : st;
      }
    }
    out.iterations = glp_get_it_cnt(lp_) - it0;
    if (out.iterations < 0) out.iterations = glp_get_it_cnt(lp_);
    out.solver_kkt = std::isfinite(kkt) ? kkt : 0;
    if (rc == GLP_EITLIM || rc == GLP_ETMLIM) {
      out.status.code = StatusCode::IterationLimit;
      out.status.message =
          rc == GLP_EITLIM ? "GLPK simplex: iteration limit" : "GLPK simplex: time limit";
    } else if (rc != 0) {
      out.status.code = StatusCode::NumericalFailure;
      out.status.message = "GLPK simplex failed with code " + std::to_string(rc);
      have_basis_ = false;
      return out;
    } else if (st == GLP_OPT && kkt <= kAcceptKkt) {
      out.status.code = StatusCode::Ok;
    } else if (st == GLP_OPT) {
      out.status.code = StatusCode::NumericalFailure;
      out.status.message =
          "GLPK simplex: optimal basis fails the optimality check (relative duality "
          "gap / dual infeasibility " +
          std::to_string(kkt) + ")";
    } else if (st == GLP_NOFEAS && !relaxed) {
      out.status.code = StatusCode::Infeasible;
      out.status.message =
          "infeasible: tau_G cannot be produced by admissible tensions (GLPK: no "
          "primal feasible solution)";
    } else {
      out.status.code = StatusCode::NumericalFailure;
      out.status.message = "GLPK simplex ended with status " + std::to_string(st);
    }
    have_basis_ = out.status.code == StatusCode::Ok;
    if (st != GLP_OPT) loadX();  // else x_ holds the refined values of the last check
    for (int i = 0; i < nl; ++i) T[i] = Ts[i] + x_[i + 1] - x_[nl + i + 1];
    return out;
  }

 private:
  static constexpr double kAcceptKkt = 1e-7;

  // Objective c - A^T mu (long double, rounded once) for the dual estimate mu_: the same LP up
  // to the constant mu^T rhs, whose optimal row duals are y - mu.
  void setShiftedCosts(const FrameProblem& p, bool relaxed) {
    const SparseMatrixRM& J = *p.J;
    const int nl = p.nl();
    for (int i = 0; i < nl; ++i) {
      long double jm = 0;
      for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
        if (row_of_[it.col()] >= 0) jm += (long double)it.value() * mu_[row_of_[it.col()]];
      const long double a = (*p.a_f)[i];
      glp_set_obj_coef(lp_, i + 1, static_cast<double>(a - jm));
      glp_set_obj_coef(lp_, nl + i + 1, static_cast<double>(a + jm));
    }
    if (relaxed)
      for (int j = 0; j < p.ng(); ++j) {
        const int r = row_of_[j];
        if (r < 0) continue;
        const long double c = (long double)p.w_LP * (*p.a_tau)[j];
        glp_set_obj_coef(lp_, 2 * nl + r + 1, static_cast<double>(c + mu_[r]));        // r+: -e_j
        glp_set_obj_coef(lp_, 2 * nl + nr_ + r + 1, static_cast<double>(c - mu_[r]));  // r-: +e_j
      }
  }
  // Rational simplex (glp_exact) from the current basis on a copy of the LP whose rows are
  // scaled by powers of two that make every coefficient and right-hand side an integer:
  // glp_exact reads integers exactly (other doubles it rounds to nearby simple fractions, a
  // relative change of up to 1e-10 that moves the optimum), and the scaling itself is exact.
  // Original costs (integers for a_f = 1, w_LP = 1e8). On success (0): the basis is copied
  // back into lp_, x_ and mu_ (row duals, unscaled) hold the exact solution rounded to double.
  int solveExact(const FrameProblem& p, bool relaxed, const Eigen::VectorXd& rhs,
                 const glp_smcp& parm) {
    const int m = nr_, n = glp_get_num_cols(lp_), nl = p.nl();
    glp_prob* ex = glp_create_prob();
    glp_copy_prob(ex, lp_, GLP_OFF);
    for (int k = 1; k <= nl; ++k) {
      glp_set_obj_coef(ex, k, (*p.a_f)[k - 1]);
      glp_set_obj_coef(ex, nl + k, (*p.a_f)[k - 1]);
    }
    if (relaxed)
      for (int j = 0; j < p.ng(); ++j)
        if (row_of_[j] >= 0) {
          const double c = p.w_LP * (*p.a_tau)[j];
          glp_set_obj_coef(ex, 2 * nl + row_of_[j] + 1, c);
          glp_set_obj_coef(ex, 2 * nl + m + row_of_[j] + 1, c);
        }
    std::vector<int> ind(n + 1), K(m + 1, 0);
    std::vector<double> val(n + 1);
    auto lowBit = [](double v) {  // v * 2^lowBit(v) is an integer
      int e = 0;
      std::frexp(v, &e);
      return v == 0 ? INT_MIN : 53 - e;
    };
    for (int j = 0; j < p.ng(); ++j) {
      const int r = row_of_[j] + 1;
      if (r <= 0) continue;
      const int len = glp_get_mat_row(ex, r, ind.data(), val.data());
      int k = std::max(0, lowBit(rhs[j]));
      for (int t = 1; t <= len; ++t) k = std::max(k, lowBit(val[t]));
      K[r] = k;
      for (int t = 1; t <= len; ++t) val[t] = std::ldexp(val[t], k);
      glp_set_mat_row(ex, r, len, ind.data(), val.data());
      const double b = std::ldexp(rhs[j], k);
      glp_set_row_bnds(ex, r, GLP_FX, b, b);
    }
    glp_smcp ep = parm;
    ep.msg_lev = GLP_MSG_OFF;
    int rc = glp_exact(ex, &ep);
    if (rc == 0 && glp_get_status(ex) != GLP_OPT) rc = GLP_EFAIL;
    if (rc == 0) {
      for (int r = 1; r <= m; ++r) {
        glp_set_row_stat(lp_, r, glp_get_row_stat(ex, r));
        mu_[r - 1] = std::ldexp((long double)glp_get_row_dual(ex, r), K[r]);
      }
      x_.assign(n + 1, 0);
      for (int k = 1; k <= n; ++k) {
        glp_set_col_stat(lp_, k, glp_get_col_stat(ex, k));
        x_[k] = glp_get_col_prim(ex, k);
      }
    }
    glp_delete_prob(ex);
    return rc;
  }
  std::vector<long double>
      mu_;  ///< dual estimate (LP rows), see setShiftedCosts  // double T, w_LP = 1e8: floor ~1e-8

  // x_ (1-based, all columns) := GLPK's column values with the basic ones refined: GLPK's x_B
  // satisfies the rows to ~1e-10 absolute, and w_LP = 1e8 turns that into an objective error
  // of ~1e-5 relative. Two steps of iterative refinement: residual e = rhs - A x in long
  // double, B dx_B = e with GLPK's basis factorisation (glp_ftran on (I | -A): -A dx_S = e).
  void loadX() {
    const int n = glp_get_num_cols(lp_);
    x_.assign(n + 1, 0);
    for (int k = 1; k <= n; ++k) x_[k] = glp_get_col_prim(lp_, k);
  }

  void refine(const FrameProblem& p, const Eigen::VectorXd& rhs, bool load = true) {
    const int n = glp_get_num_cols(lp_), m = glp_get_num_rows(lp_), nl = p.nl();
    if (load) loadX();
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
    for (int j = 0; j < ng; ++j) y[j] = row_of_[j] < 0 ? 0 : mu_[row_of_[j]];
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
      if (dp >= 0)
        D += dp * pl;
      else
        dinf = std::max(dinf, -dp / scale), D += dp * pl;
      if (pull && Ts[i] <= 0) continue;  // m fixed at 0
      if (dm >= 0) continue;             // m at its lower bound 0
      if (pull)
        D += dm * Ts[i];  // m <= T_s
      else
        dinf = std::max(dinf, -dm / scale);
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

std::unique_ptr<Backend> makeGlpkBackend(DistributionFormulation f, const DistributionOptions& o) {
  return std::make_unique<GlpkBackend>(f, o);
}

}  // namespace somato::distribution
