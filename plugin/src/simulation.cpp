#include <somato/plugin/simulation.h>

#include <somato/plugin/convert.h>

#include "number_text.h"

#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

namespace somato {

namespace {

std::unique_ptr<SimTK::Integrator> makeIntegrator(IntegratorKind kind, const SimTK::System& sys) {
  switch (kind) {
    case IntegratorKind::RungeKuttaMerson: return std::make_unique<SimTK::RungeKuttaMersonIntegrator>(sys);
    case IntegratorKind::RungeKuttaFeldberg: return std::make_unique<SimTK::RungeKuttaFeldbergIntegrator>(sys);
    case IntegratorKind::RungeKutta3: return std::make_unique<SimTK::RungeKutta3Integrator>(sys);
    case IntegratorKind::CPodes: return std::make_unique<SimTK::CPodesIntegrator>(sys, SimTK::CPodes::BDF, SimTK::CPodes::Newton);
    case IntegratorKind::Verlet: return std::make_unique<SimTK::VerletIntegrator>(sys);
  }
  throw std::logic_error("unknown integrator");
}

FramePose framePose(const SimTK::Transform& X) {
  FramePose f;
  f.position_m = toEigen(X.p());
  f.rotation_rad = vectorFromRotation(toEigen(X.R()));
  return f;
}

/// The model re-rooted at `body`: a Weld joint from ground (at X_G_body) to the body, the
/// joints on the body's path to ground reversed (parent <-> child, F <-> M, default pose
/// inverted, ranges dropped), the path's joint from ground removed. Bodies, virtual links,
/// wires and cartilages are untouched (they name bodies, not joints).
Model rerootedModel(const Model& m, const std::string& body, const SimTK::Transform& X_G_body) {
  Model r = m;
  r.fixed_bodies.clear();
  std::vector<int> path;  // joints from `body` up to ground
  for (std::string b = body; b != "ground";) {
    int j = -1;
    for (size_t k = 0; k < m.joints.size(); ++k)
      if (m.joints[k].child == b) j = static_cast<int>(k);
    if (j < 0) throw std::logic_error("reroot: body '" + b + "' has no joint");
    path.push_back(j);
    b = m.joints[j].parent;
  }
  std::vector<char> drop(m.joints.size(), 0);
  drop[path.back()] = 1;  // the old root's joint to ground
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    Joint& J = r.joints[path[k]];
    std::swap(J.parent, J.child);
    std::swap(J.parent_frame, J.child_frame);
    const Mat3 R = rotationFromVector(J.default_rotation_rad);  // R_FM
    J.default_rotation_rad = -J.default_rotation_rad;           // R_MF = R_FM^T
    J.default_position_m = -(R.transpose() * J.default_position_m);
    J.default_angle_rad = -J.default_angle_rad;  // pin: the axis is the same in F and M
    J.ranges.clear();
  }
  Joint weld;
  weld.type = JointType::Weld;
  weld.parent = "ground";
  weld.child = body;
  weld.parent_frame = framePose(X_G_body);
  weld.name = body + "_to_ground";
  while (r.findJoint(weld.name) >= 0 || r.findVirtualLink(weld.name) >= 0) weld.name += "_";
  std::vector<Joint> joints = {weld};
  for (size_t k = 0; k < r.joints.size(); ++k)
    if (!drop[k]) joints.push_back(r.joints[k]);
  r.joints = std::move(joints);
  return r;
}

}  // namespace

IntegratorKind integratorFromString(const std::string& name) {
  if (name == "rkmerson") return IntegratorKind::RungeKuttaMerson;
  if (name == "rkfeldberg") return IntegratorKind::RungeKuttaFeldberg;
  if (name == "rk3") return IntegratorKind::RungeKutta3;
  if (name == "cpodes") return IntegratorKind::CPodes;
  if (name == "verlet") return IntegratorKind::Verlet;
  throw std::invalid_argument("unknown integrator '" + name +
                              "' (rkmerson, rkfeldberg, rk3, cpodes, verlet)");
}

const char* toString(IntegratorKind kind) {
  switch (kind) {
    case IntegratorKind::RungeKuttaMerson: return "rkmerson";
    case IntegratorKind::RungeKuttaFeldberg: return "rkfeldberg";
    case IntegratorKind::RungeKutta3: return "rk3";
    case IntegratorKind::CPodes: return "cpodes";
    case IntegratorKind::Verlet: return "verlet";
  }
  return "?";
}

const std::vector<std::string>& SimulationRecord::energyLabels() {
  static const std::vector<std::string> labels = {
      "kinetic_J", "gravity_potential_J", "elastic_potential_J",
      "dissipated_J", "active_work_J", "total_J"};
  return labels;
}

Simulation::Simulation(Model model, SimulationOptions options) : options_(std::move(options)) {
  if (!(options_.virtual_link_mass_kg > 0) && !model.virtual_links.empty() &&
      !(options_.quasi_static_virtual_links && options_.forces.dampers))
    throw std::invalid_argument("Simulation: virtual_link_mass_kg must be > 0 (the mass matrix "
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
      d.message = std::string(origin) + ": '" + body + "' is not a body of model '" + m.name +
                  "'" + (body == "ground" ? " (ground is already fixed)" : "");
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
  WireKinematics kin(*system_);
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
          const int nrot = L.type == JointType::Pin ? 1 : (L.type == JointType::Weld ? 0 : 3);
          for (int a = 0; a < nrot; ++a) c[L.coord_offset + a] = (L.type == JointType::Pin ? 3.14 : 1.8) * uni(rng);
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
  for (int link : fixed_links_) X_G_fixed.push_back(system_->mobilizedBody(link).getBodyTransform(s0));
  rerooted_ = options_.fixed_body_as_root && !fixed_links_.empty();
  const bool quasi_static =
      options_.quasi_static_virtual_links && options_.forces.dampers && !m.virtual_links.empty();
  std::unique_ptr<Model> paths_model;
  if (rerooted_ || quasi_static) {
    std::vector<std::string> fixed_names;
    for (int link : fixed_links_) fixed_names.push_back(topo.links[link].name);
    paths_model = std::make_unique<Model>(rerooted_ ? rerootedModel(m, fixed_names[0], X_G_fixed[0]) : m);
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
    model_scratch_ = model_system_->makeDefaultState();
  }
  if (quasi_static) {
    forces_ = std::make_unique<WireForceElement>(*system_, *paths_model, std::move(params), options_.forces);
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
  reset();
}

void Simulation::toModelState(const SimTK::State& state, SimTK::State& ms) const {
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
  for (size_t k = 0; k < mt.links.size(); ++k) {
    const SimTK::MobilizedBody& mb = model_system_->mobilizedBody(static_cast<int>(k));
    if (map_vl_[k] >= 0) {  // quasi-static link: F = parent body frame, M = link frame
      SimTK::Transform X_FM;
      forces_->quasiStaticLinkMotion(state, map_vl_[k], X_FM, V_vl[k]);
      mb.setQToFitTransform(ms, X_FM);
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

Eigen::VectorXd Simulation::modelCoordinates(const SimTK::State& state) const {
  if (!model_system_) return system_->getCoordinates(state);
  toModelState(state, model_scratch_);
  return model_system_->getCoordinates(model_scratch_);
}

Eigen::VectorXd Simulation::modelSpeeds(const SimTK::State& state) const {
  if (!model_system_) return system_->getSpeeds(state);
  toModelState(state, model_scratch_);
  return model_system_->getSpeeds(model_scratch_);
}

Simulation::~Simulation() = default;

void Simulation::reset() {
  state_ = system_->makeDefaultState();
  system_->system().realize(state_, SimTK::Stage::Velocity);
}

double Simulation::totalMass() const {
  double mass = 0;
  for (const Body& b : system_->model().bodies) mass += b.mass_kg;
  if (quasiStaticVirtualLinks()) return mass;
  return mass + options_.virtual_link_mass_kg * system_->model().virtual_links.size();
}

void Simulation::recordFrame(const SimTK::State& state_in, SimulationRecord& rec) const {
  SimTK::State s = state_in;
  const SimTK::MultibodySystem& sys = system_->system();
  sys.realize(s, SimTK::Stage::Acceleration);
  Eigen::VectorXd l, ldot, tp, t;
  forces_->evaluate(s, l, ldot, tp, t);
  rec.time_s.push_back(s.getTime());
  if (model_system_) {
    toModelState(s, model_scratch_);
    rec.coordinates.push_back(model_system_->getCoordinates(model_scratch_));
    rec.speeds.push_back(model_system_->getSpeeds(model_scratch_));
  } else {
    rec.coordinates.push_back(system_->getCoordinates(s));
    rec.speeds.push_back(system_->getSpeeds(s));
  }
  rec.tensions_N.push_back(t);
  rec.lengths_m.push_back(l);
  Eigen::Matrix<double, 6, 1> e;
  const double ke = sys.calcKineticEnergy(s);
  const double pe = sys.calcPotentialEnergy(s);
  const double elastic = forces_->potentialEnergy(s);
  const double diss = forces_->dissipatedEnergy(s), work = forces_->activeWork(s);
  e << ke, pe - elastic, elastic, diss, work, ke + pe + diss - work;
  rec.energy_J.push_back(e);
}

void Simulation::fixedBodyReaction(const SimTK::State& state, int k, Vec3& force_G_N,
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

SimulationStatus Simulation::run(double duration_s, SimulationRecord& record) {
  SimulationStatus status;
  const SimTK::MultibodySystem& sys = system_->system();
  std::unique_ptr<SimTK::Integrator> integ = makeIntegrator(options_.integrator, sys);
  integ->setAccuracy(options_.accuracy);
  if (options_.fixed_step_s > 0) integ->setFixedStepSize(options_.fixed_step_s);
  if (options_.max_step_s > 0) integ->setMaximumStepSize(options_.max_step_s);
  integ->setAllowInterpolation(false);
  integ->setReturnEveryInternalStep(false);
  const double t0 = state_.getTime(), t_end = t0 + duration_s;
  // No setFinalTime: CPodes then ends the simulation one report early; the loop ends it.
  auto fail = [&](const std::string& why) {
    status.ok = false;
    status.time_s = integ->getTime();
    std::string msg = "simulation failed at time " + timeText(integ->getTime()) + " s: " + why;
    if (!forces_->lastProblem().empty() && why.find(forces_->lastProblem()) == std::string::npos)
      msg += " (last force problem: " + forces_->lastProblem() + ")";
    // Name the element most likely responsible: the largest tension of the last good frame.
    if (!record.tensions_N.empty() && record.tensions_N.back().size() > 0) {
      Eigen::Index i = 0;
      record.tensions_N.back().cwiseAbs().maxCoeff(&i);
      const PathForceParameters& p = forces_->parameters()[i];
      msg += "; largest tension at t = " + timeText(record.time_s.back()) + " s: " +
             (p.is_cartilage ? "cartilage '" : "wire '") + p.name + "' " +
             timeText(record.tensions_N.back()[i]) + " N";
    }
    status.message = msg;
  };
  try {
    integ->initialize(state_);
  } catch (const std::exception& e) {
    status.ok = false;
    status.time_s = t0;
    status.message = "simulation failed at time " + timeText(t0) + " s on start: " + e.what();
    return status;
  }
  if (record.time_s.empty()) recordFrame(integ->getState(), record);
  const double dt = options_.report_interval_s > 0 ? options_.report_interval_s : duration_s;
  const int n = std::max(1, static_cast<int>(std::ceil(duration_s / dt - 1e-9)));
  for (int k = 1; k <= n; ++k) {
    const double t_next = k == n ? t_end : t0 + k * dt;
    if (control_) {
      SimTK::State& adv = integ->updAdvancedState();
      try {
        control_(*this, adv);
      } catch (const std::exception& e) {
        state_ = integ->getState();
        fail(std::string("control: ") + e.what());
        return status;
      }
      integ->reinitialize(SimTK::Stage::Dynamics, false);
    }
    try {
      while (integ->getTime() < t_next * (1 - 1e-15) - 1e-15) {
        const SimTK::Integrator::SuccessfulStepStatus st = integ->stepTo(t_next);
        if (st == SimTK::Integrator::EndOfSimulation) {
          state_ = integ->getState();
          fail("integrator stopped: " +
               SimTK::Integrator::getTerminationReasonString(integ->getTerminationReason()));
          return status;
        }
      }
    } catch (const std::exception& e) {
      state_ = integ->getState();
      fail(e.what());
      return status;
    }
    const SimTK::State& s = integ->getState();
    bool finite = true;
    for (int i = 0; i < s.getNY(); ++i) finite = finite && std::isfinite(s.getY()[i]);
    if (!finite) {
      fail("the state became non-finite");
      return status;
    }
    try {
      recordFrame(s, record);
    } catch (const std::exception& e) {
      state_ = s;
      fail(e.what());
      return status;
    }
    status.time_s = s.getTime();
  }
  state_ = integ->getState();
  status.time_s = state_.getTime();
  status.steps = integ->getNumStepsTaken();
  return status;
}

}  // namespace somato
