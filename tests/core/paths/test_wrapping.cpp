// Tests of core/src/paths/wrapping.cpp (the wrapped segment against closed forms: the sphere's
// great-circle arc, the cylinder's helix; the ellipsoid's discretised geodesic against the
// sphere and a 512-node path; quadrants) and of the pose-dependent paths of
// core/src/paths/wire_kinematics.cpp (conditional and moving points, wraps): J against central
// differences of the lengths on a hand-made two-pin pose, the sparsity pattern, the errors.
#include <somato/core/paths/wire_kinematics.h>

#include "test_support.h"
#include "wrap_leg_model.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

namespace somato {
namespace wrapping_test {

WrapShape shape(WrapSurface::Shape s, const Vec3& dims, const std::string& quadrant = "all") {
  WrapShape w;
  w.shape = s;
  w.dimensions_m = dims;
  EXPECT_TRUE(parseWrapQuadrant(quadrant, w.quadrant_axis, w.quadrant_sign)) << quadrant;
  return w;
}

double wrappedLength(const WrapSegment& w, const Vec3& p, const Vec3& q) {
  return (w.t1_S_m - p).norm() + w.surface_length_m + (q - w.t2_S_m).norm();
}

// The sphere: l = sqrt(|P|^2 - r^2) + sqrt(|Q|^2 - r^2) + r (angle(P, Q) - acos(r/|P|) -
// acos(r/|Q|)); tangent points on the sphere with the straight parts perpendicular to the radius.
TEST(Wrapping, SphereIsTheGreatCircleArc) {
  const double r = 0.05;
  const WrapShape s = shape(WrapSurface::Shape::Sphere, Vec3(r, 0, 0));
  const Vec3 p(0.02, 0.12, -0.03), q(0.01, -0.15, 0.04);
  const WrapSegment w = wrapSegment(s, p, q);
  ASSERT_EQ(w.status, WrapStatus::Intersecting);
  const double gamma = std::acos(p.normalized().dot(q.normalized()));
  const double theta = gamma - std::acos(r / p.norm()) - std::acos(r / q.norm());
  const double l = std::sqrt(p.squaredNorm() - r * r) + std::sqrt(q.squaredNorm() - r * r) + r * theta;
  EXPECT_NEAR(wrappedLength(w, p, q), l, 1e-14);
  EXPECT_NEAR(w.surface_length_m, r * theta, 1e-14);
  for (const Vec3& t : {w.t1_S_m, w.t2_S_m}) EXPECT_NEAR(t.norm(), r, 1e-15);
  EXPECT_NEAR((w.t1_S_m - p).dot(w.t1_S_m), 0.0, 1e-15);
  EXPECT_NEAR((q - w.t2_S_m).dot(w.t2_S_m), 0.0, 1e-15);
  // Misses: no wrap; a point inside: no wrap.
  EXPECT_EQ(wrapSegment(s, Vec3(0.1, 0.1, 0), Vec3(0.1, -0.1, 0)).status, WrapStatus::None);
  EXPECT_EQ(wrapSegment(s, Vec3(0.0, 0.04, 0), q).status, WrapStatus::None);
}

// The cylinder (axis Z, infinite): unrolled, a straight line: l = sqrt(H^2 + dz^2) with H the
// planar wrap's length; the tangent points at the heights where the helix meets them.
TEST(Wrapping, CylinderIsTheHelix) {
  const double r = 0.03;
  const WrapShape s = shape(WrapSurface::Shape::Cylinder, Vec3(r, 0.5, 0));
  const Vec3 p(0.02, 0.1, -0.05), q(-0.01, -0.12, 0.09);
  const WrapSegment w = wrapSegment(s, p, q);
  ASSERT_EQ(w.status, WrapStatus::Intersecting);
  const Eigen::Vector2d p2 = p.head<2>(), q2 = q.head<2>();
  const double gamma = std::acos(p2.normalized().dot(q2.normalized()));
  const double theta = gamma - std::acos(r / p2.norm()) - std::acos(r / q2.norm());
  const double H = std::sqrt(p2.squaredNorm() - r * r) + std::sqrt(q2.squaredNorm() - r * r) + r * theta;
  const double dz = q.z() - p.z();
  EXPECT_NEAR(wrappedLength(w, p, q), std::sqrt(H * H + dz * dz), 1e-14);
  for (const Vec3& t : {w.t1_S_m, w.t2_S_m}) EXPECT_NEAR(t.head<2>().norm(), r, 1e-15);
  // The helix's constant pitch: rise per unrolled length is dz / H on every part.
  const double h1 = std::sqrt((w.t1_S_m - p).head<2>().squaredNorm());
  EXPECT_NEAR((w.t1_S_m.z() - p.z()) / h1, dz / H, 1e-12);
  EXPECT_NEAR((w.t2_S_m.z() - w.t1_S_m.z()) / (r * theta), dz / H, 1e-12);
}

// Quadrants pick the side: the sphere's wrap goes round +y or -y as asked (the long way when
// that is the other side); a cylinder wrap is forced on a segment that misses the cylinder on
// the wrong side.
TEST(Wrapping, QuadrantsChooseTheSide) {
  const double r = 0.05;
  const Vec3 p(0.12, 0.01, 0), q(-0.12, 0.02, 0);  // passes near the centre, slightly at +y
  for (const char* quad : {"+y", "-y"}) {
    const WrapSegment w = wrapSegment(shape(WrapSurface::Shape::Sphere, Vec3(r, 0, 0), quad), p, q);
    ASSERT_EQ(w.status, WrapStatus::Intersecting) << quad;
    const double sign = quad[0] == '+' ? 1 : -1;
    EXPECT_GT(sign * (w.t1_S_m + w.t2_S_m).y(), 0) << quad;
  }
  const WrapSegment all = wrapSegment(shape(WrapSurface::Shape::Sphere, Vec3(r, 0, 0)), p, q);
  const WrapSegment minus = wrapSegment(shape(WrapSurface::Shape::Sphere, Vec3(r, 0, 0), "-y"), p, q);
  EXPECT_GT((all.t1_S_m + all.t2_S_m).y(), 0);  // the shorter side
  EXPECT_GT(minus.surface_length_m, all.surface_length_m);

  const WrapShape cyl = shape(WrapSurface::Shape::Cylinder, Vec3(0.03, 0, 0), "+x");
  const Vec3 a(-0.05, 0.1, 0.01), b(-0.06, -0.1, -0.02);  // misses the cylinder at x < 0
  EXPECT_EQ(wrapSegment(shape(WrapSurface::Shape::Cylinder, Vec3(0.03, 0, 0)), a, b).status,
            WrapStatus::None);
  const Vec3 a2(0.05, 0.1, 0.01);  // one point on the allowed side, the line passes at x < 0
  const WrapSegment w = wrapSegment(cyl, a2, Vec3(-0.2, -0.1, -0.02));
  EXPECT_EQ(w.status, WrapStatus::Forced);
  EXPECT_GT(w.t1_S_m.x() + w.t2_S_m.x(), 0);
  EXPECT_EQ(wrapSegment(cyl, Vec3(0.05, 0.1, 0), Vec3(0.06, -0.1, 0)).status, WrapStatus::None);
  int axis = 0, sign = 0;
  EXPECT_FALSE(parseWrapQuadrant("+w", axis, sign));
  EXPECT_TRUE(parseWrapQuadrant("x", axis, sign));
  EXPECT_EQ(axis, 0);
  EXPECT_EQ(sign, 1);
}

// The ellipsoid's discretised geodesic: a sphere-shaped ellipsoid against the great circle
// (the discretisation's error bound, kEllipsoidGeodesicNodes), a general one against the same
// path with 512 nodes, its tangency (its end nodes are constrained to the tangent cones'
// contact curves) and its length's gradient by the end points against central differences.
TEST(Wrapping, EllipsoidGeodesicAccuracy) {
  const double r = 0.05;
  const Vec3 p(0.02, 0.12, -0.03), q(0.01, -0.15, 0.04);
  const WrapSegment ws = wrapSegment(shape(WrapSurface::Shape::Sphere, Vec3(r, 0, 0)), p, q);
  const WrapSegment we = wrapSegment(shape(WrapSurface::Shape::Ellipsoid, Vec3(r, r, r)), p, q);
  ASSERT_EQ(we.status, WrapStatus::Intersecting);
  EXPECT_TRUE(we.anchored_at_ends);
  const double theta = ws.surface_length_m / r;
  const double bound = std::pow(theta / (kEllipsoidGeodesicNodes - 1), 2) / 24;
  const double rel = std::abs(wrappedLength(we, p, q) - wrappedLength(ws, p, q)) / ws.surface_length_m;
  EXPECT_LT(rel, 1.2 * bound);
  EXPECT_GT(rel, 0.5 * bound);  // the chord error, not something else
  EXPECT_LT((we.t1_S_m - ws.t1_S_m).norm(), 1e-9);
  EXPECT_LT((we.dl_dp_S - ws.dl_dp_S).norm(), 1e-5);

  const WrapShape e = shape(WrapSurface::Shape::Ellipsoid, Vec3(0.04, 0.07, 0.05));
  const Vec3 a(0.05, 0.12, -0.04), b(-0.01, -0.13, 0.05);
  const WrapSegment w64 = wrapSegment(e, a, b), w512 = wrapEllipsoid(e, a, b, 512);
  ASSERT_EQ(w64.status, WrapStatus::Intersecting);
  const double l64 = wrappedLength(w64, a, b), l512 = wrappedLength(w512, a, b);
  EXPECT_LT(std::abs(l64 - l512) / w512.surface_length_m, 3e-6);
  EXPECT_GT(l64, (b - a).norm());
  const Vec3 d2 = e.dimensions_m.cwiseProduct(e.dimensions_m).cwiseInverse();
  for (const WrapSegment* w : {&w64, &w512}) {
    for (const Vec3& t : {w->t1_S_m, w->t2_S_m})
      EXPECT_NEAR(t.dot(d2.cwiseProduct(t)), 1.0, 1e-12);
    EXPECT_LT(std::abs((w->t1_S_m - a).normalized().dot(d2.cwiseProduct(w->t1_S_m).normalized())),
              1e-12);
    EXPECT_LT(std::abs((b - w->t2_S_m).normalized().dot(d2.cwiseProduct(w->t2_S_m).normalized())),
              1e-12);
  }
  // dl/dp and dl/dq by central differences of the minimised length.
  const double h = 1e-6;
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    const Vec3 dk = h * Vec3::Unit(k);
    const double fp = (wrappedLength(wrapSegment(e, a + dk, b), a + dk, b) -
                       wrappedLength(wrapSegment(e, a - dk, b), a - dk, b)) / (2 * h);
    const double fq = (wrappedLength(wrapSegment(e, a, b + dk), a, b + dk) -
                       wrappedLength(wrapSegment(e, a, b - dk), a, b - dk)) / (2 * h);
    worst = std::max({worst, std::abs(fp - w64.dl_dp_S[k]), std::abs(fq - w64.dl_dq_S[k])});
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_THROW(wrapSegment(shape(WrapSurface::Shape::Torus, Vec3(0.01, 0.05, 0)), a, b),
               std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Pose-dependent paths on the two-pin leg (wrap_leg_model.h).
Model leg() { return test::wrapLegModel(); }

struct LegPose {
  PoseGeometry pose;
  void set(const Topology& topo, double knee, double ankle) {
    pose.resize(topo);
    const Mat3 Rs = Eigen::AngleAxisd(knee, Vec3::UnitZ()).toRotationMatrix();
    pose.R_GL[0] = Rs;
    pose.p_GL_m[0].setZero();
    pose.dof_axis_G[0] = Vec3::UnitZ();
    pose.joint_origin_G_m[0].setZero();
    pose.R_GL[1] = Rs * Eigen::AngleAxisd(ankle, Vec3::UnitX()).toRotationMatrix();
    pose.p_GL_m[1] = Rs * Vec3(0, -0.4, 0);
    pose.dof_axis_G[1] = Rs * Vec3::UnitX();
    pose.joint_origin_G_m[1] = pose.p_GL_m[1];
    pose.coordinate_values[topo.findCoordinate("knee.angle")] = knee;
    pose.coordinate_values[topo.findCoordinate("ankle.angle")] = ankle;
  }
};

WrapSurface surface(const std::string& name, const std::string& body, WrapSurface::Shape s,
                    const Vec3& dims, const Vec3& pos, const Vec3& rot = Vec3::Zero(),
                    const std::string& quadrant = "all") {
  return test::wrapSurface(name, body, s, dims, pos, rot, quadrant);
}

/// A wire from ground over the knee to the foot, wrapping `surf` (on the shank).
Wire wrappedWire(const std::string& name, const std::string& surf) {
  Wire w;
  w.name = name;
  w.points = {{"ground", Vec3(0.06, 0.2, 0.01)}, {"foot", Vec3(0.05, -0.1, 0.03)}};
  w.wraps.push_back({surf, -1, -1});
  return w;
}

/// Central differences of every path's length by each pin angle against J, at poses away
/// from switches; returns the largest error (m/rad). Also checks lengths-only == kinematics.
double jacobianError(const Model& m, const std::vector<std::pair<double, double>>& poses,
                     double h = 1e-6) {
  const Topology topo = buildTopology(m);
  const WirePaths paths(m, topo);
  WireKinematicsData data(paths);
  LegPose lp;
  Eigen::VectorXd lp_len(paths.size()), lm_len(paths.size()), lengths(paths.size());
  double worst = 0;
  for (const auto& [a, b] : poses) {
    lp.set(topo, a, b);
    computeWireKinematics(paths, lp.pose, data);
    computeWireLengths(paths, lp.pose, lengths);
    EXPECT_EQ(lengths, data.length_m);
    const Eigen::MatrixXd J(data.J);
    for (int d = 0; d < 2; ++d) {
      const double ap = a + (d == 0 ? h : 0), bp = b + (d == 1 ? h : 0);
      const double am = a - (d == 0 ? h : 0), bm = b - (d == 1 ? h : 0);
      lp.set(topo, ap, bp);
      computeWireLengths(paths, lp.pose, lp_len);
      lp.set(topo, am, bm);
      computeWireLengths(paths, lp.pose, lm_len);
      const Eigen::VectorXd fd = (lp_len - lm_len) / (2 * h);
      for (int i = 0; i < paths.size(); ++i) {
        worst = std::max(worst, std::abs(fd[i] - J(i, d)));
        EXPECT_NEAR(fd[i], J(i, d), 1e-7) << paths.names()[i] << " dof " << d << " pose " << a
                                          << " " << b;
      }
    }
  }
  return worst;
}

const std::vector<std::pair<double, double>> kPoses = {
    {0.0, 0.0}, {0.15, -0.2}, {-0.2, 0.3}, {0.3, 0.25}, {-0.1, -0.35}};

TEST(PoseDependentPaths, WrapJacobiansMatchFiniteDifferences) {
  using S = WrapSurface::Shape;
  Model m = leg();
  m.wrap_surfaces = {surface("ball", "shank", S::Sphere, Vec3(0.04, 0, 0), Vec3(0.03, -0.2, 0)),
                     surface("drum", "shank", S::Cylinder, Vec3(0.035, 0.2, 0), Vec3(0.03, -0.2, 0),
                             Vec3(0.3, 0.2, 0)),
                     surface("egg", "shank", S::Ellipsoid, Vec3(0.05, 0.08, 0.04),
                             Vec3(0.03, -0.2, 0), Vec3(0.1, 0.2, 0.3)),
                     surface("drum_far", "shank", S::Cylinder, Vec3(0.03, 0.2, 0),
                             Vec3(0.11, -0.2, 0), Vec3::Zero(), "+x"),
                     surface("low", "foot", S::Sphere, Vec3(0.04, 0, 0), Vec3(0.03, 0, 0)),
                     surface("ball_plus", "shank", S::Sphere, Vec3(0.04, 0, 0),
                             Vec3(0.06, -0.2, 0), Vec3::Zero(), "+z")};
  for (const char* s : {"ball", "drum", "egg", "drum_far", "ball_plus"})
    m.wires.push_back(wrappedWire(std::string("over_") + s, s));
  // Two wraps on one wire, each over its own range: points 0..1 and 1..2.
  Wire two;
  two.name = "two_wraps";
  two.points = {{"ground", Vec3(0.06, 0.2, 0.01)}, {"shank", Vec3(0.05, -0.3, 0.0)},
                {"foot", Vec3(0.05, -0.1, 0.03)}};
  two.wraps = {{"ball", 0, 1}, {"low", 1, 2}};
  m.wires.push_back(two);
  const double err = jacobianError(m, kPoses);
  EXPECT_LT(err, 1e-7);
  std::printf("wrapped paths: largest |J - central difference| = %.3g m/rad\n", err);
  // Every wrap is taken at the default pose (two tangent points per wrap).
  const Topology topo = buildTopology(m);
  const WirePaths paths(m, topo);
  WireKinematicsData data(paths);
  LegPose lp;
  lp.set(topo, 0.0, 0.0);
  computeWireKinematics(paths, lp.pose, data);
  for (int i = 0; i < paths.size(); ++i) {
    EXPECT_TRUE(paths.poseDependent(i));
    EXPECT_EQ(data.point_count[i], static_cast<int>(paths.points(i).size() + 2 * m.wires[i].wraps.size()))
        << paths.names()[i];
    // Tangent points are on the shank (link 0), at their stored frame positions.
    const int o = paths.pointOffset(i);
    EXPECT_EQ(data.point_link[o + 1], 0);
    EXPECT_LT((lp.pose.pointInGround(0, data.point_L_m[o + 1]) - data.point_G_m[o + 1]).norm(), 1e-15);
    EXPECT_EQ(data.segment_u_G[o + 1], Vec3::Zero());  // over the surface: no J term
    double sum = 0;
    for (int k = 0; k < data.point_count[i]; ++k) sum += data.segment_length_m[o + k];
    EXPECT_NEAR(sum, data.length_m[i], 1e-15);
  }
  // The sign constraint: "+x" wraps round the far side of a cylinder the wire misses on -x.
  const int far = m.findWire("over_drum_far");
  const int of = paths.pointOffset(far);
  EXPECT_GT(data.length_m[far], (data.point_G_m[of + 3] - data.point_G_m[of]).norm() + 0.01);
  for (int k : {1, 2}) EXPECT_GT(data.point_G_m[of + k].x(), 0.11);  // the drum's +x side
}

TEST(PoseDependentPaths, ConditionalAndMovingPoints) {
  Model m = leg();
  Wire w;
  w.name = "cond_moving";
  AttachmentPoint cond("shank", Vec3(0.09, -0.15, 0.01));
  cond.condition_coordinate = "knee.angle";
  cond.condition_min = 0.05;
  cond.condition_max = 0.25;
  AttachmentPoint mov("shank", Vec3(0.07, -0.3, 0.0));
  mov.moving = MovingPoint{};
  mov.moving->coordinate = {"knee.angle", "ankle.angle", ""};
  mov.moving->function[0] = ScalarFunction::polynomial({-0.03, 0.02, 0.07});
  mov.moving->function[1] = ScalarFunction::naturalCubicSpline({-1, 0, 1}, {-0.33, -0.3, -0.28});
  w.points = {{"ground", Vec3(0.06, 0.2, 0.01)}, cond, mov, {"foot", Vec3(0.05, -0.1, 0.03)}};
  m.wires.push_back(w);
  // A wire from ground to the shank whose shank point moves with the ANKLE angle: a column
  // the per-link part never touches.
  Wire v;
  v.name = "ankle_driven";
  AttachmentPoint mv("shank", Vec3(0.05, -0.2, 0));
  mv.moving = MovingPoint{};
  mv.moving->coordinate = {"ankle.angle", "", ""};
  mv.moving->function[0] = ScalarFunction::linear(0.03, 0.05);
  v.points = {{"ground", Vec3(0.06, 0.2, 0.01)}, mv};
  m.wires.push_back(v);
  // Poses with the knee away from the condition's switches at 0.05 and 0.25.
  const std::vector<std::pair<double, double>> poses = {
      {0.0, 0.1}, {0.15, -0.2}, {-0.2, 0.3}, {0.3, 0.25}, {0.2, -0.35}};
  const double err = jacobianError(m, poses);
  EXPECT_LT(err, 1e-7);
  std::printf("conditional and moving points: largest |J - central difference| = %.3g m/rad\n",
              err);
  const Topology topo = buildTopology(m);
  const WirePaths paths(m, topo);
  EXPECT_EQ(paths.dofsOf(1), (std::vector<int>{0, 1}));  // knee (the link) and ankle (the term)
  WireKinematicsData data(paths);
  LegPose lp;
  for (double knee : {0.0, 0.15}) {
    lp.set(topo, knee, 0.1);
    computeWireKinematics(paths, lp.pose, data);
    EXPECT_EQ(data.point_count[0], knee == 0.0 ? 3 : 4);
    const int o = paths.pointOffset(0);
    const int k = knee == 0.0 ? 1 : 2;  // the moving point
    const Vec3 expect(0.07 + 0.02 * knee - 0.03 * knee * knee,
                      mov.moving->function[1].value(0.1), 0.0);
    EXPECT_LT((data.point_L_m[o + k] - expect).norm(), 1e-15);
    EXPECT_EQ(paths.points(0)[2].p_L_m, mov.position_m);
  }
  // The ankle term of the ankle-driven wire: dl/dq = u_last . R_GS e_x * 0.03.
  lp.set(topo, 0.2, 0.4);
  computeWireKinematics(paths, lp.pose, data);
  const int o = paths.pointOffset(1);
  const Vec3 u = data.segment_u_G[o];
  EXPECT_NEAR(data.J.coeff(1, 1), u.dot(lp.pose.R_GL[0].col(0)) * 0.03, 1e-15);
  EXPECT_NEAR(data.coordinate_term_dl_m[paths.coordinateTermOffset(1)], data.J.coeff(1, 1), 1e-15);
  EXPECT_EQ(paths.coordinateTermDof(paths.coordinateTermOffset(1)), 1);
}

TEST(PoseDependentPaths, BadInputsNameTheWire) {
  using S = WrapSurface::Shape;
  auto build = [](const Model& m) { WirePaths(m, buildTopology(m)); };
  Model m = leg();
  m.wrap_surfaces = {surface("donut", "shank", S::Torus, Vec3(0.01, 0.05, 0), Vec3::Zero()),
                     surface("drum", "shank", S::Cylinder, Vec3(0.03, 0.1, 0), Vec3::Zero(),
                             Vec3::Zero(), "+z"),
                     surface("ball", "shank", S::Sphere, Vec3(-0.03, 0, 0), Vec3::Zero()),
                     surface("odd", "shank", S::Sphere, Vec3(0.03, 0, 0), Vec3::Zero(),
                             Vec3::Zero(), "up"),
                     surface("good", "shank", S::Sphere, Vec3(0.03, 0, 0), Vec3::Zero())};
  Model a = m;
  a.wires = {wrappedWire("w1", "donut")};
  test::expectInputError([&] { build(a); }, {"w1", "donut", "torus", "not supported"});
  a.wires = {wrappedWire("w2", "drum")};
  test::expectInputError([&] { build(a); }, {"w2", "drum", "along the cylinder's axis"});
  a.wires = {wrappedWire("w3", "ball")};
  test::expectInputError([&] { build(a); }, {"w3", "ball", "dimensions"});
  a.wires = {wrappedWire("w4", "odd")};
  test::expectInputError([&] { build(a); }, {"w4", "odd", "quadrant 'up'"});
  a.wires = {wrappedWire("w5", "dram")};
  test::expectInputError([&] { build(a); }, {"w5", "unknown wrap surface 'dram'"});
  a.wires = {wrappedWire("w6", "drum")};
  a.wires[0].wraps[0] = {"good", 1, 5};
  test::expectInputError([&] { build(a); }, {"w6", "range 1 5"});
  Wire c = wrappedWire("w7", "ball");
  c.wraps.clear();
  c.points[1].condition_coordinate = "knee.angel";
  a.wires = {c};
  test::expectInputError([&] { build(a); }, {"w7", "point 2", "unknown coordinate 'knee.angel'"});
}

}  // namespace wrapping_test
}  // namespace somato
