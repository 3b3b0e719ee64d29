// Tests of plugin/contact/ground_contact.cpp on human53: the rows against Simbody's station
// velocities and finite differences of positions, the detection ramps, and whole-body
// statics (inverse dynamics, then a distribution of the root's six rows over the contact
// unknowns) in double and single stance.
#include <somato/core/distribution/force_distribution.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/contact/ground_contact.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/system/convert.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

namespace somato {
namespace ground_contact_test {

/// human53, built once for every test of this file.
const SomatoSystem& human53() {
  static const std::unique_ptr<SomatoSystem> system =
      std::make_unique<SomatoSystem>(loadModel(test::modelPath("human53.xml")));
  return *system;
}

/// Sets pose coordinates and speeds and realizes Velocity.
void setState(const SomatoSystem& sys, SimTK::State& state, const Eigen::VectorXd& q,
              const Eigen::VectorXd& u) {
  sys.setCoordinates(state, q);
  sys.setSpeeds(state, u);
  sys.system().realize(state, SimTK::Stage::Velocity);
}

void setCoordinate(const SomatoSystem& sys, Eigen::VectorXd& q, const std::string& name,
                   double value) {
  const int i = sys.topology().findCoordinate(name);
  ASSERT_GE(i, 0) << name;
  q[i] = value;
}

/// Lowest height above the floor of the contact points of one foot (all if foot < 0).
double lowest(const GroundContact& contact, const GroundContactFrame& frame, int foot) {
  double h = 1e9;
  for (int c = 0; c < contact.pointCount(); ++c) {
    bool in = foot < 0;
    if (!in)
      for (int p : contact.feet()[foot].points) in |= p == c;
    if (in) h = std::min(h, frame.height_m[c]);
  }
  return h;
}

int footIndex(const GroundContact& contact, const std::string& name) {
  for (size_t f = 0; f < contact.feet().size(); ++f)
    if (contact.feet()[f].name == name) return static_cast<int>(f);
  return -1;
}

/// Result of the whole-body statics of one pose.
struct Statics {
  GroundContactFrame frame;
  GroundReaction grf;
  DistributionResult result;
  Eigen::VectorXd tau_root;
  double root_residual = 0;  ///< |tau_root - (contact forces' root rows)| (N, N m mixed)
  Vec3 com_G_m = Vec3::Zero();
};

/// Inverse dynamics at rest in pose q, then the root's six rows distributed over the
/// contact unknowns (weighted squares, active set; the residual weighed so that it is
/// negligible where the contacts can balance the body).
Statics solveStatics(const GroundContact& contact, const Eigen::VectorXd& q,
                     const Eigen::VectorXd& udot_in = {}) {
  const SomatoSystem& sys = human53();
  SimTK::State state = sys.makeDefaultState();
  const int n = sys.ndof();
  setState(sys, state, q, Eigen::VectorXd::Zero(n));
  Statics s;
  InverseDynamics id(sys);
  Eigen::VectorXd tau;
  const Eigen::VectorXd udot = udot_in.size() == n ? udot_in : Eigen::VectorXd::Zero(n);
  id.compute(state, udot, {}, tau);
  contact.evaluate(state, s.frame);
  s.com_G_m = toEigen(sys.matter().calcSystemMassCenterLocationInGround(state));

  DistributionProblem problem;
  problem.kind.assign(contact.edgeCount(), PathKind::PullOnly);
  problem.names = contact.unknownNames();
  problem.max_force_N = contact.capacity_N();
  problem.a_tau = Eigen::VectorXd::Zero(n);
  // The root's six rows (the pelvis free joint; human53's thorax free joint is not the root).
  const Link& pelvis = sys.topology().links[sys.topology().findLink("pelvis")];
  EXPECT_EQ(pelvis.parent, -1);
  EXPECT_EQ(pelvis.dof_count, 6);
  std::vector<int> root;
  for (int d = 0; d < 6; ++d) root.push_back(pelvis.dof_offset + d);
  s.tau_root = Eigen::VectorXd::Zero(6);
  for (size_t i = 0; i < root.size(); ++i) {
    problem.a_tau[root[i]] = 1;
    s.tau_root[i] = tau[root[i]];
  }
  problem.w_residual = 1e6;
  ForceDistributor fd(problem, DistributionFormulation::WeightedSquares,
                      DistributionSolver::ActiveSet);
  s.result = fd.solve(s.frame.rows, tau);
  EXPECT_TRUE(s.result.status.ok()) << s.result.status.message;
  contact.resolve(s.frame, s.result.tension_N, s.grf);
  const Eigen::VectorXd tau_contact = -(s.frame.rows.transpose() * s.result.tension_N);
  for (size_t i = 0; i < root.size(); ++i)
    s.root_residual = std::hypot(s.root_residual, tau[root[i]] - tau_contact[root[i]]);
  return s;
}

/// The pose with both feet flat: the default (neutral) pose with the pelvis lowered or raised
/// so that the lowest contact point touches the floor.
Eigen::VectorXd doubleStance(const GroundContact& contact) {
  const SomatoSystem& sys = human53();
  Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology());
  SimTK::State state = sys.makeDefaultState();
  GroundContactFrame frame;
  setState(sys, state, q, Eigen::VectorXd::Zero(sys.ndof()));
  contact.evaluate(state, frame);
  q[sys.topology().findCoordinate("pelvis.py")] -= lowest(contact, frame, -1);
  return q;
}

TEST(GroundContact, Human53HasFourPointsPerFootOnTheFloor) {
  const GroundContact contact(human53());
  ASSERT_EQ(contact.pointCount(), 8);
  EXPECT_EQ(contact.edgeCount(), 32);
  ASSERT_EQ(contact.feet().size(), 2u);
  EXPECT_EQ(contact.feet()[0].name, "foot_r");
  EXPECT_EQ(contact.feet()[1].name, "foot_l");
  EXPECT_EQ(contact.feet()[0].points.size(), 4u);
  EXPECT_EQ(contact.unknownNames()[0], "grf_heel_r_e1");
  EXPECT_EQ(contact.unknownNames()[31], "grf_hallux_l_e4");
  EXPECT_NEAR(contact.bodyWeight_N(), 73.0 * 9.80665, 1e-6 * 73.0 * 9.80665);
  EXPECT_EQ(contact.capacity_N()[5], contact.bodyWeight_N());
  // The neutral pose stands on the floor: every point within 1 mm of y = 0.
  const SomatoSystem& sys = human53();
  SimTK::State state = sys.makeDefaultState();
  GroundContactFrame frame;
  contact.evaluate(state, frame);
  for (int c = 0; c < contact.pointCount(); ++c)
    EXPECT_NEAR(frame.height_m[c], 0, 1e-3) << contact.pointNames()[c];
  // Friction pyramid: n . d = 1, |d_t| = mu.
  for (const Vec3& d : contact.edgeDirections_G()) {
    EXPECT_NEAR(d.y(), 1, 1e-15);
    EXPECT_NEAR(std::hypot(d.x(), d.z()), 0.5, 1e-15);
  }
}

// Virtual work: the generalized force tau = -j_e^T x_e of an edge force lambda_e d_e at P has
// the power tau . u = lambda_e d_e . v_P at any speeds u, i.e. j_e u = -s_e d_e . v_P.
TEST(GroundContact, RowsAreMinusEdgeTimesStationJacobianAgainstSimbodyVelocities) {
  const SomatoSystem& sys = human53();
  GroundContactOptions options;
  options.speed_full_m_per_s = 100;  // keep every row non-zero at random speeds
  options.speed_zero_m_per_s = 200;
  options.height_zero_m = 10;
  options.height_full_m = 5;
  options.depth_zero_m = 10;
  options.depth_full_m = 5;
  const GroundContact contact(sys, options);
  std::mt19937 rng(7);
  std::normal_distribution<double> N01(0, 1);
  SimTK::State state = sys.makeDefaultState();
  GroundContactFrame frame;
  double worst_v = 0, worst_row = 0;
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology());
    for (int i = 0; i < q.size(); ++i) q[i] += 0.2 * N01(rng);
    Eigen::VectorXd u(sys.ndof());
    for (int i = 0; i < u.size(); ++i) u[i] = N01(rng);
    setState(sys, state, q, u);
    contact.evaluate(state, frame);
    const Eigen::VectorXd ru = frame.rows * u;
    for (int c = 0; c < contact.pointCount(); ++c) {
      const ContactPoint& cp = sys.model().contact_points[c];
      const SimTK::MobilizedBody& mb = sys.mobilizedBody(sys.topology().findLink(cp.body));
      const Vec3 v = toEigen(mb.findStationVelocityInGround(state, toSimTK(cp.position_m)));
      const Vec3 p = toEigen(mb.findStationLocationInGround(state, toSimTK(cp.position_m)));
      EXPECT_LT((frame.p_GP_m[c] - p).norm(), 1e-14);
      worst_v = std::max(worst_v, (frame.v_GP_m_per_s[c] - v).norm() / (1 + v.norm()));
      worst_v = std::max(worst_v, (contact.stationJacobian(frame.pose, c) * u - v).norm() /
                                      (1 + v.norm()));
      EXPECT_EQ(frame.point_strength[c], 1.0);
      for (int k = 0; k < 4; ++k) {
        const Vec3& d = contact.edgeDirections_G()[k];
        worst_row = std::max(worst_row, std::abs(ru[c * 4 + k] + d.dot(v)) / (1 + v.norm()));
      }
    }
  }
  EXPECT_LT(worst_v, 1e-12);
  EXPECT_LT(worst_row, 1e-12);
  std::printf("station velocity vs Simbody: %.2e, rows vs -d . v: %.2e (relative)\n", worst_v,
              worst_row);
}

TEST(GroundContact, StationJacobianMatchesFiniteDifferencesOfPositions) {
  const SomatoSystem& sys = human53();
  const GroundContact contact(sys);
  std::mt19937 rng(3);
  std::normal_distribution<double> N01(0, 1);
  Eigen::VectorXd q0 = defaultCoordinates(sys.model(), sys.topology());
  for (int i = 0; i < q0.size(); ++i) q0[i] += 0.2 * N01(rng);
  Eigen::VectorXd u(sys.ndof());
  for (int i = 0; i < u.size(); ++i) u[i] = N01(rng);
  SimTK::State state = sys.makeDefaultState();
  setState(sys, state, q0, u);
  GroundContactFrame frame;
  contact.evaluate(state, frame);
  std::vector<Eigen::MatrixXd> J;
  for (int c = 0; c < contact.pointCount(); ++c) J.push_back(contact.stationJacobian(frame.pose, c));
  // q(eps) = q + eps N(q) u: positions move with velocity J u.
  SimTK::Vector qdot;
  sys.matter().multiplyByN(state, false, state.getU(), qdot);
  const SimTK::Vector q_simbody = state.getQ();
  const double eps = 1e-6;
  std::vector<Vec3> plus, minus;
  for (double sign : {1.0, -1.0}) {
    SimTK::State s = state;
    s.updQ() = q_simbody + sign * eps * qdot;
    sys.system().realize(s, SimTK::Stage::Position);
    GroundContactFrame f;
    contact.evaluate(s, f);
    (sign > 0 ? plus : minus) = f.p_GP_m;
  }
  double worst = 0;
  for (int c = 0; c < contact.pointCount(); ++c) {
    const Vec3 fd = (plus[c] - minus[c]) / (2 * eps);
    const Vec3 Ju = J[c] * u;
    worst = std::max(worst, (fd - Ju).norm() / (1 + Ju.norm()));
  }
  EXPECT_LT(worst, 1e-7);
  std::printf("station Jacobian vs central differences: %.2e (relative)\n", worst);
}

TEST(GroundContact, DetectionRampsAreContinuousAndSmooth) {
  const GroundContact contact(human53());
  const GroundContactOptions& o = contact.options();
  EXPECT_EQ(contact.strength(0, 0), 1);
  EXPECT_EQ(contact.strength(o.height_full_m, o.speed_full_m_per_s), 1);
  EXPECT_EQ(contact.strength(o.height_zero_m, 0), 0);
  EXPECT_EQ(contact.strength(0.10, 0), 0);
  EXPECT_EQ(contact.strength(0, o.speed_zero_m_per_s), 0);
  EXPECT_EQ(contact.strength(-o.depth_zero_m, 0), 0);
  EXPECT_EQ(contact.strength(-0.05, 0), 1);
  EXPECT_NEAR(contact.strength(0.5 * (o.height_full_m + o.height_zero_m), 0), 0.5, 1e-15);
  EXPECT_NEAR(contact.strength(0, 0.5 * (o.speed_full_m_per_s + o.speed_zero_m_per_s)), 0.5,
              1e-15);
  // Value and slope continuous at every breakpoint (the slope is 0 there).
  const double d = 1e-9;
  auto check = [&](auto f, double x, const char* what) {
    EXPECT_NEAR(f(x - d), f(x + d), 1e-6) << what;
    const double slope_left = (f(x) - f(x - d)) / d, slope_right = (f(x + d) - f(x)) / d;
    EXPECT_NEAR(slope_left, 0, 1e-3) << what;
    EXPECT_NEAR(slope_right, 0, 1e-3) << what;
  };
  auto of_h = [&](double h) { return contact.strength(h, 0); };
  auto of_v = [&](double v) { return contact.strength(0, v); };
  check(of_h, o.height_full_m, "height_full");
  check(of_h, o.height_zero_m, "height_zero");
  check(of_h, -o.depth_full_m, "depth_full");
  check(of_h, -o.depth_zero_m, "depth_zero");
  check(of_v, o.speed_full_m_per_s, "speed_full");
  check(of_v, o.speed_zero_m_per_s, "speed_zero");
  // Monotone in between.
  double last = 2;
  for (double h = 0; h <= 0.05; h += 1e-4) {
    EXPECT_LE(contact.strength(h, 0), last);
    last = contact.strength(h, 0);
  }
}

TEST(GroundContact, RejectsBadOptions) {
  const SomatoSystem& sys = human53();
  auto throws = [&](auto edit) {
    GroundContactOptions o;
    edit(o);
    EXPECT_THROW(GroundContact(sys, o), std::invalid_argument);
  };
  throws([](GroundContactOptions& o) { o.floor_normal_G = Vec3::Zero(); });
  throws([](GroundContactOptions& o) { o.friction_coefficient = -0.1; });
  throws([](GroundContactOptions& o) { o.pyramid_edges = 2; });
  throws([](GroundContactOptions& o) { o.height_zero_m = o.height_full_m; });
  throws([](GroundContactOptions& o) { o.speed_full_m_per_s = -1; });
  throws([](GroundContactOptions& o) { o.strength_body_weight = 0; });
  throws([](GroundContactOptions& o) { o.points = {"heel_r", "nose"}; });
  throws([](GroundContactOptions& o) { o.floor_velocity_G_m_per_s = Vec3(-1, 0.1, 0); });
  throws([](GroundContactOptions& o) { o.floor_velocity_G_m_per_s = Vec3(NAN, 0, 0); });
  GroundContactOptions o;
  o.points = {"heel_r", "mt1_r"};
  o.pyramid_edges = 6;
  const GroundContact two(sys, o);
  EXPECT_EQ(two.edgeCount(), 12);
  EXPECT_EQ(two.feet().size(), 1u);
}

TEST(GroundContact, DoubleStanceCarriesTheBodyWeightSymmetrically) {
  const GroundContact contact(human53());
  const Eigen::VectorXd q = doubleStance(contact);
  const Statics s = solveStatics(contact, q);
  const double W = contact.bodyWeight_N();
  const GroundReaction& g = s.grf;
  // Every point is on the floor and at rest: full strength.
  for (int c = 0; c < contact.pointCount(); ++c) EXPECT_EQ(s.frame.point_strength[c], 1.0);
  EXPECT_NEAR(s.tau_root[4], W, 1e-9 * W);  // the root's vertical row is the weight
  EXPECT_NEAR(g.total.force_G_N.y(), W, 1e-6 * W);
  EXPECT_LT(s.root_residual, 1e-6 * W);
  EXPECT_LT(std::hypot(g.total.force_G_N.x(), g.total.force_G_N.z()), 1e-6 * W);
  // The centre of pressure is under the centre of mass.
  EXPECT_NEAR(g.total.cop_G_m.x(), s.com_G_m.x(), 1e-6);
  EXPECT_NEAR(g.total.cop_G_m.z(), s.com_G_m.z(), 1e-6);
  EXPECT_NEAR(g.total.cop_G_m.y(), 0, 1e-15);
  EXPECT_NEAR(g.total.free_moment_Nm, 0, 1e-6 * W);
  // Symmetric split, each foot's CoP inside its support polygon (bounding box of its points).
  const int r = footIndex(contact, "foot_r"), l = footIndex(contact, "foot_l");
  ASSERT_GE(r, 0);
  ASSERT_GE(l, 0);
  const FootReaction &R = g.feet[r], &L = g.feet[l];
  EXPECT_NEAR(R.force_G_N.y(), 0.5 * W, 1e-6 * W);
  EXPECT_NEAR(L.force_G_N.y(), 0.5 * W, 1e-6 * W);
  EXPECT_NEAR(R.cop_G_m.x(), L.cop_G_m.x(), 1e-6);
  EXPECT_NEAR(R.cop_G_m.z(), -L.cop_G_m.z(), 1e-6);
  for (int f : {r, l}) {
    double x0 = 1e9, x1 = -1e9, z0 = 1e9, z1 = -1e9;
    for (int c : contact.feet()[f].points) {
      x0 = std::min(x0, s.frame.p_GP_m[c].x());
      x1 = std::max(x1, s.frame.p_GP_m[c].x());
      z0 = std::min(z0, s.frame.p_GP_m[c].z());
      z1 = std::max(z1, s.frame.p_GP_m[c].z());
    }
    const Vec3& c = g.feet[f].cop_G_m;
    EXPECT_TRUE(c.x() > x0 && c.x() < x1 && c.z() > z0 && c.z() < z1)
        << contact.feet()[f].name << " CoP " << c.transpose();
  }
  // Friction inside the cone at every point.
  for (const Vec3& f : g.point_force_G_N)
    EXPECT_LE(std::hypot(f.x(), f.z()), 0.5 * f.y() + 1e-9 * W);
  std::printf("double stance: W = %.6f N, Fy = %.6f N (rel %.2e), right %.6f left %.6f, "
              "CoP x %.5f (COM %.5f) m, root residual %.3e\n",
              W, g.total.force_G_N.y(), g.total.force_G_N.y() / W - 1, R.force_G_N.y(),
              L.force_G_N.y(), g.total.cop_G_m.x(), s.com_G_m.x(), s.root_residual);
}

TEST(GroundContact, SingleStancePutsTheWeightOnTheStanceFoot) {
  const SomatoSystem& sys = human53();
  const GroundContact contact(sys);
  const int r = footIndex(contact, "foot_r"), l = footIndex(contact, "foot_l");
  // Left leg lifted (hip flexed 45 deg, knee flexed 90 deg); the right leg adducted by a at
  // the hip and the ankle turned back by -a (foot flat), a chosen so that the centre of mass
  // is over the right foot; then the pelvis height set so that the right foot touches.
  SimTK::State state = sys.makeDefaultState();
  GroundContactFrame frame;
  auto pose = [&](double a) {
    Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology());
    setCoordinate(sys, q, "hip_l.rz", 0.785);
    setCoordinate(sys, q, "knee_l.rz", -1.571);
    setCoordinate(sys, q, "hip_r.rx", a);
    setCoordinate(sys, q, "ankle_r.rx", -a);
    setState(sys, state, q, Eigen::VectorXd::Zero(sys.ndof()));
    contact.evaluate(state, frame);
    q[sys.topology().findCoordinate("pelvis.py")] -= lowest(contact, frame, r);
    setState(sys, state, q, Eigen::VectorXd::Zero(sys.ndof()));
    contact.evaluate(state, frame);
    return q;
  };
  auto offset = [&](double a) {  // COM z minus the right foot's point centroid z
    pose(a);
    double z = 0;
    for (int c : contact.feet()[r].points) z += frame.p_GP_m[c].z() / 4;
    return toEigen(sys.matter().calcSystemMassCenterLocationInGround(state)).z() - z;
  };
  double a0 = 0, a1 = 0.1, f0 = offset(a0), f1 = offset(a1);
  for (int it = 0; it < 20 && std::abs(f1) > 1e-9; ++it) {
    const double a2 = a1 - f1 * (a1 - a0) / (f1 - f0);
    a0 = a1;
    f0 = f1;
    a1 = a2;
    f1 = offset(a1);
  }
  const Eigen::VectorXd q = pose(a1);
  const Statics s = solveStatics(contact, q);
  const double W = contact.bodyWeight_N();
  const GroundReaction& g = s.grf;
  // The lifted foot (>= 10 cm above the floor) has zero strength, zero rows, zero force.
  EXPECT_GE(lowest(contact, s.frame, l), 0.10);
  for (int c : contact.feet()[l].points) {
    EXPECT_EQ(s.frame.point_strength[c], 0.0);
    EXPECT_EQ(g.point_force_G_N[c], Vec3::Zero());
  }
  EXPECT_EQ(g.feet[l].force_G_N, Vec3::Zero());
  EXPECT_FALSE(g.feet[l].loaded);
  EXPECT_NEAR(g.feet[r].force_G_N.y(), W, 1e-6 * W);
  EXPECT_LT(s.root_residual, 1e-6 * W);
  EXPECT_NEAR(g.feet[r].cop_G_m.x(), s.com_G_m.x(), 1e-6);
  EXPECT_NEAR(g.feet[r].cop_G_m.z(), s.com_G_m.z(), 1e-6);
  for (const Vec3& f : g.point_force_G_N)
    EXPECT_LE(std::hypot(f.x(), f.z()), 0.5 * f.y() + 1e-9 * W);
  std::printf("single stance: adduction %.4f rad, right Fy = %.6f N (rel %.2e), left |F| = %g N, "
              "CoP (%.5f, %.5f) COM (%.5f, %.5f) m, lifted foot %.3f m up\n",
              a1, g.feet[r].force_G_N.y(), g.feet[r].force_G_N.y() / W - 1,
              g.feet[l].force_G_N.norm(), g.feet[r].cop_G_m.x(), g.feet[r].cop_G_m.z(),
              s.com_G_m.x(), s.com_G_m.z(), lowest(contact, s.frame, l));
}

// The whole body accelerating as one rigid body (pelvis translation only, a = (-0.5, 1, 0)
// m/s^2): the floor supplies m (a - g), the horizontal part by friction inside the cone.
TEST(GroundContact, AcceleratingBodyIsPushedByTheFloorWithFriction) {
  const SomatoSystem& sys = human53();
  const GroundContact contact(sys);
  const Eigen::VectorXd q = doubleStance(contact);
  Eigen::VectorXd udot = Eigen::VectorXd::Zero(sys.ndof());
  const Link& pelvis = sys.topology().links[sys.topology().findLink("pelvis")];
  udot[pelvis.dof_offset + 3] = -0.5;
  udot[pelvis.dof_offset + 4] = 1.0;
  const Statics s = solveStatics(contact, q, udot);
  const double W = contact.bodyWeight_N(), m = W / 9.80665;
  const Vec3 expected(-0.5 * m, m * (1.0 + 9.80665), 0);
  EXPECT_LT((s.grf.total.force_G_N - expected).norm(), 1e-6 * W)
      << s.grf.total.force_G_N.transpose() << " vs " << expected.transpose();
  EXPECT_LT(s.root_residual, 1e-6 * W);
  for (const Vec3& f : s.grf.point_force_G_N)
    EXPECT_LE(std::hypot(f.x(), f.z()), 0.5 * f.y() + 1e-9 * W);
  // Moment balance about the centre of mass: the CoP moves forward by h a_x / (g + a_y).
  std::printf("accelerating: F = (%.4f, %.4f, %.4f) N (expected (%.4f, %.4f, 0)), CoP x %.5f, "
              "COM x %.5f m\n",
              s.grf.total.force_G_N.x(), s.grf.total.force_G_N.y(), s.grf.total.force_G_N.z(),
              expected.x(), expected.y(), s.grf.total.cop_G_m.x(), s.com_G_m.x());
  const double h = s.com_G_m.y();
  EXPECT_NEAR(s.grf.total.cop_G_m.x(), s.com_G_m.x() + h * 0.5 / (9.80665 + 1.0), 1e-6);
}

// A treadmill: the feet stand on a belt moving at -1.13 m/s along X (the OpenSim walking
// trial's belt speed, docs/validation.md). The contact speed is relative to the belt.
TEST(GroundContact, TreadmillBeltSpeedIsTheFloorsVelocity) {
  const SomatoSystem& sys = human53();
  const Vec3 belt(-1.13, 0, 0);
  GroundContactOptions on_belt;
  on_belt.floor_velocity_G_m_per_s = belt;
  const GroundContact still_floor(sys), treadmill(sys, on_belt);
  const Eigen::VectorXd q = doubleStance(still_floor);
  Eigen::VectorXd u_rest = Eigen::VectorXd::Zero(sys.ndof()), u_belt = u_rest;
  u_belt[sys.topology().findDof("pelvis.vx")] = belt.x();  // the body carried by the belt
  SimTK::State state = sys.makeDefaultState();
  GroundContactFrame rest, carried_still, carried_belt, rest_belt;
  setState(sys, state, q, u_rest);
  still_floor.evaluate(state, rest);
  treadmill.evaluate(state, rest_belt);
  setState(sys, state, q, u_belt);
  still_floor.evaluate(state, carried_still);
  treadmill.evaluate(state, carried_belt);
  for (int c = 0; c < still_floor.pointCount(); ++c) {
    EXPECT_NEAR((carried_belt.v_GP_m_per_s[c] - belt).norm(), 0, 1e-12) << c;
    EXPECT_NEAR(carried_belt.speed_m_per_s[c], 0, 1e-12) << c;  // still on the belt
    EXPECT_EQ(carried_belt.point_strength[c], 1.0) << c;
    EXPECT_NEAR(carried_still.speed_m_per_s[c], 1.13, 1e-12) << c;  // sliding on a still floor
    EXPECT_EQ(carried_still.point_strength[c], 0.0) << c;
    EXPECT_NEAR(rest_belt.speed_m_per_s[c], 1.13, 1e-12) << c;  // the belt slides under it
    EXPECT_EQ(rest_belt.point_strength[c], 0.0) << c;
  }
  // The rows of the carried body on the belt are those of the body at rest on a still floor.
  EXPECT_LT((Eigen::MatrixXd(carried_belt.rows) - Eigen::MatrixXd(rest.rows)).norm(),
            1e-12 * Eigen::MatrixXd(rest.rows).norm());
  EXPECT_GT(rest.rows.norm(), 1.0);
}

TEST(GroundContact, BodyTenCentimetresUpGetsNoGroundForce) {
  const GroundContact contact(human53());
  Eigen::VectorXd q = doubleStance(contact);
  q[human53().topology().findCoordinate("pelvis.py")] += 0.10;
  const Statics s = solveStatics(contact, q);
  EXPECT_EQ(s.frame.rows.norm(), 0.0);
  EXPECT_EQ(s.grf.total.force_G_N, Vec3::Zero());
  EXPECT_FALSE(s.grf.total.loaded);
  EXPECT_NEAR(s.grf.total.cop_G_m.y(), 0, 1e-15);  // the points' centroid, on the floor
}

TEST(GroundContact, FloorHeightIsALowQuantileOfTheLowestPoints) {
  EXPECT_EQ(estimateFloorHeight({0.3, 0.1, 0.2}, 0), 0.1);
  EXPECT_EQ(estimateFloorHeight({0.3, 0.1, 0.2}, 1), 0.3);
  EXPECT_NEAR(estimateFloorHeight({0.3, 0.1, 0.2}, 0.25), 0.15, 1e-15);
  EXPECT_EQ(estimateFloorHeight({0.02}), 0.02);
  // 100 frames at 1.5 cm ... 2.49 cm and two tracking errors far below: the 5 % quantile.
  std::vector<double> h;
  for (int i = 0; i < 100; ++i) h.push_back(0.015 + 1e-4 * i);
  h.push_back(-0.2);
  h.push_back(-0.3);
  EXPECT_NEAR(estimateFloorHeight(h), 0.015 + 1e-4 * 3.05, 1e-12);
  EXPECT_THROW(estimateFloorHeight({}), std::invalid_argument);
  EXPECT_THROW(estimateFloorHeight({0.1}, 1.5), std::invalid_argument);
  EXPECT_THROW(estimateFloorHeight({0.1, std::nan("")}), std::invalid_argument);
}

TEST(GroundContact, ResolveChecksSizes) {
  const GroundContact contact(human53());
  GroundContactFrame frame;
  GroundReaction g;
  EXPECT_THROW(contact.resolve(frame, Eigen::VectorXd::Zero(32), g), std::invalid_argument);
  SimTK::State state = human53().makeDefaultState();
  contact.evaluate(state, frame);
  EXPECT_THROW(contact.resolve(frame, Eigen::VectorXd::Zero(3), g), std::invalid_argument);
  EXPECT_THROW(contact.evaluate(frame.pose, Eigen::VectorXd::Zero(3), frame),
               std::invalid_argument);
}

}  // namespace ground_contact_test
}  // namespace somato
