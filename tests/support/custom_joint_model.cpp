#include "custom_joint_model.h"

namespace somato::test {

namespace {

Body makeBody(const std::string& name, double mass) {
  Body b;
  b.name = name;
  b.mass_kg = mass;
  b.com_B_m = Vec3(0.01, -0.2, 0.005);
  b.inertia_com_B_kgm2 = Vec3(0.05, 0.01, 0.04).asDiagonal();
  return b;
}

JointCoordinate coordinate(const std::string& name, double def, double min, double max,
                           bool clamped) {
  JointCoordinate c;
  c.name = name;
  c.default_value = def;
  c.min = min;
  c.max = max;
  c.clamped = clamped;
  return c;
}

TransformAxis axis(const Vec3& a, const std::string& coordinate, const ScalarFunction& f) {
  TransformAxis t;
  t.axis = a;
  t.coordinate = coordinate;
  t.function = f;
  return t;
}

/// gait2392's knee translations (x, y of knee_angle_r), m.
const std::vector<double> kKneeX = {-2.0944, -1.74533, -1.39626, -1.0472, -0.698132,
                                    -0.349066, -0.174533, 0.197344, 0.337395, 0.490178,
                                    1.52146, 2.0944};
const std::vector<double> kKneeTx = {-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001,
                                     -0.0031, -0.005227, -0.005435, -0.005574, -0.005435,
                                     -0.00525};
const std::vector<double> kKneeTy = {-0.4226, -0.4082, -0.399, -0.3976, -0.4,  -0.4082,
                                     -0.4172, -0.4294, -0.4343, -0.4358, -0.4264, -0.4205};

Joint kneeJoint(const std::string& name, const std::string& parent, const std::string& child,
                const std::string& coord) {
  Joint k;
  k.name = name;
  k.type = JointType::Custom;
  k.parent = parent;
  k.child = child;
  k.coordinates = {coordinate(coord, -0.3, -2.0, 0.1, true)};
  k.rotations = {axis(Vec3::UnitZ(), coord, ScalarFunction::linear(1, 0)),
                 axis(Vec3::UnitY(), "", ScalarFunction::constant(0)),
                 axis(Vec3::UnitX(), "", ScalarFunction::constant(0))};
  k.translations = {axis(Vec3::UnitX(), coord, ScalarFunction::simmSpline(kKneeX, kKneeTx)),
                    axis(Vec3::UnitY(), coord, ScalarFunction::simmSpline(kKneeX, kKneeTy)),
                    axis(Vec3::UnitZ(), "", ScalarFunction::constant(0))};
  return k;
}

}  // namespace

Model customLegModel() {
  Model m;
  m.name = "custom_leg";
  m.bodies = {makeBody("pelvis", 10), makeBody("thigh", 8), makeBody("shank", 3.5),
              makeBody("foot", 1.2)};
  Joint weld;
  weld.name = "pelvis_fix";
  weld.type = JointType::Weld;
  weld.parent = "ground";
  weld.child = "pelvis";
  weld.parent_frame.position_m = Vec3(0.0, 1.0, 0.0);
  weld.parent_frame.rotation_rad = Vec3(0.1, 0.2, -0.1);
  m.joints.push_back(weld);

  Joint hip;
  hip.name = "hip";
  hip.type = JointType::Custom;
  hip.parent = "pelvis";
  hip.child = "thigh";
  hip.parent_frame = {Vec3(-0.07, -0.07, 0.08), Vec3(0.05, -0.1, 0.02)};
  hip.coordinates = {coordinate("hip_flex", 0.2, -1.0, 2.0, false),
                     coordinate("hip_add", -0.1, -0.8, 0.5, false)};
  hip.rotations = {axis(Vec3::UnitZ(), "hip_flex", ScalarFunction::linear(1, 0)),
                   axis(Vec3(1, 0, 0), "hip_add", ScalarFunction::linear(-1, 0.05)),
                   // parallel to rotation 1 and at zero: replaced by resolveCustomJoint
                   axis(Vec3(0, 0, 2), "", ScalarFunction::constant(0))};
  // All along X: translations 2 and 3 are at zero and replaced.
  hip.translations = {axis(Vec3::UnitX(), "", ScalarFunction::constant(0.01)),
                      axis(Vec3::UnitX(), "", ScalarFunction::constant(0)),
                      axis(Vec3::UnitX(), "", ScalarFunction::constant(0))};
  m.joints.push_back(hip);

  Joint knee = kneeJoint("knee", "thigh", "shank", "knee_angle");
  knee.child_frame.position_m = Vec3(0, 0.02, 0);
  m.joints.push_back(knee);

  Joint ankle;
  ankle.name = "ankle";
  ankle.type = JointType::Custom;
  ankle.parent = "shank";
  ankle.child = "foot";
  ankle.parent_frame = {Vec3(0, -0.43, 0), Vec3(0, 0, 0.1)};
  ankle.child_frame = {Vec3(0.02, 0.03, 0), Vec3(0, 0.05, 0)};
  ankle.coordinates = {coordinate("ankle_angle", 0.1, -0.7, 0.5, false)};
  ankle.rotations = {
      axis(Vec3(-0.105, -0.174, 0.979), "ankle_angle", ScalarFunction::polynomial({0.3, 0.8, 0.1})),
      axis(Vec3::UnitX(), "ankle_angle",
           ScalarFunction::naturalCubicSpline({-1, -0.3, 0.2, 1}, {-0.2, 0.05, 0.1, 0.3})),
      axis(Vec3::UnitY(), "", ScalarFunction::constant(0.05))};
  ankle.translations = {axis(Vec3::UnitX(), "ankle_angle", ScalarFunction::linear(0.01, 0)),
                        axis(Vec3::UnitY(), "", ScalarFunction::constant(0)),
                        axis(Vec3::UnitZ(), "", ScalarFunction::constant(0.003))};
  m.joints.push_back(ankle);

  auto marker = [&](const std::string& name, const std::string& body, const Vec3& p) {
    Marker k;
    k.name = name;
    k.body = body;
    k.position_m = p;
    m.markers.push_back(k);
  };
  marker("THI1", "thigh", Vec3(0.05, -0.1, 0.04));
  marker("THI2", "thigh", Vec3(-0.03, -0.25, 0.06));
  marker("THI3", "thigh", Vec3(0.02, -0.35, -0.05));
  marker("SHK1", "shank", Vec3(0.04, -0.1, 0.03));
  marker("SHK2", "shank", Vec3(-0.02, -0.3, 0.05));
  marker("FOO1", "foot", Vec3(0.12, -0.02, 0.0));
  marker("FOO2", "foot", Vec3(-0.04, -0.03, 0.03));
  marker("FOO3", "foot", Vec3(0.05, -0.04, -0.04));

  auto wire = [&](const std::string& name, std::vector<AttachmentPoint> pts) {
    Wire w;
    w.name = name;
    w.points = std::move(pts);
    m.wires.push_back(w);
  };
  wire("glut", {{"pelvis", Vec3(-0.1, 0.0, 0.05)}, {"thigh", Vec3(-0.02, -0.1, 0.03)}});
  wire("quad", {{"pelvis", Vec3(0.03, -0.05, 0.08)},
                {"thigh", Vec3(0.04, -0.38, 0.0)},
                {"shank", Vec3(0.03, -0.06, 0.0)}});
  wire("gastroc", {{"thigh", Vec3(-0.02, -0.4, 0.02)}, {"foot", Vec3(-0.05, 0.0, 0.0)}});
  wire("tib_ant", {{"shank", Vec3(0.02, -0.15, 0.01)}, {"foot", Vec3(0.1, 0.01, 0.0)}});
  return m;
}

Model customPendulumModel() {
  Model m;
  m.name = "custom_pendulum";
  Body b;
  b.name = "shank";
  b.mass_kg = 3.2;
  b.com_B_m = Vec3(0, -0.4, 0);
  b.inertia_com_B_kgm2 = Vec3(0.06, 0.012, 0.05).asDiagonal();
  m.bodies.push_back(b);
  Joint k = kneeJoint("knee", "ground", "shank", "q");
  k.coordinates[0].clamped = false;
  m.joints.push_back(k);
  return m;
}

}  // namespace somato::test
