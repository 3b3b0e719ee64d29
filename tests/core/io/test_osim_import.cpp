// Tests of core/src/io/osim_import.cpp: OpenSim models imported into somato Models, checked
// against the numbers in the .osim files of ../shared/data/opensim and against small .osim
// texts written here (couplers, locked coordinates, joint types, malformed input).
#include <somato/core/io/osim_import.h>
#include <somato/core/model/model_xml.h>

#include "test_support.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

namespace somato {
namespace osim_import_test {

std::string dataFile(const std::string& dir, const std::string& file) {
  return dir + "/opensim/" + file;
}

// R = Rx(a) Ry(b) Rz(c) written out element by element (an oracle independent of the
// importer's Eigen::AngleAxis product).
Mat3 bodyFixedXYZ(double a, double b, double c) {
  Mat3 Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  Ry << std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b);
  Rz << std::cos(c), -std::sin(c), 0, std::sin(c), std::cos(c), 0, 0, 0, 1;
  return Rx * Ry * Rz;
}

// X_FM of a custom joint at coordinate values q (by name), by the Joint doc comment's formula.
Eigen::Isometry3d jointTransform(const Joint& j, const std::map<std::string, double>& q) {
  auto valueOf = [&](const TransformAxis& a) {
    return a.function.value(a.coordinate.empty() ? 0.0 : q.at(a.coordinate));
  };
  Mat3 R = Mat3::Identity();
  for (const TransformAxis& a : j.rotations)
    R = R * Eigen::AngleAxisd(valueOf(a), a.axis.normalized()).toRotationMatrix();
  Vec3 p = Vec3::Zero();
  for (const TransformAxis& a : j.translations) p += valueOf(a) * a.axis;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = p;
  return X;
}

Eigen::Isometry3d isometry(const FramePose& f) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = rotationFromVector(f.rotation_rad);
  X.translation() = f.position_m;
  return X;
}

struct Counts {
  size_t bodies, joints, coordinates, muscles, fixed, conditional, moving, surfaces, wraps, markers;
};

Counts countsOf(const Model& m) {
  Counts c{m.bodies.size(), m.joints.size(), 0, 0, 0, 0, 0, m.wrap_surfaces.size(), 0,
           m.markers.size()};
  for (const Joint& j : m.joints) c.coordinates += j.coordinates.size();
  for (const Wire& w : m.wires) {
    c.muscles += w.kind == WireKind::Muscle;
    c.wraps += w.wraps.size();
    for (const AttachmentPoint& p : w.points) {
      if (p.moving)
        ++c.moving;
      else if (!p.condition_coordinate.empty())
        ++c.conditional;
      else
        ++c.fixed;
    }
  }
  return c;
}

const Joint& joint(const Model& m, const std::string& name) {
  const int j = m.findJoint(name);
  EXPECT_GE(j, 0) << name;
  return m.joints.at(std::max(j, 0));
}
const Wire& wire(const Model& m, const std::string& name) {
  const int w = m.findWire(name);
  EXPECT_GE(w, 0) << name;
  return m.wires.at(std::max(w, 0));
}

// `s` with the first `from` replaced by `to` (which must be there).
void replaceOnce(std::string& s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
}

// A muscle's parameters, exactly as the file writes them.
void expectMuscle(const Wire& w, double F_N, double l_opt_m, double l_ts_m, double alpha_rad,
                  double v_max) {
  ASSERT_TRUE(w.max_isometric_force_N && w.optimal_fiber_length_m && w.tendon_slack_length_m &&
              w.pennation_angle_rad && w.max_contraction_velocity_per_s);
  EXPECT_EQ(*w.max_isometric_force_N, F_N);
  EXPECT_EQ(*w.optimal_fiber_length_m, l_opt_m);
  EXPECT_EQ(*w.tendon_slack_length_m, l_ts_m);
  EXPECT_EQ(*w.pennation_angle_rad, alpha_rad);
  EXPECT_EQ(*w.max_contraction_velocity_per_s, v_max);
}

// The 1-based line of the first occurrence of `needle` in a file (0 if absent).
int lineOf(const std::string& path, const std::string& needle) {
  std::ifstream in(path);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n)
    if (line.find(needle) != std::string::npos) return n;
  return 0;
}

TEST(OsimImport, CountsOfEverySharedModel) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  struct Case {
    const char* file;
    int version;
    Counts counts;
    size_t warnings;
  };
  // Counted in the files: e.g. gait2392: 288 PathPoint, 26 ConditionalPathPoint, 8
  // MovingPathPoint, 23 Coordinates, 12 joints, 92 Thelen2003Muscle, 39 Markers.
  const Case cases[] = {
      {"arm26_core_test/arm26_bounds.osim", 20300, {2, 2, 2, 6, 32, 0, 0, 4, 7, 2}, 1},
      {"arm26_core_test/arm26.osim", 30000, {2, 2, 2, 6, 32, 0, 0, 4, 7, 2}, 1},
      {"arm26_tutorial/arm26.osim", 40000, {2, 2, 2, 6, 32, 0, 0, 4, 7, 2}, 2},
      {"gait10dof18musc/subject01.osim", 40000, {12, 12, 10, 18, 48, 8, 4, 0, 0, 39}, 0},
      {"gait10dof18musc_SO_spring_core_test/subject01_adjusted_spring.osim",
       30000,
       {12, 12, 10, 18, 48, 8, 4, 0, 0, 39},
       11},
      {"gait2392_pipeline/subject01_simbody.osim",
       40000,
       {12, 12, 23, 92, 288, 26, 8, 0, 0, 39},
       0},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const OsimImport in = importOsim(dataFile(dir, c.file));
    EXPECT_EQ(in.version, c.version);
    const Counts n = countsOf(in.model);
    EXPECT_EQ(n.bodies, c.counts.bodies);
    EXPECT_EQ(n.joints, c.counts.joints);
    EXPECT_EQ(n.coordinates, c.counts.coordinates);
    EXPECT_EQ(n.muscles, c.counts.muscles);
    EXPECT_EQ(n.fixed, c.counts.fixed);
    EXPECT_EQ(n.conditional, c.counts.conditional);
    EXPECT_EQ(n.moving, c.counts.moving);
    EXPECT_EQ(n.surfaces, c.counts.surfaces);
    EXPECT_EQ(n.wraps, c.counts.wraps);
    EXPECT_EQ(n.markers, c.counts.markers);
    EXPECT_EQ(in.warnings.size(), c.warnings) << formatOsimReport(in);
    EXPECT_TRUE(validate(in.model).empty());
    EXPECT_EQ(in.model.source_file, dataFile(dir, c.file));
    // Every warning names its element and its line, and the line holds that element.
    for (const Diagnostic& d : in.warnings) {
      EXPECT_GT(d.line, 0) << d.str();
      EXPECT_FALSE(d.element.empty()) << d.str();
      EXPECT_FALSE(d.message.empty()) << d.str();
    }
  }
}

TEST(OsimImport, WarningsPointAtTheLeftOutElements) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const std::string path =
      dataFile(dir, "gait10dof18musc_SO_spring_core_test/subject01_adjusted_spring.osim");
  const OsimImport in = importOsim(path);
  std::map<std::string, const Diagnostic*> by_name;
  for (const Diagnostic& d : in.warnings) by_name[d.name] = &d;
  // The file's CoordinateLimitForce, 2 PointActuators, a TorqueActuator, 7 reserves.
  for (const auto& [element, name] : std::vector<std::pair<std::string, std::string>>{
           {"CoordinateLimitForce", "AnkleLimitSpringDamper"},
           {"PointActuator", "FX"},
           {"PointActuator", "FY"},
           {"TorqueActuator", "MZ"},
           {"CoordinateActuator", "hip_flexion_r_reserve"},
           {"CoordinateActuator", "lumbar_extension_reserve"}}) {
    ASSERT_TRUE(by_name.count(name)) << name;
    const Diagnostic& d = *by_name[name];
    EXPECT_EQ(d.element, element);
    EXPECT_EQ(d.line, lineOf(path, "<" + element + " name=\"" + name + "\""));
    EXPECT_NE(d.str().find(path + ":" + std::to_string(d.line)), std::string::npos) << d.str();
    EXPECT_NE(d.message.find("not imported"), std::string::npos);
  }
  const std::string report = formatOsimReport(in);
  EXPECT_NE(report.find("18 muscles"), std::string::npos) << report;
  EXPECT_NE(report.find("11 warning(s)"), std::string::npos) << report;
}

TEST(OsimImport, Gait2392Numbers) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const Model m = importOsim(dataFile(dir, "gait2392_pipeline/subject01_simbody.osim")).model;
  EXPECT_EQ(m.name, "subject01");
  EXPECT_NEAR(m.gravity_m_per_s2.y(), -9.80665, 1e-12);

  // knee_r: rotation about Z by knee_angle_r, translations x and y by scaled SIMM splines.
  const Joint& knee = joint(m, "knee_r");
  EXPECT_EQ(knee.type, JointType::Custom);
  ASSERT_EQ(knee.coordinates.size(), 1u);
  const JointCoordinate& c = knee.coordinates[0];
  EXPECT_EQ(c.name, "knee_angle_r");
  EXPECT_TRUE(c.rotational);
  EXPECT_EQ(knee.rotations[0].coordinate, "knee_angle_r");
  EXPECT_EQ(knee.rotations[0].axis, Vec3::UnitZ());
  const TransformAxis& tx = knee.translations[0];
  EXPECT_EQ(tx.coordinate, "knee_angle_r");
  EXPECT_EQ(tx.function.kind(), ScalarFunction::Kind::SimmSpline);
  EXPECT_DOUBLE_EQ(tx.function.scale(), 1.14724);
  const std::vector<double> x = {-2.0944,   -1.74533, -1.39626, -1.0472,  -0.698132, -0.349066,
                                 -0.174533, 0.197344, 0.337395, 0.490178, 1.52146,   2.0944};
  const std::vector<double> y = {-0.0032, 0.00179,   0.00411,   0.0041,    0.00212,   -0.001,
                                 -0.0031, -0.005227, -0.005435, -0.005574, -0.005435, -0.00525};
  EXPECT_EQ(tx.function.x(), x);
  EXPECT_EQ(tx.function.y(), y);
  // Through the knots, scaled.
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(tx.function.value(x[i]), 1.14724 * y[i], 1e-15);
  EXPECT_EQ(knee.translations[1].function.x().size(), 7u);

  // Frames: hip_r's parent frame is pelvis_offset at (-0.0724376, -0.0677245, 0.0855522).
  const Joint& hip = joint(m, "hip_r");
  EXPECT_EQ(hip.parent, "pelvis");
  EXPECT_EQ(hip.child, "femur_r");
  EXPECT_TRUE(hip.parent_frame.position_m.isApprox(
      Vec3(-0.072437600000000005, -0.067724500000000007, 0.085552199999999995)));
  ASSERT_EQ(hip.coordinates.size(), 3u);
  EXPECT_EQ(hip.coordinates[1].name, "hip_adduction_r");
  EXPECT_EQ(hip.rotations[1].axis, Vec3::UnitX());
  // ground_pelvis: 6 coordinates in transform order, the translations not rotational.
  const Joint& gp = joint(m, "ground_pelvis");
  ASSERT_EQ(gp.coordinates.size(), 6u);
  EXPECT_EQ(gp.coordinates[3].name, "pelvis_tx");
  EXPECT_FALSE(gp.coordinates[3].rotational);
  EXPECT_TRUE(gp.coordinates[0].rotational);
  // ankle_r's axis, normalised.
  const Vec3 a(-0.10501355, -0.17402245, 0.97912631999999999);
  EXPECT_TRUE(joint(m, "ankle_r").rotations[0].axis.isApprox(a.normalized(), 1e-15));

  // Muscles: med_gas_r.
  const Wire& g = wire(m, "med_gas_r");
  EXPECT_EQ(g.kind, WireKind::Muscle);
  expectMuscle(g, 1558, 0.059999999999999998, 0.39000000000000001, 0.29670596999999999, 10);
  ASSERT_EQ(g.points.size(), 3u);
  EXPECT_EQ(g.points[1].body, "femur_r");
  EXPECT_EQ(g.points[1].condition_coordinate, "knee_angle_r");
  EXPECT_TRUE(g.points[1].position_m.isApprox(
      Vec3(-0.034417200000000002, -0.46141992999999998, -0.02959879)));
  EXPECT_EQ(g.points[2].body, "calcn_r");

  // A body's mass and inertia (femur_r: 6 numbers xx yy zz xy xz yz).
  const Body& femur = m.bodies[m.findBody("femur_r")];
  EXPECT_DOUBLE_EQ(femur.mass_kg, 8.9840382299999995);
  EXPECT_DOUBLE_EQ(femur.com_B_m.y(), -0.1950308);
  EXPECT_DOUBLE_EQ(femur.inertia_com_B_kgm2(0, 0), 0.17022100000000001);
  EXPECT_DOUBLE_EQ(femur.inertia_com_B_kgm2(1, 1), 0.044621000000000001);
  EXPECT_DOUBLE_EQ(femur.inertia_com_B_kgm2(2, 2), 0.17950099999999999);
  EXPECT_EQ(femur.inertia_com_B_kgm2(0, 1), 0);

  // A marker.
  const Marker& heel = m.markers[m.findMarker("R.Heel")];
  EXPECT_EQ(heel.body, "calcn_r");
  EXPECT_TRUE(
      heel.position_m.isApprox(Vec3(-0.020342579999999999, 0.01725088, -0.0055813599999999996)));
}

TEST(OsimImport, Gait10dofMovingAndConditionalPoints) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  for (const char* file : {"gait10dof18musc/subject01.osim",
                           "gait10dof18musc_SO_spring_core_test/subject01_adjusted_spring.osim"}) {
    SCOPED_TRACE(file);
    const Model m = importOsim(dataFile(dir, file)).model;
    const Wire& rf = wire(m, "rect_fem_r");
    ASSERT_EQ(rf.points.size(), 3u);
    // ConditionalPathPoint rect_fem_r-P2: knee_angle_r in [-2.61799, -1.45997].
    EXPECT_EQ(rf.points[1].condition_coordinate, "knee_angle_r");
    EXPECT_NEAR(rf.points[1].condition_min, -2.61799, 1e-5);
    EXPECT_NEAR(rf.points[1].condition_max, -1.45997, 1e-12);
    // MovingPathPoint rect_fem_r-P3 on tibia_r: x = 0.988523 simm(17 knots)(knee_angle_r).
    const AttachmentPoint& p3 = rf.points[2];
    EXPECT_EQ(p3.body, "tibia_r");
    ASSERT_TRUE(p3.moving.has_value());
    for (int k = 0; k < 3; ++k) EXPECT_EQ(p3.moving->coordinate[k], "knee_angle_r");
    const ScalarFunction& fx = p3.moving->function[0];
    EXPECT_EQ(fx.kind(), ScalarFunction::Kind::SimmSpline);
    EXPECT_EQ(fx.x().size(), 17u);
    EXPECT_NEAR(fx.scale(), 0.988523, 1e-12);
    EXPECT_NEAR(fx.value(0), 0.988523 * 0.0617576, 1e-12);  // knot x = 0
    // position_m holds the functions at the default coordinate value (0).
    EXPECT_NEAR(p3.position_m.x(), fx.value(0), 1e-15);
    EXPECT_NEAR(p3.position_m.z(), 0.988523 * 0.0014, 1e-12);
    // The pelvis translations: pelvis_ty's default 1.015 (40000) kept.
    const Joint& gp = joint(m, "ground_pelvis");
    ASSERT_EQ(gp.coordinates.size(), 3u);
    EXPECT_EQ(gp.coordinates[2].name, "pelvis_ty");
    EXPECT_FALSE(gp.coordinates[2].rotational);
    // Pin joints become custom joints about the joint frame's Z.
    const Joint& hip = joint(m, "hip_r");
    EXPECT_EQ(hip.type, JointType::Custom);
    ASSERT_EQ(hip.coordinates.size(), 1u);
    EXPECT_EQ(hip.coordinates[0].name, "hip_flexion_r");
    EXPECT_NEAR(hip.coordinates[0].min, -2.0943951, 1e-7);
    EXPECT_EQ(hip.rotations[0].axis, Vec3::UnitZ());
    EXPECT_TRUE(jointTransform(hip, {{"hip_flexion_r", 0.4}})
                    .linear()
                    .isApprox(bodyFixedXYZ(0, 0, 0.4), 1e-14));
    EXPECT_EQ(joint(m, "mtp_r").type, JointType::Weld);
  }
}

// arm26 in three file versions: the same model, up to the digits the files were written
// with (1e-5) and the 0.8 m by which OpenSim 4's arm26 lifts its "base" body above ground.
TEST(OsimImport, Arm26InThreeVersionsIsOneModel) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const Model v2 = importOsim(dataFile(dir, "arm26_core_test/arm26_bounds.osim")).model;
  const Model v3 = importOsim(dataFile(dir, "arm26_core_test/arm26.osim")).model;
  const Model v4 = importOsim(dataFile(dir, "arm26_tutorial/arm26.osim")).model;
  const Vec3 lift(0, 0.8, 0);
  for (const Model* m : {&v2, &v4}) {
    const Vec3 shift = m == &v4 ? lift : Vec3::Zero();
    SCOPED_TRACE(m == &v4 ? "40000" : "20300");
    ASSERT_EQ(m->bodies.size(), v3.bodies.size());
    for (size_t b = 0; b < v3.bodies.size(); ++b) {
      EXPECT_EQ(m->bodies[b].name, v3.bodies[b].name);
      EXPECT_NEAR(m->bodies[b].mass_kg, v3.bodies[b].mass_kg, 1e-9);
      EXPECT_TRUE(m->bodies[b].inertia_com_B_kgm2.isApprox(v3.bodies[b].inertia_com_B_kgm2, 1e-9));
      EXPECT_TRUE(m->bodies[b].com_B_m.isApprox(v3.bodies[b].com_B_m, 1e-9));
    }
    ASSERT_EQ(m->joints.size(), v3.joints.size());
    for (size_t k = 0; k < v3.joints.size(); ++k) {
      const Joint& a = m->joints[k];
      const Joint& b = v3.joints[k];
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.parent, b.parent);
      ASSERT_EQ(a.coordinates.size(), 1u);
      EXPECT_EQ(a.coordinates[0].name, b.coordinates[0].name);
      EXPECT_NEAR(a.coordinates[0].max, b.coordinates[0].max, 1e-8);
      const Vec3 frame_shift = a.parent == "ground" ? shift : Vec3::Zero();
      EXPECT_TRUE((isometry(a.parent_frame).translation() - frame_shift)
                      .isApprox(isometry(b.parent_frame).translation(), 1e-9));
      // 20300 turns rotation3, 30000 rotation1 about the same axis: same X_FM(q).
      for (double q : {-0.7, 0.2, 1.3}) {
        const std::string& c = b.coordinates[0].name;
        EXPECT_TRUE(jointTransform(a, {{c, q}})
                        .matrix()
                        .isApprox(jointTransform(b, {{c, q}}).matrix(), 1e-7))
            << a.name << " q=" << q;
      }
    }
    ASSERT_EQ(m->wires.size(), v3.wires.size());
    for (size_t w = 0; w < v3.wires.size(); ++w) {
      const Wire& a = m->wires[w];
      const Wire& b = v3.wires[w];
      EXPECT_EQ(a.name, b.name);
      EXPECT_NEAR(*a.max_isometric_force_N, *b.max_isometric_force_N, 1e-9);
      EXPECT_NEAR(*a.optimal_fiber_length_m, *b.optimal_fiber_length_m, 1e-9);
      EXPECT_NEAR(*a.tendon_slack_length_m, *b.tendon_slack_length_m, 1e-9);
      EXPECT_NEAR(*a.pennation_angle_rad, *b.pennation_angle_rad, 1e-8);
      EXPECT_EQ(*a.max_contraction_velocity_per_s, *b.max_contraction_velocity_per_s);
      ASSERT_EQ(a.points.size(), b.points.size());
      for (size_t p = 0; p < b.points.size(); ++p) {
        EXPECT_EQ(a.points[p].body, b.points[p].body);
        const Vec3 s = a.points[p].body == "ground" ? shift : Vec3::Zero();
        EXPECT_LT((a.points[p].position_m - s - b.points[p].position_m).norm(), 1e-9);
      }
      ASSERT_EQ(a.wraps.size(), b.wraps.size());
      for (size_t k = 0; k < b.wraps.size(); ++k) {
        EXPECT_EQ(a.wraps[k].surface, b.wraps[k].surface);
        EXPECT_EQ(a.wraps[k].range_begin, b.wraps[k].range_begin);
        EXPECT_EQ(a.wraps[k].range_end, b.wraps[k].range_end);
      }
    }
    ASSERT_EQ(m->wrap_surfaces.size(), v3.wrap_surfaces.size());
    for (const WrapSurface& b : v3.wrap_surfaces) {
      const int i = m->findWrapSurface(b.name);
      ASSERT_GE(i, 0) << b.name;
      const WrapSurface& a = m->wrap_surfaces[i];
      EXPECT_EQ(a.body, b.body);
      EXPECT_EQ(a.shape, b.shape);
      EXPECT_EQ(a.quadrant, b.quadrant);
      EXPECT_TRUE(a.dimensions_m.isApprox(b.dimensions_m, 1e-9));
      const Vec3 s = a.body == "ground" ? shift : Vec3::Zero();
      EXPECT_LT((a.pose.position_m - s - b.pose.position_m).norm(), 1e-9) << b.name;
      EXPECT_LT((rotationFromVector(a.pose.rotation_rad) - rotationFromVector(b.pose.rotation_rad))
                    .norm(),
                2e-5)
          << b.name;
    }
    ASSERT_EQ(m->markers.size(), v3.markers.size());
    for (size_t k = 0; k < v3.markers.size(); ++k) {
      EXPECT_EQ(m->markers[k].name, v3.markers[k].name);
      EXPECT_TRUE(m->markers[k].position_m.isApprox(v3.markers[k].position_m, 1e-9));
    }
  }
}

TEST(OsimImport, Arm26Numbers) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const Model m = importOsim(dataFile(dir, "arm26_core_test/arm26.osim")).model;
  const Wire& tri = wire(m, "TRIlong");
  expectMuscle(tri, 798.52, 0.134, 0.143, 0.20943951, 10);
  ASSERT_EQ(tri.points.size(), 5u);
  EXPECT_EQ(tri.points[0].body, "ground");
  EXPECT_EQ(tri.points[0].position_m, Vec3(-0.05365, -0.01373, 0.14723));
  ASSERT_EQ(tri.wraps.size(), 3u);
  EXPECT_EQ(tri.wraps[0].surface, "TRI");
  EXPECT_EQ(tri.wraps[0].range_begin, -1);
  EXPECT_EQ(tri.wraps[0].range_end, -1);
  // BIClong wraps BIClonghh over OpenSim's points 2..3 (1-based): ours 1..2.
  const Wire& bic = wire(m, "BIClong");
  ASSERT_FALSE(bic.wraps.empty());
  EXPECT_EQ(bic.wraps[0].surface, "BIClonghh");
  EXPECT_EQ(bic.wraps[0].range_begin, 1);
  EXPECT_EQ(bic.wraps[0].range_end, 2);
  // WrapCylinder TRI on r_humerus: radius 0.016, length 0.05, xyz_body_rotation.
  const WrapSurface& s = m.wrap_surfaces[m.findWrapSurface("TRI")];
  EXPECT_EQ(s.body, "r_humerus");
  EXPECT_EQ(s.shape, WrapSurface::Shape::Cylinder);
  EXPECT_EQ(s.dimensions_m, Vec3(0.016, 0.05, 0));
  EXPECT_EQ(s.quadrant, "all");
  EXPECT_EQ(s.pose.position_m, Vec3(0.0028, -0.2919, -0.0069));
  EXPECT_TRUE(rotationFromVector(s.pose.rotation_rad)
                  .isApprox(bodyFixedXYZ(-0.14015, -0.00628319, 0.154985), 1e-12));
  // WrapEllipsoid BIClonghh: quadrant -y, dimensions.
  const WrapSurface& e = m.wrap_surfaces[m.findWrapSurface("BIClonghh")];
  EXPECT_EQ(e.shape, WrapSurface::Shape::Ellipsoid);
  EXPECT_EQ(e.quadrant, "-y");
  EXPECT_EQ(e.dimensions_m, Vec3(0.025, 0.02, 0.02));
  EXPECT_EQ(m.wrap_surfaces[m.findWrapSurface("TRIlonghh")].quadrant, "+z");
  EXPECT_EQ(m.wrap_surfaces[m.findWrapSurface("TRIlongglen")].body, "ground");
  // Bodies.
  const Body& hum = m.bodies[m.findBody("r_humerus")];
  EXPECT_EQ(hum.mass_kg, 1.864572);
  EXPECT_EQ(hum.inertia_com_B_kgm2.diagonal(), Vec3(0.01481, 0.004551, 0.013193));
  // Markers: the one on ground is left out.
  EXPECT_EQ(m.findMarker("r_acromion"), -1);
  EXPECT_EQ(m.markers[m.findMarker("r_radius_styloid")].position_m,
            Vec3(-0.0011, -0.23559, 0.0943));
}

// ---- small models written here

// A 4.x model: ground, bodies "thigh" and "shank" (mass 2 and 1), a pin hip and the
// `knee` joint text given, plus extra ForceSet / ConstraintSet content.
std::string model4(const std::string& knee, const std::string& forces = "",
                   const std::string& constraints = "", const std::string& extra_bodies = "") {
  return R"(<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <Model name="small">
    <Ground name="ground"/>
    <gravity>0 -9.81 0</gravity>
    <BodySet><objects>
      <Body name="thigh"><mass>2</mass><mass_center>0 -0.2 0</mass_center>
        <inertia>0.03 0.004 0.03 0 0 0</inertia></Body>
      <Body name="shank"><mass>1</mass><mass_center>0 -0.2 0</mass_center>
        <inertia>0.01 0.002 0.01 0 0 0</inertia></Body>)" +
         extra_bodies + R"(
    </objects></BodySet>
    <JointSet><objects>
      <PinJoint name="hip">
        <socket_parent_frame>ground_offset</socket_parent_frame>
        <socket_child_frame>thigh_offset</socket_child_frame>
        <coordinates><Coordinate name="hip_flexion"><range>-1 2</range></Coordinate></coordinates>
        <frames>
          <PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent>
            <translation>0 1 0</translation><orientation>0.1 0.2 0.3</orientation></PhysicalOffsetFrame>
          <PhysicalOffsetFrame name="thigh_offset"><socket_parent>/bodyset/thigh</socket_parent>
            <translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
        </frames>
      </PinJoint>)" +
         knee + R"(
    </objects></JointSet>
    <ConstraintSet><objects>)" +
         constraints + R"(</objects></ConstraintSet>
    <ForceSet><objects>)" +
         forces + R"(</objects></ForceSet>
  </Model>
</OpenSimDocument>
)";
}

// A custom knee on thigh -> shank with knee_angle (rotation about Z) and knee_tx (translation
// along X, linear), optionally locked.
std::string customKnee(const std::string& tx_coordinate_extra = "") {
  return R"(
      <CustomJoint name="knee">
        <socket_parent_frame>/bodyset/thigh</socket_parent_frame>
        <socket_child_frame>/bodyset/shank</socket_child_frame>
        <coordinates>
          <Coordinate name="knee_angle"><default_value>-0.3</default_value><range>-2 0.2</range>
            <clamped>true</clamped></Coordinate>
          <Coordinate name="knee_tx"><default_value>0.01</default_value>)" +
         tx_coordinate_extra + R"(</Coordinate>
        </coordinates>
        <SpatialTransform>
          <TransformAxis name="rotation1"><coordinates>knee_angle</coordinates><axis>0 0 1</axis>
            <LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="rotation2"><coordinates/><axis>1 0 0</axis></TransformAxis>
          <TransformAxis name="rotation3"><coordinates/><axis>0 1 0</axis></TransformAxis>
          <TransformAxis name="translation1"><coordinates>knee_tx</coordinates><axis>1 0 0</axis>
            <LinearFunction name="function"><coefficients>2 0.5</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="translation2"><coordinates/><axis>0 1 0</axis>
            <Constant name="function"><value>-0.4</value></Constant></TransformAxis>
          <TransformAxis name="translation3"><coordinates/><axis>0 0 1</axis></TransformAxis>
        </SpatialTransform>
      </CustomJoint>)";
}

// A muscle thigh -> shank with a conditional point on knee_tx and a moving point whose x is a
// function of knee_tx.
const char* kMuscle = R"(
      <Thelen2003Muscle name="vas">
        <GeometryPath name="geometrypath"><PathPointSet><objects>
          <PathPoint name="p1"><socket_parent_frame>/bodyset/thigh</socket_parent_frame>
            <location>0.02 -0.1 0</location></PathPoint>
          <ConditionalPathPoint name="p2"><socket_parent_frame>/bodyset/thigh</socket_parent_frame>
            <location>0.03 -0.38 0</location>
            <socket_coordinate>/jointset/knee/knee_tx</socket_coordinate><range>-0.5 0.1</range>
          </ConditionalPathPoint>
          <MovingPathPoint name="p3"><socket_parent_frame>/bodyset/shank</socket_parent_frame>
            <socket_x_coordinate>/jointset/knee/knee_tx</socket_x_coordinate>
            <x_location><LinearFunction><coefficients>0.5 0.04</coefficients></LinearFunction></x_location>
            <y_location><Constant><value>0.02</value></Constant></y_location>
            <z_location><Constant><value>0</value></Constant></z_location>
          </MovingPathPoint>
        </objects></PathPointSet></GeometryPath>
        <max_isometric_force>3000</max_isometric_force><optimal_fiber_length>0.09</optimal_fiber_length>
        <tendon_slack_length>0.2</tendon_slack_length><pennation_angle_at_optimal>0.05</pennation_angle_at_optimal>
      </Thelen2003Muscle>)";

TEST(OsimImport, CoordinateCouplerIsBakedIntoTheFunctions) {
  // knee_tx = 0.5 * simm(knee_angle): the coupler composes every use of knee_tx with it.
  const std::string coupler = R"(
      <CoordinateCouplerConstraint name="knee_coupler">
        <isEnforced>true</isEnforced>
        <SimmSpline name="coupled_coordinates_function">
          <x>-2 -1 0 0.2</x><y>0.01 0.02 0.0 -0.01</y></SimmSpline>
        <independent_coordinate_names>knee_angle</independent_coordinate_names>
        <dependent_coordinate_name>knee_tx</dependent_coordinate_name>
        <scale_factor>0.5</scale_factor>
      </CoordinateCouplerConstraint>)";
  const OsimImport in = parseOsim(model4(customKnee(), kMuscle, coupler), "coupler.osim");
  const Model& m = in.model;
  EXPECT_TRUE(validate(m).empty());
  const Joint& knee = joint(m, "knee");
  ASSERT_EQ(knee.coordinates.size(), 1u);
  EXPECT_EQ(knee.coordinates[0].name, "knee_angle");
  EXPECT_TRUE(knee.coordinates[0].clamped);
  EXPECT_EQ(knee.coordinates[0].default_value, -0.3);
  const ScalarFunction g =
      ScalarFunction::simmSpline({-2, -1, 0, 0.2}, {0.01, 0.02, 0.0, -0.01}).scaled(0.5);
  const TransformAxis& tx = knee.translations[0];
  EXPECT_EQ(tx.coordinate, "knee_angle");
  for (double q : {-1.7, -0.4, 0.1}) {
    EXPECT_NEAR(tx.function.value(q), 2 * g.value(q) + 0.5, 1e-15) << q;
    EXPECT_NEAR(tx.function.derivative(q), 2 * g.derivative(q), 1e-12) << q;
  }
  // The moving point's x: 0.5 knee_tx + 0.04 -> 0.5 g(knee_angle) + 0.04.
  const Wire& vas = wire(m, "vas");
  ASSERT_EQ(vas.points.size(), 3u);
  ASSERT_TRUE(vas.points[2].moving.has_value());
  EXPECT_EQ(vas.points[2].moving->coordinate[0], "knee_angle");
  EXPECT_TRUE(vas.points[2].moving->coordinate[1].empty());
  EXPECT_NEAR(vas.points[2].moving->function[0].value(-0.4), 0.5 * g.value(-0.4) + 0.04, 1e-15);
  EXPECT_EQ(vas.points[2].position_m.y(), 0.02);
  // A nonlinear coupler cannot carry the condition on knee_tx: dropped, with a warning.
  EXPECT_TRUE(vas.points[1].condition_coordinate.empty());
  int baked = 0, dropped = 0;
  for (const Diagnostic& d : in.warnings) {
    EXPECT_GT(d.line, 0) << d.str();
    baked += d.element == "CoordinateCouplerConstraint" && d.name == "knee_coupler" &&
             d.message.find("baked") != std::string::npos;
    dropped += d.message.find("condition") != std::string::npos;
  }
  EXPECT_EQ(baked, 1) << formatOsimReport(in);
  EXPECT_EQ(dropped, 1) << formatOsimReport(in);
}

TEST(OsimImport, LinearCouplerMapsTheConditionRange) {
  // knee_tx = -0.1 knee_angle + 0.02: knee_tx in [-0.5, 0.1] <=> knee_angle in [-0.8, 5.2].
  const std::string coupler = R"(
      <CoordinateCouplerConstraint name="c">
        <coupled_coordinates_function><LinearFunction><coefficients>-0.2 0.04</coefficients></LinearFunction></coupled_coordinates_function>
        <independent_coordinate_names>knee_angle</independent_coordinate_names>
        <dependent_coordinate_name>knee_tx</dependent_coordinate_name>
        <scale_factor>0.5</scale_factor>
      </CoordinateCouplerConstraint>)";
  const Model m = parseOsim(model4(customKnee(), kMuscle, coupler), "c.osim").model;
  const AttachmentPoint& p = wire(m, "vas").points[1];
  EXPECT_EQ(p.condition_coordinate, "knee_angle");
  EXPECT_NEAR(p.condition_min, -0.8, 1e-12);
  EXPECT_NEAR(p.condition_max, 5.2, 1e-12);
}

TEST(OsimImport, LockedCoordinatesAreBakedAndAJointWithoutCoordinatesIsAWeld) {
  const OsimImport in =
      parseOsim(model4(customKnee("<locked>true</locked>"), kMuscle), "locked.osim");
  const Model& m = in.model;
  EXPECT_TRUE(validate(m).empty());
  const Joint& knee = joint(m, "knee");
  ASSERT_EQ(knee.coordinates.size(), 1u);
  const TransformAxis& tx = knee.translations[0];
  EXPECT_TRUE(tx.coordinate.empty());
  EXPECT_TRUE(tx.function.isConstant());
  EXPECT_DOUBLE_EQ(tx.function.value(0), 2 * 0.01 + 0.5);
  // The conditional point: knee_tx = 0.01 is in [-0.5, 0.1]: always on the path.
  const Wire& vas = wire(m, "vas");
  ASSERT_EQ(vas.points.size(), 3u);
  EXPECT_TRUE(vas.points[1].condition_coordinate.empty());
  EXPECT_FALSE(vas.points[2].moving.has_value());
  EXPECT_DOUBLE_EQ(vas.points[2].position_m.x(), 0.5 * 0.01 + 0.04);
  bool warned = false;
  for (const Diagnostic& d : in.warnings)
    warned |= d.element == "Coordinate" && d.name == "knee_tx" &&
              d.message.find("locked") != std::string::npos && d.line > 0;
  EXPECT_TRUE(warned) << formatOsimReport(in);

  // Both locked: no coordinates left, a weld whose child frame carries X_FM at the defaults.
  std::string both = customKnee("<locked>true</locked>");
  replaceOnce(both, "<clamped>", "<locked>true</locked><clamped>");
  const Model w = parseOsim(model4(both, kMuscle), "welded.osim").model;
  const Joint& weld = joint(w, "knee");
  EXPECT_EQ(weld.type, JointType::Weld);
  // Weld: X_GC = X_GF inverse(X_CM'); custom: X_GC = X_GF X_FM inverse(X_CM), X_CM = I.
  const Eigen::Isometry3d X_FM = jointTransform(knee, {{"knee_angle", -0.3}});
  EXPECT_TRUE(isometry(weld.child_frame).inverse().matrix().isApprox(X_FM.matrix(), 1e-14));
  // The conditional point stays (0.01 is within its range); the moving one is fixed.
  EXPECT_EQ(wire(w, "vas").points.size(), 3u);
}

TEST(OsimImport, JointTypesAndFrames) {
  const std::string extra = R"(
      <Body name="foot"><mass>0.5</mass><mass_center>0 0 0</mass_center><inertia>0 0 0 0 0 0</inertia></Body>
      <Body name="toe"><mass>0</mass><mass_center>0 0 0</mass_center><inertia>0.001 0.001 0.001 0 0 0</inertia></Body>)";
  const std::string joints = customKnee() + R"(
      <BallJoint name="ankle">
        <socket_parent_frame>/bodyset/shank</socket_parent_frame>
        <socket_child_frame>/bodyset/foot</socket_child_frame>
        <coordinates><Coordinate name="ax"/><Coordinate name="ay"/><Coordinate name="az"/></coordinates>
      </BallJoint>
      <FreeJoint name="toe_free">
        <socket_parent_frame>/bodyset/foot</socket_parent_frame>
        <socket_child_frame>/bodyset/toe</socket_child_frame>
        <coordinates><Coordinate name="r1"/><Coordinate name="r2"/><Coordinate name="r3"/>
          <Coordinate name="t1"/><Coordinate name="t2"/><Coordinate name="t3"/></coordinates>
      </FreeJoint>)";
  const OsimImport in = parseOsim(model4(joints, "", "", extra), "types.osim");
  const Model& m = in.model;
  EXPECT_TRUE(validate(m).empty());
  // The pin's parent frame: body-fixed XYZ (0.1, 0.2, 0.3) at (0, 1, 0) in ground.
  const Joint& hip = joint(m, "hip");
  EXPECT_EQ(hip.parent, "ground");
  EXPECT_EQ(hip.parent_frame.position_m, Vec3(0, 1, 0));
  EXPECT_TRUE(rotationFromVector(hip.parent_frame.rotation_rad)
                  .isApprox(bodyFixedXYZ(0.1, 0.2, 0.3), 1e-14));
  EXPECT_TRUE(jointTransform(hip, {{"hip_flexion", 0.7}})
                  .linear()
                  .isApprox(bodyFixedXYZ(0, 0, 0.7), 1e-14));
  EXPECT_EQ(hip.coordinates[0].min, -1);
  EXPECT_EQ(hip.coordinates[0].max, 2);
  // Ball: body-fixed X, Y, Z.
  const Joint& ankle = joint(m, "ankle");
  ASSERT_EQ(ankle.coordinates.size(), 3u);
  const std::map<std::string, double> q = {{"ax", 0.3}, {"ay", -0.5}, {"az", 0.9}};
  EXPECT_TRUE(jointTransform(ankle, q).linear().isApprox(bodyFixedXYZ(0.3, -0.5, 0.9), 1e-14));
  EXPECT_TRUE(jointTransform(ankle, q).translation().isZero(0));
  // Free: rotations as ball, translations along the parent joint frame's axes.
  const Joint& free = joint(m, "toe_free");
  ASSERT_EQ(free.coordinates.size(), 6u);
  EXPECT_FALSE(free.coordinates[3].rotational);
  const Eigen::Isometry3d X = jointTransform(
      free, {{"r1", 0.1}, {"r2", 0.2}, {"r3", 0.3}, {"t1", 1}, {"t2", 2}, {"t3", 3}});
  EXPECT_TRUE(X.linear().isApprox(bodyFixedXYZ(0.1, 0.2, 0.3), 1e-14));
  EXPECT_EQ(X.translation(), Vec3(1, 2, 3));
  // foot: zero inertia made valid; toe: zero mass set to the minimum. Both with warnings.
  const Body& foot = m.bodies[m.findBody("foot")];
  EXPECT_GT(foot.inertia_com_B_kgm2.diagonal().minCoeff(), 0);
  EXPECT_EQ(m.bodies[m.findBody("toe")].mass_kg, OsimImportOptions().min_mass_kg);
  int mass_fixes = 0;
  for (const Diagnostic& d : in.warnings)
    mass_fixes += d.element == "Body" && (d.name == "foot" || d.name == "toe") && d.line > 0;
  EXPECT_EQ(mass_fixes, 2) << formatOsimReport(in);
}

TEST(OsimImport, LeftOutElementsAreWarnedWithTheirLines) {
  std::string text = model4(customKnee(), std::string(kMuscle) + R"(
      <CoordinateLimitForce name="knee_limit"><coordinate>knee_angle</coordinate></CoordinateLimitForce>)",
                            R"(
      <WeldConstraint name="weld"/>)");
  replaceOnce(text, "<Ground name=\"ground\"/>", R"(<Ground name="ground">
      <WrapObjectSet><objects>
        <WrapCylinder name="off"><active>false</active><radius>0.02</radius><length>0.1</length></WrapCylinder>
        <WrapSphere name="ball"><translation>0 0.5 0</translation><quadrant>-x</quadrant><radius>0.03</radius></WrapSphere>
      </objects></WrapObjectSet></Ground>)");
  replaceOnce(text, "</objects></PathPointSet>",
              "</objects></PathPointSet><PathWrapSet><objects>"
              "<PathWrap><wrap_object>off</wrap_object></PathWrap>"
              "<PathWrap><wrap_object>ball</wrap_object><range>1 2</range></PathWrap>"
              "</objects></PathWrapSet>");
  replaceOnce(text, "</Model>",
              "<ControllerSet><objects><PrescribedController name=\"pc\"/></objects>"
              "</ControllerSet></Model>");
  const OsimImport in = parseOsim(text, "left_out.osim");
  EXPECT_TRUE(validate(in.model).empty());
  ASSERT_EQ(in.model.wrap_surfaces.size(), 1u);
  const WrapSurface& ball = in.model.wrap_surfaces[0];
  EXPECT_EQ(ball.name, "ball");
  EXPECT_EQ(ball.body, "ground");
  EXPECT_EQ(ball.shape, WrapSurface::Shape::Sphere);
  EXPECT_EQ(ball.dimensions_m, Vec3(0.03, 0, 0));
  EXPECT_EQ(ball.quadrant, "-x");
  EXPECT_EQ(ball.pose.position_m, Vec3(0, 0.5, 0));
  const Wire& vas = wire(in.model, "vas");
  ASSERT_EQ(vas.wraps.size(), 1u);
  EXPECT_EQ(vas.wraps[0].surface, "ball");
  EXPECT_EQ(vas.wraps[0].range_begin, 0);
  EXPECT_EQ(vas.wraps[0].range_end, 1);
  // One warning per element left out, on the element's own line in the text.
  std::map<std::string, int> lines;
  for (const Diagnostic& d : in.warnings) lines[d.element + " " + d.name] = d.line;
  auto lineInText = [&](const std::string& needle) {
    const size_t at = text.find(needle);
    return at == std::string::npos
               ? -1
               : 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  };
  EXPECT_EQ(lines["WrapCylinder off"], lineInText("<active>false"));
  EXPECT_EQ(lines["Thelen2003Muscle vas"], lineInText("<PathWrap><wrap_object>off"));
  EXPECT_EQ(lines["CoordinateLimitForce knee_limit"], lineInText("<CoordinateLimitForce"));
  EXPECT_EQ(lines["WeldConstraint weld"], lineInText("<WeldConstraint"));
  EXPECT_EQ(lines["PrescribedController pc"], lineInText("<PrescribedController"));
  EXPECT_EQ(in.warnings.size(), 5u) << formatOsimReport(in);
}

TEST(OsimImport, MasslessGroundWeldsCanStayBodies) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  OsimImportOptions keep;
  keep.merge_massless_ground_welds = false;
  keep.min_mass_kg = 0.01;
  const OsimImport in = importOsim(dataFile(dir, "arm26_tutorial/arm26.osim"), keep);
  const Model& m = in.model;
  EXPECT_TRUE(validate(m).empty());
  ASSERT_EQ(m.bodies.size(), 3u);
  const Body& base = m.bodies[m.findBody("base")];
  EXPECT_EQ(base.mass_kg, 0.01);
  EXPECT_NEAR(base.inertia_com_B_kgm2(0, 0), keep.min_inertia_kgm2, 1e-20);
  const Joint& offset = joint(m, "offset");
  EXPECT_EQ(offset.type, JointType::Weld);
  EXPECT_EQ(offset.parent_frame.position_m, Vec3(0, 0.8, 0));
  EXPECT_EQ(m.markers[m.findMarker("r_acromion")].body, "base");
  EXPECT_EQ(m.wrap_surfaces[m.findWrapSurface("TRIlongglen")].body, "base");
  EXPECT_EQ(m.markers.size(), 3u);
}

TEST(OsimImport, MalformedInputNamesFileAndLine) {
  // Unknown body in a 3.x joint, with did-you-mean.
  const std::string v3 = R"(<?xml version="1.0"?>
<OpenSimDocument Version="30000">
<Model name="m">
<BodySet><objects>
<Body name="ground"><mass>0</mass></Body>
<Body name="humerus"><mass>1</mass><inertia_xx>0.01</inertia_xx><inertia_yy>0.01</inertia_yy><inertia_zz>0.01</inertia_zz>
<Joint><PinJoint name="shoulder">
<parent_body>grund</parent_body>
<CoordinateSet><objects><Coordinate name="elev"/></objects></CoordinateSet>
</PinJoint></Joint>
</Body>
</objects></BodySet>
</Model>
</OpenSimDocument>
)";
  test::expectInputError([&] { parseOsim(v3, "bad_body.osim"); },
                         {"bad_body.osim:8:", "PinJoint", "shoulder", "unknown body 'grund'",
                          "did you mean 'ground'"});
  // A bad number, on its line.
  std::string bad = v3;
  replaceOnce(bad, "grund", "ground");
  replaceOnce(bad, "<mass>1</mass>", "<mass>1.2kg</mass>");
  test::expectInputError(
      [&] { parseOsim(bad, "bad_number.osim"); },
      {"bad_number.osim:6:", "Body", "humerus", "'1.2kg' is not a finite number"});
  // Unsupported and missing versions.
  std::string old = v3;
  replaceOnce(old, "30000", "10901");
  test::expectInputError([&] { parseOsim(old, "old.osim"); },
                         {"old.osim:2:", "unsupported OpenSim file Version 10901"});
  std::string none = v3;
  replaceOnce(none, " Version=\"30000\"", "");
  test::expectInputError([&] { parseOsim(none, "none.osim"); }, {"none.osim:2:", "no Version"});
  // Unknown frame (4.x), with did-you-mean.
  std::string frame = model4(customKnee());
  replaceOnce(frame, "/bodyset/shank</socket_child", "/bodyset/shnak</socket_child");
  test::expectInputError([&] { parseOsim(frame, "frame.osim"); },
                         {"frame.osim:", "CustomJoint", "knee", "unknown frame '/bodyset/shnak'",
                          "did you mean 'shank'"});
  // A transform axis with two coordinates.
  std::string two = model4(customKnee());
  replaceOnce(two, "<coordinates>knee_tx</coordinates>",
              "<coordinates>knee_tx knee_angle</coordinates>");
  test::expectInputError([&] { parseOsim(two, "two.osim"); },
                         {"two.osim:", "translation1 depends on 2 coordinates", "0 or 1"});
  // An unknown coordinate in a conditional path point, an unknown wrap object.
  std::string coord = model4(customKnee(), kMuscle);
  replaceOnce(coord, "/jointset/knee/knee_tx</socket_coordinate>",
              "/jointset/knee/knee_ty</socket_coordinate>");
  test::expectInputError([&] { parseOsim(coord, "coord.osim"); },
                         {"coord.osim:", "Thelen2003Muscle", "vas",
                          "unknown coordinate '/jointset/knee/knee_ty'", "did you mean 'knee_tx'"});
  std::string wrap = model4(customKnee(), kMuscle);
  replaceOnce(wrap, "</objects></PathPointSet>",
              "</objects></PathPointSet><PathWrapSet><objects><PathWrap><wrap_object>cyl"
              "</wrap_object><range>-1 -1</range></PathWrap></objects></PathWrapSet>");
  test::expectInputError([&] { parseOsim(wrap, "wrap.osim"); },
                         {"wrap.osim:", "unknown wrap object 'cyl'"});
  // An unsupported function class, an unsupported joint type.
  std::string fn = model4(customKnee());
  replaceOnce(fn, "<Constant name=\"function\"><value>-0.4</value></Constant>",
              "<GCVSpline name=\"function\"><x>0 1</x><y>0 1</y></GCVSpline>");
  test::expectInputError([&] { parseOsim(fn, "fn.osim"); },
                         {"fn.osim:", "unsupported function class 'GCVSpline'"});
  std::string type = model4(customKnee());
  replaceOnce(type, "<PinJoint", "<EllipsoidJoint");
  replaceOnce(type, "</PinJoint>", "</EllipsoidJoint>");
  test::expectInputError([&] { parseOsim(type, "type.osim"); },
                         {"type.osim:", "unsupported joint type 'EllipsoidJoint'"});
  // Not XML / not OpenSim.
  test::expectInputError([&] { parseOsim("<a><b></a>", "x.osim"); }, {"x.osim:1:", "XML syntax error: element is not closed"});
  test::expectInputError([&] { parseOsim("<somato_model/>", "y.osim"); },
                         {"y.osim:1:", "not an OpenSim model file"});
  test::expectInputError([&] { importOsim("/nonexistent/m.osim"); },
                         {"/nonexistent/m.osim", "cannot read the OpenSim model file: the file does not exist"});
}

TEST(OsimImport, OsimPaths) {
  EXPECT_TRUE(isOsimPath("a/b/gait2392.osim"));
  EXPECT_TRUE(isOsimPath("M.OSIM"));
  EXPECT_FALSE(isOsimPath("model.xml"));
  EXPECT_FALSE(isOsimPath("osim"));
}

}  // namespace osim_import_test
}  // namespace somato
