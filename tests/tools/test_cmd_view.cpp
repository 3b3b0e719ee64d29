// Tests of tools/cmd_view.cpp: `somato view` on the results of `somato distribute` (arm_biceps,
// a 6-frame synthetic motion): the embedded JSON parses and holds the tensions of the file and
// the wire lengths of the pose; in Debian's headless Chromium the page loads without errors,
// draws, changes with the frame and shows a selected wire's name (skipped without chromium,
// failed with CI=true).
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <gtest/gtest.h>

#include "json_reader.h"
#include "test_support.h"

#include <cmath>
#include <cstdlib>
#include <string>

namespace somato {
namespace cmd_view_test {

std::string bin() { return test::somatoBinary(); }
std::string arm() { return test::modelPath("arm_biceps.xml"); }

void distribute(const std::string& dir) { test::distributeSyntheticArm(dir); }

// The JSON between "const D = " and the ";" ending its line.
test::JsonValue embedded(const std::string& html) {
  const std::string key = "const D = ";
  const size_t at = html.find(key);
  if (at == std::string::npos) throw std::runtime_error("no data in the page");
  const size_t end = html.find(";\n", at);
  return test::parseJson(html.substr(at + key.size(), end - at - key.size()));
}

TEST(CmdView, EmbedsTheTensionsAndTheLengthsOfThePose) {
  const std::string dir = test::tempDir("cmd_view");
  distribute(dir);
  std::string out;
  ASSERT_EQ(test::run(bin() + " view --model " + arm() + " --results " + dir + "/d --out " + dir +
                          "/v.html",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("6 of 6 frames, 8 paths"), std::string::npos) << out;
  const std::string html = test::readFile(dir + "/v.html");
  // Self-contained: no external script, style, image or address.
  for (const std::string bad : {"src=", "href=", "http:", "https:", "@import", "fetch("})
    EXPECT_EQ(html.find(bad), std::string::npos) << bad;
  const test::JsonValue D = embedded(html);
  const Table T = readSto(dir + "/d/tensions.sto"), P = readSto(dir + "/d/pose.sto");
  ASSERT_EQ(D.at("time").array.size(), 6u);
  ASSERT_EQ(D.at("paths").array.size(), T.labels.size());
  SomatoSystem sys(loadModel(arm()));
  StateWireKinematics kin(sys);
  SimTK::State s = sys.makeDefaultState();
  double worst_T = 0, worst_l = 0;
  for (int f = 0; f < 6; ++f) {
    EXPECT_NEAR(D.at("time").array[f].number, T.time_s[f], 1e-12);
    sys.setCoordinates(s, P.data.row(f).transpose());
    sys.system().realize(s, SimTK::Stage::Position);
    kin.compute(s, false);
    for (size_t i = 0; i < T.labels.size(); ++i) {
      const std::string& name = D.at("paths").array[i].at("name").string;
      const int c = T.findColumn(name);
      ASSERT_GE(c, 0) << name;
      const double t = T.data(f, c), l = kin.data().length_m[i];
      worst_T = std::max(
          worst_T, std::abs(D.at("tension").array[f].array[i].number - t) / (1e-9 + std::abs(t)));
      worst_l = std::max(worst_l, std::abs(D.at("length").array[f].array[i].number - l) / l);
    }
  }
  EXPECT_LT(worst_T, 1e-6);  // 7 significant digits
  EXPECT_LT(worst_l, 1e-6);
  // Kinds and regions of the paths; one 12-number pose per body per frame.
  const test::JsonValue& p0 = D.at("paths").array[0];
  EXPECT_EQ(p0.at("kind").string, "muscle");
  EXPECT_FALSE(p0.at("region").string.empty());
  EXPECT_EQ(D.at("bodies").array[0].array.size(), 12 * sys.model().bodies.size());
  // --max-frames 4: every second frame (0, 2, 4).
  ASSERT_EQ(test::run(bin() + " view --model " + arm() + " --results " + dir +
                          "/d --max-frames 4 --out " + dir + "/w.html",
                      &out),
            0)
      << out;
  const test::JsonValue W = embedded(test::readFile(dir + "/w.html"));
  ASSERT_EQ(W.at("time").array.size(), 3u);
  EXPECT_NEAR(W.at("time").array[2].number, T.time_s[4], 1e-12);
  EXPECT_EQ(W.at("stride").number, 2);
  EXPECT_EQ(test::run(bin() + " view --model " + arm() + " --results " + dir + "/d --out " + dir +
                          "/v.htm",
                      &out),
            2);
  EXPECT_EQ(test::run(bin() + " view --model " + arm() + " --results " + dir + "/nothing --out " +
                          dir + "/v.html",
                      &out),
            1);
  EXPECT_NE(out.find("nothing/tensions.sto"), std::string::npos) << out;
}

// Runs headless Chromium on the page with URL parameters `hash`; returns the DOM and the
// browser's log in `log`.
std::string dumpDom(const std::string& page, const std::string& hash, std::string& log) {
  const std::string err = page + "." + std::to_string(std::hash<std::string>()(hash)) + ".log";
  std::string dom;
  // In a subshell: the browser's standard error goes to the log, not into the DOM that run()
  // captures.
  const int status = test::run(
      "(timeout 120 chromium --headless --no-sandbox --disable-gpu "
      "--enable-logging=stderr --v=0 --virtual-time-budget=2000 "
      "--dump-dom 'file://" +
          page + "#" + hash + "' 2>" + err + ")",
      &dom);
  log = test::readFile(err);
  EXPECT_EQ(status, 0) << log;
  return dom;
}

// The value of attribute `name` of the #stats element ("" if absent).
std::string stat(const std::string& dom, const std::string& name) {
  const size_t at = dom.find("id=\"stats\"");
  if (at == std::string::npos) return "";
  const size_t a = dom.find(name + "=\"", at);
  if (a == std::string::npos || a > dom.find('>', at)) return "";
  const size_t b = a + name.size() + 2;
  return dom.substr(b, dom.find('"', b) - b);
}

TEST(CmdView, HeadlessChromiumDrawsFramesAndSelectsWires) {
  if (test::run("command -v chromium >/dev/null 2>&1") != 0) {
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true") FAIL() << "chromium is missing (CI=true)";
    GTEST_SKIP() << "chromium not installed (apt package chromium): skipping the browser test";
  }
  const std::string dir = test::tempDir("cmd_view_browser");
  distribute(dir);
  std::string out;
  ASSERT_EQ(test::run(bin() + " view --model " + arm() + " --results " + dir + "/d --out " + dir +
                          "/v.html",
                      &out),
            0)
      << out;
  const std::string page = dir + "/v.html";
  std::string log0, log5, logs, logk;
  const std::string dom0 = dumpDom(page, "frame=0&stats=1", log0);
  const std::string dom5 = dumpDom(page, "frame=5&stats=1", log5);
  const std::string doms = dumpDom(page, "frame=2&select=biceps_long_head&stats=1", logs);
  const std::string domk = dumpDom(page, "frame=0&kinds=ligament&stats=1", logk);
  for (const std::string* log : {&log0, &log5, &logs, &logk}) {
    EXPECT_EQ(log->find("CONSOLE"), std::string::npos) << *log;
    EXPECT_EQ(log->find("Uncaught"), std::string::npos) << *log;
  }
  for (const std::string* dom : {&dom0, &dom5, &doms, &domk})
    EXPECT_NE(dom->find("<div id=\"errors\"></div>"), std::string::npos) << *dom;
  // Drawn: thousands of non-white pixels; frame 5 is another picture; the frame is the one asked.
  EXPECT_GT(std::atoi(stat(dom0, "data-painted").c_str()), 2000) << dom0;
  EXPECT_EQ(stat(dom0, "data-frame"), "0");
  EXPECT_EQ(stat(dom5, "data-frame"), "5");
  EXPECT_FALSE(stat(dom0, "data-hash").empty());
  EXPECT_NE(stat(dom0, "data-hash"), stat(dom5, "data-hash"));
  // Only the ligaments: fewer pixels than with every wire.
  EXPECT_LT(std::atoi(stat(domk, "data-painted").c_str()),
            std::atoi(stat(dom0, "data-painted").c_str()));
  // The selected wire's name, tension and the two curves in the info panel.
  EXPECT_NE(doms.find("id=\"selected-name\" style=\"font-weight: bold;\">biceps_long_head<"),
            std::string::npos)
      << doms;
  // The error path of these checks: an unknown wire is an uncaught error, in the log and the page.
  std::string logb;
  const std::string domb = dumpDom(page, "select=no_such_wire", logb);
  EXPECT_NE(logb.find("Uncaught Error: no wire named 'no_such_wire'"), std::string::npos) << logb;
  EXPECT_NE(domb.find("<div id=\"errors\">error: Uncaught Error: no wire named"),
            std::string::npos);
  const Table T = readSto(dir + "/d/tensions.sto");
  char tension[64];
  std::snprintf(tension, sizeof tension, "tension %.4g N",
                T.data(2, T.findColumn("biceps_long_head")));
  EXPECT_NE(doms.find(tension), std::string::npos) << tension << "\n" << doms;
}

}  // namespace cmd_view_test
}  // namespace somato
