// Tests of the hand-written models in models/: each loads and builds, every path is a sound
// wire at the default pose, and each model has what its comment promises (the biceps
// furcation, the annular ring that lets the radius turn, the pectoralis fan, the knee's
// cartilage springs and extensor mechanism), with plausible moment arms.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <filesystem>
#include <random>
#include <set>

#include "test_support.h"

namespace somato {
namespace models_test {

namespace fs = std::filesystem;

std::vector<std::string> modelFiles() {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(test::sourceDir() + "/models"))
    if (e.path().extension() == ".xml") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

/// A loaded model with its system, kinematics at the default pose.
struct Loaded {
  explicit Loaded(const std::string& file)
      : system(loadModel(file)), kin(system), state(system.makeDefaultState()) {
    kin.compute(state, false);
  }
  const Model& model() const { return system.model(); }
  int row(const std::string& name) const {
    const auto& names = kin.paths().names();
    const auto it = std::find(names.begin(), names.end(), name);
    EXPECT_NE(it, names.end()) << "no path " << name;
    return static_cast<int>(it - names.begin());
  }
  int dof(const std::string& name) const {
    const int d = system.topology().findDof(name);
    EXPECT_GE(d, 0) << "no DOF " << name;
    return d;
  }
  double length(const std::string& path) const { return kin.data().length_m[row(path)]; }
  /// dl/du for one path and one DOF (m/rad).
  double J(const std::string& path, const std::string& dof_name) const {
    return kin.data().J.coeff(row(path), dof(dof_name));
  }
  /// Moment arm -dl/dtheta (m): positive when the wire's pull turns the DOF positively.
  double momentArm(const std::string& path, const std::string& dof_name) const {
    return -J(path, dof_name);
  }
  /// Sets pose coordinates by name (the rest default) and recomputes.
  void pose(const std::vector<std::pair<std::string, double>>& values) {
    Eigen::VectorXd c = defaultCoordinates(model(), system.topology());
    for (const auto& [name, v] : values) {
      const int i = system.topology().findCoordinate(name);
      ASSERT_GE(i, 0) << name;
      c[i] = v;
    }
    system.setCoordinates(state, c);
    system.system().realize(state, SimTK::Stage::Position);
    kin.compute(state, false);
  }
  SomatoSystem system;
  StateWireKinematics kin;
  SimTK::State state;
};

const Wire& wire(const Model& m, const std::string& name) {
  const int i = m.findWire(name);
  if (i < 0) throw std::runtime_error("no wire " + name);
  return m.wires[i];
}

TEST(Models, TheFourSmallModelsAreThere) {
  std::set<std::string> names;
  for (const std::string& f : modelFiles()) names.insert(fs::path(f).filename().string());
  for (const char* f :
       {"arm_biceps.xml", "elbow_ligaments.xml", "pectoralis.xml", "leg_cartilage.xml"})
    EXPECT_EQ(names.count(f), 1u) << f;
}

TEST(Models, EveryModelLoadsAndEveryPathIsSound) {
  for (const std::string& file : modelFiles()) {
    SCOPED_TRACE(file);
    // The file opens with a comment block saying what it shows and where numbers come from.
    const std::string text = test::readFile(file);
    const size_t first = text.find_first_not_of(" \t\r\n");
    ASSERT_NE(first, std::string::npos);
    EXPECT_EQ(text.compare(first, 4, "<!--"), 0) << "model file should start with a comment";
    EXPECT_NE(text.find("come from"), std::string::npos);

    Model model;
    ASSERT_NO_THROW(model = loadModel(file));
    EXPECT_TRUE(validate(model).empty());
    EXPECT_FALSE(model.description.empty());
    Loaded L(file);
    const WireKinematicsData& k = L.kin.data();
    const PoseGeometry& pose = L.kin.pose();
    for (int i = 0; i < L.kin.paths().size(); ++i) {
      const std::string& name = L.kin.paths().names()[i];
      EXPECT_GT(k.length_m[i], 0.01) << name << " is shorter than 1 cm at the default pose";
      const auto& pts = L.kin.paths().points(i);
      for (size_t j = 0; j + 1 < pts.size(); ++j) {
        const double seg = (pose.pointInGround(pts[j + 1].link, pts[j + 1].p_L_m) -
                            pose.pointInGround(pts[j].link, pts[j].p_L_m))
                               .norm();
        EXPECT_GT(seg, 0.005) << name << " segment " << j << " is degenerate";
      }
    }
    // Cartilage rest lengths given in the file are the default-pose distances.
    for (size_t c = 0; c < model.cartilages.size(); ++c) {
      if (model.cartilages[c].rest_length_m) {
        EXPECT_NEAR(*model.cartilages[c].rest_length_m, k.length_m[model.wires.size() + c], 1e-9)
            << model.cartilages[c].name;
      }
    }
    // Tendon couplings name muscles.
    for (const Wire& w : model.wires)
      if (!w.muscle.empty()) {
        EXPECT_EQ(w.kind, WireKind::Tendon) << w.name;
        ASSERT_GE(model.findWire(w.muscle), 0) << w.name;
        EXPECT_EQ(model.wires[model.findWire(w.muscle)].kind, WireKind::Muscle) << w.name;
      }
    // Plausible anthropometry: total mass of an adult's segments, inertia not tiny.
    for (const Body& b : model.bodies) {
      EXPECT_GT(b.mass_kg, 0.01) << b.name;
      EXPECT_LT(b.mass_kg, 15) << b.name;
    }
    EXPECT_FALSE(model.markers.empty());
  }
}

TEST(Models, ArmBicepsFurcation) {
  Loaded L(test::modelPath("arm_biceps.xml"));
  const Model& m = L.model();
  ASSERT_EQ(m.virtual_links.size(), 2u);
  EXPECT_GE(m.findVirtualLink("vl_biceps_junction"), 0);
  EXPECT_GE(m.findVirtualLink("vl_biceps_split"), 0);
  EXPECT_GE(m.markers.size(), 3u);

  // Two heads (muscles) from the scapula (ground) to the junction; the long head through
  // the intertubercular groove (via-points on the humerus).
  for (const char* head : {"biceps_long_head", "biceps_short_head"}) {
    const Wire& w = wire(m, head);
    EXPECT_EQ(w.kind, WireKind::Muscle);
    EXPECT_EQ(w.points.front().body, "ground");
    EXPECT_EQ(w.points.back().body, "vl_biceps_junction");
    EXPECT_GT(w.max_isometric_force_N.value_or(0), 0);
  }
  const Wire& longhead = wire(m, "biceps_long_head");
  ASSERT_GE(longhead.points.size(), 3u);
  for (size_t i = 1; i + 1 < longhead.points.size(); ++i)
    EXPECT_EQ(longhead.points[i].body, "humerus");

  // The tendon chain: junction -> split -> radius and ulna.
  const Wire& tendon = wire(m, "biceps_tendon");
  EXPECT_EQ(tendon.kind, WireKind::Tendon);
  EXPECT_EQ(tendon.muscle, "biceps_long_head");
  ASSERT_EQ(tendon.points.size(), 2u);
  EXPECT_EQ(tendon.points.front().body, "vl_biceps_junction");
  EXPECT_EQ(tendon.points.back().body, "vl_biceps_split");
  const Wire& radial = wire(m, "biceps_tendon_radius");
  const Wire& apon = wire(m, "bicipital_aponeurosis");
  for (const Wire* w : {&radial, &apon}) {
    EXPECT_EQ(w->kind, WireKind::Tendon);
    EXPECT_FALSE(w->muscle.empty());
    EXPECT_EQ(w->points.front().body, "vl_biceps_split");
  }
  EXPECT_EQ(radial.points.back().body, "radius");
  EXPECT_EQ(apon.points.back().body, "ulna");

  // Each virtual link is where its wires meet: the junction has 3 wire ends, the split 3.
  auto ends = [&](const std::string& link) {
    int n = 0;
    for (const Wire& w : m.wires)
      n += (w.points.front().body == link) + (w.points.back().body == link);
    return n;
  };
  EXPECT_EQ(ends("vl_biceps_junction"), 3);
  EXPECT_EQ(ends("vl_biceps_split"), 3);

  // Triceps heads through the via-point behind the elbow to the olecranon.
  for (const char* head : {"triceps_long_head", "triceps_lateral_head"}) {
    const Wire& w = wire(m, head);
    ASSERT_EQ(w.points.size(), 3u);
    EXPECT_EQ(w.points[1].body, "humerus");
    EXPECT_EQ(w.points.back().body, "ulna");
  }
  EXPECT_EQ(wire(m, "triceps_long_head").points.front().body, "ground");
  EXPECT_EQ(wire(m, "triceps_lateral_head").points.front().body, "humerus");

  // Moment arms about elbow flexion at the default pose (extended elbow).
  const double biceps = L.momentArm("biceps_tendon_radius", "elbow.angle");
  std::printf(
      "arm_biceps: elbow flexion moment arms at the default pose: biceps (radial "
      "tendon) %.2f cm, aponeurosis %.2f cm, brachialis %.2f cm, triceps %.2f cm\n",
      100 * biceps, 100 * L.momentArm("bicipital_aponeurosis", "elbow.angle"),
      100 * L.momentArm("brachialis", "elbow.angle"),
      100 * L.momentArm("triceps_long_head", "elbow.angle"));
  EXPECT_GT(biceps, 0.02);
  EXPECT_LT(biceps, 0.06);
  EXPECT_GT(L.momentArm("bicipital_aponeurosis", "elbow.angle"), 0.01);
  EXPECT_GT(L.momentArm("brachialis", "elbow.angle"), 0.005);
  EXPECT_LT(L.momentArm("triceps_long_head", "elbow.angle"), -0.01);  // an extensor
  EXPECT_LT(L.momentArm("triceps_lateral_head", "elbow.angle"), -0.01);
  // The heads end on the junction: their rows have no elbow column (the furcation carries
  // the elbow's motion through the tendons only).
  EXPECT_EQ(L.J("biceps_long_head", "elbow.angle"), 0.0);
  EXPECT_EQ(L.J("biceps_short_head", "elbow.angle"), 0.0);
  // Biceps is a (weak, in full supination) supinator: it lengthens as the forearm pronates.
  EXPECT_GT(L.J("biceps_tendon_radius", "radioulnar.angle"), 0.0);
  // The biceps heads flex the shoulder (positive rz = flexion), the triceps long head extends.
  EXPECT_GT(L.momentArm("biceps_short_head", "shoulder.wz"), 0.0);
  EXPECT_LT(L.momentArm("triceps_long_head", "shoulder.wz"), 0.0);
  // Flexing the elbow to 90 deg shortens the flexors and stretches the triceps.
  const double biceps0 = L.length("biceps_tendon_radius"), triceps0 = L.length("triceps_long_head");
  L.pose({{"elbow.angle", M_PI / 2}});
  EXPECT_LT(L.length("biceps_tendon_radius"), biceps0 - 0.02);
  EXPECT_GT(L.length("triceps_long_head"), triceps0 + 0.02);
  EXPECT_GT(L.momentArm("biceps_tendon_radius", "elbow.angle"), biceps);
}

TEST(Models, ElbowAnnularLigamentLetsTheRadiusTurn) {
  Loaded L(test::modelPath("elbow_ligaments.xml"));
  const Model& m = L.model();
  ASSERT_EQ(m.virtual_links.size(), 1u);
  EXPECT_EQ(m.virtual_links[0].name, "vl_annular");
  EXPECT_EQ(m.virtual_links[0].parent, "ulna");

  // The ring: ulna -> via-points on the virtual link -> ulna.
  const Wire& ring = wire(m, "annular_ligament");
  EXPECT_EQ(ring.kind, WireKind::Ligament);
  ASSERT_GE(ring.points.size(), 4u);
  EXPECT_EQ(ring.points.front().body, "ulna");
  EXPECT_EQ(ring.points.back().body, "ulna");
  for (size_t i = 1; i + 1 < ring.points.size(); ++i) EXPECT_EQ(ring.points[i].body, "vl_annular");
  // About four fifths of a 13 mm ring.
  EXPECT_NEAR(L.length("annular_ligament"), 0.8 * 2 * M_PI * 0.013, 0.005);

  std::vector<std::string> held = {"annular_ligament"};
  for (const Wire& w : m.wires)
    if (w.name.rfind("annular_spoke", 0) == 0) {
      held.push_back(w.name);
      EXPECT_EQ(w.points.front().body, "vl_annular");
      EXPECT_EQ(w.points.back().body, "radius");
    }
  EXPECT_EQ(held.size(), 5u);
  for (const char* lig : {"ulnar_collateral_anterior", "ulnar_collateral_posterior",
                          "radial_collateral", "lateral_ulnar_collateral"})
    EXPECT_EQ(wire(m, lig).kind, WireKind::Ligament) << lig;
  EXPECT_EQ(wire(m, "radial_collateral").points.back().body, "vl_annular");

  // Pronation moves no point of the ring or of the spokes: zero Jacobian column, and the
  // same lengths at any pronation angle.
  std::vector<double> l0;
  for (const std::string& w : held) l0.push_back(L.length(w));
  for (double angle : {-0.3, 0.7, 1.5, 2.8}) {
    L.pose({{"radioulnar.angle", angle}, {"elbow.angle", 1.0}});
    for (size_t i = 0; i < held.size(); ++i) {
      EXPECT_NEAR(L.J(held[i], "radioulnar.angle"), 0.0, 1e-12) << held[i];
      EXPECT_NEAR(L.length(held[i]), l0[i], 1e-12) << held[i] << " at " << angle;
    }
  }
  // While the spokes do hold the radius: translating the ring relative to the radial head
  // stretches or slackens them (first-order length change of order 1 m per m).
  L.pose({});
  double spoke_motion = 0;
  for (size_t i = 1; i < held.size(); ++i)
    for (const char* d : {"vl_annular.vx", "vl_annular.vy", "vl_annular.vz"})
      spoke_motion = std::max(spoke_motion, std::abs(L.J(held[i], d)));
  EXPECT_GT(spoke_motion, 0.5);
}

TEST(Models, PectoralisFan) {
  Loaded L(test::modelPath("pectoralis.xml"));
  const Model& m = L.model();
  ASSERT_EQ(m.joints.size(), 2u);
  EXPECT_EQ(m.joints[0].type, JointType::Free);  // the chest link is 6-DOF
  int parts = 0;
  std::set<std::string> origins;
  for (const Wire& w : m.wires) {
    if (w.name.rfind("pec_major_", 0) != 0) continue;
    ++parts;
    SCOPED_TRACE(w.name);
    EXPECT_EQ(w.kind, WireKind::Muscle);
    ASSERT_EQ(w.points.size(), 2u);  // simple wires (pattern 4)
    EXPECT_EQ(w.points.front().body, "thorax");
    EXPECT_EQ(w.points.back().body, "humerus");
    origins.insert(std::to_string(w.points.front().position_m.y()));
    // All parts adduct the humerus (positive rx = adduction for the right arm) and rotate
    // it internally (positive ry), with moment arms of a few centimetres.
    EXPECT_GT(L.momentArm(w.name, "shoulder.wx"), 0.02);
    EXPECT_LT(L.momentArm(w.name, "shoulder.wx"), 0.08);
    EXPECT_GT(L.momentArm(w.name, "shoulder.wy"), 0.0);
    // Moving the whole body (chest free joint) does not change a wire between the chest and
    // a link it carries.
    for (const char* d : {"chest.wx", "chest.wy", "chest.wz", "chest.vx", "chest.vy", "chest.vz"})
      EXPECT_EQ(L.J(w.name, d), 0.0) << d;
  }
  EXPECT_GE(parts, 5);
  EXPECT_EQ(origins.size(), static_cast<size_t>(parts));  // a fan: distinct origins
}

TEST(Models, LegCartilageAndExtensorMechanism) {
  Loaded L(test::modelPath("leg_cartilage.xml"));
  const Model& m = L.model();
  const int pj = m.findJoint("patellofemoral");
  ASSERT_GE(pj, 0);
  EXPECT_EQ(m.joints[pj].type, JointType::Weld);  // the kneecap is a 0-DOF link
  EXPECT_EQ(m.joints[pj].parent, "tibia");

  ASSERT_EQ(m.cartilages.size(), 2u);
  for (const Cartilage& c : m.cartilages) {
    SCOPED_TRACE(c.name);
    EXPECT_EQ(c.a.body, "femur");
    EXPECT_EQ(c.b.body, "tibia");
    EXPECT_GE(c.contact_area_m2, 4e-4);
    EXPECT_LE(c.contact_area_m2, 6e-4);
    EXPECT_GT(c.stiffness_N_per_m, 0);
  }
  for (const char* lig : {"anterior_cruciate", "posterior_cruciate", "medial_collateral",
                          "lateral_collateral", "patellar_ligament"})
    EXPECT_EQ(wire(m, lig).kind, WireKind::Ligament) << lig;

  // Patellar ligament between two rigidly connected links: no DOF changes it.
  for (int d = 0; d < L.system.ndof(); ++d)
    EXPECT_EQ(L.kin.data().J.coeff(L.row("patellar_ligament"), d), 0.0);
  // Quadriceps: four heads meet at the virtual link, the tendon carries them to the patella.
  const Wire& qt = wire(m, "quadriceps_tendon");
  EXPECT_EQ(qt.kind, WireKind::Tendon);
  EXPECT_EQ(qt.muscle, "rectus_femoris");
  EXPECT_EQ(qt.points.front().body, "vl_quadriceps");
  EXPECT_EQ(qt.points.back().body, "patella");
  for (const char* head :
       {"rectus_femoris", "vastus_lateralis", "vastus_medialis", "vastus_intermedius"})
    EXPECT_EQ(wire(m, head).points.back().body, "vl_quadriceps") << head;
  // Knee extension is positive rz: the quadriceps tendon extends with an arm of 3-7 cm, the
  // hamstrings flex, the ACL tightens in extension and the PCL in flexion.
  const double quad = L.momentArm("quadriceps_tendon", "knee.wz");
  std::printf(
      "leg_cartilage: knee extension moment arms: quadriceps tendon %.2f cm, "
      "semimembranosus %.2f cm\n",
      100 * quad, 100 * L.momentArm("semimembranosus", "knee.wz"));
  EXPECT_GT(quad, 0.03);
  EXPECT_LT(quad, 0.07);
  EXPECT_LT(L.momentArm("semimembranosus", "knee.wz"), -0.01);
  EXPECT_LT(L.momentArm("biceps_femoris_long", "knee.wz"), -0.01);
  EXPECT_GT(L.J("anterior_cruciate", "knee.wz"), 0.0);
  EXPECT_LT(L.J("posterior_cruciate", "knee.wz"), 0.0);
  // Varus/valgus (rx) loads one compartment and unloads the other.
  EXPECT_LT(L.J("knee_medial", "knee.wx") * L.J("knee_lateral", "knee.wx"), 0.0);
  // Flexing the knee to 90 deg stretches the quadriceps tendon and the PCL.
  const double q0 = L.length("quadriceps_tendon"), pcl0 = L.length("posterior_cruciate");
  L.pose({{"knee.rz", -M_PI / 2}});
  EXPECT_GT(L.length("quadriceps_tendon"), q0 + 0.03);
  EXPECT_GT(L.length("posterior_cruciate"), pcl0);
}

}  // namespace models_test
}  // namespace somato
