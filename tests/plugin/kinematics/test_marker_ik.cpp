// Tests of plugin/marker_ik.cpp: the marker Jacobian against finite differences and Simbody's
// station Jacobians; recovery of a known motion of human53 from synthetic markers (forward
// kinematics, with and without noise and dropped markers); our Gauss-Newton against Simbody's
// Assembler; joint ranges; bad frames and names.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/marker_ik.h>
#include <somato/plugin/system/convert.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>
#include <random>

namespace somato {
namespace marker_ik_test {

const SomatoSystem& human53() {
  static SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  return sys;
}

std::vector<std::string> modelMarkerNames(const Model& m) {
  std::vector<std::string> names;
  for (const Marker& k : m.markers) names.push_back(k.name);
  return names;
}

// A smooth motion of the given joints inside their ranges: each coordinate c(t) =
// c0 + A sin(w t + phi), c0 the default (or the range's middle where the default sits at a
// limit), A a fraction of the room to the nearer limit (0.25 rad where there is no range;
// 0.1 m around the default for translations of joints below ground's child, 0.3 m for the
// root's translation).
struct Motion {
  Eigen::VectorXd c0, A, w, phi;
  Eigen::VectorXd at(double t) const {
    Eigen::VectorXd c = c0;
    for (int i = 0; i < c.size(); ++i) c[i] += A[i] * std::sin(w[i] * t + phi[i]);
    return c;
  }
};

Motion makeMotion(const SomatoSystem& sys, const std::vector<std::string>& joints, unsigned seed,
                  double fraction = 0.6) {
  const Model& model = sys.model();
  const Topology& topo = sys.topology();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  Motion m;
  m.c0 = defaultCoordinates(model, topo);
  const int n = static_cast<int>(m.c0.size());
  m.A = Eigen::VectorXd::Zero(n);
  m.w = Eigen::VectorXd::Zero(n);
  m.phi = Eigen::VectorXd::Zero(n);
  for (const std::string& jn : joints) {
    const int j = model.findJoint(jn);
    const Joint& J = model.joints[j];
    const Link* L = nullptr;
    for (const Link& l : topo.links)
      if (l.joint == j) L = &l;
    static const char* kNames[6] = {"rx", "ry", "rz", "px", "py", "pz"};
    for (int a = 0; a < L->coord_count; ++a) {
      const int c = L->coord_offset + a;
      const std::string cn = L->type == JointType::Pin ? "angle" : kNames[a];
      double amp = a < 3 || L->type == JointType::Pin ? 0.25 : (L->parent < 0 ? 0.3 : 0.02);
      for (const CoordinateRange& r : J.ranges)
        if (r.coordinate == cn) {
          double mid = m.c0[c];
          const double w = r.max - r.min;
          mid = std::min(std::max(mid, r.min + 0.2 * w), r.max - 0.2 * w);
          m.c0[c] = mid;
          amp = fraction * std::min(mid - r.min, r.max - mid);
        }
      m.A[c] = amp * (0.5 + 0.5 * U(rng));
      m.w[c] = 2 + 4 * U(rng);
      m.phi[c] = 6.28 * U(rng);
    }
  }
  return m;
}

// Synthetic observations: forward kinematics of the model markers at pose c, plus noise.
Eigen::MatrixX3d observe(const SomatoSystem& sys, const MarkerIk& ik, const Eigen::VectorXd& c,
                         double sigma_m, std::mt19937& rng) {
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, c);
  sys.system().realize(s, SimTK::Stage::Position);
  Eigen::MatrixX3d o = ik.markerPositions(s);
  std::normal_distribution<double> N(0, 1);
  if (sigma_m > 0)
    for (int i = 0; i < o.rows(); ++i)
      for (int k = 0; k < 3; ++k) o(i, k) += sigma_m * N(rng);
  return o;
}

// Largest difference of the solved joints' coordinates (rotations compared as rotations:
// the angle of R_a^T R_b; rad; translations in m).
double maxJointDifference(const SomatoSystem& sys, const std::vector<std::string>& joints,
                          const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double mx = 0;
  for (const std::string& jn : joints) {
    const int j = sys.model().findJoint(jn);
    for (const Link& L : sys.topology().links) {
      if (L.joint != j) continue;
      const int o = L.coord_offset;
      if (L.type == JointType::Pin) {
        mx = std::max(mx, std::abs(a[o] - b[o]));
        continue;
      }
      const Mat3 Ra = rotationFromVector(a.segment<3>(o)), Rb = rotationFromVector(b.segment<3>(o));
      mx = std::max(mx, vectorFromRotation(Ra.transpose() * Rb).norm());
      if (L.type == JointType::Free)
        mx = std::max(mx, (a.segment<3>(o + 3) - b.segment<3>(o + 3)).cwiseAbs().maxCoeff());
    }
  }
  return mx;
}

TEST(MarkerIk, JacobianMatchesFiniteDifferencesAndSimbodyStationJacobian) {
  const SomatoSystem& sys = human53();
  const Model& model = sys.model();
  MarkerIk ik(sys, modelMarkerNames(model));
  std::vector<std::string> all;
  for (const Joint& j : model.joints) all.push_back(j.name);
  const Motion motion = makeMotion(sys, all, 3, 0.8);
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, motion.at(0.37));
  sys.system().realize(s, SimTK::Stage::Position);
  const Eigen::MatrixXd J = ik.markerJacobian(s);
  ASSERT_EQ(J.rows(), 3 * static_cast<int>(model.markers.size()));
  ASSERT_EQ(J.cols(), sys.ndof());

  // Oracle 1: Simbody's station Jacobian.
  SimTK::Array_<SimTK::MobilizedBodyIndex> bodies;
  SimTK::Array_<SimTK::Vec3> stations;
  for (const Marker& m : model.markers) {
    bodies.push_back(sys.mobilizedBody(sys.topology().findLink(m.body)).getMobilizedBodyIndex());
    stations.push_back(toSimTK(m.position_m));
  }
  SimTK::Matrix JS;
  sys.matter().calcStationJacobian(s, bodies, stations, JS);
  double max_simbody = 0;
  for (int r = 0; r < J.rows(); ++r)
    for (int c = 0; c < J.cols(); ++c)
      max_simbody = std::max(max_simbody, std::abs(J(r, c) - JS(r, c)));
  EXPECT_LT(max_simbody, 1e-12);

  // Oracle 2: central differences along each generalized speed (q' = N(q) u).
  const double h = 1e-6;
  double max_fd = 0;
  const SimTK::Vector q0 = s.getQ();
  for (int d = 0; d < sys.ndof(); ++d) {
    SimTK::Vector u(sys.ndof(), 0.0), qdot;
    u[d] = 1;
    sys.matter().multiplyByN(s, false, u, qdot);
    Eigen::MatrixX3d p[2];
    for (int side = 0; side < 2; ++side) {
      s.updQ() = q0 + (side ? h : -h) * qdot;
      sys.system().realize(s, SimTK::Stage::Position);
      p[side] = ik.markerPositions(s);
    }
    s.updQ() = q0;
    sys.system().realize(s, SimTK::Stage::Position);
    const Eigen::MatrixX3d dp = (p[1] - p[0]) / (2 * h);
    for (int i = 0; i < dp.rows(); ++i)
      max_fd =
          std::max(max_fd, (dp.row(i).transpose() - J.block<3, 1>(3 * i, d)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_fd, 1e-7);
  std::cout << "marker Jacobian vs Simbody " << max_simbody << ", vs finite differences " << max_fd
            << "\n";
}

TEST(MarkerIk, DeterminedJointsGiveFullRank) {
  const SomatoSystem& sys = human53();
  const std::vector<std::string> joints = determinedJoints(sys);
  ASSERT_FALSE(joints.empty());
  EXPECT_EQ(joints[0], "pelvis");
  // Every joint of the legs below the hip is in (two markers on femur, tibia+fibula, foot).
  int dofs = 0;
  IkOptions options;
  options.joints = joints;
  MarkerIk ik(sys, modelMarkerNames(sys.model()), options);
  dofs = ik.solvedDofCount();
  std::cout << "determined: " << joints.size() << " joints, " << dofs << " DOF:";
  for (const std::string& j : joints) std::cout << " " << j;
  std::cout << "\n";
  EXPECT_LE(dofs, 3 * static_cast<int>(sys.model().markers.size()));
  for (const char* j : {"hip_r", "knee_l", "ankle_r", "glenohumeral_l"})
    EXPECT_NE(std::find(joints.begin(), joints.end(), j), joints.end()) << j;
}

struct Trial {
  std::vector<Eigen::VectorXd> truth;
  std::vector<Eigen::MatrixX3d> obs;
};

Trial makeTrial(const SomatoSystem& sys, const MarkerIk& ik, const std::vector<std::string>& moving,
                int frames, double sigma_m, int drop_per_frame, unsigned seed) {
  const Motion motion = makeMotion(sys, moving, seed);
  std::mt19937 rng(seed + 1);
  Trial t;
  for (int f = 0; f < frames; ++f) {
    t.truth.push_back(motion.at(0.02 * f));
    t.obs.push_back(observe(sys, ik, t.truth.back(), sigma_m, rng));
    std::uniform_int_distribution<int> pick(0, static_cast<int>(t.obs.back().rows()) - 1);
    for (int k = 0; k < drop_per_frame; ++k) t.obs.back().row(pick(rng)).setConstant(std::nan(""));
  }
  return t;
}

TEST(MarkerIk, NoiseFreeRecoveryIsExact) {
  const SomatoSystem& sys = human53();
  IkOptions opt;
  opt.joints = determinedJoints(sys);
  MarkerIk ik(sys, modelMarkerNames(sys.model()), opt);
  const Trial t = makeTrial(sys, ik, opt.joints, 15, 0, 0, 11);
  SimTK::State s = sys.makeDefaultState();  // frame 0 starts from the default pose
  double max_err = 0, max_rms = 0;
  for (size_t f = 0; f < t.obs.size(); ++f) {
    const IkFrameResult r = ik.solveFrame(t.obs[f], s);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << "frame " << f << ": " << r.status.message;
    EXPECT_EQ(r.markers_used, static_cast<int>(sys.model().markers.size()));
    max_rms = std::max(max_rms, r.rms_error_m);
    max_err =
        std::max(max_err, maxJointDifference(sys, opt.joints, sys.getCoordinates(s), t.truth[f]));
  }
  std::cout << "noise-free: max joint error " << max_err << " rad, max RMS marker error " << max_rms
            << " m\n";
  EXPECT_LT(max_err, 1e-8);
  EXPECT_LT(max_rms, 1e-10);
}

TEST(MarkerIk, NoisyRecoveryWithDroppedMarkers) {
  const SomatoSystem& sys = human53();
  IkOptions opt;
  opt.joints = determinedJoints(sys);
  MarkerIk ik(sys, modelMarkerNames(sys.model()), opt);
  const double sigma = 0.001;  // 1 mm per coordinate
  const Trial t = makeTrial(sys, ik, opt.joints, 30, sigma, 2, 12);
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, t.truth[0]);
  double sum_rms = 0, sum_joint = 0;
  int n = 0, under = 0, slow = 0;
  for (size_t f = 0; f < t.obs.size(); ++f) {
    const IkFrameResult r = ik.solveFrame(t.obs[f], s);
    // No frame may hit the iteration limit (the projected Newton handles the range limits
    // that noise pushes joints against).
    ASSERT_NE(r.status.code, StatusCode::NumericalFailure) << r.status.message;
    ASSERT_NE(r.status.code, StatusCode::NoData) << r.status.message;
    if (r.status.code == StatusCode::IterationLimit) ++slow;
    if (r.status.code == StatusCode::Underdetermined) {
      ++under;
      EXPECT_NE(r.status.message.find("missing"), std::string::npos);
      continue;
    }
    EXPECT_GE(r.markers_used, 37);
    sum_rms += r.rms_error_m;
    sum_joint += maxJointDifference(sys, opt.joints, sys.getCoordinates(s), t.truth[f]);
    ++n;
  }
  ASSERT_GT(n, 10);
  // The fit absorbs part of the noise: the residual is below the noise's RMS (sqrt(3) sigma).
  EXPECT_LT(sum_rms / n, std::sqrt(3.0) * sigma);
  EXPECT_GT(sum_rms / n, 0.2 * sigma);
  // Mean over frames of the worst of the 21 joints (rad): the forearms' axial rotation, seen
  // by one marker each, takes most of the noise.
  EXPECT_LT(sum_joint / n, 0.2);
  std::cout << "noise 1 mm, 2 dropped/frame: mean RMS " << sum_rms / n << " m, mean worst joint "
            << sum_joint / n << " rad, underdetermined frames " << under
            << ", max-iterations frames " << slow << "\n";
  EXPECT_EQ(slow, 0);
}

TEST(MarkerIk, GaussNewtonAgreesWithAssembler) {
  const SomatoSystem& sys = human53();
  // The Assembler stops at a relative cost excess of ~1e-12 (its optimiser's test), which
  // leaves joints the markers determine only weakly (the forearms' axial rotation) ~2e-6 rad
  // from the minimum (measured: up to 2.5e-6 rad at 2 mm noise, 1.6e-6 at 0.5 mm; GN's cost
  // is the lower one in every frame).
  // Here the forearms (elbow, radioulnar) are held at the default pose.
  IkOptions gn, as;
  for (const std::string& j : determinedJoints(sys))
    if (j.rfind("elbow", 0) != 0 && j.rfind("radioulnar", 0) != 0) gn.joints.push_back(j);
  as.joints = gn.joints;
  gn.respect_ranges = false;
  as.solver = IkSolver::Assembler;
  MarkerIk ik_gn(sys, modelMarkerNames(sys.model()), gn),
      ik_as(sys, modelMarkerNames(sys.model()), as);
  const Trial t = makeTrial(sys, ik_gn, gn.joints, 10, 0.002, 0, 13);
  SimTK::State s_gn = sys.makeDefaultState(), s_as = sys.makeDefaultState();
  sys.setCoordinates(s_gn, t.truth[0]);
  sys.setCoordinates(s_as, t.truth[0]);
  double worst = 0, worst_cost = 0;
  for (size_t f = 0; f < t.obs.size(); ++f) {
    const IkFrameResult a = ik_gn.solveFrame(t.obs[f], s_gn);
    const IkFrameResult b = ik_as.solveFrame(t.obs[f], s_as);
    ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
    worst = std::max(worst, maxJointDifference(sys, gn.joints, sys.getCoordinates(s_gn),
                                               sys.getCoordinates(s_as)));
    if (f == 0)
      for (const std::string& j : gn.joints)
        std::cout << j << " "
                  << maxJointDifference(sys, {j}, sys.getCoordinates(s_gn),
                                        sys.getCoordinates(s_as))
                  << "\n";
    worst_cost = std::max(worst_cost, (b.cost - a.cost) / a.cost);
    EXPECT_LE(a.cost, b.cost * (1 + 1e-9));
  }
  std::cout << "GN vs Assembler: max joint difference " << worst
            << " rad, max relative cost excess of the Assembler " << worst_cost << "\n";
  EXPECT_LT(worst, 1e-6);
}

TEST(MarkerIk, DefaultTolerancesMatchTightSolve) {
  // The default stopping tests (relative cost_tolerance, step_tolerance) stop a noisy frame
  // before the step reaches 1e-10; the cost must still be within 1e-9 (relative) of a
  // solve converged as far as it goes, from the same warm start, in every frame -- with the
  // ranges too (a motion that pushes joints against their limits).
  const SomatoSystem& sys = human53();
  for (bool ranges : {false, true}) {
    IkOptions def, tight;
    def.joints = tight.joints = determinedJoints(sys);
    def.respect_ranges = tight.respect_ranges = ranges;
    tight.cost_tolerance = 0;
    tight.step_tolerance = 1e-13;
    tight.max_iterations = 1000;
    MarkerIk ik_def(sys, modelMarkerNames(sys.model()), def);
    MarkerIk ik_tight(sys, modelMarkerNames(sys.model()), tight);
    const Motion motion = makeMotion(sys, def.joints, 17, ranges ? 1.3 : 0.6);
    std::mt19937 rng(18);
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, motion.at(0));
    double worst = 0;
    int it_def = 0, it_tight = 0, active = 0;
    for (int f = 0; f < 12; ++f) {
      const Eigen::MatrixX3d o = observe(sys, ik_def, motion.at(0.02 * f), 0.001, rng);
      SimTK::State s_tight = s;  // same warm start
      const IkFrameResult a = ik_def.solveFrame(o, s);
      const IkFrameResult b = ik_tight.solveFrame(o, s_tight);
      ASSERT_NE(a.status.code, StatusCode::IterationLimit) << a.status.message;
      ASSERT_NE(b.status.code, StatusCode::IterationLimit) << b.status.message;
      ASSERT_GT(b.cost, 0);
      it_def += a.iterations;
      it_tight += b.iterations;
      active += a.ranges_active;
      worst = std::max(worst, (a.cost - b.cost) / b.cost);
      EXPECT_LE(a.cost, b.cost * (1 + 1e-9)) << "frame " << f << " ranges " << ranges;
    }
    if (ranges) {
      EXPECT_GT(active, 12);  // the limits are in play
    }
    std::cout << "ranges " << ranges << ": max relative cost excess of the default tolerances "
              << worst << ", iterations " << it_def << " (default) vs " << it_tight
              << " (tight), limits active " << active << "\n";
  }
}

TEST(MarkerIk, RegularizedWholeBody) {
  // Every marked joint (spine included, underdetermined by the markers alone) with the
  // regularisation: the marker fit stays near the noise-free optimum, the Assembler agrees on
  // the cost.
  const SomatoSystem& sys = human53();
  IkOptions gn;
  gn.regularization = 1e-4;
  gn.respect_ranges = false;  // the Assembler does not apply them
  IkOptions as = gn;
  as.solver = IkSolver::Assembler;
  MarkerIk ik_gn(sys, modelMarkerNames(sys.model()), gn),
      ik_as(sys, modelMarkerNames(sys.model()), as);
  EXPECT_GT(ik_gn.solvedDofCount(), 117);  // more DOF than marker coordinates
  const Trial t = makeTrial(sys, ik_gn, determinedJoints(sys), 2, 0, 0, 14);
  SimTK::State s_gn = sys.makeDefaultState(), s_as = sys.makeDefaultState();
  sys.setCoordinates(s_gn, t.truth[0]);
  sys.setCoordinates(s_as, t.truth[0]);
  for (size_t f = 0; f < t.obs.size(); ++f) {
    const IkFrameResult a = ik_gn.solveFrame(t.obs[f], s_gn);
    const IkFrameResult b = ik_as.solveFrame(t.obs[f], s_as);
    EXPECT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    EXPECT_LT(a.rms_error_m, 0.01);
    EXPECT_LE(a.cost, b.cost * (1 + 1e-6) + 1e-14);
    // Started from the Assembler's answer, Gauss-Newton does not end higher.
    SimTK::State s_polish = s_as;
    const IkFrameResult c = ik_gn.solveFrame(t.obs[f], s_polish);
    EXPECT_LE(c.cost, b.cost * (1 + 1e-9));
    std::cout << "frame " << f << " regularized GN cost " << a.cost << " (" << a.iterations
              << " it, RMS " << a.rms_error_m << "), Assembler " << b.cost << " (RMS "
              << b.rms_error_m << ")\n";
  }
}

// F from Simbody's forward kinematics (the oracle for the solver's own kinematics).
double simbodyCost(const SomatoSystem& sys, const MarkerIk& ik, const Eigen::MatrixX3d& o,
                   const SimTK::State& s) {
  const Eigen::MatrixX3d p = ik.markerPositions(s);
  double F = 0;
  for (int i = 0; i < o.rows(); ++i)
    if (o.row(i).allFinite())
      F += sys.model().markers[i].weight * (p.row(i) - o.row(i)).squaredNorm();
  return F;
}

TEST(MarkerIk, LocalModelMatchesFiniteDifferences) {
  // Gradient and Hessian of F over the solver's variables (u; pose coordinates for joints
  // with ranges when they are respected) against central differences: the gradient of F from
  // Simbody's kinematics, the Hessian from the model's own gradient (symmetric part: steps
  // exp([du]x) R of one ball joint do not commute). Markers 2-5 cm off, so that the second-
  // order term sum w e . d2p is large enough to tell the Hessian from the Gauss-Newton matrix.
  const SomatoSystem& sys = human53();
  for (bool ranges : {false, true}) {
    IkOptions opt;
    opt.joints = determinedJoints(sys);
    opt.respect_ranges = ranges;
    MarkerIk ik(sys, modelMarkerNames(sys.model()), opt);
    const Motion motion = makeMotion(sys, opt.joints, 21);
    std::mt19937 rng(22);
    const Eigen::MatrixX3d o = observe(sys, ik, motion.at(0.1), 0.02, rng);
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, motion.at(0.0));
    sys.system().realize(s, SimTK::Stage::Position);
    Eigen::VectorXd g;
    Eigen::MatrixXd Hm, Hgn;
    const double F = ik.localModel(o, s, g, Hm);
    ik.localModel(o, s, g, Hgn, false);
    const int n = ik.solvedDofCount();
    ASSERT_EQ(g.size(), n);
    EXPECT_NEAR(F, simbodyCost(sys, ik, o, s), 1e-13 * F);
    const double h = 1e-6;
    Eigen::VectorXd g_fd(n);
    Eigen::MatrixXd D(n, n);
    for (int a = 0; a < n; ++a) {
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(n), gp, gm;
      Eigen::MatrixXd unused;
      dx[a] = h;
      SimTK::State sp = s, sm = s;
      ik.stepState(dx, sp);
      ik.stepState(-dx, sm);
      g_fd[a] = (simbodyCost(sys, ik, o, sp) - simbodyCost(sys, ik, o, sm)) / (2 * h);
      ik.localModel(o, sp, gp, unused, false);
      ik.localModel(o, sm, gm, unused, false);
      D.col(a) = (gp - gm) / (2 * h);
    }
    const Eigen::MatrixXd Dsym = 0.5 * (D + D.transpose());
    const double err_g = (g - g_fd).cwiseAbs().maxCoeff() / g.cwiseAbs().maxCoeff();
    const double err_h = (Hm - Dsym).cwiseAbs().maxCoeff() / Hm.cwiseAbs().maxCoeff();
    const double second = (Hm - Hgn).cwiseAbs().maxCoeff() / Hm.cwiseAbs().maxCoeff();
    std::cout << "ranges " << ranges << ": gradient vs FD " << err_g << ", Hessian vs FD " << err_h
              << " (relative to the largest entry); second-order term " << second << "\n";
    EXPECT_LT(err_g, 1e-7);
    EXPECT_LT(err_h, 1e-7);
    EXPECT_GT(second, 1000 * err_h);  // the test sees the second-order term
  }
}

TEST(MarkerIk, RangedSolutionSatisfiesKkt) {
  // With the ranges, at the solution: for every solved pose coordinate, the derivative of F
  // (central differences on Simbody's kinematics, through the coordinates) is ~0 inside the
  // range, >= 0 at a lower limit, <= 0 at an upper limit (projected gradient ~0). Tolerance
  // 1e-6 F per rad (or m): moving any coordinate by 1 mrad the allowed way lowers F by less than
  // 1e-9 F. The motion (1.3 x the room to the limits) pushes joints against their limits.
  // Converged as far as it goes (the default cost test may stop with a projected gradient of
  // a few 1e-6 F: DefaultTolerancesMatchTightSolve bounds what that costs).
  const SomatoSystem& sys = human53();
  const Topology& topo = sys.topology();
  IkOptions opt;
  opt.joints = determinedJoints(sys);
  opt.cost_tolerance = 0;
  opt.step_tolerance = 1e-13;
  opt.max_iterations = 1000;
  MarkerIk ik(sys, modelMarkerNames(sys.model()), opt);
  const Motion motion = makeMotion(sys, opt.joints, 23, 1.3);
  std::mt19937 rng(24);
  // Solved coordinates with their ranges.
  struct Coord {
    int index;
    double lo, hi;
  };
  std::vector<Coord> coords;
  static const char* kNames[6] = {"rx", "ry", "rz", "px", "py", "pz"};
  for (const std::string& jn : opt.joints) {
    const int j = sys.model().findJoint(jn);
    for (const Link& L : topo.links) {
      if (L.joint != j) continue;
      for (int a = 0; a < L.coord_count; ++a) {
        Coord c{L.coord_offset + a, -INFINITY, INFINITY};
        const std::string cn = L.type == JointType::Pin ? "angle" : kNames[a];
        for (const CoordinateRange& r : sys.model().joints[j].ranges)
          if (r.coordinate == cn) {
            c.lo = r.min;
            c.hi = r.max;
          }
        coords.push_back(c);
      }
    }
  }
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, motion.at(0));
  int at_limit = 0, frames = 0;
  double worst = 0;
  for (int f = 0; f < 8; ++f) {
    const Eigen::MatrixX3d o = observe(sys, ik, motion.at(0.03 * f), 0.001, rng);
    const IkFrameResult r = ik.solveFrame(o, s);
    ASSERT_EQ(r.status.code, StatusCode::Ok) << r.status.message;
    ++frames;
    const Eigen::VectorXd c = sys.getCoordinates(s);
    const double F = simbodyCost(sys, ik, o, s);
    EXPECT_NEAR(F, r.cost, 1e-12 * F);
    const double tol = 1e-6 * F, h = 1e-6;
    for (const Coord& k : coords) {
      EXPECT_GE(c[k.index], k.lo - 1e-12) << topo.coordinate_names[k.index];
      EXPECT_LE(c[k.index], k.hi + 1e-12) << topo.coordinate_names[k.index];
      SimTK::State sp = s, sm = s;
      Eigen::VectorXd cp = c, cm = c;
      cp[k.index] += h;
      cm[k.index] -= h;
      sys.setCoordinates(sp, cp);
      sys.setCoordinates(sm, cm);
      sys.system().realize(sp, SimTK::Stage::Position);
      sys.system().realize(sm, SimTK::Stage::Position);
      const double d = (simbodyCost(sys, ik, o, sp) - simbodyCost(sys, ik, o, sm)) / (2 * h);
      const bool lo = c[k.index] <= k.lo + 1e-12, hi = c[k.index] >= k.hi - 1e-12;
      at_limit += lo || hi;
      const double violation = lo ? -d : hi ? d : std::abs(d);  // > 0: F decreases the allowed way
      worst = std::max(worst, violation / F);
      EXPECT_LE(violation, tol) << "frame " << f << " " << topo.coordinate_names[k.index]
                                << (lo   ? " at its lower limit"
                                    : hi ? " at its upper limit"
                                         : "")
                                << ": dF/dc = " << d << ", F = " << F;
    }
  }
  std::cout << "KKT with ranges: " << at_limit << " coordinates at a limit over " << frames
            << " frames, worst projected gradient " << worst << " F per rad\n";
  EXPECT_GT(at_limit, frames);  // the limits are in play
}

TEST(MarkerIk, RangesAreRespected) {
  const SomatoSystem& sys = human53();
  IkOptions opt;
  opt.joints = determinedJoints(sys);
  MarkerIk ik(sys, modelMarkerNames(sys.model()), opt);
  // Target: the right knee bent 0.3 rad beyond its limit (rz >= -110 deg) -- markers from
  // the model itself at that pose.
  const Topology& topo = sys.topology();
  const int knee = topo.findCoordinate("knee_r.rz");
  Eigen::VectorXd c = defaultCoordinates(sys.model(), topo);
  c[knee] = -110 * M_PI / 180 - 0.3;
  std::mt19937 rng(1);
  const Eigen::MatrixX3d o = observe(sys, ik, c, 0, rng);
  SimTK::State s = sys.makeDefaultState();
  const IkFrameResult r = ik.solveFrame(o, s);
  EXPECT_NE(r.status.code, StatusCode::NumericalFailure) << r.status.message;
  EXPECT_GT(r.ranges_active, 0);
  const Eigen::VectorXd got = sys.getCoordinates(s);
  EXPECT_GE(got[knee], -110 * M_PI / 180 - 1e-12);
  EXPECT_LT(got[knee], -100 * M_PI / 180);
  EXPECT_GT(r.max_error_m, 0.01);  // the markers below the knee cannot be reached
}

TEST(MarkerIk, BadFramesAndNames) {
  const SomatoSystem& sys = human53();
  std::vector<std::string> names = modelMarkerNames(sys.model());
  names.insert(names.begin() + 3, "NOT_A_MARKER");
  names.push_back("LTHIGH2");
  MarkerIk ik(sys, names);
  ASSERT_EQ(ik.unknownNames().size(), 2u);
  EXPECT_EQ(ik.unknownNames()[0], "NOT_A_MARKER");
  EXPECT_TRUE(ik.unobservedMarkers().empty());

  SimTK::State s = sys.makeDefaultState();
  const Eigen::VectorXd before = sys.getCoordinates(s);
  Eigen::MatrixX3d o = Eigen::MatrixX3d::Constant(names.size(), 3, std::nan(""));
  IkFrameResult r = ik.solveFrame(o, s);  // NaN-only frame
  EXPECT_EQ(r.status.code, StatusCode::NoData);
  EXPECT_EQ(r.markers_used, 0);
  EXPECT_NE(r.status.message.find("no usable marker"), std::string::npos);
  EXPECT_EQ((sys.getCoordinates(s) - before).norm(), 0);

  // Only the four pelvis markers: the pelvis is determined, the rest is not.
  o = ik.markerPositions(s);
  for (int i = 0; i < o.rows(); ++i) {
    const std::string& n = names[i];
    if (n != "RASI" && n != "LASI" && n != "RPSI" && n != "LPSI")
      o.row(i).setConstant(std::nan(""));
  }
  r = ik.solveFrame(o, s);
  EXPECT_EQ(r.status.code, StatusCode::Underdetermined);
  EXPECT_EQ(r.markers_used, 4);
  EXPECT_NE(r.status.message.find("do not determine the pose"), std::string::npos)
      << r.status.message;
  EXPECT_NE(r.status.message.find("RFHD"), std::string::npos) << r.status.message;

  // Wrong size.
  EXPECT_THROW(ik.solveFrame(Eigen::MatrixX3d::Zero(3, 3), s), std::invalid_argument);

  // No name matches: an error naming the file's names.
  test::expectInputError(
      [&] {
        MarkerIk bad(sys, {"FOO", "BAR"});
      },
      {"none of the 2 marker names", "FOO, BAR", "human53"});
  // A motion file without any marker (e.g. a C3D with analog data only).
  test::expectInputError([&] { MarkerIk bad(sys, std::vector<std::string>{}); },
                         {"has no markers", "human53"});
  IkOptions opt;
  opt.weights["RKNEE"] = 2;
  opt.joints = {"knee_r", "vl_vagina_recti_r", "nope"};
  test::expectInputError([&] { MarkerIk bad(sys, names, opt); },
                         {"RKNEE", "no marker of that name", "virtual link", "nope"});
}

}  // namespace marker_ik_test
}  // namespace somato
