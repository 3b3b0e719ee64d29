// Tests of tools/cmd_plot.cpp: `somato plot` draws the named .sto columns (SVG and PNG) and
// reports unknown columns and empty data as usage errors.
#include <somato/core/io/pose_table.h>  // makeTable
#include <somato/core/io/table.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <algorithm>

namespace somato {
namespace cmd_plot_test {

TEST(CmdPlot, DrawsTheColumnsAndRejectsUnknownOnes) {
  const std::string dir = test::tempDir("cmd_plot");
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(50, 0, 1);
  Eigen::MatrixXd d(50, 2);
  d.col(0) = (6.28 * t).array().sin();
  d.col(1) = 2 * t;
  writeSto(makeTable("two signals", {"a", "b"}, t, d), dir + "/x.sto");
  std::string out;
  const std::string base = test::somatoBinary() + " plot --sto " + dir + "/x.sto";
  ASSERT_EQ(test::run(base + " --columns a,b --title T --out " + dir + "/p.svg", &out), 0) << out;
  const std::string svg = test::readFile(dir + "/p.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_GE(std::count(svg.begin(), svg.end(), '\n'), 10);
  EXPECT_NE(svg.find(">a</text>"), std::string::npos) << "legend text";
  ASSERT_EQ(test::run(base + " --columns b --out " + dir + "/p.png", &out), 0) << out;
  const std::string png = test::readFile(dir + "/p.png");
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_EQ(test::run(base + " --columns c --out " + dir + "/q.svg", &out), 2);
  EXPECT_NE(out.find("'c'"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + " --columns a,b --labels x --out " + dir + "/q.svg", &out), 2);
  // --time: the time axis spans the window only (ticks 0.2 .. 0.6 every 0.05; the whole
  // range has ticks every 0.2).
  ASSERT_EQ(test::run(base + " --columns b --time 0.2:0.6 --out " + dir + "/w.svg", &out), 0)
      << out;
  const std::string windowed = test::readFile(dir + "/w.svg");
  EXPECT_NE(windowed.find(">0.25</text>"), std::string::npos);
  EXPECT_NE(windowed.find(">0.55</text>"), std::string::npos);
  EXPECT_EQ(windowed.find(">0.65</text>"), std::string::npos);
  EXPECT_EQ(svg.find(">0.25</text>"), std::string::npos);
  EXPECT_EQ(test::run(base + " --columns b --time 0.6:0.2 --out " + dir + "/q.svg", &out), 2);
  EXPECT_NE(out.find("FROM:TO"), std::string::npos) << out;
  EXPECT_EQ(test::run(base + " --columns b --time 5:6 --out " + dir + "/q.svg", &out), 2);
}

}  // namespace cmd_plot_test
}  // namespace somato
