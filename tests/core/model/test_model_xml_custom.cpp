// Model files with custom joints, functions, conditional and moving path points and wrapping
// surfaces (core/src/model/model_xml.cpp; docs/model-format.md): reading, the consistency
// rules with their messages, and an exact round trip through the writer.
#include <gtest/gtest.h>
#include <somato/core/model/model_xml.h>

#include <string>
#include <vector>

namespace somato {
namespace model_xml_custom_test {

// A thigh and a shank on a custom knee (rotation = the coordinate, translations = splines of
// it), a muscle with a conditional and a moving point wrapping a cylinder, and every
// function kind.
std::string kneeModel(const std::string& extra_joint = "", const std::string& extra = "") {
  return R"(<somato_model version="1" name="knee">
  <body name="thigh" mass="8" com="0 -0.2 0" inertia="0.1 0 0  0 0.02 0  0 0 0.1"/>
  <body name="shank" mass="3.5" com="0 -0.2 0" inertia="0.05 0 0  0 0.006 0  0 0 0.05"/>
  <joint name="hip" type="pin" parent="ground" child="thigh" axis="0 0 1">
    <parent_frame pos="0 1 0" rot="0 0 0"/>
    <child_frame pos="0 0 0" rot="0 0 0"/>
  </joint>
  <joint name="knee" type="custom" parent="thigh" child="shank">
    <parent_frame pos="0 -0.4 0" rot="0 0 0"/>
    <child_frame pos="0 0 0" rot="0 0 0"/>
    <coordinate name="knee_angle" rotational="true" default="-0.2" min="-2.0944" max="0.1745" clamped="true"/>
    <rotation axis="0 0 1" coordinate="knee_angle"/>
    <rotation axis="1 0 0"><constant value="0"/></rotation>
    <rotation axis="0 1 0"/>
    <translation axis="1 0 0" coordinate="knee_angle"><simm_spline x="-2.0944 -1.0472 0 0.1745" y="-0.0032 0.0041 -0.0052 -0.0053"/></translation>
    <translation axis="0 1 0" coordinate="knee_angle"><natural_cubic_spline x="-2.0944 -1 0 0.1745" y="-0.4226 -0.4082 -0.3960 -0.3940" scale="1.05"/></translation>
    <translation axis="0 0 1" coordinate="knee_angle"><polynomial coefficients="0.001 0 -0.002"><of><linear slope="0.5" intercept="0.1"/></of></polynomial></translation>
  </joint>)" + extra_joint + R"(
  <wrap_surface name="condyles" body="thigh" shape="cylinder" dimensions="0.025 0.1" pos="0 -0.4 0" rot="0 0 0" quadrant="-x"/>
  <wire name="vasti" kind="muscle" max_isometric_force="5000" optimal_fiber_length="0.087" tendon_slack_length="0.16">
    <point body="thigh" pos="0.03 -0.2 0"/>
    <point body="thigh" pos="0.035 -0.38 0" condition="knee_angle" condition_range="-2.6 -1.4"/>
    <point body="shank" pos="0.04 -0.05 0">
      <moving component="x" coordinate="knee_angle"><piecewise_linear x="-2.0944 0.1745" y="0.0155 0.0390"/></moving>
      <moving component="y" coordinate="knee_angle"><simm_spline x="-2 -1 0 0.17" y="0.025 0.02 0.01 0.008"/></moving>
    </point>
    <wrap surface="condyles" range="1 2"/>
  </wire>)" + extra + R"(
</somato_model>)";
}

std::vector<Diagnostic> problemsOf(const std::string& xml) {
  try {
    parseModel(xml, "knee.xml");
  } catch (const InputError& e) {
    return e.problems();
  }
  ADD_FAILURE() << "parseModel accepted the model";
  return {};
}

// True if one problem's text contains every part.
bool hasProblem(const std::vector<Diagnostic>& problems, const std::vector<std::string>& parts) {
  for (const Diagnostic& d : problems) {
    const std::string s = d.str();
    bool all = true;
    for (const std::string& p : parts) all = all && s.find(p) != std::string::npos;
    if (all) return true;
  }
  return false;
}

std::string listing(const std::vector<Diagnostic>& problems) {
  std::string text;
  for (const Diagnostic& d : problems) text += "  " + d.str() + "\n";
  return text;
}

TEST(CustomJointFile, ReadsCoordinatesAxesAndFunctions) {
  const Model m = parseModel(kneeModel(), "knee.xml");
  const Joint& knee = m.joints[1];
  ASSERT_EQ(knee.type, JointType::Custom);
  EXPECT_EQ(dofCount(knee), 1);
  ASSERT_EQ(knee.coordinates.size(), 1u);
  const JointCoordinate& q = knee.coordinates[0];
  EXPECT_EQ(q.name, "knee_angle");
  EXPECT_TRUE(q.rotational);
  EXPECT_TRUE(q.clamped);
  EXPECT_DOUBLE_EQ(q.default_value, -0.2);
  EXPECT_DOUBLE_EQ(q.min, -2.0944);
  EXPECT_DOUBLE_EQ(q.max, 0.1745);
  // A rotation with a coordinate and no function follows it one to one; without a
  // coordinate it is fixed at 0.
  EXPECT_EQ(knee.rotations[0].coordinate, "knee_angle");
  EXPECT_DOUBLE_EQ(knee.rotations[0].function.value(-0.7), -0.7);
  EXPECT_TRUE(knee.rotations[2].function.isConstant());
  EXPECT_EQ(knee.rotations[2].axis, Vec3::UnitY());
  // The splines pass through their knots; scale and composition apply.
  EXPECT_EQ(knee.translations[0].function.kind(), ScalarFunction::Kind::SimmSpline);
  EXPECT_NEAR(knee.translations[0].function.value(-1.0472), 0.0041, 1e-15);
  EXPECT_NEAR(knee.translations[1].function.value(-1), 1.05 * -0.4082, 1e-15);
  const double g = 0.5 * 0.3 + 0.1;  // inner linear at x = 0.3
  EXPECT_NEAR(knee.translations[2].function.value(0.3), 0.001 * g * g - 0.002, 1e-15);
}

TEST(CustomJointFile, ReadsConditionalAndMovingPointsAndWraps) {
  const Model m = parseModel(kneeModel(), "knee.xml");
  ASSERT_EQ(m.wrap_surfaces.size(), 1u);
  const WrapSurface& s = m.wrap_surfaces[0];
  EXPECT_EQ(s.shape, WrapSurface::Shape::Cylinder);
  EXPECT_DOUBLE_EQ(s.dimensions_m[0], 0.025);
  EXPECT_DOUBLE_EQ(s.dimensions_m[1], 0.1);
  EXPECT_EQ(s.quadrant, "-x");
  EXPECT_DOUBLE_EQ(s.pose.position_m.y(), -0.4);
  const Wire& w = m.wires[0];
  ASSERT_EQ(w.points.size(), 3u);
  EXPECT_EQ(w.points[1].condition_coordinate, "knee_angle");
  EXPECT_DOUBLE_EQ(w.points[1].condition_min, -2.6);
  EXPECT_DOUBLE_EQ(w.points[1].condition_max, -1.4);
  ASSERT_TRUE(w.points[2].moving.has_value());
  EXPECT_EQ(w.points[2].moving->coordinate[0], "knee_angle");
  EXPECT_EQ(w.points[2].moving->coordinate[2], "");
  EXPECT_NEAR(w.points[2].moving->function[0].value(0.1745), 0.0390, 1e-15);
  ASSERT_EQ(w.wraps.size(), 1u);
  EXPECT_EQ(w.wraps[0].surface, "condyles");
  EXPECT_EQ(w.wraps[0].range_begin, 1);
  EXPECT_EQ(w.wraps[0].range_end, 2);
}

TEST(CustomJointFile, RoundTripIsExact) {
  const Model m = parseModel(kneeModel(), "knee.xml");
  const std::string xml = writeModel(m);
  const Model read = parseModel(xml, "written.xml");
  EXPECT_EQ(writeModel(read), xml);
  // The functions survive with their values and derivatives.
  for (int k = 0; k < 3; ++k) {
    const ScalarFunction& a = m.joints[1].translations[k].function;
    const ScalarFunction& b = read.joints[1].translations[k].function;
    for (double x : {-2.5, -1.3, -0.4, 0.0, 0.1, 0.5}) {
      EXPECT_EQ(a.value(x), b.value(x)) << k << " at " << x;
      EXPECT_EQ(a.derivative(x, 2), b.derivative(x, 2)) << k << " at " << x;
    }
  }
  EXPECT_EQ(read.wires[0].points[2].moving->function[1].value(-0.5),
            m.wires[0].points[2].moving->function[1].value(-0.5));
  EXPECT_EQ(read.wires[0].wraps[0].range_end, 2);
  EXPECT_EQ(read.wrap_surfaces[0].quadrant, "-x");
}

TEST(CustomJointFile, ReportsBadCustomJoints) {
  const std::string ball_with_coordinate = R"(
  <body name="foot" mass="1" com="0 0 0" inertia="0.01 0 0  0 0.01 0  0 0 0.01"/>
  <joint name="ankle" type="ball" parent="shank" child="foot">
    <coordinate name="ankle_angle"/>
  </joint>)";
  auto problems = problemsOf(kneeModel(ball_with_coordinate));
  EXPECT_TRUE(hasProblem(problems, {"joint' name='ankle'", "applies to custom joints only"}))
      << listing(problems);

  std::string xml = kneeModel();
  xml.replace(xml.find("<rotation axis=\"0 0 1\" coordinate=\"knee_angle\"/>"),
              std::string("<rotation axis=\"0 0 1\" coordinate=\"knee_angle\"/>").size(),
              "<rotation axis=\"0 0 1\" coordinate=\"knee_angel\"/>");
  problems = problemsOf(xml);
  EXPECT_TRUE(hasProblem(problems, {"rotation 1", "'knee_angel' is not a coordinate of this joint",
                                    "did you mean 'knee_angle'"}))
      << listing(problems);

  xml = kneeModel();
  xml.replace(xml.find("<rotation axis=\"0 1 0\"/>"), std::string("<rotation axis=\"0 1 0\"/>").size(), "");
  problems = problemsOf(xml);
  EXPECT_TRUE(hasProblem(problems, {"exactly 3 <rotation> and 3 <translation>", "has 2 and 3"}))
      << listing(problems);

  xml = kneeModel();
  xml.replace(xml.find("x=\"-2.0944 -1.0472 0 0.1745\""), std::string("x=\"-2.0944 -1.0472 0 0.1745\"").size(),
              "x=\"-2.0944 -1.0472 -1.5 0.1745\"");
  problems = problemsOf(xml);
  EXPECT_TRUE(hasProblem(problems, {"knee.xml:15:", "translation 1: simm_spline: x values must increase strictly (knot 3)"}))
      << listing(problems);

  // A second custom joint reusing the coordinate name.
  const std::string duplicate = R"(
  <body name="foot" mass="1" com="0 0 0" inertia="0.01 0 0  0 0.01 0  0 0 0.01"/>
  <joint name="ankle" type="custom" parent="shank" child="foot">
    <coordinate name="knee_angle"/>
    <coordinate name="idle"/>
    <rotation axis="0 0 1" coordinate="knee_angle"/><rotation axis="1 0 0"/><rotation axis="0 1 0"/>
    <translation axis="1 0 0"/><translation axis="0 1 0"/><translation axis="0 0 1"><linear slope="2" intercept="0"/></translation>
  </joint>)";
  problems = problemsOf(kneeModel(duplicate));
  EXPECT_TRUE(hasProblem(problems, {"duplicate name 'knee_angle'"})) << listing(problems);
  EXPECT_TRUE(hasProblem(problems, {"coordinate 'idle' moves no transform axis"})) << listing(problems);
  EXPECT_TRUE(hasProblem(problems, {"translation 3", "a function of no coordinate must be a constant"}))
      << listing(problems);
}

TEST(CustomJointFile, ReportsBadPathPointsAndWraps) {
  std::string xml = kneeModel();
  xml.replace(xml.find("condition=\"knee_angle\""), std::string("condition=\"knee_angle\"").size(),
              "condition=\"knee_angl\"");
  auto problems = problemsOf(xml);
  EXPECT_TRUE(hasProblem(problems, {"wire' name='vasti'", "point 2: condition: unknown coordinate 'knee_angl'",
                                    "did you mean 'knee_angle'"}))
      << listing(problems);

  xml = kneeModel();
  xml.replace(xml.find("<wrap surface=\"condyles\" range=\"1 2\"/>"),
              std::string("<wrap surface=\"condyles\" range=\"1 2\"/>").size(),
              "<wrap surface=\"condyle\" range=\"2 5\"/>");
  problems = problemsOf(xml);
  EXPECT_TRUE(hasProblem(problems, {"wrap 1: unknown wrap surface 'condyle'", "did you mean 'condyles'"}))
      << listing(problems);
  EXPECT_TRUE(hasProblem(problems, {"wrap 1: range 2 5 does not name two points"})) << listing(problems);

  const std::string bad_surface =
      R"(<wrap_surface name="ball" body="thihg" shape="sphere" dimensions="-0.02" quadrant="+w"/>)";
  problems = problemsOf(kneeModel("", bad_surface));
  EXPECT_TRUE(hasProblem(problems, {"wrap_surface' name='ball'", "unknown body 'thihg'", "did you mean 'thigh'"}))
      << listing(problems);
  EXPECT_TRUE(hasProblem(problems, {"dimension 1 must be > 0"})) << listing(problems);
  EXPECT_TRUE(hasProblem(problems, {"unknown quadrant '+w'"})) << listing(problems);

  problems = problemsOf(kneeModel("", R"(<wrap_surface name="t" body="shank" shape="cone" dimensions="1"/>)"));
  EXPECT_TRUE(hasProblem(problems, {"unknown shape 'cone'", "cylinder, sphere, ellipsoid or torus"}))
      << listing(problems);

  xml = kneeModel();
  xml.replace(xml.find("<moving component=\"x\""), std::string("<moving component=\"x\"").size(),
              "<moving component=\"w\"");
  problems = problemsOf(xml);
  EXPECT_TRUE(hasProblem(problems, {"component 'w' is not x, y or z"})) << listing(problems);
}

}  // namespace model_xml_custom_test
}  // namespace somato
