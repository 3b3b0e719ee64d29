// Forward dynamics (plugin/simulation/simulation.h): the energy budget (conservative and
// dissipative), statics of a hanging body (weld reaction = total weight, tensions balance gravity),
// the virtual-link regularisation error, and bad input.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/simulation/controller.h>
#include <somato/plugin/simulation/simulation.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "hanging_model.h"
#include "test_support.h"

namespace somato {
namespace simulation_test {

using test::hangingModel;

Model armModel() { return loadModel(test::modelPath("arm_biceps.xml")); }

void setArmSpeeds(Simulation& sim) {
  Eigen::VectorXd u = Eigen::VectorXd::Zero(sim.simulatedSystem().ndof());
  const Topology& t = sim.simulatedSystem().topology();
  u[t.findDof("shoulder.wx")] = 0.6;
  u[t.findDof("shoulder.wz")] = 1.2;
  u[t.findDof("elbow.angle")] = 2.0;
  sim.simulatedSystem().setSpeeds(sim.updState(), u);
}

TEST(Simulation, EnergyConservedWithoutDampers) {
  SimulationOptions opt;
  opt.forces.dampers = false;
  Simulation sim(armModel(), opt);
  setArmSpeeds(sim);
  SimulationRecord rec;
  // The 1 s (with Simbody's RK-Merson it was cut to 0.4 s: 2-4 s of test time).
  const SimulationReport st = sim.run(1.0, rec);
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  EXPECT_NEAR(rec.time_s.back(), 1.0, 1e-12);
  const double e0 = rec.energy_J.front()[5];
  double drift = 0, ke_max = 0, elastic_max = 0;
  for (const auto& e : rec.energy_J) {
    drift = std::max(drift, std::abs(e[5] - e0));
    ke_max = std::max(ke_max, e[0]);
    elastic_max = std::max(elastic_max, e[2]);
    EXPECT_EQ(e[3], 0.0);  // nothing dissipated
  }
  RecordProperty("energy_drift_rel", std::to_string(drift / std::abs(e0)));
  std::printf(
      "steps %d, |E0| %.6g J, max KE %.6g J, max elastic %.6g J, drift %.3g J "
      "(%.3g relative to |E0|, %.3g to max KE)\n",
      st.steps, std::abs(e0), ke_max, elastic_max, drift, drift / std::abs(e0), drift / ke_max);
  EXPECT_GT(elastic_max, 1e-3);  // the springs took part
  EXPECT_LE(drift / std::abs(e0), 1e-6);
  EXPECT_LE(drift / ke_max, 1e-4);
}

/// The damped arm swing for 1 s with `opt`: KE + PE decreases monotonically (up to the
/// integration error of the budget: every dissipation term is >= 0; at 1e-6 accuracy the budget
/// itself closes to ~5e-6 of |E0|) and equals E0 minus the dissipated energy to 1e-5 of |E0|.
void checkDampedEnergyBudget(const SimulationOptions& opt, const char* label) {
  Simulation sim(armModel(), opt);
  setArmSpeeds(sim);
  SimulationRecord rec;
  const SimulationReport st = sim.run(1.0, rec);
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  const double e0 = rec.energy_J.front()[5];
  double prev = rec.energy_J.front()[0] + rec.energy_J.front()[1] + rec.energy_J.front()[2];
  double worst = 0, largest_rise = 0;
  for (const auto& e : rec.energy_J) {
    const double mech = e[0] + e[1] + e[2];
    largest_rise = std::max(largest_rise, mech - prev);
    EXPECT_LE(mech, prev + 1e-7 * std::abs(e0)) << label;
    prev = mech;
    worst = std::max(worst, std::abs(mech - (e0 - e[3])) / std::abs(e0));
  }
  std::printf(
      "%s: dissipated %.6g J, worst |KE+PE - (E0 - D)| / |E0| = %.3g, largest rise of "
      "KE+PE between frames %.3g of |E0|, %d steps\n",
      label, rec.energy_J.back()[3], worst, largest_rise / std::abs(e0), st.steps);
  EXPECT_GT(rec.energy_J.back()[3], 1e-2) << label;  // dampers did work
  EXPECT_LE(worst, 1e-5) << label;
}

TEST(Simulation, EnergyBudgetWithDampers) {
  checkDampedEnergyBudget(SimulationOptions(), "default");
}

// The same budget with the optional 1 mm toe region on every wire (continuous tensions at
// slack; docs/forward-dynamics.md "Integrator").
TEST(Simulation, EnergyBudgetWithToeRegion) {
  SimulationOptions opt;
  opt.forces.toe_stretch_m = 1e-3;
  checkDampedEnergyBudget(opt, "toe 1 mm");
}

TEST(Simulation, StaticsAfterSettling) {
  Simulation sim(hangingModel());
  ASSERT_EQ(sim.fixedLinks().size(), 1u);
  SimulationRecord rec;
  const SimulationReport st = sim.run(8.0, rec);
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  SimTK::State s = sim.state();
  const SimTK::MultibodySystem& mbs = sim.simulatedSystem().system();
  mbs.realize(s, SimTK::Stage::Acceleration);
  EXPECT_LT(sim.simulatedSystem().getSpeeds(s).cwiseAbs().maxCoeff(), 1e-3)
      << sim.simulatedSystem().getSpeeds(s).transpose() << "\n"
      << rec.tensions_N.back().transpose();  // settled
  Vec3 f, mom;
  sim.fixedBodyReaction(s, 0, f, mom);
  const double weight = sim.totalMass() * 9.80665;
  std::printf("support force (%.6f, %.6f, %.6f) N, weight %.6f N\n", f.x(), f.y(), f.z(), weight);
  EXPECT_NEAR(f.y(), weight, 0.005 * weight);
  EXPECT_NEAR(f.x(), 0, 0.005 * weight);
  EXPECT_NEAR(f.z(), 0, 0.005 * weight);
  // Tensions balance gravity on the hanging trunk: tau_wires + tau_gravity = 0 on its DOFs.
  const Eigen::VectorXd tau = sim.forces().generalizedForces(s);
  const SimTK::SimbodyMatterSubsystem& matter = sim.simulatedSystem().matter();
  SimTK::Vector_<SimTK::SpatialVec> bf(matter.getNumBodies());
  bf.setToZero();
  for (int k = 0; k < 2; ++k) {
    const Body& b = sim.simulatedSystem().model().bodies[k];
    const int link = sim.simulatedSystem().topology().findLink(b.name);
    matter.addInStationForce(s, sim.simulatedSystem().mobilizedBody(link).getMobilizedBodyIndex(),
                             SimTK::Vec3(b.com_B_m.x(), b.com_B_m.y(), b.com_B_m.z()),
                             SimTK::Vec3(0, -9.80665 * b.mass_kg, 0), bf);
  }
  SimTK::Vector tg;
  matter.multiplyBySystemJacobianTranspose(s, bf, tg);
  const Link& trunk =
      sim.simulatedSystem().topology().links[sim.simulatedSystem().topology().findLink("trunk")];
  double residual = 0;
  for (int d = trunk.dof_offset; d < trunk.dof_offset + trunk.dof_count; ++d)
    residual = std::max(residual, std::abs(tau[d] + tg[d]));
  std::printf("tau residual on the trunk %.3g (weight %.3g N)\n", residual, weight);
  EXPECT_LT(residual, 1e-3 * weight);
  EXPECT_GT(rec.tensions_N.back().head(8).sum(), 0.5 * 10 * 9.80665);  // ligaments carry it
}

// The regularising virtual-link mass against the massless limit on arm_biceps: the body
// coordinates change linearly with the mass (halving it halves the change), so the error of
// mass m is about twice the difference between the m and m/2 runs (geometric series), and the
// error of the default 0.01 kg is about the difference between the 0.02 and 0.01 kg runs.
// 0.1 s of the swing: the step is limited by the links' stability (sqrt(k/m)), so every
// halving of the mass costs ~2x the steps; 0.04/0.02/0.01 kg keeps this test ~1 s.
TEST(Simulation, VirtualLinkMassError) {
  const double masses[3] = {0.04, 0.02, 0.01};
  std::vector<SimulationRecord> recs(3);
  for (int k = 0; k < 3; ++k) {
    SimulationOptions opt;
    opt.quasi_static_virtual_links = false;
    opt.virtual_link_mass_kg = masses[k];
    opt.accuracy = 1e-8;
    opt.integrator = IntegratorKind::RungeKuttaMerson;  // reference accuracy: 4th order
    opt.report_interval_s = 0.01;
    Simulation sim(armModel(), opt);
    setArmSpeeds(sim);
    ASSERT_TRUE(sim.run(0.1, recs[k]).status.ok());
  }
  // Body coordinates only (the virtual links' own poses are not compared).
  Simulation probe(armModel());
  const Topology& topo = probe.system().topology();
  std::vector<int> body_coords;
  for (const Link& L : topo.links)
    if (!L.is_virtual)
      for (int c = 0; c < L.coord_count; ++c) body_coords.push_back(L.coord_offset + c);
  auto diff = [&](const SimulationRecord& a, const SimulationRecord& b) {
    double d = 0;
    for (size_t f = 0; f < a.time_s.size(); ++f)
      for (int c : body_coords)
        d = std::max(d, std::abs(a.coordinates[f][c] - b.coordinates[f][c]));
    return d;
  };
  double motion = 0;
  for (const auto& c : recs[1].coordinates)
    for (int i : body_coords) motion = std::max(motion, std::abs(c[i] - recs[1].coordinates[0][i]));
  const double d1 = diff(recs[0], recs[1]), d2 = diff(recs[1], recs[2]);
  std::printf(
      "virtual-link mass: |q(0.04)-q(0.02)| = %.3g rad, |q(0.02)-q(0.01)| = %.3g rad, "
      "ratio %.3f; estimated error of 0.01 kg vs massless %.3g rad (motion %.3g rad)\n",
      d1, d2, d1 / d2, d2, motion);
  EXPECT_GT(d1 / d2, 1.8);  // first order in the mass (measured 1.986)
  EXPECT_LT(d1 / d2, 2.2);
  EXPECT_GT(d2, 0.005 * motion);  // the mass matters at this speed ...
  EXPECT_LT(d2, 0.03 * motion);   // ... the default (0.01 kg): measured 1.5 % of the motion
}

// Quasi-static (massless) virtual links against the massless limit of the regularising mass,
// extrapolated from the 0.01 and 0.005 kg runs (first order: q0 = 2 q(m/2) - q(m)); 0.1 s of
// the swing (the 0.005 kg run is stability-limited, ~5700 steps).
TEST(Simulation, QuasiStaticVirtualLinksAreTheMasslessLimit) {
  auto runWith = [](bool quasi_static, double mass, SimulationRecord& rec) {
    SimulationOptions opt;
    opt.quasi_static_virtual_links = quasi_static;
    opt.virtual_link_mass_kg = mass;
    opt.accuracy = 1e-8;
    opt.integrator = IntegratorKind::RungeKuttaMerson;  // reference accuracy: 4th order
    Simulation sim(armModel(), opt);
    EXPECT_EQ(sim.quasiStaticVirtualLinks(), quasi_static);
    setArmSpeeds(sim);
    const SimulationReport st = sim.run(0.1, rec);
    EXPECT_TRUE(st.status.ok()) << st.status.message;
    return st.steps;
  };
  SimulationRecord r1, r2, rq;
  runWith(false, 0.01, r1);
  runWith(false, 0.005, r2);
  const int steps_qs = runWith(true, 0, rq);
  ASSERT_EQ(rq.time_s.size(), r1.time_s.size());
  Simulation probe(armModel());
  const Topology& topo = probe.system().topology();
  double mass_error = 0, qs_error = 0, motion = 0;
  for (const Link& L : topo.links) {
    if (L.is_virtual) continue;
    for (int c = L.coord_offset; c < L.coord_offset + L.coord_count; ++c)
      for (size_t f = 0; f < rq.time_s.size(); ++f) {
        const double q0 = 2 * r2.coordinates[f][c] - r1.coordinates[f][c];
        mass_error = std::max(mass_error, std::abs(r1.coordinates[f][c] - q0));
        qs_error = std::max(qs_error, std::abs(rq.coordinates[f][c] - q0));
        motion = std::max(motion, std::abs(rq.coordinates[f][c] - rq.coordinates[0][c]));
      }
  }
  std::printf(
      "massless limit (extrapolated): error of 0.01 kg %.3g rad, of quasi-static %.3g rad "
      "(motion %.3g rad; quasi-static %d steps)\n",
      mass_error, qs_error, motion, steps_qs);
  EXPECT_GT(mass_error, 0.005 * motion);   // the regularising mass does matter here
  EXPECT_LT(qs_error, 0.01 * mass_error);  // quasi-static is the massless limit (~900x)
  // Energy budget of the quasi-static run (dampers on): E0 - dissipated.
  const double e0 = rq.energy_J.front()[5];
  double worst = 0;
  for (const auto& e : rq.energy_J) worst = std::max(worst, std::abs(e[5] - e0) / std::abs(e0));
  EXPECT_LT(worst, 1e-6);
}

// Re-rooting at the fixed body (Weld mobilizer) against the Weld constraint on the model's own
// tree: the same motion in model coordinates, the same support reaction.
TEST(Simulation, RerootedFixedBodyMatchesWeldConstraint) {
  SimulationRecord rec[2];
  Vec3 force[2], moment[2];
  for (int k = 0; k < 2; ++k) {
    SimulationOptions opt;
    opt.fixed_body_as_root = k == 0;
    opt.accuracy = 1e-9;
    opt.integrator = IntegratorKind::RungeKuttaMerson;  // reference accuracy: 4th order
    Simulation sim(hangingModel(), opt);
    EXPECT_EQ(sim.rerooted(), k == 0);
    ASSERT_TRUE(sim.run(0.5, rec[k]).status.ok());
    SimTK::State s = sim.state();
    sim.simulatedSystem().system().realize(s, SimTK::Stage::Acceleration);
    sim.fixedBodyReaction(s, 0, force[k], moment[k]);
  }
  ASSERT_EQ(rec[0].time_s.size(), rec[1].time_s.size());
  double dq = 0, du = 0, motion = 0;
  for (size_t f = 0; f < rec[0].time_s.size(); ++f) {
    dq = std::max(dq, (rec[0].coordinates[f] - rec[1].coordinates[f]).cwiseAbs().maxCoeff());
    du = std::max(du, (rec[0].speeds[f] - rec[1].speeds[f]).cwiseAbs().maxCoeff());
    motion =
        std::max(motion, (rec[1].coordinates[f] - rec[1].coordinates[0]).cwiseAbs().maxCoeff());
  }
  std::printf(
      "rerooted vs constraint: max |dq| %.3g, |du| %.3g (motion %.3g); reaction "
      "(%.6f %.6f %.6f) vs (%.6f %.6f %.6f) N\n",
      dq, du, motion, force[0].x(), force[0].y(), force[0].z(), force[1].x(), force[1].y(),
      force[1].z());
  EXPECT_GT(motion, 1e-3);
  EXPECT_LT(dq, 1e-6);
  EXPECT_LT(du, 1e-5);
  EXPECT_LT((force[0] - force[1]).norm(), 1e-4 * force[1].norm());
  EXPECT_LT((moment[0] - moment[1]).norm(), 1e-4 * force[1].norm());
}

// The quasi-static links' drag bound (ForceElementOptions::link_drag_limits_rates): after
// 0.05 s of the human53 drop, the spectral radius of the whole ODE's Jacobian (central
// differences of y' over all 544 states: q, u, and the links' z) stays near the skeleton's
// own fastest modes, ~1.3e3 /s (a 200 Hz spine mode). Without the bound a link held by taut
// paths relaxes sideways against the small drag alone, at up to ~1e4-1e5 /s: the mode that
// limited every explicit step.
TEST(Simulation, QuasiStaticLinksAddNoStiffModes) {
  auto spectralRadius = [](bool limit) {
    SimulationOptions opt;
    opt.fixed_bodies = {"head"};
    opt.forces.link_drag_limits_rates = limit;
    Simulation sim(loadModel(test::modelPath("human53.xml")), opt);
    SimulationRecord rec;
    const SimulationReport st = sim.run(0.05, rec);
    EXPECT_TRUE(st.status.ok()) << st.status.message;
    SimTK::State s = sim.state();
    const SimTK::MultibodySystem& sys = sim.simulatedSystem().system();
    const int ny = s.getNY();
    const SimTK::Vector y0 = s.getY();
    Eigen::MatrixXd A(ny, ny);
    SimTK::State w = s;
    for (int j = 0; j < ny; ++j) {
      const double h = 1e-7 * std::max(1.0, std::abs(y0[j]));
      SimTK::Vector y = y0;
      y[j] = y0[j] + h;
      w.updY() = y;
      sys.realize(w, SimTK::Stage::Acceleration);
      const SimTK::Vector fp = w.getYDot();
      y[j] = y0[j] - h;
      w.updY() = y;
      sys.realize(w, SimTK::Stage::Acceleration);
      const SimTK::Vector& fm = w.getYDot();
      for (int i = 0; i < ny; ++i) A(i, j) = (fp[i] - fm[i]) / (2 * h);
    }
    return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues().cwiseAbs().maxCoeff();
  };
  const double with = spectralRadius(true), without = spectralRadius(false);
  std::printf(
      "human53 drop at 0.05 s: spectral radius of the ODE Jacobian %.4g /s with the "
      "drag bound, %.4g /s without\n",
      with, without);
  EXPECT_LT(with, 2000);
  EXPECT_GT(without, 5 * with);
}

// human53, head fixed (re-rooted, quasi-static links): a perturbed simulated state mapped to the
// model's coordinates has the same body poses and velocities and the same path lengths.
TEST(Simulation, ModelStateMappingHuman53) {
  const std::string path = test::modelPath("human53.xml");
  SimulationOptions opt;
  opt.fixed_bodies = {"head"};
  Simulation sim(loadModel(path), opt);
  ASSERT_TRUE(sim.rerooted());
  ASSERT_TRUE(sim.quasiStaticVirtualLinks());
  const SomatoSystem& ss = sim.simulatedSystem();
  const SomatoSystem& ms = sim.system();
  SimTK::State s = sim.state();
  ss.system().realize(s, SimTK::Stage::Velocity);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.1);
  Eigen::VectorXd c = ss.getCoordinates(s), u(ss.ndof());
  for (int i = 0; i < c.size(); ++i) c[i] += n(rng);
  for (int i = 0; i < u.size(); ++i) u[i] = n(rng);
  ss.setCoordinates(s, c);
  ss.setSpeeds(s, u);
  for (int k = 0; k < sim.forces().quasiStaticLinkCount(); ++k) {
    SimTK::Transform X;
    SimTK::SpatialVec V;
    ss.system().realize(s, SimTK::Stage::Velocity);
    sim.forces().quasiStaticLinkMotion(s, k, X, V);
    X.updP() += SimTK::Vec3(n(rng), n(rng), n(rng)) * 0.01;
    sim.forces().setQuasiStaticLinkPose(s, k, X);
  }
  ss.system().realize(s, SimTK::Stage::Velocity);
  SimTK::State m = ms.makeDefaultState();
  sim.toModelState(s, m);
  double dX = 0, dV = 0;
  for (const Link& L : ss.topology().links) {
    const int ml = ms.topology().findLink(L.name);
    ASSERT_GE(ml, 0) << L.name;
    const int sl = ss.topology().findLink(L.name);
    const SimTK::Transform Xa = ss.mobilizedBody(sl).getBodyTransform(s);
    const SimTK::Transform Xb = ms.mobilizedBody(ml).getBodyTransform(m);
    dX = std::max(dX, (Xa.p() - Xb.p()).norm());
    dX = std::max(dX, (Xa.R().asMat33() - Xb.R().asMat33()).norm());
    const SimTK::SpatialVec Va = ss.mobilizedBody(sl).getBodyVelocity(s);
    const SimTK::SpatialVec Vb = ms.mobilizedBody(ml).getBodyVelocity(m);
    dV = std::max(dV, std::max((Va[0] - Vb[0]).norm(), (Va[1] - Vb[1]).norm()));
  }
  // Path lengths and lengthening speeds: the force element's (quasi-static links from its
  // state) against the model system's own kinematics at the mapped state.
  Eigen::VectorXd l, ldot, tp, t;
  sim.forces().evaluate(s, l, ldot, tp, t);
  StateWireKinematics kin(ms);
  kin.compute(m);
  const double dl = (l - kin.data().length_m).cwiseAbs().maxCoeff();
  const double dld = (ldot - kin.data().lengthening_speed_m_per_s).cwiseAbs().maxCoeff();
  std::printf("mapping: body poses %.3g, velocities %.3g, lengths %.3g m, speeds %.3g m/s\n", dX,
              dV, dl, dld);
  EXPECT_LT(dX, 1e-12);
  EXPECT_LT(dV, 1e-12);
  EXPECT_LT(dl, 1e-12);
  EXPECT_LT(dld, 1e-11);
}

/// Coordinates of arm_biceps (fast swing, dampers on, quasi-static links) after `duration` s.
Eigen::VectorXd armSwing(SimulationOptions opt, double duration, int* steps = nullptr) {
  Simulation sim(armModel(), opt);
  setArmSpeeds(sim);
  SimulationRecord rec;
  const SimulationReport st = sim.run(duration, rec);
  EXPECT_TRUE(st.status.ok()) << st.status.message;
  if (steps) *steps = st.steps;
  return rec.coordinates.back();
}

// The state after run() is realized (Stage::Velocity at least): body transforms, velocities
// and the model coordinates can be read from sim.state() directly, and agree with the last
// recorded frame and with a copy realized afresh. Both stepping paths (Simbody's integrator
// and the Rosenbrock stepper), the model's own tree and the re-rooted one (hangingModel).
TEST(Simulation, StateAfterRunIsRealized) {
  for (int variant = 0; variant < 3; ++variant) {
    SimulationOptions opt;
    opt.integrator = variant == 1 ? IntegratorKind::Rosenbrock : IntegratorKind::RungeKuttaMerson;
    opt.report_interval_s = 0.01;
    Simulation sim(variant == 2 ? hangingModel() : armModel(), opt);
    if (variant < 2) setArmSpeeds(sim);
    SimulationRecord rec;
    for (int leg = 0; leg < 2; ++leg) {  // twice: run() continues from the realized state
      const SimulationReport st = sim.run(0.02, rec);
      ASSERT_TRUE(st.status.ok()) << st.status.message;
      const SimTK::State& s = sim.state();
      ASSERT_GE(s.getSystemStage(), SimTK::Stage::Velocity) << "variant " << variant;
      SimTK::State fresh = s;
      fresh.invalidateAllCacheAtOrAbove(SimTK::Stage::Position);
      sim.simulatedSystem().system().realize(fresh, SimTK::Stage::Velocity);
      double dX = 0, dV = 0;
      for (int k = 0; k < static_cast<int>(sim.simulatedSystem().topology().links.size()); ++k) {
        const SimTK::MobilizedBody& mb = sim.simulatedSystem().mobilizedBody(k);
        const SimTK::Transform a = mb.getBodyTransform(s), b = mb.getBodyTransform(fresh);
        dX = std::max(dX, (a.p() - b.p()).norm() + (a.R().asMat33() - b.R().asMat33()).norm());
        dV = std::max(dV, (mb.getBodyVelocity(s) - mb.getBodyVelocity(fresh)).norm());
      }
      EXPECT_LT(dX, 1e-14) << "variant " << variant;
      EXPECT_LT(dV, 1e-12) << "variant " << variant;
      EXPECT_DOUBLE_EQ(s.getTime(), rec.time_s.back());
      EXPECT_LT((sim.modelCoordinates(s) - rec.coordinates.back()).cwiseAbs().maxCoeff(), 1e-14);
      EXPECT_LT((sim.modelSpeeds(s) - rec.speeds.back()).cwiseAbs().maxCoeff(), 1e-14);
    }
    EXPECT_EQ(rec.time_s.size(), 5u);
  }
}

// The Rosenbrock step (ROS2 with the analytic path stiffness/damping, a W-method) is second
// order with its approximate Jacobian: halving a fixed step quarters the error against a
// 4th-order reference at 1e-11, on leg_cartilage dropping under gravity with its 2e6 N/m
// cartilages (K and C engaged) and without its wires. With the wires it is not asserted:
// a wire that becomes taut while lengthening gets a tension jump of c ldot (the damper
// engages at full strength at slack), a discontinuity that lowers every method's order.
TEST(Simulation, RosenbrockIsSecondOrder) {
  for (const bool wires : {false, true}) {
    Model model = loadModel(test::modelPath("leg_cartilage.xml"));
    if (!wires) model.wires.clear();
    ASSERT_FALSE(model.cartilages.empty());
    auto drop = [&](const SimulationOptions& opt) {
      Simulation sim(model, opt);
      SimulationRecord rec;
      const SimulationReport st = sim.run(0.05, rec);
      EXPECT_TRUE(st.status.ok()) << st.status.message;
      return Eigen::VectorXd(rec.coordinates.back());
    };
    SimulationOptions ref;
    ref.integrator = IntegratorKind::RungeKuttaMerson;
    ref.accuracy = 1e-11;
    const Eigen::VectorXd q_ref = drop(ref);
    double err[3];
    const double h[3] = {4e-4, 2e-4, 1e-4};
    for (int k = 0; k < 3; ++k) {
      SimulationOptions opt;
      opt.integrator = IntegratorKind::Rosenbrock;
      opt.fixed_step_s = h[k];
      err[k] = (drop(opt) - q_ref).cwiseAbs().maxCoeff();
    }
    std::printf("%s: fixed step 0.4, 0.2, 0.1 ms: errors %.3g %.3g %.3g, ratios %.3g %.3g\n",
                wires ? "with wires" : "cartilages only", err[0], err[1], err[2], err[0] / err[1],
                err[1] / err[2]);
    if (wires) continue;
    EXPECT_GT(err[0] / err[1], 3.5);
    EXPECT_LT(err[0] / err[1], 4.5);
    EXPECT_GT(err[1] / err[2], 3.5);
    EXPECT_LT(err[1] / err[2], 4.5);
  }
}

// The default integrator (Dormand-Prince 5(4), our own stepper) is fifth order: halving a
// fixed step divides the error by ~32, on leg_cartilage without its wires (smooth: the
// cartilages push and pull) set swinging, against its own run at a 4x finer step (itself
// checked against Simbody's RK-Merson at 1e-12). FSAL: one evaluation to start, then 6 per
// step.
/// leg_cartilage without its wires (smooth forces: the cartilages push and pull) set swinging
/// (2 rad/s or m/s on every DOF, alternating signs: nonlinear motion) for 0.2 s.
SimulationRecord swingLegWithoutWires(const SimulationOptions& opt, SimulationReport* status) {
  Model model = loadModel(test::modelPath("leg_cartilage.xml"));
  model.wires.clear();
  EXPECT_FALSE(model.cartilages.empty());
  Simulation sim(model, opt);
  Eigen::VectorXd u(sim.simulatedSystem().ndof());
  for (int d = 0; d < u.size(); ++d) u[d] = d % 2 ? -2.0 : 2.0;
  sim.simulatedSystem().setSpeeds(sim.updState(), u);
  SimulationRecord rec;
  const SimulationReport st = sim.run(0.2, rec);
  EXPECT_TRUE(st.status.ok()) << st.status.message;
  EXPECT_DOUBLE_EQ(sim.state().getTime(), 0.2);
  if (status) *status = st;
  return rec;
}

TEST(Simulation, DormandPrinceIsFifthOrder) {
  auto drop = [&](const SimulationOptions& opt, SimulationReport* status = nullptr) {
    SimulationOptions o = opt;
    o.report_interval_s = 0.04;
    return Eigen::VectorXd(swingLegWithoutWires(o, status).coordinates.back());
  };
  SimulationOptions ref;  // independent: Simbody's RK-Merson
  ref.integrator = IntegratorKind::RungeKuttaMerson;
  ref.accuracy = 1e-12;
  const Eigen::VectorXd q_ref = drop(ref);
  SimulationOptions fine;  // for the order: a 4x finer step (its error is ~1000x smaller)
  fine.fixed_step_s = 2.5e-4;
  const Eigen::VectorXd q_fine = drop(fine);
  std::printf("dopri5 at 0.25 ms against rkmerson at 1e-12: %.3g\n",
              (q_fine - q_ref).cwiseAbs().maxCoeff());
  EXPECT_LT((q_fine - q_ref).cwiseAbs().maxCoeff(), 1e-9);
  double err[3];
  const double h[3] = {2e-3, 1e-3, 5e-4};
  for (int k = 0; k < 3; ++k) {
    SimulationOptions opt;
    ASSERT_EQ(opt.integrator, IntegratorKind::DormandPrince);  // the default
    opt.fixed_step_s = h[k];
    SimulationReport st;
    err[k] = (drop(opt, &st) - q_fine).cwiseAbs().maxCoeff();
    EXPECT_EQ(st.steps, static_cast<int>(std::lround(0.2 / h[k])));
    EXPECT_EQ(st.rejected_steps, 0);
    EXPECT_EQ(st.evaluations, 1 + 6L * st.steps);
  }
  std::printf("dopri5, fixed step 2, 1, 0.5 ms: errors %.3g %.3g %.3g, ratios %.3g %.3g\n", err[0],
              err[1], err[2], err[0] / err[1], err[1] / err[2]);
  // Measured 22.3 and 29.6 (approaching 2^5 = 32; a 4th-order method gives <= 16).
  EXPECT_GT(err[0] / err[1], 20);
  EXPECT_LT(err[0] / err[1], 45);
  EXPECT_GT(err[1] / err[2], 24);
  EXPECT_LT(err[1] / err[2], 40);
  // With error control at 1e-8 it lands close to the reference.
  SimulationOptions opt;
  opt.accuracy = 1e-8;
  SimulationReport st;
  const double e = (drop(opt, &st) - q_ref).cwiseAbs().maxCoeff();
  std::printf("dopri5 at 1e-8: error %.3g (%d steps, %d rejected, %ld evaluations)\n", e, st.steps,
              st.rejected_steps, st.evaluations);
  EXPECT_LT(e, 1e-7);
}

// Report times inside a step come from the continuous extension (4th order): with fixed
// steps that do not divide the 10 ms report interval (3, 1.5, 0.75 ms), the recorded frames
// converge like the method itself (~2^5 per halving) to a fine run's frames, and the last
// frame (t = 0.2 s) is landed on exactly.
TEST(Simulation, DormandPrinceFillsReportTimes) {
  auto swing = [&](double h, SimulationReport* status = nullptr) {
    SimulationOptions opt;
    opt.fixed_step_s = h;
    const SimulationRecord rec = swingLegWithoutWires(opt, status);
    EXPECT_EQ(rec.time_s.size(), 21u);
    return rec;
  };
  const SimulationRecord ref = swing(1e-4);
  double err[3];
  const double h[3] = {3e-3, 1.5e-3, 7.5e-4};
  for (int k = 0; k < 3; ++k) {
    SimulationReport st;
    const SimulationRecord rec = swing(h[k], &st);
    err[k] = 0;
    for (size_t f = 1; f + 1 < rec.time_s.size(); ++f) {  // the interpolated frames
      EXPECT_NEAR(rec.time_s[f], ref.time_s[f], 1e-15);
      err[k] = std::max(err[k], (rec.coordinates[f] - ref.coordinates[f]).cwiseAbs().maxCoeff());
    }
    // Free steps: no step is shortened to land except the last ones before t = 0.2 s.
    EXPECT_LE(st.steps, static_cast<int>(std::ceil(0.2 / h[k])) + 1);
  }
  std::printf(
      "dopri5 frames between steps (3, 1.5, 0.75 ms): errors %.3g %.3g %.3g, ratios "
      "%.3g %.3g\n",
      err[0], err[1], err[2], err[0] / err[1], err[1] / err[2]);
  // Measured 29.8 and 28.3; without the 5th term of the extension (a Hermite-like fill of
  // the step's ends and slopes) 18.8 and 17.1, and with d7 off by 1 % about 2.
  EXPECT_GT(err[0] / err[1], 24);
  EXPECT_GT(err[1] / err[2], 24);
}

// The stepper carries its integration state ahead of the reported one between report times;
// a run() starts afresh from state(): changing the state in between (here the active
// tensions) is seen, and two runs of 0.05 s equal one of 0.1 s to the accuracy (the landing at 0.05
// s changes the steps).
TEST(Simulation, RunsContinueFromTheStateGiven) {
  const Model model = loadModel(test::modelPath("leg_cartilage.xml"));
  Simulation a(model), b(model);
  SimulationRecord ra, rb;
  ASSERT_TRUE(a.run(0.1, ra).status.ok());
  ASSERT_TRUE(b.run(0.05, rb).status.ok());
  ASSERT_TRUE(b.run(0.05, rb).status.ok());
  ASSERT_EQ(ra.time_s.size(), rb.time_s.size());
  const double d = (ra.coordinates.back() - rb.coordinates.back()).cwiseAbs().maxCoeff();
  EXPECT_LT(d, 1e-6);
  // At 0.1 s turn on 200 N in every muscle of b (a discrete variable: y is unchanged, so
  // only the restart at run() sees it): the next run follows a new simulation from there.
  Simulation c(model);
  for (size_t i = 0; i < model.wires.size(); ++i)
    if (model.wires[i].kind == WireKind::Muscle)
      b.forces().setActiveTension(b.updState(), static_cast<int>(i), 200.0);
  c.updState() = b.state();
  SimulationRecord ra2, rb2, rc;
  ASSERT_TRUE(a.run(0.05, ra2).status.ok());  // a keeps moving
  ASSERT_TRUE(b.run(0.05, rb2).status.ok());
  ASSERT_TRUE(c.run(0.05, rc).status.ok());
  // b and c differ only by their step-size histories (accuracy level); had b kept its stale
  // derivative it would not follow c.
  const double bc = (rb2.coordinates.back() - rc.coordinates.back()).cwiseAbs().maxCoeff();
  const double ac = (ra2.coordinates.back() - rc.coordinates.back()).cwiseAbs().maxCoeff();
  std::printf(
      "two runs vs one: %.3g; after the muscles engage: b vs a new simulation %.3g, "
      "vs the passive one %.3g\n",
      d, bc, ac);
  EXPECT_LT(bc, 1e-4);
  EXPECT_GT(ac, 100 * bc);
}

// Steps longer than the report interval (arm_biceps hanging at rest: a few steps for 0.5 s):
// every report time is filled from the extension, and the run ends exactly on its end.
TEST(Simulation, LongStepsFillManyFramesAndStopAtTheEnd) {
  Simulation sim(armModel());
  SimulationRecord rec;
  const SimulationReport st = sim.run(0.5, rec);
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  EXPECT_LT(st.steps, 25);
  ASSERT_EQ(rec.time_s.size(), 51u);
  for (size_t f = 0; f < rec.time_s.size(); ++f) EXPECT_NEAR(rec.time_s[f], 0.01 * f, 1e-12);
  EXPECT_DOUBLE_EQ(sim.state().getTime(), 0.5);
  EXPECT_DOUBLE_EQ(st.time_s, 0.5);
  std::printf("arm at rest: %d steps for 0.5 s (51 frames)\n", st.steps);
}

// A control that changes the active tensions between report intervals changes the dynamics
// from there on: the same as stopping the run, setting them and running on.
TEST(Simulation, ControlChangesTheDynamics) {
  const Model model = loadModel(test::modelPath("leg_cartilage.xml"));
  auto engage = [&](const SimulationModel& sim, SimTK::State& state) {
    for (size_t i = 0; i < model.wires.size(); ++i)
      if (model.wires[i].kind == WireKind::Muscle)
        sim.forces().setActiveTension(state, static_cast<int>(i), 200.0);
  };
  Simulation e(model), f(model), passive(model);
  e.setControl([&](const SimulationModel& sim, SimTK::State& state) {
    if (state.getTime() >= 0.05 - 1e-12) engage(sim, state);
  });
  SimulationRecord re, rf, rp;
  ASSERT_TRUE(e.run(0.1, re).status.ok());
  ASSERT_TRUE(f.run(0.05, rf).status.ok());
  engage(f, f.updState());
  ASSERT_TRUE(f.run(0.05, rf).status.ok());
  ASSERT_TRUE(passive.run(0.1, rp).status.ok());
  const double ef = (re.coordinates.back() - rf.coordinates.back()).cwiseAbs().maxCoeff();
  const double ep = (re.coordinates.back() - rp.coordinates.back()).cwiseAbs().maxCoeff();
  std::printf("controlled vs stopped-and-set: %.3g; vs passive: %.3g\n", ef, ep);
  EXPECT_LT(ef, 1e-4);
  EXPECT_GT(ep, 100 * ef);
}

// With error control at 1e-6: close to the 4th-order reference. (On the stiff cartilage
// model it takes more steps than RK-Merson, not fewer: the step is accuracy-limited, see
// docs/forward-dynamics.md; the counts are printed, not asserted.)
TEST(Simulation, RosenbrockAccuracyWithErrorControl) {
  SimulationOptions ref;
  ref.accuracy = 1e-10;
  const Eigen::VectorXd q_ref = armSwing(ref, 0.15);
  int steps = 0, steps_rk = 0;
  SimulationOptions opt;
  opt.integrator = IntegratorKind::Rosenbrock;
  const double err = (armSwing(opt, 0.15, &steps) - q_ref).cwiseAbs().maxCoeff();
  const double err_rk =
      (armSwing(SimulationOptions{}, 0.15, &steps_rk) - q_ref).cwiseAbs().maxCoeff();
  std::printf(
      "arm swing 0.15 s at 1e-6: max coordinate error rosenbrock %.3g rad (%d steps), "
      "rkmerson %.3g rad (%d steps)\n",
      err, steps, err_rk, steps_rk);
  EXPECT_LT(err, 1e-3);
  EXPECT_GT(err, 0.0);
}

/// The frames of two records are the same bit for bit.
void expectSameRecords(const SimulationRecord& a, const SimulationRecord& b, const char* what) {
  ASSERT_EQ(a.time_s.size(), b.time_s.size()) << what;
  for (size_t f = 0; f < a.time_s.size(); ++f) {
    EXPECT_EQ(a.time_s[f], b.time_s[f]) << what << ", frame " << f;
    EXPECT_TRUE(a.coordinates[f] == b.coordinates[f]) << what << ", frame " << f;
    EXPECT_TRUE(a.speeds[f] == b.speeds[f]) << what << ", frame " << f;
    EXPECT_TRUE(a.tensions_N[f] == b.tensions_N[f]) << what << ", frame " << f;
    EXPECT_TRUE(a.energy_J[f] == b.energy_J[f]) << what << ", frame " << f;
  }
}

/// A run of arm_biceps swinging at the elbow, brachialis under a tension controller (the run
/// keeps its own copy of the Control), on a shared model.
struct ArmRun {
  SimulationRun run;
  SimulationRecord rec;
  ArmRun(const SimulationModel& model, const MuscleTensionController& ctl) : run(model) {
    Eigen::VectorXd u = Eigen::VectorXd::Zero(model.simulatedSystem().ndof());
    u[model.simulatedSystem().topology().findDof("elbow.angle")] = 2.0;
    model.simulatedSystem().setSpeeds(run.updState(), u);
    run.setControl(ctl.asControl());
  }
  void advance(double duration_s) {
    const SimulationReport r = run.run(duration_s, rec);
    ASSERT_TRUE(r.status.ok()) << r.status.message;
  }
};

// Runs on one SimulationModel keep nothing in common: two runs advanced alternately, report
// interval by report interval, give the frames of one run alone, bit for bit (default
// stepper and Rosenbrock).
TEST(Simulation, RunsOnOneModelAreIndependent) {
  for (IntegratorKind kind : {IntegratorKind::DormandPrince, IntegratorKind::Rosenbrock}) {
    SimulationOptions opt;
    opt.integrator = kind;
    const SimulationModel model(armModel(), opt);
    MuscleTensionController ctl(model);
    ctl.setDesiredTension(model.system().model().findWire("brachialis"),
                          [](double t) { return 40.0 + 400.0 * t; });
    ArmRun alone(model, ctl), a(model, ctl), b(model, ctl);
    for (int k = 0; k < 5; ++k) alone.advance(0.01);
    for (int k = 0; k < 5; ++k) {
      a.advance(0.01);
      b.advance(0.01);
    }
    expectSameRecords(a.rec, alone.rec, "first of two runs");
    expectSameRecords(b.rec, alone.rec, "second of two runs");
  }
}

TEST(Simulation, UnknownFixedBody) {
  SimulationOptions opt;
  opt.fixed_bodies = {"hed"};
  try {
    Simulation sim(hangingModel(), opt);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'hed'"), std::string::npos) << e.what();
  }
}

TEST(Simulation, NeverTautWireWarns) {
  Model m = hangingModel();
  m.wires[0].slack_length_m = 5.0;
  Simulation sim(m);
  ASSERT_EQ(sim.warnings().size(), 1u);
  EXPECT_NE(sim.warnings()[0].str().find("lig0"), std::string::npos);
  EXPECT_NE(sim.warnings()[0].str().find("never pulls"), std::string::npos);
}

TEST(Simulation, FailureKeepsFramesAndNamesTime) {
  SimulationOptions opt;
  opt.report_interval_s = 0.01;
  Simulation sim(armModel(), opt);
  const int muscle = sim.system().model().findWire("brachialis");
  sim.setControl([muscle](const SimulationModel& s, SimTK::State& state) {
    s.forces().setActiveTension(state, muscle, state.getTime() > 0.045 ? std::nan("") : 5.0);
  });
  SimulationRecord rec;
  const SimulationReport st = sim.run(0.2, rec);
  EXPECT_EQ(st.status.code, StatusCode::IntegrationFailed);
  EXPECT_NE(st.status.message.find("brachialis"), std::string::npos) << st.status.message;
  EXPECT_NE(st.status.message.find("time 0.05"), std::string::npos) << st.status.message;
  EXPECT_EQ(rec.time_s.size(), 6u);  // t = 0, 0.01 .. 0.05
  EXPECT_NEAR(rec.time_s.back(), 0.05, 1e-12);
}

TEST(Simulation, IntegratorFailureReported) {
  SimulationOptions opt;
  opt.fixed_step_s = 0.01;  // far too large for the hard springs: the state blows up
  opt.integrator = IntegratorKind::RungeKutta3;
  Model m = hangingModel();
  for (Wire& w : m.wires) w.stiffness_N_per_m = 1e9;
  Simulation sim(m, opt);
  SimulationRecord rec;
  const SimulationReport st = sim.run(2.0, rec);
  EXPECT_EQ(st.status.code, StatusCode::IntegrationFailed);
  EXPECT_NE(st.status.message.find("failed at time"), std::string::npos) << st.status.message;
  EXPECT_NE(st.status.message.find("largest tension at t = "), std::string::npos)
      << st.status.message;
  EXPECT_TRUE(st.status.message.find("wire 'lig") != std::string::npos ||
              st.status.message.find("cartilage 'disc'") != std::string::npos)
      << st.status.message;
  std::printf("%s\n", st.status.message.c_str());
  EXPECT_GE(rec.time_s.size(), 1u);
  EXPECT_LT(rec.time_s.back(), 2.0);
  for (const auto& e : rec.energy_J) EXPECT_TRUE(std::isfinite(e[5]));
}

// One simulated system and force element evaluated on several States in two threads at once
// (each State holds the element's workspace): tensions, lengthening speeds, link velocities and
// generalized forces equal those of one thread alone, bit for bit.
TEST(Simulation, ForceElementServesTwoThreads) {
  SimulationOptions opt;
  opt.fixed_bodies = {"head"};
  Simulation sim(loadModel(test::modelPath("human53.xml")), opt);
  ASSERT_TRUE(sim.quasiStaticVirtualLinks());
  const SomatoSystem& ss = sim.simulatedSystem();
  const WireForceElement& forces = sim.forces();
  ASSERT_GT(forces.quasiStaticLinkCount(), 0);
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 0.05);
  std::vector<SimTK::State> states;
  for (int k = 0; k < 6; ++k) {
    SimTK::State s = sim.state();
    ss.system().realize(s, SimTK::Stage::Velocity);
    Eigen::VectorXd c = ss.getCoordinates(s), u(ss.ndof());
    for (int i = 0; i < c.size(); ++i) c[i] += n(rng);
    for (int i = 0; i < u.size(); ++i) u[i] = n(rng);
    ss.setCoordinates(s, c);
    ss.setSpeeds(s, u);
    states.push_back(s);
  }
  auto realized = [&] {
    std::vector<SimTK::State> copy = states;
    for (SimTK::State& s : copy) ss.system().realize(s, SimTK::Stage::Velocity);
    return copy;
  };
  auto evaluate = [&](std::vector<SimTK::State>& sts, std::vector<Eigen::VectorXd>& out) {
    Eigen::VectorXd l, ld, p, t;
    std::vector<SimTK::Transform> X;
    std::vector<SimTK::SpatialVec> V;
    for (const SimTK::State& s : sts) {
      forces.evaluate(s, l, ld, p, t);
      const Eigen::VectorXd g = forces.generalizedForces(s);
      forces.quasiStaticLinkMotions(s, X, V);
      Eigen::VectorXd r(t.size() + ld.size() + g.size() + 6 * V.size());
      r << t, ld, g, Eigen::VectorXd::Zero(6 * V.size());
      for (size_t k = 0; k < V.size(); ++k)
        for (int a = 0; a < 6; ++a)
          r[t.size() + ld.size() + g.size() + 6 * k + a] = V[k][a / 3][a % 3];
      out.push_back(r);
    }
  };
  std::vector<SimTK::State> s0 = realized(), sa = realized(), sb = realized();
  std::vector<Eigen::VectorXd> alone, a, b;
  evaluate(s0, alone);
  std::thread ta([&] { evaluate(sa, a); }), tb([&] { evaluate(sb, b); });
  ta.join();
  tb.join();
  ASSERT_EQ(a.size(), alone.size());
  ASSERT_EQ(b.size(), alone.size());
  for (size_t k = 0; k < alone.size(); ++k) {
    EXPECT_TRUE(alone[k].allFinite());
    EXPECT_EQ((a[k] - alone[k]).cwiseAbs().maxCoeff(), 0) << "thread a, state " << k;
    EXPECT_EQ((b[k] - alone[k]).cwiseAbs().maxCoeff(), 0) << "thread b, state " << k;
    EXPECT_TRUE(forces.problem(sa[k]).ok());
  }
}

}  // namespace simulation_test
}  // namespace somato
