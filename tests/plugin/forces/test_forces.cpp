// Force elements (plugin/forces/forces.h): virtual work (the element's generalized forces equal
// -J^T T and Simbody's own point-force accounting), the spring laws, the potential
// energy's derivative against finite differences, and the stiffness/damping linearisation
// (J^T diag(k) J with the foundation's J; damping against finite differences).
#include <somato/core/model/model_xml.h>
#include <somato/plugin/forces/forces.h>

#include <cmath>
#include <random>

#include "random_model.h"
#include "test_support.h"

namespace somato {
namespace forces_test {

struct Rig {
  explicit Rig(Model m, ForceElementOptions opt = {}) : sys(std::move(m)) {
    SimTK::State s0 = sys.makeDefaultState();
    StateWireKinematics kin0(sys);
    kin0.computeLengths(s0);
    params = resolveForceParameters(sys.model(), kin0.data().length_m);
    forces = std::make_unique<WireForceElement>(sys, params, opt);
    sys.updSystem().realizeTopology();
    kin = std::make_unique<StateWireKinematics>(sys);
  }
  SomatoSystem sys;
  std::vector<PathForceParameters> params;
  std::unique_ptr<WireForceElement> forces;
  std::unique_ptr<StateWireKinematics> kin;
};

/// Random pose (rotations up to 0.5 rad off the default) and speeds.
SimTK::State randomState(const SomatoSystem& sys, std::mt19937& rng) {
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd c = defaultCoordinates(sys.model(), sys.topology());
  std::normal_distribution<double> n(0, 0.3);
  for (int i = 0; i < c.size(); ++i) c[i] += n(rng) * 0.5;
  sys.setCoordinates(s, c);
  Eigen::VectorXd u(sys.ndof());
  for (int i = 0; i < u.size(); ++i) u[i] = n(rng);
  sys.setSpeeds(s, u);
  sys.system().realize(s, SimTK::Stage::Velocity);
  return s;
}

void checkVirtualWork(Model model, const std::string& label) {
  Rig rig(std::move(model));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0, 200);
  double worst_j = 0, worst_simbody = 0;
  for (int trial = 0; trial < 10; ++trial) {
    SimTK::State s = randomState(rig.sys, rng);
    for (int i = 0; i < rig.forces->size(); ++i)
      if (rig.params[i].is_muscle) rig.forces->setActiveTension(s, i, uni(rng));
    rig.sys.system().realize(s, SimTK::Stage::Velocity);
    Eigen::VectorXd l, ldot, tp, t;
    rig.forces->evaluate(s, l, ldot, tp, t);
    const Eigen::VectorXd tau = rig.forces->generalizedForces(s);
    rig.kin->compute(s);
    const Eigen::VectorXd tau_j = -(Eigen::MatrixXd(rig.kin->data().J).transpose() * t);
    const Eigen::VectorXd tau_simbody = rig.kin->generalizedForcesFromTensions(s, t);
    const double scale = 1 + tau_simbody.cwiseAbs().maxCoeff();
    worst_j = std::max(worst_j, (tau - tau_j).cwiseAbs().maxCoeff() / scale);
    worst_simbody = std::max(worst_simbody, (tau - tau_simbody).cwiseAbs().maxCoeff() / scale);
    EXPECT_GT(t.cwiseAbs().maxCoeff(), 1.0) << label << ": the check needs nonzero tensions";
    // What Simbody integrates: the body and mobility forces it collected at Stage::Dynamics,
    // with the element on minus with it off (gravity cancels), through Simbody's J^T.
    auto collected = [&](bool disabled) {
      SimTK::State c = s;
      rig.forces->setDisabled(c, disabled);
      rig.sys.system().realize(c, SimTK::Stage::Dynamics);
      SimTK::Vector f;
      rig.sys.matter().multiplyBySystemJacobianTranspose(
          c, rig.sys.system().getRigidBodyForces(c, SimTK::Stage::Dynamics), f);
      f += rig.sys.system().getMobilityForces(c, SimTK::Stage::Dynamics);
      return f;
    };
    const SimTK::Vector on = collected(false), off = collected(true);
    for (int i = 0; i < tau.size(); ++i) EXPECT_NEAR(on[i] - off[i], tau[i], 1e-9 * scale) << label;
  }
  EXPECT_LT(worst_j, 1e-12) << label;
  EXPECT_LT(worst_simbody, 1e-10) << label;
}

TEST(Forces, VirtualWorkArmBiceps) {
  checkVirtualWork(loadModel(test::modelPath("arm_biceps.xml")), "arm_biceps");
}
TEST(Forces, VirtualWorkLegCartilage) {
  checkVirtualWork(loadModel(test::modelPath("leg_cartilage.xml")), "leg_cartilage");
}
TEST(Forces, VirtualWorkRandomModels) {
  for (unsigned seed = 1; seed <= 4; ++seed)
    checkVirtualWork(test::makeRandomModel(test::RandomModelSpec{}, seed),
                     "random " + std::to_string(seed));
}

TEST(Forces, SpringLawsTensionOnlyBeyondSlack) {
  PathForceParameters w;
  w.stiffness_N_per_m = 1000;
  w.damping_Ns_per_m = 10;
  w.slack_length_m = 0.2;
  EXPECT_EQ(passiveTension(w, 0.19, 1.0), 0.0);  // slack, lengthening: no force
  EXPECT_EQ(passiveTension(w, 0.2, 5.0), 0.0);   // exactly at slack
  EXPECT_NEAR(passiveTension(w, 0.21, 0.0), 10.0, 1e-12);
  EXPECT_NEAR(passiveTension(w, 0.21, 0.5), 15.0, 1e-12);
  EXPECT_EQ(passiveTension(w, 0.21, -2.0), 0.0);  // damper cannot push
  EXPECT_EQ(elasticEnergy(w, 0.15), 0.0);
  PathForceParameters c = w;
  c.kind = PathKind::FreeSign;
  EXPECT_NEAR(passiveTension(c, 0.19, 0.0), -10.0, 1e-12);  // compressed cartilage pushes
  EXPECT_NEAR(passiveTension(c, 0.21, -0.5), 5.0, 1e-12);
  EXPECT_NEAR(elasticEnergy(c, 0.19), 0.05, 1e-15);
  // dE/dl == spring force (finite differences) on both sides of the slack length.
  for (const PathForceParameters& p : {w, c}) {
    PathForceParameters k = p;
    k.damping_Ns_per_m = 0;
    for (double l : {0.15, 0.199, 0.201, 0.3}) {
      const double h = 1e-7;
      const double fd = (elasticEnergy(k, l + h) - elasticEnergy(k, l - h)) / (2 * h);
      EXPECT_NEAR(fd, passiveTension(k, l, 0), 1e-6 * (1 + std::abs(fd))) << l;
    }
  }
}

// The system's elastic energy as a function of the generalized coordinates: its derivative
// along each generalized speed direction is -tau (dampers off, speeds zero).
void checkEnergyGradient(Model model, const std::string& label) {
  ForceElementOptions opt;
  opt.dampers = false;
  Rig rig(std::move(model), opt);
  const Topology& topo = rig.sys.topology();
  std::mt19937 rng(3);
  SimTK::State s = randomState(rig.sys, rng);
  const Eigen::VectorXd c0 = rig.sys.getCoordinates(s);
  rig.sys.setSpeeds(s, Eigen::VectorXd::Zero(rig.sys.ndof()));
  rig.sys.system().realize(s, SimTK::Stage::Velocity);
  const Eigen::VectorXd tau = rig.forces->generalizedForces(s);
  EXPECT_GT(tau.cwiseAbs().maxCoeff(), 1e-3) << label;
  auto energyAt = [&](int dof, double eps) {
    Eigen::VectorXd c = c0;
    const Link& L = topo.links[topo.dof_link[dof]];
    const int a = dof - L.dof_offset;
    if (L.type == JointType::Pin) {
      c[L.coord_offset] += eps;
    } else if (a < 3) {  // w_FM in F: R_FM <- exp(eps [e_a]) R_FM
      const Vec3 r = c.segment<3>(L.coord_offset);
      c.segment<3>(L.coord_offset) =
          vectorFromRotation(rotationFromVector(eps * Vec3::Unit(a)) * rotationFromVector(r));
    } else {  // translation of M's origin in F
      c[L.coord_offset + a] += eps;
    }
    SimTK::State t = s;
    rig.sys.setCoordinates(t, c);
    rig.sys.system().realize(t, SimTK::Stage::Position);
    return rig.forces->potentialEnergy(t);
  };
  for (int d = 0; d < rig.sys.ndof(); ++d) {
    const double h = 1e-6;
    const double fd = (energyAt(d, h) - energyAt(d, -h)) / (2 * h);
    EXPECT_NEAR(fd, -tau[d], 1e-5 * (1 + tau.cwiseAbs().maxCoeff()))
        << label << " dof " << topo.dof_names[d];
  }
}

// The optional toe region (ForceElementOptions::toe_stretch_m): T = min(1, s/delta)(k s +
// c ldot) is continuous at slack, equals the linear law beyond delta, and its energy's
// derivative is the spring tension (central differences, inside and beyond the toe).
TEST(Forces, ToeRegionIsContinuousAndConservative) {
  PathForceParameters w;
  w.stiffness_N_per_m = 1000;
  w.damping_Ns_per_m = 10;
  w.slack_length_m = 0.2;
  w.toe_stretch_m = 1e-3;
  EXPECT_EQ(passiveTension(w, 0.2, 5.0), 0.0);
  EXPECT_NEAR(passiveTension(w, 0.2 + 1e-9, 5.0), 1e-6 * (1000 * 1e-9 + 10 * 5.0),
              1e-12);  // no jump (a jump would be c ldot = 50 N)
  EXPECT_NEAR(passiveTension(w, 0.2005, 2.0), 0.5 * (1000 * 0.0005 + 10 * 2.0), 1e-12);
  EXPECT_NEAR(passiveTension(w, 0.21, 0.5), 15.0, 1e-12);  // beyond the toe: the linear law
  EXPECT_NEAR(dampingCoefficient(w, 0.2005), 5.0, 1e-12);
  EXPECT_NEAR(dampingCoefficient(w, 0.25), 10.0, 1e-15);
  EXPECT_EQ(dampingCoefficient(w, 0.19), 0.0);
  EXPECT_EQ(elasticEnergy(w, 0.19), 0.0);
  for (double l : {0.2002, 0.2009, 0.2011, 0.25}) {
    const double h = 1e-8;
    const double fd = (elasticEnergy(w, l + h) - elasticEnergy(w, l - h)) / (2 * h);
    EXPECT_NEAR(fd, springTension(w, l), 1e-6 * (1 + std::abs(fd))) << l;
    EXPECT_NEAR(springTension(w, l), passiveTension(w, l, 0), 1e-12) << l;
  }
  PathForceParameters c = w;  // cartilages ignore the toe region
  c.kind = PathKind::FreeSign;
  EXPECT_NEAR(passiveTension(c, 0.19, 0.0), -10.0, 1e-12);
}

TEST(Forces, PotentialEnergyGradientIsMinusForce) {
  checkEnergyGradient(loadModel(test::modelPath("arm_biceps.xml")), "arm_biceps");
  checkEnergyGradient(loadModel(test::modelPath("leg_cartilage.xml")), "leg_cartilage");
  checkEnergyGradient(test::makeRandomModel(test::RandomModelSpec{}, 11), "random");
}

/// tensionLinearization: K and C equal J^T diag(k) J and J^T diag(c) J with the foundation's
/// J (StateWireKinematics) and the slopes of the engaged force laws, and C is minus the derivative
/// of the generalized forces by u (central differences; tau is linear in u at a fixed pose).
void checkLinearization(Model model, const std::string& label) {
  Rig rig(std::move(model));
  std::mt19937 rng(5);
  int engaged_total = 0;
  for (int trial = 0; trial < 4; ++trial) {
    SimTK::State s = randomState(rig.sys, rng);
    Eigen::MatrixXd K, C;
    rig.forces->tensionLinearization(s, K, C);
    Eigen::VectorXd l, ldot, tp, t;
    rig.forces->evaluate(s, l, ldot, tp, t);
    rig.kin->compute(s);
    const Eigen::MatrixXd J(rig.kin->data().J);
    // The element's own parameters: the default 1 mm toe region included (in it the spring's
    // slope is 2 k s / delta and the damping c s / delta).
    const std::vector<PathForceParameters>& P = rig.forces->parameters();
    Eigen::VectorXd k = Eigen::VectorXd::Zero(t.size()), c = k;
    for (int i = 0; i < t.size(); ++i)
      if (P[i].freeSign() || tp[i] > 0) {
        const double st = l[i] - P[i].slack_length_m;
        const bool toe = !P[i].freeSign() && P[i].toe_stretch_m > 0 && st < P[i].toe_stretch_m;
        k[i] = P[i].stiffness_N_per_m * (toe ? 2 * st / P[i].toe_stretch_m : 1.0);
        c[i] = P[i].damping_Ns_per_m * (toe ? st / P[i].toe_stretch_m : 1.0);
        ++engaged_total;
      }
    const Eigen::MatrixXd K_ref = J.transpose() * k.asDiagonal() * J;
    const Eigen::MatrixXd C_ref = J.transpose() * c.asDiagonal() * J;
    ASSERT_EQ(K.rows(), K_ref.rows()) << label;
    EXPECT_LT((K - K_ref).cwiseAbs().maxCoeff(), 1e-10 * (1 + K_ref.cwiseAbs().maxCoeff()))
        << label;
    EXPECT_LT((C - C_ref).cwiseAbs().maxCoeff(), 1e-10 * (1 + C_ref.cwiseAbs().maxCoeff()))
        << label;
    // -d tau / du by central differences.
    const double du = 1e-6;
    double worst = 0;
    for (int d = 0; d < rig.sys.ndof(); ++d) {
      SimTK::State sp = s, sm = s;
      sp.updU()[d] += du;
      sm.updU()[d] -= du;
      rig.sys.system().realize(sp, SimTK::Stage::Velocity);
      rig.sys.system().realize(sm, SimTK::Stage::Velocity);
      const Eigen::VectorXd col =
          -(rig.forces->generalizedForces(sp) - rig.forces->generalizedForces(sm)) / (2 * du);
      worst = std::max(worst, (col - C.col(d)).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-5 * (1 + C.cwiseAbs().maxCoeff())) << label;
  }
  EXPECT_GT(engaged_total, 0) << label << ": no engaged path, nothing checked";
}

TEST(Forces, TensionLinearizationIsJTransposeDiagJ) {
  checkLinearization(loadModel(test::modelPath("arm_biceps.xml")), "arm_biceps");
  checkLinearization(loadModel(test::modelPath("leg_cartilage.xml")), "leg_cartilage");
  for (unsigned seed = 1; seed <= 3; ++seed)
    checkLinearization(test::makeRandomModel(test::RandomModelSpec{}, seed),
                       "random " + std::to_string(seed));
}

TEST(Forces, ParameterDefaults) {
  Model m = loadModel(test::modelPath("arm_biceps.xml"));
  m.wires[0].stiffness_N_per_m = 1234.0;
  m.tendon_defaults = {};
  const Eigen::VectorXd l = Eigen::VectorXd::Constant(m.wires.size() + m.cartilages.size(), 0.25);
  const auto p = resolveForceParameters(m, l);
  EXPECT_EQ(p[0].stiffness_N_per_m, 1234.0);  // the wire's own value
  EXPECT_EQ(p[1].stiffness_N_per_m, 2000.0);  // <defaults kind="muscle">
  EXPECT_EQ(p[1].damping_Ns_per_m, 20.0);
  EXPECT_EQ(p[1].slack_length_m, 0.25);  // empty: default-pose length
  // biceps_tendon: no model default now; coupled muscle biceps_long_head, F0 = 624.3 N.
  EXPECT_NEAR(p[2].stiffness_N_per_m, 624.3 / (ForceDefaults::kTendonStrainAtF0 * 0.25), 1e-9);
  EXPECT_NEAR(p[2].damping_Ns_per_m, p[2].stiffness_N_per_m * ForceDefaults::kDampingTimeConstant_s,
              1e-9);
  EXPECT_THROW(resolveForceParameters(m, Eigen::VectorXd::Zero(2)), std::invalid_argument);
}

TEST(Forces, BadActiveTension) {
  Rig rig(loadModel(test::modelPath("arm_biceps.xml")));
  SimTK::State s = rig.sys.makeDefaultState();
  try {
    rig.forces->setActiveTension(s, 0, std::nan(""));
    FAIL() << "NaN accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("biceps_long_head"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("time 0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(rig.forces->setActiveTension(s, 0, -1.0), InputError);
  EXPECT_THROW(rig.forces->setActiveTension(s, 2, 10.0), std::invalid_argument);  // a tendon
  rig.forces->setActiveTension(s, 0, 10.0);
  EXPECT_EQ(rig.forces->activeTensions(s)[0], 10.0);
}

// A non-finite speed in an evaluation throws and leaves a NumericalFailure naming the path in
// that State (another State keeps Ok).
TEST(Forces, ProblemIsKeptInTheState) {
  Rig rig(loadModel(test::modelPath("arm_biceps.xml")));
  SimTK::State good = rig.sys.makeDefaultState(), bad = good;
  bad.updU() = std::nan("");
  rig.sys.system().realize(good, SimTK::Stage::Velocity);
  rig.sys.system().realize(bad, SimTK::Stage::Velocity);
  Eigen::VectorXd l, ld, p, t;
  EXPECT_THROW(rig.forces->evaluate(bad, l, ld, p, t), std::runtime_error);
  const Status& st = rig.forces->problem(bad);
  EXPECT_EQ(st.code, StatusCode::NumericalFailure);
  EXPECT_NE(st.message.find("non-finite"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("wire '"), std::string::npos) << st.message;
  rig.forces->evaluate(good, l, ld, p, t);
  EXPECT_TRUE(rig.forces->problem(good).ok());
}

}  // namespace forces_test
}  // namespace somato
