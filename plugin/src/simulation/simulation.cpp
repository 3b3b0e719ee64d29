#include <somato/plugin/simulation/simulation.h>

#include <somato/plugin/system/convert.h>

#include "number_text.h"
#include "system/reroot.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

namespace somato {

namespace {

std::unique_ptr<SimTK::Integrator> makeIntegrator(IntegratorKind kind, const SimTK::System& sys) {
  switch (kind) {
    case IntegratorKind::RungeKuttaMerson:
      return std::make_unique<SimTK::RungeKuttaMersonIntegrator>(sys);
    case IntegratorKind::RungeKuttaFeldberg:
      return std::make_unique<SimTK::RungeKuttaFeldbergIntegrator>(sys);
    case IntegratorKind::RungeKutta3:
      return std::make_unique<SimTK::RungeKutta3Integrator>(sys);
    case IntegratorKind::CPodes:
      return std::make_unique<SimTK::CPodesIntegrator>(sys, SimTK::CPodes::BDF,
                                                       SimTK::CPodes::Newton);
    case IntegratorKind::Verlet:
      return std::make_unique<SimTK::VerletIntegrator>(sys);
    case IntegratorKind::Rosenbrock:
      break;  // SimulationRun::RosenbrockStepper
    case IntegratorKind::DormandPrince:
      break;  // SimulationRun::DormandPrinceStepper
  }
  throw std::logic_error("unknown integrator");
}

/// The step one of our steppers tries from t toward t_end: the controller's h (or the fixed
/// step), at most max_step_s; within 5 % of t_end it lands there, within two steps it halves
/// what is left.
double stepToTry(const SimulationOptions& opt, double h, double t, double t_end) {
  if (opt.fixed_step_s > 0) h = opt.fixed_step_s;
  if (opt.max_step_s > 0) h = std::min(h, opt.max_step_s);
  const double left = t_end - t;
  if (h > 0.95 * left) return left;
  if (h > 0.5 * left) return 0.5 * left;
  return h;
}

/// A trial step's verdict from its error (x accuracy; not finite if the trial failed) and the
/// message of a failed evaluation ("" if none). True: accept. A failed fixed step throws.
bool acceptTrial(const SimulationOptions& opt, double h, double err, std::string& why) {
  if (!std::isfinite(err) && why.empty()) why = "non-finite state";
  if (opt.fixed_step_s > 0) {
    if (!why.empty()) throw std::runtime_error("fixed step " + timeText(h) + " s failed: " + why);
    return true;
  }
  return err <= 1;
}

/// After a rejection: throws if the next step size is below its floor or the step was tried
/// too often.
void checkStepFloor(const char* integrator, double h_next, double t, int attempt, double err,
                    const std::string& why) {
  if (h_next < 1e-14 * std::max(1.0, t) || attempt > 60)
    throw std::runtime_error(std::string(integrator) + ": step size " + timeText(h_next) +
                             " s below its floor (last error " + timeText(err) + " x accuracy" +
                             (why.empty() ? "" : "; " + why) + ")");
}

/// The next step size after an accepted step h: the controller's h_next, except that a step
/// cut short to land on a report time keeps the size tried before (h_prev).
double nextStepSize(double h, double h_prev, double h_next) {
  return h < h_prev ? std::max(h_prev, h_next) : h_next;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// ROS2 (Verwer, Spee, Blom, Hundsdorfer 1999, SIAM J Sci Comput 20:1456): for y' = F(y),
//   W k1 = F(y_n),   W k2 = F(y_n + h k1) - 2 k1,   y_n+1 = y_n + 3/2 h k1 + 1/2 h k2,
//   W = I - g h A,   g = 1 + 1/sqrt(2),
// second order for *any* A (a W-method) and L-stable when A is the exact Jacobian; the
// embedded first-order solution y_n + h k1 gives the error estimate h/2 (k1 + k2).
// y = (q, u, z) of the Simbody state; A has the blocks dq'/du = N, du'/du = -M^-1 C,
// du'/dq = -M^-1 K N^-1 (C, K from WireForceElement::tensionLinearization), the rest 0, so
// a solve W k = r is one Cholesky solve of the nu x nu matrix S = M + g h C + (g h)^2 K:
//   S k_u = M r_u - g h K N^-1 r_q,   k_q = r_q + g h N k_u,   k_z = r_z.
class SimulationRun::RosenbrockStepper {
 public:
  explicit RosenbrockStepper(const SimulationModel& sim) : sim_(sim) {}

  /// Advances `s` by accepted steps to t_end (counted in st: steps, rejections,
  /// evaluations). `s` is only ever overwritten by an accepted step. Throws std::runtime_error when
  /// the step size falls below its floor (naming it) or a fixed step fails; evaluation errors of a
  /// trial step (e.g. a non-finite tension) reject it and shrink the step.
  void advance(SimTK::State& s, double t_end, SimulationReport& st) {
    const SimulationOptions& opt = sim_.options();
    const SimTK::MultibodySystem& sys = sim_.simulatedSystem().system();
    const SimTK::SimbodyMatterSubsystem& matter = sim_.simulatedSystem().matter();
    const int nq = s.getNQ(), nu = s.getNU(), nz = s.getNZ();
    const double g = 1 + 1 / std::sqrt(2.0);
    w_ = s;  // the discrete variables (active tensions) as the control left them
    if (!(h_ > 0)) h_ = std::min(1e-4, std::max(t_end - s.getTime(), 1e-12));
    while (s.getTime() < t_end * (1 - 1e-15) - 1e-15) {
      const double t = s.getTime();
      sys.realize(s, SimTK::Stage::Acceleration);  // throws on a non-finite force
      ++st.evaluations;
      const SimTK::Vector& f0 = s.getYDot();
      y0_ = s.getY();
      f0_ = f0;
      matter.calcM(s, Msim_);
      M_.resize(nu, nu);
      for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nu; ++j) M_(i, j) = Msim_(i, j);
      sim_.forces().tensionLinearization(s, K_, C_);
      for (int attempt = 0;; ++attempt) {
        const double h = stepToTry(opt, h_, t, t_end);
        S_ = M_ + (g * h) * C_ + (g * h) * (g * h) * K_;
        llt_.compute(S_);
        solve(s, f0_, k1_, g * h, nq, nu);
        double err = std::numeric_limits<double>::infinity();
        std::string why;
        try {
          w_.setTime(t + h);
          ytmp_ = y0_ + h * k1_;
          w_.updY() = ytmp_;
          ++st.evaluations;
          sys.realize(w_, SimTK::Stage::Acceleration);
          r_ = w_.getYDot() - 2.0 * k1_;
          solve(s, r_, k2_, g * h, nq, nu);
          ynew_ = y0_ + (1.5 * h) * k1_ + (0.5 * h) * k2_;
          e_ = (0.5 * h) * (k1_ + k2_);
          err = errorNorm(s, nq, nu, nz) / opt.accuracy;
        } catch (const std::exception& ex) {
          why = ex.what();
        }
        if (acceptTrial(opt, h, err, why)) {
          s.setTime(t + h);
          s.updY() = ynew_;
          sys.project(s, opt.accuracy);  // unit quaternions; constraints if any
          ++st.steps;
          if (opt.fixed_step_s <= 0)
            h_ = nextStepSize(
                h, h_, h * std::min(4.0, std::max(0.2, 0.9 / std::sqrt(std::max(err, 1e-12)))));
          break;
        }
        ++st.rejected_steps;
        h_ = h * (std::isfinite(err) ? std::max(0.1, 0.9 / std::sqrt(err)) : 0.1);
        checkStepFloor("rosenbrock", h_, t, attempt, err, why);
      }
    }
  }

 private:
  /// k = W^-1 r (see above); s realized to Position at y_n.
  void solve(const SimTK::State& s, const SimTK::Vector& r, SimTK::Vector& k, double gh, int nq,
             int nu) {
    rq_.resize(nq);
    for (int i = 0; i < nq; ++i) rq_[i] = r[i];
    sim_.simulatedSystem().matter().multiplyByNInv(s, false, rq_, v_);
    Eigen::VectorXd rhs(nu), vq(nu);
    for (int i = 0; i < nu; ++i) {
      rhs[i] = r[nq + i];
      vq[i] = v_[i];
    }
    rhs = M_ * rhs - gh * (K_ * vq);
    const Eigen::VectorXd ku = llt_.solve(rhs);
    ku_.resize(nu);
    for (int i = 0; i < nu; ++i) ku_[i] = ku[i];
    sim_.simulatedSystem().matter().multiplyByN(s, false, ku_, nku_);
    k = r;
    for (int i = 0; i < nq; ++i) k[i] = r[i] + gh * nku_[i];
    for (int i = 0; i < nu; ++i) k[nq + i] = ku[i];
  }

  /// RMS of e_ over q (mapped to u units by N^-1), u and z, each relative to max(1, |y|).
  double errorNorm(const SimTK::State& s, int nq, int nu, int nz) {
    rq_.resize(nq);
    for (int i = 0; i < nq; ++i) rq_[i] = e_[i];
    sim_.simulatedSystem().matter().multiplyByNInv(s, false, rq_, v_);
    double sum = 0;
    for (int i = 0; i < nu; ++i) sum += v_[i] * v_[i];
    for (int i = nq; i < nq + nu + nz; ++i) {
      const double sc = std::max(1.0, std::max(std::abs(y0_[i]), std::abs(ynew_[i])));
      sum += (e_[i] / sc) * (e_[i] / sc);
    }
    const int n = 2 * nu + nz;
    return n > 0 ? std::sqrt(sum / n) : 0;
  }

  const SimulationModel& sim_;
  double h_ = 0;  ///< the next step size to try (s), kept across report intervals
  SimTK::State w_;
  SimTK::Matrix Msim_;
  Eigen::MatrixXd M_, K_, C_, S_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  SimTK::Vector y0_, f0_, k1_, k2_, r_, ytmp_, ynew_, e_, rq_, v_, nku_, ku_;
};

// ---------------------------------------------------------------------------------------
// Dormand & Prince 5(4) (J Comput Appl Math 6:19, 1980; Hairer, Norsett & Wanner, Solving ODEs
// I, section II.5): 7 stages, the 7th is the first of the next step (FSAL), so 6 evaluations
// per step; local extrapolation (the 5th-order solution is kept), error estimate from the
// embedded 4th-order one. Step size by Gustafsson's PI controller as in Hairer's DOPRI5
// (exponents 0.17 and 0.04, safety 0.9, growth in [0.2, 5], no growth right after a
// rejection). Error norm as the Rosenbrock stepper's: RMS over q (mapped to u units by N^-1),
// u and z, u and z relative to max(1, |y|), and the two energy integrals each on their own.
//
// Report times inside a step are filled by the method's 4th-order continuous extension
// (Dormand & Prince 1986; Hairer et al. II.6) instead of shortening steps to land on them,
// unless the caller asks to land (the end of a run, or a control changes the state there).
// The stepper then carries the integration state (t_n, y_n, y'_n) ahead of the reported one.
class SimulationRun::DormandPrinceStepper {
 public:
  explicit DormandPrinceStepper(const SimulationRun& run) : sim_(run.model()), run_(run) {}

  /// Forget the integration state: the next advance() starts from the state it is given
  /// (at the start of a run: the state may have been changed since, discrete variables too).
  void restart() { have_ = false; }

  /// Brings `s` to t_next by steps that never pass t_limit (>= t_next; the end of the run or
  /// the next control instant) and end exactly there when they reach it. If a step ends on
  /// t_next, `s` is the integration state; else `s` gets the continuous extension's value at
  /// t_next (projected: unit quaternions). A state other than the one last given back (or
  /// after restart()) restarts the integration from it. Throws as RosenbrockStepper::advance.
  void advance(SimTK::State& s, double t_next, double t_limit, SimulationReport& st) {
    const SimulationOptions& opt = sim_.options();
    const SimTK::MultibodySystem& sys = sim_.simulatedSystem().system();
    const int nq = s.getNQ(), nu = s.getNU(), nz = s.getNZ(), ny = s.getNY();
    // A control may have changed the state's discrete variables (active tensions): restart.
    if (!(have_ && !run_.control_ && s.getTime() == t_out_ && map(s.getY()) == y_out_)) {
      w_ = s;  // the discrete variables (active tensions) as the control left them
      t_ = s.getTime();
      y_ = map(s.getY());
      eval(t_, y_, k_[0]);
      ++st.evaluations;
      have_ = true;
      last_h_ = 0;
    }
    if (!(h_ > 0)) h_ = std::min(1e-4, std::max(t_next - t_, 1e-12));
    static const double c[7] = {0, 1. / 5, 3. / 10, 4. / 5, 8. / 9, 1, 1};
    static const double a[7][6] = {
        {0, 0, 0, 0, 0, 0},
        {1. / 5, 0, 0, 0, 0, 0},
        {3. / 40, 9. / 40, 0, 0, 0, 0},
        {44. / 45, -56. / 15, 32. / 9, 0, 0, 0},
        {19372. / 6561, -25360. / 2187, 64448. / 6561, -212. / 729, 0, 0},
        {9017. / 3168, -355. / 33, 46732. / 5247, 49. / 176, -5103. / 18656, 0},
        {35. / 384, 0, 500. / 1113, 125. / 192, -2187. / 6784, 11. / 84}};
    // 5th-order weights minus the embedded 4th-order ones (the 7th stage's weight included).
    static const double e[7] = {71. / 57600,      0,         -71. / 16695, 71. / 1920,
                                -17253. / 339200, 22. / 525, -1. / 40};
    const double t_goal = t_next * (1 - 1e-15) - 1e-15;
    while (t_ < t_goal) {
      const double t = t_;
      for (int attempt = 0;; ++attempt) {
        const double h = stepToTry(opt, h_, t, t_limit);
        double err = std::numeric_limits<double>::infinity();
        std::string why;
        try {
          for (int i = 1; i < 7; ++i) {
            yt_ = y_;
            for (int j = 0; j < i; ++j)
              if (a[i][j] != 0) yt_.noalias() += (h * a[i][j]) * k_[j];
            eval(t + c[i] * h, yt_, k_[i]);
            ++st.evaluations;
          }
          // yt_ is now the 5th-order solution (stage 7's argument), k_[6] its derivative.
          err_.noalias() = (h * e[0]) * k_[0];
          for (int j = 2; j < 7; ++j) err_.noalias() += (h * e[j]) * k_[j];
          err = errorNorm(nq, nu, nz) / opt.accuracy;
        } catch (const std::exception& ex) {
          why = ex.what();
        }
        if (acceptTrial(opt, h, err, why)) {
          dense(h);  // the step's continuous extension, before y_ and k_ move on
          // Project the new state (unit quaternions; constraints if any) in the work state,
          // which the 7th stage left at (t + h, yt_), realized: nothing to recompute unless
          // the projection moves it.
          sys.project(w_, opt.accuracy);
          t_ = t + h;
          y_ = map(w_.getY());
          // FSAL unless the projection moved the state more than round-off.
          double moved = 0;
          for (int i = 0; i < ny; ++i)
            moved = std::max(moved, std::abs(y_[i] - yt_[i]) / std::max(1.0, std::abs(y_[i])));
          if (moved > 1e-13) {
            eval(t_, y_, k_[0]);
            ++st.evaluations;
          } else {
            std::swap(k_[0], k_[6]);
          }
          ++st.steps;
          if (opt.fixed_step_s <= 0) {
            double fac = 0.9 * std::pow(std::max(err, 1e-12), -0.17) * std::pow(err_old_, 0.04);
            fac = std::min(rejected_last_ ? 1.0 : 5.0, std::max(0.2, fac));
            h_ = nextStepSize(h, h_, h * fac);
            err_old_ = std::max(err, 1e-4);
          }
          rejected_last_ = false;
          break;
        }
        ++st.rejected_steps;
        rejected_last_ = true;
        h_ = h * (std::isfinite(err) ? std::max(0.2, 0.9 * std::pow(err, -0.2)) : 0.1);
        checkStepFloor("dopri5", h_, t, attempt, err, why);
      }
    }
    // Give the state at t_next back: the integration state, or the extension's value.
    s.setTime(t_next);
    if (!(t_ > t_next * (1 + 1e-15) + 1e-15)) {  // a step ended on t_next
      s.setTime(t_);
      map(s.updY()) = y_;
    } else {
      const double th = (t_next - (t_ - last_h_)) / last_h_, th1 = 1 - th;
      map(s.updY()) = r_[0] + th * (r_[1] + th1 * (r_[2] + th * (r_[3] + th1 * r_[4])));
      sys.project(s, opt.accuracy);
    }
    t_out_ = s.getTime();
    y_out_ = map(s.getY());
  }

 private:
  static Eigen::Map<const Eigen::VectorXd> map(const SimTK::Vector& v) {
    return {v.getContiguousScalarData(), static_cast<Eigen::Index>(v.size())};
  }
  static Eigen::Map<Eigen::VectorXd> map(SimTK::Vector& v) {
    return {v.updContiguousScalarData(), static_cast<Eigen::Index>(v.size())};
  }
  /// f = y' at (t, y), through the work state.
  void eval(double t, const Eigen::VectorXd& y, Eigen::VectorXd& f) {
    w_.setTime(t);
    map(w_.updY()) = y;
    // Throws on a non-finite force.
    sim_.simulatedSystem().system().realize(w_, SimTK::Stage::Acceleration);
    f = map(w_.getYDot());
  }
  /// The continuous extension of the accepted step h from y_ to yt_ (stages k_), Hairer's
  /// dense output of DOPRI5: y(t_n + th h) = r0 + th (r1 + (1-th) (r2 + th (r3 + (1-th) r4))).
  void dense(double h) {
    static const double d1 = -12715105075. / 11282082432., d3 = 87487479700. / 32700410799.,
                        d4 = -10690763975. / 1880347072., d5 = 701980252875. / 199316789632.,
                        d6 = -1453857185. / 822651844., d7 = 69997945. / 29380423.;
    r_[0] = y_;
    r_[1] = yt_ - y_;
    r_[2] = h * k_[0] - r_[1];
    r_[3] = r_[1] - h * k_[6] - r_[2];
    r_[4] = h * (d1 * k_[0] + d3 * k_[2] + d4 * k_[3] + d5 * k_[4] + d6 * k_[5] + d7 * k_[6]);
    last_h_ = h;
  }
  /// RMS of err_ over q (mapped to u units by N^-1 at the step's end: w_ holds the 7th
  /// stage, realized there), u and z, each relative to max(1, |y|) of the start and the end
  /// of the step -- except the two energy integrals (dissipated, active work), which are held
  /// to the accuracy each on its own: they feed nothing back, so an RMS would let their error
  /// accumulate unseen (sqrt(n) x larger per step) and the energy budget would not close.
  double errorNorm(int nq, int nu, int nz) {
    rq_.resize(nq);
    for (int i = 0; i < nq; ++i) rq_[i] = err_[i];
    sim_.simulatedSystem().matter().multiplyByNInv(w_, false, rq_, v_);
    const int ze = nq + nu + sim_.forces().energyIntegralZIndex(w_);
    double sum = 0, worst = 0;
    for (int i = 0; i < nu; ++i) sum += v_[i] * v_[i];
    for (int i = nq; i < nq + nu + nz; ++i) {
      const double sc = std::max(1.0, std::max(std::abs(y_[i]), std::abs(yt_[i])));
      const double r = err_[i] / sc;
      if (i == ze || i == ze + 1)
        worst = std::max(worst, std::abs(r));
      else
        sum += r * r;
    }
    const int n = 2 * nu + nz - 2;
    return std::max(worst, n > 0 ? std::sqrt(sum / n) : 0.0);
  }

  const SimulationModel& sim_;
  const SimulationRun& run_;
  double h_ = 0;  ///< the next step size to try (s), kept across report intervals
  double err_old_ = 1e-4;
  bool rejected_last_ = false;
  bool have_ = false;  ///< (t_, y_, k_[0]) is the integration state
  double t_ = 0;       ///< integration time (s), >= the last reported time
  double last_h_ = 0;  ///< the last accepted step (its extension is r_), 0 = none
  double t_out_ = 0;   ///< the state last given back
  Eigen::VectorXd y_out_;
  SimTK::State w_;
  Eigen::VectorXd y_, yt_, err_, k_[7], r_[5];
  SimTK::Vector rq_, v_;
};

IntegratorKind integratorFromString(const std::string& name) {
  if (name == "dopri5") return IntegratorKind::DormandPrince;
  if (name == "rosenbrock" || name == "ros2") return IntegratorKind::Rosenbrock;
  if (name == "rkmerson") return IntegratorKind::RungeKuttaMerson;
  if (name == "rkfeldberg") return IntegratorKind::RungeKuttaFeldberg;
  if (name == "rk3") return IntegratorKind::RungeKutta3;
  if (name == "cpodes") return IntegratorKind::CPodes;
  if (name == "verlet") return IntegratorKind::Verlet;
  throw std::invalid_argument("unknown integrator '" + name +
                              "' (dopri5, rosenbrock, rkmerson, rkfeldberg, rk3, cpodes, verlet)");
}

const char* toString(IntegratorKind kind) {
  switch (kind) {
    case IntegratorKind::RungeKuttaMerson:
      return "rkmerson";
    case IntegratorKind::RungeKuttaFeldberg:
      return "rkfeldberg";
    case IntegratorKind::RungeKutta3:
      return "rk3";
    case IntegratorKind::CPodes:
      return "cpodes";
    case IntegratorKind::Verlet:
      return "verlet";
    case IntegratorKind::Rosenbrock:
      return "rosenbrock";
    case IntegratorKind::DormandPrince:
      return "dopri5";
  }
  return "?";
}

const std::vector<std::string>& SimulationRecord::energyLabels() {
  static const std::vector<std::string> labels = {"kinetic_J",           "gravity_potential_J",
                                                  "elastic_potential_J", "dissipated_J",
                                                  "active_work_J",       "total_J"};
  return labels;
}

SimulationModel::SimulationModel(Model model, SimulationOptions options)
    : options_(std::move(options)) {
  if (!(options_.virtual_link_mass_kg > 0) && !model.virtual_links.empty() &&
      !(options_.quasi_static_virtual_links && options_.forces.dampers))
    throw std::invalid_argument(
        "Simulation: virtual_link_mass_kg must be > 0 (the mass matrix "
        "is singular with massless virtual links)");
  SystemOptions so;
  so.virtual_link_mass_kg = options_.virtual_link_mass_kg;
  so.virtual_link_radius_m = options_.virtual_link_radius_m;
  system_ = std::make_unique<SomatoSystem>(std::move(model), so);
  const Model& m = system_->model();
  const Topology& topo = system_->topology();  // the model's (used before re-rooting)

  // Fixed bodies: the model's, then the API's.
  std::vector<Diagnostic> problems;
  auto addFixed = [&](const std::string& body, const SourceLocation& where, const char* origin) {
    const int link = topo.findLink(body);
    if (link < 0 || topo.links[link].is_virtual || m.findBody(body) < 0) {
      Diagnostic d;
      d.file = where.file.empty() ? m.source_file : where.file;
      d.line = where.line;
      d.element = "fixed";
      d.name = body;
      d.message = std::string(origin) + ": '" + body + "' is not a body of model '" + m.name + "'" +
                  (body == "ground" ? " (ground is already fixed)" : "");
      problems.push_back(d);
      return;
    }
    for (int l : fixed_links_)
      if (l == link) return;  // already fixed
    fixed_links_.push_back(link);
  };
  if (options_.use_model_fixed_bodies)
    for (const FixedBody& f : m.fixed_bodies) addFixed(f.body, f.where, "<fixed>");
  for (const std::string& b : options_.fixed_bodies) addFixed(b, {}, "fixed body");
  if (!problems.empty()) throw InputError(std::move(problems));

  // Default lengths (slack / rest lengths left empty) and the never-taut check.
  SimTK::State s0 = system_->makeDefaultState();
  StateWireKinematics kin(*system_);
  kin.computeLengths(s0);
  const Eigen::VectorXd default_lengths = kin.data().length_m;
  std::vector<PathForceParameters> params = resolveForceParameters(m, default_lengths);
  {
    std::vector<int> explicit_slack;
    for (size_t i = 0; i < m.wires.size(); ++i)
      if (m.wires[i].slack_length_m && *m.wires[i].slack_length_m > default_lengths[i])
        explicit_slack.push_back(static_cast<int>(i));
    if (!explicit_slack.empty()) {
      Eigen::VectorXd max_len = default_lengths;
      const Eigen::VectorXd c0 = defaultCoordinates(m, topo);
      std::mt19937 rng(12345);
      std::uniform_real_distribution<double> uni(-1, 1);
      SimTK::State s = s0;
      for (int sample = 0; sample < 500; ++sample) {
        Eigen::VectorXd c = c0;
        for (const Link& L : topo.links) {
          if (L.type == JointType::Custom) {  // its coordinates' finite ranges
            for (int a = 0; a < L.coord_count; ++a) {
              const JointCoordinate& jc = m.joints[L.joint].coordinates[a];
              if (std::isfinite(jc.min) && std::isfinite(jc.max))
                c[L.coord_offset + a] = jc.min + 0.5 * (uni(rng) + 1) * (jc.max - jc.min);
            }
            continue;
          }
          const int nrot = L.type == JointType::Pin ? 1 : (L.type == JointType::Weld ? 0 : 3);
          for (int a = 0; a < nrot; ++a)
            c[L.coord_offset + a] = (L.type == JointType::Pin ? 3.14 : 1.8) * uni(rng);
          if (!L.is_virtual && L.joint >= 0)
            for (const CoordinateRange& r : m.joints[L.joint].ranges) {
              const int ci = topo.findCoordinate(L.joint_name + "." + r.coordinate);
              if (ci >= 0) c[ci] = r.min + 0.5 * (uni(rng) + 1) * (r.max - r.min);
            }
        }
        system_->setCoordinates(s, c);
        system_->system().realize(s, SimTK::Stage::Position);
        kin.computeLengths(s);
        max_len = max_len.cwiseMax(kin.data().length_m);
      }
      for (int i : explicit_slack)
        if (*m.wires[i].slack_length_m > max_len[i]) {
          Diagnostic d;
          d.file = m.wires[i].where.file;
          d.line = m.wires[i].where.line;
          d.element = "wire";
          d.name = m.wires[i].name;
          d.message = "slack length " + std::to_string(*m.wires[i].slack_length_m) +
                      " m exceeds its length at every sampled pose (at most " +
                      std::to_string(max_len[i]) + " m): it never pulls";
          warnings_.push_back(d);
        }
    }
  }

  // The simulated model: re-rooted at the first fixed body, and without the virtual links
  // when they are quasi-static. The model's system stays for the coordinate mapping.
  std::vector<SimTK::Transform> X_G_fixed;
  for (int link : fixed_links_)
    X_G_fixed.push_back(system_->mobilizedBody(link).getBodyTransform(s0));
  rerooted_ = options_.fixed_body_as_root && !fixed_links_.empty();
  const bool quasi_static =
      options_.quasi_static_virtual_links && options_.forces.dampers && !m.virtual_links.empty();
  std::unique_ptr<Model> paths_model;
  if (rerooted_ || quasi_static) {
    std::vector<std::string> fixed_names;
    for (int link : fixed_links_) fixed_names.push_back(topo.links[link].name);
    paths_model = std::make_unique<Model>(
        rerooted_ ? detail::rerootedModel(m, fixed_names[0], X_G_fixed[0]) : m);
    paths_model->fixed_bodies.clear();
    Model dyn = *paths_model;
    if (quasi_static) {
      dyn.virtual_links.clear();
      dyn.wires.clear();
      dyn.cartilages.clear();
      dyn.markers.clear();
    }
    model_system_ = std::move(system_);
    system_ = std::make_unique<SomatoSystem>(std::move(dyn), so);
    const Topology& mt = model_system_->topology();
    const Topology& st = system_->topology();
    fixed_links_.clear();
    for (const std::string& n : fixed_names) fixed_links_.push_back(st.findLink(n));
    for (const Link& L : mt.links) {
      map_link_.push_back(st.findLink(L.name));
      map_parent_.push_back(L.parent < 0 ? -1 : st.findLink(mt.links[L.parent].name));
    }
  }
  if (quasi_static) {
    forces_ = std::make_unique<WireForceElement>(*system_, *paths_model, std::move(params),
                                                 options_.forces);
    const Topology& mt = model_system_->topology();
    map_vl_.assign(mt.links.size(), -1);
    for (int k = 0; k < forces_->quasiStaticLinkCount(); ++k)
      map_vl_[mt.findLink(forces_->quasiStaticLinkName(k))] = k;
  } else {
    forces_ = std::make_unique<WireForceElement>(*system_, std::move(params), options_.forces);
    map_vl_.assign(map_link_.size(), -1);
  }
  SimTK::SimbodyMatterSubsystem& matter = system_->updMatter();
  for (size_t k = 0; k < fixed_links_.size(); ++k) {
    if (k == 0 && rerooted_) {
      welds_.push_back(SimTK::ConstraintIndex());  // the root's Weld mobilizer
      continue;
    }
    const SimTK::MobilizedBody& mb = system_->mobilizedBody(fixed_links_[k]);
    SimTK::Constraint::Weld weld(matter.updGround(), X_G_fixed[k],
                                 const_cast<SimTK::MobilizedBody&>(mb), SimTK::Transform());
    welds_.push_back(weld.getConstraintIndex());
  }
  system_->updSystem().realizeTopology();
}

SimulationModel::~SimulationModel() = default;

SimTK::State SimulationModel::makeDefaultState() const {
  SimTK::State s = system_->makeDefaultState();
  system_->system().realize(s, SimTK::Stage::Velocity);
  return s;
}

void SimulationModel::toModelState(const SimTK::State& state, SimTK::State& ms) const {
  if (!model_system_) {
    ms = state;
    system_->system().realize(ms, SimTK::Stage::Velocity);
    return;
  }
  const Topology& mt = model_system_->topology();
  auto X_G = [&](int link) {
    return link < 0 ? SimTK::Transform() : system_->mobilizedBody(link).getBodyTransform(state);
  };
  auto V_G = [&](int link) {
    return link < 0 ? SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0))
                    : system_->mobilizedBody(link).getBodyVelocity(state);
  };
  ms.setTime(state.getTime());
  std::vector<SimTK::SpatialVec> V_vl(mt.links.size());
  std::vector<SimTK::Transform> X_qs;
  std::vector<SimTK::SpatialVec> V_qs;
  if (forces_->quasiStaticLinkCount() > 0) forces_->quasiStaticLinkMotions(state, X_qs, V_qs);
  for (size_t k = 0; k < mt.links.size(); ++k) {
    const SimTK::MobilizedBody& mb = model_system_->mobilizedBody(static_cast<int>(k));
    if (map_vl_[k] >= 0) {  // quasi-static link: F = parent body frame, M = link frame
      V_vl[k] = V_qs[map_vl_[k]];
      mb.setQToFitTransform(ms, X_qs[map_vl_[k]]);
      continue;
    }
    const SimTK::Transform X_GF = X_G(map_parent_[k]) * mb.getDefaultInboardFrame();
    const SimTK::Transform X_GM = X_G(map_link_[k]) * mb.getDefaultOutboardFrame();
    mb.setQToFitTransform(ms, ~X_GF * X_GM);
  }
  model_system_->system().realize(ms, SimTK::Stage::Position);
  for (size_t k = 0; k < mt.links.size(); ++k) {
    if (mt.links[k].dof_count == 0) continue;
    const SimTK::MobilizedBody& mb = model_system_->mobilizedBody(static_cast<int>(k));
    if (map_vl_[k] >= 0) {
      mb.setUToFitVelocity(ms, V_vl[k]);
      continue;
    }
    const SimTK::Transform XP = X_G(map_parent_[k]), XC = X_G(map_link_[k]);
    const SimTK::Transform X_GF = XP * mb.getDefaultInboardFrame();
    const SimTK::Transform X_GM = XC * mb.getDefaultOutboardFrame();
    const SimTK::SpatialVec VP = V_G(map_parent_[k]), VC = V_G(map_link_[k]);
    const SimTK::Vec3 v_F = VP[1] + VP[0] % (X_GF.p() - XP.p());
    const SimTK::Vec3 v_M = VC[1] + VC[0] % (X_GM.p() - XC.p());
    const SimTK::Vec3 w_FM = VC[0] - VP[0];
    const SimTK::Vec3 v_FM = v_M - v_F - VP[0] % (X_GM.p() - X_GF.p());
    mb.setUToFitVelocity(ms, SimTK::SpatialVec(~X_GF.R() * w_FM, ~X_GF.R() * v_FM));
  }
  // Energy integrals and active tensions are the force element's; the model state only
  // carries the pose and speeds.
  model_system_->system().realize(ms, SimTK::Stage::Velocity);
}

Eigen::VectorXd SimulationModel::modelCoordinates(const SimTK::State& state,
                                                  SimTK::State& model_state) const {
  if (!model_system_) return system_->getCoordinates(state);
  toModelState(state, model_state);
  return model_system_->getCoordinates(model_state);
}

Eigen::VectorXd SimulationModel::modelSpeeds(const SimTK::State& state,
                                             SimTK::State& model_state) const {
  if (!model_system_) return system_->getSpeeds(state);
  toModelState(state, model_state);
  return model_system_->getSpeeds(model_state);
}

SimulationRun::SimulationRun(const SimulationModel& model)
    : model_(model),
      forces_(&model.forces()),
      model_state_(model.system().makeDefaultState()),
      state_(model.makeDefaultState()) {}

SimulationRun::~SimulationRun() = default;

void SimulationRun::reset() {
  ros_.reset();  // step sizes and stages start afresh
  dopri_.reset();
  state_ = model_.makeDefaultState();
}

Eigen::VectorXd SimulationRun::modelCoordinates(const SimTK::State& state) {
  return model_.modelCoordinates(state, model_state_);
}

Eigen::VectorXd SimulationRun::modelSpeeds(const SimTK::State& state) {
  return model_.modelSpeeds(state, model_state_);
}

void SimulationRun::recordFrame(const SimTK::State& state, SimulationRecord& record) {
  model_.recordFrame(state, model_state_, record);
}

Simulation::Simulation(Model model, SimulationOptions options)
    : SimulationModel(std::move(model), std::move(options)), run_(*this) {}

Simulation::~Simulation() = default;

double SimulationModel::totalMass() const {
  double mass = 0;
  for (const Body& b : system_->model().bodies) mass += b.mass_kg;
  if (quasiStaticVirtualLinks()) return mass;
  return mass + options_.virtual_link_mass_kg * system_->model().virtual_links.size();
}

void SimulationModel::recordFrame(const SimTK::State& s, SimTK::State& model_state,
                                  SimulationRecord& rec) const {
  const SimTK::MultibodySystem& sys = system_->system();
  sys.realize(s, SimTK::Stage::Acceleration);  // fills the (mutable) cache only: no copy
  Eigen::VectorXd l, ldot, tp, t;
  forces_->evaluate(s, l, ldot, tp, t);
  rec.time_s.push_back(s.getTime());
  if (model_system_) {
    toModelState(s, model_state);
    rec.coordinates.push_back(model_system_->getCoordinates(model_state));
    rec.speeds.push_back(model_system_->getSpeeds(model_state));
  } else {
    rec.coordinates.push_back(system_->getCoordinates(s));
    rec.speeds.push_back(system_->getSpeeds(s));
  }
  rec.tensions_N.push_back(t);
  rec.lengths_m.push_back(l);
  Eigen::Matrix<double, 6, 1> e;
  const double ke = sys.calcKineticEnergy(s);
  const double pe = sys.calcPotentialEnergy(s);
  double elastic = 0;  // from the lengths just evaluated (no second pass over the paths)
  for (int i = 0; i < l.size(); ++i) elastic += elasticEnergy(forces_->parameters()[i], l[i]);
  const double diss = forces_->dissipatedEnergy(s), work = forces_->activeWork(s);
  e << ke, pe - elastic, elastic, diss, work, ke + pe + diss - work;
  rec.energy_J.push_back(e);
}

void SimulationModel::fixedBodyReaction(const SimTK::State& state, int k, Vec3& force_G_N,
                                        Vec3& moment_G_Nm) const {
  if (!welds_.at(k).isValid()) {  // the root's Weld mobilizer: its reaction on the body at M
    SimTK::Vector_<SimTK::SpatialVec> R;
    system_->matter().calcMobilizerReactionForces(state, R);
    const SimTK::MobilizedBody& mb = system_->mobilizedBody(fixed_links_[k]);
    const SimTK::SpatialVec& f = R[mb.getMobilizedBodyIndex()];
    // At M = the body origin (the weld's child frame is the body frame), in ground.
    moment_G_Nm = Vec3(f[0][0], f[0][1], f[0][2]);
    force_G_N = Vec3(f[1][0], f[1][1], f[1][2]);
    return;
  }
  const SimTK::Constraint& c = system_->matter().getConstraint(welds_.at(k));
  const SimTK::Vector_<SimTK::SpatialVec> F = c.getConstrainedBodyForcesAsVector(state);
  // Constrained bodies: 0 = ground, 1 = the fixed body. Constraint forces carry the opposite
  // sign of applied forces (Simbody's convention), so the force exerted on the body is -F.
  const SimTK::SpatialVec& f = F[1];
  moment_G_Nm = -Vec3(f[0][0], f[0][1], f[0][2]);
  force_G_N = -Vec3(f[1][0], f[1][1], f[1][2]);
}

SimulationReport SimulationRun::run(double duration_s, SimulationRecord& record) {
  SimulationReport report;
  const SimulationOptions& opt = model_.options();
  const SimTK::MultibodySystem& sys = model_.simulatedSystem().system();
  // Our own steppers advance state_ itself; Simbody's integrators their own state.
  const bool own = opt.integrator == IntegratorKind::Rosenbrock ||
                   opt.integrator == IntegratorKind::DormandPrince;
  std::unique_ptr<SimTK::Integrator> integ;
  if (opt.integrator == IntegratorKind::Rosenbrock) {
    if (!ros_) ros_ = std::make_unique<RosenbrockStepper>(model_);
  } else if (opt.integrator == IntegratorKind::DormandPrince) {
    if (!dopri_) dopri_ = std::make_unique<DormandPrinceStepper>(*this);
    dopri_->restart();  // the state (and its discrete variables) may have changed since
  } else {
    integ = makeIntegrator(opt.integrator, sys);
    integ->setAccuracy(opt.accuracy);
    if (opt.fixed_step_s > 0) integ->setFixedStepSize(opt.fixed_step_s);
    if (opt.max_step_s > 0) integ->setMaximumStepSize(opt.max_step_s);
    integ->setAllowInterpolation(false);
    integ->setReturnEveryInternalStep(false);
  }
  // The advancing state: state_ itself (our steppers) or the Simbody integrator's.
  auto current = [&]() -> const SimTK::State& { return own ? state_ : integ->getState(); };
  const double t0 = state_.getTime(), t_end = t0 + duration_s;
  // No setFinalTime: CPodes then ends the simulation one report early; the loop ends it.
  // A copied SimTK::State keeps only its Instance-stage cache, so state_ is realized again
  // after the integrator's state is copied into it (the Rosenbrock stepper may leave it at
  // Position after its projection): state() is realized to Velocity after run().
  auto realizeState = [&]() {
    if (!own) state_ = integ->getState();
    sys.realize(state_, SimTK::Stage::Velocity);
  };
  auto countSteps = [&]() {
    report.steps = integ->getNumStepsTaken();
    report.rejected_steps = integ->getNumStepsAttempted() - integ->getNumStepsTaken();
    report.evaluations = integ->getNumRealizations();
  };
  auto fail = [&](const std::string& why) {
    try {
      realizeState();
    } catch (const std::exception&) {  // a non-finite state: left unrealized, the status says why
    }
    report.status.code = StatusCode::IntegrationFailed;
    report.time_s = current().getTime();
    if (!own) countSteps();
    std::string msg = "simulation failed at time " + timeText(report.time_s) + " s: " + why;
    // The force element's problem is kept in the State it was evaluated on.
    std::string problem = forces_->problem(current()).message;
    if (problem.empty() && !own) problem = forces_->problem(integ->getAdvancedState()).message;
    if (!problem.empty() && why.find(problem) == std::string::npos)
      msg += " (last force problem: " + problem + ")";
    // Name the element most likely responsible: the largest tension of the last good frame.
    if (!record.tensions_N.empty() && record.tensions_N.back().size() > 0) {
      Eigen::Index i = 0;
      record.tensions_N.back().cwiseAbs().maxCoeff(&i);
      const PathForceParameters& p = forces_->parameters()[i];
      msg += "; largest tension at t = " + timeText(record.time_s.back()) +
             " s: " + (p.freeSign() ? "cartilage '" : "wire '") + p.name + "' " +
             timeText(record.tensions_N.back()[i]) + " N";
    }
    report.status.message = msg;
  };
  try {
    if (own)
      sys.realize(state_, SimTK::Stage::Acceleration);
    else
      integ->initialize(state_);
  } catch (const std::exception& e) {
    report.status.code = StatusCode::IntegrationFailed;
    report.time_s = t0;
    report.status.message =
        "simulation failed at time " + timeText(t0) + " s on start: " + e.what();
    return report;
  }
  if (record.time_s.empty()) recordFrame(current(), record);
  const double dt = opt.report_interval_s > 0 ? opt.report_interval_s : duration_s;
  const int n = std::max(1, static_cast<int>(std::ceil(duration_s / dt - 1e-9)));
  for (int k = 1; k <= n; ++k) {
    const double t_next = k == n ? t_end : t0 + k * dt;
    if (control_) {
      SimTK::State& adv = own ? state_ : integ->updAdvancedState();
      try {
        control_(model_, adv);
      } catch (const std::exception& e) {
        fail(std::string("control: ") + e.what());
        return report;
      }
      if (!own) integ->reinitialize(SimTK::Stage::Dynamics, false);
    }
    try {
      if (dopri_ && opt.integrator == IntegratorKind::DormandPrince) {
        // Land on report times only where the state must be exact: the end, and before a
        // control changes it; elsewhere the continuous extension fills them.
        dopri_->advance(state_, t_next, control_ ? t_next : t_end, report);
      } else if (own) {
        ros_->advance(state_, t_next, report);
      } else {
        while (integ->getTime() < t_next * (1 - 1e-15) - 1e-15) {
          const SimTK::Integrator::SuccessfulStepStatus st = integ->stepTo(t_next);
          if (st == SimTK::Integrator::EndOfSimulation) {
            fail("integrator stopped: " +
                 SimTK::Integrator::getTerminationReasonString(integ->getTerminationReason()));
            return report;
          }
        }
      }
    } catch (const std::exception& e) {
      fail(e.what());
      return report;
    }
    const SimTK::State& s = current();
    bool finite = true;
    for (int i = 0; i < s.getNY(); ++i) finite = finite && std::isfinite(s.getY()[i]);
    if (!finite) {
      fail("the state became non-finite");
      return report;
    }
    try {
      recordFrame(s, record);
    } catch (const std::exception& e) {
      fail(e.what());
      return report;
    }
    report.time_s = s.getTime();
  }
  if (!own) countSteps();
  try {
    realizeState();
  } catch (const std::exception& e) {
    fail(e.what());
    return report;
  }
  report.time_s = state_.getTime();
  return report;
}

}  // namespace somato
