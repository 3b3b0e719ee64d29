// Tests of core/src/model/scale.cpp: default-pose geometry of a scaled model (marker distances,
// joint centres, points on virtual links) against the factors, masses and inertias against the
// formulas of scale.h, slack / rest lengths against the path-length ratio, round trip through
// the model writer, and the errors.
#include <somato/core/model/model_xml.h>
#include <somato/core/model/scale.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/retarget.h>

#include "random_model.h"
#include "test_support.h"

#include <random>

namespace somato {
namespace scale_test {

// Ground positions of named points at the default pose.
struct DefaultPose {
  explicit DefaultPose(const Model& m) : topo(buildTopology(m)) {
    linkPoses(topo, defaultCoordinates(m, topo), R, p);
  }
  Vec3 ground(const std::string& body, const Vec3& p_B) const {
    const int l = topo.findLink(body);
    return l < 0 ? p_B : Vec3(p[l] + R[l] * p_B);
  }
  // The position of a ground point in a link's frame.
  Vec3 local(const std::string& body, const Vec3& p_G) const {
    const int l = topo.findLink(body);
    return l < 0 ? p_G : Vec3(R[l].transpose() * (p_G - p[l]));
  }
  Topology topo;
  std::vector<Mat3> R;
  std::vector<Vec3> p;
};

const Model& human53() {
  static const Model m = loadModel(test::modelPath("human53.xml"));
  return m;
}

TEST(Scale, UniformFactorScalesEveryDistanceMassInertiaAndLength) {
  const Model& m = human53();
  const double s = 1.07, mass = 80.0;
  ScaleFactors f;
  for (const Body& b : m.bodies) f[b.name] = Vec3::Constant(s);
  ScaleOptions opt;
  opt.mass_kg = mass;
  const Model out = scaleModel(m, f, opt);
  EXPECT_TRUE(validate(out).empty());
  EXPECT_NEAR(totalMass(out), mass, 1e-12);
  const double k = mass / totalMass(m);

  // Every pairwise marker distance at the default pose scales by s.
  const DefaultPose a(m), b(out);
  ASSERT_GE(m.markers.size(), 30u);
  double worst = 0;
  for (size_t i = 0; i < m.markers.size(); ++i)
    for (size_t j = i + 1; j < m.markers.size(); ++j) {
      const Marker &mi = m.markers[i], &mj = m.markers[j];
      const double d0 =
          (a.ground(mi.body, mi.position_m) - a.ground(mj.body, mj.position_m)).norm();
      const Marker &ni = out.markers[i], &nj = out.markers[j];
      const double d1 =
          (b.ground(ni.body, ni.position_m) - b.ground(nj.body, nj.position_m)).norm();
      worst = std::max(worst, std::abs(d1 - s * d0));
    }
  EXPECT_LT(worst, 1e-12);

  for (size_t i = 0; i < m.bodies.size(); ++i) {
    EXPECT_NEAR(out.bodies[i].mass_kg, k * m.bodies[i].mass_kg, 1e-12);
    EXPECT_LT(
        (out.bodies[i].inertia_com_B_kgm2 - k * s * s * m.bodies[i].inertia_com_B_kgm2).norm(),
        1e-14);
    EXPECT_LT((out.bodies[i].com_B_m - s * m.bodies[i].com_B_m).norm(), 1e-15);
  }
  // Slack and rest lengths: the ratio of the default path lengths, which is s.
  int slack = 0, rest = 0;
  const std::vector<double> l0 = defaultPathLengths(m), l1 = defaultPathLengths(out);
  for (size_t i = 0; i < m.wires.size(); ++i) {
    EXPECT_NEAR(l1[i], s * l0[i], 1e-12);
    if (!m.wires[i].slack_length_m) {
      EXPECT_FALSE(out.wires[i].slack_length_m);
      continue;
    }
    ++slack;
    EXPECT_NEAR(*out.wires[i].slack_length_m, s * *m.wires[i].slack_length_m, 1e-12);
  }
  for (size_t i = 0; i < m.cartilages.size(); ++i)
    if (m.cartilages[i].rest_length_m) {
      ++rest;
      EXPECT_NEAR(*out.cartilages[i].rest_length_m, s * *m.cartilages[i].rest_length_m, 1e-12);
    }
  EXPECT_GT(slack, 100);
  EXPECT_GT(rest, 10);
  // Max force not scaled unless asked.
  for (size_t i = 0; i < m.wires.size(); ++i)
    EXPECT_EQ(out.wires[i].max_isometric_force_N, m.wires[i].max_isometric_force_N);

  // Round trip through the writer and reader, and the file passes the consistency rules.
  const Model back = parseModel(writeModel(out), "scaled.xml");
  EXPECT_EQ(writeModel(back), writeModel(out));
  EXPECT_TRUE(validate(back).empty());
}

TEST(Scale, FibreAndTendonLengthsFollowTheirMusculotendonUnit) {
  // Two muscles given Hill-type lengths (one with a coupled tendon); every body scaled per axis
  // (1.1, 1.2, 0.9), so the unit ratio depends on each unit's direction: each length is
  // multiplied by (muscle wire + its coupled tendons) after / before at the default pose.
  Model m = human53();
  std::vector<int> given;
  for (size_t i = 0; i < m.wires.size() && given.size() < 2; ++i) {
    Wire& w = m.wires[i];
    if (w.kind != WireKind::Muscle || w.name.find("_r") == std::string::npos) continue;
    bool has_tendon = false;
    for (const Wire& t : m.wires) has_tendon = has_tendon || t.muscle == w.name;
    if (!has_tendon && given.empty()) continue;  // the first one with a coupled tendon
    w.optimal_fiber_length_m = 0.08;
    w.tendon_slack_length_m = 0.2;
    given.push_back(static_cast<int>(i));
  }
  ASSERT_EQ(given.size(), 2u);
  ScaleFactors f;
  for (const Body& b : m.bodies) f[b.name] = Vec3(1.1, 1.2, 0.9);
  const Model out = scaleModel(m, f, {});
  const std::vector<double> l0 = defaultPathLengths(m), l1 = defaultPathLengths(out);
  for (int i : given) {
    double b = l0[i], a = l1[i];
    for (size_t t = 0; t < m.wires.size(); ++t)
      if (m.wires[t].muscle == m.wires[i].name) b += l0[t], a += l1[t];
    EXPECT_NEAR(*out.wires[i].optimal_fiber_length_m, 0.08 * a / b, 1e-14) << m.wires[i].name;
    EXPECT_NEAR(*out.wires[i].tendon_slack_length_m, 0.2 * a / b, 1e-14) << m.wires[i].name;
    EXPECT_GT(std::abs(a / b - 1), 0.01);  // the scaling did change the unit
  }
  const Model back = parseModel(writeModel(out), "scaled.xml");
  EXPECT_EQ(back.wires[given[0]].optimal_fiber_length_m, out.wires[given[0]].optimal_fiber_length_m);
}

TEST(Scale, PerAxisFactorOfOneBodyMovesItsJointCentresAndMarkersOnly) {
  const Model& m = human53();
  const Vec3 s(1.1, 1.2, 0.9);
  const Model out = scaleModel(m, {{"femur_r", s}});
  const DefaultPose a(m), b(out);
  auto centre = [](const DefaultPose& d, const Model& model, const std::string& joint) {
    const Joint& j = model.joints[model.findJoint(joint)];
    return d.ground(j.parent, j.parent_frame.position_m);
  };
  const Joint& knee = m.joints[m.findJoint("knee_r")];
  ASSERT_EQ(knee.parent, "femur_r");
  // Hip to knee: the knee centre in the femur frame scales per axis (the femur frame is
  // aligned with the world at the default pose, so the ground vector does too).
  const Vec3 hk0 = centre(a, m, "knee_r") - centre(a, m, "hip_r");
  const Vec3 hk1 = centre(b, out, "knee_r") - centre(b, out, "hip_r");
  EXPECT_LT((hk1 - s.cwiseProduct(hk0)).norm(), 1e-12);
  EXPECT_GT(hk0.norm(), 0.3);
  // Knee to ankle: unchanged (the tibia has no factor).
  const Vec3 ka0 = centre(a, m, "ankle_r") - centre(a, m, "knee_r");
  const Vec3 ka1 = centre(b, out, "ankle_r") - centre(b, out, "knee_r");
  EXPECT_LT((ka1 - ka0).norm(), 1e-12);
  // Markers: those on the femur scale per axis, the others stay.
  int on_femur = 0;
  for (size_t i = 0; i < m.markers.size(); ++i) {
    const Vec3 expected = m.markers[i].body == "femur_r"
                              ? Vec3(s.cwiseProduct(m.markers[i].position_m))
                              : m.markers[i].position_m;
    on_femur += m.markers[i].body == "femur_r";
    EXPECT_EQ(out.markers[i].position_m, expected) << m.markers[i].name;
  }
  EXPECT_GE(on_femur, 2);
  // Display geometry: a sphere's radius by the mean factor, a capsule's radius by the mean of
  // x and z and its half-length (local Y) by y; pose origins per axis.
  const Body& g0 = m.bodies[m.findBody("femur_r")];
  const Body& g1 = out.bodies[out.findBody("femur_r")];
  ASSERT_EQ(g0.geometry.size(), 2u);
  ASSERT_EQ(g0.geometry[1].shape, Geometry::Shape::Capsule);
  EXPECT_NEAR(g1.geometry[0].size_m[0], s.mean() * g0.geometry[0].size_m[0], 1e-15);
  EXPECT_NEAR(g1.geometry[1].size_m[0], 0.5 * (s[0] + s[2]) * g0.geometry[1].size_m[0], 1e-15);
  EXPECT_NEAR(g1.geometry[1].size_m[1], s[1] * g0.geometry[1].size_m[1], 1e-15);
  EXPECT_LT(
      (g1.geometry[1].pose.position_m - s.cwiseProduct(g0.geometry[1].pose.position_m)).norm(),
      1e-15);
  // Masses kept without a mass; the femur's inertia follows the principal-axis formula.
  EXPECT_NEAR(totalMass(out), totalMass(m), 1e-12);
  const Body& f0 = m.bodies[m.findBody("femur_r")];
  const Body& f1 = out.bodies[out.findBody("femur_r")];
  const Vec3 r2 =
      (0.5 * f0.inertia_com_B_kgm2.trace() - f0.inertia_com_B_kgm2.diagonal().array()).matrix() /
      f0.mass_kg;  // squared radii: C = m diag(r^2)
  const double m1 = f0.mass_kg;
  EXPECT_NEAR(f1.inertia_com_B_kgm2(0, 0), m1 * (s[1] * s[1] * r2[1] + s[2] * s[2] * r2[2]), 1e-12);
  EXPECT_NEAR(f1.inertia_com_B_kgm2(1, 1), m1 * (s[0] * s[0] * r2[0] + s[2] * s[2] * r2[2]), 1e-12);
  EXPECT_NEAR(f1.inertia_com_B_kgm2(2, 2), m1 * (s[0] * s[0] * r2[0] + s[1] * s[1] * r2[1]), 1e-12);
}

TEST(Scale, InertiaOfAScaledBoxIsTheScaledBoxsInertia) {
  // A solid box of half-extents a: I_xx = m (a_y^2 + a_z^2) / 3. Scaled per axis by s with mass
  // ratio k it is a box of half-extents s.a and mass k m.
  const Vec3 a(0.1, 0.2, 0.05), s(1.3, 0.8, 1.1);
  const double m = 2.0, k = 1.5;
  auto box = [](double mass, const Vec3& h) {
    return Vec3(mass * (h[1] * h[1] + h[2] * h[2]) / 3, mass * (h[0] * h[0] + h[2] * h[2]) / 3,
                mass * (h[0] * h[0] + h[1] * h[1]) / 3)
        .asDiagonal()
        .toDenseMatrix();
  };
  // Rotated box (off-diagonal inertia) scaled along the box's own axes: scaleInertia works in
  // the body axes, so check the aligned case exactly and the rotated one for symmetry and the
  // uniform limit.
  EXPECT_LT((scaleInertia(box(m, a), s, k) - box(k * m, s.cwiseProduct(a))).norm(), 1e-15);
  const Mat3 R = rotationFromVector(Vec3(0.3, -0.5, 0.7));
  const Mat3 I = R * box(m, a) * R.transpose();
  EXPECT_LT((scaleInertia(I, Vec3::Constant(1.2), k) - k * 1.44 * I).norm(), 1e-15);
  const Mat3 J = scaleInertia(I, s, k);
  EXPECT_LT((J - J.transpose()).norm(), 1e-16);
}

TEST(Scale, PointsOnVirtualLinksFollowTheBodyTheyHangFrom) {
  test::RandomModelSpec spec;
  spec.bodies = 7;
  spec.virtual_links = 5;
  const Model m = test::makeRandomModel(spec, 11);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.7, 1.4);
  ScaleFactors f;
  for (const Body& b : m.bodies) f[b.name] = Vec3(u(rng), u(rng), u(rng));
  const Model out = scaleModel(m, f);
  EXPECT_TRUE(validate(out).empty());
  const DefaultPose a(m), b(out);
  // The body a virtual link hangs from (up the chain).
  auto bodyOf = [&](std::string name) {
    while (m.findVirtualLink(name) >= 0) name = m.virtual_links[m.findVirtualLink(name)].parent;
    return name;
  };
  int checked = 0;
  for (size_t w = 0; w < m.wires.size(); ++w)
    for (size_t k = 0; k < m.wires[w].points.size(); ++k) {
      const AttachmentPoint& p0 = m.wires[w].points[k];
      if (m.findVirtualLink(p0.body) < 0) continue;
      const std::string body = bodyOf(p0.body);
      if (body == "ground") continue;
      const Vec3 in0 = a.local(body, a.ground(p0.body, p0.position_m));
      const AttachmentPoint& p1 = out.wires[w].points[k];
      const Vec3 in1 = b.local(body, b.ground(p1.body, p1.position_m));
      EXPECT_LT((in1 - f[body].cwiseProduct(in0)).norm(), 1e-12) << m.wires[w].name;
      ++checked;
    }
  EXPECT_GT(checked, 3);
}

TEST(Scale, MaxForceFollowsMassToTheTwoThirds) {
  const Model& m = human53();
  ScaleOptions opt;
  opt.mass_kg = 0.5 * totalMass(m);
  opt.scale_max_force = true;
  const Model out = scaleModel(m, {}, opt);
  int n = 0;
  for (size_t i = 0; i < m.wires.size(); ++i)
    if (m.wires[i].max_isometric_force_N) {
      EXPECT_NEAR(*out.wires[i].max_isometric_force_N,
                  std::pow(0.5, 2.0 / 3.0) * *m.wires[i].max_isometric_force_N, 1e-9);
      ++n;
    }
  EXPECT_GT(n, 100);
  // No factors: the geometry is unchanged.
  EXPECT_EQ(out.markers[3].position_m, m.markers[3].position_m);
}

TEST(Scale, RejectsUnknownBodiesBadFactorsAndBadMass) {
  const Model& m = human53();
  test::expectInputError(
      [&] {
        scaleModel(m, {{"femur_x", Vec3::Ones()}});
      },
      {"femur_x", "unknown body"});
  test::expectInputError(
      [&] {
        scaleModel(m, {{"femur_r", Vec3(1, 0, 1)}});
      },
      {"femur_r", "finite and > 0"});
  ScaleOptions opt;
  opt.mass_kg = -3;
  test::expectInputError([&] { scaleModel(m, {}, opt); }, {"mass", "> 0"});
}

}  // namespace scale_test
}  // namespace somato
