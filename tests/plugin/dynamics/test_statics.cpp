// Static equilibrium (plugin/dynamics/statics.h): on human53 hanging from its head,
// (a) the generalized-force residual vanishes at the solution, (b) the head reaction equals the
// total weight (from the path geometry and from Simulation::fixedBodyReaction), (c) a
// Simulation started at rest there stays there, (d) the gradient equals finite differences of
// the energy; (e) on a small hanging model the static solution is the damped simulation's
// settled state; bad input.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/dynamics/statics.h>
#include <somato/plugin/simulation/simulation.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include "hanging_model.h"
#include "test_support.h"

namespace somato {
namespace statics_test {

using test::hangingModel;

Model human53() { return loadModel(test::modelPath("human53.xml")); }

StaticsOptions headFixed() {
  StaticsOptions o;
  o.fixed_bodies = {"head"};
  return o;
}

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Largest distance (m) between the origins of the bodies of two simulated states.
double maxBodyOffset(const SomatoSystem& sys, SimTK::State a, SimTK::State b) {
  sys.system().realize(a, SimTK::Stage::Position);
  sys.system().realize(b, SimTK::Stage::Position);
  double worst = 0;
  for (size_t k = 0; k < sys.topology().links.size(); ++k) {
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(static_cast<int>(k));
    worst = std::max(worst, (mb.getBodyTransform(a).p() - mb.getBodyTransform(b).p()).norm());
  }
  return worst;
}

/// Simbody's generalized forces of gravity (size nu) in a state of `sys` (Stage::Position).
Eigen::VectorXd gravityForces(const SomatoSystem& sys, const SimTK::State& s) {
  const SimTK::SimbodyMatterSubsystem& matter = sys.matter();
  SimTK::Vector_<SimTK::SpatialVec> bf(matter.getNumBodies());
  bf.setToZero();
  const Topology& t = sys.topology();
  for (size_t k = 0; k < t.links.size(); ++k) {
    if (t.links[k].is_virtual) continue;
    const Body& b = sys.model().bodies[t.links[k].element];
    const Vec3 f = b.mass_kg * sys.model().gravity_m_per_s2;
    matter.addInStationForce(s, sys.mobilizedBody(static_cast<int>(k)).getMobilizedBodyIndex(),
                             SimTK::Vec3(b.com_B_m.x(), b.com_B_m.y(), b.com_B_m.z()),
                             SimTK::Vec3(f.x(), f.y(), f.z()), bf);
  }
  SimTK::Vector tg;
  matter.multiplyBySystemJacobianTranspose(s, bf, tg);
  Eigen::VectorXd out(tg.size());
  for (int i = 0; i < tg.size(); ++i) out[i] = tg[i];
  return out;
}

// human53 hanging from its head, solved once (54 Newton iterations from the default pose with
// the default smoothing continuation, the final stage on the exact law; docs/forward-dynamics.md
// "Statics"); every check below uses the exact law:
// (a) the generalized-force residual tau_gravity + tau_wires is ~0 on every DOF relative to
//     the weight scale (W * 1 m), by the solver's gradient and by Simbody's own point-force
//     accounting of the tensions (independent of J);
// (b) the head reaction equals the total weight: from the static balance and from Simbody's
//     weld reaction in a Simulation at that pose (which holds only if its accelerations vanish);
// (c) a Simulation started at rest at the static pose stays there: after 0.02 s its bodies
//     moved far less than when it is started at the default pose.
TEST(Statics, Human53HangingFromTheHead) {
  const auto t0 = std::chrono::steady_clock::now();
  StaticSolver solver(human53(), headFixed());
  SimTK::State state = solver.makeDefaultState();
  const double V0 = solver.energy(state);
  const auto t1 = std::chrono::steady_clock::now();
  const StaticsReport st = solver.solve(state);
  std::printf(
      "human53 statics: set-up %.3f s, solve %.3f s wall; %d iterations, %d gradient "
      "evaluations, max |g| %.3g (tolerance %.3g), V %.9g J (gravity %.9g, elastic "
      "%.9g; default pose %.9g J), %d DOF\n",
      seconds(t0) - seconds(t1), seconds(t1), st.iterations, st.gradient_evaluations,
      st.max_gradient, st.tolerance, st.energy_J, st.gravity_energy_J, st.elastic_energy_J, V0,
      solver.system().ndof());
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  const double W = solver.weight();
  EXPECT_GT(W, 500);
  EXPECT_LT(st.energy_J, V0 - 1.0);  // the body stretched down

  // (a)
  EXPECT_LE(st.max_gradient, 1e-9 * W);
  Eigen::VectorXd l, T;
  solver.tensions(state, l, T);
  StateWireKinematics kin(solver.system());
  const Eigen::VectorXd tau_w = kin.generalizedForcesFromTensions(state, T);
  const Eigen::VectorXd tau_g = gravityForces(solver.system(), state);
  const double residual = (tau_w + tau_g).cwiseAbs().maxCoeff();
  std::printf(
      "(a) max |tau_gravity + tau_wires| %.3g N m (weight %.6g N, max |tau_gravity| "
      "%.3g N m); %d paths loaded, largest tension %.4g N\n",
      residual, W, tau_g.cwiseAbs().maxCoeff(), int((T.array() != 0).count()), T.maxCoeff());
  EXPECT_LE(residual, 1e-8 * W);
  EXPECT_GT(tau_g.cwiseAbs().maxCoeff(), 0.01 * W);  // gravity does load the joints

  // (b)
  const Vec3 up = -solver.system().model().gravity_m_per_s2.normalized();
  Vec3 f, m;
  solver.fixedBodyReaction(state, f, m);
  EXPECT_LE((f - W * up).norm(), 1e-9 * W);
  SimulationOptions o;
  o.fixed_bodies = {"head"};
  o.report_interval_s = 0.02;
  Simulation sim(human53(), o);
  EXPECT_NEAR(sim.totalMass(), solver.totalMass(), 1e-12);
  SimTK::State s = sim.state();
  solver.toSimulationState(state, sim, s);
  sim.simulatedSystem().system().realize(s, SimTK::Stage::Acceleration);
  Vec3 fs, ms;
  sim.fixedBodyReaction(s, 0, fs, ms);
  std::printf(
      "(b) head reaction from Simulation::fixedBodyReaction at the static pose: (%.6f, "
      "%.6f, %.6f) N, weight %.6f N, relative error %.3g; moment (%.4f, %.4f, %.4f) N m "
      "against the balance's (%.4f, %.4f, %.4f)\n",
      fs.x(), fs.y(), fs.z(), W, (fs - W * up).norm() / W, ms.x(), ms.y(), ms.z(), m.x(), m.y(),
      m.z());
  EXPECT_LE((fs - W * up).norm(), 0.005 * W);  // the 0.5 %
  EXPECT_LE((fs - W * up).norm(), 1e-5 * W);   // what the equilibrium gives
  EXPECT_LE((ms - m).norm(), 1e-5 * W * 1.0);  // the same moment (N m) both ways
  EXPECT_GT(m.norm(), 1.0);                    // the mass centre is off the head's origin

  // (c)
  const double duration = 0.02;
  double moved[2], speed[2];
  for (int run = 0; run < 2; ++run) {  // 0: from the static pose, 1: from the default pose
    Simulation drop(human53(), o);
    if (run == 0) solver.toSimulationState(state, drop, drop.updState());
    const SimTK::State start = drop.state();
    SimulationRecord rec;
    const SimulationReport r = drop.run(duration, rec);
    ASSERT_TRUE(r.status.ok()) << r.status.message;
    moved[run] = maxBodyOffset(drop.simulatedSystem(), start, drop.state());
    speed[run] = drop.simulatedSystem().getSpeeds(drop.state()).cwiseAbs().maxCoeff();
    std::printf(
        "(c) %.3f s from the %s pose: %d steps, bodies moved at most %.3g m, max |u| "
        "%.3g\n",
        duration, run == 0 ? "static" : "default", r.steps, moved[run], speed[run]);
  }
  EXPECT_GT(moved[1], 1e-4);             // the default pose is not at rest
  EXPECT_LE(moved[0], 1e-3 * moved[1]);  // the static pose is
  EXPECT_LE(speed[0], 1e-3 * speed[1]);
}

// (d) The gradient is the derivative of the energy in u-space: central differences of V along
// random directions (and single DOFs) at a perturbed pose of human53.
TEST(Statics, GradientMatchesFiniteDifferencesHuman53) {
  StaticSolver solver(human53(), headFixed());
  const int n = solver.system().ndof();
  SimTK::State s = solver.makeDefaultState();
  std::mt19937 rng(7);
  std::normal_distribution<double> nd(0, 1);
  Eigen::VectorXd du(n);
  for (int d = 0; d < n; ++d) du[d] = 0.02 * nd(rng);
  solver.perturb(s, du);
  const SimTK::MultibodySystem& sys = solver.system().system();
  sys.realize(s, SimTK::Stage::Position);
  Eigen::VectorXd g;
  solver.gradient(s, g);
  double V0g = 0, V0e = 0;
  solver.energy(s, &V0g, &V0e);
  Eigen::VectorXd l, T;
  solver.tensions(s, l, T);
  EXPECT_GT((T.array() > 0).count(), 50);  // many paths taut: the elastic part is tested
  const double h = 1e-6;
  double worst = 0;
  for (int trial = 0; trial < 24; ++trial) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
    if (trial < 12) {
      for (int d = 0; d < n; ++d) e[d] = nd(rng);
      e.normalize();
    } else {
      e[(trial * 37) % n] = 1;
    }
    SimTK::State sp = s, sm = s;
    solver.perturb(sp, h * e);
    solver.perturb(sm, -h * e);
    sys.realize(sp, SimTK::Stage::Position);
    sys.realize(sm, SimTK::Stage::Position);
    const double fd = (solver.energy(sp) - solver.energy(sm)) / (2 * h);
    const double an = g.dot(e);
    const double err = std::abs(fd - an) / std::max(1.0, std::abs(an));
    worst = std::max(worst, err);
    EXPECT_LE(err, 1e-5) << "direction " << trial << ": fd " << fd << " analytic " << an;
  }
  std::printf(
      "gradient vs central differences of V (h = %g): worst relative error %.3g; |g| %.3g, "
      "V gravity %.6g J elastic %.6g J\n",
      h, worst, g.norm(), V0g, V0e);
}

// (e) On the small hanging model the static solution is where the damped simulation settles.
TEST(Statics, HangingModelEqualsSettledSimulation) {
  StaticSolver solver(hangingModel());
  EXPECT_EQ(solver.fixedBody(), "head");
  SimTK::State s = solver.makeDefaultState();
  const StaticsReport st = solver.solve(s);
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  std::printf("hanging: %d iterations, max |g| %.3g, V %.9g J\n", st.iterations, st.max_gradient,
              st.energy_J);
  Simulation sim(hangingModel());
  SimulationRecord rec;
  const SimulationReport run = sim.run(8.0, rec);
  ASSERT_TRUE(run.status.ok()) << run.status.message;
  SimTK::State end = sim.state();
  sim.simulatedSystem().system().realize(end, SimTK::Stage::Velocity);
  const Eigen::VectorXd settled = sim.modelCoordinates(end);
  const Eigen::VectorXd statics = solver.modelCoordinates(s);
  const double speed = sim.simulatedSystem().getSpeeds(sim.state()).cwiseAbs().maxCoeff();
  const double diff = (settled - statics).cwiseAbs().maxCoeff();
  // Where the trunk went: how far the static pose is from the default pose.
  const Eigen::VectorXd c0 =
      defaultCoordinates(solver.modelSystem().model(), solver.modelSystem().topology());
  const double travel = (statics - c0).cwiseAbs().maxCoeff();
  std::printf(
      "settled simulation (8 s, max |u| %.3g) vs statics: max coordinate difference %.3g "
      "(travel from the default pose %.3g)\n",
      speed, diff, travel);
  EXPECT_GT(travel, 1e-4);
  EXPECT_LE(diff, 1e-2 * travel);
  // The simulation's elastic energy at the end equals the static one.
  EXPECT_NEAR(rec.energy_J.back()[2], st.elastic_energy_J, 1e-3 * st.elastic_energy_J);
  // Weld reaction equals the weight (and the path-geometry reaction).
  Vec3 f, m;
  solver.fixedBodyReaction(s, f, m);
  EXPECT_NEAR(f.y(), solver.weight(), 1e-9 * solver.weight());
  EXPECT_NEAR(solver.weight(), 14 * 9.80665, 1e-9);
  // The smoothing continuation (default) and the exact law from the start find the same pose:
  // the smoothed stages only change the path to it.
  StaticsOptions exact;
  exact.smoothing_widths_m.clear();
  StaticSolver exact_solver(hangingModel(), exact);
  SimTK::State se = exact_solver.makeDefaultState();
  const StaticsReport ste = exact_solver.solve(se);
  ASSERT_TRUE(ste.status.ok()) << ste.status.message;
  ASSERT_EQ(st.stage_iterations.size(), solver.options().smoothing_widths_m.size() + 1);
  ASSERT_EQ(ste.stage_iterations.size(), 1u);
  EXPECT_EQ(ste.stage_iterations[0], ste.iterations);
  const double d_exact = (exact_solver.modelCoordinates(se) - statics).cwiseAbs().maxCoeff();
  std::printf(
      "hanging, exact law only: %d iterations; pose differs from the continuation's by "
      "%.3g\n",
      ste.iterations, d_exact);
  EXPECT_LE(d_exact, 1e-7 * travel);
  EXPECT_NEAR(ste.energy_J, st.energy_J, 1e-12 * std::abs(st.energy_J) + 1e-12);
}

// A Simulation at the small model's static pose has no acceleration, and its weld reaction is
// the one from the path geometry.
TEST(Statics, HangingModelAtRestInSimulation) {
  StaticSolver solver(hangingModel());
  SimTK::State s = solver.makeDefaultState();
  ASSERT_TRUE(solver.solve(s).status.ok());
  Simulation sim(hangingModel());
  SimTK::State ss = sim.state();
  solver.toSimulationState(s, sim, ss);
  sim.simulatedSystem().system().realize(ss, SimTK::Stage::Acceleration);
  double udot = 0;
  for (int i = 0; i < ss.getNU(); ++i) udot = std::max(udot, std::abs(ss.getUDot()[i]));
  std::printf("hanging model at the static pose: max |udot| %.3g\n", udot);
  EXPECT_LE(udot, 1e-6);
  Vec3 f, m, fs, ms;
  solver.fixedBodyReaction(s, f, m);
  sim.fixedBodyReaction(ss, 0, fs, ms);
  EXPECT_LE((f - fs).norm(), 1e-6 * solver.weight());
}

// Re-rooting (plugin/src/system/reroot.h, used for the solved system): on a chain head - trunk -
// arm with the trunk fixed, the head's joint to ground is dropped, the neck (trunk -> head) is
// reversed and loses its box ranges and its anatomical limit, the shoulder keeps both; every
// body keeps its default pose in ground.
TEST(Statics, RerootDropsLimitsOfReversedJoints) {
  Model m = hangingModel();
  Joint& neck = m.joints[1];
  neck.type = JointType::Ball;
  neck.parent_frame.position_m = neck.default_position_m;
  neck.default_position_m.setZero();
  neck.default_rotation_rad = Vec3(0.2, -0.1, 0.3);
  neck.ranges = {{"rx", -0.5, 0.5}};
  Body arm;
  arm.name = "arm";
  arm.mass_kg = 2;
  arm.com_B_m = Vec3(0, -0.15, 0);
  arm.inertia_com_B_kgm2 = Mat3::Identity() * 0.01;
  m.bodies.push_back(arm);
  Joint shoulder;
  shoulder.name = "shoulder";
  shoulder.type = JointType::Ball;
  shoulder.parent = "trunk";
  shoulder.child = "arm";
  shoulder.parent_frame.position_m = Vec3(0.2, 0, 0);
  shoulder.default_rotation_rad = Vec3(0, 0, 0.4);
  shoulder.ranges = {{"rz", -1.0, 1.0}};
  m.joints.push_back(shoulder);
  for (const char* j : {"neck", "shoulder"}) {
    JointLimit L;
    L.joint = j;
    L.ranges = {{0, "flexion", -1.0, 1.0}};
    m.joint_limits.push_back(L);
  }
  m.fixed_bodies = {{"trunk", {}}};
  StaticSolver solver(m);
  const Model& r = solver.system().model();
  ASSERT_EQ(r.joint_limits.size(), 1u);
  EXPECT_EQ(r.joint_limits[0].joint, "shoulder");
  EXPECT_LT(r.findJoint("head_free"), 0);
  ASSERT_GE(r.findJoint("neck"), 0);
  const Joint& rn = r.joints[r.findJoint("neck")];
  EXPECT_EQ(rn.parent, "trunk");
  EXPECT_EQ(rn.child, "head");
  EXPECT_TRUE(rn.ranges.empty());
  ASSERT_GE(r.findJoint("shoulder"), 0);
  EXPECT_EQ(r.joints[r.findJoint("shoulder")].ranges.size(), 1u);
  EXPECT_EQ(r.joints[0].type, JointType::Weld);
  EXPECT_EQ(r.joints[0].child, "trunk");
  // Same default pose in ground for every body, re-rooted or not.
  SimTK::State a = solver.modelSystem().makeDefaultState();
  SimTK::State b = solver.makeDefaultState();
  solver.modelSystem().system().realize(a, SimTK::Stage::Position);
  solver.system().system().realize(b, SimTK::Stage::Position);
  for (const char* name : {"head", "trunk", "arm"}) {
    const SimTK::Transform Xa = solver.modelSystem()
                                    .mobilizedBody(solver.modelSystem().topology().findLink(name))
                                    .getBodyTransform(a);
    const SimTK::Transform Xb = solver.system()
                                    .mobilizedBody(solver.system().topology().findLink(name))
                                    .getBodyTransform(b);
    EXPECT_LT((Xa.p() - Xb.p()).norm(), 1e-12) << name;
    EXPECT_LT(std::abs((~Xa.R() * Xb.R()).convertRotationToAngleAxis()[0]), 1e-12) << name;
  }
}

// One solver, two threads, each with its own workspace and state: the same pose and report as
// one thread alone, bit for bit (the solver is only read).
TEST(Statics, OneSolverServesTwoThreads) {
  const StaticSolver solver(hangingModel());
  auto solveOnce = [&](StaticsWorkspace& ws, Eigen::VectorXd& pose, StaticsReport& report) {
    SimTK::State s = solver.makeDefaultState();
    report = solver.solve(s, ws);
    pose = solver.modelCoordinates(s, ws);
  };
  StaticsWorkspace ws0(solver);
  Eigen::VectorXd pose0;
  StaticsReport r0;
  solveOnce(ws0, pose0, r0);
  ASSERT_TRUE(r0.status.ok()) << r0.status.message;
  Eigen::VectorXd pose[2];
  StaticsReport report[2];
  std::vector<std::thread> threads;
  for (int k = 0; k < 2; ++k)
    threads.emplace_back([&, k] {
      StaticsWorkspace ws(solver);
      for (int repeat = 0; repeat < 3; ++repeat) solveOnce(ws, pose[k], report[k]);
    });
  for (std::thread& t : threads) t.join();
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE(pose[k] == pose0) << "thread " << k;
    EXPECT_EQ(report[k].status.code, r0.status.code);
    EXPECT_EQ(report[k].iterations, r0.iterations);
    EXPECT_EQ(report[k].gradient_evaluations, r0.gradient_evaluations);
    EXPECT_EQ(report[k].energy_J, r0.energy_J);
    EXPECT_EQ(report[k].max_gradient, r0.max_gradient);
  }
}

TEST(Statics, BadInput) {
  Model free_model = hangingModel();
  free_model.fixed_bodies.clear();
  test::expectInputError([&] { StaticSolver s(free_model); }, {"needs a fixed body", "head_free"});
  StaticsOptions unknown;
  unknown.fixed_bodies = {"hed"};
  test::expectInputError([&] { StaticSolver s(hangingModel(), unknown); }, {"'hed'", "not a body"});
  StaticsOptions two;
  two.fixed_bodies = {"trunk"};
  test::expectInputError([&] { StaticSolver s(hangingModel(), two); }, {"one fixed body", "trunk"});
  StaticsOptions bad;
  bad.hessian_difference_step = 0;
  EXPECT_THROW(StaticSolver(hangingModel(), bad), std::invalid_argument);
  StaticsOptions bad_width;
  bad_width.smoothing_widths_m = {1e-3, 0};
  EXPECT_THROW(StaticSolver(hangingModel(), bad_width), std::invalid_argument);
  bad_width.smoothing_widths_m = {std::nan("")};
  EXPECT_THROW(StaticSolver(hangingModel(), bad_width), std::invalid_argument);
  StaticsOptions bad_tol;
  bad_tol.smoothed_relative_tolerance = 0;
  EXPECT_THROW(StaticSolver(hangingModel(), bad_tol), std::invalid_argument);
  // Non-convergence: the status names the iterations and the residual; the state keeps the
  // best (lowest-energy) iterate, with finite coordinates.
  StaticsOptions one;
  one.max_iterations = 1;
  StaticSolver solver(hangingModel(), one);
  SimTK::State s = solver.makeDefaultState();
  const double V0 = solver.energy(s);
  const StaticsReport st = solver.solve(s);
  EXPECT_FALSE(st.status.ok());
  EXPECT_EQ(st.status.code, StatusCode::IterationLimit);
  EXPECT_EQ(st.iterations, 1);
  EXPECT_NE(st.status.message.find("after 1 iterations"), std::string::npos) << st.status.message;
  EXPECT_NE(st.status.message.find("residual"), std::string::npos) << st.status.message;
  EXPECT_GT(st.max_gradient, st.tolerance);
  EXPECT_LT(st.energy_J, V0);
  EXPECT_TRUE(solver.system().getCoordinates(s).allFinite());
}

}  // namespace statics_test
}  // namespace somato
