// Tests of tools/cmd_model_tools.cpp: `somato model moment-arms` and `somato model picture`,
// run as a user would; numbers checked against the library and against finite differences,
// pictures decoded (stored-deflate PNG decoder below) and checked for content.
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/moment_arms.h>

#include "png_reader.h"
#include "test_support.h"

#include <tinyxml2.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace somato {
namespace cmd_model_tools_test {

using test::modelPath;
using test::readFile;
using test::run;

std::string bin() { return test::somatoBinary(); }

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
};

Csv readCsv(const std::string& path) {
  Csv csv;
  std::ifstream f(path);
  std::string line;
  bool first = true;
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    std::stringstream s(line);
    std::string field;
    std::vector<std::string> fields;
    while (std::getline(s, field, ',')) fields.push_back(field);
    if (first) {
      csv.header = fields;
      first = false;
      continue;
    }
    std::vector<double> row;
    for (const std::string& x : fields) {
      double v = 0;
      EXPECT_TRUE(parseDouble(x, v)) << "'" << x << "' in " << path;
      row.push_back(v);
    }
    csv.rows.push_back(row);
  }
  return csv;
}

// ---- moment-arms -------------------------------------------------------------------------

TEST(ModelMomentArms, CsvMatchesTheLibraryAndFiniteDifferences) {
  const std::string dir = test::tempDir("cmd_moment_arms");
  const std::string model = modelPath("arm_biceps.xml");
  std::string out;
  ASSERT_EQ(run(bin() + " model moment-arms --model " + model +
                    " --wire brachialis --dof elbow.angle --range 0:2:201 --out " + dir + "/b.csv",
                &out),
            0)
      << out;
  const Csv csv = readCsv(dir + "/b.csv");
  ASSERT_EQ(csv.header, (std::vector<std::string>{"elbow.angle_rad", "length_m", "moment_arm_m"}));
  ASSERT_EQ(csv.rows.size(), 201u);
  // Same numbers as the library (17 significant digits: exact).
  SomatoSystem sys(loadModel(model));
  MomentArms ma(sys);
  const MomentArmSweep ref =
      ma.sweep(sys.model().findWire("brachialis"), sys.topology().findCoordinate("elbow.angle"),
               defaultCoordinates(sys.model(), sys.topology()), 0, 2, 201);
  for (size_t k = 0; k < ref.size(); ++k) {
    ASSERT_EQ(csv.rows[k].size(), 3u);
    EXPECT_EQ(csv.rows[k][0], ref[k].coordinate);
    EXPECT_EQ(csv.rows[k][1], ref[k].length_m);
    EXPECT_EQ(csv.rows[k][2], ref[k].moment_arm_m);
  }
  EXPECT_DOUBLE_EQ(csv.rows.front()[0], 0);
  EXPECT_DOUBLE_EQ(csv.rows.back()[0], 2);
  // The moment arm column is -dl/dtheta of the length column: central differences with
  // h = 0.01 rad agree to O(h^2 l''') (~1e-6 m here).
  double worst = 0, largest = 0;
  for (size_t k = 1; k + 1 < csv.rows.size(); ++k) {
    const double fd =
        -(csv.rows[k + 1][1] - csv.rows[k - 1][1]) / (csv.rows[k + 1][0] - csv.rows[k - 1][0]);
    worst = std::max(worst, std::abs(fd - csv.rows[k][2]));
    largest = std::max(largest, std::abs(csv.rows[k][2]));
  }
  EXPECT_LT(worst, 2e-5) << "worst |fd - moment arm| (m)";
  EXPECT_GT(largest, 0.02);  // brachialis: ~1.2 cm in extension, more in flexion
  // Flexor: positive over the whole range.
  for (const auto& r : csv.rows) EXPECT_GT(r[2], 0) << r[0];
}

TEST(ModelMomentArms, BallDofNameAndStdout) {
  std::string out;
  // A DOF name of a ball joint sweeps the matching rotation-vector coordinate; no --out
  // prints the CSV.
  ASSERT_EQ(run(bin() + " model moment-arms --model " + modelPath("pectoralis.xml") +
                    " --wire pec_major_stern_2 --dof shoulder.wy --range -0.5:0.5:3 2>&1",
                &out),
            0)
      << out;
  std::stringstream s(out);
  std::string line;
  std::getline(s, line);
  EXPECT_EQ(line, "shoulder.ry_rad,length_m,moment_arm_m");
  int rows = 0;
  while (std::getline(s, line))
    if (!line.empty()) ++rows;
  EXPECT_EQ(rows, 3);
  // Free joint position: dimensionless column name.
  ASSERT_EQ(run(bin() + " model moment-arms --model " + modelPath("pectoralis.xml") +
                    " --wire pec_major_abd --dof chest.vx --range 0:0.1:2",
                &out),
            0)
      << out;
  EXPECT_EQ(out.substr(0, out.find('\n')), "chest.px_m,length_m,moment_arm_m_per_m");
}

// "a+b": the lengths and moment arms of several paths, summed (a muscle-tendon unit through
// virtual links).
TEST(ModelMomentArms, PlusJoinedWiresAreSummed) {
  const std::string dir = test::tempDir("cmd_moment_arms_sum");
  const std::string base = bin() + " model moment-arms --model " + modelPath("arm_biceps.xml") +
                           " --dof elbow.angle --range 0:2.4:7 --virtual-links fixed --out " + dir;
  std::string out;
  ASSERT_EQ(run(base + "/a.csv --wire biceps_long_head", &out), 0) << out;
  ASSERT_EQ(run(base + "/b.csv --wire biceps_tendon", &out), 0) << out;
  ASSERT_EQ(run(base + "/c.csv --wire biceps_tendon_radius", &out), 0) << out;
  ASSERT_EQ(run(base + "/s.csv --wire biceps_long_head+biceps_tendon+biceps_tendon_radius", &out),
            0)
      << out;
  const Csv a = readCsv(dir + "/a.csv"), b = readCsv(dir + "/b.csv"), c = readCsv(dir + "/c.csv"),
            sum = readCsv(dir + "/s.csv");
  ASSERT_EQ(sum.rows.size(), 7u);
  for (size_t k = 0; k < 7; ++k) {
    EXPECT_NEAR(sum.rows[k][1], a.rows[k][1] + b.rows[k][1] + c.rows[k][1], 1e-15);
    EXPECT_NEAR(sum.rows[k][2], a.rows[k][2] + b.rows[k][2] + c.rows[k][2], 1e-15);
  }
  // The muscle ends on a virtual link fixed to the humerus: the elbow does not move it; the
  // distal tendon carries the elbow moment arm (positive: flexion, in extension).
  for (size_t k = 0; k < 7; ++k) EXPECT_EQ(a.rows[k][2], 0);
  EXPECT_GT(sum.rows[0][2], 0.01);
  // Balanced (the default), equal to the library's balanced sweep: the junction link is
  // anchored near its authored place (docs/inverse-dynamics.md), so the head alone barely
  // changes length with the elbow; its muscle-tendon unit (the sum above) carries the moment.
  const std::string balanced = bin() + " model moment-arms --model " + modelPath("arm_biceps.xml") +
                               " --dof elbow.angle --range 0:2.4:7 --wire biceps_long_head --out " +
                               dir + "/h.csv";
  ASSERT_EQ(run(balanced, &out), 0) << out;
  EXPECT_NE(out.find("virtual links balanced"), std::string::npos) << out;
  const Csv h = readCsv(dir + "/h.csv");
  SomatoSystem sys(loadModel(modelPath("arm_biceps.xml")));
  MomentArms ma(sys);
  const MomentArmSweep ref = ma.sweep(sys.model().findWire("biceps_long_head"),
                                      sys.topology().findCoordinate("elbow.angle"),
                                      defaultCoordinates(sys.model(), sys.topology()), 0, 2.4, 7);
  ASSERT_EQ(h.rows.size(), 7u);
  for (size_t k = 0; k < 7; ++k) {
    EXPECT_EQ(h.rows[k][2], ref[k].moment_arm_m);
    EXPECT_LT(std::abs(h.rows[k][2]), 0.001) << h.rows[k][0];
  }
  EXPECT_EQ(run(balanced + " --virtual-links loose", &out), 2);
  EXPECT_NE(out.find("expected balanced or fixed"), std::string::npos) << out;
  EXPECT_EQ(run(base + "/x.csv --wire biceps_long_head+", &out), 2);
  EXPECT_NE(out.find("joined by '+'"), std::string::npos) << out;
  EXPECT_EQ(run(base + "/x.csv --wire biceps_long_head+nope", &out), 2);
  EXPECT_NE(out.find("'nope'"), std::string::npos) << out;
}

TEST(ModelMomentArms, BadInputsAreReported) {
  const std::string model = modelPath("arm_biceps.xml");
  const std::string base = bin() + " model moment-arms --model " + model;
  std::string out;
  // A wrong --wire or --dof is a command-line mistake (exit 2, naming the option), not an
  // error in the model file.
  EXPECT_EQ(run(base + " --wire bicep --dof elbow.angle --range 0:1:3", &out), 2);
  EXPECT_NE(out.find("--wire 'bicep': " + model + " has no wire or cartilage of that name"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("brachialis"), std::string::npos) << out;  // lists what exists
  EXPECT_EQ(out.find("error"), std::string::npos) << out;
  EXPECT_NE(out.find("usage: somato model moment-arms"), std::string::npos) << out;
  EXPECT_EQ(run(base + " --wire brachialsi --dof elbow.angle --range 0:1:3", &out), 2);
  EXPECT_NE(out.find("(did you mean 'brachialis'?)"), std::string::npos) << out;
  EXPECT_EQ(run(base + " --wire brachialis --dof elbow.flexion --range 0:1:3", &out), 2);
  EXPECT_NE(
      out.find("--dof 'elbow.flexion': " + model + " has no DOF or pose coordinate of that name"),
      std::string::npos)
      << out;
  EXPECT_NE(out.find("elbow.angle"), std::string::npos) << out;
  EXPECT_EQ(run(base + " --wire brachialis --dof elbow.angel --range 0:1:3", &out), 2);
  EXPECT_NE(out.find("(did you mean 'elbow.angle'?)"), std::string::npos) << out;
  for (const char* bad : {"0:1", "0:1:3:4", "a:1:3", "0:1:2.5", "0:1:0", "0:1:", "0:inf:3"}) {
    EXPECT_EQ(run(base + " --wire brachialis --dof elbow.angle --range '" + bad + "'", &out), 2)
        << bad;
    EXPECT_NE(out.find("--range '" + std::string(bad) + "'"), std::string::npos) << out;
    EXPECT_NE(out.find("from:to:count"), std::string::npos) << out;
  }
  EXPECT_EQ(run(base + " --wire brachialis --range 0:1:3", &out), 2);
  EXPECT_NE(out.find("missing required option --dof"), std::string::npos) << out;
  EXPECT_EQ(
      run(bin() + " model moment-arms --model /nonexistent.xml --wire a --dof b --range 0:1:2",
          &out),
      1);
  EXPECT_NE(out.find("/nonexistent.xml"), std::string::npos) << out;
}

// ---- picture -----------------------------------------------------------------------------

using test::decodePng;

std::map<std::uint32_t, int> colourHistogram(const std::vector<std::uint8_t>& rgb) {
  std::map<std::uint32_t, int> hist;
  for (size_t i = 0; i + 2 < rgb.size(); i += 3)
    hist[(std::uint32_t(rgb[i]) << 16) | (std::uint32_t(rgb[i + 1]) << 8) | rgb[i + 2]]++;
  return hist;
}

// The documented wire colours (docs/model-tools.md).
const std::uint32_t kMuscle = 0xDC2828, kTendon = 0xFF8C00, kLigament = 0x285ADC,
                    kCartilage = 0x1EA03C, kWhite = 0xFFFFFF;

TEST(ModelPicture, PngIsWrittenAndShowsBonesAndWires) {
  const std::string dir = test::tempDir("cmd_picture");
  std::string out;
  ASSERT_EQ(run(bin() + " model picture --model " + modelPath("leg_cartilage.xml") + " --out " +
                    dir + "/leg.png",
                &out),
            0)
      << out;
  int w = 0, h = 0;
  std::vector<std::uint8_t> rgb;
  std::string why;
  ASSERT_TRUE(decodePng(readFile(dir + "/leg.png"), w, h, rgb, why)) << why;
  EXPECT_GT(w, 300);
  EXPECT_GT(h, 600);
  const auto hist = colourHistogram(rgb);
  EXPECT_GE(hist.size(), 6u);  // background, bones (shaded), outlines, wires, text
  auto count = [&](std::uint32_t c) { return hist.count(c) ? hist.at(c) : 0; };
  EXPECT_LT(count(kWhite), int(0.95 * w * h));  // not blank
  EXPECT_GT(count(kMuscle), 200);
  EXPECT_GT(count(kTendon), 20);
  EXPECT_GT(count(kLigament), 100);
  EXPECT_GT(count(kCartilage), 20);
  // Bone pixels: the shaded bone colour family (R > G > B, light), many of them.
  int bone = 0;
  for (size_t i = 0; i < rgb.size(); i += 3)
    bone += rgb[i] > 150 && rgb[i] < 240 && rgb[i] > rgb[i + 1] && rgb[i + 1] > rgb[i + 2] &&
            rgb[i + 2] > 120;
  EXPECT_GT(bone, 5000);
}

TEST(ModelPicture, PoseFileChangesThePicture) {
  const std::string dir = test::tempDir("cmd_picture_pose");
  const std::string model = modelPath("arm_biceps.xml");
  std::ofstream(dir + "/p.sto") << "pose\nversion=1\nendheader\ntime\telbow.angle\n0\t0\n1\t1.5\n";
  std::string out;
  ASSERT_EQ(run(bin() + " model picture --model " + model + " --pose " + dir +
                    "/p.sto --frame 0 --title t --out " + dir + "/a.png",
                &out),
            0)
      << out;
  ASSERT_EQ(run(bin() + " model picture --model " + model + " --pose " + dir +
                    "/p.sto --frame 1 --title t --out " + dir + "/b.png",
                &out),
            0)
      << out;
  ASSERT_EQ(
      run(bin() + " model picture --model " + model + " --title t --out " + dir + "/c.png", &out),
      0)
      << out;
  // Frame 0 is the default pose; frame 1 (elbow flexed) differs.
  EXPECT_EQ(readFile(dir + "/a.png"), readFile(dir + "/c.png"));
  EXPECT_NE(readFile(dir + "/a.png"), readFile(dir + "/b.png"));
  EXPECT_EQ(run(bin() + " model picture --model " + model + " --pose " + dir +
                    "/p.sto --frame 2 --out " + dir + "/d.png",
                &out),
            1);
  EXPECT_NE(out.find("frame 2"), std::string::npos) << out;
  EXPECT_NE(out.find(dir + "/p.sto"), std::string::npos) << out;
}

TEST(ModelPicture, SvgIsWellFormedWithOneElementPerWire) {
  const std::string dir = test::tempDir("cmd_picture_svg");
  const std::string model = modelPath("arm_biceps.xml");
  std::string out;
  ASSERT_EQ(run(bin() + " model picture --model " + model + " --out " + dir + "/a.svg", &out), 0)
      << out;
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.LoadFile((dir + "/a.svg").c_str()), tinyxml2::XML_SUCCESS) << doc.ErrorStr();
  const tinyxml2::XMLElement* root = doc.RootElement();
  ASSERT_STREQ(root->Name(), "svg");
  const Model m = loadModel(model);
  std::map<std::string, int> wire_lines;  // polylines by stroke colour
  int polygons = 0;
  std::set<std::string> texts;
  for (const auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
    const std::string name = e->Name();
    if (name == "polyline") wire_lines[e->Attribute("stroke")]++;
    if (name == "polygon") ++polygons;
    if (name == "text" && e->GetText()) texts.insert(e->GetText());
  }
  int muscles = 0, tendons = 0;
  for (const Wire& w : m.wires) (w.kind == WireKind::Muscle ? muscles : tendons)++;
  EXPECT_EQ(wire_lines["#dc2828"], 2 * muscles);  // front and side view
  EXPECT_EQ(wire_lines["#ff8c00"], 2 * tendons);
  int shapes = 0;
  for (const Body& b : m.bodies) shapes += int(b.geometry.size());
  EXPECT_EQ(polygons, 2 * shapes);
  EXPECT_TRUE(texts.count("FRONT (FROM ANTERIOR)"));
  EXPECT_TRUE(texts.count("SIDE (FROM THE RIGHT)"));
  bool titled = false;
  for (const std::string& t : texts) titled |= t.find("arm_biceps") != std::string::npos;
  EXPECT_TRUE(titled);
}

// Trial markers over the model: a .trc whose frame nearest the pose's time holds RELB (a
// model marker, moved 5 cm), X1 (not in the model) and RWRA missing; the other frame differs.
TEST(ModelPicture, TrialMarkersAreDrawnWithTheirErrorLines) {
  const std::string dir = test::tempDir("cmd_picture_trial");
  const std::string model = modelPath("arm_biceps.xml");
  std::ofstream(dir + "/p.sto") << "pose\nversion=1\nendheader\ntime\telbow.angle\n0\t0\n1\t1.5\n";
  std::ofstream(dir + "/t.trc")
      << "PathFileType\t4\t(X/Y/Z)\tt.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
         "OrigNumFrames\n"
         "10\t10\t2\t3\tmm\t10\t1\t2\n"
         "Frame#\tTime\tRELB\t\t\tX1\t\t\tRWRA\t\t\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n"
         "1\t0.1\t0\t0\t0\t10\t10\t10\t20\t20\t20\n"
         "2\t0.9\t50\t-300\t40\t100\t-200\t0\t\t\t\n";
  std::string out;
  ASSERT_EQ(run(bin() + " model picture --model " + model + " --pose " + dir +
                    "/p.sto --frame 1 --markers " + dir +
                    "/t.trc --lab-up y --lab-forward x --out " + dir + "/a.svg",
                &out),
            0)
      << out;
  tinyxml2::XMLDocument doc;
  ASSERT_EQ(doc.LoadFile((dir + "/a.svg").c_str()), tinyxml2::XML_SUCCESS) << doc.ErrorStr();
  std::vector<std::pair<double, double>> teal_dots, purple_dots, line_starts, line_ends;
  bool titled = false;
  for (const auto* e = doc.RootElement()->FirstChildElement(); e; e = e->NextSiblingElement()) {
    const std::string name = e->Name();
    if (name == "circle" && std::string(e->Attribute("fill")) == "#00a0a0")
      teal_dots.emplace_back(e->DoubleAttribute("cx"), e->DoubleAttribute("cy"));
    if (name == "circle" && std::string(e->Attribute("fill")) == "#963caa")
      purple_dots.emplace_back(e->DoubleAttribute("cx"), e->DoubleAttribute("cy"));
    if (name == "line" && std::string(e->Attribute("stroke")) == "#00a0a0" &&
        e->DoubleAttribute("stroke-width") == 1) {
      line_starts.emplace_back(e->DoubleAttribute("x1"), e->DoubleAttribute("y1"));
      line_ends.emplace_back(e->DoubleAttribute("x2"), e->DoubleAttribute("y2"));
    }
    if (name == "text" && e->GetText() &&
        std::string(e->GetText()).find("markers of frame 1 (t = 0.9 s)") != std::string::npos)
      titled = true;
  }
  EXPECT_TRUE(titled);
  EXPECT_EQ(teal_dots.size(), 4u);     // RELB and X1 (RWRA missing), front and side view
  ASSERT_EQ(line_starts.size(), 2u);   // RELB only, in both views
  EXPECT_EQ(purple_dots.size(), 10u);  // the model's 5 markers in both views
  for (size_t i = 0; i < line_starts.size(); ++i) {
    EXPECT_NE(std::find(teal_dots.begin(), teal_dots.end(), line_starts[i]), teal_dots.end());
    EXPECT_NE(std::find(purple_dots.begin(), purple_dots.end(), line_ends[i]), purple_dots.end());
    EXPECT_GT(std::hypot(line_starts[i].first - line_ends[i].first,
                         line_starts[i].second - line_ends[i].second),
              5.0);  // the trial's RELB is off the model's
  }
  // Without --pose the trial's first frame: all three markers there.
  ASSERT_EQ(run(bin() + " model picture --model " + model + " --markers " + dir +
                    "/t.trc --lab-up y --lab-forward x --out " + dir + "/b.svg",
                &out),
            0)
      << out;
  EXPECT_NE(readFile(dir + "/b.svg").find("markers of frame 0 (t = 0.1 s)"), std::string::npos);
  EXPECT_EQ(run(bin() + " model picture --model " + model + " --markers " + dir +
                    "/none.trc --out " + dir + "/c.svg",
                &out),
            1);
  EXPECT_NE(out.find("none.trc"), std::string::npos) << out;
  EXPECT_EQ(
      run(bin() + " model picture --model " + model + " --lab-up y --out " + dir + "/c.svg", &out),
      2);
  EXPECT_NE(out.find("--lab-up needs --markers"), std::string::npos) << out;
  // A map: X1 -> RWRA draws a second error line (to the model's RWRA) in each view.
  std::ofstream(dir + "/m.tsv") << "X1 RWRA\nRELB RELB\n";
  ASSERT_EQ(run(bin() + " model picture --model " + model + " --pose " + dir +
                    "/p.sto --frame 1 --markers " + dir + "/t.trc --marker-map " + dir +
                    "/m.tsv --lab-up y --lab-forward x --out " + dir + "/d.svg",
                &out),
            0)
      << out;
  const std::string mapped = readFile(dir + "/d.svg");
  int error_lines = 0;
  for (size_t at = mapped.find("stroke=\"#00a0a0\" stroke-width=\"1.00\""); at != std::string::npos;
       at = mapped.find("stroke=\"#00a0a0\" stroke-width=\"1.00\"", at + 1))
    ++error_lines;
  EXPECT_EQ(error_lines, 4);
}

TEST(ModelPicture, BadInputsAreReported) {
  std::string out;
  const std::string model = modelPath("arm_biceps.xml");
  EXPECT_EQ(run(bin() + " model picture --model " + model + " --out /tmp/x.jpg", &out), 2);
  EXPECT_NE(out.find("must end in .png or .svg"), std::string::npos) << out;
  EXPECT_EQ(run(bin() + " model picture --model " + model, &out), 2);
  EXPECT_NE(out.find("--out"), std::string::npos) << out;
  EXPECT_EQ(run(bin() + " model picture --model " + model + " --out /nonexistent/dir/a.png", &out),
            1);
  EXPECT_NE(out.find("/nonexistent/dir/a.png"), std::string::npos) << out;
  const std::string dir = test::tempDir("cmd_picture_bad");
  std::ofstream(dir + "/p.sto") << "pose\nversion=1\nendheader\ntime\tknee.angle\n0\t0\n";
  EXPECT_EQ(run(bin() + " model picture --model " + model + " --pose " + dir + "/p.sto --out " +
                    dir + "/a.png",
                &out),
            1);
  EXPECT_NE(out.find("knee.angle"), std::string::npos) << out;
}

// The whole-body model, once it exists: a picture is made and is not blank.
TEST(ModelPicture, Human53IfPresent) {
  const std::string model = modelPath("human53.xml");
  if (!std::ifstream(model)) GTEST_SKIP() << model << " does not exist yet";
  const std::string dir = test::tempDir("cmd_picture_human");
  std::string out;
  ASSERT_EQ(run(bin() + " model picture --model " + model + " --out " + dir + "/h.png", &out), 0)
      << out;
  int w = 0, h = 0;
  std::vector<std::uint8_t> rgb;
  std::string why;
  ASSERT_TRUE(decodePng(readFile(dir + "/h.png"), w, h, rgb, why)) << why;
  const auto hist = colourHistogram(rgb);
  EXPECT_GT(hist.count(kMuscle) ? hist.at(kMuscle) : 0, 1000);
  EXPECT_LT(hist.at(kWhite), int(0.95 * w * h));
}

}  // namespace cmd_model_tools_test
}  // namespace somato
