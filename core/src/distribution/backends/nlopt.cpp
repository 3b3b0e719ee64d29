// Force distribution with NLopt's SLSQP (dense sequential quadratic programming) for the
// nonlinear physiological criteria: WeightedSquares, WeightedCubes (bounds only) and MinMax
// (x = [T, s] with the 2 N_l-sided constraints |T_i| / F_max,i <= s). SLSQP is dense
// (O(n^3) per iteration): meant for small and medium models and as a cross-check of Ipopt.
#include "distribution/backends/backend.h"

#include <nlopt.hpp>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace somato::distribution {
namespace {

using DF = DistributionFormulation;

class NloptBackend : public Backend {
 public:
  NloptBackend(DF f, const DistributionOptions& o) : f_(f), opt_(o) {}

  struct Ctx {
    const FrameProblem* p;
    DF f;
    Eigen::VectorXd r, br, grad_T;
    int evaluations = 0;
  };

  static double objective(unsigned n, const double* x, double* grad, void* data) {
    auto& c = *static_cast<Ctx*>(data);
    const FrameProblem& p = *c.p;
    const int nl = p.nl();
    Eigen::Map<const Eigen::VectorXd> T(x, nl);
    c.r = *p.tau + p.J->transpose() * T;
    c.br = (p.a_tau->array() * c.r.array()).matrix();
    double v = p.w_residual * c.r.dot(c.br);
    if (grad) {
      Eigen::Map<Eigen::VectorXd> g(grad, nl);
      g = 2 * p.w_residual * (*p.J * c.br);
    }
    const auto& F = *p.F_max;
    const auto& a = *p.a_f;
    for (int i = 0; i < nl; ++i) {
      const double y = (x[i] - (*p.T_s)[i]) / F[i];
      const bool crit = (*p.criterion)[i];
      if (crit && c.f == DF::WeightedCubes) {
        v += a[i] * std::abs(y) * y * y;
        if (grad) grad[i] += 3 * a[i] * y * std::abs(y) / F[i];
      } else {
        const double k = crit && c.f == DF::MinMax ? p.minmax_quadratic : a[i];
        v += k * y * y;
        if (grad) grad[i] += 2 * k * y / F[i];
      }
    }
    if (c.f == DF::MinMax) {
      v += x[nl];
      if (grad) grad[nl] = 1;
    }
    (void)n;
    ++c.evaluations;
    return v;
  }

  // MinMax constraints on criterion paths: (T_i - T_s,i)/F_i - s <= 0, -(T_i - T_s,i)/F_i - s <= 0.
  static void constraints(unsigned m, double* result, unsigned n, const double* x, double* grad,
                          void* data) {
    auto& c = *static_cast<Ctx*>(data);
    const FrameProblem& p = *c.p;
    const int nl = p.nl();
    const double s = x[nl];
    if (grad) std::fill(grad, grad + static_cast<size_t>(m) * n, 0.0);
    int row = 0;
    for (int sign : {1, -1})
      for (int i = 0; i < nl; ++i)
        if ((*p.criterion)[i]) {
          result[row] = sign * (x[i] - (*p.T_s)[i]) / (*p.F_max)[i] - s;
          if (grad) {
            grad[row * n + i] = sign / (*p.F_max)[i];
            grad[row * n + nl] = -1;
          }
          ++row;
        }
  }

  BackendResult solve(const FrameProblem& p, Eigen::VectorXd& T) override {
    BackendResult out;
    const int nl = p.nl();
    const bool minmax = f_ == DF::MinMax;
    const unsigned n = nl + (minmax ? 1 : 0);
    nlopt::opt opt(nlopt::LD_SLSQP, n);
    std::vector<double> lb(n, -HUGE_VAL), ub(n, HUGE_VAL), x(n);
    for (int i = 0; i < nl; ++i) {
      if ((*p.pull)[i]) lb[i] = 0;
      if (std::isfinite((*p.upper)[i])) ub[i] = (*p.upper)[i];
      x[i] = std::min(std::max(lb[i], T[i]), ub[i]);
    }
    if (minmax) {
      lb[nl] = 0;
      double s = 0;
      for (int i = 0; i < nl; ++i)
        if ((*p.criterion)[i]) s = std::max(s, std::abs(x[i] - (*p.T_s)[i]) / (*p.F_max)[i]);
      x[nl] = s;
    }
    opt.set_lower_bounds(lb);
    opt.set_upper_bounds(ub);
    Ctx ctx{&p, f_, {}, {}, {}, 0};
    opt.set_min_objective(&NloptBackend::objective, &ctx);
    if (minmax) {
      int ncrit = 0;
      for (int i = 0; i < nl; ++i) ncrit += (*p.criterion)[i] ? 1 : 0;
      std::vector<double> tol(2 * ncrit, 1e-12);
      opt.add_inequality_mconstraint(&NloptBackend::constraints, &ctx, tol);
    }
    opt.set_ftol_rel(std::max(1e-15, opt_.tolerance * 1e-2));
    opt.set_xtol_rel(std::max(1e-14, opt_.tolerance));
    opt.set_maxeval(std::max(100, opt_.max_iterations * 10));
    opt.set_maxtime(opt_.time_limit_s);
    double fmin = 0;
    try {
      const nlopt::result rc = opt.optimize(x, fmin);
      if (rc == nlopt::MAXEVAL_REACHED || rc == nlopt::MAXTIME_REACHED) {
        out.status.code = StatusCode::IterationLimit;
        out.status.message =
            rc == nlopt::MAXEVAL_REACHED ? "NLopt: evaluation limit" : "NLopt: time limit";
      } else {
        out.status.code = StatusCode::Ok;
      }
    } catch (const nlopt::roundoff_limited&) {
      out.status.code = StatusCode::Ok;
      out.status.message = "NLopt: stopped at round-off limit";
    } catch (const std::exception& e) {
      out.status.code = StatusCode::NumericalFailure;
      out.status.message = std::string("NLopt SLSQP failed: ") + e.what();
    }
    for (int i = 0; i < nl; ++i) T[i] = x[i];
    out.iterations = ctx.evaluations;
    return out;
  }

 private:
  DF f_;
  DistributionOptions opt_;
};

}  // namespace

std::unique_ptr<Backend> makeNloptBackend(DistributionFormulation f, const DistributionOptions& o) {
  return std::make_unique<NloptBackend>(f, o);
}

}  // namespace somato::distribution
