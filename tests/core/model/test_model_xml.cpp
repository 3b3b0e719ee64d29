// Tests of the model file reader, validator and writer (core/src/model/model_xml.cpp) and of the
// diagnostics they report (core/src/model/diagnostics.cpp).
#include <gtest/gtest.h>
#include <somato/core/model/model_xml.h>
#include <test_support.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace somato {
namespace model_xml_test {

// ---------------------------------------------------------------------------------------
// Helpers

// 1-based line of the first line of `text` that contains `needle` (0 if none).
int lineOf(const std::string& text, const std::string& needle) {
  const size_t at = text.find(needle);
  if (at == std::string::npos) return 0;
  int line = 1;
  for (size_t i = 0; i < at; ++i) line += text[i] == '\n';
  return line;
}

// Parses `xml`, which must fail; returns the InputError's problems.
std::vector<Diagnostic> problemsOf(const std::string& xml, const std::string& label = "bad.xml") {
  try {
    parseModel(xml, label);
  } catch (const InputError& e) {
    return e.problems();
  }
  ADD_FAILURE() << "parseModel accepted:\n" << xml;
  return {};
}

std::string listing(const std::vector<Diagnostic>& problems) {
  std::string text;
  for (const Diagnostic& d : problems) text += "  " + d.str() + "\n";
  return text;
}

// True if some problem's text starts with `location` ("bad.xml:12: ") and contains every
// one of `parts`.
bool hasProblem(const std::vector<Diagnostic>& problems, const std::string& location,
                const std::vector<std::string>& parts) {
  for (const Diagnostic& d : problems) {
    const std::string s = d.str();
    if (s.rfind(location, 0) != 0) continue;
    bool all = true;
    for (const std::string& p : parts) all = all && s.find(p) != std::string::npos;
    if (all) return true;
  }
  return false;
}

#define EXPECT_PROBLEM(problems, location, ...)                                             \
  EXPECT_TRUE(hasProblem(problems, location, {__VA_ARGS__}))                                \
      << "expected a problem at '" << (location) << "' with " << #__VA_ARGS__ << "; got:\n" \
      << listing(problems)

// The single problem of a model that must fail with exactly one.
Diagnostic onlyProblem(const std::string& xml) {
  const std::vector<Diagnostic> problems = problemsOf(xml);
  EXPECT_EQ(problems.size(), 1u) << listing(problems);
  return problems.empty() ? Diagnostic{} : problems.front();
}

// Wraps elements into a complete model whose other parts are valid: bodies 'a' (child of
// ground) and 'b' (child of 'a'), both 1 kg with a unit-ish inertia.
std::string model(const std::string& elements) {
  return "<somato_model version=\"1\" name=\"m\">\n"
         "  <body name=\"a\" mass=\"1\" inertia=\"0.1 0.1 0.1\"/>\n"
         "  <body name=\"b\" mass=\"1\" inertia=\"0.1 0.1 0.1\"/>\n"
         "  <joint name=\"ja\" type=\"ball\" parent=\"ground\" child=\"a\"/>\n"
         "  <joint name=\"jb\" type=\"ball\" parent=\"a\" child=\"b\"/>\n" +
         elements + "\n</somato_model>\n";
}
constexpr int kFirstExtraLine = 6;  // line of `elements` in model()

// --- exact comparison of two models (everything but `where` and `source_file`) ---------

uint64_t bitsOf(double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  return bits;
}

void expectSame(double a, double b, const std::string& what) {
  EXPECT_EQ(bitsOf(a), bitsOf(b)) << what << ": " << a << " vs " << b;
}
void expectSame(const std::optional<double>& a, const std::optional<double>& b,
                const std::string& what) {
  ASSERT_EQ(a.has_value(), b.has_value()) << what;
  if (a) expectSame(*a, *b, what);
}
template <class Matrix>
void expectSameMatrix(const Matrix& a, const Matrix& b, const std::string& what) {
  for (int i = 0; i < a.size(); ++i) expectSame(a(i), b(i), what + "(" + std::to_string(i) + ")");
}
void expectSame(const FramePose& a, const FramePose& b, const std::string& what) {
  expectSameMatrix(a.position_m, b.position_m, what + ".position_m");
  expectSameMatrix(a.rotation_rad, b.rotation_rad, what + ".rotation_rad");
}
void expectSame(const AttachmentPoint& a, const AttachmentPoint& b, const std::string& what) {
  EXPECT_EQ(a.body, b.body) << what;
  expectSameMatrix(a.position_m, b.position_m, what + ".position_m");
}
void expectSame(const KindDefaults& a, const KindDefaults& b, const std::string& what) {
  expectSame(a.stiffness_N_per_m, b.stiffness_N_per_m, what + ".stiffness");
  expectSame(a.damping_Ns_per_m, b.damping_Ns_per_m, what + ".damping");
  expectSame(a.failure_load_N, b.failure_load_N, what + ".failure_load");
}

void expectSameModel(const Model& a, const Model& b) {
  EXPECT_EQ(a.format_version, b.format_version);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.description, b.description);
  expectSameMatrix(a.gravity_m_per_s2, b.gravity_m_per_s2, "gravity");
  expectSame(a.muscle_defaults, b.muscle_defaults, "muscle_defaults");
  expectSame(a.tendon_defaults, b.tendon_defaults, "tendon_defaults");
  expectSame(a.ligament_defaults, b.ligament_defaults, "ligament_defaults");
  expectSame(a.cartilage_defaults, b.cartilage_defaults, "cartilage_defaults");

  ASSERT_EQ(a.bodies.size(), b.bodies.size());
  for (size_t i = 0; i < a.bodies.size(); ++i) {
    const Body &x = a.bodies[i], &y = b.bodies[i];
    const std::string w = "body " + x.name;
    EXPECT_EQ(x.name, y.name);
    expectSame(x.mass_kg, y.mass_kg, w + ".mass");
    expectSameMatrix(x.com_B_m, y.com_B_m, w + ".com");
    expectSameMatrix(x.inertia_com_B_kgm2, y.inertia_com_B_kgm2, w + ".inertia");
    EXPECT_EQ(x.bones, y.bones) << w;
    EXPECT_EQ(x.region, y.region) << w;
    ASSERT_EQ(x.geometry.size(), y.geometry.size()) << w;
    for (size_t k = 0; k < x.geometry.size(); ++k) {
      EXPECT_EQ(x.geometry[k].shape, y.geometry[k].shape) << w;
      expectSameMatrix(x.geometry[k].size_m, y.geometry[k].size_m, w + ".geometry.size");
      expectSame(x.geometry[k].pose, y.geometry[k].pose, w + ".geometry.pose");
    }
  }
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (size_t i = 0; i < a.joints.size(); ++i) {
    const Joint &x = a.joints[i], &y = b.joints[i];
    const std::string w = "joint " + x.name;
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.type, y.type) << w;
    EXPECT_EQ(x.parent, y.parent) << w;
    EXPECT_EQ(x.child, y.child) << w;
    expectSame(x.parent_frame, y.parent_frame, w + ".parent_frame");
    expectSame(x.child_frame, y.child_frame, w + ".child_frame");
    expectSameMatrix(x.axis, y.axis, w + ".axis");
    expectSameMatrix(x.default_rotation_rad, y.default_rotation_rad, w + ".default_rotation");
    expectSameMatrix(x.default_position_m, y.default_position_m, w + ".default_position");
    expectSame(x.default_angle_rad, y.default_angle_rad, w + ".default_angle");
    ASSERT_EQ(x.ranges.size(), y.ranges.size()) << w;
    for (size_t k = 0; k < x.ranges.size(); ++k) {
      EXPECT_EQ(x.ranges[k].coordinate, y.ranges[k].coordinate) << w;
      expectSame(x.ranges[k].min, y.ranges[k].min, w + ".range.min");
      expectSame(x.ranges[k].max, y.ranges[k].max, w + ".range.max");
    }
  }
  ASSERT_EQ(a.virtual_links.size(), b.virtual_links.size());
  for (size_t i = 0; i < a.virtual_links.size(); ++i) {
    const VirtualLink &x = a.virtual_links[i], &y = b.virtual_links[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent) << x.name;
    expectSame(x.default_pose, y.default_pose, "virtual_link " + x.name);
  }
  ASSERT_EQ(a.wires.size(), b.wires.size());
  for (size_t i = 0; i < a.wires.size(); ++i) {
    const Wire &x = a.wires[i], &y = b.wires[i];
    const std::string w = "wire " + x.name;
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.kind, y.kind) << w;
    EXPECT_EQ(x.muscle, y.muscle) << w;
    expectSame(x.slack_length_m, y.slack_length_m, w + ".slack_length");
    expectSame(x.stiffness_N_per_m, y.stiffness_N_per_m, w + ".stiffness");
    expectSame(x.damping_Ns_per_m, y.damping_Ns_per_m, w + ".damping");
    expectSame(x.max_isometric_force_N, y.max_isometric_force_N, w + ".max_isometric_force");
    expectSame(x.failure_load_N, y.failure_load_N, w + ".failure_load");
    expectSame(x.optimal_fiber_length_m, y.optimal_fiber_length_m, w + ".optimal_fiber_length");
    expectSame(x.tendon_slack_length_m, y.tendon_slack_length_m, w + ".tendon_slack_length");
    expectSame(x.pennation_angle_rad, y.pennation_angle_rad, w + ".pennation_angle");
    expectSame(x.max_contraction_velocity_per_s, y.max_contraction_velocity_per_s,
               w + ".max_contraction_velocity");
    ASSERT_EQ(x.points.size(), y.points.size()) << w;
    for (size_t k = 0; k < x.points.size(); ++k)
      expectSame(x.points[k], y.points[k], w + ".point " + std::to_string(k));
  }
  ASSERT_EQ(a.cartilages.size(), b.cartilages.size());
  for (size_t i = 0; i < a.cartilages.size(); ++i) {
    const Cartilage &x = a.cartilages[i], &y = b.cartilages[i];
    const std::string w = "cartilage " + x.name;
    EXPECT_EQ(x.name, y.name);
    expectSame(x.a, y.a, w + ".a");
    expectSame(x.b, y.b, w + ".b");
    expectSame(x.stiffness_N_per_m, y.stiffness_N_per_m, w + ".stiffness");
    expectSame(x.damping_Ns_per_m, y.damping_Ns_per_m, w + ".damping");
    expectSame(x.contact_area_m2, y.contact_area_m2, w + ".contact_area");
    expectSame(x.rest_length_m, y.rest_length_m, w + ".rest_length");
    expectSame(x.failure_load_N, y.failure_load_N, w + ".failure_load");
  }
  ASSERT_EQ(a.fixed_bodies.size(), b.fixed_bodies.size());
  for (size_t i = 0; i < a.fixed_bodies.size(); ++i)
    EXPECT_EQ(a.fixed_bodies[i].body, b.fixed_bodies[i].body);
  ASSERT_EQ(a.markers.size(), b.markers.size());
  for (size_t i = 0; i < a.markers.size(); ++i) {
    const Marker &x = a.markers[i], &y = b.markers[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.body, y.body) << x.name;
    expectSameMatrix(x.position_m, y.position_m, "marker " + x.name + ".position");
    expectSame(x.weight, y.weight, "marker " + x.name + ".weight");
  }
  ASSERT_EQ(a.contact_points.size(), b.contact_points.size());
  for (size_t i = 0; i < a.contact_points.size(); ++i) {
    const ContactPoint &x = a.contact_points[i], &y = b.contact_points[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.body, y.body) << x.name;
    expectSameMatrix(x.position_m, y.position_m, "contact_point " + x.name + ".position");
  }
}

// A model made in code that uses every feature of the format, with numbers that do not
// print exactly in few digits.
Model everyFeatureModel() {
  Model m;
  m.name = "every_feature";
  m.description = "Line one & <two>\n  \"quoted\" 'single'\ttab   trailing ";
  m.gravity_m_per_s2 = Vec3(0.1, -9.80665, 1.0 / 3.0);
  m.muscle_defaults.stiffness_N_per_m = 2000.0 / 3.0;
  m.muscle_defaults.damping_Ns_per_m = 0.0;
  m.tendon_defaults.stiffness_N_per_m = 1e7;
  m.ligament_defaults.damping_Ns_per_m = 12.5;
  m.cartilage_defaults.stiffness_N_per_m = 3e6;
  m.cartilage_defaults.damping_Ns_per_m = 7.0;
  m.ligament_defaults.failure_load_N = 1000.0 / 7.0;
  m.cartilage_defaults.failure_load_N = 5.5e3;

  Body pelvis;
  pelvis.name = "pelvis";
  pelvis.mass_kg = 11.777;
  pelvis.com_B_m = Vec3(-0.0707, 0.0, -0.0);
  pelvis.inertia_com_B_kgm2 << 0.1028, 0.001, -0.002, 0.001, 0.0871, 1e-5, -0.002, 1e-5, 0.0579;
  pelvis.bones = {"sacrum", "coccyx", "hip_r", "hip_l"};
  pelvis.region = "trunk";
  Geometry box;
  box.shape = Geometry::Shape::Box;
  box.size_m = Vec3(0.1, 0.07, 0.15);
  box.pose.position_m = Vec3(0.01, 0.02, 0.03);
  box.pose.rotation_rad = Vec3(0.1, 0.2, 0.3);
  pelvis.geometry.push_back(box);
  Geometry sphere;
  sphere.shape = Geometry::Shape::Sphere;
  sphere.size_m = Vec3(0.05, 0, 0);
  pelvis.geometry.push_back(sphere);
  m.bodies.push_back(pelvis);

  Body femur;
  femur.name = "femur_r";
  femur.mass_kg = 9.3014;
  femur.com_B_m = Vec3(0, -0.17, 0);
  femur.inertia_com_B_kgm2 = Vec3(0.1339, 0.0351, 0.1412).asDiagonal();
  femur.bones = {"femur_r"};
  Geometry capsule;
  capsule.shape = Geometry::Shape::Capsule;
  capsule.size_m = Vec3(0.03, 0.2, 0);
  femur.geometry.push_back(capsule);
  Geometry cylinder;
  cylinder.shape = Geometry::Shape::Cylinder;
  cylinder.size_m = Vec3(0.02, 0.1, 0);
  cylinder.pose.rotation_rad = Vec3(M_PI / 2, 0, 0);
  femur.geometry.push_back(cylinder);
  Geometry ellipsoid;
  ellipsoid.shape = Geometry::Shape::Ellipsoid;
  ellipsoid.size_m = Vec3(0.01, 0.02, 0.03);
  femur.geometry.push_back(ellipsoid);
  m.bodies.push_back(femur);

  Body tibia;
  tibia.name = "tibia_r";
  tibia.mass_kg = 3.7075;
  tibia.inertia_com_B_kgm2 = Vec3(0.0504, 0.0051, 0.0511).asDiagonal();
  m.bodies.push_back(tibia);

  Body patella;
  patella.name = "patella_r";
  patella.mass_kg = 0.0862;
  patella.inertia_com_B_kgm2 = Vec3(2.87e-6, 1.311e-5, 1.311e-5).asDiagonal();
  m.bodies.push_back(patella);

  Joint root;
  root.name = "ground_pelvis";
  root.type = JointType::Free;
  root.parent = "ground";
  root.child = "pelvis";
  root.parent_frame.position_m = Vec3(0, 0.93, 0);
  root.default_rotation_rad = Vec3(0.01, -0.02, 0.3);
  root.default_position_m = Vec3(0.1, 0.95, -0.0);
  root.ranges = {{"px", -10, 10}, {"rz", -M_PI, M_PI}};
  m.joints.push_back(root);

  Joint hip;
  hip.name = "hip_r";
  hip.type = JointType::Ball;
  hip.parent = "pelvis";
  hip.child = "femur_r";
  hip.parent_frame.position_m = Vec3(-0.0707, -0.0661, 0.0835);
  hip.parent_frame.rotation_rad = Vec3(0, 0.1, 0);
  hip.child_frame.rotation_rad = Vec3(0, -0.1, 0);
  hip.default_rotation_rad = Vec3(0.2, 0, 0);
  hip.ranges = {{"rx", -0.5, 2.0}, {"ry", -1, 1}, {"rz", -0.7, 0.7}};
  m.joints.push_back(hip);

  Joint knee;
  knee.name = "knee_r";
  knee.type = JointType::Pin;
  knee.parent = "femur_r";
  knee.child = "tibia_r";
  knee.axis = Vec3(0.1, 0.2, 0.9).normalized();
  knee.parent_frame.position_m = Vec3(0, -0.4, 0);
  knee.default_angle_rad = -0.3;
  knee.ranges = {{"angle", -2.0944, 0.17453292519943295}};
  m.joints.push_back(knee);

  Joint patella_joint;
  patella_joint.name = "patellofemoral_r";
  patella_joint.type = JointType::Weld;
  patella_joint.parent = "femur_r";
  patella_joint.child = "patella_r";
  patella_joint.parent_frame.position_m = Vec3(0.05, -0.4, 0);
  m.joints.push_back(patella_joint);

  VirtualLink vl_ground;
  vl_ground.name = "vl_ground";  // parent left at its default, ground
  m.virtual_links.push_back(vl_ground);
  VirtualLink vl;
  vl.name = "vl_quad";
  vl.parent = "femur_r";
  vl.default_pose.position_m = Vec3(0.04, -0.38, 0.001);
  vl.default_pose.rotation_rad = Vec3(0, 0, 0.5);
  m.virtual_links.push_back(vl);

  Wire rf;
  rf.name = "rectus_femoris_r";
  rf.kind = WireKind::Muscle;
  rf.points = {{"pelvis", Vec3(-0.029, -0.031, 0.097)},
               {"femur_r", Vec3(0.033, -0.403, 0.002)},
               {"vl_quad", Vec3(0, 0, 0)}};
  rf.slack_length_m = 0.114;
  rf.stiffness_N_per_m = 1.0 / 7.0;
  rf.damping_Ns_per_m = 0.0;
  rf.max_isometric_force_N = 1169;
  rf.failure_load_N = 2104.2;
  rf.optimal_fiber_length_m = 0.114;  // Delp 1990's rectus femoris
  rf.tendon_slack_length_m = 0.31;
  rf.pennation_angle_rad = 0.087;
  rf.max_contraction_velocity_per_s = 10;
  m.wires.push_back(rf);
  Wire vas;  // every optional field empty
  vas.name = "vastus_r";
  vas.kind = WireKind::Muscle;
  vas.points = {{"femur_r", Vec3(0.029, -0.192, 0.031)}, {"vl_quad", Vec3(0, 0, 0.001)}};
  m.wires.push_back(vas);
  Wire tendon;
  tendon.name = "patellar_tendon_r";
  tendon.kind = WireKind::Tendon;
  tendon.muscle = "rectus_femoris_r";
  tendon.points = {{"vl_quad", Vec3(0, 0, 0)},
                   {"patella_r", Vec3(0.01, 0.02, 0)},
                   {"tibia_r", Vec3(0.04, -0.08, 0)}};
  tendon.stiffness_N_per_m = 2e6;
  m.wires.push_back(tendon);
  Wire lig;
  lig.name = "lcl_r";
  lig.kind = WireKind::Ligament;
  lig.points = {{"femur_r", Vec3(0, -0.41, 0.04)}, {"tibia_r", Vec3(0, -0.01, 0.04)}};
  lig.slack_length_m = 0.05;
  m.wires.push_back(lig);
  Wire anchor;
  anchor.name = "to_ground";
  anchor.kind = WireKind::Ligament;
  anchor.points = {{"ground", Vec3(1, 2, 3)}, {"vl_ground", Vec3(0, 0, 0)}};
  m.wires.push_back(anchor);

  Cartilage knee_cart;
  knee_cart.name = "knee_medial_r";
  knee_cart.a = {"femur_r", Vec3(0, -0.405, -0.02)};
  knee_cart.b = {"tibia_r", Vec3(0, 0.002, -0.02)};
  knee_cart.stiffness_N_per_m = 1e6;
  knee_cart.damping_Ns_per_m = 100;
  knee_cart.contact_area_m2 = 4e-4;
  knee_cart.failure_load_N = 1e4 / 3.0;
  knee_cart.rest_length_m = 0.005;
  m.cartilages.push_back(knee_cart);
  Cartilage no_rest = knee_cart;
  no_rest.name = "knee_lateral_r";
  no_rest.rest_length_m.reset();
  no_rest.damping_Ns_per_m = 0;
  m.cartilages.push_back(no_rest);

  m.markers.push_back({"RASI", "pelvis", Vec3(0.02, 0.01, 0.12), 1.0, {}});
  m.fixed_bodies.push_back({"pelvis", {}});
  m.markers.push_back({"RKNE", "femur_r", Vec3(0.0, -0.4, 0.05), 0.25, {}});
  m.markers.push_back({"RANK", "tibia_r", Vec3(0.0, -0.41, 0.04), 0.0, {}});
  m.contact_points.push_back({"heel_r", "tibia_r", Vec3(-0.033, -0.495, 1.0 / 3.0), {}});
  m.contact_points.push_back({"sit_r", "femur_r", Vec3(0.1, -0.1, 0.05), {}});
  return m;
}

// ---------------------------------------------------------------------------------------
// Diagnostics

TEST(Diagnostic, FormatsEveryPart) {
  const Diagnostic d{"arm.xml", 12, "wire", "biceps_long", "unknown body 'humerous'"};
  EXPECT_EQ(d.str(), "arm.xml:12: element 'wire' name='biceps_long': unknown body 'humerous'");
}

TEST(Diagnostic, LeavesOutEmptyParts) {
  EXPECT_EQ((Diagnostic{"arm.xml", 3, "body", "", "has no name"}.str()),
            "arm.xml:3: element 'body': has no name");
  EXPECT_EQ((Diagnostic{"arm.xml", 0, "", "", "cannot read"}.str()), "arm.xml: cannot read");
  EXPECT_EQ((Diagnostic{"", 0, "marker", "RELB", "unknown body 'x'"}.str()),
            "element 'marker' name='RELB': unknown body 'x'");
  EXPECT_EQ((Diagnostic{"", 7, "", "", "oops"}.str()), "line 7: oops");
  EXPECT_EQ((Diagnostic{"", 0, "", "q", "oops"}.str()), "name='q': oops");
  EXPECT_EQ((Diagnostic{"", 0, "", "", "oops"}.str()), "oops");
}

TEST(InputError, ListsEveryProblemOnePerLine) {
  const InputError error({{"a.xml", 1, "body", "x", "first"}, {"a.xml", 2, "joint", "", "second"}});
  EXPECT_STREQ(error.what(),
               "a.xml:1: element 'body' name='x': first\n"
               "a.xml:2: element 'joint': second");
  ASSERT_EQ(error.problems().size(), 2u);
  EXPECT_EQ(error.problems()[1].message, "second");
  const std::runtime_error& base = error;  // catchable as a runtime_error
  EXPECT_NE(std::string(base.what()).find("second"), std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Reading a valid model

const char* const kArmXml = R"(<?xml version="1.0"?>
<!-- a comment before the root -->
<somato_model version="1" name="arm_biceps" gravity="0 -9.81 0">
  <description>An arm &amp; a biceps.</description>
  <defaults kind="muscle" stiffness="2000" damping="20"/>
  <defaults kind="cartilage" stiffness="5e5"/>
  <body name="humerus" mass="2.0" com="0 -0.16 0"
        inertia="0.0132 0.0001 0  0.0001 0.0015 0  0 0 0.0132">
    <bone name="humerus"/>
    <!-- comments are allowed anywhere -->
    <geometry shape="capsule" size="0.02 0.14" pos="0 -0.16 0" rot="0 0 0"/>
  </body>
  <body name="ulna" mass="+1.2" com="0 -0.12 0" inertia="6e-3 .6e-3 6e-3">
    <bone name="ulna"/>
    <bone name="radius"/>
  </body>
  <joint name="shoulder" type="ball" parent="ground" child="humerus">
    <parent_frame pos="0 1.40 0.18" rot="0 0 0.1"/>
    <default rot="0.1 0 0"/>
    <range coord="rz" min="-1.0" max="2.5"/>
  </joint>
  <joint name="elbow" type="pin" parent="humerus" child="ulna" axis="0 0 2">
    <parent_frame pos="0 -0.29 0"/>
    <child_frame rot="0 0.5 0"/>
    <default angle="0.3"/>
    <range coord="angle" min="0" max="2.6"/>
  </joint>
  <virtual_link name="vl_biceps" parent="humerus" pos="0.03 -0.15 0" rot="0 0 0"/>
  <virtual_link name="vl_free"/>
  <wire name="biceps_long" kind="muscle" max_isometric_force="600" slack_length="0.20"
        stiffness="2000" damping="20">
    <point body="ground" pos="0.02 1.41 0.18"/>
    <point body="humerus" pos="0.03 -0.05 0"/>
    <point body="vl_biceps" pos="0 0 0"/>
  </wire>
  <wire name="biceps_tendon" kind="tendon" muscle="biceps_long">
    <point body="vl_biceps" pos="0 0 0"/>
    <point body="ulna" pos="0.01 -0.04 0"/>
  </wire>
  <cartilage name="elbow_cart" rest_length="0.005" contact_area="4e-4">
    <point body="humerus" pos="0 -0.29 0"/>
    <point body="ulna" pos="0 0.005 0"/>
  </cartilage>
  <marker name="RELB" body="humerus" pos="0 -0.29 0.04"/>
  <marker name="RWRA" body="ulna" pos="0 -0.25 0.02" weight="0.5"/>
</somato_model>
)";

TEST(ParseModel, ReadsEveryValue) {
  const std::string xml = kArmXml;
  const Model m = parseModel(xml, "arm.xml");
  EXPECT_EQ(m.format_version, 1);
  EXPECT_EQ(m.name, "arm_biceps");
  EXPECT_EQ(m.description, "An arm & a biceps.");
  EXPECT_EQ(m.gravity_m_per_s2, Vec3(0, -9.81, 0));
  EXPECT_EQ(m.source_file, "");
  EXPECT_EQ(m.muscle_defaults.stiffness_N_per_m, 2000.0);
  EXPECT_EQ(m.muscle_defaults.damping_Ns_per_m, 20.0);
  EXPECT_FALSE(m.tendon_defaults.stiffness_N_per_m);
  EXPECT_FALSE(m.ligament_defaults.damping_Ns_per_m);
  EXPECT_EQ(m.cartilage_defaults.stiffness_N_per_m, 5e5);
  EXPECT_FALSE(m.cartilage_defaults.damping_Ns_per_m);

  ASSERT_EQ(m.bodies.size(), 2u);
  const Body& humerus = m.bodies[0];
  EXPECT_EQ(humerus.name, "humerus");
  EXPECT_EQ(humerus.mass_kg, 2.0);
  EXPECT_EQ(humerus.com_B_m, Vec3(0, -0.16, 0));
  Mat3 expected_inertia;
  expected_inertia << 0.0132, 0.0001, 0, 0.0001, 0.0015, 0, 0, 0, 0.0132;
  EXPECT_EQ(humerus.inertia_com_B_kgm2, expected_inertia);
  EXPECT_EQ(humerus.bones, std::vector<std::string>{"humerus"});
  ASSERT_EQ(humerus.geometry.size(), 1u);
  EXPECT_EQ(humerus.geometry[0].shape, Geometry::Shape::Capsule);
  EXPECT_EQ(humerus.geometry[0].size_m, Vec3(0.02, 0.14, 0));
  EXPECT_EQ(humerus.geometry[0].pose.position_m, Vec3(0, -0.16, 0));
  EXPECT_EQ(humerus.where.file, "arm.xml");
  EXPECT_EQ(humerus.where.line, lineOf(xml, "name=\"humerus\" mass"));
  const Body& ulna = m.bodies[1];
  EXPECT_EQ(ulna.mass_kg, 1.2);
  EXPECT_EQ(ulna.inertia_com_B_kgm2, Vec3(6e-3, 0.6e-3, 6e-3).asDiagonal().toDenseMatrix());
  EXPECT_EQ(ulna.bones, (std::vector<std::string>{"ulna", "radius"}));
  EXPECT_TRUE(ulna.geometry.empty());

  ASSERT_EQ(m.joints.size(), 2u);
  const Joint& shoulder = m.joints[0];
  EXPECT_EQ(shoulder.type, JointType::Ball);
  EXPECT_EQ(shoulder.parent, "ground");
  EXPECT_EQ(shoulder.child, "humerus");
  EXPECT_EQ(shoulder.parent_frame.position_m, Vec3(0, 1.40, 0.18));
  EXPECT_EQ(shoulder.parent_frame.rotation_rad, Vec3(0, 0, 0.1));
  EXPECT_EQ(shoulder.child_frame.position_m, Vec3::Zero());
  EXPECT_EQ(shoulder.default_rotation_rad, Vec3(0.1, 0, 0));
  EXPECT_EQ(shoulder.axis, Vec3::UnitZ());
  ASSERT_EQ(shoulder.ranges.size(), 1u);
  EXPECT_EQ(shoulder.ranges[0].coordinate, "rz");
  EXPECT_EQ(shoulder.ranges[0].min, -1.0);
  EXPECT_EQ(shoulder.ranges[0].max, 2.5);
  const Joint& elbow = m.joints[1];
  EXPECT_EQ(elbow.type, JointType::Pin);
  EXPECT_EQ(elbow.axis, Vec3(0, 0, 1));  // normalised
  EXPECT_EQ(elbow.parent_frame.position_m, Vec3(0, -0.29, 0));
  EXPECT_EQ(elbow.child_frame.rotation_rad, Vec3(0, 0.5, 0));
  EXPECT_EQ(elbow.default_angle_rad, 0.3);
  EXPECT_EQ(elbow.where.line, lineOf(xml, "name=\"elbow\""));

  ASSERT_EQ(m.virtual_links.size(), 2u);
  EXPECT_EQ(m.virtual_links[0].name, "vl_biceps");
  EXPECT_EQ(m.virtual_links[0].parent, "humerus");
  EXPECT_EQ(m.virtual_links[0].default_pose.position_m, Vec3(0.03, -0.15, 0));
  EXPECT_EQ(m.virtual_links[1].parent, "ground");  // default

  ASSERT_EQ(m.wires.size(), 2u);
  const Wire& biceps = m.wires[0];
  EXPECT_EQ(biceps.kind, WireKind::Muscle);
  EXPECT_EQ(biceps.max_isometric_force_N, 600.0);
  EXPECT_EQ(biceps.slack_length_m, 0.20);
  EXPECT_EQ(biceps.stiffness_N_per_m, 2000.0);
  EXPECT_EQ(biceps.damping_Ns_per_m, 20.0);
  ASSERT_EQ(biceps.points.size(), 3u);
  EXPECT_EQ(biceps.points[0].body, "ground");
  EXPECT_EQ(biceps.points[0].position_m, Vec3(0.02, 1.41, 0.18));
  EXPECT_EQ(biceps.points[2].body, "vl_biceps");
  const Wire& tendon = m.wires[1];
  EXPECT_EQ(tendon.kind, WireKind::Tendon);
  EXPECT_EQ(tendon.muscle, "biceps_long");
  EXPECT_FALSE(tendon.slack_length_m);  // optional fields stay empty
  EXPECT_FALSE(tendon.stiffness_N_per_m);
  EXPECT_FALSE(tendon.damping_Ns_per_m);
  EXPECT_FALSE(tendon.max_isometric_force_N);

  ASSERT_EQ(m.cartilages.size(), 1u);
  const Cartilage& cart = m.cartilages[0];
  EXPECT_EQ(cart.a.body, "humerus");
  EXPECT_EQ(cart.b.position_m, Vec3(0, 0.005, 0));
  EXPECT_EQ(cart.stiffness_N_per_m, 5e5);  // from <defaults kind="cartilage">
  EXPECT_EQ(cart.damping_Ns_per_m, 0.0);   // no default given: 0
  EXPECT_EQ(cart.contact_area_m2, 4e-4);
  EXPECT_EQ(cart.rest_length_m, 0.005);

  ASSERT_EQ(m.markers.size(), 2u);
  EXPECT_EQ(m.markers[0].weight, 1.0);  // default
  EXPECT_EQ(m.markers[1].weight, 0.5);
  EXPECT_EQ(m.markers[1].body, "ulna");
  EXPECT_EQ(m.markers[1].where.line, lineOf(xml, "RWRA"));

  EXPECT_TRUE(validate(m).empty()) << listing(validate(m));
}

TEST(ParseModel, AcceptsTheSmallestModel) {
  const Model m = parseModel(R"(<somato_model version="1" name="empty"/>)");
  EXPECT_EQ(m.name, "empty");
  EXPECT_TRUE(m.bodies.empty());
  EXPECT_EQ(m.gravity_m_per_s2, Vec3(0, -9.80665, 0));
}

TEST(ParseModel, ReadsNumbersInEveryPlainForm) {
  for (const auto& [text, value] : std::vector<std::pair<std::string, double>>{{"2", 2.0},
                                                                               {"+2", 2.0},
                                                                               {"2.5e0", 2.5},
                                                                               {".5", 0.5},
                                                                               {"5.", 5.0},
                                                                               {"1E-3", 1e-3},
                                                                               {" 3 ", 3.0},
                                                                               {"0.1", 0.1}}) {
    const Model m =
        parseModel(model("<marker name=\"x\" body=\"a\" pos=\"0 0 0\" weight=\"" + text + "\"/>"));
    EXPECT_EQ(m.markers[0].weight, value) << text;
  }
}

TEST(ParseModel, RejectsBadNumbers) {
  for (const auto& [text, why] : std::vector<std::pair<std::string, std::string>>{
           {"1.0abc", "'1.0abc' is not a number"},
           {"nan", "'nan' is not a finite number"},
           {"inf", "'inf' is not a finite number"},
           {"-infinity", "'-infinity' is not a finite number"},
           {"1e999", "'1e999' is out of range"},
           {"0x10", "'0x10' is not a number"},
           {"1,5", "'1,5' is not a number"},
           {"", "is empty"},
           {"1 2", "'1 2' is not a single number"},
           {"--1", "'--1' is not a number"}}) {
    const Diagnostic d =
        onlyProblem(model("<marker name=\"x\" body=\"a\" pos=\"0 0 0\" weight=\"" + text + "\"/>"));
    EXPECT_EQ(d.file, "bad.xml");
    EXPECT_EQ(d.line, kFirstExtraLine) << text;
    EXPECT_EQ(d.element, "marker");
    EXPECT_EQ(d.name, "x");
    EXPECT_NE(d.message.find("attribute 'weight': " + why), std::string::npos) << d.str();
  }
}

TEST(ParseModel, ChecksVectorCounts) {
  Diagnostic d = onlyProblem(model("<marker name=\"x\" body=\"a\" pos=\"0 1\"/>"));
  EXPECT_NE(d.message.find("attribute 'pos' needs 3 numbers, got 2"), std::string::npos) << d.str();
  d = onlyProblem(model("<marker name=\"x\" body=\"a\" pos=\"0 1 nan\"/>"));
  EXPECT_NE(d.message.find("'nan' is not a finite number"), std::string::npos) << d.str();
  d =
      onlyProblem(model("<body name=\"c\" mass=\"1\" inertia=\"1 0 0 0 1 0\"/>"
                        "<joint name=\"jc\" type=\"weld\" parent=\"b\" child=\"c\"/>"));
  EXPECT_NE(d.message.find("attribute 'inertia' needs 9 or 3 numbers, got 6"), std::string::npos)
      << d.str();
  d =
      onlyProblem(model("<body name=\"c\" mass=\"1\" com=\"\" inertia=\"1 1 1\"/>"
                        "<joint name=\"jc\" type=\"weld\" parent=\"b\" child=\"c\"/>"));
  EXPECT_NE(d.message.find("attribute 'com' needs 3 numbers, got 0"), std::string::npos) << d.str();
}

TEST(ParseModel, WhereNamesTheRealLineOfEachElement) {
  const std::string xml = model("\n\n  <marker name=\"far\" body=\"nobody\" pos=\"0 0 0\"/>");
  const Diagnostic d = onlyProblem(xml);
  EXPECT_EQ(d.line, kFirstExtraLine + 2);
  EXPECT_EQ(d.str(), "bad.xml:" + std::to_string(kFirstExtraLine + 2) +
                         ": element 'marker' name='far': unknown body 'nobody'");
}

// ---------------------------------------------------------------------------------------
// Writing and reading back

TEST(WriteModel, RoundTripIsExact) {
  const Model original = everyFeatureModel();
  ASSERT_TRUE(validate(original).empty()) << listing(validate(original));
  const std::string xml = writeModel(original);
  const Model read = parseModel(xml, "written.xml");
  expectSameModel(original, read);
  EXPECT_EQ(writeModel(read), xml);  // writing is deterministic
  // Elements carry the lines they were written on.
  EXPECT_EQ(read.wires[2].where.line, lineOf(xml, "patellar_tendon_r"));
  EXPECT_EQ(read.wires[2].where.file, "written.xml");
}

TEST(WriteModel, RoundTripKeepsAwkwardNumbersBitForBit) {
  Model m = everyFeatureModel();
  const double awkward[] = {0.1,
                            1.0 / 3.0,
                            -0.0,
                            1e-300,
                            4.9406564584124654e-324,
                            std::nextafter(1.0, 2.0),
                            1.7976931348623157e308,
                            -2.5e-17};
  for (double v : awkward) {
    m.bodies[0].com_B_m = Vec3(v, -v, v);
    m.markers[0].position_m = Vec3(v, v, v);
    m.wires[1].slack_length_m = std::abs(v) > 0 ? std::abs(v) : 1.0;
    m.joints[1].ranges[0].min = -std::abs(v) - 10;
    const Model read = parseModel(writeModel(m));
    expectSameModel(m, read);
  }
}

TEST(WriteModel, DescriptionKeepsItsWhiteSpace) {
  Model m = everyFeatureModel();
  m.description = "\n    Two lines\n    of text.\n  ";
  EXPECT_EQ(parseModel(writeModel(m)).description, m.description);
  m.description.clear();
  const std::string xml = writeModel(m);
  EXPECT_EQ(xml.find("<description"), std::string::npos);
  EXPECT_EQ(parseModel(xml).description, "");
}

TEST(ParseModel, WindowsLineEndsCountLinesTheSameWay) {
  std::string xml = model("<marker name=\"m\" body=\"nobody\" pos=\"0 0 0\"/>");
  std::string crlf;
  for (char c : xml) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const std::vector<Diagnostic> problems = problemsOf(crlf);
  ASSERT_EQ(problems.size(), 1u) << listing(problems);
  EXPECT_EQ(problems[0].line, kFirstExtraLine);
}

TEST(WriteModel, WritesSeventeenDigits) {
  Model m = everyFeatureModel();
  m.bodies[0].mass_kg = 0.1;
  const std::string xml = writeModel(m);
  EXPECT_NE(xml.find("mass=\"0.10000000000000001\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("<virtual_link name=\"vl_quad\" parent=\"femur_r\""), std::string::npos);
  // Grouped by kind, in the order of the model.
  EXPECT_LT(xml.find("name=\"rectus_femoris_r\""), xml.find("name=\"vastus_r\""));
  EXPECT_LT(xml.find("name=\"vastus_r\""), xml.find("name=\"patellar_tendon_r\""));
  EXPECT_LT(xml.find("<body"), xml.find("<joint"));
  EXPECT_LT(xml.find("<joint"), xml.find("<virtual_link"));
  EXPECT_LT(xml.find("<virtual_link"), xml.find("<wire"));
  EXPECT_LT(xml.find("<wire"), xml.find("<cartilage"));
  EXPECT_LT(xml.find("<cartilage"), xml.find("<marker"));
}

TEST(WriteModel, RoundTripOfAParsedFile) {
  const Model first = parseModel(kArmXml, "arm.xml");
  const Model second = parseModel(writeModel(first), "again.xml");
  expectSameModel(first, second);
}

TEST(SaveModel, SaveThenLoadUsesThePath) {
  const std::string dir = test::tempDir("model_xml_save");
  const std::string path = dir + "/every_feature.xml";
  const Model original = everyFeatureModel();
  saveModel(original, path);
  const Model loaded = loadModel(path);
  expectSameModel(original, loaded);
  EXPECT_EQ(loaded.source_file, path);
  EXPECT_EQ(loaded.bodies[0].where.file, path);
  EXPECT_GT(loaded.bodies[0].where.line, 0);
  EXPECT_EQ(test::readFile(path), writeModel(original));
}

TEST(SaveModel, UnwritablePathThrows) {
  EXPECT_THROW(saveModel(everyFeatureModel(), "/nonexistent_dir_somato/x/model.xml"),
               std::runtime_error);
}

// ---------------------------------------------------------------------------------------
// A model with many problems: every one is reported, once, in one InputError.

TEST(ParseModel, ReportsEveryProblemAtOnce) {
  const std::string xml = R"(<somato_model version="1" name="broken">
  <body name="humerus" mass="2" inertia="0.01 0.01 0.01"/>
  <body name="radius" mass="1" inertia="0.01 0.01 0.01"/>
  <body name="radius" mass="1" inertia="0.01 0.01 0.01"/>
  <body name="nan_mass" mass="nan" inertia="0.01 0.01 0.01"/>
  <body name="negative" mass="-2" inertia="0.01 0.01 0.01"/>
  <body name="skew" mass="1" inertia="1 0.2 0  0.1 1 0  0 0 1"/>
  <body name="needle" mass="1" inertia="1 1 3"/>
  <body name="abc" mass="1.0abc" inertia="0.01 0.01 0.01"/>
  <body name="loop_a" mass="1" inertia="0.01 0.01 0.01"/>
  <body name="loop_b" mass="1" inertia="0.01 0.01 0.01"/>
  <body name="floating" mass="1" inertia="0.01 0.01 0.01"/>
  <joint name="shoulder" type="ball" parent="ground" child="humerus"/>
  <joint name="j_radius" type="ball" parent="humerus" child="radius"/>
  <joint name="j_nan" type="ball" parent="humerus" child="nan_mass"/>
  <joint name="j_neg" type="ball" parent="humerus" child="negative"/>
  <joint name="j_skew" type="ball" parent="humerus" child="skew"/>
  <joint name="j_needle" type="ball" parent="humerus" child="needle"/>
  <joint name="j_abc" type="ball" parent="humerus" child="abc">
    <range coord="angle" min="0" max="1"/>
  </joint>
  <joint name="j_loop_a" type="ball" parent="loop_b" child="loop_a"/>
  <joint name="j_loop_b" type="ball" parent="loop_a" child="loop_b"/>
  <wire name="biceps_long" kind="muscle">
    <point body="humerus" pos="0 0 0"/>
    <point body="humerous" pos="0 -0.1 0"/>
  </wire>
  <wire name="lonely" kind="muscle">
    <point body="humerus" pos="0 0 0"/>
  </wire>
  <wire name="samebody" kind="ligament">
    <point body="humerus" pos="0 0 0"/>
    <point body="humerus" pos="0 -0.1 0"/>
  </wire>
  <wire name="bad_tendon" kind="tendon" muscle="samebody">
    <point body="humerus" pos="0 0 0"/>
    <point body="radius" pos="0 -0.1 0"/>
  </wire>
  <bodyy name="typo"/>
  <marker name="RELB" body="humerus" pos="0 0 0" colour="red"/>
  <marker name="RWRA" body="radius" pos="0 1"/>
  <cartilage name="three" stiffness="1e6" contact_area="1e-4">
    <point body="humerus" pos="0 0 0"/>
    <point body="radius" pos="0 0 0"/>
    <point body="radius" pos="0 0 1"/>
  </cartilage>
</somato_model>
)";
  const std::vector<Diagnostic> problems = problemsOf(xml, "broken.xml");
  auto at = [&](const std::string& needle) {
    return "broken.xml:" + std::to_string(lineOf(xml, needle)) + ": ";
  };
  EXPECT_PROBLEM(problems, at("name=\"biceps_long\""), "element 'wire' name='biceps_long'",
                 "point 2: unknown body 'humerous'", "did you mean 'humerus'?");
  EXPECT_PROBLEM(problems, "broken.xml:4: ", "element 'body' name='radius'",
                 "duplicate name 'radius'", "body at line 3");
  EXPECT_PROBLEM(problems, at("nan_mass\" mass"), "element 'body' name='nan_mass'",
                 "attribute 'mass': 'nan' is not a finite number");
  EXPECT_PROBLEM(problems, at("negative\" mass"), "element 'body' name='negative'",
                 "mass must be > 0 (is -2)");
  EXPECT_PROBLEM(problems, at("skew\" mass"), "element 'body' name='skew'",
                 "inertia is not symmetric");
  EXPECT_PROBLEM(problems, at("needle\" mass"), "element 'body' name='needle'",
                 "triangle inequality");
  EXPECT_PROBLEM(problems, at("abc\" mass"), "element 'body' name='abc'",
                 "attribute 'mass': '1.0abc' is not a number");
  EXPECT_PROBLEM(problems, at("name=\"j_abc\""), "element 'joint' name='j_abc'",
                 "range 'angle': not a coordinate of a ball joint (rx ry rz)");
  EXPECT_PROBLEM(problems, at("name=\"j_loop_a\""), "element 'joint' name='j_loop_a'", "cycle",
                 "loop_a -> loop_b -> loop_a");
  EXPECT_PROBLEM(problems, at("floating\" mass"), "element 'body' name='floating'",
                 "is not the child of any joint");
  EXPECT_PROBLEM(problems, at("name=\"lonely\""), "element 'wire' name='lonely'",
                 "has 1 point; a wire needs at least 2");
  EXPECT_PROBLEM(problems, at("name=\"samebody\""), "element 'wire' name='samebody'",
                 "all 2 points are on 'humerus'");
  EXPECT_PROBLEM(problems, at("name=\"bad_tendon\""), "element 'wire' name='bad_tendon'",
                 "coupled to 'samebody', which is a ligament, not a muscle");
  EXPECT_PROBLEM(problems, at("<bodyy"), "element 'somato_model' name='broken'",
                 "unknown element <bodyy>", "did you mean 'body'?");
  EXPECT_PROBLEM(problems, at("colour"), "element 'marker' name='RELB'",
                 "unknown attribute 'colour' on <marker>");
  EXPECT_PROBLEM(problems, at("RWRA"), "element 'marker' name='RWRA'",
                 "attribute 'pos' needs 3 numbers, got 2");
  EXPECT_PROBLEM(problems, at("name=\"three\""), "element 'cartilage' name='three'",
                 "has 3 points; a cartilage has exactly 2");
  // Exactly these 17: nothing is reported twice, nothing spurious.
  EXPECT_EQ(problems.size(), 17u) << listing(problems);
  // Sorted by line.
  for (size_t i = 1; i < problems.size(); ++i) EXPECT_LE(problems[i - 1].line, problems[i].line);

  // what() lists them all, one per line.
  try {
    parseModel(xml, "broken.xml");
    FAIL();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(size_t(std::count(what.begin(), what.end(), '\n')), problems.size() - 1);
    EXPECT_NE(what.find("broken.xml:" + std::to_string(lineOf(xml, "biceps_long")) +
                        ": element 'wire' name='biceps_long': point 2: unknown body 'humerous'"),
              std::string::npos)
        << what;
  }
}

// ---------------------------------------------------------------------------------------
// XML-level problems

TEST(ParseModel, MalformedXmlNamesFileAndLine) {
  const std::vector<Diagnostic> problems = problemsOf(
      "<somato_model version=\"1\" name=\"m\">\n"
      "  <body name=\"a\" mass=\"1\" inertia=\"1 1 1\">\n"
      "</somato_model>\n",
      "mal.xml");
  ASSERT_EQ(problems.size(), 1u) << listing(problems);
  EXPECT_EQ(problems[0].line, 2);
  EXPECT_EQ(problems[0].str().rfind("mal.xml:2: XML syntax error", 0), 0u) << problems[0].str();

  const Diagnostic quote = onlyProblem(
      "<somato_model version=\"1\" name=\"m\">\n\n"
      "  <body name=\"a mass=\"1\"/>\n</somato_model>");
  EXPECT_EQ(quote.line, 3) << quote.str();
  EXPECT_NE(quote.message.find("XML syntax error"), std::string::npos);

  const Diagnostic empty = onlyProblem("");
  EXPECT_EQ(empty.str(),
            "bad.xml: XML syntax error: the document is empty "
            "(XML_ERROR_EMPTY_DOCUMENT)");
}

TEST(ParseModel, RootElementAndVersion) {
  Diagnostic d = onlyProblem("<model version=\"1\" name=\"m\"/>");
  EXPECT_NE(d.message.find("the root element must be <somato_model>, not <model>"),
            std::string::npos);
  d = onlyProblem("<somato_model version=\"2\" name=\"m\"/>");
  EXPECT_NE(d.message.find("unsupported format version '2'"), std::string::npos) << d.str();
  d = onlyProblem("<somato_model name=\"m\"/>");
  EXPECT_NE(d.message.find("missing attribute 'version'"), std::string::npos) << d.str();
  d = onlyProblem("<somato_model version=\"1\"/>");
  EXPECT_EQ(d.str(), "bad.xml:1: element 'somato_model': the model has no name");
  d = onlyProblem("<somato_model version=\"1\" name=\"m\"/>\n<somato_model/>");
  EXPECT_EQ(d.line, 2);
  EXPECT_NE(d.message.find("single root element"), std::string::npos);
  d = onlyProblem("<somato_model version=\"1\" name=\"m\" gravity=\"0 -9.8\"/>");
  EXPECT_NE(d.message.find("attribute 'gravity' needs 3 numbers"), std::string::npos);
}

TEST(ParseModel, UnknownElementsAttributesAndText) {
  Diagnostic d = onlyProblem(model("<marker name=\"x\" bdy=\"a\" body=\"a\" pos=\"0 0 0\"/>"));
  EXPECT_EQ(d.str(),
            "bad.xml:6: element 'marker' name='x': unknown attribute 'bdy' on "
            "<marker> (did you mean 'body'?)");
  d =
      onlyProblem(model("<wire name=\"w\" kind=\"muscle\">\n"
                        "  <point body=\"a\" pos=\"0 0 0\"/>\n"
                        "  <piont body=\"b\" pos=\"0 0 0\"/>\n"
                        "  <point body=\"b\" pos=\"0 0 0\"/>\n</wire>"));
  EXPECT_EQ(d.str(),
            "bad.xml:8: element 'wire' name='w': unknown element <piont> in <wire> "
            "(did you mean 'point'?)");
  d =
      onlyProblem(model("<wire name=\"w\" kind=\"muscle\">\n"
                        "  <point body=\"a\" pos=\"0 0 0\"/>\n"
                        "  <point body=\"b\" pos=\"0 0 0\" weight=\"2\"/>\n</wire>"));
  EXPECT_EQ(d.line, 8);
  EXPECT_NE(d.str().find("element 'wire' name='w': point 2: unknown attribute 'weight'"),
            std::string::npos)
      << d.str();
  d = onlyProblem(model("<marker name=\"x\" body=\"a\" pos=\"0 0 0\">text</marker>"));
  EXPECT_NE(d.message.find("unexpected text in <marker>"), std::string::npos) << d.str();
  d = onlyProblem(model("<marker name=\"x\" body=\"a\" pos=\"0 0 0\"><point/></marker>"));
  EXPECT_NE(d.message.find("unknown element <point> in <marker> (it takes no child elements)"),
            std::string::npos)
      << d.str();
  d = onlyProblem(model("<description>one</description><description>two</description>"));
  EXPECT_NE(d.message.find("more than one <description>"), std::string::npos) << d.str();
}

TEST(ParseModel, CommentsAreIgnoredEverywhere) {
  const Model m = parseModel(
      model("<!-- c --><wire name=\"w\" kind=\"muscle\"><!-- c -->\n"
            "  <point body=\"a\" pos=\"0 0 0\"/><!-- c --><point body=\"b\" pos=\"0 0 0\"/>\n"
            "</wire><!-- c -->"));
  ASSERT_EQ(m.wires.size(), 1u);
  EXPECT_EQ(m.wires[0].points.size(), 2u);
}

// ---------------------------------------------------------------------------------------
// Bodies

TEST(Bodies, InertiaChecks) {
  auto body = [](const std::string& inertia) {
    return model("<body name=\"c\" mass=\"1\" inertia=\"" + inertia +
                 "\"/><joint name=\"jc\" type=\"weld\" parent=\"b\" child=\"c\"/>");
  };
  EXPECT_NO_THROW(parseModel(body("1 0.1 0  0.1 1 0  0 0 1")));
  EXPECT_NO_THROW(parseModel(body("1 1 2")));  // a thin disc is on the triangle's edge
  EXPECT_NO_THROW(parseModel(body("1 0 0  0 1 0  0 0 1.0000000000001")));
  // symmetric to 1e-9 relative
  EXPECT_NO_THROW(parseModel(body("1 0.1 0  0.10000000000001 1 0  0 0 1")));
  Diagnostic d = onlyProblem(body("1 0.1 0  0.1001 1 0  0 0 1"));
  EXPECT_NE(d.message.find("inertia is not symmetric: I(0,1) = 0.1 but I(1,0) = 0.1001"),
            std::string::npos)
      << d.str();
  d = onlyProblem(body("1 1 0"));
  EXPECT_NE(d.message.find("inertia is not positive definite"), std::string::npos) << d.str();
  d = onlyProblem(body("1 -1 1"));
  EXPECT_NE(d.message.find("inertia is not positive definite"), std::string::npos) << d.str();
  // Eigenvalues 0.5, 1.5, 3: a rotated needle-like violation.
  d = onlyProblem(body("1 0.5 0  0.5 1 0  0 0 3"));
  EXPECT_NE(d.message.find("triangle inequality"), std::string::npos) << d.str();
  d = onlyProblem(body(""));
  EXPECT_NE(d.message.find("attribute 'inertia' needs 9 or 3 numbers, got 0"), std::string::npos);
}

TEST(Bodies, MassBonesAndGeometry) {
  auto body = [](const std::string& attributes, const std::string& children = "") {
    return model("<body name=\"c\" " + attributes + ">" + children +
                 "</body><joint name=\"jc\" type=\"weld\" parent=\"b\" child=\"c\"/>");
  };
  Diagnostic d = onlyProblem(body("inertia=\"1 1 1\""));
  EXPECT_EQ(d.str(), "bad.xml:6: element 'body' name='c': missing attribute 'mass'");
  d = onlyProblem(body("mass=\"0\" inertia=\"1 1 1\""));
  EXPECT_NE(d.message.find("mass must be > 0 (is 0)"), std::string::npos);
  d = onlyProblem(body("mass=\"1\""));
  EXPECT_NE(d.message.find("missing attribute 'inertia'"), std::string::npos);
  d = onlyProblem(body("mass=\"1\" inertia=\"1 1 1\"", "<bone/>"));
  EXPECT_NE(d.message.find("bone 1 has no name"), std::string::npos) << d.str();
  d =
      onlyProblem(model("<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"><bone name=\"x\"/>"
                        "</body><joint name=\"jc\" type=\"weld\" parent=\"b\" child=\"c\"/>"
                        "<body name=\"e\" mass=\"1\" inertia=\"1 1 1\"><bone name=\"x\"/>"
                        "</body><joint name=\"je\" type=\"weld\" parent=\"b\" child=\"e\"/>"));
  EXPECT_NE(d.str().find("name='e': bone 1: bone 'x' is already part of body 'c'"),
            std::string::npos)
      << d.str();

  d = onlyProblem(
      body("mass=\"1\" inertia=\"1 1 1\"", "<geometry shape=\"sphere\" size=\"1 2\"/>"));
  EXPECT_NE(d.message.find("geometry 1: attribute 'size' needs 1 numbers, got 2"),
            std::string::npos)
      << d.str();
  d = onlyProblem(body("mass=\"1\" inertia=\"1 1 1\"",
                       "<geometry shape=\"box\" size=\"1 2 3\"/><geometry shape=\"cone\" "
                       "size=\"1\"/>"));
  EXPECT_NE(d.message.find("geometry 2: unknown shape 'cone'"), std::string::npos) << d.str();
  d = onlyProblem(
      body("mass=\"1\" inertia=\"1 1 1\"", "<geometry shape=\"capsule\" size=\"0.1 0\"/>"));
  EXPECT_NE(d.message.find("geometry 1: size 2 must be > 0 (is 0)"), std::string::npos) << d.str();
  d = onlyProblem(body("mass=\"1\" inertia=\"1 1 1\"", "<geometry size=\"1\"/>"));
  EXPECT_NE(d.message.find("geometry 1: missing attribute 'shape'"), std::string::npos);
  d = onlyProblem(body("mass=\"1\" inertia=\"1 1 1\"", "<geometry shape=\"sphere\"/>"));
  EXPECT_NE(d.message.find("geometry 1: missing attribute 'size'"), std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Names

TEST(Names, NamespacesAndGround) {
  Diagnostic d = onlyProblem(model("<virtual_link name=\"b\"/>"));
  EXPECT_NE(d.str().find("element 'virtual_link' name='b': duplicate name 'b' (also the name "
                         "of the body at line 3)"),
            std::string::npos)
      << d.str();
  d = onlyProblem(model("<virtual_link name=\"ja\"/>"));
  EXPECT_NE(d.message.find("also the name of the joint at line 4"), std::string::npos) << d.str();
  d =
      onlyProblem(model("<joint name=\"ja\" type=\"weld\" parent=\"b\" child=\"c\"/>"
                        "<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"/>"));
  EXPECT_NE(d.str().find("element 'joint' name='ja': duplicate name 'ja'"), std::string::npos);
  d = onlyProblem(model(
      "<wire name=\"w\" kind=\"muscle\"><point body=\"a\" pos=\"0 0 0\"/><point body=\"b\" "
      "pos=\"0 0 0\"/></wire>\n<cartilage name=\"w\" stiffness=\"1\" contact_area=\"1\"><point "
      "body=\"a\" pos=\"0 0 0\"/><point body=\"b\" pos=\"0 0 0\"/></cartilage>"));
  EXPECT_EQ(d.line, 7);
  EXPECT_NE(d.str().find("element 'cartilage' name='w': duplicate name 'w' (also the name of "
                         "the wire at line 6)"),
            std::string::npos)
      << d.str();
  d =
      onlyProblem(model("<marker name=\"m\" body=\"a\" pos=\"0 0 0\"/>"
                        "<marker name=\"m\" body=\"b\" pos=\"0 0 0\"/>"));
  EXPECT_NE(d.message.find("duplicate name 'm'"), std::string::npos);
  d = onlyProblem(model("<virtual_link name=\"ground\"/>"));
  EXPECT_NE(d.message.find("'ground' is reserved"), std::string::npos);
  d = onlyProblem(model("<body name=\"\" mass=\"1\" inertia=\"1 1 1\"/>"));
  EXPECT_EQ(d.str(), "bad.xml:6: element 'body': has no name");
  // A body and a joint may share a name; markers have their own namespace.
  EXPECT_NO_THROW(
      parseModel(model("<body name=\"jb2\" mass=\"1\" inertia=\"1 1 1\"/>"
                       "<joint name=\"jb2\" type=\"weld\" parent=\"b\" "
                       "child=\"jb2\"/><marker name=\"a\" body=\"a\" pos=\"0 0 0\"/>")));
}

TEST(Names, GroundCannotNameABody) {
  const std::vector<Diagnostic> problems =
      problemsOf(model("<body name=\"ground\" mass=\"1\" inertia=\"1 1 1\"/>"));
  EXPECT_PROBLEM(problems, "bad.xml:6: ", "element 'body' name='ground'", "'ground' is reserved");
  EXPECT_EQ(problems.size(), 1u) << listing(problems);  // and 'ground' still means the world
}

// ---------------------------------------------------------------------------------------
// Joints and the tree

TEST(Joints, TreeRules) {
  Diagnostic d =
      onlyProblem(model("<joint name=\"j2\" type=\"ball\" parent=\"ground\" child=\"b\"/>"));
  EXPECT_NE(d.str().find("element 'joint' name='j2': body 'b' is already the child of joint "
                         "'jb' at line 5"),
            std::string::npos)
      << d.str();
  d = onlyProblem(model("<joint name=\"j2\" type=\"ball\" parent=\"a\" child=\"ground\"/>"));
  EXPECT_NE(d.message.find("child cannot be 'ground'"), std::string::npos) << d.str();
  d =
      onlyProblem(model("<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"/>"
                        "<joint name=\"jc\" type=\"ball\" parent=\"bb\" child=\"c\"/>"));
  EXPECT_NE(d.message.find("parent: unknown body 'bb'"), std::string::npos) << d.str();
  d =
      onlyProblem(model("<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"/>"
                        "<joint name=\"jc\" type=\"ball\" parent=\"c\" child=\"c\"/>"));
  EXPECT_NE(d.message.find("child and parent are the same body 'c'"), std::string::npos) << d.str();
  d =
      onlyProblem(model("<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"/><virtual_link "
                        "name=\"v\" parent=\"a\"/>"
                        "<joint name=\"jc\" type=\"ball\" parent=\"v\" child=\"c\"/>"));
  EXPECT_NE(d.message.find("parent 'v' is a virtual link"), std::string::npos) << d.str();
  d = onlyProblem(model("<joint name=\"jx\" type=\"ball\" parent=\"a\" child=\"zz\"/>"));
  EXPECT_NE(d.message.find("child: unknown body 'zz'"), std::string::npos) << d.str();
}

TEST(Joints, CycleOfThreeIsReportedOnce) {
  const std::vector<Diagnostic> problems =
      problemsOf(model("<body name=\"c1\" mass=\"1\" inertia=\"1 1 1\"/>"
                       "<body name=\"c2\" mass=\"1\" inertia=\"1 1 1\"/>"
                       "<body name=\"c3\" mass=\"1\" inertia=\"1 1 1\"/>"
                       "<body name=\"tail\" mass=\"1\" inertia=\"1 1 1\"/>\n"
                       "<joint name=\"j1\" type=\"ball\" parent=\"c3\" child=\"c1\"/>\n"
                       "<joint name=\"j2\" type=\"ball\" parent=\"c1\" child=\"c2\"/>\n"
                       "<joint name=\"j3\" type=\"ball\" parent=\"c2\" child=\"c3\"/>\n"
                       "<joint name=\"j4\" type=\"ball\" parent=\"c2\" child=\"tail\"/>"));
  ASSERT_EQ(problems.size(), 1u) << listing(problems);
  EXPECT_NE(problems[0].str().find("bad.xml:7: element 'joint' name='j1': the joints form a "
                                   "cycle that never reaches ground (child -> parent): c1 -> "
                                   "c3 -> c2 -> c1"),
            std::string::npos)
      << problems[0].str();
}

TEST(Joints, TypesAxesDefaultsAndRanges) {
  auto joint = [](const std::string& attributes, const std::string& children = "") {
    return model("<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"/><joint name=\"jc\" " + attributes +
                 " parent=\"b\" child=\"c\">" + children + "</joint>");
  };
  Model m = parseModel(joint("type=\"pin\" axis=\"3 0 4\""));
  EXPECT_EQ(m.joints[2].axis, Vec3(0.6, 0, 0.8));
  m = parseModel(joint("type=\"pin\""));
  EXPECT_EQ(m.joints[2].axis, Vec3::UnitZ());
  m = parseModel(joint("type=\"free\"",
                       "<default rot=\"0.1 0.2 0.3\" pos=\"1 2 3\"/>"
                       "<range coord=\"px\" min=\"-1\" max=\"1\"/>"
                       "<range coord=\"rx\" min=\"-1\" max=\"1\"/>"));
  EXPECT_EQ(m.joints[2].default_position_m, Vec3(1, 2, 3));
  EXPECT_EQ(m.joints[2].default_rotation_rad, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(m.joints[2].ranges.size(), 2u);
  m = parseModel(joint("type=\"weld\"", "<default/>"));
  EXPECT_EQ(m.joints[2].type, JointType::Weld);

  Diagnostic d = onlyProblem(joint("type=\"pin\" axis=\"0 0 0\""));
  EXPECT_EQ(d.str(), "bad.xml:6: element 'joint' name='jc': axis is zero");
  d = onlyProblem(joint("type=\"ball\" axis=\"1 0 0\""));
  EXPECT_NE(d.message.find("attribute 'axis' applies to pin joints only (this is a ball)"),
            std::string::npos)
      << d.str();
  d = onlyProblem(joint("type=\"hinge\""));
  EXPECT_NE(d.message.find("unknown joint type 'hinge' (expected free, ball, pin, weld or custom)"),
            std::string::npos)
      << d.str();
  d = onlyProblem(joint(""));
  EXPECT_NE(d.message.find("missing attribute 'type'"), std::string::npos);
  d = onlyProblem(joint("type=\"ball\"", "<default angle=\"1\"/>"));
  EXPECT_NE(d.message.find("default: attribute 'angle' applies to pin joints only"),
            std::string::npos)
      << d.str();
  d = onlyProblem(joint("type=\"ball\"", "<default pos=\"1 0 0\"/>"));
  EXPECT_NE(d.message.find("attribute 'pos' applies to free joints only"), std::string::npos);
  d = onlyProblem(joint("type=\"weld\"", "<range coord=\"rx\" min=\"0\" max=\"1\"/>"));
  EXPECT_NE(d.message.find("range 'rx': not a coordinate of a weld joint (it has none)"),
            std::string::npos)
      << d.str();
  d = onlyProblem(joint("type=\"pin\"", "<range coord=\"angle\" min=\"1\" max=\"1\"/>"));
  EXPECT_NE(d.message.find("range 'angle': min must be < max (min 1, max 1)"), std::string::npos)
      << d.str();
  d = onlyProblem(joint("type=\"ball\"",
                        "<range coord=\"rx\" min=\"0\" max=\"1\"/>"
                        "<range coord=\"rx\" min=\"0\" max=\"2\"/>"));
  EXPECT_NE(d.message.find("range 'rx': given more than once"), std::string::npos);
  d = onlyProblem(joint("type=\"ball\"", "<range coord=\"rx\" max=\"-5\"/>"));
  EXPECT_NE(d.message.find("range 1: missing attribute 'min'"), std::string::npos) << d.str();
  d = onlyProblem(joint("type=\"ball\"", "<range min=\"0\" max=\"1\"/>"));
  EXPECT_NE(d.message.find("range 1 has no coordinate"), std::string::npos) << d.str();
  d = onlyProblem(joint("type=\"ball\"", "<parent_frame/><parent_frame pos=\"1 0 0\"/>"));
  EXPECT_NE(d.message.find("more than one <parent_frame>"), std::string::npos);
  d = onlyProblem(joint("type=\"ball\"", "<child_frame pos=\"1 0\"/>"));
  EXPECT_NE(d.message.find("child_frame: attribute 'pos' needs 3 numbers, got 2"),
            std::string::npos)
      << d.str();
}

TEST(Joints, MissingParentOrChild) {
  const std::vector<Diagnostic> problems =
      problemsOf(model("<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"/>"
                       "<joint name=\"jc\" type=\"ball\" child=\"c\"/>"
                       "<joint name=\"jd\" type=\"ball\" parent=\"c\"/>"));
  EXPECT_PROBLEM(problems, "bad.xml:6: ", "name='jc'", "has no parent");
  EXPECT_PROBLEM(problems, "bad.xml:6: ", "name='jd'", "has no child");
  EXPECT_EQ(problems.size(), 2u) << listing(problems);
}

// ---------------------------------------------------------------------------------------
// Virtual links, wires, cartilages, markers, defaults

TEST(VirtualLinks, ParentMustBeABodyOrGround) {
  Diagnostic d = onlyProblem(model("<virtual_link name=\"v\" parent=\"c\"/>"));
  EXPECT_NE(d.message.find("parent: unknown body 'c'"), std::string::npos) << d.str();
  d = onlyProblem(model("<virtual_link name=\"v\"/><virtual_link name=\"w\" parent=\"v\"/>"));
  EXPECT_NE(d.message.find("parent 'v' is a virtual link"), std::string::npos) << d.str();
  d = onlyProblem(model("<virtual_link name=\"v\" pos=\"1 2\"/>"));
  EXPECT_NE(d.message.find("attribute 'pos' needs 3 numbers"), std::string::npos);
  d = onlyProblem(model("<virtual_link name=\"v\"><point/></virtual_link>"));
  EXPECT_NE(d.message.find("unknown element <point> in <virtual_link>"), std::string::npos);
}

TEST(Wires, Rules) {
  auto wire = [](const std::string& attributes,
                 const std::string& points =
                     "<point body=\"a\" pos=\"0 0 0\"/><point body=\"b\" pos=\"0 0 0\"/>") {
    return model("<wire name=\"w\" " + attributes + ">" + points + "</wire>");
  };
  EXPECT_NO_THROW(parseModel(wire("kind=\"ligament\" damping=\"0\"")));
  EXPECT_NO_THROW(parseModel(wire("kind=\"tendon\"")));  // a tendon need not be coupled
  EXPECT_NO_THROW(
      parseModel(wire("kind=\"muscle\"",
                      "<point body=\"ground\" pos=\"0 0 0\"/><point body=\"a\" pos=\"0 0 "
                      "0\"/><point body=\"ground\" pos=\"1 0 0\"/>")));
  Diagnostic d = onlyProblem(wire("kind=\"muscle\" stiffness=\"0\""));
  EXPECT_NE(d.message.find("stiffness must be > 0 (is 0)"), std::string::npos);
  d = onlyProblem(wire("kind=\"muscle\" damping=\"-1\""));
  EXPECT_NE(d.message.find("damping must be >= 0 (is -1)"), std::string::npos);
  d = onlyProblem(wire("kind=\"muscle\" slack_length=\"-0.1\""));
  EXPECT_NE(d.message.find("slack_length must be > 0"), std::string::npos);
  d = onlyProblem(wire("kind=\"muscle\" max_isometric_force=\"0\""));
  EXPECT_NE(d.message.find("max_isometric_force must be > 0"), std::string::npos);
  d = onlyProblem(wire("kind=\"ligament\" max_isometric_force=\"10\""));
  EXPECT_NE(d.message.find("max_isometric_force applies to muscles only (this is a ligament)"),
            std::string::npos);
  d = onlyProblem(wire("kind=\"muscle\" muscle=\"w\""));
  EXPECT_NE(d.message.find("'muscle' applies to tendons only (this is a muscle)"),
            std::string::npos);
  d = onlyProblem(wire("kind=\"tendon\" muscle=\"nothing\""));
  EXPECT_NE(d.message.find("coupled to unknown muscle 'nothing'"), std::string::npos);
  d = onlyProblem(wire("kind=\"tendon\" muscle=\"w\""));
  EXPECT_NE(d.message.find("coupled to 'w', which is a tendon, not a muscle"), std::string::npos);
  d = onlyProblem(wire("kind=\"muscel\""));
  EXPECT_NE(d.message.find("unknown wire kind 'muscel'"), std::string::npos);
  EXPECT_NE(d.message.find("did you mean 'muscle'?"), std::string::npos);
  d = onlyProblem(wire(""));
  EXPECT_NE(d.message.find("missing attribute 'kind'"), std::string::npos);
  d = onlyProblem(wire("kind=\"muscle\"", ""));
  EXPECT_NE(d.message.find("has 0 points; a wire needs at least 2"), std::string::npos);
  d = onlyProblem(
      wire("kind=\"muscle\"", "<point body=\"a\" pos=\"0 0 0\"/><point pos=\"0 0 0\"/>"));
  EXPECT_NE(d.message.find("point 2 has no body"), std::string::npos) << d.str();
  d = onlyProblem(wire("kind=\"muscle\"", "<point body=\"a\" pos=\"0 0 0\"/><point body=\"b\"/>"));
  EXPECT_NE(d.message.find("point 2: missing attribute 'pos'"), std::string::npos) << d.str();
  d = onlyProblem(wire("kind=\"muscle\"",
                       "<point body=\"ground\" pos=\"0 0 0\"/>"
                       "<point body=\"ground\" pos=\"1 0 0\"/>"));
  EXPECT_NE(d.message.find("all 2 points are on 'ground'"), std::string::npos);
}

TEST(Wires, TendonMayCoupleToAMuscleDefinedLater) {
  const Model m = parseModel(
      model("<wire name=\"t\" kind=\"tendon\" muscle=\"m\"><point body=\"a\" pos=\"0 0 0\"/>"
            "<point body=\"b\" pos=\"0 0 0\"/></wire>"
            "<wire name=\"m\" kind=\"muscle\"><point body=\"a\" pos=\"0 0 0\"/>"
            "<point body=\"b\" pos=\"0 0 0\"/></wire>"));
  EXPECT_EQ(m.wires[0].muscle, "m");
}

TEST(Cartilages, Rules) {
  auto cartilage = [](const std::string& attributes, const std::string& points =
                                                         "<point body=\"a\" pos=\"0 0 0\"/>"
                                                         "<point body=\"b\" pos=\"0 0 0\"/>") {
    return model("<cartilage name=\"c\" " + attributes + ">" + points + "</cartilage>");
  };
  EXPECT_NO_THROW(parseModel(cartilage("stiffness=\"1e6\" contact_area=\"1e-4\"")));
  Diagnostic d = onlyProblem(cartilage("contact_area=\"1e-4\""));
  EXPECT_NE(d.message.find("missing attribute 'stiffness'"), std::string::npos) << d.str();
  d = onlyProblem(cartilage("stiffness=\"1e6\""));
  EXPECT_NE(d.message.find("missing attribute 'contact_area'"), std::string::npos);
  d = onlyProblem(cartilage("stiffness=\"-1\" contact_area=\"1e-4\""));
  EXPECT_NE(d.message.find("stiffness must be > 0"), std::string::npos);
  d = onlyProblem(cartilage("stiffness=\"1\" contact_area=\"0\""));
  EXPECT_NE(d.message.find("contact_area must be > 0"), std::string::npos);
  d = onlyProblem(cartilage("stiffness=\"1\" contact_area=\"1\" damping=\"-3\""));
  EXPECT_NE(d.message.find("damping must be >= 0"), std::string::npos);
  d = onlyProblem(cartilage("stiffness=\"1\" contact_area=\"1\" rest_length=\"0\""));
  EXPECT_NE(d.message.find("rest_length must be > 0"), std::string::npos);
  d = onlyProblem(
      cartilage("stiffness=\"1\" contact_area=\"1\"", "<point body=\"a\" pos=\"0 0 0\"/>"));
  EXPECT_EQ(d.str(),
            "bad.xml:6: element 'cartilage' name='c': has 1 point; a cartilage has "
            "exactly 2");
  d = onlyProblem(cartilage("stiffness=\"1\" contact_area=\"1\"", ""));
  EXPECT_NE(d.message.find("has 0 points"), std::string::npos);
  d = onlyProblem(cartilage("stiffness=\"1\" contact_area=\"1\"",
                            "<point body=\"a\" pos=\"0 0 0\"/><point body=\"a\" pos=\"0 1 0\"/>"));
  EXPECT_NE(d.message.find("both points are on 'a'"), std::string::npos);
  d = onlyProblem(cartilage("stiffness=\"1\" contact_area=\"1\"",
                            "<point body=\"a\" pos=\"0 0 0\"/><point body=\"q\" pos=\"0 1 0\"/>"));
  EXPECT_NE(d.message.find("point 2: unknown body 'q'"), std::string::npos);
}

TEST(Cartilages, DefaultsFillStiffnessAndDamping) {
  const std::string points = "<point body=\"a\" pos=\"0 0 0\"/><point body=\"b\" pos=\"0 0 0\"/>";
  // <defaults> may come after the cartilage it serves.
  Model m = parseModel(model("<cartilage name=\"c\" contact_area=\"1\">" + points +
                             "</cartilage><cartilage name=\"d\" stiffness=\"5\" damping=\"6\" "
                             "contact_area=\"1\">" +
                             points +
                             "</cartilage>"
                             "<defaults kind=\"cartilage\" stiffness=\"3\" damping=\"4\"/>"));
  EXPECT_EQ(m.cartilages[0].stiffness_N_per_m, 3.0);
  EXPECT_EQ(m.cartilages[0].damping_Ns_per_m, 4.0);
  EXPECT_EQ(m.cartilages[1].stiffness_N_per_m, 5.0);
  EXPECT_EQ(m.cartilages[1].damping_Ns_per_m, 6.0);
}

TEST(Defaults, Rules) {
  EXPECT_NO_THROW(
      parseModel(model("<defaults kind=\"tendon\"/><defaults kind=\"ligament\" "
                       "damping=\"0\"/>")));
  Diagnostic d =
      onlyProblem(model("<defaults kind=\"muscle\" stiffness=\"1\"/>\n"
                        "<defaults kind=\"muscle\" damping=\"1\"/>"));
  EXPECT_EQ(d.str(),
            "bad.xml:7: element 'defaults': kind 'muscle': more than one <defaults> "
            "for this kind (the first is at line 6)");
  d = onlyProblem(model("<defaults kind=\"bone\"/>"));
  EXPECT_NE(d.message.find("unknown kind 'bone'"), std::string::npos);
  d = onlyProblem(model("<defaults stiffness=\"1\"/>"));
  EXPECT_NE(d.message.find("missing attribute 'kind'"), std::string::npos);
  d = onlyProblem(model("<defaults kind=\"muscle\" stiffness=\"0\"/>"));
  EXPECT_EQ(d.str(), "bad.xml:6: element 'defaults': kind 'muscle': stiffness must be > 0 (is 0)");
  d = onlyProblem(model("<defaults kind=\"ligament\" damping=\"-1\"/>"));
  EXPECT_NE(d.message.find("kind 'ligament': damping must be >= 0"), std::string::npos);
  d = onlyProblem(model("<defaults kind=\"ligament\" slack=\"1\"/>"));
  EXPECT_NE(d.message.find("unknown attribute 'slack'"), std::string::npos);
}

TEST(FailureLoads, ReadOnWiresCartilagesAndDefaults) {
  const std::string points = "<point body=\"a\" pos=\"0 0 0\"/><point body=\"b\" pos=\"0 1 0\"/>";
  const Model m = parseModel(
      model("<defaults kind=\"ligament\" failure_load=\"800\"/>"
            "<wire name=\"w\" kind=\"ligament\" failure_load=\"2160\">" + points + "</wire>"
            "<cartilage name=\"c\" stiffness=\"1\" contact_area=\"1e-3\" failure_load=\"5e3\">" +
            points + "</cartilage>"));
  EXPECT_EQ(m.ligament_defaults.failure_load_N, 800.0);
  EXPECT_FALSE(m.muscle_defaults.failure_load_N);
  EXPECT_EQ(m.wires[0].failure_load_N, 2160.0);
  EXPECT_EQ(m.cartilages[0].failure_load_N, 5e3);
  // Written back and read again: the same values.
  const Model again = parseModel(writeModel(m));
  EXPECT_EQ(again.ligament_defaults.failure_load_N, 800.0);
  EXPECT_EQ(again.wires[0].failure_load_N, 2160.0);
  EXPECT_EQ(again.cartilages[0].failure_load_N, 5e3);
}

TEST(FailureLoads, BadValuesNameTheLine) {
  const std::string points = "<point body=\"a\" pos=\"0 0 0\"/><point body=\"b\" pos=\"0 1 0\"/>";
  Diagnostic d = onlyProblem(
      model("<wire name=\"w\" kind=\"ligament\" failure_load=\"0\">" + points + "</wire>"));
  EXPECT_EQ(d.str(), "bad.xml:6: element 'wire' name='w': failure_load must be > 0 (is 0)");
  d = onlyProblem(model("\n<cartilage name=\"c\" stiffness=\"1\" contact_area=\"1\" "
                        "failure_load=\"-5\">" + points + "</cartilage>"));
  EXPECT_EQ(d.str(),
            "bad.xml:7: element 'cartilage' name='c': failure_load must be > 0 (is -5)");
  d = onlyProblem(model("<defaults kind=\"tendon\" failure_load=\"strong\"/>"));
  EXPECT_EQ(d.file, "bad.xml");
  EXPECT_EQ(d.line, 6);
  EXPECT_NE(d.message.find("attribute 'failure_load'"), std::string::npos) << d.str();
  d = onlyProblem(model("<defaults kind=\"muscle\" failure_load=\"inf\"/>"));
  EXPECT_EQ(d.line, 6);
  EXPECT_NE(d.message.find("failure_load"), std::string::npos) << d.str();
  d = onlyProblem(model("<wire name=\"w\" kind=\"muscle\" failure_load=\"1 2\">" + points +
                        "</wire>"));
  EXPECT_NE(d.message.find("attribute 'failure_load': '1 2' is not a single number"),
            std::string::npos)
      << d.str();
}

TEST(Markers, Rules) {
  Diagnostic d = onlyProblem(model("<marker name=\"m\" body=\"c\" pos=\"0 0 0\"/>"));
  EXPECT_EQ(d.str(), "bad.xml:6: element 'marker' name='m': unknown body 'c'");
  d = onlyProblem(model("<virtual_link name=\"v\"/><marker name=\"m\" body=\"v\" pos=\"0 0 0\"/>"));
  EXPECT_NE(d.message.find("is a virtual link; markers go on bodies"), std::string::npos);
  d = onlyProblem(model("<marker name=\"m\" body=\"a\" pos=\"0 0 0\" weight=\"-1\"/>"));
  EXPECT_NE(d.message.find("weight must be >= 0 (is -1)"), std::string::npos);
  d = onlyProblem(model("<marker name=\"m\" body=\"a\"/>"));
  EXPECT_NE(d.message.find("missing attribute 'pos'"), std::string::npos);
  d = onlyProblem(model("<marker name=\"m\" pos=\"0 0 0\"/>"));
  EXPECT_NE(d.message.find("has no body"), std::string::npos);
}

TEST(ContactPoints, ReadAndRules) {
  const std::string xml = model(
      "<contact_point name=\"heel\" body=\"a\" pos=\"-0.03 -0.075 0.005\"/>");
  const Model m = parseModel(xml, "ok.xml");
  ASSERT_EQ(m.contact_points.size(), 1u);
  EXPECT_EQ(m.contact_points[0].name, "heel");
  EXPECT_EQ(m.contact_points[0].body, "a");
  EXPECT_EQ(m.contact_points[0].position_m, Vec3(-0.03, -0.075, 0.005));
  EXPECT_EQ(m.contact_points[0].where.line, 6);
  EXPECT_EQ(m.findContactPoint("heel"), 0);
  EXPECT_EQ(m.findContactPoint("toe"), -1);

  Diagnostic d = onlyProblem(model("<contact_point name=\"p\" body=\"c\" pos=\"0 0 0\"/>"));
  EXPECT_EQ(d.str(), "bad.xml:6: element 'contact_point' name='p': unknown body 'c'");
  d = onlyProblem(
      model("<virtual_link name=\"v\"/><contact_point name=\"p\" body=\"v\" pos=\"0 0 0\"/>"));
  EXPECT_NE(d.message.find("is a virtual link; contact points go on bodies"), std::string::npos);
  d = onlyProblem(model("<contact_point name=\"p\" body=\"ground\" pos=\"0 0 0\"/>"));
  EXPECT_EQ(d.element, "contact_point");
  d = onlyProblem(model("<contact_point name=\"p\" body=\"a\" pos=\"0 1e0x 0\"/>"));
  EXPECT_EQ(d.line, 6);
  EXPECT_NE(d.message.find("pos"), std::string::npos) << d.str();
  d = onlyProblem(model("<contact_point name=\"p\" body=\"a\" pos=\"0 0\"/>"));
  EXPECT_NE(d.message.find("pos"), std::string::npos) << d.str();
  d = onlyProblem(model("<contact_point name=\"p\" body=\"a\"/>"));
  EXPECT_NE(d.message.find("missing attribute 'pos'"), std::string::npos);
  d = onlyProblem(model("<contact_point name=\"p\" body=\"a\" pos=\"0 0 0\" weight=\"1\"/>"));
  EXPECT_NE(d.message.find("unknown attribute 'weight'"), std::string::npos);
  d = onlyProblem(model("<contact_point name=\"p\" pos=\"0 0 0\"/>"));
  EXPECT_NE(d.message.find("has no body"), std::string::npos);
  d = onlyProblem(model("<contact_point name=\"p\" body=\"a\" pos=\"0 0 0\"/>\n"
                        "<contact_point name=\"p\" body=\"a\" pos=\"0 0 1\"/>"));
  EXPECT_EQ(d.line, 7);
  EXPECT_NE(d.message.find("duplicate name 'p'"), std::string::npos) << d.str();
  // Contact points have their own namespace: a marker may share the name.
  EXPECT_NO_THROW(parseModel(model("<marker name=\"p\" body=\"a\" pos=\"0 0 0\"/>"
                                   "<contact_point name=\"p\" body=\"a\" pos=\"0 0 0\"/>"),
                             "ok.xml"));
}

// ---------------------------------------------------------------------------------------
// validate() on models made in code

TEST(Validate, ModelMadeInCode) {
  Model m = everyFeatureModel();
  EXPECT_TRUE(validate(m).empty());

  m.bodies[1].mass_kg = std::numeric_limits<double>::quiet_NaN();
  m.wires[0].points[1].body = "femur_l";
  m.joints[2].axis = Vec3(0, 0, 2);
  m.joints[1].default_angle_rad = 0.5;                   // a ball joint
  m.joints[0].axis = Vec3::UnitX();                      // a free joint
  m.bodies[0].geometry[1].size_m = Vec3(0.05, 0.01, 0);  // sphere with a second size
  m.markers[0].position_m.x() = std::numeric_limits<double>::infinity();
  m.format_version = 3;
  m.cartilages[0].b.body = "femur_r";
  const std::vector<Diagnostic> problems = validate(m);
  EXPECT_PROBLEM(problems, "element 'body' name='femur_r': ", "mass is not finite");
  EXPECT_PROBLEM(problems, "element 'wire' name='rectus_femoris_r': ",
                 "point 2: unknown body 'femur_l' (did you mean 'femur_r'?)");
  EXPECT_PROBLEM(problems, "element 'joint' name='knee_r': ", "axis is not a unit vector");
  EXPECT_PROBLEM(problems, "element 'joint' name='hip_r': ", "default angle applies to pin");
  EXPECT_PROBLEM(problems, "element 'joint' name='ground_pelvis': ", "axis applies to pin");
  EXPECT_PROBLEM(problems, "element 'body' name='pelvis': ",
                 "geometry 2: a sphere takes 1 size number(s); the unused entries must be 0");
  EXPECT_PROBLEM(problems, "element 'marker' name='RASI': ", "pos is not finite");
  EXPECT_PROBLEM(problems,
                 "element 'somato_model' name='every_feature': ", "unsupported format version 3");
  EXPECT_PROBLEM(problems,
                 "element 'cartilage' name='knee_medial_r': ", "both points are on 'femur_r'");
  EXPECT_EQ(problems.size(), 9u) << listing(problems);
  for (const Diagnostic& d : problems) {
    EXPECT_EQ(d.file, "");
    EXPECT_EQ(d.line, 0);
  }
}

TEST(Validate, UsesTheElementsSourceLocation) {
  Model m = parseModel(kArmXml, "arm.xml");
  m.markers[0].body = "humerous";
  const std::vector<Diagnostic> problems = validate(m);
  ASSERT_EQ(problems.size(), 1u) << listing(problems);
  EXPECT_EQ(problems[0].str(), "arm.xml:" + std::to_string(lineOf(kArmXml, "RELB")) +
                                   ": element 'marker' name='RELB': unknown body 'humerous' "
                                   "(did you mean 'humerus'?)");
}

TEST(Validate, EmptyModelNeedsOnlyAName) {
  Model m;
  std::vector<Diagnostic> problems = validate(m);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].str(), "element 'somato_model': the model has no name");
  m.name = "x";
  EXPECT_TRUE(validate(m).empty());
}

// ---------------------------------------------------------------------------------------
// Files

TEST(LoadModel, MissingFileNamesThePath) {
  const std::string path = "/nonexistent_somato_dir/arm_model.xml";
  try {
    loadModel(path);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("cannot read the model file: the file does not exist"), std::string::npos) << what;
    ASSERT_EQ(e.problems().size(), 1u);
    EXPECT_EQ(e.problems()[0].file, path);
  }
}

TEST(LoadModel, DirectoryIsAClearError) {
  const std::string dir = test::tempDir("model_xml_dir");
  try {
    loadModel(dir);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

TEST(LoadModel, MessagesUseTheRealPath) {
  const std::string path = test::tempDir("model_xml_load") + "/bad_arm.xml";
  const std::string xml = model(
      "<marker name=\"m\" body=\"humerous\" pos=\"0 0 0\"/>\n"
      "<marker name=\"n\" body=\"a\" pos=\"0 0 x\"/>");
  {
    std::ofstream out(path);
    out << xml;
  }
  try {
    loadModel(path);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    ASSERT_EQ(e.problems().size(), 2u) << e.what();
    EXPECT_EQ(e.problems()[0].str(),
              path + ":6: element 'marker' name='m': unknown body 'humerous'");
    EXPECT_EQ(e.problems()[1].str(),
              path + ":7: element 'marker' name='n': attribute 'pos': 'x' is not a number");
  }

  const std::string good = test::tempDir("model_xml_load") + "/arm.xml";
  {
    std::ofstream out(good);
    out << kArmXml;
  }
  const Model m = loadModel(good);
  EXPECT_EQ(m.source_file, good);
  EXPECT_EQ(m.wires[0].where.file, good);
  EXPECT_EQ(m.wires[0].where.line, lineOf(kArmXml, "biceps_long\" kind"));
}

TEST(LoadModel, EmptyFileIsAnXmlError) {
  const std::string path = test::tempDir("model_xml_empty") + "/empty.xml";
  { std::ofstream out(path); }
  try {
    loadModel(path);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": XML syntax error", 0), 0u) << e.what();
  }
}

TEST(ModelXml, FixedBodiesAndRegions) {
  const std::string xml =
      "<somato_model version=\"1\" name=\"f\">\n"
      "  <body name=\"head\" region=\"head\" mass=\"4\" inertia=\"0.02 0.02 0.02\"/>\n"
      "  <joint name=\"neck\" type=\"ball\" parent=\"ground\" child=\"head\"/>\n"
      "  <fixed body=\"head\"/>\n"
      "  <fixed body=\"heda\"/>\n"
      "  <fixed body=\"head\"/>\n"
      "</somato_model>\n";
  try {
    parseModel(xml, "f.xml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    ASSERT_EQ(e.problems().size(), 2u) << e.what();
    EXPECT_NE(
        std::string(e.what()).find("f.xml:5: element 'fixed' name='heda': unknown body 'heda'"),
        std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("f.xml:6:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("more than once"), std::string::npos) << e.what();
  }
  std::string ok = xml;
  ok.erase(ok.find("  <fixed body=\"heda\"/>\n"), std::string("  <fixed body=\"heda\"/>\n").size());
  ok.erase(ok.rfind("  <fixed body=\"head\"/>\n"),
           std::string("  <fixed body=\"head\"/>\n").size());
  const Model m = parseModel(ok, "f.xml");
  ASSERT_EQ(m.fixed_bodies.size(), 1u);
  EXPECT_EQ(m.fixed_bodies[0].body, "head");
  EXPECT_EQ(m.fixed_bodies[0].where.line, 4);
  EXPECT_EQ(m.bodies[0].region, "head");
  const Model again = parseModel(writeModel(m));
  EXPECT_EQ(again.fixed_bodies[0].body, "head");
  EXPECT_EQ(again.bodies[0].region, "head");
}

// ---------------------------------------------------------------------------------------
// Anatomical joint limits (<joint_limit>)

const char* kKneeLimit =
    "<joint_limit joint=\"jb\" sequence=\"ZXY\" source=\"Grood &amp; Suntay 1983\">\n"
    "  <angle n=\"1\" name=\"flexion\" min=\"-2.4\" max=\"0.1\"/>\n"
    "  <angle n=\"2\" min=\"-0.05\"/>\n"
    "  <angle n=\"3\" name=\"axial_rotation\"/>\n"
    "  <coupled angle=\"3\" by=\"1\">\n"
    "    <point by=\"-1.5\" min=\"-0.8\" max=\"0.4\"/>\n"
    "    <point by=\"-0.1\" min=\"-0.4\" max=\"0.2\"/>\n"
    "  </coupled>\n"
    "</joint_limit>";

TEST(JointLimits, ReadWriteRoundTrip) {
  const Model m = parseModel(model(kKneeLimit), "limits.xml");
  ASSERT_EQ(m.joint_limits.size(), 1u);
  const JointLimit& l = m.joint_limits[0];
  EXPECT_EQ(l.joint, "jb");
  EXPECT_EQ(l.sequence, "ZXY");
  EXPECT_EQ(l.source, "Grood & Suntay 1983");
  EXPECT_EQ(l.where.line, kFirstExtraLine);
  ASSERT_EQ(l.ranges.size(), 3u);
  EXPECT_EQ(l.ranges[0].angle, 0);
  EXPECT_EQ(l.ranges[0].name, "flexion");
  EXPECT_EQ(l.ranges[0].min_rad, -2.4);
  EXPECT_EQ(l.ranges[0].max_rad, 0.1);
  EXPECT_EQ(l.ranges[1].min_rad, -0.05);
  EXPECT_EQ(l.ranges[1].max_rad, std::numeric_limits<double>::infinity());  // absent bound
  EXPECT_EQ(l.ranges[2].name, "axial_rotation");
  ASSERT_EQ(l.couplings.size(), 1u);
  EXPECT_EQ(l.couplings[0].angle, 2);
  EXPECT_EQ(l.couplings[0].by, 0);
  EXPECT_EQ(l.couplings[0].by_rad, (std::vector<double>{-1.5, -0.1}));
  EXPECT_EQ(l.couplings[0].min_rad, (std::vector<double>{-0.8, -0.4}));
  EXPECT_EQ(l.couplings[0].max_rad, (std::vector<double>{0.4, 0.2}));
  const std::string xml = writeModel(m);
  const Model again = parseModel(xml, "written.xml");
  ASSERT_EQ(again.joint_limits.size(), 1u);
  const JointLimit& k = again.joint_limits[0];
  EXPECT_EQ(k.joint, l.joint);
  EXPECT_EQ(k.source, l.source);
  ASSERT_EQ(k.ranges.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(k.ranges[i].angle, l.ranges[i].angle);
    EXPECT_EQ(k.ranges[i].name, l.ranges[i].name);
    EXPECT_EQ(k.ranges[i].min_rad, l.ranges[i].min_rad);
    EXPECT_EQ(k.ranges[i].max_rad, l.ranges[i].max_rad);
  }
  EXPECT_EQ(k.couplings[0].by_rad, l.couplings[0].by_rad);
  EXPECT_EQ(k.couplings[0].min_rad, l.couplings[0].min_rad);
  EXPECT_EQ(k.couplings[0].max_rad, l.couplings[0].max_rad);
  EXPECT_EQ(writeModel(again), xml);
  EXPECT_EQ(m.findJointLimit("jb"), 0);
  EXPECT_EQ(m.findJointLimit("ja"), -1);
}

TEST(JointLimits, ErrorsNameTheLine) {
  auto limit = [](const std::string& attributes, const std::string& children) {
    return model("<joint_limit " + attributes + ">\n" + children + "\n</joint_limit>");
  };
  const int line = kFirstExtraLine, child = kFirstExtraLine + 1;
  Diagnostic d = onlyProblem(limit("joint=\"nope\" sequence=\"ZXY\"", ""));
  EXPECT_EQ(d.str(), "bad.xml:" + std::to_string(line) +
                         ": element 'joint_limit' name='nope': joint 'nope' is not in the model");
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZZY\"", ""));
  EXPECT_NE(d.message.find("sequence 'ZZY': consecutive axes must differ"), std::string::npos)
      << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZWY\"", ""));
  EXPECT_NE(d.message.find("'W' is not X, Y or Z"), std::string::npos) << d.str();
  d = onlyProblem(limit("joint=\"jb\"", ""));
  EXPECT_NE(d.message.find("missing attribute 'sequence'"), std::string::npos) << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZXY\"", "<angle n=\"4\" min=\"0\" max=\"1\"/>"));
  EXPECT_EQ(d.line, child);
  EXPECT_NE(d.message.find("angle 1: attribute 'n': 4 is not 1, 2 or 3"), std::string::npos)
      << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZXY\"", "<angle n=\"1\" min=\"1\" max=\"0\"/>"));
  EXPECT_NE(d.message.find("angle 1: min 57.2958 deg is above max 0 deg"), std::string::npos)
      << d.str();
  d = onlyProblem(
      limit("joint=\"jb\" sequence=\"ZXY\"",
            "<angle n=\"2\" min=\"0\" max=\"1\"/><angle n=\"2\" min=\"0\" max=\"1\"/>"));
  EXPECT_NE(d.message.find("angle 2 has more than one range"), std::string::npos) << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZXY\"",
                        "<coupled angle=\"3\" by=\"1\"><point by=\"0\" min=\"0\" max=\"1\"/>"
                        "<point by=\"-1\" min=\"0\" max=\"1\"/></coupled>"));
  EXPECT_NE(
      d.message.find(
          "coupled range of angle 3, point 2: 'by' -57.2958 deg is not above the previous 0 deg"),
      std::string::npos)
      << d.str();
  d = onlyProblem(
      limit("joint=\"jb\" sequence=\"ZXY\"",
            "<coupled angle=\"3\" by=\"3\"><point by=\"0\" min=\"0\" max=\"1\"/></coupled>"));
  EXPECT_NE(d.message.find("coupled range of angle 3 depends on itself"), std::string::npos)
      << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZXY\"", "<coupled angle=\"3\" by=\"1\"/>"));
  EXPECT_NE(d.message.find("coupled 1: has no <point>"), std::string::npos) << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZXY\"",
                        "<coupled angle=\"3\" by=\"1\"><point by=\"0\" min=\"0\"/></coupled>"));
  EXPECT_NE(d.message.find("coupled 1, point 1: missing attribute 'max'"), std::string::npos)
      << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZXY\" side=\"r\"", ""));
  EXPECT_NE(d.message.find("unknown attribute 'side' on <joint_limit>"), std::string::npos)
      << d.str();
  d = onlyProblem(limit("joint=\"jb\" sequence=\"ZXY\"", "<range coord=\"rx\"/>"));
  EXPECT_NE(d.message.find("unknown element <range> in <joint_limit>"), std::string::npos)
      << d.str();
  // Not a ball joint; a second limit for the same joint.
  d =
      onlyProblem(model("<body name=\"c\" mass=\"1\" inertia=\"1 1 1\"/>"
                        "<joint name=\"jc\" type=\"pin\" parent=\"b\" child=\"c\"/>"
                        "<joint_limit joint=\"jc\" sequence=\"ZXY\"/>"));
  EXPECT_NE(d.message.find("joint 'jc' is a pin joint; joint limits are for ball joints"),
            std::string::npos)
      << d.str();
  d =
      onlyProblem(model("<joint_limit joint=\"jb\" sequence=\"ZXY\"/>\n<joint_limit joint=\"jb\" "
                        "sequence=\"XYZ\"/>"));
  EXPECT_EQ(d.line, kFirstExtraLine + 1);
  EXPECT_NE(d.message.find("more than one <joint_limit> (first at line " +
                           std::to_string(kFirstExtraLine)),
            std::string::npos)
      << d.str();
}

TEST(ParseModel, MuscleFibreParametersAreChecked) {
  const std::string xml = R"(<somato_model version="1" name="m">
  <body name="a" mass="1" com="0 0 0" inertia="1 1 1"/>
  <joint name="j" type="ball" parent="ground" child="a"/>
  <wire name="mu" kind="muscle" optimal_fiber_length="-0.1" pennation_angle="1.6">
    <point body="ground" pos="0 0 0"/><point body="a" pos="0 1 0"/>
  </wire>
  <wire name="li" kind="ligament" tendon_slack_length="0.2">
    <point body="ground" pos="0 0 0"/><point body="a" pos="0 1 0"/>
  </wire>
</somato_model>
)";
  const std::vector<Diagnostic> p = problemsOf(xml);
  EXPECT_TRUE(hasProblem(p, "bad.xml:4: ", {"mu", "optimal_fiber_length must be > 0"})) << listing(p);
  EXPECT_TRUE(hasProblem(p, "bad.xml:4: ", {"mu", "pennation_angle", "below 1.5 rad"})) << listing(p);
  EXPECT_TRUE(hasProblem(p, "bad.xml:7: ", {"li", "tendon_slack_length applies to muscles only"}))
      << listing(p);
}

}  // namespace model_xml_test
}  // namespace somato
