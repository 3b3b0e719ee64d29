// Tests of models/human53.xml, the reference human: it is exactly what the generator writes
// from models/human53/, it has the paper's Table 1 dimensions, the de Leva (1996) masses, an
// exact mirror-image left side, sound wires over the joint ranges, and plausible actions:
// the sign of >= 80 textbook muscle actions and a dozen published moment-arm magnitudes.
#include <somato/core/model/failure_load.h>
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/mirror.h>
#include <somato/core/model/model_tables.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/kinematics/moment_arms.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include "test_support.h"

#include <tinyxml2.h>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cctype>
#include <cmath>
#include <cstring>
#include <functional>
#include <sstream>

#include <array>
#include <chrono>
#include <map>
#include <set>

namespace somato {
namespace human53_test {

const std::string& xmlPath() {
  static const std::string p = test::modelPath("human53.xml");
  return p;
}
const Model& human() {
  static const Model m = loadModel(xmlPath());
  return m;
}

/// System, kinematics and a state of human53, at the neutral pose unless posed.
struct Human {
  Human() : system(human()), kin(system), state(system.makeDefaultState()) {
    kin.compute(state, false);
  }
  int row(const std::string& name) const {
    const auto& n = kin.paths().names();
    const auto it = std::find(n.begin(), n.end(), name);
    if (it == n.end()) throw std::runtime_error("no path " + name);
    return static_cast<int>(it - n.begin());
  }
  int dof(const std::string& name) const {
    const int d = system.topology().findDof(name);
    if (d < 0) throw std::runtime_error("no DOF " + name);
    return d;
  }
  /// Moment arm -dl/dtheta (m/rad).
  double momentArm(const std::string& path, const std::string& d) const {
    return -kin.data().J.coeff(row(path), dof(d));
  }
  void pose(const Eigen::VectorXd& c) {
    system.setCoordinates(state, c);
    system.system().realize(state, SimTK::Stage::Position);
    kin.compute(state, false);
  }
  SomatoSystem system;
  StateWireKinematics kin;
  SimTK::State state;
};

Human& neutral() {
  static Human h;
  return h;
}

TEST(Human53, CommittedXmlIsExactlyWhatTheGeneratorWrites) {
  const std::string generated = generateModelXml(test::sourceDir() + "/models/human53");
  const std::string committed = test::readFile(xmlPath());
  EXPECT_EQ(generated.size(), committed.size());
  EXPECT_TRUE(generated == committed)
      << "models/human53.xml is stale: run somato model generate --tables models/human53 "
         "--out models/human53.xml";
}

TEST(Human53, HasTheDimensionsOfTable1) {
  const Model& m = human();
  const Topology t = buildTopology(m);
  std::set<std::string> bones;
  size_t bone_entries = 0;
  for (const Body& b : m.bodies) {
    bones.insert(b.bones.begin(), b.bones.end());
    bone_entries += b.bones.size();
  }
  EXPECT_EQ(bones.size(), 200u);
  EXPECT_EQ(bone_entries, 200u);
  EXPECT_EQ(m.bodies.size(), 53u);
  std::map<int, int> links_by_dof;
  int skeletal = 0;
  for (const Link& L : t.links)
    if (!L.is_virtual) {
      links_by_dof[L.dof_count]++;
      skeletal += L.dof_count;
    }
  EXPECT_EQ(links_by_dof[6], 2);
  EXPECT_EQ(links_by_dof[3], 47);
  EXPECT_EQ(links_by_dof[1], 2);
  EXPECT_EQ(links_by_dof[0], 2);
  EXPECT_EQ(skeletal, 155);
  EXPECT_EQ(m.virtual_links.size(), 28u);
  EXPECT_EQ(t.ndof, 323);
  int kinds[3] = {0, 0, 0};
  for (const Wire& w : m.wires) kinds[static_cast<int>(w.kind)]++;
  EXPECT_EQ(kinds[0], 412);
  EXPECT_EQ(kinds[1], 56);
  EXPECT_EQ(kinds[2], 137);
  EXPECT_EQ(m.cartilages.size(), 76u);
  EXPECT_EQ(m.wires.size() + m.cartilages.size(), 681u);
  // The 6-DOF links are the pelvis and the chest, the 1-DOF the toes, the 0-DOF the kneecaps;
  // head and hands are one link each.
  EXPECT_EQ(m.joints[m.findJoint("pelvis")].type, JointType::Free);
  EXPECT_EQ(m.joints[m.findJoint("thorax")].type, JointType::Free);
  EXPECT_EQ(m.joints[m.findJoint("thorax")].child, "chest");
  for (const Joint& j : m.joints) {
    if (j.child.rfind("toes_", 0) == 0) {
      EXPECT_EQ(j.type, JointType::Pin) << j.name;
    }
    if (j.child.rfind("kneecap_", 0) == 0) {
      EXPECT_EQ(j.type, JointType::Weld) << j.name;
    }
  }
  EXPECT_EQ(m.bodies[m.findBody("head")].bones.size(), 23u);    // 22 skull bones + hyoid
  EXPECT_EQ(m.bodies[m.findBody("hand_r")].bones.size(), 27u);  // carpals, metacarpals, phalanges
  // Muscles by anatomical names; every body has a region.
  EXPECT_GE(m.findWire("m_teres_minor_l"), 0);
  EXPECT_GE(m.findWire("m_biceps_brachii_caput_longum_r"), 0);
  for (const Body& b : m.bodies) EXPECT_FALSE(b.region.empty()) << b.name;
  for (const Body& b : m.bodies) EXPECT_FALSE(b.geometry.empty()) << b.name;
}

// Failure loads (docs/human53.md, "Failure loads"): the cited element values, the kind defaults,
// and a finite positive value for every path.
TEST(Human53, FailureLoadsAreTheCitedValues) {
  const Model& m = human();
  auto of = [&](const std::string& name) {
    const int w = m.findWire(name);
    if (w >= 0) return failureLoadN(m, w);
    const int c = m.findCartilage(name);
    EXPECT_GE(c, 0) << name;
    return failureLoadN(m, static_cast<int>(m.wires.size()) + c);
  };
  for (const char* side : {"_r", "_l"}) {
    const std::string s = side;
    EXPECT_EQ(of("lig_cruciatum_anterius" + s), 2160);  // Woo et al. 1991
    EXPECT_EQ(of("lig_cruciatum_posterius" + s), 1620);  // Race & Amis 1994
    EXPECT_EQ(of("lig_collaterale_fibulare" + s), 750);  // Sugita & Amis 2001
    EXPECT_EQ(of("lig_talofibulare_anterius" + s), 139);  // Attarian et al. 1985
    EXPECT_EQ(of("lig_calcaneofibulare" + s), 346);
    EXPECT_EQ(of("lig_deltoideum" + s), 714);
    EXPECT_EQ(of("t_calcaneus" + s), 4617);  // Wren et al. 2001
    EXPECT_EQ(of("c_meniscus_medialis" + s), 12500);  // 25 MPa x area
    EXPECT_EQ(of("c_articulatio_capitis_costae_7" + s), 2500);
    EXPECT_EQ(of("lig_collaterale_tibiale" + s), 1000);  // the ligament kind default
  }
  EXPECT_EQ(of("c_discus_L4_L5"), 5600);  // Brinckmann et al. 1989
  EXPECT_DOUBLE_EQ(of("c_discus_C4_C5"), kFailureCartilageStressPa * 3e-4);  // built-in
  const int soleus = m.findWire("m_soleus_1_r");
  EXPECT_DOUBLE_EQ(of("m_soleus_1_r"), kFailureMuscleRatio * *m.wires[soleus].max_isometric_force_N);
  // The quadriceps tendon carries rectus femoris and the vasti (they meet at vl_quadriceps).
  double quadriceps_N = 0;
  for (const Wire& w : m.wires)
    if (w.kind == WireKind::Muscle && w.points.back().body == "vl_quadriceps_r")
      quadriceps_N += *w.max_isometric_force_N;
  EXPECT_GT(quadriceps_N, 4000);
  EXPECT_DOUBLE_EQ(of("t_quadriceps_r"), kFailureTendonRatio * quadriceps_N);
  const int paths = static_cast<int>(m.wires.size() + m.cartilages.size());
  for (int i = 0; i < paths; ++i) {
    const double f = failureLoadN(m, i);
    EXPECT_TRUE(std::isfinite(f) && f > 0) << i << ": " << f;
  }
}

TEST(Human53, LoadsAndBuildsQuickly) {
  const auto t0 = std::chrono::steady_clock::now();
  const Model m = loadModel(xmlPath());
  SomatoSystem sys(m);
  const SimTK::State s = sys.makeDefaultState();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("human53: load + build + default state %.3f s\n", seconds);
  EXPECT_EQ(sys.ndof(), 323);
  EXPECT_TRUE(validate(m).empty());
}

// de Leva (1996) Table 4, males, percent of body mass; the reference subject weighs 73.0 kg.
TEST(Human53, SegmentMassesAreDeLevas) {
  const Model& m = human();
  const double M = 73.0;
  std::map<std::string, double> mass;
  double total = 0;
  for (const Body& b : m.bodies) {
    total += b.mass_kg;
    std::string seg;
    const std::string& n = b.name;
    auto starts = [&](const char* p) { return n.rfind(p, 0) == 0; };
    if (n == "head" || (n.size() == 2 && n[0] == 'C'))
      seg = "head+neck";
    else if (starts("humerus"))
      seg = "upper_arm" + n.substr(n.size() - 2);
    else if (starts("ulna") || starts("radius"))
      seg = "forearm" + n.substr(n.size() - 2);
    else if (starts("hand"))
      seg = "hand" + n.substr(n.size() - 2);
    else if (starts("femur") || starts("kneecap"))
      seg = "thigh" + n.substr(n.size() - 2);
    else if (starts("tibia") || starts("fibula"))
      seg = "shank" + n.substr(n.size() - 2);
    else if (starts("foot") || starts("toes"))
      seg = "foot" + n.substr(n.size() - 2);
    else
      seg = "trunk";  // pelvis, sacrum, coccyx, T and L vertebrae, chest, clavicles, scapulae
    mass[seg] += b.mass_kg;
  }
  EXPECT_NEAR(total, M, 0.01 * M);
  const std::map<std::string, double> percent = {
      {"head+neck", 6.94}, {"trunk", 43.46}, {"upper_arm", 2.71}, {"forearm", 1.62},
      {"hand", 0.61},      {"thigh", 14.16}, {"shank", 4.33},     {"foot", 1.37}};
  for (const auto& [seg, p] : percent) {
    if (seg == "head+neck" || seg == "trunk") {
      EXPECT_NEAR(mass[seg], p / 100 * M, 0.01 * p / 100 * M) << seg;
      continue;
    }
    for (const char* side : {"_r", "_l"})
      EXPECT_NEAR(mass[seg + side], p / 100 * M, 0.01 * p / 100 * M) << seg << side;
  }
  EXPECT_EQ(mass.size(), 2u + 6u * 2u);
}

TEST(Human53, LeftSideIsTheExactMirrorOfTheRight) {
  const Model& m = human();
  // Regenerating the left side from the right changes nothing, bit for bit.
  EXPECT_EQ(writeModel(mirrorSide(m)), writeModel(m));
  // Every right element has its left twin, and nothing is one-sided except midline ones.
  int pairs = 0;
  for (const Wire& w : m.wires) {
    if (!hasSuffix(w.name, "_r")) continue;
    const int l = m.findWire(mirrorName(w.name, {}));
    ASSERT_GE(l, 0) << w.name;
    const Wire& v = m.wires[l];
    ASSERT_EQ(v.points.size(), w.points.size());
    for (size_t k = 0; k < w.points.size(); ++k) {
      EXPECT_EQ(v.points[k].body, mirrorName(w.points[k].body, {}));
      EXPECT_EQ(v.points[k].position_m, mirrorPoint(w.points[k].position_m));
    }
    EXPECT_EQ(v.slack_length_m, w.slack_length_m);
    EXPECT_EQ(v.max_isometric_force_N, w.max_isometric_force_N);
    ++pairs;
  }
  int left = 0;
  for (const Wire& w : m.wires) left += hasSuffix(w.name, "_l");
  EXPECT_EQ(pairs, left);
  for (const Body& b : m.bodies)
    if (hasSuffix(b.name, "_l")) {
      const Body& r = m.bodies[m.findBody(mirrorName(b.name, {}))];
      EXPECT_EQ(b.mass_kg, r.mass_kg);
      EXPECT_EQ(b.com_B_m, mirrorPoint(r.com_B_m));
    }
  // At the neutral pose (symmetric) the twins have equal lengths through Simbody.
  Human& h = neutral();
  for (const Wire& w : m.wires)
    if (hasSuffix(w.name, "_r")) {
      EXPECT_NEAR(h.kin.data().length_m[h.row(w.name)],
                  h.kin.data().length_m[h.row(mirrorName(w.name, {}))], 1e-12)
          << w.name;
    }
  // The Plug-in-Gait markers, both sides.
  for (const char* k :
       {"LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK", "LSHO",
        "LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN", "LASI", "RASI", "LPSI", "RPSI",
        "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE", "RSHO", "RUPA", "RELB", "RFRM",
        "RWRA", "RWRB", "RFIN", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"})
    EXPECT_GE(m.findMarker(k), 0) << k;
  // The other landmarks (docs/human53.md, "Markers").
  for (const char* k : {"SACR", "STRM", "HTOP", "RTMP", "LTMP", "RKNM", "LKNM", "RANM", "LANM",
                        "RMT1", "LMT1", "RMT5", "LMT5", "RMFS", "LMFS", "RMFL", "LMFL", "RTTP",
                        "LTTP"})
    EXPECT_GE(m.findMarker(k), 0) << k;
  EXPECT_EQ(m.markers.size(), 58u);
  EXPECT_LT(m.markers[m.findMarker("LASI")].position_m.z(), 0);  // left is -Z
}

TEST(Human53, AnatomicalJointLimitsAreMirroredAndHoldTheNeutralPose) {
  // docs/human53.md, "Anatomical joint limits": knees and glenohumeral joints, both sides.
  const Model& m = human();
  const double deg = M_PI / 180;
  for (const char* j : {"knee_r", "knee_l", "glenohumeral_r", "glenohumeral_l"}) {
    const int li = m.findJointLimit(j);
    ASSERT_GE(li, 0) << j;
    const JointLimit& l = m.joint_limits[li];
    EXPECT_FALSE(l.source.empty()) << j;
    // The neutral pose (anatomical position) is inside, with room on both sides of flexion.
    EXPECT_EQ(jointLimitExcess(l, jointAngles(l, Mat3::Identity())).norm(), 0) << j;
    EXPECT_GT(jointLimitExcess(l, JointAngles(-150 * deg, 0, 0)).norm(), 0) << j;
  }
  EXPECT_EQ(m.joint_limits.size(), 4u);
  // The left limits are the mirror images of the right ones, exactly.
  for (const char* j : {"knee_r", "glenohumeral_r"}) {
    const JointLimit want =
        mirrorJointLimit(m.joint_limits[m.findJointLimit(j)], mirrorName(j, {}));
    const JointLimit& got = m.joint_limits[m.findJointLimit(mirrorName(j, {}))];
    ASSERT_EQ(got.ranges.size(), want.ranges.size());
    for (size_t k = 0; k < want.ranges.size(); ++k) {
      EXPECT_EQ(got.ranges[k].min_rad, want.ranges[k].min_rad) << j;
      EXPECT_EQ(got.ranges[k].max_rad, want.ranges[k].max_rad) << j;
    }
    ASSERT_EQ(got.couplings.size(), want.couplings.size());
    for (size_t k = 0; k < want.couplings.size(); ++k) {
      EXPECT_EQ(got.couplings[k].by_rad, want.couplings[k].by_rad);
      EXPECT_EQ(got.couplings[k].min_rad, want.couplings[k].min_rad);
      EXPECT_EQ(got.couplings[k].max_rad, want.couplings[k].max_rad);
    }
  }
  // Knee: axial rotation grows with flexion (literature values at 5 and 30-90 deg of flexion).
  const JointLimit& knee = m.joint_limits[m.findJointLimit("knee_r")];
  JointAngles lo, hi;
  jointAngleRanges(knee, JointAngles(-5 * deg, 0, 0), &lo, &hi);
  EXPECT_NEAR(lo[2], -23 * deg, 1e-12);
  EXPECT_NEAR(hi[2], 10 * deg, 1e-12);
  jointAngleRanges(knee, JointAngles(-60 * deg, 0, 0), &lo, &hi);
  EXPECT_NEAR(lo[2], -45 * deg, 1e-12);
  EXPECT_NEAR(hi[2], 25 * deg, 1e-12);
  // A 30 deg external rotation of the tibia: outside when straight, inside at 60 deg of flexion.
  EXPECT_GT(jointLimitExcess(knee, JointAngles(0, 0, -30 * deg))[2], 6.9 * deg);
  EXPECT_EQ(jointLimitExcess(knee, JointAngles(-60 * deg, 0, -30 * deg)).norm(), 0);
}

TEST(Human53, EveryPathIsSoundAtTheNeutralPose) {
  Human& h = neutral();
  const PoseGeometry& pose = h.kin.pose();
  for (int i = 0; i < h.kin.paths().size(); ++i) {
    const auto& pts = h.kin.paths().points(i);
    EXPECT_GT(h.kin.data().length_m[i], 0.01) << h.kin.paths().names()[i];
    for (size_t j = 0; j + 1 < pts.size(); ++j)
      EXPECT_GT((pose.pointInGround(pts[j + 1].link, pts[j + 1].p_L_m) -
                 pose.pointInGround(pts[j].link, pts[j].p_L_m))
                    .norm(),
                0.005)
          << h.kin.paths().names()[i] << " segment " << j;
  }
  // Slack lengths are the neutral lengths (ligaments 3 % longer, or as the row's slack_ratio=
  // says: 1.0 for those taut in the anatomical position, 2.6 for a redundant pouch).
  const Model& m = human();
  for (size_t w = 0; w < m.wires.size(); ++w) {
    const double l = h.kin.data().length_m[w], slack = *m.wires[w].slack_length_m;
    if (m.wires[w].kind == WireKind::Ligament) {
      // The inferior glenohumeral ligament's axillary pouch is redundant at the side: 2.6.
      const bool pouch = m.wires[w].name.rfind("lig_glenohumerale_inferius", 0) == 0;
      EXPECT_TRUE(std::abs(slack - 1.03 * l) < 1e-12 || std::abs(slack - l) < 1e-12 ||
                  (pouch && std::abs(slack - 2.6 * l) < 1e-12))
          << m.wires[w].name;
    } else {
      EXPECT_NEAR(slack, l, 1e-12) << m.wires[w].name;
    }
    if (m.wires[w].kind == WireKind::Muscle) {
      EXPECT_GT(m.wires[w].max_isometric_force_N.value_or(0), 0);
    }
  }
  // The neutral pose is the anatomical position: all body frames aligned with the world.
  for (const Link& L : h.system.topology().links)
    EXPECT_LT((h.kin.pose().R_GL[&L - &h.system.topology().links[0]] - Mat3::Identity()).norm(),
              1e-12);
}

TEST(Human53, MuscleLengthsStayWithin50To150PercentOverEachJointRange) {
  Human h;
  const Model& m = human();
  const Topology& t = h.system.topology();
  const Eigen::VectorXd c0 = defaultCoordinates(m, t);
  const Eigen::VectorXd l0 = h.kin.data().length_m;
  int samples = 0;
  double lo = 1e9, hi = 0;
  std::string lo_what, hi_what;
  for (const Joint& j : m.joints)
    for (const CoordinateRange& r : j.ranges) {
      const int c = t.findCoordinate(j.name + "." + r.coordinate);
      ASSERT_GE(c, 0);
      for (double s : {0.0, 0.5, 1.0}) {
        Eigen::VectorXd q = c0;
        q[c] = r.min + s * (r.max - r.min);
        h.pose(q);
        ++samples;
        for (size_t w = 0; w < m.wires.size(); ++w) {
          if (m.wires[w].kind != WireKind::Muscle) continue;
          const double ratio = h.kin.data().length_m[w] / l0[w];
          if (ratio < lo) {
            lo = ratio;
            lo_what = m.wires[w].name + " at " + t.coordinate_names[c];
          }
          if (ratio > hi) {
            hi = ratio;
            hi_what = m.wires[w].name + " at " + t.coordinate_names[c];
          }
          EXPECT_GT(ratio, 0.5) << m.wires[w].name << " at " << t.coordinate_names[c] << " = "
                                << q[c];
          EXPECT_LT(ratio, 1.5) << m.wires[w].name << " at " << t.coordinate_names[c] << " = "
                                << q[c];
        }
      }
    }
  std::printf("human53: %d range samples; muscle length / neutral in [%.3f (%s), %.3f (%s)]\n",
              samples, lo, lo_what.c_str(), hi, hi_what.c_str());
  EXPECT_GT(samples, 100);
}

// ---------------------------------------------------------------------------------------
// Ligaments and tendons that pull: every ligament and tendon is stretched beyond its slack
// length somewhere in the ranges of the joints it spans (bodies.tsv), virtual links held at
// their default pose relative to their parent. Poses: for every joint with ranges, the 3^k
// grid {min, 0, max} of its k coordinates (the rest neutral); and the 3^3 "whole body" poses
// with every ball joint at the same grid corner (e.g. the whole spine flexed at once).

// The medial patellofemoral ligament is taut near extension and slackens as the knee flexes
// (Amis et al. 2003 Knee 10:215; Stephen et al. 2012 Am J Sports Med 40:1871), although the
// model's kneecap is welded to the tibia (wires_leg.tsv: its femoral end on the flexion axis).
// Before, it reached 1.36 x its neutral length at 90 deg and 2-3 x its failure load in the kicks.
TEST(Human53, MedialPatellofemoralLigamentSlackensInFlexion) {
  Human h;
  const Model& m = human();
  const Topology& t = h.system.topology();
  const Eigen::VectorXd c0 = defaultCoordinates(m, t);
  for (const char* s : {"_r", "_l"}) {
    const std::string name = std::string("lig_patellofemorale_mediale") + s;
    const int w = h.row(name);
    const double slack = *m.wires[static_cast<size_t>(w)].slack_length_m;
    const int c = t.findCoordinate(std::string("knee") + s + ".rz");
    ASSERT_GE(c, 0);
    double previous = 1e9;
    for (double deg : {0.0, 15.0, 30.0, 45.0, 60.0, 90.0, 110.0}) {
      Eigen::VectorXd q = c0;
      q[c] = -deg * M_PI / 180.0;  // flexion is -rz at the knee
      h.pose(q);
      const double l = h.kin.data().length_m[w];
      EXPECT_LE(l, slack * (1 + 1e-9)) << name << " at " << deg << " deg";
      EXPECT_LT(l, previous + 1e-12) << name << " lengthens at " << deg << " deg";
      if (deg == 0.0) {
        EXPECT_NEAR(l, slack, 1e-9) << name << ": taut at extension";
      }
      if (deg == 90.0) {
        EXPECT_LT(l, 0.96 * slack) << name << ": slack at 90 deg";
      }
      previous = l;
    }
  }
}

struct RangeExtremes {
  Eigen::VectorXd max_m, min_m;  ///< per path (wires then cartilages)
  int poses = 0;
};

RangeExtremes lengthExtremesOverRanges(Human& h) {
  const Model& m = human();
  const Topology& t = h.system.topology();
  const Eigen::VectorXd c0 = defaultCoordinates(m, t);
  RangeExtremes e;
  e.max_m = e.min_m = h.kin.data().length_m;
  auto visit = [&](const Eigen::VectorXd& q) {
    h.pose(q);
    e.max_m = e.max_m.cwiseMax(h.kin.data().length_m);
    e.min_m = e.min_m.cwiseMin(h.kin.data().length_m);
    ++e.poses;
  };
  // Per joint: the grid of its ranges.
  std::vector<std::vector<std::pair<int, std::array<double, 3>>>> joint_values;
  for (const Joint& j : m.joints) {
    std::vector<std::pair<int, std::array<double, 3>>> v;
    for (const CoordinateRange& r : j.ranges)
      v.push_back({t.findCoordinate(j.name + "." + r.coordinate), {r.min, 0.0, r.max}});
    if (v.empty()) continue;
    joint_values.push_back(v);
    int combos = 1;
    for (size_t i = 0; i < v.size(); ++i) combos *= 3;
    for (int k = 0; k < combos; ++k) {
      Eigen::VectorXd q = c0;
      for (size_t i = 0, code = k; i < v.size(); ++i, code /= 3)
        q[v[i].first] = v[i].second[code % 3];
      visit(q);
    }
  }
  // Whole body: every joint at the same corner (coordinate i of each joint at value code_i).
  for (int k = 0; k < 27; ++k) {
    Eigen::VectorXd q = c0;
    for (const auto& v : joint_values)
      for (size_t i = 0; i < v.size(); ++i) {
        int code = k;
        for (size_t s = 0; s < i % 3; ++s) code /= 3;
        q[v[i].first] = v[i].second[code % 3];
      }
    visit(q);
  }
  return e;
}

TEST(Human53, EveryLigamentAndTendonIsTautSomewhereInItsRange) {
  Human h;
  const Model& m = human();
  const RangeExtremes e = lengthExtremesOverRanges(h);
  // Peak strain over the ranges, links held at their default pose (fixed).
  std::vector<double> peak(m.wires.size(), -1);
  for (size_t w = 0; w < m.wires.size(); ++w) peak[w] = e.max_m[w] / *m.wires[w].slack_length_m - 1;
  // Wires with a point on a virtual link: their length depends on where the link sits, so
  // check them with the links re-balanced (VirtualLinkBalance, the rule of inverse dynamics)
  // at the ends of the range of every coordinate of the joints they span.
  {
    VirtualLinkBalance vl(h.system);
    const Topology& t = h.system.topology();
    std::vector<int> vl_wires;
    std::set<int> joints;  // Model::joints
    for (size_t w = 0; w < m.wires.size(); ++w) {
      bool on_link = false;
      for (const auto& p : h.kin.paths().points(static_cast<int>(w)))
        on_link = on_link || (p.link >= 0 && t.links[p.link].is_virtual);
      if (!on_link) continue;
      vl_wires.push_back(static_cast<int>(w));
      for (int d : h.kin.paths().dofsOf(static_cast<int>(w)))
        if (!t.links[t.dof_link[d]].is_virtual) joints.insert(t.links[t.dof_link[d]].joint);
    }
    const Eigen::VectorXd c0 = defaultCoordinates(m, t);
    Eigen::VectorXd max_b = Eigen::VectorXd::Zero(m.wires.size());
    SimTK::State s = h.system.makeDefaultState();
    int solves = 0, failed = 0;
    for (int j : joints)
      for (const CoordinateRange& r : m.joints[j].ranges)
        for (double v : {r.min, r.max}) {
          Eigen::VectorXd q = c0;
          q[t.findCoordinate(m.joints[j].name + "." + r.coordinate)] = v;
          h.system.setCoordinates(s, q);
          const VirtualLinkReport st = vl.solvePoses(s);
          ++solves;
          failed += !st.ok();
          // Near balance is enough for lengths (the solver's tolerance is 1e-9 N).
          EXPECT_LT(st.max_residual, 1e-2)
              << m.joints[j].name << "." << r.coordinate << " = " << v << ": " << st.status.message;
          h.kin.computeLengths(s);
          for (int w : vl_wires) max_b[w] = std::max(max_b[w], h.kin.data().length_m[w]);
        }
    int taut = 0;
    std::string slack_list;
    for (int w : vl_wires) {
      const double strain = max_b[w] / *m.wires[w].slack_length_m - 1;
      if (strain > 1e-4)
        ++taut;
      else if (m.wires[w].kind != WireKind::Muscle)
        slack_list += " " + m.wires[w].name;
      if (strain > peak[w]) peak[w] = strain;
    }
    std::printf(
        "human53: %zu wires on virtual links, %d balance solves over %zu joints (%d not "
        "converged); "
        "%d taut with the links balanced; ligaments and tendons never taut so:%s\n",
        vl_wires.size(), solves, joints.size(), failed, taut, slack_list.c_str());
  }

  // Listed: the annular composite (Figures 7-8). The ring round the radial head and its four
  // spokes to the head's centre span no skeletal DOF by construction -- the radius's ball joint
  // is centred in the ring, so no joint rotation changes their lengths (checked: constant to
  // 1e-5 m over the ranges). They are loaded only through the pose of vl_anulare, i.e. when
  // the radial collateral ligament pulls the ring or a force pushes the radial head off-centre.
  const std::set<std::string> no_dof = {"lig_anulare_radii", "lig_anulare_radii_000",
                                        "lig_anulare_radii_060", "lig_anulare_radii_120",
                                        "lig_anulare_radii_180"};
  int listed = 0;
  std::set<int> listed_wires;
  for (size_t w = 0; w < m.wires.size(); ++w) {
    const std::string& n = m.wires[w].name;
    if (!no_dof.count(n.substr(0, n.size() - 2))) continue;
    ++listed;
    EXPECT_LT(e.max_m[w] - e.min_m[w], 1e-5) << n << " changes length with the skeleton";
    listed_wires.insert(static_cast<int>(w));
  }
  EXPECT_EQ(listed, 10);
  // Listed too: the ligaments between the chest and T7 (radiate ligament and superior
  // costotransverse ligament of rib 8). They span only the free joint `thorax`, which has no
  // range to sample (the chest moves on T7 by the few millimetres its springs allow); they
  // pull when the chest moves on T7 (checked: longer than slack with the chest lifted 1 cm).
  {
    SomatoSystem& sys = h.system;
    SimTK::State s = sys.makeDefaultState();
    Eigen::VectorXd q = defaultCoordinates(m, sys.topology());
    const int py = sys.topology().findCoordinate("thorax.py");
    for (const char* n : {"lig_capitis_costae_radiatum_8_", "lig_costotransversarium_superius_8_"})
      for (const char* side : {"r", "l"}) {
        const int w = m.findWire(std::string(n) + side);
        ASSERT_GE(w, 0) << n << side;
        listed_wires.insert(w);
        ++listed;
        EXPECT_LT(e.max_m[w] - e.min_m[w], 1e-9) << m.wires[w].name << " spans more than thorax";
        double longest = 0;
        for (double dy : {-0.01, 0.01}) {
          q[py] = dy;
          sys.setCoordinates(s, q);
          sys.system().realize(s, SimTK::Stage::Position);
          h.kin.computeLengths(s);
          longest = std::max(longest, h.kin.data().length_m[w]);
        }
        EXPECT_GT(longest, *m.wires[w].slack_length_m) << m.wires[w].name;
      }
  }
  EXPECT_EQ(listed, 14);
  int ligaments = 0, tendons = 0, never = 0, slack_at_neutral = 0;
  double min_peak = 1e9;
  std::string min_peak_what, list;
  for (size_t w = 0; w < m.wires.size(); ++w) {
    const Wire& wire = m.wires[w];
    if (wire.kind != WireKind::Ligament && wire.kind != WireKind::Tendon) continue;
    (wire.kind == WireKind::Ligament ? ligaments : tendons)++;
    if (listed_wires.count(static_cast<int>(w))) continue;
    if (peak[w] < min_peak) {
      min_peak = peak[w];
      min_peak_what = wire.name;
    }
    if (peak[w] <= 1e-4) {
      ++never;
      list += " " + wire.name;
    }
    EXPECT_GT(peak[w], 1e-4) << wire.name << ": longest " << e.max_m[w]
                             << " m over the ranges, slack " << *wire.slack_length_m
                             << " m: it never pulls";
    // At the anatomical position ligaments are slack or just engaging (strain <= 0).
    if (wire.kind == WireKind::Ligament) {
      const double neutral_strain = neutral().kin.data().length_m[w] / *wire.slack_length_m - 1;
      EXPECT_LE(neutral_strain, 1e-12) << wire.name << " is stretched at the neutral pose";
      slack_at_neutral += neutral_strain < -1e-9;
    }
  }
  std::printf(
      "human53: %d poses; %d ligaments (%d slack at neutral, the rest engaging there; %d "
      "listed as spanning no DOF), %d tendons; %d never taut:%s; smallest peak strain "
      "%.4f (%s)\n",
      e.poses, ligaments, slack_at_neutral, listed, tendons, never, list.c_str(), min_peak,
      min_peak_what.c_str());
  EXPECT_EQ(ligaments, 137);
  EXPECT_EQ(tendons, 56);
  EXPECT_EQ(never, 0);
}

struct Action {
  const char* wire;
  const char* dof;
  int sign;  ///< sign of the moment arm -dl/dtheta about the DOF (right side)
  const char* reference;
};

// Signs for the right side (docs/human53.md): hip/shoulder wz+ flexion, wx+ adduction,
// wy+ internal rotation; knee wz+ extension; ankle wz+ dorsiflexion, wx+ inversion; elbow
// wz+ flexion; radioulnar wy+ pronation; wrist wz+ flexion, wx+ ulnar deviation;
// sternoclavicular wx+ depression, wy+ protraction; spine wz+ extension, wx+ bending to the
// right, wy+ rotation to the left; mtp angle+ extension.
// References: M = Moore, Dalley & Agur, Clinically Oriented Anatomy (7th ed.);
// K = Kendall et al., Muscles: Testing and Function; N = Neumann, Kinesiology of the
// Musculoskeletal System (2nd ed.).
const Action kActions[] = {
    {"m_gluteus_maximus_1_r", "hip_r.wz", -1, "M: gluteus maximus extends the thigh"},
    {"m_gluteus_maximus_2_r", "hip_r.wz", -1, "M: gluteus maximus extends the thigh"},
    {"m_gluteus_maximus_3_r", "hip_r.wy", -1, "M: gluteus maximus rotates the thigh laterally"},
    {"m_gluteus_medius_1_r", "hip_r.wx", -1, "M: gluteus medius abducts the thigh"},
    {"m_gluteus_medius_4_r", "hip_r.wx", -1, "M: gluteus medius abducts the thigh"},
    {"m_gluteus_minimus_2_r", "hip_r.wx", -1, "M: gluteus minimus abducts the thigh"},
    {"m_gluteus_medius_1_r", "hip_r.wy", 1, "N 12: anterior gluteus medius rotates medially"},
    {"m_tensor_fasciae_latae_r", "hip_r.wz", 1, "M: tensor fasciae latae flexes the thigh"},
    {"m_tensor_fasciae_latae_r", "hip_r.wx", -1, "M: tensor fasciae latae abducts the thigh"},
    {"m_piriformis_r", "hip_r.wy", -1, "M: piriformis rotates the extended thigh laterally"},
    {"m_obturator_internus_r", "hip_r.wy", -1, "M: obturator internus rotates laterally"},
    {"m_quadratus_femoris_r", "hip_r.wy", -1, "M: quadratus femoris rotates laterally"},
    {"m_gemellus_superior_r", "hip_r.wy", -1, "M: gemelli rotate laterally"},
    {"t_iliopsoas_r", "hip_r.wz", 1, "M: iliopsoas flexes the thigh"},
    {"m_psoas_major_1_r", "L1_L2.wx", 1, "M: psoas bends the lumbar spine laterally"},
    {"m_adductor_longus_r", "hip_r.wx", 1, "M: adductor longus adducts the thigh"},
    {"m_adductor_brevis_r", "hip_r.wx", 1, "M: adductor brevis adducts the thigh"},
    {"m_adductor_magnus_2_r", "hip_r.wx", 1, "M: adductor magnus adducts the thigh"},
    {"m_adductor_magnus_4_r", "hip_r.wz", -1, "M: hamstring part of adductor magnus extends"},
    {"m_pectineus_r", "hip_r.wx", 1, "M: pectineus adducts the thigh"},
    {"m_pectineus_r", "hip_r.wz", 1, "M: pectineus flexes the thigh"},
    {"m_gracilis_r", "hip_r.wx", 1, "M: gracilis adducts the thigh"},
    {"m_sartorius_r", "hip_r.wz", 1, "M: sartorius flexes the hip"},
    {"m_rectus_femoris_r", "hip_r.wz", 1, "M: rectus femoris flexes the thigh"},
    {"m_semitendinosus_r", "hip_r.wz", -1, "M: hamstrings extend the thigh"},
    {"m_semimembranosus_1_r", "hip_r.wz", -1, "M: hamstrings extend the thigh"},
    {"m_biceps_femoris_caput_longum_r", "hip_r.wz", -1, "M: hamstrings extend the thigh"},
    {"t_quadriceps_r", "knee_r.wz", 1, "M: quadriceps extends the leg at the knee"},
    {"m_semimembranosus_1_r", "knee_r.wz", -1, "M: hamstrings flex the leg"},
    {"t_pes_anserinus_r", "knee_r.wz", -1, "M: semitendinosus, gracilis, sartorius flex the knee"},
    {"t_biceps_femoris_r", "knee_r.wz", -1, "M: biceps femoris flexes the leg"},
    {"t_biceps_femoris_r", "knee_r.wy", -1, "M: biceps femoris rotates the flexed leg laterally"},
    {"m_gastrocnemius_caput_mediale_r", "knee_r.wz", -1, "M: gastrocnemius flexes the knee"},
    {"m_gastrocnemius_caput_laterale_r", "knee_r.wz", -1, "M: gastrocnemius flexes the knee"},
    {"m_popliteus_r", "knee_r.wy", 1, "M: popliteus rotates the tibia medially (unlocks)"},
    {"t_calcaneus_r", "ankle_r.wz", -1, "M: triceps surae plantarflexes the foot"},
    {"m_tibialis_anterior_r", "ankle_r.wz", 1, "M: tibialis anterior dorsiflexes"},
    {"m_tibialis_anterior_r", "ankle_r.wx", 1, "M: tibialis anterior inverts the foot"},
    {"t_extensor_digitorum_longus_r", "ankle_r.wz", 1, "M: extensor digitorum longus dorsiflexes"},
    {"t_extensor_hallucis_longus_r", "ankle_r.wz", 1, "M: extensor hallucis longus dorsiflexes"},
    {"t_fibularis_longus_r", "ankle_r.wx", -1, "M: fibularis longus everts the foot"},
    {"t_fibularis_longus_r", "ankle_r.wz", -1, "M: fibularis longus weakly plantarflexes"},
    {"m_fibularis_brevis_r", "ankle_r.wx", -1, "M: fibularis brevis everts the foot"},
    {"t_tibialis_posterior_r", "ankle_r.wz", -1, "M: tibialis posterior plantarflexes"},
    {"t_tibialis_posterior_r", "ankle_r.wx", 1, "M: tibialis posterior inverts the foot"},
    {"m_flexor_digitorum_longus_r", "ankle_r.wz", -1, "M: flexor digitorum longus plantarflexes"},
    {"m_flexor_hallucis_longus_r", "ankle_r.wz", -1, "M: flexor hallucis longus plantarflexes"},
    {"m_plantaris_r", "ankle_r.wz", -1, "M: plantaris assists plantarflexion"},
    {"t_extensor_digitorum_longus_r", "mtp_r.angle", 1, "M: extends the lateral four toes"},
    {"t_extensor_hallucis_longus_r", "mtp_r.angle", 1, "M: extends the great toe"},
    {"m_flexor_digitorum_longus_r", "mtp_r.angle", -1, "M: flexes the lateral four toes"},
    {"m_flexor_hallucis_longus_r", "mtp_r.angle", -1, "M: flexes the great toe"},
    {"m_deltoideus_pars_acromialis_1_r", "glenohumeral_r.wx", -1,
     "M: middle deltoid abducts the arm"},
    {"m_deltoideus_pars_clavicularis_1_r", "glenohumeral_r.wz", 1,
     "M: anterior deltoid flexes the arm"},
    {"m_deltoideus_pars_spinalis_2_r", "glenohumeral_r.wz", -1,
     "M: posterior deltoid extends the arm"},
    {"m_supraspinatus_r", "glenohumeral_r.wx", -1, "M: supraspinatus initiates abduction"},
    {"m_infraspinatus_1_r", "glenohumeral_r.wy", -1, "M: infraspinatus rotates the arm laterally"},
    {"m_teres_minor_r", "glenohumeral_r.wy", -1, "M: teres minor rotates the arm laterally"},
    {"m_subscapularis_2_r", "glenohumeral_r.wy", 1, "M: subscapularis rotates the arm medially"},
    {"m_teres_major_r", "glenohumeral_r.wy", 1, "M: teres major rotates the arm medially"},
    {"m_teres_major_r", "glenohumeral_r.wz", -1, "M: teres major extends the arm"},
    {"m_latissimus_dorsi_3_r", "glenohumeral_r.wz", -1, "M: latissimus dorsi extends the arm"},
    {"m_latissimus_dorsi_3_r", "glenohumeral_r.wy", 1, "M: latissimus dorsi rotates medially"},
    {"m_latissimus_dorsi_4_r", "glenohumeral_r.wx", 1, "M: latissimus dorsi adducts the arm"},
    {"m_pectoralis_major_pars_sternocostalis_2_r", "glenohumeral_r.wy", 1,
     "M: pectoralis major rotates medially"},
    {"m_pectoralis_major_pars_sternocostalis_3_r", "glenohumeral_r.wx", 1,
     "M: pectoralis major adducts"},
    {"m_pectoralis_major_pars_clavicularis_1_r", "glenohumeral_r.wz", 1,
     "M: clavicular head flexes the arm"},
    {"m_coracobrachialis_r", "glenohumeral_r.wz", 1, "M: coracobrachialis flexes the arm"},
    {"m_biceps_brachii_caput_longum_r", "glenohumeral_r.wz", 1,
     "K: biceps assists shoulder flexion"},
    {"m_triceps_brachii_caput_longum_r", "glenohumeral_r.wz", -1,
     "M: long head of triceps extends the arm"},
    {"t_biceps_brachii_radius_r", "elbow_r.wz", 1, "M: biceps flexes the forearm"},
    {"t_biceps_brachii_radius_r", "radioulnar_r.wy", -1, "M: biceps supinates the forearm"},
    {"m_brachialis_1_r", "elbow_r.wz", 1, "M: brachialis flexes the forearm"},
    {"m_brachioradialis_r", "elbow_r.wz", 1, "M: brachioradialis flexes the forearm"},
    {"t_triceps_brachii_r", "elbow_r.wz", -1, "M: triceps extends the forearm"},
    {"m_anconeus_r", "elbow_r.wz", -1, "M: anconeus assists extension"},
    {"m_pronator_teres_caput_humerale_r", "radioulnar_r.wy", 1, "M: pronator teres pronates"},
    {"m_pronator_teres_caput_humerale_r", "elbow_r.wz", 1, "M: pronator teres flexes the forearm"},
    {"m_pronator_quadratus_r", "radioulnar_r.wy", 1, "M: pronator quadratus pronates"},
    {"m_supinator_1_r", "radioulnar_r.wy", -1, "M: supinator supinates the forearm"},
    {"t_flexor_carpi_radialis_r", "wrist_r.wz", 1, "M: flexor carpi radialis flexes the hand"},
    {"t_flexor_carpi_ulnaris_r", "wrist_r.wz", 1, "M: flexor carpi ulnaris flexes the hand"},
    {"t_flexor_carpi_ulnaris_r", "wrist_r.wx", 1,
     "M: flexor carpi ulnaris adducts (ulnar deviation)"},
    {"t_extensor_carpi_radialis_longus_r", "wrist_r.wz", -1, "M: ECRL extends the hand"},
    {"t_extensor_carpi_radialis_longus_r", "wrist_r.wx", -1, "M: ECRL abducts (radial deviation)"},
    {"t_extensor_carpi_ulnaris_r", "wrist_r.wx", 1, "M: ECU adducts (ulnar deviation)"},
    {"t_extensor_carpi_ulnaris_r", "wrist_r.wz", -1, "M: ECU extends the hand"},
    {"t_extensor_carpi_radialis_brevis_r", "wrist_r.wz", -1, "M: ECRB extends the hand"},
    {"t_flexor_digitorum_superficialis_r", "wrist_r.wz", 1, "M: FDS flexes the hand"},
    {"t_flexor_digitorum_profundus_r", "wrist_r.wz", 1, "M: FDP assists wrist flexion"},
    {"t_extensor_digitorum_r", "wrist_r.wz", -1, "M: extensor digitorum extends the hand"},
    {"m_palmaris_longus_r", "wrist_r.wz", 1, "M: palmaris longus flexes the hand"},
    {"t_abductor_pollicis_longus_r", "wrist_r.wx", -1, "N 7: APL radially deviates the wrist"},
    {"m_trapezius_pars_descendens_1_r", "sternoclavicular_r.wx", -1,
     "M: descending trapezius elevates the shoulder"},
    {"m_levator_scapulae_r", "sternoclavicular_r.wx", -1,
     "M: levator scapulae elevates the scapula"},
    {"m_serratus_anterior_2_r", "sternoclavicular_r.wy", 1,
     "M: serratus anterior protracts the scapula"},
    {"m_rhomboideus_major_1_r", "sternoclavicular_r.wy", -1, "M: rhomboids retract the scapula"},
    {"m_trapezius_pars_transversa_2_r", "sternoclavicular_r.wy", -1,
     "M: middle trapezius retracts"},
    {"m_pectoralis_minor_r", "sternoclavicular_r.wy", 1,
     "M: pectoralis minor protracts the scapula"},
    {"m_subclavius_r", "sternoclavicular_r.wx", 1, "M: subclavius depresses the clavicle"},
    {"m_rectus_abdominis_1_r", "L3_L4.wz", -1, "M: rectus abdominis flexes the trunk"},
    {"m_iliocostalis_lumborum_1_r", "L3_L4.wz", 1, "M: erector spinae extends the trunk"},
    {"m_longissimus_thoracis_2_r", "L3_L4.wz", 1, "M: erector spinae extends the trunk"},
    {"m_multifidus_lumborum_3_r", "L3_L4.wz", 1, "M: multifidus extends the spine"},
    {"m_spinalis_thoracis_r", "T12_L1.wz", 1, "M: spinalis extends the spine"},
    {"m_quadratus_lumborum_2_r", "L3_L4.wx", 1, "M: quadratus lumborum bends laterally"},
    {"m_iliocostalis_lumborum_1_r", "L3_L4.wx", 1, "M: unilateral erector spinae bends laterally"},
    {"m_obliquus_externus_abdominis_3_r", "L3_L4.wy", 1,
     "N 10: external oblique rotates to the opposite side"},
    {"m_obliquus_externus_abdominis_1_r", "L3_L4.wy", 1,
     "N 10: external oblique rotates to the opposite side"},
    {"m_obliquus_internus_abdominis_3_r", "L3_L4.wy", -1,
     "N 10: internal oblique rotates to the same side"},
    {"m_obliquus_externus_abdominis_3_r", "L3_L4.wx", 1, "M: obliques bend the trunk laterally"},
    {"t_sternocleidomastoideus_r", "C4_C5.wx", 1, "M: SCM bends the neck laterally"},
    {"t_sternocleidomastoideus_r", "C1_C2.wy", 1, "M: SCM rotates the head to the opposite side"},
    {"t_sternocleidomastoideus_r", "C5_C6.wz", -1, "M: bilateral SCM flexes the neck"},
    {"m_splenius_capitis_r", "C4_C5.wz", 1, "M: splenius extends the neck"},
    {"m_splenius_capitis_r", "C1_C2.wy", -1, "M: splenius rotates the head to the same side"},
    {"m_semispinalis_capitis_r", "atlantooccipital.wz", 1,
     "M: semispinalis capitis extends the head"},
    {"m_rectus_capitis_posterior_major_r", "atlantooccipital.wz", 1,
     "M: rectus capitis posterior extends the head"},
    {"m_longus_capitis_r", "C3_C4.wz", -1, "M: longus capitis flexes the head and neck"},
    {"m_longus_colli_r", "C4_C5.wz", -1, "M: longus colli flexes the neck"},
    {"m_scalenus_anterior_r", "C5_C6.wx", 1, "M: scalenes bend the neck laterally"},
    {"m_trapezius_pars_descendens_1_r", "atlantooccipital.wz", 1,
     "M: descending trapezius extends the head"},
    {"m_obliquus_capitis_inferior_r", "C1_C2.wy", -1,
     "M: obliquus capitis inferior rotates the atlas to the same side"},
    {"m_longissimus_capitis_r", "atlantooccipital.wx", 1,
     "M: longissimus capitis bends the head laterally"},
};

double leftSign(const std::string& dof) {
  const std::string comp = dof.substr(dof.rfind('.') + 1);
  return (comp == "wx" || comp == "wy") ? -1.0 : 1.0;
}

TEST(Human53, MomentArmSignsMatchTextbookActions) {
  Human& h = neutral();
  const int n = static_cast<int>(sizeof kActions / sizeof kActions[0]);
  EXPECT_GE(n, 80);
  int wrong = 0;
  for (const Action& a : kActions) {
    const double r = h.momentArm(a.wire, a.dof);
    EXPECT_GT(a.sign * r, 0) << a.wire << " about " << a.dof << ": moment arm " << r
                             << " m; expected sign " << a.sign << " (" << a.reference << ")";
    wrong += a.sign * r <= 0;
    // The left twin acts the same, with wx and wy reversed by the mirror.
    const std::string lw = mirrorName(a.wire, {});
    const std::string ld =
        mirrorName(std::string(a.dof).substr(0, std::string(a.dof).rfind('.')), {}) +
        std::string(a.dof).substr(std::string(a.dof).rfind('.'));
    EXPECT_NEAR(h.momentArm(lw, ld), leftSign(a.dof) * r, 1e-12) << lw << " " << ld;
  }
  std::printf("human53: %d muscle-action pairs, %d with the wrong sign\n", n, wrong);
}

struct Magnitude {
  const char* wire;
  const char* dof;
  double min_m, max_m;  ///< published range of |moment arm| at the anatomical position
  const char* source;
};
const Magnitude kMagnitudes[] = {
    {"t_biceps_brachii_radius_r", "elbow_r.wz", 0.010, 0.035,
     "Murray, Delp, Buchanan 1995 J Biomech 28:513 (biceps, elbow extended)"},
    {"m_brachialis_1_r", "elbow_r.wz", 0.005, 0.025,
     "Murray et al. 1995 (brachialis, elbow extended)"},
    {"t_triceps_brachii_r", "elbow_r.wz", 0.012, 0.030,
     "Murray et al. 1995 (triceps, elbow extended)"},
    {"t_quadriceps_r", "knee_r.wz", 0.030, 0.060,
     "Herzog & Read 1993 J Anat 182:213; Krevolin et al. 2004 (patellar tendon, 0 deg)"},
    {"t_calcaneus_r", "ankle_r.wz", 0.040, 0.065,
     "Maganaris, Baltzopoulos, Sargeant 1998 J Physiol 510:977 (Achilles, neutral)"},
    {"m_gluteus_medius_2_r", "hip_r.wx", 0.035, 0.075,
     "Dostal & Andrews 1981 J Biomech 14:803; Delp et al. 1999 (abduction)"},
    {"m_tibialis_anterior_r", "ankle_r.wz", 0.025, 0.055,
     "Maganaris 1999/2000 (tibialis anterior, neutral ankle)"},
    {"m_gluteus_maximus_2_r", "hip_r.wz", 0.030, 0.080,
     "Nemeth & Ohlsen 1985 J Biomech 18:129 (hip extension)"},
    {"m_semimembranosus_1_r", "knee_r.wz", 0.015, 0.045,
     "Buford et al. 1997 IEEE TRE 5:367; Spoor & van Leeuwen 1992 (knee flexion)"},
    {"m_gastrocnemius_caput_mediale_r", "knee_r.wz", 0.010, 0.040,
     "Buford et al. 1997 (gastrocnemius, knee extended)"},
    {"m_deltoideus_pars_acromialis_1_r", "glenohumeral_r.wx", 0.008, 0.035,
     "Kuechle et al. 1997 J Shoulder Elbow Surg 6:429; Ackland et al. 2008 (middle deltoid, 0 "
     "deg)"},
    {"m_rectus_femoris_r", "hip_r.wz", 0.025, 0.055,
     "Nemeth & Ohlsen 1985; Visser et al. 1990 (rectus femoris, hip flexion)"},
    {"m_iliocostalis_lumborum_1_r", "L3_L4.wz", 0.040, 0.080,
     "McGill & Norman 1987 J Biomech 20:591 (erector spinae, L4)"},
    {"m_rectus_abdominis_1_r", "L3_L4.wz", 0.060, 0.130,
     "McGill et al. 1988 Clin Biomech 3:207; Kumar 1988 (rectus abdominis)"},
    {"t_iliopsoas_r", "hip_r.wz", 0.015, 0.055,
     "Nemeth & Ohlsen 1985; Delp et al. 1990 (iliopsoas)"},
};

TEST(Human53, MomentArmMagnitudesAreInPublishedRanges) {
  Human& h = neutral();
  for (const Magnitude& m : kMagnitudes) {
    const double r = std::abs(h.momentArm(m.wire, m.dof));
    std::printf("  %-36s %-22s %6.1f mm  (published %4.0f-%3.0f mm: %s)\n", m.wire, m.dof, 1e3 * r,
                1e3 * m.min_m, 1e3 * m.max_m, m.source);
    EXPECT_GE(r, m.min_m) << m.wire << " " << m.dof << " (" << m.source << ")";
    EXPECT_LE(r, m.max_m) << m.wire << " " << m.dof << " (" << m.source << ")";
  }
  EXPECT_GE(sizeof kMagnitudes / sizeof kMagnitudes[0], 12u);
}

// Which skeletal DOFs no muscle or tendon spans (the paper found the neck under-actuated).
// Every limb DOF is spanned; the unspanned ones are listed.
TEST(Human53, UnderActuatedDofs) {
  Human& h = neutral();
  const Model& m = human();
  const Topology& t = h.system.topology();
  std::vector<int> spanned(t.ndof, 0);
  for (size_t w = 0; w < m.wires.size(); ++w) {
    if (m.wires[w].kind == WireKind::Ligament) continue;
    for (int d : h.kin.paths().dofsOf(static_cast<int>(w))) spanned[d] = 1;
  }
  std::string list;
  int unspanned = 0;
  for (int d = 0; d < t.ndof; ++d) {
    const Link& L = t.links[t.dof_link[d]];
    if (L.is_virtual || spanned[d]) continue;
    ++unspanned;
    list += " " + t.dof_names[d];
    const std::string& region = m.bodies[L.element].region;
    EXPECT_TRUE(region == "spine" || region == "pelvis" || region == "chest" || region == "head")
        << t.dof_names[d] << " (" << region << ") is spanned by no muscle";
  }
  std::printf("human53: %d skeletal DOFs spanned by no muscle or tendon:%s\n", unspanned,
              list.c_str());
  EXPECT_EQ(unspanned, 6);  // the pelvis' free joint to the ground (carried by the feet)
  // Joints whose DOFs the muscles and tendons cannot move independently: the rank of J's
  // muscle and tendon rows restricted to the joint's columns is below its DOF count.
  const Eigen::MatrixXd J = Eigen::MatrixXd(h.kin.data().J);
  std::string deficient;
  for (const Link& L : t.links) {
    if (L.is_virtual || L.dof_count == 0 || L.parent < 0) continue;
    std::vector<int> rows;
    for (size_t w = 0; w < m.wires.size(); ++w)
      if (m.wires[w].kind != WireKind::Ligament) rows.push_back(static_cast<int>(w));
    Eigen::MatrixXd B(rows.size(), L.dof_count);
    for (size_t i = 0; i < rows.size(); ++i)
      B.row(i) = J.block(rows[i], L.dof_offset, 1, L.dof_count);
    Eigen::FullPivLU<Eigen::MatrixXd> lu(B);
    lu.setThreshold(1e-6);
    if (lu.rank() < L.dof_count)
      deficient += " " + L.joint_name + "(rank " + std::to_string(lu.rank()) + ")";
  }
  std::printf("human53: joints with rank-deficient muscle actuation:%s\n",
              deficient.empty() ? " none" : deficient.c_str());
}

// The command-line generator writes the committed file, and `model mirror` regenerates the
// left side from the right without changing it.
TEST(Human53, CommandLineGenerateAndMirror) {
  const std::string dir = test::tempDir("human53_cli");
  std::string out;
  ASSERT_EQ(test::run(test::somatoBinary() + " model generate --tables " + test::sourceDir() +
                          "/models/human53 --out " + dir + "/h.xml",
                      &out),
            0)
      << out;
  EXPECT_TRUE(test::readFile(dir + "/h.xml") == test::readFile(xmlPath()));
  ASSERT_EQ(test::run(test::somatoBinary() + " model mirror " + xmlPath() +
                          " --from _r --to _l --out " + dir + "/m.xml",
                      &out),
            0)
      << out;
  EXPECT_EQ(writeModel(loadModel(dir + "/m.xml")), writeModel(human()));
  ASSERT_EQ(test::run(test::somatoBinary() + " model mirror " + xmlPath() + " --whole --out " +
                          dir + "/w.xml",
                      &out),
            0)
      << out;
  const Model w = loadModel(dir + "/w.xml");
  EXPECT_EQ(writeModel(mirrorModel(w)), writeModel(human()));
  // Bad tables: the error names the file and line, exit status 1.
  const std::string bad = test::tempDir("human53_cli_bad");
  test::run("cp " + test::sourceDir() + "/models/human53/* " + bad);
  test::run("printf 'muscle m_x_r pcsa_cm2=1 pelvis:0,0,0 femur_r:0,0\\n' >> " + bad +
            "/wires_leg.tsv");
  EXPECT_EQ(test::run(test::somatoBinary() + " model generate --tables " + bad + " --out " + dir +
                          "/bad.xml",
                      &out),
            1)
      << out;
  EXPECT_NE(out.find("wires_leg.tsv:"), std::string::npos) << out;
  EXPECT_NE(out.find("expected 3 comma-separated numbers"), std::string::npos) << out;
}

// ---------------------------------------------------------------------------------------
// Cross-model oracle: OpenSim's gait10dof18musc (../shared/data/opensim), read here with
// tinyxml2. Its path points (fixed and conditional; muscles with moving points and all
// wrapping surfaces are left out) on its own joint kinematics (pin joints about Z, the knee's
// CustomJoint with its translation splines interpolated linearly between knots) give moment
// arms -dL/dq by central differences; ours must have the same sign and be within a factor 2.

struct OsimModel {
  struct Frame {
    std::string body;
    Mat3 R = Mat3::Identity();
    Vec3 p = Vec3::Zero();
  };
  struct Fn {  // one CustomJoint transform axis
    Vec3 axis = Vec3::Zero();
    std::string coordinate;
    std::vector<double> x, y;  // spline knots (linear between), or
    double slope = 0, intercept = 0, constant = 0;
    int kind = 0;  // 0 constant, 1 linear, 2 spline
    double operator()(double q) const {
      if (kind == 0) return constant;
      if (kind == 1) return slope * q + intercept;
      size_t i = 1;
      while (i + 1 < x.size() && q > x[i]) ++i;
      return y[i - 1] + (y[i] - y[i - 1]) * (q - x[i - 1]) / (x[i] - x[i - 1]);
    }
  };
  struct Joint {
    std::string type, coordinate;
    Frame parent, child;
    std::vector<Fn> rot, trans;
  };
  struct Point {
    std::string body;
    Vec3 p;
    std::string coordinate;
    double lo = 0, hi = 0;
    bool conditional = false;
  };
  std::map<std::string, Joint> joint_of;            // child body -> joint
  std::map<std::string, std::vector<Point>> paths;  // muscle -> points (no moving points)

  static Vec3 vec(const tinyxml2::XMLElement* e) {
    std::istringstream ss(e && e->GetText() ? e->GetText() : "");
    Vec3 v = Vec3::Zero();
    ss >> v.x() >> v.y() >> v.z();
    return v;
  }
  static std::vector<double> list(const tinyxml2::XMLElement* e) {
    std::istringstream ss(e && e->GetText() ? e->GetText() : "");
    std::vector<double> v;
    for (double d; ss >> d;) v.push_back(d);
    return v;
  }
  static std::string text(const tinyxml2::XMLElement* e) {
    return e && e->GetText() ? e->GetText() : "";
  }
  static std::string last(const std::string& path) { return path.substr(path.rfind('/') + 1); }
  static Mat3 rotXYZ(const Vec3& a) {
    return (Eigen::AngleAxisd(a.x(), Vec3::UnitX()) * Eigen::AngleAxisd(a.y(), Vec3::UnitY()) *
            Eigen::AngleAxisd(a.z(), Vec3::UnitZ()))
        .toRotationMatrix();
  }

  explicit OsimModel(const std::string& file) {
    tinyxml2::XMLDocument doc;
    if (doc.LoadFile(file.c_str()) != tinyxml2::XML_SUCCESS)
      throw std::runtime_error("cannot read " + file);
    const auto* model = doc.FirstChildElement("OpenSimDocument")->FirstChildElement("Model");
    for (const auto* j = model->FirstChildElement("JointSet")
                             ->FirstChildElement("objects")
                             ->FirstChildElement();
         j; j = j->NextSiblingElement()) {
      Joint J;
      J.type = j->Name();
      std::map<std::string, Frame> frames;
      if (const auto* fs = j->FirstChildElement("frames"))
        for (const auto* f = fs->FirstChildElement("PhysicalOffsetFrame"); f;
             f = f->NextSiblingElement("PhysicalOffsetFrame"))
          frames[f->Attribute("name")] = Frame{last(text(f->FirstChildElement("socket_parent"))),
                                               rotXYZ(vec(f->FirstChildElement("orientation"))),
                                               vec(f->FirstChildElement("translation"))};
      auto frame = [&](const char* socket) {
        const std::string s = text(j->FirstChildElement(socket));
        const auto it = frames.find(last(s));
        return it != frames.end() ? it->second : Frame{last(s)};
      };
      J.parent = frame("socket_parent_frame");
      J.child = frame("socket_child_frame");
      if (const auto* cs = j->FirstChildElement("coordinates"))
        if (const auto* c = cs->FirstChildElement("Coordinate"))
          J.coordinate = c->Attribute("name");
      if (const auto* st = j->FirstChildElement("SpatialTransform"))
        for (const auto* t = st->FirstChildElement("TransformAxis"); t;
             t = t->NextSiblingElement("TransformAxis")) {
          Fn fn;
          fn.axis = vec(t->FirstChildElement("axis"));
          fn.coordinate = text(t->FirstChildElement("coordinates"));
          if (const auto* c = t->FirstChildElement("Constant"))
            fn.constant = list(c->FirstChildElement("value")).at(0);
          if (const auto* l = t->FirstChildElement("LinearFunction")) {
            const auto k = list(l->FirstChildElement("coefficients"));
            fn.kind = 1;
            fn.slope = k.at(0);
            fn.intercept = k.at(1);
          }
          if (const auto* sp = t->FirstChildElement("SimmSpline")) {
            fn.kind = 2;
            fn.x = list(sp->FirstChildElement("x"));
            fn.y = list(sp->FirstChildElement("y"));
          }
          (std::string(t->Attribute("name")).rfind("rotation", 0) == 0 ? J.rot : J.trans)
              .push_back(fn);
        }
      joint_of[J.child.body] = J;
    }
    for (const auto* m = model->FirstChildElement("ForceSet")
                             ->FirstChildElement("objects")
                             ->FirstChildElement();
         m; m = m->NextSiblingElement()) {
      const auto* gp = m->FirstChildElement("GeometryPath");
      if (!gp) continue;
      std::vector<Point> pts;
      bool moving = false;
      for (const auto* p = gp->FirstChildElement("PathPointSet")
                               ->FirstChildElement("objects")
                               ->FirstChildElement();
           p; p = p->NextSiblingElement()) {
        const std::string kind = p->Name();
        if (kind == "MovingPathPoint") {
          moving = true;
          break;
        }
        Point pt{last(text(p->FirstChildElement("socket_parent_frame"))),
                 vec(p->FirstChildElement("location")), ""};
        if (kind == "ConditionalPathPoint") {
          pt.conditional = true;
          pt.coordinate = last(text(p->FirstChildElement("socket_coordinate")));
          const auto r = list(p->FirstChildElement("range"));
          pt.lo = r.at(0);
          pt.hi = r.at(1);
        }
        pts.push_back(pt);
      }
      if (!moving) paths[m->Attribute("name")] = pts;
    }
  }

  /// Pose (R, p) of a body in the pelvis frame at coordinate values q (others 0).
  std::pair<Mat3, Vec3> pose(const std::string& body,
                             const std::map<std::string, double>& q) const {
    if (body == "pelvis") return {Mat3::Identity(), Vec3::Zero()};
    const Joint& J = joint_of.at(body);
    auto value = [&](const std::string& c) {
      const auto it = q.find(c);
      return it == q.end() ? 0.0 : it->second;
    };
    Mat3 R = Mat3::Identity();
    Vec3 t = Vec3::Zero();
    if (J.type == "PinJoint")
      R = Eigen::AngleAxisd(value(J.coordinate), Vec3::UnitZ()).toRotationMatrix();
    for (const Fn& f : J.rot)
      R = R * Eigen::AngleAxisd(f(value(f.coordinate)), f.axis.normalized()).toRotationMatrix();
    for (const Fn& f : J.trans) t += f(value(f.coordinate)) * f.axis;
    const auto [Rp, pp] = pose(J.parent.body, q);
    // X_pelvis_child = X_pelvis_parent * X_PF * (R, t) * inv(X_CM)
    const Mat3 R_FM = R;
    const Mat3 R_PC = J.parent.R * R_FM * J.child.R.transpose();
    const Vec3 p_PC = J.parent.p + J.parent.R * (t - R_FM * J.child.R.transpose() * J.child.p);
    return {Rp * R_PC, pp + Rp * p_PC};
  }
  double length(const std::string& muscle, const std::map<std::string, double>& q) const {
    double L = 0;
    Vec3 prev;
    bool first = true;
    for (const Point& pt : paths.at(muscle)) {
      if (pt.conditional) {
        const auto it = q.find(pt.coordinate);
        const double v = it == q.end() ? 0.0 : it->second;
        if (v < pt.lo || v > pt.hi) continue;
      }
      const auto [R, p] = pose(pt.body, q);
      const Vec3 w = p + R * pt.p;
      if (!first) L += (w - prev).norm();
      prev = w;
      first = false;
    }
    return L;
  }
  double momentArm(const std::string& muscle, const std::string& coordinate,
                   std::map<std::string, double> q) const {
    const double h = 1e-5, q0 = q[coordinate];
    q[coordinate] = q0 + h;
    const double lp = length(muscle, q);
    q[coordinate] = q0 - h;
    return -(lp - length(muscle, q)) / (2 * h);
  }
};

TEST(Human53, MomentArmsAgreeWithOpenSimGait10dof18musc) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const OsimModel osim(data + "/opensim/gait10dof18musc/gait10dof18musc.osim");
  struct Pair {
    const char* osim;
    const char* coord;
    const char* ours;
    const char* dof;
    std::vector<double> angles;
  };
  const Pair pairs[] = {
      {"glut_max_r", "hip_flexion_r", "m_gluteus_maximus_2_r", "hip_r", {-0.2, 0, 0.5}},
      {"iliopsoas_r", "hip_flexion_r", "t_iliopsoas_r", "hip_r", {-0.2, 0, 0.5}},
      {"hamstrings_r", "hip_flexion_r", "m_semimembranosus_1_r", "hip_r", {-0.2, 0, 0.5}},
      {"hamstrings_r", "knee_angle_r", "m_semimembranosus_1_r", "knee_r", {-0.6, -0.3, 0}},
      {"bifemsh_r", "knee_angle_r", "t_biceps_femoris_r", "knee_r", {-0.6, -0.3, 0}},
      {"gastroc_r", "knee_angle_r", "m_gastrocnemius_caput_mediale_r", "knee_r", {-0.3, 0}},
      {"gastroc_r", "ankle_angle_r", "t_calcaneus_r", "ankle_r", {-0.2, 0, 0.2}},
      {"soleus_r", "ankle_angle_r", "t_calcaneus_r", "ankle_r", {-0.2, 0, 0.2}},
      {"tib_ant_r", "ankle_angle_r", "m_tibialis_anterior_r", "ankle_r", {-0.2, 0, 0.2}},
  };
  Human h;
  const Topology& t = h.system.topology();
  int compared = 0;
  for (const Pair& p : pairs) {
    ASSERT_TRUE(osim.paths.count(p.osim)) << p.osim;
    for (double a : p.angles) {
      Eigen::VectorXd c = defaultCoordinates(human(), t);
      c[t.findCoordinate(std::string(p.dof) + ".rz")] = a;
      h.pose(c);
      const double ours = h.momentArm(p.ours, std::string(p.dof) + ".wz");
      const double theirs = osim.momentArm(p.osim, p.coord, {{p.coord, a}});
      std::printf("  %-32s %-14s at %5.2f rad: ours %6.1f mm, OpenSim %-12s %6.1f mm\n", p.ours,
                  p.dof, a, 1e3 * ours, p.osim, 1e3 * theirs);
      EXPECT_GT(ours * theirs, 0) << p.ours << " vs " << p.osim << " at " << a;
      EXPECT_LT(std::abs(ours), 2 * std::abs(theirs)) << p.ours << " vs " << p.osim << " at " << a;
      EXPECT_GT(std::abs(ours), 0.5 * std::abs(theirs))
          << p.ours << " vs " << p.osim << " at " << a;
      ++compared;
    }
  }
  EXPECT_GE(compared, 20);
}

// ---------------------------------------------------------------------------------------
// Maximum isometric forces against independent models (read here, never copied): our F_max
// (PCSA x 61 N/cm^2, summed over a muscle's wires) against
//   * OpenSim gait2392 (Delp et al. 1990 IEEE TBME 37:757, forces from the PCSAs of
//     Wickiewicz et al. 1983 and Friederich & Brand 1990; `max_isometric_force`),
//   * OpenSim arm26 (Holzbaur, Murray & Delp 2005 forces),
//   * MASS (Lee et al. 2019 ACM TOG 38(4):73, `f0` of mass_muscle284.xml, units of a muscle
//     summed; its upper-body and small hip-rotator units carry the placeholder values 1000 N
//     and 50 N and are not compared).
// Within a factor 2 of every source, except biceps femoris short head against gait2392
// (804 N there, 2.6x Ward et al. 2009's 5.1 cm^2 x 61 N/cm^2; MASS has 316 N, like ours).

std::map<std::string, double> osimForces(const std::string& file) {
  tinyxml2::XMLDocument doc;
  std::map<std::string, double> f;
  if (doc.LoadFile(file.c_str()) != tinyxml2::XML_SUCCESS)
    throw std::runtime_error("cannot read " + file);
  std::function<void(const tinyxml2::XMLElement*)> walk = [&](const tinyxml2::XMLElement* e) {
    for (const auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const auto* m = c->FirstChildElement("max_isometric_force");
      if (m && c->Attribute("name") && m->GetText())
        f[c->Attribute("name")] = std::stod(m->GetText());
      walk(c);
    }
  };
  walk(doc.RootElement());
  return f;
}

/// True if `name` is base_r or base_<n>_r (a muscle or one of its parts, right side).
bool isPartOf(const std::string& name, const std::string& base) {
  if (name == base + "_r") return true;
  if (name.size() < base.size() + 4 || name.rfind(base + "_", 0) != 0 || !hasSuffix(name, "_r"))
    return false;
  const std::string mid = name.substr(base.size() + 1, name.size() - base.size() - 3);
  return mid.find_first_not_of("0123456789") == std::string::npos;
}

/// Sum of F_max over our muscle wires named base_r or base_<n>_r.
double ourForce(const std::string& base) {
  double sum = 0;
  for (const Wire& w : human().wires)
    if (w.kind == WireKind::Muscle && isPartOf(w.name, base))
      sum += w.max_isometric_force_N.value_or(0);
  return sum;
}

TEST(Human53, MaxIsometricForcesAgreeWithGait2392Arm26AndMass) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const auto g = osimForces(data + "/opensim/gait2392_pipeline/gait2392_thelen2003muscle.osim");
  const auto a = osimForces(data + "/opensim/arm26_tutorial/arm26.osim");
  std::map<std::string, double> mass;
  std::set<std::string> placeholder;
  {
    tinyxml2::XMLDocument doc;
    const std::string file = data + "/mocap_kick/mass_snu/mass_muscle284.xml";
    ASSERT_EQ(doc.LoadFile(file.c_str()), tinyxml2::XML_SUCCESS) << file;
    for (const auto* u = doc.RootElement()->FirstChildElement("Unit"); u;
         u = u->NextSiblingElement("Unit")) {
      std::string n = u->Attribute("name");
      if (n.rfind("R_", 0) != 0) continue;
      n = n.substr(2);
      while (!n.empty() && std::isdigit(static_cast<unsigned char>(n.back()))) n.pop_back();
      const double f0 = u->DoubleAttribute("f0");
      mass[n] += f0;
      if (f0 == 1000 || f0 == 50) placeholder.insert(n);
    }
  }
  struct Match {
    const char* ours;
    std::vector<const char*> gait2392, arm26, mass;
  };
  const Match matches[] = {
      {"m_gluteus_maximus", {"glut_max1_r", "glut_max2_r", "glut_max3_r"}, {}, {"Gluteus_Maximus"}},
      {"m_gluteus_medius", {"glut_med1_r", "glut_med2_r", "glut_med3_r"}, {}, {"Gluteus_Medius"}},
      {"m_gluteus_minimus", {"glut_min1_r", "glut_min2_r", "glut_min3_r"}, {}, {"Gluteus_Minimus"}},
      {"m_semimembranosus", {"semimem_r"}, {}, {"Semimembranosus"}},
      {"m_semitendinosus", {"semiten_r"}, {}, {"Semitendinosus"}},
      {"m_biceps_femoris_caput_longum", {"bifemlh_r"}, {}, {"Bicep_Femoris_Longus"}},
      {"m_biceps_femoris_caput_breve", {"bifemsh_r"}, {}, {"Bicep_Femoris_Short"}},
      {"m_sartorius", {"sar_r"}, {}, {"Sartorius"}},
      {"m_adductor_longus", {"add_long_r"}, {}, {"Adductor_Longus"}},
      {"m_adductor_brevis", {"add_brev_r"}, {}, {"Adductor_Brevis"}},
      {"m_adductor_magnus", {"add_mag1_r", "add_mag2_r", "add_mag3_r"}, {}, {"Adductor_Magnus"}},
      {"m_tensor_fasciae_latae", {"tfl_r"}, {}, {"Tensor_Fascia_Lata"}},
      {"m_pectineus", {"pect_r"}, {}, {"Pectineus"}},
      {"m_gracilis", {"grac_r"}, {}, {"Gracilis"}},
      {"m_iliacus", {"iliacus_r"}, {}, {"iliacus"}},
      {"m_psoas_major", {"psoas_r"}, {}, {"Psoas_Major"}},
      {"m_psoas_minor", {}, {}, {"Psoas_Minor"}},
      {"m_quadratus_femoris", {"quad_fem_r"}, {}, {"Quadratus_Femoris"}},
      {"m_piriformis", {"peri_r"}, {}, {"Piriformis"}},
      {"m_rectus_femoris", {"rect_fem_r"}, {}, {"Rectus_Femoris"}},
      {"m_vastus_medialis", {"vas_med_r"}, {}, {"Vastus_Medialis"}},
      {"m_vastus_intermedius", {"vas_int_r"}, {}, {"Vastus_Intermedius"}},
      {"m_vastus_lateralis", {"vas_lat_r"}, {}, {"Vastus_Lateralis"}},
      {"m_gastrocnemius_caput_mediale", {"med_gas_r"}, {}, {"Gastrocnemius_Medial_Head"}},
      {"m_gastrocnemius_caput_laterale", {"lat_gas_r"}, {}, {"Gastrocnemius_Lateral_Head"}},
      {"m_soleus", {"soleus_r"}, {}, {"Soleus"}},
      {"m_tibialis_posterior", {"tib_post_r"}, {}, {"Tibialis_Posterior"}},
      {"m_flexor_digitorum_longus", {"flex_dig_r"}, {}, {"Flexor_Digitorum_Longus"}},
      {"m_flexor_hallucis_longus", {"flex_hal_r"}, {}, {"Flexor_Hallucis"}},
      {"m_tibialis_anterior", {"tib_ant_r"}, {}, {"Tibialis_Anterior"}},
      {"m_fibularis_brevis", {"per_brev_r"}, {}, {"Peroneus_Brevis"}},
      {"m_fibularis_longus", {"per_long_r"}, {}, {"Peroneus_Longus"}},
      {"m_extensor_digitorum_longus", {"ext_dig_r"}, {}, {"Extensor_Digitorum_Longus"}},
      {"m_extensor_hallucis_longus", {"ext_hal_r"}, {}, {"Extensor_Hallucis_Longus"}},
      {"m_obliquus_internus_abdominis", {"intobl_r"}, {}, {}},
      {"m_obliquus_externus_abdominis", {"extobl_r"}, {}, {}},
      {"m_triceps_brachii_caput_longum", {}, {"TRIlong"}, {}},
      {"m_triceps_brachii_caput_laterale", {}, {"TRIlat"}, {}},
      {"m_triceps_brachii_caput_mediale", {}, {"TRImed"}, {}},
      {"m_biceps_brachii_caput_longum", {}, {"BIClong"}, {}},
      {"m_biceps_brachii_caput_breve", {}, {"BICshort"}, {}},
      {"m_brachialis", {}, {"BRA"}, {}},
  };
  int compared = 0;
  double lo = 1e9, hi = 0;
  std::string lo_what, hi_what;
  auto check = [&](const std::string& ours, double f, const char* source,
                   const std::vector<const char*>& names,
                   const std::map<std::string, double>& table) {
    if (names.empty()) return;
    double theirs = 0;
    for (const char* n : names) {
      const auto it = table.find(n);
      ASSERT_NE(it, table.end()) << source << " has no " << n;
      theirs += it->second;
    }
    const double ratio = f / theirs;
    std::printf("  %-34s %7.0f N   %-8s %7.0f N   ratio %.2f\n", ours.c_str(), f, source, theirs,
                ratio);
    ++compared;
    if (ours == "m_biceps_femoris_caput_breve" && std::string(source) == "gait2392") {
      EXPECT_GT(ratio, 0.3);  // the documented exception (Delp 1990's high value)
      return;
    }
    if (ratio < lo) {
      lo = ratio;
      lo_what = ours + " vs " + source;
    }
    if (ratio > hi) {
      hi = ratio;
      hi_what = ours + " vs " + source;
    }
    EXPECT_GT(ratio, 0.5) << ours << " vs " << source;
    EXPECT_LT(ratio, 2.0) << ours << " vs " << source;
  };
  for (const Match& m : matches) {
    const double f = ourForce(m.ours);
    ASSERT_GT(f, 0) << m.ours;
    check(m.ours, f, "gait2392", m.gait2392, g);
    check(m.ours, f, "arm26", m.arm26, a);
    std::vector<const char*> ms;
    for (const char* n : m.mass)
      if (!placeholder.count(n)) ms.push_back(n);
    check(m.ours, f, "MASS", ms, mass);
  }
  // Erector spinae: gait2392's ercspn_r is one lumbar actuator for iliocostalis lumborum and
  // longissimus thoracis.
  {
    const double f = ourForce("m_iliocostalis_lumborum") + ourForce("m_longissimus_thoracis");
    check("iliocostalis+longissimus (ES)", f, "gait2392", {"ercspn_r"}, g);
  }
  std::printf(
      "human53: %d F_max comparisons; ratio ours/theirs in [%.2f (%s), %.2f (%s)] "
      "(excluding the one exception)\n",
      compared, lo, lo_what.c_str(), hi, hi_what.c_str());
  EXPECT_GE(compared, 60);
}

// ---------------------------------------------------------------------------------------
// MASS oracle for the trunk and the elbow (mass_human.xml + mass_muscle284.xml, read here).
// MASS's frame: x to the subject's left, y up, z forward; waypoints are world positions at
// its rest pose (a T-pose). The moment arm of a MASS muscle about a joint axis a (world)
// is -dL/dtheta with the joint's child subtree rotated about a through the joint centre
// (central differences). Matching joints: MASS "ForeArmR" revolute (axis +y, flexion +) vs
// our elbow_r.wz (flexion +); MASS "Spine" (pelvis -> lumbar; 0.134 m above its hip centres)
// vs our L4_L5 (0.156 m above ours), MASS "Torso" (0.242 m) vs our L2_L3 (0.228 m), about the
// mediolateral axis (our +Z = MASS -x: extension +) and the anteroposterior axis (our +X =
// MASS +z: bending to the right +). Our moment arms: links balanced (MomentArms), averaged
// over a muscle's wires that span the joint; MASS's averaged over its units that cross it.
struct MassModel {
  std::map<std::string, std::string> parent;
  std::map<std::string, Vec3> joint;  // child body -> joint centre (world, rest pose)
  struct Unit {
    std::string name;
    std::vector<std::pair<std::string, Vec3>> points;
  };
  std::vector<Unit> units;
  explicit MassModel(const std::string& dir) {
    tinyxml2::XMLDocument sk, mu;
    if (sk.LoadFile((dir + "/mass_human.xml").c_str()) != tinyxml2::XML_SUCCESS ||
        mu.LoadFile((dir + "/mass_muscle284.xml").c_str()) != tinyxml2::XML_SUCCESS)
      throw std::runtime_error("cannot read the MASS files in " + dir);
    auto vec = [](const char* t) {
      std::istringstream s(t ? t : "");
      Vec3 v;
      s >> v.x() >> v.y() >> v.z();
      return v;
    };
    for (const auto* n = sk.RootElement()->FirstChildElement("Node"); n;
         n = n->NextSiblingElement("Node")) {
      parent[n->Attribute("name")] = n->Attribute("parent");
      joint[n->Attribute("name")] = vec(n->FirstChildElement("Joint")
                                            ->FirstChildElement("Transformation")
                                            ->Attribute("translation"));
    }
    for (const auto* u = mu.RootElement()->FirstChildElement("Unit"); u;
         u = u->NextSiblingElement("Unit")) {
      Unit x{u->Attribute("name"), {}};
      for (const auto* w = u->FirstChildElement("Waypoint"); w;
           w = w->NextSiblingElement("Waypoint"))
        x.points.push_back({w->Attribute("body"), vec(w->Attribute("p"))});
      units.push_back(x);
    }
  }
  bool below(std::string body, const std::string& joint_child) const {
    for (; body != "None" && parent.count(body); body = parent.at(body))
      if (body == joint_child) return true;
    return false;
  }
  double length(const Unit& u, const std::string& child, const Vec3& axis, double theta) const {
    const Mat3 R = Eigen::AngleAxisd(theta, axis.normalized()).toRotationMatrix();
    const Vec3 c = joint.at(child);
    double L = 0;
    for (size_t i = 0; i + 1 < u.points.size(); ++i) {
      auto at = [&](size_t k) {
        const auto& [b, p] = u.points[k];
        return below(b, child) ? Vec3(c + R * (p - c)) : p;
      };
      L += (at(i + 1) - at(i)).norm();
    }
    return L;
  }
  /// Mean moment arm over the right-side units R_<base>[digits] that cross the joint.
  double momentArm(const std::string& base, const std::string& child, const Vec3& axis,
                   int* n) const {
    double sum = 0;
    *n = 0;
    for (const Unit& u : units) {
      if (u.name.rfind("R_" + base, 0) != 0) continue;
      const std::string rest = u.name.substr(2 + base.size());
      if (rest.find_first_not_of("0123456789") != std::string::npos) continue;
      bool in = false, out = false;
      for (const auto& p : u.points) (below(p.first, child) ? in : out) = true;
      if (!in || !out) continue;
      const double h = 1e-5;
      sum += -(length(u, child, axis, h) - length(u, child, axis, -h)) / (2 * h);
      ++*n;
    }
    return *n ? sum / *n : 0;
  }
};

TEST(Human53, MomentArmsAgreeWithMassForTrunkAndElbow) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const MassModel mass(data + "/mocap_kick/mass_snu");
  SomatoSystem sys(human());
  const Topology& t = sys.topology();
  MomentArms arms(sys);
  MomentArmsWorkspace arms_ws(arms);
  MomentArmOptions fixed_opt;
  fixed_opt.virtual_links = VirtualLinkMode::Fixed;
  MomentArms fixed(sys, fixed_opt);
  MomentArmsWorkspace fixed_ws(fixed);
  const WirePaths& paths = arms.paths();
  struct Pair {
    const char* mass;
    const char* ours;
    const char* child;
    Vec3 axis;
    const char* coordinate;
  };
  const Vec3 flex_elbow(0, 1, 0), ml(-1, 0, 0), ap(0, 0, 1);
  const Pair pairs[] = {
      {"Bicep_Brachii_Long_Head",
       "m_biceps_brachii_caput_longum+t_biceps_brachii_r+t_biceps_brachii_radius_r", "ForeArmR",
       flex_elbow, "elbow_r.rz"},
      {"Bicep_Brachii_Short_Head",
       "m_biceps_brachii_caput_breve+t_biceps_brachii_r+t_biceps_brachii_radius_r", "ForeArmR",
       flex_elbow, "elbow_r.rz"},
      {"Brachialis", "m_brachialis", "ForeArmR", flex_elbow, "elbow_r.rz"},
      {"Brachioradialis", "m_brachioradialis", "ForeArmR", flex_elbow, "elbow_r.rz"},
      {"Extensor_Carpi_Radialis_Longus", "m_extensor_carpi_radialis_longus", "ForeArmR", flex_elbow,
       "elbow_r.rz"},
      {"Triceps_Long_Head", "m_triceps_brachii_caput_longum+t_triceps_brachii_r", "ForeArmR",
       flex_elbow, "elbow_r.rz"},
      {"Triceps_Lateral_Head", "m_triceps_brachii_caput_laterale+t_triceps_brachii_r", "ForeArmR",
       flex_elbow, "elbow_r.rz"},
      {"Triceps_Medial_Head", "m_triceps_brachii_caput_mediale+t_triceps_brachii_r", "ForeArmR",
       flex_elbow, "elbow_r.rz"},
      {"Anconeous", "m_anconeus", "ForeArmR", flex_elbow, "elbow_r.rz"},
      {"Rectus_Abdominis", "m_rectus_abdominis", "Spine", ml, "L4_L5.rz"},
      {"iliocostalis", "m_iliocostalis_lumborum", "Spine", ml, "L4_L5.rz"},
      {"Longissimus_Thoracis", "m_longissimus_thoracis", "Spine", ml, "L4_L5.rz"},
      {"Multifidus", "m_multifidus_lumborum", "Spine", ml, "L4_L5.rz"},
      {"Quadratus_Lumborum", "m_quadratus_lumborum", "Spine", ap, "L4_L5.rx"},
      {"iliocostalis", "m_iliocostalis_lumborum", "Spine", ap, "L4_L5.rx"},
      {"Longissimus_Thoracis", "m_longissimus_thoracis", "Spine", ap, "L4_L5.rx"},
      {"Rectus_Abdominis", "m_rectus_abdominis", "Torso", ml, "L2_L3.rz"},
      {"iliocostalis", "m_iliocostalis_lumborum", "Torso", ml, "L2_L3.rz"},
      {"Longissimus_Thoracis", "m_longissimus_thoracis", "Torso", ml, "L2_L3.rz"},
      {"Quadratus_Lumborum", "m_quadratus_lumborum", "Torso", ap, "L2_L3.rx"},
      {"iliocostalis", "m_iliocostalis_lumborum", "Torso", ap, "L2_L3.rx"},
  };
  const Eigen::VectorXd q0 = defaultCoordinates(human(), t);
  int compared = 0;
  double lo = 1e9, hi = 0;
  for (const Pair& p : pairs) {
    const int c = t.findCoordinate(p.coordinate);
    ASSERT_GE(c, 0) << p.coordinate;
    arms.compute(q0, c, arms_ws);
    ASSERT_TRUE(arms_ws.status().ok()) << arms_ws.status().status.message;
    const int dof =
        t.findDof(std::string(p.coordinate).substr(0, std::string(p.coordinate).size() - 2) + "w" +
                  std::string(p.coordinate).substr(std::string(p.coordinate).size() - 1));
    // "muscle+tendon+...": the muscle-tendon unit through virtual links, compared as a
    // via-point path like MASS's (one path from origin to insertion): the links held as
    // via-points (Fixed), the muscle's mean plus the tendons' moment arms. (With the links
    // balanced a furcated unit's moment arm also depends on how the split shares the tension
    // -- at the neutral pose only the balance's 1 N pretensions -- which MASS has no notion of.)
    std::vector<std::string> unit;
    {
      std::stringstream ss(p.ours);
      for (std::string x; std::getline(ss, x, '+');) unit.push_back(x);
    }
    fixed.compute(q0, c, fixed_ws);
    const MomentArmsWorkspace& src = unit.size() > 1 ? fixed_ws : arms_ws;
    double tendons = 0;
    for (size_t k = 1; k < unit.size(); ++k) {
      const auto it = std::find(paths.names().begin(), paths.names().end(), unit[k]);
      ASSERT_NE(it, paths.names().end()) << unit[k];
      tendons += src.moment_arm_m()[it - paths.names().begin()];
    }
    double ours = 0;
    int n_ours = 0;
    for (int i = 0; i < paths.size(); ++i) {
      const std::string& name = paths.names()[i];
      if (!isPartOf(name, unit[0])) continue;
      const std::vector<int> d = paths.dofsOf(i);
      // Spans the joint (directly, or through a virtual link the balance moves).
      if (unit.size() == 1 && std::find(d.begin(), d.end(), dof) == d.end() &&
          src.moment_arm_m()[i] == 0)
        continue;
      ours += src.moment_arm_m()[i];
      ++n_ours;
    }
    int n_mass = 0;
    const double theirs = mass.momentArm(p.mass, p.child, p.axis, &n_mass);
    ASSERT_GT(n_ours, 0) << p.ours << " " << p.coordinate;
    ASSERT_GT(n_mass, 0) << p.mass << " " << p.child;
    ours = ours / n_ours + tendons;
    const double ratio = ours / theirs;
    std::printf("  %-34.34s %-9s ours %6.1f mm (%d)   MASS %-26s %6.1f mm (%d)  ratio %.2f\n",
                p.ours, p.coordinate, 1e3 * ours, n_ours, p.mass, 1e3 * theirs, n_mass, ratio);
    EXPECT_GT(ratio, 0.5) << p.ours << " vs MASS " << p.mass << " about " << p.coordinate;
    EXPECT_LT(ratio, 2.0) << p.ours << " vs MASS " << p.mass << " about " << p.coordinate;
    lo = std::min(lo, ratio);
    hi = std::max(hi, ratio);
    ++compared;
  }
  std::printf("human53: %d moment-arm comparisons with MASS, ratio ours/MASS in [%.2f, %.2f]\n",
              compared, lo, hi);
  EXPECT_GE(compared, 20);
}

}  // namespace human53_test
}  // namespace somato
