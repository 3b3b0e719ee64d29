// Tests of plugin/analysis/outputs.h: musculotendon lengths against their wires and finite
// differences, fibres with rigid and elastic tendons, strain / failure / pressure on known
// numbers, joint reactions by hand and against Simbody's mobilizer reactions, bone-section
// stresses against beam theory, the default long-bone sections of human53.
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/plugin/analysis/outputs.h>
#include <somato/plugin/system/convert.h>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "test_support.h"

#include <cmath>
#include <thread>

namespace somato {
namespace outputs_test {

/// One body on a pin about Z at (0, 1, 0); a muscle from ground over the body, a ligament, two
/// cartilages.
const char* kPinModel = R"(<somato_model version="1" name="pin_test" gravity="0 -9.81 0">
  <body name="arm" mass="2" com="0.3 0 0" inertia="0.01 0 0  0 0.04 0  0 0 0.05"/>
  <joint name="hinge" type="pin" parent="ground" child="arm" axis="0 0 1">
    <parent_frame pos="0 1 0"/>
  </joint>
  <wire name="flexor" kind="muscle" max_isometric_force="500" optimal_fiber_length="0.1"
        tendon_slack_length="0.15" pennation_angle="0.3">
    <point body="ground" pos="0 1.3 0"/>
    <point body="arm" pos="0.25 0 0"/>
  </wire>
  <wire name="lig" kind="ligament" slack_length="0.2" failure_load="800">
    <point body="ground" pos="0 0.8 0.02"/>
    <point body="arm" pos="0.1 0 0.02"/>
  </wire>
  <cartilage name="pad" stiffness="1e5" contact_area="4e-4" rest_length="0.01">
    <point body="ground" pos="0 0.99 0.03"/>
    <point body="arm" pos="0 0 0.03"/>
  </cartilage>
  <cartilage name="pad2" stiffness="1e5" contact_area="1e-4" rest_length="0.01">
    <point body="ground" pos="0 0.99 -0.03"/>
    <point body="arm" pos="0 0 -0.03"/>
  </cartilage>
</somato_model>)";

/// Two bodies: a pin (ground-upper), a ball (upper-lower); one muscle from ground to lower
/// over a via point on upper.
const char* kChainModel = R"(<somato_model version="1" name="chain_test" gravity="0 -9.81 0">
  <body name="upper" mass="2" com="0.15 -0.02 0" inertia="0.01 0 0  0 0.02 0  0 0 0.03"/>
  <body name="lower" mass="1.5" com="0.12 0.01 0.01"
        inertia="0.008 0.001 0  0.001 0.01 0  0 0 0.012"/>
  <joint name="hinge" type="pin" parent="ground" child="upper" axis="0 0.2 1">
    <parent_frame pos="0 1 0"/>
  </joint>
  <joint name="ball" type="ball" parent="upper" child="lower">
    <parent_frame pos="0.3 0 0"/>
    <child_frame pos="-0.01 0 0"/>
  </joint>
  <wire name="m1" kind="muscle" max_isometric_force="500">
    <point body="ground" pos="0 1.2 0.05"/>
    <point body="upper" pos="0.2 0.03 0"/>
    <point body="lower" pos="0.1 0.02 0"/>
  </wire>
</somato_model>)";

/// A rod welded to ground at (0, 1, 0), along -Y; no gravity; a ligament to a point below the
/// section and one above it, and one to each of two virtual links on the rod, below and above.
const char* kRodModel = R"(<somato_model version="1" name="rod_test" gravity="0 0 0">
  <body name="rod" mass="1" com="0 -0.2 0" inertia="0.01 0 0  0 0.001 0  0 0 0.01"/>
  <joint name="fix" type="weld" parent="ground" child="rod">
    <parent_frame pos="0 1 0"/>
  </joint>
  <wire name="below" kind="ligament">
    <point body="ground" pos="0.3 0.7 0"/>
    <point body="rod" pos="0.01 -0.3 0"/>
  </wire>
  <wire name="above" kind="ligament">
    <point body="ground" pos="0.3 0.9 0"/>
    <point body="rod" pos="0.01 -0.1 0"/>
  </wire>
  <virtual_link name="vl_low" parent="rod" pos="0.02 -0.3 0"/>
  <virtual_link name="vl_high" parent="rod" pos="0.02 -0.1 0"/>
  <wire name="to_low" kind="ligament">
    <point body="ground" pos="0.3 0.75 0.05"/>
    <point body="vl_low" pos="0 0 0"/>
  </wire>
  <wire name="to_high" kind="ligament">
    <point body="ground" pos="0.3 0.95 0.05"/>
    <point body="vl_high" pos="0 0 0"/>
  </wire>
</somato_model>)";

/// A state at coordinates q and speeds u, realized to Velocity, and its wire kinematics.
struct Frame {
  Frame(const SomatoSystem& sys, const Eigen::VectorXd& q, const Eigen::VectorXd& u)
      : state(sys.makeDefaultState()), kin(sys) {
    sys.setCoordinates(state, q);
    sys.setSpeeds(state, u);
    sys.system().realize(state, SimTK::Stage::Velocity);
    kin.compute(state);
  }
  SimTK::State state;
  StateWireKinematics kin;
};

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(v.size()));
  int i = 0;
  for (double d : v) x[i++] = d;
  return x;
}

Mat3 rotZ(double a) {
  Mat3 R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return R;
}

/// Thelen 2003's tendon force-strain curve (forward), eps_0 = 0.04.
double thelenForce(double eps) {
  const double e0 = 0.04, etoe = 0.609 * e0, ktoe = 3, ftoe = 0.33, klin = 1.712 / e0;
  if (eps <= 0) return 0;
  if (eps <= etoe) return ftoe / (std::exp(ktoe) - 1) * (std::exp(ktoe * eps / etoe) - 1);
  return klin * (eps - etoe) + ftoe;
}

Model pinModel() { return parseModel(kPinModel, "pin_test"); }

TEST(Outputs, ThelenTendonStrainInvertsTheCurve) {
  for (double f : {0.0, 0.05, 0.2, 0.33, 0.5, 1.0, 1.5})
    EXPECT_NEAR(thelenForce(thelenTendonStrain(f)), f, 1e-12) << f;
  EXPECT_NEAR(thelenTendonStrain(0.33), 0.609 * 0.04, 1e-15);
  EXPECT_NEAR(thelenTendonStrain(1.0), 0.04, 2e-5);  // strain at F_max
  EXPECT_EQ(thelenTendonStrain(-3), 0.0);
}

TEST(Outputs, HollowEllipseMatchesTheTubeFormulas) {
  const double R = 0.014, t = 0.005, r = R - t, pi = 3.14159265358979323846;
  const SectionProperties p = hollowEllipse(R, R, t);
  EXPECT_NEAR(p.area_m2, pi * (R * R - r * r), 1e-15);
  EXPECT_NEAR(p.I1_m4, pi / 4 * (std::pow(R, 4) - std::pow(r, 4)), 1e-18);
  EXPECT_NEAR(p.I2_m4, p.I1_m4, 1e-20);
  // circle: bending |M| R / I; torsion (Bredt) within the thin-wall error of T R / J
  const Vec3 F(30, -40, 800), M(3, -4, 6);
  const SectionStress s = sectionStress(p, F, M);
  EXPECT_NEAR(s.axial_Pa, 800 / p.area_m2, 1e-6);
  EXPECT_NEAR(s.bending_Pa, 5 * R / p.I1_m4, 1e-3);
  EXPECT_NEAR(s.shear_Pa, 2 * 50 / p.area_m2, 1e-6);
  const double exact_torsion = 6 * R / (2 * p.I1_m4);
  EXPECT_NEAR(s.torsion_Pa, exact_torsion, 0.25 * exact_torsion);
  EXPECT_NEAR(s.von_mises_Pa,
              std::sqrt(std::pow(s.axial_Pa + s.bending_Pa, 2) +
                        3 * std::pow(s.shear_Pa + s.torsion_Pa, 2)),
              1e-3);
  // ellipse: the peak bending stress is the largest |M1 y / I1 - M2 x / I2| on the boundary
  const SectionProperties e = hollowEllipse(0.015, 0.010, 0.004);
  const Vec3 Me(7, -3, 0);
  double peak = 0;
  for (int k = 0; k < 20000; ++k) {
    const double th = 2 * pi * k / 20000, x = e.a_m * std::cos(th), y = e.b_m * std::sin(th);
    peak = std::max(peak, std::abs(Me.x() * y / e.I1_m4 - Me.y() * x / e.I2_m4));
  }
  EXPECT_NEAR(sectionStress(e, Vec3::Zero(), Me).bending_Pa, peak, 1e-6 * peak);
  EXPECT_THROW(hollowEllipse(0.01, 0.008, 0.009), std::invalid_argument);
}

TEST(Outputs, StrainFailurePressureAndFibreFormulas) {
  SomatoSystem sys(pinModel());
  const Analysis analysis(sys);
  const SomatosensoryOutputs out(analysis);
  OutputsWorkspace ws(out);
  OutputsFrame row(out);
  ASSERT_EQ(out.labels(OutputGroup::Cartilage),
            (std::vector<std::string>{"pad_force_N", "pad2_force_N", "pad_pressure_Pa",
                                      "pad2_pressure_Pa"}));
  const double theta = 0.4;
  Frame fr(sys, vec({theta}), vec({0.0}));
  fr.state.setTime(1.0);
  // tensions: flexor 0 (rigid tendon), ligament 300 N, cartilages pushing 1200 and 50 N
  const Eigen::VectorXd T = vec({0, 300, -1200, -50});
  out.compute(fr.state, fr.kin.data(), T, vec({0.0}), {}, ws, row);
  const Mat3 R = rotZ(theta);
  const Vec3 O(0, 1, 0);
  const double l_lig = (O + R * Vec3(0.1, 0, 0.02) - Vec3(0, 0.8, 0.02)).norm();
  EXPECT_NEAR(row.row(OutputGroup::Strain)[0], l_lig / 0.2 - 1, 1e-12);
  EXPECT_NEAR(row.row(OutputGroup::FailureFraction)[0], 300.0 / 800, 1e-12);
  EXPECT_NEAR(row.row(OutputGroup::Cartilage)[0], 1200, 1e-12);
  EXPECT_NEAR(row.row(OutputGroup::Cartilage)[1], 50, 1e-12);
  EXPECT_NEAR(row.row(OutputGroup::Cartilage)[2], 1200 / 4e-4, 1e-6);
  EXPECT_NEAR(row.row(OutputGroup::Cartilage)[3], 50 / 1e-4, 1e-7);
  // fibre with the tendon at slack: along the tendon l_MT - l_ts, pennation at constant
  // thickness l_opt sin(alpha_0)
  const double l_mt = (O + R * Vec3(0.25, 0, 0) - Vec3(0, 1.3, 0)).norm();
  EXPECT_NEAR(row.row(OutputGroup::MuscleLengths)[0], l_mt, 1e-12);
  const double h = 0.1 * std::sin(0.3);
  const double lf0 = std::hypot(l_mt - 0.15, h);
  EXPECT_NEAR(row.row(OutputGroup::FiberLengths)[0], lf0, 1e-12);
  EXPECT_NEAR(row.row(OutputGroup::FiberLengthsNormalized)[0], lf0 / 0.1, 1e-11);
  EXPECT_EQ(row.row(OutputGroup::FiberSpeeds)[0], 0.0);  // first frame, at rest
  EXPECT_EQ(row.row(OutputGroup::MuscleForceFraction)[0], 0.0);
  // 0.1 s later at F_max: the tendon stretches by Thelen's strain at F_max; the fibre shortens
  // by as much along the tendon, at cos(alpha) times that rate
  fr.state.setTime(1.1);
  const Eigen::VectorXd T2 = vec({500, 300, -1200, -50});
  out.compute(fr.state, fr.kin.data(), T2, vec({0.0}), {}, ws, row);
  const double lt = 0.15 * (1 + thelenTendonStrain(1.0));
  const double lf = std::hypot(l_mt - lt, h);
  EXPECT_NEAR(row.row(OutputGroup::FiberLengths)[0], lf, 1e-12);
  EXPECT_NEAR(row.row(OutputGroup::FiberSpeeds)[0], (l_mt - lt) / lf * (-(lt - 0.15) / 0.1), 1e-10);
  EXPECT_NEAR(row.row(OutputGroup::MuscleForceFraction)[0], 1.0, 1e-12);
}

TEST(Outputs, OneOutputsServesTwoThreads) {
  SomatoSystem sys(pinModel());
  const Analysis analysis(sys);
  const SomatosensoryOutputs out(analysis);
  // per thread: its own state, kinematics, workspace and rows; the same frames in both
  auto run = [&](std::vector<Eigen::VectorXd>& rows) {
    OutputsWorkspace ws(out);
    OutputsFrame row(out);
    for (int f = 0; f < 200; ++f) {
      Frame fr(sys, vec({0.01 * f}), vec({1.0 - 0.01 * f}));
      fr.state.setTime(0.01 * f);
      out.compute(fr.state, fr.kin.data(), vec({100.0 + f, 50, -300, -20}), vec({0.5}), {}, ws,
                  row);
      rows.push_back(row.row(OutputGroup::JointReactions));
      rows.push_back(row.row(OutputGroup::FiberSpeeds));
    }
  };
  std::vector<Eigen::VectorXd> a, b, serial;
  std::thread ta(run, std::ref(a)), tb(run, std::ref(b));
  ta.join();
  tb.join();
  run(serial);
  ASSERT_EQ(a.size(), serial.size());
  for (std::size_t k = 0; k < serial.size(); ++k) {
    EXPECT_EQ(a[k], serial[k]) << k;
    EXPECT_EQ(b[k], serial[k]) << k;
  }
}

TEST(Outputs, PinJointReactionIsTheSumOfMuscleLoadAndInertiaByHand) {
  SomatoSystem sys(pinModel());
  const Analysis analysis(sys);
  const SomatosensoryOutputs out(analysis);
  OutputsWorkspace ws(out);
  OutputsFrame row(out);
  const double theta = 0.4, w = 1.5, alpha = -2, m = 2, T = 100;
  Frame fr(sys, vec({theta}), vec({w}));
  ExternalLoad load;
  load.link = 0;
  const Mat3 R = rotZ(theta);
  const Vec3 O(0, 1, 0), g(0, -9.81, 0), z = Vec3::UnitZ();
  load.point_G_m = O + R * Vec3(0.4, 0, 0.05);
  load.force_G_N = Vec3(5, -20, 3);
  load.moment_G_Nm = Vec3(0.1, 0.2, 0.3);
  // the muscle pulls, the cartilage 'pad' pushes with 200 N, the others carry nothing
  out.compute(fr.state, fr.kin.data(), vec({T, 0, -200, 0}), vec({alpha}), {load}, ws, row);
  // by hand: F = m a_c - m g - F_muscle - F_load, moments about the pin
  const Vec3 r = R * Vec3(0.3, 0, 0), a_c = alpha * z.cross(r) - w * w * r;
  const Vec3 p_m = O + R * Vec3(0.25, 0, 0);
  const Vec3 F_m = T * (Vec3(0, 1.3, 0) - p_m).normalized();
  const Vec3 p_pad = O + R * Vec3(0, 0, 0.03);
  const Vec3 F_c = 200 * (p_pad - Vec3(0, 0.99, 0.03)).normalized();  // pushes the arm away
  const Vec3 F = m * a_c - m * g - F_m - load.force_G_N - F_c;
  const Mat3 I = R * Vec3(0.01, 0.04, 0.05).asDiagonal() * R.transpose();
  const Vec3 M = r.cross(m * (a_c - g)) + I * (alpha * z) + (w * z).cross(I * (w * z)) -
                 (p_m - O).cross(F_m) - (load.point_G_m - O).cross(load.force_G_N) -
                 load.moment_G_Nm - (p_pad - O).cross(F_c);
  const Eigen::VectorXd& jr = row.row(OutputGroup::JointReactions);
  ASSERT_EQ(jr.size(), 12);
  EXPECT_EQ(out.labels(OutputGroup::JointReactions)[0], "hinge_fx_child");
  EXPECT_EQ(out.labels(OutputGroup::JointReactions)[11], "hinge_mz_parent");
  EXPECT_LT((jr.segment<3>(6) - F).norm(), 1e-10 * F.norm());
  EXPECT_LT((jr.segment<3>(9) - M).norm(), 1e-10 * M.norm());
  EXPECT_LT((jr.segment<3>(0) - R.transpose() * F).norm(), 1e-10 * F.norm());
  EXPECT_LT((jr.segment<3>(3) - R.transpose() * M).norm(), 1e-10 * M.norm());
  // the force across the joint: the reaction and the cartilage between ground and arm
  const Eigen::VectorXd& jc = row.row(OutputGroup::JointContact);
  ASSERT_EQ(jc.size(), 4);
  EXPECT_LT((jc.head<3>() - R.transpose() * (F + F_c)).norm(), 1e-10 * F.norm());
  EXPECT_NEAR(jc[3], (F + F_c).norm(), 1e-10 * F.norm());
  // the pin's moment about its axis is the torque the joint must add to the muscle's:
  // tau_G + J^T T (inverse dynamics with the load)
  InverseDynamics id(sys);
  Eigen::VectorXd tau;
  id.compute(fr.state, vec({alpha}), {load}, tau);
  const double needed =
      tau[0] + fr.kin.data().J.coeff(0, 0) * T + fr.kin.data().J.coeff(2, 0) * -200.0;
  EXPECT_NEAR(M.z(), needed, 1e-10 * (1 + std::abs(needed)));
}

TEST(Outputs, JointReactionsMatchSimbodyMobilizerReactions) {
  SomatoSystem sys(parseModel(kChainModel, "chain_test"));
  SimTK::Force::DiscreteForces applied(sys.updForces(), sys.updMatter());
  sys.updSystem().realizeTopology();
  const Analysis analysis(sys);
  const SomatosensoryOutputs out(analysis);
  OutputsWorkspace ws(out);
  OutputsFrame row(out);
  const Eigen::VectorXd q = vec({0.3, 0.2, -0.4, 0.5}), u = vec({1.2, -0.7, 0.9, 1.4});
  Frame fr(sys, q, u);
  const double T = 150;
  // Simbody: the muscle's point forces, an external load on 'lower' and joint torques applied;
  // forward dynamics gives udot and the reactions.
  const WireKinematicsData& kd = fr.kin.data();
  ExternalLoad load;
  load.link = 1;
  const SimTK::MobilizedBody& lower = sys.mobilizedBody(1);
  const SimTK::Transform& X_GL = lower.getBodyTransform(fr.state);
  load.point_G_m = toEigen(X_GL.shiftFrameStationToBase(SimTK::Vec3(0.2, -0.03, 0.01)));
  load.force_G_N = Vec3(10, -30, 8);
  for (int k = 0; k < 3; ++k) {
    const int L = fr.kin.paths().points(0)[k].link;
    if (L < 0) continue;
    const Vec3 F = -T * lengthGradientAt(kd.segment_u_G.data(), 3, k);
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(L);
    applied.addForceToBodyPoint(
        fr.state, mb, mb.findStationAtGroundPoint(fr.state, toSimTK(kd.point_G_m[k])), toSimTK(F));
  }
  applied.addForceToBodyPoint(fr.state, lower, SimTK::Vec3(0.2, -0.03, 0.01),
                              toSimTK(load.force_G_N));
  const double torques[4] = {2.0, -1.0, 0.5, 0.8};
  for (int j = 0; j < 4; ++j) {
    const int L = sys.topology().dof_link[j];
    applied.setOneMobilityForce(fr.state, sys.mobilizedBody(L),
                                SimTK::MobilizerUIndex(j - sys.topology().links[L].dof_offset),
                                torques[j]);
  }
  sys.system().realize(fr.state, SimTK::Stage::Acceleration);
  Eigen::VectorXd udot(4);
  for (int j = 0; j < 4; ++j) udot[j] = fr.state.getUDot()[j];
  SimTK::Vector_<SimTK::SpatialVec> reactions;
  sys.matter().calcMobilizerReactionForces(fr.state, reactions);
  out.compute(fr.state, kd, vec({T}), udot, {load}, ws, row);
  const Eigen::VectorXd& jr = row.row(OutputGroup::JointReactions);
  ASSERT_EQ(jr.size(), 24);
  for (int k = 0; k < 2; ++k) {  // hinge (upper), ball (lower)
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(k);
    const SimTK::SpatialVec& r = reactions[mb.getMobilizedBodyIndex()];
    const Vec3 F_G = toEigen(r[1]), M_G = toEigen(r[0]);  // at M's origin, in G
    const int P = sys.topology().links[k].parent;
    const Mat3 R_GP =
        P < 0 ? Mat3::Identity() : toEigen(sys.mobilizedBody(P).getBodyTransform(fr.state).R());
    const Vec3 F_P = jr.segment<3>(12 * k + 6), M_P = jr.segment<3>(12 * k + 9);
    EXPECT_LT((R_GP * F_P - F_G).norm(), 1e-9 * (1 + F_G.norm())) << k;
    // Simbody's reaction, as ours, includes the joint's mobility forces (its actuators)
    EXPECT_LT((R_GP * M_P - M_G).norm(), 1e-9 * (1 + M_G.norm())) << k;
  }
}

TEST(Outputs, BoneSectionLoadsAndStressesFollowBeamTheory) {
  SomatoSystem sys(parseModel(kRodModel, "rod_test"));
  const Analysis analysis(sys);
  BoneSectionSpec spec;
  spec.name = "rod_mid";
  spec.body = "rod";
  spec.center_B_m = Vec3(0, -0.2, 0);
  spec.normal_B = Vec3(0, -1, 0);
  spec.axis1_B = Vec3(1, 0, 0);  // e2 = n x e1 = +Z
  spec.outer_a_m = 0.015;
  spec.outer_b_m = 0.012;
  spec.cortical_m = 0.004;
  const SomatosensoryOutputs out(analysis, {spec});
  OutputsWorkspace ws(out);
  OutputsFrame row(out);
  const Eigen::VectorXd q0 = sys.getCoordinates(sys.makeDefaultState());
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(sys.ndof());
  Frame fr(sys, q0, zero);
  ExternalLoad tip;
  tip.link = 0;
  tip.point_G_m = Vec3(0, 0.6, 0);  // the rod's end
  tip.force_G_N = Vec3(30, -400, 20);
  tip.moment_G_Nm = Vec3(0, 5, 0);
  // the ligament below the section pulls with 100 N, the one above with 70 N (not counted); the
  // link below with 40 N, the one above with 30 N (not counted)
  out.compute(fr.state, fr.kin.data(), vec({100, 70, 40, 30}), zero, {tip}, ws, row);
  const Vec3 c(0, 0.8, 0), p_below(0.01, 0.7, 0), p_link(0.02, 0.7, 0);
  const Vec3 F_lig = 100 * (Vec3(0.3, 0.7, 0) - p_below).normalized();
  const Vec3 F_link = 40 * (Vec3(0.3, 0.75, 0.05) - p_link).normalized();
  const Vec3 R = tip.force_G_N + F_lig + F_link;  // the distal part's load on the proximal part
  const Vec3 M = (tip.point_G_m - c).cross(tip.force_G_N) + tip.moment_G_Nm +
                 (p_below - c).cross(F_lig) + (p_link - c).cross(F_link);
  const Vec3 e1(1, 0, 0), e2(0, 0, 1), n(0, -1, 0);
  const Eigen::VectorXd& b = row.row(OutputGroup::BoneStress);
  ASSERT_EQ(b.size(), 11);
  EXPECT_NEAR(b[0], R.dot(n), 1e-9);  // axial: tension positive (here 400 N pulled down)
  EXPECT_GT(b[0], 0);
  EXPECT_NEAR(b[1], R.dot(e1), 1e-9);
  EXPECT_NEAR(b[2], R.dot(e2), 1e-9);
  EXPECT_NEAR(b[3], M.dot(e1), 1e-9);
  EXPECT_NEAR(b[4], M.dot(e2), 1e-9);
  EXPECT_NEAR(b[5], M.dot(n), 1e-9);
  // stresses by hand (pi/4 (a b^3 - a_i b_i^3), ...)
  const double pi = 3.14159265358979323846, a = 0.015, bb = 0.012, t = 0.004;
  const double A = pi * (a * bb - (a - t) * (bb - t));
  const double I1 = pi / 4 * (a * bb * bb * bb - (a - t) * std::pow(bb - t, 3));
  const double I2 = pi / 4 * (a * a * a * bb - std::pow(a - t, 3) * (bb - t));
  EXPECT_NEAR(b[6], R.dot(n) / A, 1e-3);
  EXPECT_NEAR(b[7], std::hypot(M.dot(e1) * bb / I1, M.dot(e2) * a / I2), 1e-2);
  EXPECT_NEAR(b[8], 2 * std::hypot(R.dot(e1), R.dot(e2)) / A, 1e-3);
  EXPECT_NEAR(b[9], std::abs(M.dot(n)) / (2 * pi * (a - t / 2) * (bb - t / 2) * t), 1e-3);
  EXPECT_NEAR(b[10], std::sqrt(std::pow(b[6] + b[7], 2) + 3 * std::pow(b[8] + b[9], 2)), 1e-2);
  EXPECT_THROW(SomatosensoryOutputs(analysis, {[] {
                                      BoneSectionSpec s;
                                      s.name = "x";
                                      s.body = "nope";
                                      return s;
                                    }()}),
               std::invalid_argument);
}

TEST(Outputs, Human53DefaultSectionsAreMidShaftsOfTheLongBones) {
  const Model model = loadModel(test::modelPath("human53.xml"));
  const Topology topo = buildTopology(model);
  const std::vector<BoneSectionSpec> s = defaultBoneSections(model, topo);
  std::vector<std::string> names;
  for (const BoneSectionSpec& b : s) names.push_back(b.body);
  for (const char* want : {"femur_r", "tibia_r", "fibula_r", "humerus_r", "ulna_r", "radius_r",
                           "femur_l", "tibia_l", "fibula_l", "humerus_l", "ulna_l", "radius_l"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  EXPECT_EQ(s.size(), 12u);
  for (const BoneSectionSpec& b : s) {
    if (b.body != "femur_r") continue;
    // between the hip centre and the knee centre, pointing down the thigh
    const Vec3 knee = model.joints[model.findJoint("knee_r")].parent_frame.position_m;
    EXPECT_LT((b.center_B_m - 0.5 * knee).norm(), 0.1 * knee.norm());
    EXPECT_LT(b.normal_B.y(), -0.9);
    EXPECT_NEAR(b.normal_B.dot(b.axis1_B), 0, 1e-12);
  }
}

TEST(Outputs, MusculotendonUnitsFollowTheirWiresAndFiniteDifferences) {
  const Model model = loadModel(test::modelPath("arm_biceps.xml"));
  SomatoSystem sys(model);
  AnalysisOptions o;
  o.distribution.methods = {
      {"pow2", DistributionFormulation::WeightedSquares, DistributionSolver::ActiveSet}};
  const Analysis analysis(sys, o);
  const SomatosensoryOutputs out(analysis);
  OutputsWorkspace ws(out);
  OutputsFrame row(out);
  const SampledMotion m = SyntheticMotion(model, sys.topology()).sample(0.5, 200);
  const AnalysisInput input = analysis.prepare(m.time_s, m.coordinates, "synthetic");
  const int n = static_cast<int>(input.motion.time_s.size());
  const int nu = static_cast<int>(out.labels(OutputGroup::MuscleLengths).size());
  Eigen::MatrixXd L(n, nu), V(n, nu), F(n, nu), T(n, analysis.pathCount());
  const AnalysisResult r =
      analysis.run(input, [&](const FrameResult& f, const AnalysisWorkspace& aws) {
        const int k = f.status.frame;
        out.compute(aws, f, 0, input.motion.accelerations.row(k).transpose(), ws, row);
        L.row(k) = row.row(OutputGroup::MuscleLengths).transpose();
        V.row(k) = row.row(OutputGroup::MuscleSpeeds).transpose();
        F.row(k) = row.row(OutputGroup::FiberLengths).transpose();
        T.row(k) = f.distribution[0].tension_N.head(analysis.pathCount()).transpose();
      });
  ASSERT_EQ(r.distributions[0].failedFrames(), 0);
  // the long head's unit: the muscle and the three tendons coupled to it
  const std::vector<std::string>& names = out.labels(OutputGroup::MuscleLengths);
  const int u =
      static_cast<int>(std::find(names.begin(), names.end(), "biceps_long_head") - names.begin());
  ASSERT_LT(u, nu);
  const std::vector<int> wires = {model.findWire("biceps_long_head"),
                                  model.findWire("biceps_tendon"),
                                  model.findWire("biceps_tendon_radius")};
  StateWireKinematics kin(sys);
  SimTK::State s = sys.makeDefaultState();
  const std::vector<PathForceParameters> laws = [&] {
    SimTK::State s0 = sys.makeDefaultState();
    sys.system().realize(s0, SimTK::Stage::Position);
    kin.computeLengths(s0);
    return resolveForceParameters(model, kin.data().length_m);
  }();
  std::vector<double> fd_error;
  double scale = 0;
  for (int f = 0; f < n; ++f) {
    sys.setCoordinates(s, r.motion.coordinates.row(f).transpose());
    sys.system().realize(s, SimTK::Stage::Position);
    kin.computeLengths(s);
    double sum = 0, tendon = 0;
    for (int w : wires) sum += kin.data().length_m[w];
    for (int w : {wires[1], wires[2]})
      tendon += laws[w].slack_length_m + T(f, w) / laws[w].stiffness_N_per_m;
    EXPECT_NEAR(L(f, u), sum, 1e-12) << f;
    EXPECT_NEAR(F(f, u), sum - tendon, 1e-12) << f;  // no pennation: the fibre along the tendon
    for (int k = 0; k < nu; ++k)
      if (f >= 5 && f + 5 < n) {  // away from the filter's ends
        const double h = input.motion.time_s[f + 1] - input.motion.time_s[f - 1];
        fd_error.push_back(std::abs((L(f + 1, k) - L(f - 1, k)) / h - V(f, k)));
        scale = std::max(scale, std::abs(V(f, k)));
      }
  }
  EXPECT_GT(scale, 0.01);  // the units move (m/s)
  // O(h^2) agreement (h = 5 ms) but for the few frames where a virtual link's balance
  // changes regime (the biceps junction; a kink of the balanced pose): the 95th percentile
  std::sort(fd_error.begin(), fd_error.end());
  EXPECT_LT(fd_error[fd_error.size() * 95 / 100], 1e-3 * scale);
  EXPECT_LT(fd_error.back(), 0.05 * scale);
}

/// Along an analysed motion every joint's reaction, projected on the joint's DOFs, is the
/// generalized force the paths leave to the joint, tau_G + J^T T = r (the reserve or the root
/// residual): a ball joint's moment in F is r, a pin's moment along its axis, the root's force
/// and moment.
void checkReactionsCarryTheReserves(const std::string& model_file, int frames) {
  const Model model = loadModel(test::modelPath(model_file));
  SomatoSystem sys(model);
  const Topology& topo = sys.topology();
  AnalysisOptions o;
  o.distribution.methods = {
      {"pow2", DistributionFormulation::WeightedSquares, DistributionSolver::ActiveSet}};
  const Analysis analysis(sys, o);
  const SomatosensoryOutputs out(analysis);
  OutputsWorkspace ws(out);
  OutputsFrame row(out);
  const SampledMotion m = SyntheticMotion(model, topo).sample(0.1, 10.0 * frames);
  const AnalysisInput input = analysis.prepare(m.time_s, m.coordinates, "synthetic");
  int checked = 0;
  analysis.run(input, [&](const FrameResult& f, const AnalysisWorkspace& aws) {
    ASSERT_TRUE(f.distribution_status[0].ok()) << f.distribution_status[0].message;
    out.compute(aws, f, 0, input.motion.accelerations.row(f.status.frame).transpose(), ws, row);
    const Eigen::VectorXd& r = f.distribution[0].residual;
    const double scale = 1 + f.tau_G.cwiseAbs().maxCoeff();
    const Eigen::VectorXd& jr = row.row(OutputGroup::JointReactions);
    for (std::size_t k = 0; k < out.reactionJoints().size(); ++k) {
      const int L = topo.findLink(model.joints[out.reactionJoints()[k]].child);
      const Link& link = topo.links[L];
      const Mat3 R_PF = rotationFromVector(link.X_PF.rotation_rad);
      const Vec3 F_F = R_PF.transpose() * jr.segment<3>(12 * k + 6);
      const Vec3 M_F = R_PF.transpose() * jr.segment<3>(12 * k + 9);
      const int d = link.dof_offset;
      if (link.type == JointType::Ball) {
        EXPECT_LT((M_F - r.segment<3>(d)).norm(), 1e-6 * scale) << link.name;
      } else if (link.type == JointType::Free) {
        EXPECT_LT((M_F - r.segment<3>(d)).norm(), 1e-6 * scale) << link.name;
        EXPECT_LT((F_F - r.segment<3>(d + 3)).norm(), 1e-6 * scale) << link.name;
      } else if (link.type == JointType::Pin) {
        EXPECT_NEAR(M_F.dot(link.pin_axis_F.normalized()), r[d], 1e-6 * scale) << link.name;
      }
      ++checked;
    }
  });
  EXPECT_GE(checked, frames * static_cast<int>(model.joints.size()) / 2);
}

TEST(Outputs, ArmReactionsCarryTheReservesAndResiduals) {
  checkReactionsCarryTheReserves("arm_biceps.xml", 5);
}

TEST(Outputs, Human53ReactionsCarryTheReservesAndResiduals) {
  checkReactionsCarryTheReserves("human53.xml", 5);
}

}  // namespace outputs_test
}  // namespace somato
