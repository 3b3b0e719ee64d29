// Tests of core/src/model/model_tables.cpp on small hand-written table sets: the numbers it derives
// (masses from segment shares, inertias from radii of gyration, joint frames from neutral
// world positions, fans, PCSA forces, neutral slack lengths), the mirrored left side, the
// XML text, and errors that name file:line.
#include <somato/core/model/model_tables.h>
#include <somato/core/model/model_xml.h>

#include "test_support.h"

#include <cmath>
#include <fstream>

namespace somato {
namespace model_tables_test {

void write(const std::string& dir, const std::string& file, const std::string& text) {
  std::ofstream(dir + "/" + file) << text;
}

/// A trunk (free) with a right arm of two links; one fan muscle, a tendon, a ligament, a
/// cartilage, a virtual link and markers.
std::string tables(const std::string& name) {
  const std::string dir = test::tempDir(name);
  write(dir, "model.tsv",
        "name mini\ndescription two\ndescription lines\nmass_kg 80\nspecific_tension_Pa 500000\n"
        "ligament_slack_ratio 1.1\ndefaults muscle stiffness=1000 damping=10\n");
  write(dir, "segments.tsv", "trunk 50  # percent\narm 5\nA 10\nB 20\n");
  write(dir, "bodies.tsv",
        "# name joint type parent origin_world region segment share com rg ranges_deg\n"
        "trunk  trunk  free  ground  0,1,0  trunk  trunk+A  0.5+1  0,0.1,0  0.15,0.2,0.15  -\n"
        "upper_r  shoulder_r  ball  trunk  0,1.4,0.2  arm_r  arm  0.6  0,-0.15,0  0.08,0.04,0.08  "
        "rx=-90:10,rz=-30:120\n"
        "lower_r  elbow_r  pin:0,0,1  upper_r  0,1.1,0.2  arm_r  arm  0.4  0,-0.12,0  "
        "0.07,0.03,0.07  angle=0:140\n");
  write(dir, "bones.tsv", "trunk sternum\nupper_r humerus_r\nlower_r ulna_r radius_r\n");
  write(dir, "geometry.tsv",
        "trunk ellipsoid 0.1,0.2,0.15 0,0.1,0\nupper_r capsule 0.02,0.13 0,-0.15,0\n");
  write(dir, "virtual_links.tsv", "vl_junction_r upper_r 0.03,-0.2,0\n");
  write(dir, "markers.tsv",
        "RSHO upper_r 0,0.02,0.03 no\nRFHD trunk 0.1,0.5,0.05 yes\nCLAV trunk 0.1,0.4,0 no\n");
  write(dir, "wires_a.tsv",
        "muscle m_flexor_r parts=3 pcsa_cm2=6 trunk:0.05,0.4,0.1~0.05,0.4,0.2 vl_junction_r:0,0,0  "
        "# fan\n"
        "tendon t_flexor_r muscle=m_flexor_2_r vl_junction_r:0,0,0 lower_r:0.03,-0.04,0\n"
        "ligament lig_r upper_r:0,-0.28,0.04 lower_r:0,-0.02,0.03\n"
        "cartilage c_mid k=1e5 area_m2=2e-4 trunk:0,0.35,0.15 upper_r:0,0.03,-0.03\n");
  return dir;
}

TEST(ModelTables, DerivesMassesFramesFansForcesAndSlackLengths) {
  const Model m = generateModelFromTables(tables("tables_ok"));
  EXPECT_EQ(m.name, "mini");
  EXPECT_EQ(m.description, "two\nlines");
  ASSERT_EQ(m.bodies.size(), 5u);  // trunk, upper_r, lower_r, upper_l, lower_l
  EXPECT_DOUBLE_EQ(m.bodies[0].mass_kg, 80 * 0.5 * 0.5 + 80 * 0.1);
  EXPECT_DOUBLE_EQ(m.bodies[1].mass_kg, 80 * 0.05 * 0.6);
  EXPECT_DOUBLE_EQ(m.bodies[1].inertia_com_B_kgm2(0, 0), m.bodies[1].mass_kg * 0.08 * 0.08);
  EXPECT_DOUBLE_EQ(m.bodies[1].inertia_com_B_kgm2(1, 1), m.bodies[1].mass_kg * 0.04 * 0.04);
  EXPECT_EQ(m.bodies[2].bones, (std::vector<std::string>{"ulna_r", "radius_r"}));
  const Joint& shoulder = m.joints[m.findJoint("shoulder_r")];
  EXPECT_LT((shoulder.parent_frame.position_m - Vec3(0, 0.4, 0.2)).norm(), 1e-15);
  const Joint& elbow = m.joints[m.findJoint("elbow_r")];
  EXPECT_EQ(elbow.type, JointType::Pin);
  EXPECT_LT((elbow.parent_frame.position_m - Vec3(0, -0.3, 0)).norm(), 1e-15);
  ASSERT_EQ(elbow.ranges.size(), 1u);
  EXPECT_NEAR(elbow.ranges[0].max, 140 * M_PI / 180, 1e-15);
  // Fan: three parts spread over the origin line, each a third of PCSA x specific tension.
  ASSERT_GE(m.findWire("m_flexor_3_r"), 0);
  const Wire& f1 = m.wires[m.findWire("m_flexor_1_r")];
  const Wire& f2 = m.wires[m.findWire("m_flexor_2_r")];
  const Wire& f3 = m.wires[m.findWire("m_flexor_3_r")];
  EXPECT_EQ(f1.points[0].position_m, Vec3(0.05, 0.4, 0.1));
  EXPECT_LT((f2.points[0].position_m - Vec3(0.05, 0.4, 0.15)).norm(), 1e-15);
  EXPECT_EQ(f3.points[0].position_m, Vec3(0.05, 0.4, 0.2));
  EXPECT_DOUBLE_EQ(*f1.max_isometric_force_N, 6e-4 * 5e5 / 3);
  // Slack = neutral length: the junction sits at upper_r origin (0,1.4,0.2) + (0.03,-0.2,0).
  EXPECT_NEAR(*f1.slack_length_m, (Vec3(0.03, 1.2, 0.2) - Vec3(0.05, 1.4, 0.1)).norm(), 1e-15);
  const Wire& lig = m.wires[m.findWire("lig_r")];
  EXPECT_NEAR(*lig.slack_length_m, 1.1 * (Vec3(0, 1.08, 0.23) - Vec3(0, 1.12, 0.24)).norm(), 1e-15);
  EXPECT_EQ(m.wires[m.findWire("t_flexor_r")].muscle, "m_flexor_2_r");
  const Cartilage& c = m.cartilages[0];
  EXPECT_NEAR(*c.rest_length_m, (Vec3(0, 1.35, 0.15) - Vec3(0, 1.43, 0.17)).norm(), 1e-15);
  EXPECT_EQ(c.contact_area_m2, 2e-4);
  // Left side mirrored: bodies, joints, the virtual link, wires, markers (RSHO on a right
  // body; RFHD because mirror=yes), and names inside references.
  EXPECT_GE(m.findBody("lower_l"), 0);
  EXPECT_EQ(m.joints[m.findJoint("shoulder_l")].parent_frame.position_m.z(),
            -shoulder.parent_frame.position_m.z());
  EXPECT_GE(m.findVirtualLink("vl_junction_l"), 0);
  EXPECT_EQ(m.wires[m.findWire("t_flexor_l")].muscle, "m_flexor_2_l");
  EXPECT_GE(m.findMarker("LSHO"), 0);
  EXPECT_GE(m.findMarker("LFHD"), 0);
  EXPECT_EQ(m.findMarker("LLAV"), -1);
  EXPECT_EQ(m.markers.size(), 5u);
  EXPECT_EQ(m.muscle_defaults.stiffness_N_per_m, 1000.0);
  EXPECT_TRUE(validate(m).empty());
}

TEST(ModelTables, FailureLoadsOnRowsAndDefaults) {
  const std::string dir = tables("tables_failure");
  write(dir, "model.tsv",
        "name mini\ndescription d\nmass_kg 80\nspecific_tension_Pa 500000\n"
        "ligament_slack_ratio 1.1\ndefaults ligament stiffness=1e5 failure_N=900\n");
  write(dir, "wires_a.tsv",
        "muscle m_flexor_r parts=2 pcsa_cm2=6 failure_N=3000 trunk:0.05,0.4,0.1~0.05,0.4,0.2 "
        "upper_r:0,-0.1,0\n"
        "ligament lig_r failure_N=2160 upper_r:0,-0.28,0.04 lower_r:0,-0.02,0.03\n"
        "ligament lig_plain_r upper_r:0,-0.28,0.05 lower_r:0,-0.02,0.04\n"
        "cartilage c_mid k=1e5 area_m2=2e-4 failure_N=5e3 trunk:0,0.35,0.15 upper_r:0,0.03,-0.03\n");
  const Model m = generateModelFromTables(dir);
  EXPECT_EQ(m.ligament_defaults.failure_load_N, 900.0);
  EXPECT_EQ(m.wires[m.findWire("m_flexor_1_r")].failure_load_N, 1500.0);  // shared by 2 parts
  EXPECT_EQ(m.wires[m.findWire("lig_r")].failure_load_N, 2160.0);
  EXPECT_EQ(m.wires[m.findWire("lig_l")].failure_load_N, 2160.0);  // mirrored
  EXPECT_FALSE(m.wires[m.findWire("lig_plain_r")].failure_load_N);
  EXPECT_EQ(m.cartilages[0].failure_load_N, 5e3);
  write(dir, "header.txt", "  mini\n");
  const Model again = parseModel(generateModelXml(dir), "mini.xml");
  EXPECT_EQ(again.wires[again.findWire("lig_r")].failure_load_N, 2160.0);
  EXPECT_EQ(again.ligament_defaults.failure_load_N, 900.0);
  write(dir, "wires_a.tsv",
        "ligament lig_r failure_N=strong upper_r:0,-0.28,0.04 lower_r:0,-0.02,0.03\n");
  EXPECT_THROW(generateModelFromTables(dir), InputError);
}

TEST(ModelTables, XmlTextStartsWithTheHeaderCommentAndReadsBack) {
  const std::string dir = tables("tables_xml");
  write(dir, "header.txt", "  mini: where the numbers come from\n");
  const std::string xml = generateModelXml(dir);
  EXPECT_EQ(xml.rfind("<!--\n  mini: where the numbers come from\n-->\n<somato_model", 0), 0u);
  EXPECT_EQ(xml, generateModelXml(dir));  // deterministic
  const Model m = parseModel(xml, "mini.xml");
  EXPECT_EQ(writeModel(m), writeModel(generateModelFromTables(dir)));
  write(dir, "header.txt", "a -- b\n");
  EXPECT_THROW(generateModelXml(dir), std::runtime_error);
}

std::vector<Diagnostic> problemsOf(const std::string& dir) {
  try {
    generateModelFromTables(dir);
  } catch (const InputError& e) {
    return e.problems();
  }
  return {};
}

/// True if a problem is at `line` of a file whose path ends in `file` and contains `text`.
bool hasProblemAt(const std::vector<Diagnostic>& p, const std::string& file, int line,
                  const std::string& text) {
  for (const Diagnostic& d : p)
    if (d.file.size() >= file.size() &&
        d.file.compare(d.file.size() - file.size(), file.size(), file) == 0 && d.line == line &&
        d.str().find(text) != std::string::npos)
      return true;
  return false;
}

TEST(ModelTables, ErrorsNameTheFileAndLine) {
  const std::string dir = tables("tables_bad");
  write(dir, "wires_a.tsv",
        "muscle m_a_r pcsa_cm2=6 trunk:0,0.4,0.1 upper_r:0,-0.1,0\n"
        "muscle m_b_r pcsa_cm2=six trunk:0,0.4,0.1 upper_r:0,-0.1,0\n"
        "tendon t_c_r trunk:0,0.4,0.1 humerous_r:0,-0.1,0\n"
        "muscle m_d_r trunk:0,0.4 upper_r:0,-0.1,0\n"
        "sinew s_r trunk:0,0.4,0.1 upper_r:0,-0.1,0\n");
  write(dir, "segments.tsv", "trunk 50\narm 5\n");  // A and B gone: bodies.tsv line 2 is wrong
  const std::vector<Diagnostic> p = problemsOf(dir);
  auto has = [&](const std::string& file, int line, const std::string& text) {
    return hasProblemAt(p, file, line, text);
  };
  EXPECT_TRUE(has("bodies.tsv", 2, "unknown segment 'A'"));
  EXPECT_TRUE(has("wires_a.tsv", 2, "'six' is not a number"));
  EXPECT_TRUE(has("wires_a.tsv", 4, "expected 3 comma-separated numbers"));
  EXPECT_TRUE(has("wires_a.tsv", 4, "muscle needs pcsa_cm2"));
  EXPECT_TRUE(has("wires_a.tsv", 5, "unknown kind 'sinew'"));
  for (const Diagnostic& d : p) EXPECT_GT(d.line, 0) << d.str();
  // Table-level problems are reported; consistency problems (unknown body) come from
  // validate() once the tables parse, with the row's file:line.
  const std::string dir2 = tables("tables_bad2");
  write(dir2, "wires_a.tsv", "tendon t_c_r trunk:0,0.4,0.1 humerous_r:0,-0.1,0\n");
  const std::vector<Diagnostic> q = problemsOf(dir2);
  ASSERT_FALSE(q.empty());
  bool found = false;
  for (const Diagnostic& d : q)
    found |= d.line == 1 && d.file.find("wires_a.tsv") != std::string::npos &&
             d.message.find("humerous_r") != std::string::npos;
  EXPECT_TRUE(found) << q[0].str();
  // A missing table is named.
  const std::string dir3 = test::tempDir("tables_missing");
  const std::vector<Diagnostic> r = problemsOf(dir3);
  ASSERT_FALSE(r.empty());
  EXPECT_NE(r[0].str().find("model.tsv"), std::string::npos);
}

TEST(ModelTables, ContactPointsAreReadAndMirrored) {
  const std::string dir = tables("tables_contacts");
  write(dir, "contacts.tsv",
        "# name body pos\nknuckle_r lower_r 0.01,-0.25,0.02  # landmark\nrump trunk -0.1,-0.1,0\n");
  const Model m = generateModelFromTables(dir);
  ASSERT_EQ(m.contact_points.size(), 3u);  // knuckle_r, rump, then the mirrored knuckle_l
  EXPECT_EQ(m.contact_points[0].name, "knuckle_r");
  EXPECT_EQ(m.contact_points[0].position_m, Vec3(0.01, -0.25, 0.02));
  EXPECT_EQ(m.contact_points[0].where.line, 2);
  EXPECT_EQ(m.contact_points[1].name, "rump");
  EXPECT_EQ(m.contact_points[2].name, "knuckle_l");
  EXPECT_EQ(m.contact_points[2].body, "lower_l");
  EXPECT_EQ(m.contact_points[2].position_m, Vec3(0.01, -0.25, -0.02));
  // Errors name the row.
  write(dir, "contacts.tsv", "a_r lower_r 0,x,0\nb_r lower_l 0,0,0\nc_r lower_r\nd_r elbow_r 0,0,0\n");
  const std::vector<Diagnostic> p = problemsOf(dir);
  auto has = [&](int line, const std::string& text) {
    return hasProblemAt(p, "contacts.tsv", line, text);
  };
  EXPECT_TRUE(has(1, "'x' is not a number"));
  EXPECT_TRUE(has(2, "made by mirroring the right side"));
  EXPECT_TRUE(has(3, "expected 3 columns"));
  write(dir, "contacts.tsv", "d_r elbow_r 0,0,0\n");  // unknown body: validate(), same row
  const std::vector<Diagnostic> q = problemsOf(dir);
  EXPECT_TRUE(hasProblemAt(q, "contacts.tsv", 1, "unknown body 'elbow_r'"))
      << (q.empty() ? std::string("no problem") : q[0].str());
}

TEST(ModelTables, JointLimitsAreReadInDegreesAndMirrored) {
  const std::string dir = tables("tables_limits");
  write(dir, "joint_limits.tsv",
        "# joint sequence angle name range coupled\n"
        "shoulder_r ZXY 1 flexion -30:120 -\n"
        "shoulder_r ZXY 2 adduction -90:10 -\n"
        "shoulder_r ZXY 3 axial_rotation - q1=0:-40:20,90:-80:60\n"
        "shoulder_r source Somebody 2020\n");
  const Model m = generateModelFromTables(dir);
  ASSERT_EQ(m.joint_limits.size(), 2u);
  const double deg = M_PI / 180;
  const JointLimit& r = m.joint_limits[m.findJointLimit("shoulder_r")];
  EXPECT_EQ(r.sequence, "ZXY");
  EXPECT_EQ(r.source, "Somebody 2020");
  EXPECT_EQ(r.where.line, 2);
  ASSERT_EQ(r.ranges.size(), 3u);
  EXPECT_NEAR(r.ranges[1].min_rad, -90 * deg, 1e-15);
  EXPECT_FALSE(std::isfinite(r.ranges[2].min_rad));
  ASSERT_EQ(r.couplings.size(), 1u);
  EXPECT_EQ(r.couplings[0].by, 0);
  EXPECT_NEAR(r.couplings[0].max_rad[1], 60 * deg, 1e-15);
  // Left: Z angles keep their sign, X and Y angles change it (min and max swap).
  const JointLimit& l = m.joint_limits[m.findJointLimit("shoulder_l")];
  EXPECT_EQ(l.ranges[0].min_rad, r.ranges[0].min_rad);
  EXPECT_EQ(l.ranges[1].min_rad, -r.ranges[1].max_rad);
  EXPECT_EQ(l.ranges[1].max_rad, -r.ranges[1].min_rad);
  EXPECT_EQ(l.couplings[0].by_rad, r.couplings[0].by_rad);  // q1 is about Z
  EXPECT_EQ(l.couplings[0].min_rad[1], -r.couplings[0].max_rad[1]);
  EXPECT_EQ(l.couplings[0].max_rad[0], -r.couplings[0].min_rad[0]);
  EXPECT_TRUE(validate(m).empty());
  // The XML text carries them and reads back to the same text.
  const std::string xml = writeModel(m);
  EXPECT_NE(xml.find("<joint_limit joint=\"shoulder_l\" sequence=\"ZXY\""), std::string::npos);
  EXPECT_EQ(writeModel(parseModel(xml, "mini.xml")), xml);

  // Errors name the table and line.
  write(dir, "joint_limits.tsv",
        "shoulder_r ZXY 4 flexion -30:120 -\n"
        "shoulder_r XYZ 1 flexion -30 -\n"
        "shoulder_r ZXY 3 axial_rotation - q4=0:1:2\n"
        "shoulder_r ZXY 3 axial_rotation - q1=0:1\n"
        "elbow_x ZXY 1 flexion 0:10 -\n");
  const std::vector<Diagnostic> p = problemsOf(dir);
  auto has = [&](int line, const std::string& text) {
    for (const Diagnostic& d : p)
      if (d.file.find("joint_limits.tsv") != std::string::npos && d.line == line &&
          d.str().find(text) != std::string::npos)
        return true;
    return false;
  };
  std::string all;
  for (const Diagnostic& d : p) all += d.str() + "\n";
  EXPECT_TRUE(has(1, "angle '4' is not 1, 2 or 3")) << all;
  EXPECT_TRUE(has(2, "sequence 'XYZ' differs from the joint's first row ('ZXY')")) << all;
  EXPECT_TRUE(has(2, "range '-30' is not min:max")) << all;
  EXPECT_TRUE(has(3, "coupled 'q4=0:1:2' is not qN=by:min:max")) << all;
  EXPECT_TRUE(has(4, "coupled point '0:1' is not by:min:max")) << all;
  // An unknown joint is found by validate(), at the row that introduced the limit.
  write(dir, "joint_limits.tsv", "elbow_x ZXY 1 flexion 0:10 -\n");
  const std::vector<Diagnostic> q = problemsOf(dir);
  ASSERT_EQ(q.size(), 1u);
  EXPECT_EQ(q[0].line, 1);
  EXPECT_NE(q[0].str().find("joint 'elbow_x' is not in the model"), std::string::npos)
      << q[0].str();
}

}  // namespace model_tables_test
}  // namespace somato
