// Force distribution with Ipopt 3.11 (interior point, MUMPS): the reference solver for every
// formulation (docs/force-distribution.md). Variables: T (N_l), then per formulation the
// slacks d (N_l), e (N_G), the residual r = tau + J^T T (N_G) or the bound s.
#include "distribution/backends/backend.h"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <sstream>

namespace somato::distribution {
namespace {

using Ipopt::Index;
using Ipopt::Number;
using DF = DistributionFormulation;
constexpr double kInf = 2e19;

class DistributionNlp : public Ipopt::TNLP {
 public:
  DistributionNlp(DF f) : f_(f) {}
  const FrameProblem* p = nullptr;
  Eigen::VectorXd* T = nullptr;  // in: start; out: solution
  Ipopt::SolverReturn status = Ipopt::UNASSIGNED;
  double final_violation = 0;

  // layout
  int nl = 0, ng = 0, nnzJ = 0, nfree = 0, ncrit = 0;
  std::vector<int> crit_rows, two_sided;  // MinMax: criterion paths; those bounded below by -s
  int off_d = -1, off_e = -1, off_r = -1, off_s = -1, n = 0, m = 0;

  void layout() {
    nl = p->nl();
    ng = p->ng();
    nnzJ = static_cast<int>(p->J->nonZeros());
    crit_rows.clear();
    two_sided.clear();
    for (int i = 0; i < nl; ++i)
      if ((*p->criterion)[i]) {
        crit_rows.push_back(i);
        // -s <= x_i is implied by T_i >= 0 when T_s,i <= 0 on a pull-only path
        if (!(*p->pull)[i] || (*p->T_s)[i] > 0) two_sided.push_back(i);
      }
    ncrit = static_cast<int>(crit_rows.size());
    nfree = static_cast<int>(two_sided.size());
    n = nl;
    off_d = off_e = off_r = off_s = -1;
    switch (f_) {
      case DF::ExactQP:
        m = ng;
        break;
      case DF::ExactLP:
        off_d = n;
        n += nl;
        m = ng + 2 * nl;
        break;
      case DF::RelaxedLP:
        off_d = n;
        n += nl;
        off_e = n;
        n += ng;
        m = 2 * ng + 2 * nl;
        break;
      case DF::RelaxedQP:
      case DF::WeightedSquares:
      case DF::WeightedCubes:
        off_r = n;
        n += ng;
        m = ng;
        break;
      case DF::MinMax:
        off_r = n;
        n += ng;
        off_s = n;
        n += 1;
        m = ng + ncrit + nfree;
        break;
    }
  }

  bool get_nlp_info(Index& n_, Index& m_, Index& nnz_jac, Index& nnz_h,
                    IndexStyleEnum& style) override {
    n_ = n;
    m_ = m;
    switch (f_) {
      case DF::ExactQP:
        nnz_jac = nnzJ;
        nnz_h = nl;
        break;
      case DF::ExactLP:
        nnz_jac = nnzJ + 4 * nl;
        nnz_h = 0;
        break;
      case DF::RelaxedLP:
        nnz_jac = 2 * nnzJ + 2 * ng + 4 * nl;
        nnz_h = 0;
        break;
      case DF::RelaxedQP:
      case DF::WeightedSquares:
      case DF::WeightedCubes:
        nnz_jac = nnzJ + ng;
        nnz_h = nl + ng;
        break;
      case DF::MinMax:
        nnz_jac = nnzJ + ng + 2 * ncrit + 2 * nfree;
        nnz_h = nl + ng;
        break;
    }
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index, Number* xl, Number* xu, Index, Number* gl, Number* gu) override {
    const auto& tau = *p->tau;
    const auto& Ts = *p->T_s;
    for (int i = 0; i < n; ++i) {
      xl[i] = -kInf;
      xu[i] = kInf;
    }
    for (int i = 0; i < nl; ++i) {
      if ((*p->pull)[i]) xl[i] = 0;
      if ((*p->upper)[i] < kInf) xu[i] = (*p->upper)[i];
    }
    // hard rows: the residual variable (r, or the LP's e) fixed at 0
    for (int j = 0; j < ng; ++j)
      if ((*p->hard)[j]) {
        if (off_r >= 0) xl[off_r + j] = xu[off_r + j] = 0;
        if (off_e >= 0) xl[off_e + j] = xu[off_e + j] = 0;
      }
    if (off_d >= 0)
      for (int i = 0; i < nl; ++i) xl[off_d + i] = 0;
    if (off_e >= 0)
      for (int j = 0; j < ng; ++j) xl[off_e + j] = 0;
    if (off_s >= 0) xl[off_s] = 0;
    int row = 0;
    switch (f_) {
      case DF::ExactQP:
        for (int j = 0; j < ng; ++j, ++row) gl[row] = gu[row] = -tau[j];
        break;
      case DF::ExactLP:
      case DF::RelaxedLP:
        if (f_ == DF::ExactLP) {
          for (int j = 0; j < ng; ++j, ++row) gl[row] = gu[row] = -tau[j];
        } else {
          for (int j = 0; j < ng; ++j, ++row) {
            gl[row] = -kInf;
            gu[row] = -tau[j];
          }  // J^T T - e
          for (int j = 0; j < ng; ++j, ++row) {
            gl[row] = -tau[j];
            gu[row] = kInf;
          }  // J^T T + e
        }
        for (int i = 0; i < nl; ++i, ++row) {
          gl[row] = -kInf;
          gu[row] = Ts[i];
        }  // T - d
        for (int i = 0; i < nl; ++i, ++row) {
          gl[row] = Ts[i];
          gu[row] = kInf;
        }  // T + d
        break;
      case DF::RelaxedQP:
      case DF::WeightedSquares:
      case DF::WeightedCubes:
      case DF::MinMax:
        for (int j = 0; j < ng; ++j, ++row) gl[row] = gu[row] = tau[j];  // r - J^T T
        if (f_ == DF::MinMax) {
          for (int i : crit_rows) {
            gl[row] = -kInf;
            gu[row] = Ts[i] / (*p->F_max)[i];
            ++row;
          }  // T/F - s <= T_s/F
          for (int i : two_sided) {
            gl[row] = -kInf;
            gu[row] = -Ts[i] / (*p->F_max)[i];
            ++row;
          }  // -T/F - s <= -T_s/F
        }
        break;
    }
    return true;
  }

  bool get_starting_point(Index, bool, Number* x, bool, Number*, Number*, Index, bool,
                          Number*) override {
    const auto& Tv = *T;
    for (int i = 0; i < nl; ++i) x[i] = Tv[i];
    const Eigen::VectorXd r = *p->tau + p->J->transpose() * Tv;
    if (off_d >= 0)
      for (int i = 0; i < nl; ++i) x[off_d + i] = std::abs(Tv[i] - (*p->T_s)[i]) + 1;
    if (off_e >= 0)
      for (int j = 0; j < ng; ++j) x[off_e + j] = std::abs(r[j]) + 1;
    if (off_r >= 0)
      for (int j = 0; j < ng; ++j) x[off_r + j] = (*p->hard)[j] ? 0.0 : r[j];
    if (off_s >= 0)
      x[off_s] = ((Tv - *p->T_s).array() / p->F_max->array()).abs().maxCoeff() + 1;
    return true;
  }

  double residualTerm(const Number* x, Number* grad) const {
    const auto& b = *p->a_tau;
    const double w = f_ == DF::RelaxedQP ? p->w_QP : p->w_residual;
    double v = 0;
    for (int j = 0; j < ng; ++j) {
      const double r = x[off_r + j];
      v += w * b[j] * r * r;
      if (grad) grad[off_r + j] = 2 * w * b[j] * r;
    }
    return v;
  }

  bool eval_f(Index, const Number* x, bool, Number& obj) override {
    obj = objectiveAndGradient(x, nullptr);
    return true;
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    for (int i = 0; i < n; ++i) g[i] = 0;
    objectiveAndGradient(x, g);
    return true;
  }

  double objectiveAndGradient(const Number* x, Number* g) const {
    const auto& a = *p->a_f;
    const auto& Ts = *p->T_s;
    const auto& F = *p->F_max;
    double v = 0;
    switch (f_) {
      case DF::ExactQP:
        for (int i = 0; i < nl; ++i) {
          const double d = x[i] - Ts[i];
          v += 0.5 * a[i] * d * d;
          if (g) g[i] = a[i] * d;
        }
        break;
      case DF::ExactLP:
      case DF::RelaxedLP:
        for (int i = 0; i < nl; ++i) {
          v += a[i] * x[off_d + i];
          if (g) g[off_d + i] = a[i];
        }
        if (off_e >= 0)
          for (int j = 0; j < ng; ++j) {
            v += p->w_LP * (*p->a_tau)[j] * x[off_e + j];
            if (g) g[off_e + j] = p->w_LP * (*p->a_tau)[j];
          }
        break;
      case DF::RelaxedQP:
        for (int i = 0; i < nl; ++i) {
          const double d = x[i] - Ts[i];
          v += a[i] * d * d;
          if (g) g[i] = 2 * a[i] * d;
        }
        v += residualTerm(x, g);
        break;
      case DF::WeightedSquares:
      case DF::WeightedCubes:
      case DF::MinMax:
        // x = (T - T_s) / F: criterion paths a |x|^p (MinMax: eps x^2 and s), deviation a x^2
        for (int i = 0; i < nl; ++i) {
          const double y = (x[i] - Ts[i]) / F[i];
          const bool c = (*p->criterion)[i];
          if (c && f_ == DF::WeightedCubes) {
            v += a[i] * std::abs(y) * y * y;
            if (g) g[i] = 3 * a[i] * y * std::abs(y) / F[i];
          } else {
            const double k = c && f_ == DF::MinMax ? p->minmax_quadratic : a[i];
            v += k * y * y;
            if (g) g[i] = 2 * k * y / F[i];
          }
        }
        if (f_ == DF::MinMax) {
          v += x[off_s];
          if (g) g[off_s] = 1;
        }
        v += residualTerm(x, g);
        break;
    }
    return v;
  }

  bool eval_g(Index, const Number* x, bool, Index, Number* gv) override {
    const SparseMatrixRM& J = *p->J;
    Eigen::Map<const Eigen::VectorXd> Tv(x, nl);
    const Eigen::VectorXd JtT = J.transpose() * Tv;
    int row = 0;
    switch (f_) {
      case DF::ExactQP:
        for (int j = 0; j < ng; ++j) gv[row++] = JtT[j];
        break;
      case DF::ExactLP:
      case DF::RelaxedLP:
        if (f_ == DF::ExactLP) {
          for (int j = 0; j < ng; ++j) gv[row++] = JtT[j];
        } else {
          for (int j = 0; j < ng; ++j) gv[row++] = JtT[j] - x[off_e + j];
          for (int j = 0; j < ng; ++j) gv[row++] = JtT[j] + x[off_e + j];
        }
        for (int i = 0; i < nl; ++i) gv[row++] = x[i] - x[off_d + i];
        for (int i = 0; i < nl; ++i) gv[row++] = x[i] + x[off_d + i];
        break;
      default:
        for (int j = 0; j < ng; ++j) gv[row++] = x[off_r + j] - JtT[j];
        if (f_ == DF::MinMax) {
          for (int i : crit_rows) gv[row++] = x[i] / (*p->F_max)[i] - x[off_s];
          for (int i : two_sided) gv[row++] = -x[i] / (*p->F_max)[i] - x[off_s];
        }
        break;
    }
    return true;
  }

  // Jacobian of g. For each block of J^T T rows: entries (row0 + col j of J, i) with value
  // sign * J(i, j), in J's storage order.
  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index* iR, Index* jC,
                  Number* val) override {
    const SparseMatrixRM& J = *p->J;
    int k = 0;
    auto jtBlock = [&](int row0, double sign) {
      for (int i = 0; i < nl; ++i)
        for (SparseMatrixRM::InnerIterator it(J, i); it; ++it, ++k) {
          if (val)
            val[k] = sign * it.value();
          else {
            iR[k] = row0 + static_cast<int>(it.col());
            jC[k] = i;
          }
        }
    };
    auto entry = [&](int row, int col, double v) {
      if (val)
        val[k] = v;
      else {
        iR[k] = row;
        jC[k] = col;
      }
      ++k;
    };
    switch (f_) {
      case DF::ExactQP:
        jtBlock(0, 1);
        break;
      case DF::ExactLP:
      case DF::RelaxedLP: {
        int row = 0;
        if (f_ == DF::ExactLP) {
          jtBlock(0, 1);
          row = ng;
        } else {
          jtBlock(0, 1);
          for (int j = 0; j < ng; ++j) entry(j, off_e + j, -1);
          jtBlock(ng, 1);
          for (int j = 0; j < ng; ++j) entry(ng + j, off_e + j, 1);
          row = 2 * ng;
        }
        for (int i = 0; i < nl; ++i) {
          entry(row + i, i, 1);
          entry(row + i, off_d + i, -1);
        }
        row += nl;
        for (int i = 0; i < nl; ++i) {
          entry(row + i, i, 1);
          entry(row + i, off_d + i, 1);
        }
        break;
      }
      default: {
        jtBlock(0, -1);
        for (int j = 0; j < ng; ++j) entry(j, off_r + j, 1);
        if (f_ == DF::MinMax) {
          int row = ng;
          for (int i : crit_rows) {
            entry(row, i, 1 / (*p->F_max)[i]);
            entry(row, off_s, -1);
            ++row;
          }
          for (int i : two_sided) {
            entry(row, i, -1 / (*p->F_max)[i]);
            entry(row, off_s, -1);
            ++row;
          }
        }
        break;
      }
    }
    return true;
  }

  bool eval_h(Index, const Number* x, bool, Number of, Index, const Number*, bool, Index, Index* iR,
              Index* jC, Number* val) override {
    int k = 0;
    auto diag = [&](int idx, double v) {
      if (val)
        val[k] = of * v;
      else {
        iR[k] = idx;
        jC[k] = idx;
      }
      ++k;
    };
    const auto& F = *p->F_max;
    const double w = f_ == DF::RelaxedQP ? p->w_QP : p->w_residual;
    switch (f_) {
      case DF::ExactQP:
        for (int i = 0; i < nl; ++i) diag(i, (*p->a_f)[i]);
        break;
      case DF::ExactLP:
      case DF::RelaxedLP:
        break;
      case DF::RelaxedQP:
      case DF::WeightedSquares:
      case DF::WeightedCubes:
      case DF::MinMax:
        for (int i = 0; i < nl; ++i) {
          const double a = (*p->a_f)[i], F2 = F[i] * F[i];
          const bool c = (*p->criterion)[i];
          double h = 0;
          if (f_ == DF::RelaxedQP)
            h = 2 * a;
          else if (c && f_ == DF::WeightedCubes)
            h = x ? 6 * a * std::abs((x[i] - (*p->T_s)[i]) / F[i]) / F2 : 0;
          else if (c && f_ == DF::MinMax)
            h = 2 * p->minmax_quadratic / F2;
          else
            h = 2 * a / F2;
          diag(i, h);
        }
        for (int j = 0; j < ng; ++j) diag(off_r + j, 2 * w * (*p->a_tau)[j]);
        break;
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn st, Index, const Number* x, const Number*,
                         const Number*, Index, const Number* g, const Number*, Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status = st;
    for (int i = 0; i < nl; ++i) (*T)[i] = x[i];
    // largest violation of the equality rows of the exact forms (for the infeasible verdict)
    final_violation = 0;
    if (f_ == DF::ExactQP || f_ == DF::ExactLP)
      for (int j = 0; j < ng; ++j)
        final_violation = std::max(final_violation, std::abs(g[j] + (*p->tau)[j]));
  }

 private:
  DF f_;
};

class IpoptBackend : public Backend {
 public:
  IpoptBackend(DF f, const DistributionOptions& o) : f_(f), nlp_(new DistributionNlp(f)) {
    app_ = IpoptApplicationFactory();
    auto& opt = *app_->Options();
    opt.SetIntegerValue("print_level", o.print_level);
    opt.SetStringValue("sb", "yes");
    opt.SetNumericValue("tol", o.tolerance);
    opt.SetNumericValue("acceptable_tol", std::max(1e-8, o.tolerance));
    opt.SetIntegerValue("max_iter", o.max_iterations);
    // absolute feasibility: the relaxed LP multiplies residual errors by w_LP
    opt.SetNumericValue("constr_viol_tol", 1e-9);
    opt.SetNumericValue("compl_inf_tol", 1e-9);
    opt.SetNumericValue("max_cpu_time", o.time_limit_s);
    if (f != DF::ExactLP && f != DF::RelaxedLP) opt.SetStringValue("mu_strategy", "adaptive");
    opt.SetStringValue("jac_c_constant", "yes");
    opt.SetStringValue("jac_d_constant", "yes");
    if (f != DF::WeightedCubes) opt.SetStringValue("hessian_constant", "yes");
    opt.SetStringValue("linear_solver", "mumps");
    // LPs: Mehrotra's predictor-corrector (measured: the default monotone/adaptive barrier
    // stops far from the LP optimum when w_LP = 1e8 makes the costs span 8 decades).
    if (f == DF::ExactLP || f == DF::RelaxedLP) opt.SetStringValue("mehrotra_algorithm", "yes");
    init_status_ = app_->Initialize();
  }

  BackendResult solve(const FrameProblem& p, Eigen::VectorXd& T) override {
    BackendResult out;
    if (init_status_ != Ipopt::Solve_Succeeded) {
      out.status.code = StatusCode::NumericalFailure;
      out.status.message = "Ipopt failed to initialise";
      return out;
    }
    auto* nlp = static_cast<DistributionNlp*>(Ipopt::GetRawPtr(nlp_));
    nlp->p = &p;
    nlp->T = &T;
    nlp->layout();
    const Ipopt::ApplicationReturnStatus st = app_->OptimizeTNLP(nlp_);
    auto stats = app_->Statistics();
    if (Ipopt::IsValid(stats)) {
      out.iterations = stats->IterationCount();
      double di, cv, co, kkt;
      stats->ScaledInfeasibilities(di, cv, co, kkt);
      out.solver_kkt = kkt;
    }
    const bool exact = f_ == DF::ExactQP || f_ == DF::ExactLP;
    switch (st) {
      case Ipopt::Solve_Succeeded:
        out.status.code = StatusCode::Ok;
        break;
      case Ipopt::Solved_To_Acceptable_Level:
        out.status.code = StatusCode::Ok;
        out.status.message = "Ipopt: solved to acceptable level only";
        break;
      case Ipopt::Infeasible_Problem_Detected:
        out.status.code = StatusCode::Infeasible;
        out.status.message =
            "infeasible: tau_G cannot be produced by admissible tensions (Ipopt: "
            "infeasible problem detected)";
        break;
      case Ipopt::Maximum_Iterations_Exceeded:
      case Ipopt::Maximum_CpuTime_Exceeded:
        out.status.code = StatusCode::IterationLimit;
        out.status.message = st == Ipopt::Maximum_Iterations_Exceeded ? "Ipopt: maximum iterations"
                                                                      : "Ipopt: time limit";
        break;
      case Ipopt::Not_Enough_Degrees_Of_Freedom:
        if (exact) {
          // more torque equations than free tensions: feasible only if tau is in the range
          // of J^T; decide by dense least squares (only small problems get here)
          const Eigen::MatrixXd Jt = Eigen::MatrixXd(p.J->transpose());
          const Eigen::VectorXd Tls = Jt.colPivHouseholderQr().solve(-*p.tau);
          const double miss = (*p.tau + Jt * Tls).norm();
          if (miss > 1e-8 * (1 + p.tau->norm())) {
            out.status.code = StatusCode::Infeasible;
            out.status.message = "infeasible: " + std::to_string(p.ng()) + " torque equations, " +
                                 std::to_string(p.nl()) +
                                 " paths, tau_G outside the range of J^T "
                                 "(least-squares miss " +
                                 std::to_string(miss) + ")";
            break;
          }
        }
        out.status.code = StatusCode::NumericalFailure;
        out.status.message =
            "Ipopt: not enough degrees of freedom (fewer free tensions than torque "
            "equations)";
        break;
      default: {
        std::ostringstream s;
        if (exact && nlp->final_violation > 1e-6) {
          out.status.code = StatusCode::Infeasible;
          s << "infeasible: Ipopt stopped (return code " << static_cast<int>(st)
            << ") with torque violation " << nlp->final_violation;
        } else {
          out.status.code = StatusCode::NumericalFailure;
          s << "Ipopt failed with return code " << static_cast<int>(st);
        }
        out.status.message = s.str();
      }
    }
    if (exact && out.status.code == StatusCode::IterationLimit && nlp->final_violation > 1e-3) {
      out.status.code = StatusCode::Infeasible;
      out.status.message +=
          "; torque violation " + std::to_string(nlp->final_violation) + ": probably infeasible";
    }
    return out;
  }

 private:
  DF f_;
  Ipopt::SmartPtr<Ipopt::TNLP> nlp_;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  Ipopt::ApplicationReturnStatus init_status_;
};

}  // namespace

std::unique_ptr<Backend> makeIpoptBackend(DistributionFormulation f, const DistributionOptions& o) {
  return std::make_unique<IpoptBackend>(f, o);
}

}  // namespace somato::distribution
