// Tests of tools/cmd_picture.cpp: `somato picture` on the results of `somato distribute`
// (arm_biceps, a 6-frame synthetic motion): the PNG decodes and shows the most loaded
// muscle in the red end of the scale, the SVG holds its label, the colour bars and one
// polyline per view in that colour; frames and times the results lack are reported.
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>

#include <gtest/gtest.h>

#include "png_reader.h"
#include "test_support.h"

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace somato {
namespace cmd_picture_test {

std::string bin() { return test::somatoBinary(); }
std::string arm() { return test::modelPath("arm_biceps.xml"); }

void distribute(const std::string& dir) { test::distributeSyntheticArm(dir); }

// The most loaded wire of `kind` at frame f of tensions.sto: its index and tension (N).
std::pair<int, double> mostLoaded(const Model& m, const Table& T, int f, WireKind kind) {
  std::pair<int, double> best{-1, -1};
  for (size_t i = 0; i < m.wires.size(); ++i)
    if (m.wires[i].kind == kind) {
      const double t = T.data(f, T.findColumn(m.wires[i].name));
      if (t > best.second) best = {static_cast<int>(i), t};
    }
  return best;
}

int countColour(const std::vector<std::uint8_t>& rgb, std::uint8_t r, std::uint8_t g,
                std::uint8_t b) {
  int n = 0;
  for (size_t i = 0; i + 2 < rgb.size(); i += 3)
    n += rgb[i] == r && rgb[i + 1] == g && rgb[i + 2] == b;
  return n;
}

int countOf(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(CmdPicture, PngShowsTheMostLoadedMuscleInTheRedEnd) {
  const std::string dir = test::tempDir("cmd_picture");
  distribute(dir);
  std::string out;
  ASSERT_EQ(test::run(bin() + " picture --model " + arm() + " --results " + dir +
                          "/d --frame 2 --out " + dir + "/a.png",
                      &out),
            0)
      << out;
  const std::string png = test::readFile(dir + "/a.png");
  ASSERT_GT(png.size(), 33u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  int w = 0, h = 0;
  std::vector<std::uint8_t> rgb;
  std::string why;
  ASSERT_TRUE(test::decodePng(png, w, h, rgb, why)) << why;
  EXPECT_EQ(rgb.size(), size_t(w) * h * 3);
  EXPECT_GT(w, 900);  // two views and the panel of colour bars
  EXPECT_GT(h, 700);
  const Model m = loadModel(arm());
  const Table T = readSto(dir + "/d/tensions.sto");
  const auto [top, t_top] = mostLoaded(m, T, 2, WireKind::Muscle);
  ASSERT_GE(top, 0);
  EXPECT_GT(t_top, 1.0);
  EXPECT_NE(out.find("most loaded " + m.wires[top].name), std::string::npos) << out;
  // The red end #c80000 belongs to the most loaded muscle only (the colour bar's top step is
  // the ramp at 39.5/40): both views draw it, at least its length in pixels.
  EXPECT_GT(countColour(rgb, 200, 0, 0), 100);
  // The yellow end #ffe600 is a muscle without tension (the bar's lowest step is the ramp at
  // 0.5/40, #ffe400): it appears if and only if some muscle is slack.
  bool slack_muscle = false;
  for (size_t i = 0; i < m.wires.size(); ++i)
    if (m.wires[i].kind == WireKind::Muscle && T.data(2, T.findColumn(m.wires[i].name)) <= 0)
      slack_muscle = true;
  EXPECT_EQ(countColour(rgb, 255, 230, 0) > 0, slack_muscle);
  // The most loaded passive wire (arm_biceps: a tendon) in the dark end #08306b.
  const auto [ptop, pt] = mostLoaded(m, T, 2, WireKind::Tendon);
  ASSERT_GE(ptop, 0);
  EXPECT_GT(pt, 1.0);
  EXPECT_GT(countColour(rgb, 8, 48, 107), 20);
  // Another frame draws another pose: another picture.
  ASSERT_EQ(test::run(bin() + " picture --model " + arm() + " --results " + dir +
                          "/d --time 0.05 --out " + dir + "/b.png",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("frame 5"), std::string::npos) << out;
  EXPECT_NE(test::readFile(dir + "/b.png"), png);
}

TEST(CmdPicture, SvgHasTheLabelsAndTheColourBars) {
  const std::string dir = test::tempDir("cmd_picture_svg");
  distribute(dir);
  std::string out;
  ASSERT_EQ(test::run(bin() + " picture --model " + arm() + " --results " + dir +
                          "/d --frame 3 --out " + dir + "/a.svg",
                      &out),
            0)
      << out;
  const std::string svg = test::readFile(dir + "/a.svg");
  const Model m = loadModel(arm());
  const Table T = readSto(dir + "/d/tensions.sto");
  const auto [top, t_top] = mostLoaded(m, T, 3, WireKind::Muscle);
  ASSERT_GE(top, 0);
  char label[128];
  std::snprintf(label, sizeof label, ">1 %s %.4g N</text>", m.wires[top].name.c_str(), t_top);
  EXPECT_NE(svg.find(label), std::string::npos) << label;
  // The muscle bar: its title, its top tick = the frame's largest muscle tension.
  EXPECT_NE(svg.find(">muscle tension (N)</text>"), std::string::npos);
  char tick[64];
  std::snprintf(tick, sizeof tick, ">%.4g</text>", t_top);
  EXPECT_NE(svg.find(tick), std::string::npos) << tick;
  EXPECT_NE(svg.find(">tendon, ligament tension (N)</text>"), std::string::npos);
  // 40 steps per bar, and the top muscle alone in #c80000 (one polyline per view).
  EXPECT_GE(countOf(svg, "<polygon"), 80);
  int red = 0;
  for (size_t at = svg.find("<polyline"); at != std::string::npos;
       at = svg.find("<polyline", at + 1))
    red += svg.compare(svg.find("stroke=", at), 16, "stroke=\"#c80000\"") == 0;
  EXPECT_EQ(red, 2);
  // T / F_max: the bar and the labels change unit; the top value is T / F_max of its muscle.
  ASSERT_EQ(test::run(bin() + " picture --model " + arm() + " --results " + dir +
                          "/d --frame 3 --quantity fraction --out " + dir + "/f.svg",
                      &out),
            0)
      << out;
  const std::string f = test::readFile(dir + "/f.svg");
  EXPECT_NE(f.find(">muscle T/Fmax (1)</text>"), std::string::npos);
  double best = -1;
  std::string best_name;
  for (const Wire& w : m.wires)
    if (w.kind == WireKind::Muscle) {
      const double v = T.data(3, T.findColumn(w.name)) / *w.max_isometric_force_N;
      if (v > best) best = v, best_name = w.name;
    }
  std::snprintf(label, sizeof label, ">1 %s %.4g</text>", best_name.c_str(), best);
  EXPECT_NE(f.find(label), std::string::npos) << label;
  EXPECT_LT(best, 1 + 1e-9);  // the physiological preset keeps muscles within F_max
}

TEST(CmdPicture, TrialMarkersOfTheFrameTimeAreDrawn) {
  const std::string dir = test::tempDir("cmd_picture_markers");
  distribute(dir);
  std::ofstream(dir + "/t.trc")
      << "PathFileType\t4\t(X/Y/Z)\tt.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
         "OrigNumFrames\n"
         "25\t25\t2\t2\tmm\t25\t1\t2\n"
         "Frame#\tTime\tRELB\t\t\tX1\t\t\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
         "1\t0\t0\t0\t0\t10\t10\t10\n"
         "2\t0.04\t50\t-300\t40\t\t\t\n";
  std::string out;
  ASSERT_EQ(test::run(bin() + " picture --model " + arm() + " --results " + dir +
                          "/d --frame 4 --markers " + dir +
                          "/t.trc --lab-up y --lab-forward x --out " + dir + "/a.svg",
                      &out),
            0)
      << out;
  const std::string svg = test::readFile(dir + "/a.svg");
  // Results frame 4 is at 0.04 s: trial frame 1, where only RELB is present (both views),
  // with its error line to the model's RELB.
  EXPECT_NE(svg.find("markers of frame 1 (t = 0.04 s)"), std::string::npos);
  EXPECT_EQ(countOf(svg, "fill=\"#00a0a0\""), 2);
  EXPECT_EQ(countOf(svg, "stroke=\"#00a0a0\" stroke-width=\"1.00\""), 2);
}

TEST(CmdPicture, Human53ShowsCartilagesAndTenLabels) {
  const std::string dir = test::tempDir("cmd_picture_h53");
  const std::string model = test::modelPath("human53.xml");
  std::string out;
  ASSERT_EQ(test::run(bin() + " motion synth --model " + model + " --out " + dir +
                          "/q.sto --duration 0.04 --rate 100",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " distribute --model " + model + " --motion " + dir +
                          "/q.sto --out " + dir + "/d",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(bin() + " picture --model " + model + " --results " + dir +
                          "/d --frame 2 --out " + dir + "/h.png",
                      &out),
            0)
      << out;
  int w = 0, h = 0;
  std::vector<std::uint8_t> rgb;
  std::string why;
  ASSERT_TRUE(test::decodePng(test::readFile(dir + "/h.png"), w, h, rgb, why)) << why;
  EXPECT_GT(countColour(rgb, 30, 160, 60), 100);  // the 76 cartilages
  EXPECT_GT(countColour(rgb, 200, 0, 0), 20);     // the most loaded muscle
  ASSERT_EQ(test::run(bin() + " picture --model " + model + " --results " + dir +
                          "/d --frame 2 --out " + dir + "/h.svg",
                      &out),
            0)
      << out;
  const std::string svg = test::readFile(dir + "/h.svg");
  EXPECT_NE(svg.find(">10 m_"), std::string::npos);  // ten labels in the panel
  EXPECT_EQ(svg.find(">11 m_"), std::string::npos);
}

TEST(CmdPicture, UnknownFramesTimesAndFilesAreReported) {
  const std::string dir = test::tempDir("cmd_picture_bad");
  distribute(dir);
  const std::string base = bin() + " picture --model " + arm() + " --results " + dir + "/d ";
  std::string out;
  EXPECT_EQ(test::run(base + "--frame 6 --out " + dir + "/a.png", &out), 1);
  EXPECT_NE(out.find("frame 6 requested, the results have 6 frames (0..5)"), std::string::npos)
      << out;
  EXPECT_NE(out.find("tensions.sto"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + "--time 0.2 --out " + dir + "/a.png", &out), 1);
  EXPECT_NE(out.find("time 0.2 s requested, the results cover 0..0.05 s"), std::string::npos)
      << out;
  EXPECT_EQ(test::run(base + "--time 0.01 --frame 1 --out " + dir + "/a.png", &out), 2);
  EXPECT_EQ(test::run(base + "--quantity power --out " + dir + "/a.png", &out), 2);
  EXPECT_NE(out.find("expected tension or fraction"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + "--method lp --out " + dir + "/a.png", &out), 1);
  EXPECT_NE(out.find("tensions_lp.sto"), std::string::npos) << out;
  EXPECT_NE(out.find("the directory has tensions.sto"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + "--out " + dir + "/a.jpg", &out), 2);
  // Results of another model: its pose columns are unknown.
  EXPECT_EQ(test::run(bin() + " picture --model " + test::modelPath("elbow_ligaments.xml") +
                          " --results " + dir + "/d --out " + dir + "/a.png",
                      &out),
            1);
  EXPECT_NE(out.find("pose.sto: element 'column' name='vl_biceps_junction.rx': unknown pose"),
            std::string::npos)
      << out;
}

}  // namespace cmd_picture_test
}  // namespace somato
