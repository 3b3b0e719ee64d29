// Tests of core/src/paths/wire_kinematics.cpp on hand-made pose geometry with closed-form answers
// (the Simbody-fed, randomised finite-difference and virtual-work tests are in
// tests/plugin/kinematics/test_kinematics.cpp).
#include <somato/core/paths/wire_kinematics.h>

#include "test_support.h"

#include <Eigen/Geometry>

namespace somato {
namespace wire_kinematics_test {

// Ground -> pin "elbow" about Z at the origin -> body "forearm"; a free "float" body.
Model elbow() {
  Model m;
  for (const char* n : {"forearm", "float"}) {
    Body b;
    b.name = n;
    b.mass_kg = 1;
    m.bodies.push_back(b);
  }
  Joint pin;
  pin.name = "elbow";
  pin.type = JointType::Pin;
  pin.parent = "ground";
  pin.child = "forearm";
  m.joints.push_back(pin);
  Joint fr;
  fr.name = "float";
  fr.type = JointType::Free;
  fr.parent = "ground";
  fr.child = "float";
  m.joints.push_back(fr);
  Wire w;  // flexor: from ground (humerus) over the elbow to the forearm
  w.name = "flexor";
  w.points = {{"ground", Vec3(0.02, 0.25, 0)}, {"forearm", Vec3(0.03, -0.04, 0)}};
  m.wires.push_back(w);
  Wire v;  // with a via-point on ground and one on the forearm
  v.name = "via";
  v.points = {{"ground", Vec3(-0.02, 0.2, 0.01)},
              {"ground", Vec3(-0.03, 0.02, 0)},
              {"forearm", Vec3(-0.02, -0.03, 0.0)},
              {"forearm", Vec3(-0.01, -0.2, 0.01)}};
  m.wires.push_back(v);
  Cartilage c;
  c.name = "pad";
  c.a = {"float", Vec3(0.1, 0, 0)};
  c.b = {"ground", Vec3(0, 0, 0)};
  m.cartilages.push_back(c);
  return m;
}

struct ElbowScene {
  Model model = elbow();
  Topology topo = buildTopology(model);
  WirePaths paths{model, topo};
  PoseGeometry pose;
  // Elbow angle theta; float body at p with orientation Rf.
  void set(double theta, const Vec3& p, const Mat3& Rf) {
    pose.resize(topo);
    pose.R_GL[0] = Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
    pose.p_GL_m[0].setZero();
    pose.dof_axis_G[0] = Vec3::UnitZ();
    pose.joint_origin_G_m[0].setZero();
    pose.R_GL[1] = Rf;
    pose.p_GL_m[1] = p;
    pose.joint_origin_G_m[1] = p;
    for (int a = 0; a < 3; ++a) {
      pose.dof_axis_G[1 + a] = Vec3::Unit(a);  // F = ground frame
      pose.dof_axis_G[4 + a] = Vec3::Unit(a);
    }
  }
};

TEST(StateWireKinematics, ClosedFormPinWire) {
  ElbowScene s;
  WireKinematicsData data(s.paths);
  for (double theta : {0.0, 0.4, 1.2, 2.0}) {
    s.set(theta, Vec3(0.3, 0.1, -0.2), Mat3::Identity());
    computeWireKinematics(s.paths, s.pose, data);
    const Mat3 R = Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
    const Vec3 A(0.02, 0.25, 0), B = R * Vec3(0.03, -0.04, 0);
    const double l = (B - A).norm();
    EXPECT_NEAR(data.length_m[0], l, 1e-15);
    const double dl = (B - A).dot(Vec3::UnitZ().cross(B)) / l;
    EXPECT_NEAR(data.J.coeff(0, 0), dl, 1e-15);
    // The flexor touches only the elbow DOF.
    EXPECT_EQ(s.paths.dofsOf(0), std::vector<int>{0});
    // Via-point wire: two segments on ground and forearm don't move; one spans the elbow.
    const Vec3 P1(-0.03, 0.02, 0), P2 = R * Vec3(-0.02, -0.03, 0.0);
    const Vec3 P0(-0.02, 0.2, 0.01), P3 = R * Vec3(-0.01, -0.2, 0.01);
    EXPECT_NEAR(data.length_m[1], (P1 - P0).norm() + (P2 - P1).norm() + (P3 - P2).norm(), 1e-15);
    EXPECT_NEAR(data.J.coeff(1, 0), (P2 - P1).normalized().dot(Vec3::UnitZ().cross(P2)), 1e-15);
  }
}

TEST(StateWireKinematics, FreeJointRotationAndTranslationColumns) {
  ElbowScene s;
  WireKinematicsData data(s.paths);
  const Mat3 Rf = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 p(0.3, 0.1, -0.2);
  s.set(0.5, p, Rf);
  computeWireKinematics(s.paths, s.pose, data);
  const Vec3 a = p + Rf * Vec3(0.1, 0, 0);         // cartilage point on the float body
  const Vec3 u = (Vec3::Zero() - a).normalized();  // segment direction a -> ground origin
  EXPECT_NEAR(data.length_m[2], a.norm(), 1e-15);
  // Only the float body's six DOFs: l = |0 - a|, dl = -u . da.
  EXPECT_EQ(s.paths.dofsOf(2), (std::vector<int>{1, 2, 3, 4, 5, 6}));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(data.J.coeff(2, 1 + k), -u.dot(Vec3::Unit(k).cross(a - p)), 1e-15);
    EXPECT_NEAR(data.J.coeff(2, 4 + k), -u.dot(Vec3::Unit(k)), 1e-15);
  }
  // l̇ = J u.
  Eigen::VectorXd qd(7);
  qd << 0.3, 0.1, -0.2, 0.5, 1.0, 2.0, -1.0;
  computeLengtheningSpeeds(qd, data);
  EXPECT_NEAR(data.lengthening_speed_m_per_s[2], (data.J * qd)[2], 1e-15);
  Eigen::VectorXd lengths(3);
  computeWireLengths(s.paths, s.pose, lengths);
  EXPECT_EQ(lengths, data.length_m);
}

TEST(StateWireKinematics, CoincidentPointsGiveFiniteJacobian) {
  ElbowScene s;
  s.model.wires[0].points[0].position_m = Vec3::Zero();
  s.model.wires[0].points[1].position_m = Vec3::Zero();  // both at the elbow centre
  WirePaths paths(s.model, s.topo);
  WireKinematicsData data(paths);
  s.set(0.3, Vec3::Zero(), Mat3::Identity());
  computeWireKinematics(paths, s.pose, data);
  EXPECT_EQ(data.length_m[0], 0.0);
  EXPECT_TRUE(Eigen::MatrixXd(data.J).allFinite());
}

TEST(StateWireKinematics, RowsAreWiresThenCartilagesAndUnknownBodyThrows) {
  ElbowScene s;
  EXPECT_EQ(s.paths.names(), (std::vector<std::string>{"flexor", "via", "pad"}));
  EXPECT_EQ(s.paths.jacobianPattern().rows(), 3);
  EXPECT_EQ(s.paths.jacobianPattern().cols(), 7);
  Model bad = s.model;
  bad.wires[0].points[1].body = "humerous";
  EXPECT_THROW(WirePaths(bad, s.topo), std::invalid_argument);
}

// The segment rule with exact lengths (r = 0): lengths, unit directions, dl/dp against central
// differences, the lengthening speed against the derivative of l along the points' velocities,
// and the per-point data of computeWireKinematics.
TEST(SegmentRule, ExactLengthsGradientsAndSpeeds) {
  const std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(0.1, 0.02, -0.01), Vec3(0.1, 0.02, -0.01),
                               Vec3(0.15, -0.05, 0.03)};  // a zero-length segment
  const std::vector<Vec3> v = {Vec3(0.3, 0, 0), Vec3(-0.1, 0.2, 0.05), Vec3(0, 0, 0.4),
                               Vec3(0.02, -0.3, 0.1)};
  const int n = static_cast<int>(p.size());
  std::vector<Vec3> u(n);
  std::vector<double> dist(n);
  const double l = computePathSegments(p.data(), n, 0.0, u.data(), dist.data());
  double ref = 0;
  for (int k = 0; k + 1 < n; ++k) ref += (p[k + 1] - p[k]).norm();
  EXPECT_DOUBLE_EQ(l, ref);
  EXPECT_NEAR(u[0].norm(), 1.0, 1e-15);
  EXPECT_EQ(u[1], Vec3::Zero());  // no direction for a zero-length segment
  EXPECT_EQ(dist[1], 0.0);
  EXPECT_EQ(u[n - 1], Vec3::Zero());
  EXPECT_EQ(dist[n - 1], 0.0);
  auto length = [&](const std::vector<Vec3>& q) {
    std::vector<Vec3> uu(n);
    std::vector<double> dd(n);
    return computePathSegments(q.data(), n, 0.0, uu.data(), dd.data());
  };
  for (int k : {0, 3}) {  // points whose segments all have a length
    for (int a = 0; a < 3; ++a) {
      std::vector<Vec3> qp = p, qm = p;
      qp[k][a] += 1e-7;
      qm[k][a] -= 1e-7;
      EXPECT_NEAR(lengthGradientAt(u.data(), n, k)[a], (length(qp) - length(qm)) / 2e-7, 1e-7) << k;
    }
  }
  // Speed: d/dt l(q + t w) at t = 0 on a path without a zero-length segment.
  const std::vector<Vec3> q = {p[0], p[1], p[3]}, w = {v[0], v[1], v[3]};
  std::vector<Vec3> uq(3), qp = q, qm = q;
  std::vector<double> dq(3);
  computePathSegments(q.data(), 3, 0.0, uq.data(), dq.data());
  const double h = 1e-7;
  for (int k = 0; k < 3; ++k) {
    qp[k] += h * w[k];
    qm[k] -= h * w[k];
  }
  const double fd = (computePathSegments(qp.data(), 3, 0.0, u.data(), dist.data()) -
                     computePathSegments(qm.data(), 3, 0.0, u.data(), dist.data())) /
                    (2 * h);
  EXPECT_NEAR(pathLengtheningSpeed(uq.data(), w.data(), 3), fd, 1e-7);

  // computeWireKinematics keeps every path's points and segments.
  ElbowScene s;
  s.set(0.4, Vec3(0.1, 0.2, 0.3), Eigen::AngleAxisd(0.5, Vec3(0.6, 0, 0.8)).toRotationMatrix());
  WireKinematicsData data(s.paths);
  computeWireKinematics(s.paths, s.pose, data);
  for (int i = 0; i < s.paths.size(); ++i) {
    const int b = s.paths.pointOffset(i), m = s.paths.pointOffset(i + 1) - b;
    ASSERT_EQ(m, static_cast<int>(s.paths.points(i).size()));
    double sum = 0;
    for (int k = 0; k < m; ++k) {
      const auto& pt = s.paths.points(i)[k];
      EXPECT_EQ(data.point_G_m[b + k], s.pose.pointInGround(pt.link, pt.p_L_m));
      sum += data.segment_length_m[b + k];
    }
    EXPECT_DOUBLE_EQ(sum, data.length_m[i]);
  }
}

// The contact form (r > 0): exact outside r, C1 at |d| = r, u the gradient of L everywhere.
TEST(SegmentRule, ContactRadiusGivesAC1Length) {
  const double r = kSegmentContactRadius_m;
  const Vec3 dir = Vec3(1, 2, -2) / 3;
  Vec3 u;
  double dist;
  auto L = [&](const Vec3& d) {
    Vec3 uu;
    double dd;
    return segmentLength(d, r, uu, dd);
  };
  EXPECT_DOUBLE_EQ(segmentLength(3 * r * dir, r, u, dist), 3 * r);
  EXPECT_NEAR((u - dir).norm(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(dist, 3 * r);
  EXPECT_DOUBLE_EQ(segmentLength(0.5 * r * dir, r, u, dist), 0.5 * r + 0.125 * r);
  EXPECT_NEAR((u - 0.5 * dir).norm(), 0.0, 1e-15);  // d / r: shorter than a unit vector
  EXPECT_DOUBLE_EQ(segmentLength(Vec3::Zero(), r, u, dist), 0.5 * r);
  EXPECT_EQ(u, Vec3::Zero());
  EXPECT_EQ(segmentLength(Vec3::Zero(), 0.0, u, dist), 0.0);
  EXPECT_EQ(u, Vec3::Zero());
  // Value and gradient continuous across |d| = r.
  const double e = 1e-9 * r;
  Vec3 u_in, u_out;
  const double l_in = segmentLength((r - e) * dir, r, u_in, dist);
  const double l_out = segmentLength((r + e) * dir, r, u_out, dist);
  EXPECT_NEAR(l_in, l_out, 3 * e);
  EXPECT_NEAR((u_in - u_out).norm(), 0.0, 1e-8);
  for (double f : {0.3, 0.9, 1.5}) {
    const Vec3 d = f * r * Vec3(0.6, -0.64, 0.48);
    segmentLength(d, r, u, dist);
    for (int a = 0; a < 3; ++a) {
      Vec3 dp = d, dm = d;
      const double h = 1e-6 * r;
      dp[a] += h;
      dm[a] -= h;
      EXPECT_NEAR(u[a], (L(dp) - L(dm)) / (2 * h), 1e-7) << f;
    }
  }
}

}  // namespace wire_kinematics_test
}  // namespace somato
