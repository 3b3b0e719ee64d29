// Tests of plugin/inverse_dynamics.cpp: forward-simulate with known generalized forces, then
// recover them by inverse dynamics; external loads against Simbody's Jacobians.
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/filter.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>

#include <gtest/gtest.h>

#include "random_model.h"
#include "test_support.h"

#include <cmath>
#include <random>

namespace somato {
namespace inverse_dynamics_test {

// Known generalized forces tau_d(t) = a_d sin(w_d t + phi_d), applied as mobility forces.
struct KnownForces {
  Eigen::VectorXd a, w, phi;
  Eigen::VectorXd at(double t) const {
    Eigen::VectorXd tau(a.size());
    for (int d = 0; d < a.size(); ++d) tau[d] = a[d] * std::sin(w[d] * t + phi[d]);
    return tau;
  }
};

class KnownForceImpl : public SimTK::Force::Custom::Implementation {
 public:
  explicit KnownForceImpl(const KnownForces* f) : f_(f) {}
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>&,
                 SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector& mobility) const override {
    const Eigen::VectorXd tau = f_->at(s.getTime());
    for (int d = 0; d < tau.size(); ++d) mobility[d] += tau[d];
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  const KnownForces* f_;
};

Model smallModel() {
  test::RandomModelSpec spec;
  spec.bodies = 5;
  spec.virtual_links = 0;
  spec.wires = 3;
  spec.cartilages = 0;
  spec.joint_types = {JointType::Free, JointType::Ball, JointType::Pin, JointType::Ball,
                      JointType::Pin};
  spec.chain_bias = 0.7;
  return test::makeRandomModel(spec, 11);
}

struct Sample {
  double t;
  Eigen::VectorXd q, u, udot;
};

// Simulates `duration_s`, sampling every `dt_s`, with the known forces applied.
std::vector<Sample> simulate(SomatoSystem& sys, const KnownForces& forces, double duration_s,
                             double dt_s) {
  SimTK::Force::Custom(sys.updForces(), new KnownForceImpl(&forces));
  sys.updSystem().realizeTopology();
  SimTK::State s = sys.system().getDefaultState();
  sys.setCoordinates(s, defaultCoordinates(sys.model(), sys.topology()));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-0.5, 0.5);
  Eigen::VectorXd u0(sys.ndof());
  for (int d = 0; d < sys.ndof(); ++d) u0[d] = U(rng);
  sys.setSpeeds(s, u0);
  SimTK::RungeKuttaMersonIntegrator integ(sys.system());
  integ.setAccuracy(1e-12);
  SimTK::TimeStepper ts(sys.system(), integ);
  ts.initialize(s);
  std::vector<Sample> out;
  const int n = static_cast<int>(std::round(duration_s / dt_s));
  for (int k = 0; k <= n; ++k) {
    if (k > 0) ts.stepTo(k * dt_s);
    SimTK::State st = integ.getState();
    sys.system().realize(st, SimTK::Stage::Acceleration);
    Sample smp;
    smp.t = st.getTime();
    smp.q = sys.getCoordinates(st);
    smp.u = sys.getSpeeds(st);
    smp.udot.resize(sys.ndof());
    for (int d = 0; d < sys.ndof(); ++d) smp.udot[d] = st.getUDot()[d];
    out.push_back(smp);
  }
  return out;
}

KnownForces randomForces(int ndof) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> U(0, 1);
  KnownForces f;
  f.a.resize(ndof);
  f.w.resize(ndof);
  f.phi.resize(ndof);
  for (int d = 0; d < ndof; ++d) {
    f.a[d] = 0.05 + 0.2 * U(rng);  // small enough to keep the light random bodies slow
    f.w[d] = 2 * M_PI * (0.3 + 0.7 * U(rng));
    f.phi[d] = 2 * M_PI * U(rng);
  }
  return f;
}

TEST(InverseDynamics, RecoversKnownForcesFromExactStates) {
  SomatoSystem sys(smallModel());
  const KnownForces forces = randomForces(sys.ndof());
  const std::vector<Sample> samples = simulate(sys, forces, 1.0, 0.01);
  InverseDynamics id(sys);
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd tau;
  double worst = 0;
  for (const Sample& smp : samples) {
    sys.setCoordinates(s, smp.q);
    sys.setSpeeds(s, smp.u);
    sys.system().realize(s, SimTK::Stage::Velocity);
    id.compute(s, smp.udot, {}, tau);
    const Eigen::VectorXd known = forces.at(smp.t);
    worst =
        std::max(worst, (tau - known).lpNorm<Eigen::Infinity>() / known.lpNorm<Eigen::Infinity>());
  }
  std::cout << "[ measured ] exact states: max relative error " << worst << "\n";
  EXPECT_LT(worst, 1e-6);
}

TEST(InverseDynamics, RecoversKnownForcesFromSampledCoordinates) {
  SomatoSystem sys(smallModel());
  const KnownForces forces = randomForces(sys.ndof());
  const double dt = 0.002;
  const std::vector<Sample> samples = simulate(sys, forces, 1.2, dt);
  const int n = static_cast<int>(samples.size());
  Eigen::VectorXd time(n);
  Eigen::MatrixXd q(n, sys.topology().ncoord);
  for (int k = 0; k < n; ++k) {
    time[k] = samples[k].t;
    q.row(k) = samples[k].q.transpose();
  }
  MotionFilterOptions opt;
  opt.cutoff_Hz = 0;  // smooth data: differentiation only
  const FilteredMotion fm = filterMotion(sys.topology(), time, q, opt);
  InverseDynamics id(sys);
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd tau;
  double worst = 0, worst_u = 0;
  for (int k = 2; k < n - 2; ++k) {
    sys.setCoordinates(s, fm.coordinates.row(k).transpose());
    sys.setSpeeds(s, fm.speeds.row(k).transpose());
    sys.system().realize(s, SimTK::Stage::Velocity);
    id.compute(s, fm.accelerations.row(k).transpose(), {}, tau);
    const Eigen::VectorXd known = forces.at(time[k]);
    worst =
        std::max(worst, (tau - known).lpNorm<Eigen::Infinity>() / known.lpNorm<Eigen::Infinity>());
    worst_u =
        std::max(worst_u, (fm.speeds.row(k).transpose() - samples[k].u).lpNorm<Eigen::Infinity>() /
                              samples[k].u.lpNorm<Eigen::Infinity>());
  }
  std::cout << "[ measured ] sampled q at " << 1 / dt << " Hz: max relative error of u " << worst_u
            << ", of tau " << worst << "\n";
  // Measured: 8.9e-9 and 4.1e-6 (5-point stencils, truncation h^4).
  EXPECT_LT(worst_u, 1e-7);
  EXPECT_LT(worst, 2e-5);
}

TEST(InverseDynamics, ExternalLoadEqualsJacobianTransposeOfTheLoad) {
  SomatoSystem sys(smallModel());
  InverseDynamics id(sys);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd q = defaultCoordinates(sys.model(), sys.topology());
  for (int i = 0; i < q.size(); ++i) q[i] += 0.3 * U(rng);
  Eigen::VectorXd u(sys.ndof()), udot(sys.ndof());
  for (int d = 0; d < sys.ndof(); ++d) {
    u[d] = U(rng);
    udot[d] = U(rng);
  }
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, q);
  sys.setSpeeds(s, u);
  sys.system().realize(s, SimTK::Stage::Velocity);
  Eigen::VectorXd tau0, tau1;
  id.compute(s, udot, {}, tau0);
  const int link = id.loadLink(sys.model().bodies[3].name);
  ExternalLoad load;
  load.link = link;
  load.force_G_N = Vec3(10, -40, 25);
  load.moment_G_Nm = Vec3(1.5, -0.5, 2);
  load.point_G_m = Vec3(0.1, 0.9, -0.2);
  id.compute(s, udot, {load}, tau1);
  // Independent accounting: Simbody's station and frame Jacobians.
  const SimTK::MobilizedBody& mb = sys.mobilizedBody(link);
  const SimTK::Vec3 p_G(0.1, 0.9, -0.2);
  const SimTK::Vec3 station_B = mb.findStationAtGroundPoint(s, p_G);
  SimTK::Matrix JS, JF;
  sys.matter().calcStationJacobian(s, mb.getMobilizedBodyIndex(), station_B, JS);
  sys.matter().calcFrameJacobian(s, mb.getMobilizedBodyIndex(), SimTK::Vec3(0), JF);
  Eigen::VectorXd expected(sys.ndof());
  for (int d = 0; d < sys.ndof(); ++d) {
    double v = 0;
    for (int i = 0; i < 3; ++i) v += JS(i, d) * load.force_G_N[i] + JF(i, d) * load.moment_G_Nm[i];
    expected[d] = v;
  }
  // The load helps: the required generalized forces drop by J^T F.
  EXPECT_LT((tau0 - tau1 - expected).lpNorm<Eigen::Infinity>(),
            1e-10 * expected.lpNorm<Eigen::Infinity>());
  EXPECT_GT(expected.lpNorm<Eigen::Infinity>(), 1.0);
  EXPECT_THROW(id.loadLink("nobody"), std::invalid_argument);
  EXPECT_THROW(id.loadLink("ground"), std::invalid_argument);
  Eigen::VectorXd short_udot(2);
  EXPECT_THROW(id.compute(s, short_udot, {}, tau1), std::invalid_argument);
}

TEST(InverseDynamics, VirtualLinkRowsAreZeroAndMassRequiredZero) {
  SomatoSystem sys(loadModel(test::modelPath("arm_biceps.xml")));
  InverseDynamics id(sys);
  EXPECT_THROW(id.loadLink("vl_biceps_junction"), std::invalid_argument);
  SimTK::State s = sys.makeDefaultState();
  Eigen::VectorXd u = Eigen::VectorXd::Constant(sys.ndof(), 0.7),
                  udot = Eigen::VectorXd::Constant(sys.ndof(), -2.0);
  sys.setSpeeds(s, u);
  sys.system().realize(s, SimTK::Stage::Velocity);
  Eigen::VectorXd tau;
  id.compute(s, udot, {}, tau);
  EXPECT_LT(id.virtualLinkRowMaxAbs(), 1e-12);
  const Topology& topo = sys.topology();
  double skeletal = 0;
  for (int d = 0; d < topo.ndof; ++d) {
    if (topo.links[topo.dof_link[d]].is_virtual)
      EXPECT_EQ(tau[d], 0.0);
    else
      skeletal = std::max(skeletal, std::abs(tau[d]));
  }
  EXPECT_GT(skeletal, 0.1);  // gravity and inertia load the arm
  SystemOptions heavy;
  heavy.virtual_link_mass_kg = 0.01;
  SomatoSystem sys2(loadModel(test::modelPath("arm_biceps.xml")), heavy);
  EXPECT_THROW(InverseDynamics{sys2}, std::invalid_argument);
}

}  // namespace inverse_dynamics_test
}  // namespace somato
