// Tests of the `somato` program (tools/*.cpp): runs the built binary as a user would.
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>

#include "test_support.h"

#include <fstream>
#include <sstream>

namespace somato {
namespace cli_test {

using test::modelPath;
using test::readFile;
using test::run;

std::string bin() { return test::somatoBinary(); }

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  std::string f;
  while (std::getline(s, f, ',')) out.push_back(f);
  return out;
}

TEST(Cli, HelpAndUsageErrors) {
  std::string out;
  EXPECT_EQ(run(bin() + " --help", &out), 0);
  EXPECT_NE(out.find("kinematics"), std::string::npos);
  EXPECT_EQ(run(bin() + " frobnicate", &out), 2);
  EXPECT_NE(out.find("unknown command 'frobnicate'"), std::string::npos) << out;
  EXPECT_EQ(run(bin() + " kinematics --model x.xml --bogus 1", &out), 2);
  EXPECT_NE(out.find("unknown option --bogus"), std::string::npos) << out;
  EXPECT_EQ(run(bin() + " kinematics --pose p.sto --out d", &out), 2);
  EXPECT_NE(out.find("--model"), std::string::npos) << out;
}

TEST(Cli, ModelInfoPrintsTable1Layout) {
  const Model m = loadModel(modelPath("arm_biceps.xml"));
  const Topology t = buildTopology(m);
  std::string out;
  ASSERT_EQ(run(bin() + " model info " + modelPath("arm_biceps.xml"), &out), 0) << out;
  auto value = [&](const std::string& item) {
    const size_t p = out.find("| " + item);
    EXPECT_NE(p, std::string::npos) << item << "\n" << out;
    const size_t bar = out.find('|', p + 2);
    return out.substr(bar + 1, out.find('|', bar + 1) - bar - 1);
  };
  int muscles = 0;
  for (const Wire& w : m.wires) muscles += w.kind == WireKind::Muscle;
  EXPECT_EQ(std::stoi(value("total DOF N_G")), t.ndof);
  EXPECT_EQ(std::stoi(value("muscle wires N_m")), muscles);
  EXPECT_EQ(std::stoi(value("all wires N_l")), int(m.wires.size() + m.cartilages.size()));
  EXPECT_EQ(std::stoi(value("virtual links n_VL")), int(m.virtual_links.size()));
}

TEST(Cli, ModelCheckReportsEveryProblemWithFileAndLine) {
  const std::string dir = test::tempDir("cli_check");
  const std::string bad = dir + "/bad.xml";
  std::ofstream(bad)
      << "<somato_model version=\"1\" name=\"bad\">\n"
         "  <body name=\"humerus\" mass=\"2\" inertia=\"0.01 0.01 0.01\"/>\n"
         "  <joint name=\"shoulder\" type=\"ball\" parent=\"ground\" child=\"humerus\"/>\n"
         "  <wire name=\"biceps_long\" kind=\"muscle\">\n"
         "    <point body=\"ground\" pos=\"0 0 0\"/>\n"
         "    <point body=\"humerous\" pos=\"0 -0.2 0\"/>\n"
         "  </wire>\n"
         "  <body name=\"ulna\" mass=\"-1\" inertia=\"0.01 0.01 0.01\"/>\n"
         "</somato_model>\n";
  std::string out;
  EXPECT_EQ(run(bin() + " model check " + bad, &out), 1);
  EXPECT_NE(out.find(bad + ":4: element 'wire' name='biceps_long'"), std::string::npos) << out;
  EXPECT_NE(out.find("unknown body 'humerous'"), std::string::npos) << out;
  EXPECT_NE(out.find(bad + ":8:"), std::string::npos) << out;  // negative mass, no joint
  EXPECT_EQ(run(bin() + " model check " + modelPath("leg_cartilage.xml"), &out), 0) << out;
  EXPECT_NE(out.find("ok"), std::string::npos);
  EXPECT_EQ(run(bin() + " model info " + bad, &out), 1);
  EXPECT_NE(out.find("humerous"), std::string::npos) << out;
}

TEST(Cli, ExportMjcfWritesAFile) {
  const std::string dir = test::tempDir("cli_mjcf");
  std::string out;
  ASSERT_EQ(
      run(bin() + " model export-mjcf " + modelPath("pectoralis.xml") + " --out " + dir + "/p.xml",
          &out),
      0)
      << out;
  const std::string xml = readFile(dir + "/p.xml");
  EXPECT_NE(xml.find("<mujoco"), std::string::npos);
  EXPECT_NE(xml.find("<spatial"), std::string::npos);
}

// motion synth -> kinematics: files, labels, exact numbers, and l̇ consistent with the lengths
// (virtual links fixed: smooth lengths; balanced links: tests/tools/test_cmd_kinematics.cpp).
TEST(Cli, MotionSynthThenKinematics) {
  const std::string dir = test::tempDir("cli_kin");
  const std::string model = modelPath("arm_biceps.xml");
  std::string out;
  ASSERT_EQ(run(bin() + " motion synth --model " + model + " --duration 0.5 --rate 1000 --out " +
                    dir + "/q.sto --speeds-out " + dir + "/u.sto",
                &out),
            0)
      << out;
  ASSERT_EQ(run(bin() + " kinematics --model " + model + " --pose " + dir + "/q.sto --speeds " +
                    dir + "/u.sto --out " + dir + "/kin --virtual-links fixed",
                &out),
            0)
      << out;
  const Model m = loadModel(model);
  const Topology t = buildTopology(m);
  const Table q = readSto(dir + "/q.sto");
  const Table L = readSto(dir + "/kin/lengths.sto");
  const Table V = readSto(dir + "/kin/speeds.sto");
  ASSERT_EQ(q.rows(), 501);
  ASSERT_EQ(L.rows(), 501);
  ASSERT_EQ(V.rows(), 501);
  EXPECT_EQ(q.labels, t.coordinate_names);
  std::vector<std::string> names;
  for (const Wire& w : m.wires) names.push_back(w.name);
  for (const Cartilage& c : m.cartilages) names.push_back(c.name);
  EXPECT_EQ(L.labels, names);
  // The motion moves the wires, and the lengthening speeds (from the synthesised generalized
  // speeds through J) match central differences of the written lengths.
  double moved = 0, worst = 0, scale = 0;
  for (int f = 1; f + 1 < L.rows(); ++f)
    for (int i = 0; i < int(names.size()); ++i) {
      const double fd = (L.data(f + 1, i) - L.data(f - 1, i)) / (L.time_s[f + 1] - L.time_s[f - 1]);
      worst = std::max(worst, std::abs(fd - V.data(f, i)));
      scale = std::max(scale, std::abs(V.data(f, i)));
      moved = std::max(moved, std::abs(L.data(f, i) - L.data(0, i)));
    }
  EXPECT_GT(moved, 0.005);  // m
  EXPECT_GT(scale, 0.01);   // m/s
  EXPECT_LE(worst, 1e-4 * scale) << "worst |fd - ldot| " << worst;

  // jacobian.csv: header wire,<dof names>; one row per path.
  std::ifstream csv(dir + "/kin/jacobian.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<std::string> header = splitCsvLine(line);
  ASSERT_EQ(header.size(), size_t(t.ndof + 1));
  EXPECT_EQ(header[0], "wire");
  EXPECT_EQ(std::vector<std::string>(header.begin() + 1, header.end()), t.dof_names);
  int rows = 0;
  while (std::getline(csv, line))
    if (!line.empty()) {
      EXPECT_EQ(splitCsvLine(line)[0], names[rows]);
      ++rows;
    }
  EXPECT_EQ(rows, int(names.size()));
}

TEST(Cli, KinematicsRejectsUnknownColumnsAndMismatchedSpeeds) {
  const std::string dir = test::tempDir("cli_bad_pose");
  const std::string model = modelPath("arm_biceps.xml");
  std::ofstream(dir + "/p.sto") << "pose\nversion=1\nendheader\ntime\telbow.flexion\tshoulder.rx\n"
                                   "0\t0.1\t0.2\n";
  std::string out;
  EXPECT_EQ(
      run(bin() + " kinematics --model " + model + " --pose " + dir + "/p.sto --out " + dir + "/k",
          &out),
      1);
  EXPECT_NE(out.find("elbow.flexion"), std::string::npos) << out;
  EXPECT_NE(out.find(dir + "/p.sto"), std::string::npos) << out;
  // Speeds file with a different number of frames.
  ASSERT_EQ(run(bin() + " motion synth --model " + model + " --duration 0.1 --rate 100 --out " +
                    dir + "/q.sto --speeds-out " + dir + "/u.sto",
                &out),
            0);
  ASSERT_EQ(run(bin() + " motion synth --model " + model + " --duration 0.2 --rate 100 --out " +
                    dir + "/q2.sto",
                &out),
            0);
  EXPECT_EQ(run(bin() + " kinematics --model " + model + " --pose " + dir + "/q2.sto --speeds " +
                    dir + "/u.sto --out " + dir + "/k",
                &out),
            1);
  EXPECT_NE(out.find("frames"), std::string::npos) << out;
}

TEST(Cli, DigitsOption) {
  const std::string dir = test::tempDir("cli_digits");
  const std::string model = modelPath("pectoralis.xml");
  std::string out;
  ASSERT_EQ(run(bin() + " motion synth --model " + model + " --duration 0.02 --rate 100 --out " +
                    dir + "/q.sto",
                &out),
            0);
  ASSERT_EQ(run(bin() + " kinematics --model " + model + " --pose " + dir + "/q.sto --out " + dir +
                    "/k --digits 5",
                &out),
            0)
      << out;
  const Table L = readSto(dir + "/k/lengths.sto");
  const double v = L.data(0, 0);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.5g", v);
  EXPECT_EQ(std::stod(buf), v);  // exactly what 5 digits can hold
  EXPECT_EQ(run(bin() + " kinematics --model " + model + " --pose " + dir + "/q.sto --out " + dir +
                    "/k --digits 40",
                &out),
            2);
}

// kinematics also writes bodies.sto: the world pose of every body per frame, checked against
// the joint chain of arm_biceps.xml composed by hand (shoulder centre fixed in ground, joint
// frames without rotation: R_humerus = R(r_shoulder), R_ulna = R_humerus Rz(elbow)).
TEST(Cli, KinematicsWritesBodyWorldPoses) {
  const std::string dir = test::tempDir("cli_bodies");
  const std::string model = modelPath("arm_biceps.xml");
  std::string out;
  ASSERT_EQ(run(bin() + " motion synth --model " + model + " --duration 0.2 --rate 100 --out " +
                    dir + "/q.sto",
                &out),
            0)
      << out;
  ASSERT_EQ(run(bin() + " kinematics --model " + model + " --pose " + dir + "/q.sto --out " + dir +
                    "/kin",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("bodies.sto"), std::string::npos) << out;
  const Model m = loadModel(model);
  const Topology t = buildTopology(m);
  const Table q = readSto(dir + "/q.sto");
  const Table B = readSto(dir + "/kin/bodies.sto");
  ASSERT_EQ(B.rows(), q.rows());
  std::vector<std::string> labels;
  for (const Body& b : m.bodies)
    for (const char* c : {".px", ".py", ".pz", ".rx", ".ry", ".rz"}) labels.push_back(b.name + c);
  ASSERT_EQ(B.labels, labels);
  const Eigen::MatrixXd Q = poseCoordinatesFromTable(q, m, t, dir + "/q.sto");
  const int sh = t.findCoordinate("shoulder.rx"), el = t.findCoordinate("elbow.angle");
  double moved = 0;
  for (int f = 0; f < B.rows(); ++f) {
    const Vec3 r_sh = Q.row(f).segment<3>(sh).transpose();
    const Mat3 R_hum = rotationFromVector(r_sh);
    const Mat3 R_uln = R_hum * rotationFromVector(Vec3(0, 0, Q(f, el)));
    const Vec3 p_hum(0, 1.40, 0.18);
    const Vec3 p_uln = p_hum + R_hum * Vec3(0, -0.30, 0);
    const int h = B.findColumn("humerus.px"), u = B.findColumn("ulna.px");
    const Vec3 hp = B.data.row(f).segment<3>(h).transpose(),
               up = B.data.row(f).segment<3>(u).transpose();
    EXPECT_LT((hp - p_hum).norm(), 1e-14) << f;
    EXPECT_LT((up - p_uln).norm(), 1e-14) << f;
    EXPECT_LT((rotationFromVector(B.data.row(f).segment<3>(h + 3).transpose()) - R_hum).norm(),
              1e-13);
    EXPECT_LT((rotationFromVector(B.data.row(f).segment<3>(u + 3).transpose()) - R_uln).norm(),
              1e-13);
    moved = std::max(moved, (up - B.data.row(0).segment<3>(u).transpose()).norm());
  }
  EXPECT_GT(moved, 0.01);  // the motion moves the ulna by centimetres
}

// model info: after the Table 1 rows, mass and counts per region (Body::region; "(none)").
TEST(Cli, ModelInfoPrintsRegions) {
  const std::string dir = test::tempDir("cli_regions");
  Model m = loadModel(modelPath("leg_cartilage.xml"));
  ASSERT_GE(m.bodies.size(), 3u);
  m.bodies[0].region = "thigh";
  m.bodies[1].region = "shank";  // bodies[2] keeps no region
  saveModel(m, dir + "/r.xml");
  std::string out;
  ASSERT_EQ(run(bin() + " model info " + dir + "/r.xml", &out), 0) << out;
  ASSERT_NE(out.find("| all wires N_l"), std::string::npos) << out;  // Table 1 still there
  auto row = [&](const std::string& region) {
    std::vector<std::string> cells;
    const size_t p = out.find("| " + region + " ");
    EXPECT_NE(p, std::string::npos) << region << "\n" << out;
    if (p == std::string::npos) return cells;
    std::stringstream s(out.substr(p, out.find('\n', p) - p));
    std::string cell;
    while (std::getline(s, cell, '|')) {
      const size_t a = cell.find_first_not_of(' '), b = cell.find_last_not_of(' ');
      if (a != std::string::npos) cells.push_back(cell.substr(a, b - a + 1));
    }
    return cells;
  };
  const std::vector<std::string> head = row("region");
  ASSERT_EQ(head,
            (std::vector<std::string>{"region", "links", "bones", "DOF", "mass (kg)", "muscles",
                                      "tendons", "ligaments", "cartilages", "markers"}));
  // Sums over the regions equal the model's totals; each region's mass is its bodies' mass.
  const Topology t = buildTopology(m);
  double mass = 0;
  int links = 0, dof = 0, wires = 0, cart = 0, markers = 0;
  for (const char* region : {"thigh", "shank", "(none)"}) {
    const std::vector<std::string> c = row(region);
    ASSERT_EQ(c.size(), 10u) << region;
    double expect_mass = 0;
    for (const Body& b : m.bodies)
      if ((b.region.empty() ? "(none)" : b.region) == region) expect_mass += b.mass_kg;
    EXPECT_NEAR(std::stod(c[4]), expect_mass, 5e-4) << region;
    mass += std::stod(c[4]);
    links += std::stoi(c[1]);
    dof += std::stoi(c[3]);
    wires += std::stoi(c[5]) + std::stoi(c[6]) + std::stoi(c[7]);
    cart += std::stoi(c[8]);
    markers += std::stoi(c[9]);
  }
  EXPECT_EQ(links, int(m.bodies.size()));
  int skeletal = 0;
  for (const Link& L : t.links) skeletal += L.is_virtual ? 0 : L.dof_count;
  EXPECT_EQ(dof, skeletal);
  EXPECT_EQ(wires, int(m.wires.size()));
  EXPECT_EQ(cart, int(m.cartilages.size()));
  EXPECT_EQ(markers, int(m.markers.size()));
  double total = 0;
  for (const Body& b : m.bodies) total += b.mass_kg;
  EXPECT_NEAR(mass, total, 2e-3);
  // "(none)" is the last region row.
  EXPECT_GT(out.find("| (none)"), out.find("| shank"));
}

}  // namespace cli_test
}  // namespace somato
