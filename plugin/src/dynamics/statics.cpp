#include <somato/plugin/dynamics/statics.h>

#include <somato/plugin/simulation/simulation.h>
#include <somato/plugin/system/convert.h>

#include "number_text.h"
#include "system/reroot.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace somato {

namespace {

std::string num(double x) { return timeText(x); }

}  // namespace

StaticSolver::StaticSolver(Model model, StaticsOptions options) : options_(std::move(options)) {
  if (!(options_.max_iterations >= 1) || !(options_.relative_tolerance > 0) ||
      !(options_.hessian_difference_step > 0) || !(options_.max_rotation_step_rad > 0) ||
      !(options_.max_translation_step_m > 0))
    throw std::invalid_argument(
        "StaticsOptions: max_iterations must be >= 1 and the "
        "tolerance, hessian_difference_step and step limits > 0");
  for (double e : options_.smoothing_widths_m)
    if (!(e > 0) || !std::isfinite(e))
      throw std::invalid_argument("StaticsOptions: smoothing widths must be finite and > 0 (m)");
  if (!(options_.smoothed_relative_tolerance > 0))
    throw std::invalid_argument("StaticsOptions: smoothed_relative_tolerance must be > 0");
  if (!(options_.toe_stretch_m >= 0 && std::isfinite(options_.toe_stretch_m)))
    throw std::invalid_argument("StaticsOptions: toe_stretch_m must be finite and >= 0 (m)");
  model_system_ = std::make_unique<SomatoSystem>(std::move(model));
  const Model& m = model_system_->model();
  const Topology& topo = model_system_->topology();

  // The fixed body: the model's, then the options'; at most one.
  std::vector<Diagnostic> problems;
  std::vector<std::string> fixed;
  auto addFixed = [&](const std::string& body, const SourceLocation& where, const char* origin) {
    const int link = topo.findLink(body);
    Diagnostic d;
    d.file = where.file.empty() ? m.source_file : where.file;
    d.line = where.line;
    d.element = "fixed";
    d.name = body;
    if (link < 0 || topo.links[link].is_virtual || m.findBody(body) < 0) {
      d.message = std::string(origin) + ": '" + body + "' is not a body of model '" + m.name + "'" +
                  (body == "ground" ? " (ground is already fixed)" : "");
      problems.push_back(d);
      return;
    }
    if (std::find(fixed.begin(), fixed.end(), body) != fixed.end()) return;
    fixed.push_back(body);
  };
  if (options_.use_model_fixed_bodies)
    for (const FixedBody& f : m.fixed_bodies) addFixed(f.body, f.where, "<fixed>");
  for (const std::string& b : options_.fixed_bodies) addFixed(b, {}, "fixed body");
  if (fixed.size() > 1) {
    Diagnostic d;
    d.file = m.source_file;
    d.element = "fixed";
    d.name = fixed[1];
    d.message = "statics supports one fixed body; got '" + fixed[0] + "' and '" + fixed[1] + "'" +
                (fixed.size() > 2 ? " and more" : "");
    problems.push_back(d);
  }
  if (problems.empty() && fixed.empty())
    for (const Link& L : topo.links)
      if (!L.is_virtual && L.parent < 0 && L.type == JointType::Free) {
        Diagnostic d;
        d.file = m.source_file;
        d.element = "joint";
        d.name = L.joint_name;
        d.message = "statics needs a fixed body: '" + L.name +
                    "' has a free joint to ground, "
                    "so the model has no equilibrium under gravity (give <fixed body=...> or "
                    "StaticsOptions::fixed_bodies)";
        problems.push_back(d);
        break;
      }
  if (!problems.empty()) throw InputError(std::move(problems));

  // Force laws exactly as Simulation resolves them: lengths at the model's default pose.
  const SimTK::State s0 = model_system_->makeDefaultState();
  {
    StateWireKinematics kin(*model_system_);
    kin.computeLengths(s0);
    params_ = resolveForceParameters(m, kin.data().length_m);
  }
  applyToeRegion(params_, options_.toe_stretch_m);  // as WireForceElement applies its options
  Model solved = m;
  if (!fixed.empty()) {
    fixed_body_ = fixed[0];
    const SimTK::Transform X_G =
        model_system_->mobilizedBody(topo.findLink(fixed_body_)).getBodyTransform(s0);
    solved = detail::rerootedModel(m, fixed_body_, X_G);  // as Simulation re-roots
  }
  solved.fixed_bodies.clear();
  SystemOptions so;
  so.virtual_link_mass_kg = 0;  // massless links: no gravity on them
  system_ = std::make_unique<SomatoSystem>(std::move(solved), so);
  const Topology& st = system_->topology();
  if (!fixed_body_.empty()) fixed_link_ = st.findLink(fixed_body_);
  for (const Body& b : system_->model().bodies) total_mass_kg_ += b.mass_kg;
}

StaticSolver::~StaticSolver() = default;

StaticsWorkspace::StaticsWorkspace(const StaticSolver& solver)
    : kin_(std::make_unique<StateWireKinematics>(solver.system())),
      model_state_(solver.modelSystem().makeDefaultState()) {
  const int n = solver.system().ndof();
  body_forces_.resize(solver.system().matter().getNumBodies());
  T_.resize(solver.parameters().size());
  g_scratch_.resize(n);
  H_.resize(n, n);
  region_.resize(solver.parameters().size());
}

StaticsWorkspace::~StaticsWorkspace() = default;
StaticsWorkspace::StaticsWorkspace(StaticsWorkspace&&) noexcept = default;
StaticsWorkspace& StaticsWorkspace::operator=(StaticsWorkspace&&) noexcept = default;

double StaticSolver::weight() const {
  return total_mass_kg_ * system_->model().gravity_m_per_s2.norm();
}

SimTK::State StaticSolver::makeDefaultState() const { return system_->makeDefaultState(); }

double StaticSolver::energy(const SimTK::State& state, double* gravity_J, double* elastic_J) const {
  StaticsWorkspace ws(*this);
  return energy(state, ws, gravity_J, elastic_J);
}

double StaticSolver::energy(const SimTK::State& state, StaticsWorkspace& ws, double* gravity_J,
                            double* elastic_J) const {
  const Topology& st = system_->topology();
  const Vec3 g = system_->model().gravity_m_per_s2;
  double vg = 0;
  for (size_t k = 0; k < st.links.size(); ++k) {
    const Link& L = st.links[k];
    if (L.is_virtual) continue;
    const Body& b = system_->model().bodies[L.element];
    const SimTK::Vec3 c = system_->mobilizedBody(static_cast<int>(k))
                              .findStationLocationInGround(state, toSimTK(b.com_B_m));
    vg -= b.mass_kg * g.dot(toEigen(c));
  }
  ws.kin_->computeLengths(state);
  double ve = 0;
  const Eigen::VectorXd& l = ws.kin_->data().length_m;
  for (int i = 0; i < l.size(); ++i) ve += smoothedElasticEnergy(params_[i], l[i], ws.smoothing_m_);
  if (gravity_J) *gravity_J = vg;
  if (elastic_J) *elastic_J = ve;
  return vg + ve;
}

void StaticSolver::gradient(const SimTK::State& state, Eigen::VectorXd& g) const {
  StaticsWorkspace ws(*this);
  gradient(state, ws, g);
}

void StaticSolver::gradient(const SimTK::State& state, StaticsWorkspace& ws,
                            Eigen::VectorXd& g) const {
  ws.kin_->compute(state, false);
  const Eigen::VectorXd& l = ws.kin_->data().length_m;
  Eigen::VectorXd& T = ws.T_;
  if (ws.frozen_)  // the Hessian's smooth extension: each wire keeps its branch of the law
    for (int i = 0; i < l.size(); ++i)
      T[i] = springTensionOnRegion(params_[i], l[i], ws.region_[i]);
  else
    for (int i = 0; i < l.size(); ++i)
      T[i] = smoothedSpringTension(params_[i], l[i], ws.smoothing_m_);
  g.noalias() = ws.kin_->data().J.transpose() * T;
  // Gravity: m g at every mass centre, through Simbody's J^T.
  const SimTK::SimbodyMatterSubsystem& matter = system_->matter();
  const Topology& st = system_->topology();
  const SimTK::Vec3 grav = toSimTK(system_->model().gravity_m_per_s2);
  ws.body_forces_.setToZero();
  for (size_t k = 0; k < st.links.size(); ++k) {
    const Link& L = st.links[k];
    if (L.is_virtual) continue;
    const Body& b = system_->model().bodies[L.element];
    matter.addInStationForce(state,
                             system_->mobilizedBody(static_cast<int>(k)).getMobilizedBodyIndex(),
                             toSimTK(b.com_B_m), b.mass_kg * grav, ws.body_forces_);
  }
  matter.multiplyBySystemJacobianTranspose(state, ws.body_forces_, ws.tau_);
  for (int d = 0; d < g.size(); ++d) g[d] -= ws.tau_[d];
}

void StaticSolver::tensions(const SimTK::State& state, Eigen::VectorXd& length_m,
                            Eigen::VectorXd& tension_N) const {
  StaticsWorkspace ws(*this);
  tensions(state, ws, length_m, tension_N);
}

void StaticSolver::tensions(const SimTK::State& state, StaticsWorkspace& ws,
                            Eigen::VectorXd& length_m, Eigen::VectorXd& tension_N) const {
  ws.kin_->computeLengths(state);
  length_m = ws.kin_->data().length_m;
  tension_N.resize(length_m.size());
  for (int i = 0; i < length_m.size(); ++i)
    tension_N[i] = passiveTension(params_[i], length_m[i], 0);
}

void StaticSolver::perturb(SimTK::State& state, const Eigen::VectorXd& du) const {
  if (du.size() != system_->ndof())
    throw std::invalid_argument("StaticSolver::perturb: expected " +
                                std::to_string(system_->ndof()) + " increments");
  const Topology& st = system_->topology();
  for (size_t k = 0; k < st.links.size(); ++k) {
    const Link& L = st.links[k];
    if (L.dof_count == 0) continue;
    const SimTK::MobilizedBody& mb = system_->mobilizedBody(static_cast<int>(k));
    const int o = L.dof_offset;
    if (L.type == JointType::Pin || L.type == JointType::Custom) {  // q = u-integral
      for (int i = 0; i < L.dof_count; ++i)
        if (du[o + i] != 0) mb.setOneQ(state, i, mb.getOneQ(state, i) + du[o + i]);
      continue;
    }
    const Vec3 dr = du.segment<3>(o);
    const bool free = L.type == JointType::Free;
    const bool moves_p = free && du.segment<3>(o + 3).squaredNorm() > 0;
    if (dr.squaredNorm() == 0 && !moves_p) continue;
    SimTK::Vector q = mb.getQAsVector(state);  // ball: quaternion; free: quaternion, p_FM
    SimTK::Rotation R(SimTK::Quaternion(SimTK::Vec4(q[0], q[1], q[2], q[3])));
    if (dr.squaredNorm() > 0) R = toSimTK(rotationFromVector(dr)) * R;
    const SimTK::Quaternion qn = R.convertRotationToQuaternion();
    for (int a = 0; a < 4; ++a) q[a] = qn[a];
    if (free)
      for (int a = 0; a < 3; ++a) q[4 + a] += du[o + 3 + a];
    mb.setQFromVector(state, q);
  }
}

void StaticSolver::limitStep(Eigen::VectorXd& step, bool per_mobilizer) const {
  const Topology& st = system_->topology();
  double scale = 1;
  for (const Link& L : st.links) {
    if (L.dof_count == 0) continue;
    const int o = L.dof_offset;
    double rot = 0, tr = 0;
    if (L.type == JointType::Custom) {  // each coordinate by its kind (rad or m)
      const Joint& J = system_->model().joints[L.joint];
      for (int i = 0; i < L.dof_count; ++i)
        (J.coordinates[i].rotational ? rot : tr) += step[o + i] * step[o + i];
      rot = std::sqrt(rot);
      tr = std::sqrt(tr);
    } else {
      const int nr = L.type == JointType::Pin ? 1 : 3;
      rot = step.segment(o, nr).norm();
      tr = L.type == JointType::Free ? step.segment<3>(o + 3).norm() : 0.0;
    }
    double s = 1;
    if (rot > options_.max_rotation_step_rad) s = std::min(s, options_.max_rotation_step_rad / rot);
    if (tr > options_.max_translation_step_m) s = std::min(s, options_.max_translation_step_m / tr);
    if (per_mobilizer) step.segment(o, L.dof_count) *= s;
    scale = std::min(scale, s);
  }
  if (!per_mobilizer) step *= scale;
}

void StaticSolver::hessian(SimTK::State& state, StaticsWorkspace& ws, const Eigen::VectorXd& g0,
                           int* evaluations) const {
  const int n = system_->ndof();
  const SimTK::MultibodySystem& sys = system_->system();
  Eigen::MatrixXd& H = ws.H_;
  H.resize(n, n);
  const SimTK::Vector q0 = state.getQ();
  Eigen::VectorXd du = Eigen::VectorXd::Zero(n);
  const double h = options_.hessian_difference_step;
  // Forward differences across a wire's slack kink would mix its stiffness into some columns
  // only (an unsymmetric, even indefinite artefact of order k): difference the smooth energy
  // with every wire's taut/slack state frozen at the current pose instead.
  ws.kin_->computeLengths(state);
  ws.region_.resize(params_.size());
  for (size_t i = 0; i < params_.size(); ++i)
    ws.region_[i] = pathLawRegion(params_[i], ws.kin_->data().length_m[i]);
  ws.frozen_ = ws.smoothing_m_ == 0;  // the smoothed law is C1: difference it as it is
  for (int d = 0; d < n; ++d) {
    du[d] = h;
    perturb(state, du);
    du[d] = 0;
    sys.realize(state, SimTK::Stage::Position);
    gradient(state, ws, ws.g_scratch_);
    H.col(d) = (ws.g_scratch_ - g0) / h;
    state.updQ() = q0;
  }
  ws.frozen_ = false;
  *evaluations += n;
  sys.realize(state, SimTK::Stage::Position);
  H = 0.5 * (H + H.transpose()).eval();
}

StaticsReport StaticSolver::solve(SimTK::State& state) const {
  StaticsWorkspace ws(*this);
  return solve(state, ws);
}

StaticsReport StaticSolver::solve(SimTK::State& state, StaticsWorkspace& ws) const {
  StaticsReport st;
  const int n = system_->ndof();
  const SimTK::MultibodySystem& sys = system_->system();
  const std::vector<std::string>& dof_names = system_->topology().dof_names;
  st.tolerance = options_.relative_tolerance * std::max(weight(), 1e-300) * 1.0;  // * 1 m
  sys.realize(state, SimTK::Stage::Position);
  Eigen::VectorXd g(n), step(n), g_trial(n);
  auto measure = [&](const Eigen::VectorXd& grad, int* where) {
    double worst = 0;
    *where = -1;
    for (int d = 0; d < grad.size(); ++d)
      if (!(std::abs(grad[d]) <= worst)) {  // NaN counts as worst
        worst = std::abs(grad[d]);
        *where = d;
      }
    return worst;
  };
  // Continuation: one Newton stage per smoothing width (the C1 law, to a looser tolerance),
  // then the exact law. A smoothed stage that stalls just hands over to the next one.
  struct ExactOnExit {
    double& e;
    ~ExactOnExit() { e = 0; }
  } exact_on_exit{ws.smoothing_m_};
  std::vector<double> widths = options_.smoothing_widths_m;
  widths.push_back(0);
  size_t stage = 0;
  st.stage_iterations.assign(widths.size(), 0);
  ws.smoothing_m_ = widths[0];
  auto finish = [&](double V, const Eigen::VectorXd& grad) {
    (void)V;
    if (ws.smoothing_m_ != 0) {  // report the exact law's residual
      ws.smoothing_m_ = 0;
      gradient(state, ws, g);
      ++st.gradient_evaluations;
      st.max_gradient = measure(g, &st.max_gradient_dof);
    } else {
      st.max_gradient = measure(grad, &st.max_gradient_dof);
    }
    st.energy_J = energy(state, ws, &st.gravity_energy_J, &st.elastic_energy_J);
  };
  auto fail = [&](StatusCode code, const std::string& why) {
    st.status.code = code;
    std::string where =
        st.max_gradient_dof >= 0 ? " at DOF '" + dof_names[st.max_gradient_dof] + "'" : "";
    st.status.message = "static equilibrium not found after " + std::to_string(st.iterations) +
                        " iterations: " + why + "; max |generalized force residual| " +
                        num(st.max_gradient) + " (N m or N)" + where + ", tolerance " +
                        num(st.tolerance) + "; energy " + num(st.energy_J) + " J";
    return st;
  };

  double V = energy(state, ws);
  gradient(state, ws, g);
  st.gradient_evaluations = 1;
  if (n == 0) {
    finish(V, g);
    return st;
  }
  if (!std::isfinite(V) || !g.allFinite()) {
    finish(V, g);
    return fail(StatusCode::InvalidInput, "non-finite energy or gradient at the start pose");
  }
  auto nextStage = [&] {
    ws.smoothing_m_ = widths[++stage];
    V = energy(state, ws);
    gradient(state, ws, g);
    ++st.gradient_evaluations;
  };
  // A smoothed stage's tolerance shrinks with its width (its law differs from the exact one by
  // ~k e): smoothed_relative_tolerance * W * 1 m * e / (the first width).
  auto stageTolerance = [&] {
    return std::max(st.tolerance, options_.smoothed_relative_tolerance * weight() * 1.0 *
                                      ws.smoothing_m_ / widths[0]);
  };
  for (st.iterations = 0; st.iterations < options_.max_iterations;) {
    int where = -1;
    const bool smoothed = ws.smoothing_m_ > 0;
    if (measure(g, &where) <= (smoothed ? stageTolerance() : st.tolerance)) {
      if (smoothed) {
        nextStage();
        continue;
      }
      finish(V, g);
      return st;
    }
    ++st.iterations;
    ++st.stage_iterations[stage];
    hessian(state, ws, g, &st.gradient_evaluations);
    if (!ws.H_.allFinite()) {
      finish(V, g);
      return fail(StatusCode::NumericalFailure,
                  "non-finite Hessian (a path length or tension became non-finite)");
    }
    // Modified Newton: H = P^T L D L^T P (LDL^T with symmetric pivoting), each pivot d
    // replaced by max(|d|, mu max|d|) -- a saddle direction is taken downhill, a flat one is
    // bounded; mu starts at 1e-10 and is raised by 10 whenever the line search fails.
    ws.ldlt_.compute(ws.H_);
    const Eigen::VectorXd piv = ws.ldlt_.vectorD();
    const double dmax = std::max(piv.cwiseAbs().maxCoeff(), 1e-300);
    bool accepted = false;
    double mu = 1e-10;
    const SimTK::Vector q0 = state.getQ();
    for (int attempt = 0; attempt < 14 && !accepted; ++attempt) {
      if (attempt > 0) mu *= 10;
      step = ws.ldlt_.transpositionsP() * g;
      ws.ldlt_.matrixL().solveInPlace(step);
      for (int d = 0; d < n; ++d) step[d] /= std::max(std::abs(piv[d]), mu * dmax);
      ws.ldlt_.matrixU().solveInPlace(step);
      step = -(ws.ldlt_.transpositionsP().transpose() * step);
      if (!step.allFinite()) continue;
      limitStep(step, false);
      const double slope = g.dot(step);
      if (!(slope < 0)) continue;
      const double g_max = measure(g, &where);
      double alpha = 1;
      for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
        perturb(state, alpha * step);
        sys.realize(state, SimTK::Stage::Position);
        const double Vt = energy(state, ws);
        if (std::isfinite(Vt)) {
          const double noise = 1e-13 * (std::abs(V) + 1);
          if (Vt <= V + 1e-4 * alpha * slope) {
            accepted = true;
          } else if (Vt <= V + noise) {  // V's round-off level: judge by the residual
            gradient(state, ws, g_trial);
            ++st.gradient_evaluations;
            int w = -1;
            accepted = measure(g_trial, &w) < g_max;
          }
          if (accepted) {
            V = Vt;
            break;
          }
        }
        state.updQ() = q0;
      }
      if (!accepted) {
        state.updQ() = q0;
        sys.realize(state, SimTK::Stage::Position);
      }
    }
    sys.realize(state, SimTK::Stage::Position);
    if (!accepted && smoothed) {
      nextStage();
      continue;
    }
    if (!accepted) {
      finish(V, g);
      return fail(StatusCode::NotConverged, "no step lowers the energy (line search failed)");
    }
    gradient(state, ws, g);
    ++st.gradient_evaluations;
    if (!g.allFinite()) {
      finish(V, g);
      return fail(StatusCode::NumericalFailure, "non-finite gradient");
    }
  }
  finish(V, g);
  if (st.max_gradient <= st.tolerance) {
    return st;
  }
  return fail(StatusCode::IterationLimit, "iteration limit reached");
}

void StaticSolver::fixedBodyReaction(const SimTK::State& state, Vec3& force_G_N,
                                     Vec3& moment_G_Nm) const {
  StaticsWorkspace ws(*this);
  fixedBodyReaction(state, ws, force_G_N, moment_G_Nm);
}

void StaticSolver::fixedBodyReaction(const SimTK::State& state, StaticsWorkspace& ws,
                                     Vec3& force_G_N, Vec3& moment_G_Nm) const {
  force_G_N.setZero();
  moment_G_Nm.setZero();
  if (fixed_link_ < 0) return;
  const Vec3 o = toEigen(system_->mobilizedBody(fixed_link_).getBodyTransform(state).p());
  Vec3 f = Vec3::Zero(), mo = Vec3::Zero();
  // Path forces on every body point: point k is pulled by T towards its neighbours (they
  // cancel in pairs except at points fixed to ground).
  ws.kin_->compute(state, false);
  const WireKinematicsData& data = ws.kin_->data();
  const WirePaths& paths = ws.kin_->paths();
  for (int i = 0; i < paths.size(); ++i) {
    const double T = passiveTension(params_[i], data.length_m[i], 0);
    if (T == 0) continue;
    const int b = paths.pointOffset(i), n = data.point_count[i];
    for (int k = 0; k < n; ++k) {
      if (data.point_link[b + k] < 0) continue;  // on ground: not a force on the model
      const Vec3 dir = -lengthGradientAt(&data.segment_u_G[b], n, k);
      f += T * dir;
      mo += (data.point_G_m[b + k] - o).cross(T * dir);
    }
  }
  const Vec3 g = system_->model().gravity_m_per_s2;
  const Topology& st = system_->topology();
  for (size_t k = 0; k < st.links.size(); ++k) {
    if (st.links[k].is_virtual) continue;
    const Body& b = system_->model().bodies[st.links[k].element];
    const Vec3 c = toEigen(system_->mobilizedBody(static_cast<int>(k))
                               .findStationLocationInGround(state, toSimTK(b.com_B_m)));
    f += b.mass_kg * g;
    mo += (c - o).cross(b.mass_kg * g);
  }
  force_G_N = -f;
  moment_G_Nm = -mo;
}

void StaticSolver::fitPoses(const SimTK::State& state, const SomatoSystem& to,
                            SimTK::State& ts) const {
  const Topology& mine = system_->topology();
  const Topology& tt = to.topology();
  auto X_G = [&](int to_link) -> SimTK::Transform {
    if (to_link < 0) return SimTK::Transform();
    const int k = mine.findLink(tt.links[to_link].name);
    if (k < -1)
      throw std::invalid_argument("StaticSolver: '" + tt.links[to_link].name +
                                  "' is not a body of the solved model");
    return system_->mobilizedBody(k).getBodyTransform(state);
  };
  for (size_t k = 0; k < tt.links.size(); ++k) {
    const Link& L = tt.links[k];
    if (L.dof_count == 0) continue;
    const SimTK::MobilizedBody& mb = to.mobilizedBody(static_cast<int>(k));
    const SimTK::Transform X_GF = X_G(L.parent) * mb.getDefaultInboardFrame();
    const SimTK::Transform X_GM = X_G(static_cast<int>(k)) * mb.getDefaultOutboardFrame();
    mb.setQToFitTransform(ts, ~X_GF * X_GM);
  }
  ts.updU() = 0;
  to.system().realize(ts, SimTK::Stage::Velocity);
}

void StaticSolver::toSimulationState(const SimTK::State& state, const SimulationModel& sim,
                                     SimTK::State& sim_state) const {
  fitPoses(state, sim.simulatedSystem(), sim_state);
  const WireForceElement& fe = sim.forces();
  const Topology& mine = system_->topology();
  for (int k = 0; k < fe.quasiStaticLinkCount(); ++k) {
    const int link = mine.findLink(fe.quasiStaticLinkName(k));
    if (link < 0)
      throw std::invalid_argument("StaticSolver: virtual link '" + fe.quasiStaticLinkName(k) +
                                  "' is not in the solved model");
    // F = the parent's body frame, M = the link frame (forces.h).
    const SimTK::Transform X_GP =
        system_->mobilizedBody(mine.links[link].parent).getBodyTransform(state);
    const SimTK::Transform X_GL = system_->mobilizedBody(link).getBodyTransform(state);
    fe.setQuasiStaticLinkPose(sim_state, k, ~X_GP * X_GL);
  }
  sim.simulatedSystem().system().realize(sim_state, SimTK::Stage::Velocity);
}

Eigen::VectorXd StaticSolver::modelCoordinates(const SimTK::State& state) const {
  StaticsWorkspace ws(*this);
  return modelCoordinates(state, ws);
}

Eigen::VectorXd StaticSolver::modelCoordinates(const SimTK::State& state,
                                               StaticsWorkspace& ws) const {
  fitPoses(state, *model_system_, ws.model_state_);
  return model_system_->getCoordinates(ws.model_state_);
}

}  // namespace somato
