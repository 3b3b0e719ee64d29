// Tests of somato/core/io/table.h: OpenSim .sto/.mot reading and writing, CSV, parseDouble.
#include <somato/core/io/table.h>

#include "test_support.h"

#include <clocale>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>

namespace fs = std::filesystem;
using somato::Diagnostic;
using somato::InputError;
using somato::Table;

namespace table_test {

std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// Parses `text` expecting an InputError; returns its problems and fills `what`.
std::vector<Diagnostic> parseErrors(const std::string& text, std::string* what = nullptr,
                                    const std::string& label = "hand.sto") {
  try {
    somato::parseSto(text, label);
  } catch (const InputError& e) {
    if (what) *what = e.what();
    return e.problems();
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return {};
}

const std::string kHeader = "test\nversion=1\ninDegrees=no\nendheader\n";

// ---- parseDouble ------------------------------------------------------------------------

TEST(ParseDouble, AcceptsWholeNumbersOnly) {
  double v = 0;
  EXPECT_TRUE(somato::parseDouble("1.5", v));
  EXPECT_EQ(v, 1.5);
  EXPECT_TRUE(somato::parseDouble("-2.5e-3", v));
  EXPECT_EQ(v, -2.5e-3);
  EXPECT_TRUE(somato::parseDouble("+7", v));
  EXPECT_EQ(v, 7.0);
  EXPECT_TRUE(somato::parseDouble(".25", v));
  EXPECT_EQ(v, 0.25);
  EXPECT_TRUE(somato::parseDouble("4.9406564584124654e-324", v));  // subnormal
  EXPECT_EQ(v, std::numeric_limits<double>::denorm_min());

  for (const char* bad : {"", " 1", "1 ", "1,5", "abc", "1.5x", "--1", "1e", "\t2"}) {
    v = 42;
    EXPECT_FALSE(somato::parseDouble(bad, v)) << "'" << bad << "'";
    EXPECT_EQ(v, 42) << "value changed on failure for '" << bad << "'";
  }
}

TEST(ParseDouble, NonFiniteAreNumbers) {
  double v = 0;
  EXPECT_TRUE(somato::parseDouble("nan", v));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(somato::parseDouble("NaN", v));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(somato::parseDouble("inf", v));
  EXPECT_TRUE(std::isinf(v) && v > 0);
  EXPECT_TRUE(somato::parseDouble("-Infinity", v));
  EXPECT_TRUE(std::isinf(v) && v < 0);
  EXPECT_TRUE(somato::parseDouble("1e400", v));  // overflows to +inf
  EXPECT_TRUE(std::isinf(v));
}

TEST(ParseDouble, IgnoresTheProcessLocale) {
  const char* old = std::setlocale(LC_NUMERIC, nullptr);
  std::string saved = old ? old : "C";
  bool switched = false;
  for (const char* loc : {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "fr_FR.utf8"})
    if (std::setlocale(LC_NUMERIC, loc)) {
      switched = true;
      break;
    }
  double v = 0;
  EXPECT_TRUE(somato::parseDouble("1.5", v));
  EXPECT_EQ(v, 1.5);
  Table t;
  t.labels = {"a"};
  t.time_s = Eigen::VectorXd::Constant(1, 0.5);
  t.data = Eigen::MatrixXd::Constant(1, 1, 2.25);
  const std::string text = somato::formatSto(t);
  std::setlocale(LC_NUMERIC, saved.c_str());
  EXPECT_NE(text.find("0.5\t2.25\n"), std::string::npos) << text;
  if (!switched) std::cout << "(no comma-decimal locale installed: checked the C locale only)\n";
}

// ---- writer and round trip ----------------------------------------------------------------

TEST(Sto, RoundTripIsBitExactAt17Digits) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> uni(-1, 1);
  const int n = 200;
  Table t;
  t.name = "round trip";
  t.in_degrees = true;
  t.labels = {"a", "b_with_underscore", "c.dot", "d", "e"};
  t.time_s.resize(n);
  t.data.resize(n, 5);
  double time = -0.1;
  for (int r = 0; r < n; ++r) {
    time += 0.001 + 1e-3 * std::abs(uni(rng));
    t.time_s[r] = time;
    t.data(r, 0) = uni(rng);
    t.data(r, 1) = uni(rng) * std::pow(10.0, static_cast<int>(uni(rng) * 300));
    t.data(r, 2) = 1.0 / 3.0 * (r + 1);
    t.data(r, 3) = std::nextafter(1.0, 2.0) * uni(rng);
    t.data(r, 4) = r % 7 == 0 ? 0.0 : uni(rng) * 1e-310;  // subnormals
  }
  t.data(0, 0) = -0.0;
  t.data(1, 0) = std::numeric_limits<double>::max();
  t.data(2, 0) = std::numeric_limits<double>::min();
  t.data(3, 0) = std::numeric_limits<double>::denorm_min();
  t.data(4, 0) = -std::numeric_limits<double>::max();

  const std::string dir = somato::test::tempDir("table_roundtrip");
  const std::string path = dir + "/rt.sto";
  somato::writeSto(t, path);
  const Table u = somato::readSto(path);

  EXPECT_EQ(u.name, t.name);
  EXPECT_TRUE(u.in_degrees);
  EXPECT_EQ(u.labels, t.labels);
  ASSERT_EQ(u.rows(), n);
  ASSERT_EQ(u.data.rows(), n);
  ASSERT_EQ(u.data.cols(), 5);
  for (int r = 0; r < n; ++r) {
    ASSERT_EQ(bits(u.time_s[r]), bits(t.time_s[r])) << "time, row " << r;
    for (int c = 0; c < 5; ++c)
      ASSERT_EQ(bits(u.data(r, c)), bits(t.data(r, c))) << "row " << r << " col " << c;
  }
  // A second trip reproduces the text exactly.
  EXPECT_EQ(somato::formatSto(u), somato::test::readFile(path));
}

TEST(Sto, WriterHeaderIsOpenSimStyle) {
  Table t;
  t.name = "Coordinates";
  t.in_degrees = false;
  t.labels = {"elbow", "shoulder"};
  t.time_s = Eigen::Vector3d(0, 0.01, 0.02);
  t.data.resize(3, 2);
  t.data << 0.123456789, 1, 2, 3, 4, 5.5;
  t.header = {{"version", "7"}, {"nRows", "99"}, {"DataType", "double"}};
  const std::string text = somato::formatSto(t, 6);
  EXPECT_EQ(text,
            "Coordinates\n"
            "version=1\n"
            "nRows=3\n"
            "nColumns=3\n"
            "inDegrees=no\n"
            "DataType=double\n"
            "endheader\n"
            "time\telbow\tshoulder\n"
            "0\t0.123457\t1\n"
            "0.01\t2\t3\n"
            "0.02\t4\t5.5\n");
  t.in_degrees = true;
  EXPECT_NE(somato::formatSto(t).find("\ninDegrees=yes\n"), std::string::npos);

  t.data.resize(2, 2);  // not frames x labels
  EXPECT_THROW(somato::formatSto(t), std::invalid_argument);
}

TEST(Sto, WriterRejectsLabelsItCouldNotReadBack) {
  Table t;
  t.labels = {"a\tb"};
  t.time_s = Eigen::VectorXd::Zero(1);
  t.data = Eigen::MatrixXd::Zero(1, 1);
  EXPECT_THROW(somato::formatSto(t), std::invalid_argument);
}

TEST(Sto, WriteToMissingDirectoryThrows) {
  Table t;
  EXPECT_THROW(somato::writeSto(t, "/nonexistent_somato_dir/x.sto"), std::runtime_error);
}

// ---- reader: header styles ----------------------------------------------------------------

TEST(Sto, ReadsNameLineThenKeyValueStyle) {
  // OpenSim 3/4 (version=1): name line, key=value lines, free text, blank lines; rows with
  // leading spaces and tabs, as OpenSim writes them.
  const std::string text =
      "Coordinates\n"
      "version=1\n"
      "nRows=3\n"
      "nColumns=3\n"
      "inDegrees=yes\n"
      "\n"
      "Units are S.I. units (second, meters, Newtons, ...)\n"
      "Angles are in degrees.\n"
      "\n"
      "endheader\n"
      "time\tr_shoulder_elev\tr_elbow_flex\n"
      "      0.00000000\t     -0.03394423\t     -0.05440752\n"
      "      0.00833333\t     -0.03403125\t      0.09880837\n"
      "      0.01666667\t     -0.03411567\t      0.30432300\n";
  const Table t = somato::parseSto(text, "style1.mot");
  EXPECT_EQ(t.name, "Coordinates");
  EXPECT_TRUE(t.in_degrees);
  ASSERT_EQ(t.labels, (std::vector<std::string>{"r_shoulder_elev", "r_elbow_flex"}));
  ASSERT_EQ(t.rows(), 3);
  EXPECT_EQ(t.time_s[1], 0.00833333);
  EXPECT_EQ(t.data(0, 0), -0.03394423);
  EXPECT_EQ(t.data(2, 1), 0.30432300);
  EXPECT_EQ(t.findColumn("r_elbow_flex"), 1);
  EXPECT_EQ(t.findColumn("time"), -1);
  EXPECT_EQ(t.findColumn("nope"), -1);
  ASSERT_EQ(t.header.size(), 4u);
  EXPECT_EQ(t.header[0], (std::pair<std::string, std::string>{"version", "1"}));
  EXPECT_EQ(t.header[1], (std::pair<std::string, std::string>{"nRows", "3"}));
  EXPECT_EQ(t.header[3], (std::pair<std::string, std::string>{"inDegrees", "yes"}));
}

TEST(Sto, ReadsKeyValueOnlyStyleWithSpaces) {
  // No name line; space-separated fields, CRLF line ends, key=value in another order with
  // blanks around '='.
  const std::string text =
      "inDegrees = no\r\n"
      "nColumns=3\r\n"
      "version=1\r\n"
      "nRows=2\r\n"
      "endheader\r\n"
      "time  hip  knee\r\n"
      "0.0   1.5  -2\r\n"
      "0.5   2.5  -3e-2\r\n";
  const Table t = somato::parseSto(text, "style2.sto");
  EXPECT_EQ(t.name, "");
  EXPECT_FALSE(t.in_degrees);
  ASSERT_EQ(t.labels, (std::vector<std::string>{"hip", "knee"}));
  ASSERT_EQ(t.rows(), 2);
  EXPECT_EQ(t.data(1, 1), -3e-2);
  ASSERT_EQ(t.header.size(), 4u);
  EXPECT_EQ(t.header[0], (std::pair<std::string, std::string>{"inDegrees", "no"}));
}

TEST(Sto, ReadsOldSimmMotionHeader) {
  // Pre-version-1 .mot: name, nRows/nColumns, a SIMM block with "name"/"datacolumns" text,
  // no inDegrees (SIMM convention: degrees, with a warning), trailing tabs on lines, a label
  // line with a trailing tab.
  const std::string text =
      "inverse kinematics\t\t\n"
      "nRows=2\n"
      "nColumns=3\n"
      "\n"
      "# SIMM Motion File Header:\n"
      "name inverse kinematics\n"
      "datacolumns 3\n"
      "datarows 2\n"
      "range 0.000000 1.000000\n"
      "endheader\t\t\t\n"
      "    time\t  r_shoulder_elev\t  r_elbow_flex\t\n"
      "0\t1\t2\t\n"
      "1\t3\t4\t\n";
  const Table t = somato::parseSto(text, "simm.mot");
  EXPECT_EQ(t.name, "inverse kinematics");
  EXPECT_TRUE(t.in_degrees);
  ASSERT_EQ(t.warnings.size(), 1u);
  EXPECT_EQ(t.warnings[0].line, 5);
  // With an explicit inDegrees=no the SIMM block changes nothing.
  std::string with_flag = text;
  with_flag.insert(with_flag.find("nRows"), "inDegrees=no\n");
  const Table r = somato::parseSto(with_flag, "simm_rad.mot");
  EXPECT_FALSE(r.in_degrees);
  EXPECT_TRUE(r.warnings.empty());
  ASSERT_EQ(t.labels, (std::vector<std::string>{"r_shoulder_elev", "r_elbow_flex"}));
  ASSERT_EQ(t.rows(), 2);
  EXPECT_EQ(t.data(1, 0), 3);
  ASSERT_EQ(t.header.size(), 2u);
  EXPECT_EQ(t.header[1], (std::pair<std::string, std::string>{"nColumns", "3"}));
}

TEST(Sto, LabelsWithSpacesAreKeptWhenTabSeparated) {
  const Table t = somato::parseSto(kHeader + "time\tleft knee\tright knee\n0\t1\t2\n", "x.sto");
  EXPECT_EQ(t.labels, (std::vector<std::string>{"left knee", "right knee"}));
}

TEST(Sto, HeaderAndLabelsWithoutRowsGiveAnEmptyTable) {
  const Table t = somato::parseSto(kHeader + "time\ta\tb\n", "x.sto");
  EXPECT_EQ(t.rows(), 0);
  EXPECT_EQ(t.data.rows(), 0);
  EXPECT_EQ(t.data.cols(), 2);
}

// ---- reader: errors -----------------------------------------------------------------------

TEST(StoErrors, MissingFileNamesThePath) {
  const std::string path = "/nonexistent_somato_dir/motion.sto";
  try {
    somato::readSto(path);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    ASSERT_EQ(e.problems().size(), 1u);
    EXPECT_EQ(e.problems()[0].file, path);
  }
}

TEST(StoErrors, EmptyFile) {
  for (const std::string& text : {std::string(), std::string("\n  \n\t\n")}) {
    std::string what;
    auto p = parseErrors(text, &what, "empty.sto");
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].element, "header");
    EXPECT_EQ(p[0].line, 1);
    EXPECT_NE(what.find("empty.sto:1"), std::string::npos) << what;
    EXPECT_NE(what.find("empty"), std::string::npos) << what;
  }
  // The same through a file on disk.
  const std::string path = somato::test::tempDir("table_empty") + "/empty.sto";
  writeText(path, "");
  try {
    somato::readSto(path);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":1"), std::string::npos) << e.what();
  }
}

TEST(StoErrors, MissingEndheader) {
  std::string what;
  auto p = parseErrors("name\nversion=1\ntime\ta\n0\t1\n", &what);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].element, "header");
  EXPECT_EQ(p[0].line, 4);
  EXPECT_NE(what.find("hand.sto:4"), std::string::npos) << what;
  EXPECT_NE(what.find("endheader"), std::string::npos) << what;
}

TEST(StoErrors, NoLabels) {
  std::string what;
  auto p = parseErrors("name\nversion=1\nendheader\n\n", &what);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].element, "labels");
  EXPECT_EQ(p[0].line, 3);
  EXPECT_NE(what.find("hand.sto:3"), std::string::npos) << what;
  EXPECT_NE(what.find("labels"), std::string::npos) << what;
}

TEST(StoErrors, FirstLabelMustBeTime) {
  std::string what;
  auto p = parseErrors(kHeader + "frame\ta\n0\t1\n", &what);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].element, "labels");
  EXPECT_NE(what.find("hand.sto:5"), std::string::npos) << what;
  EXPECT_NE(what.find("'frame'"), std::string::npos) << what;
}

TEST(StoErrors, DuplicateLabelsAreRenamedWithAWarning) {
  const Table t = somato::parseSto(kHeader + "time\tknee\thip\tknee\n0\t1\t2\t3\n", "hand.sto");
  EXPECT_EQ(t.labels, (std::vector<std::string>{"knee", "hip", "1_knee"}));
  EXPECT_EQ(t.data(0, 2), 3.0);
  ASSERT_EQ(t.warnings.size(), 1u);
  EXPECT_EQ(t.warnings[0].element, "labels");
  EXPECT_EQ(t.warnings[0].line, 5);
  const std::string what = t.warnings[0].str();
  EXPECT_NE(what.find("hand.sto:5"), std::string::npos) << what;
  EXPECT_NE(what.find("duplicate column label 'knee' (columns 2 and 4): column 4 renamed '1_knee'"),
            std::string::npos)
      << what;
}

TEST(StoErrors, WrongFieldCountSaysExpectedAndGot) {
  std::string what;
  auto p = parseErrors(kHeader + "time\ta\tb\n0\t1\t2\n0.1\t1\n0.2\t1\t2\t3\n", &what);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].element, "row");
  EXPECT_EQ(p[0].line, 7);
  EXPECT_EQ(p[1].line, 8);
  EXPECT_NE(what.find("hand.sto:7"), std::string::npos) << what;
  EXPECT_NE(what.find("row has 2 fields, expected 3"), std::string::npos) << what;
  EXPECT_NE(what.find("hand.sto:8"), std::string::npos) << what;
  EXPECT_NE(what.find("row has 4 fields, expected 3"), std::string::npos) << what;
}

TEST(StoErrors, NonNumericTextIsQuotedWithItsColumn) {
  std::string what;
  auto p = parseErrors(kHeader + "time\thip\tknee\n0\t1\t2\n0.1\t1\t2,5\n", &what);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].element, "row");
  EXPECT_EQ(p[0].line, 7);
  EXPECT_NE(what.find("hand.sto:7"), std::string::npos) << what;
  EXPECT_NE(what.find("'knee'"), std::string::npos) << what;
  EXPECT_NE(what.find("'2,5'"), std::string::npos) << what;

  p = parseErrors(kHeader + "time\thip\n0\t1\nabc\t2\n", &what);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_NE(what.find("hand.sto:7"), std::string::npos) << what;
  EXPECT_NE(what.find("'time'"), std::string::npos) << what;
  EXPECT_NE(what.find("'abc'"), std::string::npos) << what;
}

TEST(StoErrors, NonFiniteValuesNameColumnAndTime) {
  std::string what;
  auto p = parseErrors(kHeader + "time\thip\tknee\n0\t1\t2\n0.25\tnan\t2\n0.5\t1\t-inf\n", &what);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].line, 7);
  EXPECT_EQ(p[1].line, 8);
  EXPECT_NE(what.find("hand.sto:7"), std::string::npos) << what;
  EXPECT_NE(what.find("column 'hip' at time 0.25"), std::string::npos) << what;
  EXPECT_NE(what.find("NaN"), std::string::npos) << what;
  EXPECT_NE(what.find("hand.sto:8"), std::string::npos) << what;
  EXPECT_NE(what.find("column 'knee' at time 0.5"), std::string::npos) << what;
  EXPECT_NE(what.find("infinite"), std::string::npos) << what;

  p = parseErrors(kHeader + "time\thip\n0\t1\ninf\t2\n", &what);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_NE(what.find("hand.sto:7"), std::string::npos) << what;
  EXPECT_NE(what.find("'time'"), std::string::npos) << what;
  EXPECT_NE(what.find("infinite"), std::string::npos) << what;
}

TEST(StoErrors, TimeMustIncreaseStrictly) {
  std::string what;
  auto p = parseErrors(kHeader + "time\ta\n0\t1\n0.5\t1\n0.5\t1\n0.4\t1\n", &what);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].line, 8);
  EXPECT_EQ(p[1].line, 9);
  EXPECT_NE(what.find("hand.sto:8"), std::string::npos) << what;
  EXPECT_NE(what.find("time 0.5 is not greater than the time 0.5 on line 7"), std::string::npos)
      << what;
  EXPECT_NE(what.find("hand.sto:9"), std::string::npos) << what;
  EXPECT_NE(what.find("time 0.4 is not greater than the time 0.5 on line 8"), std::string::npos)
      << what;
}

TEST(StoErrors, BadInDegrees) {
  std::string what;
  auto p = parseErrors("x\ninDegrees=maybe\nendheader\ntime\ta\n0\t1\n", &what);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].element, "header");
  EXPECT_NE(what.find("hand.sto:2"), std::string::npos) << what;
  EXPECT_NE(what.find("'maybe'"), std::string::npos) << what;
}

TEST(StoErrors, AllProblemsAreReportedAtOnce) {
  std::string what;
  auto p = parseErrors(kHeader +
                           "frame\ta\tb\n"  // line 5: first label not time
                           "0\t1\t2\n"
                           "0.1\tx\t2\n"    // line 7: not a number
                           "0.2\t1\n"       // line 8: field count
                           "0.3\t1\tnan\n"  // line 9: NaN
                           "0.3\t1\t2\n",   // line 10: time not increasing
                       &what);
  ASSERT_EQ(p.size(), 5u) << what;
  const int lines[] = {5, 7, 8, 9, 10};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(p[i].line, lines[i]) << what;
    EXPECT_NE(what.find("hand.sto:" + std::to_string(lines[i])), std::string::npos) << what;
  }
}

TEST(StoErrors, ProblemsAreCapped) {
  std::string text = kHeader + "time\ta\n";
  for (int i = 0; i < 500; ++i) text += std::to_string(i) + "\tbad\n";
  auto p = parseErrors(text);
  EXPECT_GE(p.size(), 10u);
  EXPECT_LE(p.size(), 51u);
  EXPECT_NE(p.back().message.find("too many"), std::string::npos) << p.back().message;
}

// ---- CSV ----------------------------------------------------------------------------------

TEST(Csv, WritesHeaderAndRows) {
  const std::string path = somato::test::tempDir("table_csv") + "/out.csv";
  Eigen::MatrixXd v(2, 2);
  v << 0.1, 2, -3.5, 1.0 / 3.0;
  somato::writeCsv(path, {"wire", "length_m", "a,b"}, {"biceps", "tri \"long\""}, v, 6);
  EXPECT_EQ(somato::test::readFile(path),
            "wire,length_m,\"a,b\"\n"
            "biceps,0.1,2\n"
            "\"tri \"\"long\"\"\",-3.5,0.333333\n");
  somato::writeCsv(path, {"wire", "x", "y"}, {"r0", "r1"}, v);
  EXPECT_NE(somato::test::readFile(path).find("0.33333333333333331"), std::string::npos);
  EXPECT_THROW(somato::writeCsv(path, {"wire", "x"}, {"r0", "r1"}, v), std::invalid_argument);
  EXPECT_THROW(somato::writeCsv(path, {"wire", "x", "y"}, {"r0"}, v), std::invalid_argument);
}

// ---- real OpenSim files (../shared/data/opensim) --------------------------------------------

int headerInt(const Table& t, const std::string& key) {
  for (const auto& [k, v] : t.header)
    if (k == key) return std::stoi(v);
  ADD_FAILURE() << "no header entry " << key;
  return -1;
}

TEST(StoSharedData, Arm26TutorialInverseKinematics) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const Table t = somato::readSto(data + "/opensim/arm26_tutorial/arm26_InverseKinematics.mot");
  EXPECT_EQ(t.name, "Coordinates");
  EXPECT_TRUE(t.in_degrees);
  EXPECT_EQ(t.rows(), headerInt(t, "nRows"));
  EXPECT_EQ(static_cast<int>(t.labels.size()) + 1, headerInt(t, "nColumns"));
  EXPECT_EQ(t.rows(), 121);
  EXPECT_EQ(t.labels, (std::vector<std::string>{"r_shoulder_elev", "r_elbow_flex"}));
  EXPECT_EQ(t.time_s[0], 0.0);
  EXPECT_EQ(t.time_s[120], 1.0);
  EXPECT_EQ(t.data(0, 1), -0.05440752);
  EXPECT_EQ(t.data(120, 1), 90.17066638);  // the elbow flexes to 90 degrees

  // Our writer's output reads back to the same numbers.
  const Table u = somato::parseSto(somato::formatSto(t), "rewritten");
  EXPECT_EQ(u.labels, t.labels);
  EXPECT_TRUE(u.in_degrees);
  EXPECT_EQ(u.time_s, t.time_s);
  EXPECT_EQ(u.data, t.data);
}

TEST(StoSharedData, Arm26OldSimmHeader) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const Table t = somato::readSto(data + "/opensim/arm26_core_test/arm26_InverseKinematics.mot");
  EXPECT_EQ(t.name, "inverse kinematics");
  // No inDegrees line, but a SIMM motion header: SIMM stores angles in degrees (the elbow
  // flexes to 90.1, which would be 14 turns in radians).
  EXPECT_TRUE(t.in_degrees);
  ASSERT_EQ(t.warnings.size(), 1u);
  EXPECT_EQ(t.warnings[0].line, 5);  // "# SIMM Motion File Header:"
  EXPECT_NE(t.warnings[0].str().find("angles read as degrees"), std::string::npos);
  EXPECT_EQ(t.rows(), headerInt(t, "nRows"));
  EXPECT_EQ(static_cast<int>(t.labels.size()) + 1, headerInt(t, "nColumns"));
  EXPECT_EQ(t.rows(), 121);
  EXPECT_EQ(t.labels.size(), 11u);
  EXPECT_EQ(t.labels.front(), "r_shoulder_elev");
  EXPECT_EQ(t.labels.back(), "r_radius_styloid_tz");
  EXPECT_EQ(t.data(120, t.findColumn("r_elbow_flex")), 90.10762135);
  // A version=1 file without inDegrees and without a SIMM header stays in radians.
  const Table so = somato::readSto(data + "/opensim/arm26_core_test/std_arm26_InverseDynamics.sto");
  EXPECT_FALSE(so.in_degrees);
  EXPECT_TRUE(so.warnings.empty());
}

TEST(StoSharedData, GaitInverseKinematicsAndDynamics) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const Table ik = somato::readSto(data + "/opensim/gait10dof18musc/subject01_walk_IK.mot");
  EXPECT_TRUE(ik.in_degrees);
  EXPECT_EQ(ik.rows(), headerInt(ik, "nRows"));
  EXPECT_EQ(static_cast<int>(ik.labels.size()) + 1, headerInt(ik, "nColumns"));
  EXPECT_EQ(ik.rows(), 151);
  EXPECT_EQ(ik.labels.size(), 10u);
  EXPECT_EQ(ik.labels.front(), "pelvis_tilt");
  EXPECT_EQ(ik.labels.back(), "lumbar_extension");
  EXPECT_EQ(ik.time_s[150], 2.5);
  EXPECT_EQ(ik.data(0, ik.findColumn("hip_flexion_r")), -29.10815989);

  const Table id = somato::readSto(data + "/opensim/gait10dof18musc/subject01_walk_ID.sto");
  EXPECT_FALSE(id.in_degrees);
  EXPECT_EQ(id.rows(), headerInt(id, "nRows"));
  EXPECT_EQ(static_cast<int>(id.labels.size()) + 1, headerInt(id, "nColumns"));
  EXPECT_EQ(id.rows(), 151);
  EXPECT_EQ(id.time_s[0], -0.00000050);  // OpenSim's own time stamps
}

TEST(StoSharedData, GroundReactionFilesWithTrailingTabs) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  // version=1 header whose every line ends in a run of tabs.
  const Table a = somato::readSto(data + "/opensim/gait10dof18musc/subject01_walk_grf.mot");
  EXPECT_EQ(a.name, "subject01_walk1_grf.mot");
  EXPECT_EQ(a.rows(), headerInt(a, "nRows"));
  EXPECT_EQ(static_cast<int>(a.labels.size()) + 1, headerInt(a, "nColumns"));
  EXPECT_EQ(a.rows(), 1501);
  EXPECT_EQ(a.labels.size(), 18u);
  // SIMM header only ("datarows 9009", "datacolumns 19"; counted by hand with awk), label
  // and data lines ending in a tab.
  const Table b = somato::readSto(
      data + "/opensim/gait10dof18musc_SO_spring_core_test/subject01_walk1_grf.mot");
  EXPECT_EQ(b.name, "name subject01_walk1_grf.mot");
  EXPECT_TRUE(b.header.empty());
  EXPECT_EQ(b.rows(), 9009);
  EXPECT_EQ(b.labels.size(), 18u);
  EXPECT_EQ(b.labels.front(), "ground_force_vx");
}

TEST(StoSharedData, RealFileWithDuplicateLabelsRenamesTheRepeats) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  // The gait2392 IK reference repeats the ground_force_* columns (one set per foot): the
  // repeats become 1_ground_force_* (OpenSim's GRF naming), each with a warning.
  const std::string path = data + "/opensim/gait2392_pipeline/subject01_walk1_ik.mot";
  const Table t = somato::readSto(path);
  EXPECT_EQ(t.rows(), 211);
  EXPECT_EQ(t.labels.size(), 164u);
  EXPECT_TRUE(t.in_degrees);  // SIMM header, no inDegrees
  ASSERT_EQ(t.warnings.size(), 10u);
  int renamed = 0;
  for (const auto& w : t.warnings)
    if (w.str().find("duplicate column label") != std::string::npos) {
      ++renamed;
      EXPECT_EQ(w.line, 12);
      EXPECT_NE(w.str().find(path + ":12"), std::string::npos);
    }
  EXPECT_EQ(renamed, 9);
  const int a = t.findColumn("ground_force_vy"), b = t.findColumn("1_ground_force_vy");
  ASSERT_GE(a, 0);
  EXPECT_EQ(b, a + 6);
  EXPECT_GE(t.findColumn("1_ground_torque_z"), 0);
}

TEST(StoSharedData, RealFileWithRepeatedLastTimeDropsTheLastRow) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  // OpenSim's walking kinematics end with two rows at t = 2.499 s (values differing in the
  // last digit): the last row is dropped with a warning.
  const std::string path = data + "/opensim/gait10dof18musc/subject_adjusted_Kinematics_q.sto";
  const Table t = somato::readSto(path);
  ASSERT_EQ(t.warnings.size(), 1u);
  EXPECT_EQ(t.warnings[0].line, 2548);
  EXPECT_NE(t.warnings[0].str().find(path + ":2548"), std::string::npos);
  EXPECT_NE(t.warnings[0].str().find("the last row repeats the time 2.499 of line 2547: dropped"),
            std::string::npos)
      << t.warnings[0].str();
  EXPECT_EQ(t.time_s[t.rows() - 1], 2.499);
  EXPECT_LT(t.time_s[t.rows() - 2], 2.499);
}

TEST(Sto, RelaxationsAreNarrow) {
  // A repeated time before the last row is still an error.
  std::string what;
  try {
    somato::parseSto("t\nendheader\ntime\ta\n0\t1\n0\t2\n1\t3\n", "mid.sto");
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    what = e.what();
  }
  EXPECT_NE(what.find("mid.sto:5"), std::string::npos) << what;
  EXPECT_NE(what.find("time must increase strictly"), std::string::npos) << what;
  // A repeated last time is dropped; a last time going backwards is an error.
  const Table t = somato::parseSto("t\nendheader\ntime\ta\n0\t1\n1\t2\n1\t3\n\n", "end.sto");
  EXPECT_EQ(t.rows(), 2);
  EXPECT_EQ(t.data(1, 0), 2.0);
  ASSERT_EQ(t.warnings.size(), 1u);
  EXPECT_EQ(t.warnings[0].line, 6);
  EXPECT_THROW(somato::parseSto("t\nendheader\ntime\ta\n0\t1\n1\t2\n0.5\t3\n", "back.sto"),
               InputError);
  // Duplicate labels: renamed k_label, skipping names already taken.
  const Table d =
      somato::parseSto("t\nendheader\ntime\ta\tb\ta\t1_a\ta\n0\t1\t2\t3\t4\t5\n", "dup.sto");
  EXPECT_EQ(d.labels, (std::vector<std::string>{"a", "b", "1_a_2", "1_a", "2_a"}));
  EXPECT_EQ(d.warnings.size(), 2u);
  EXPECT_EQ(d.data(0, d.findColumn("2_a")), 5.0);
  // "time" repeated is still an error.
  EXPECT_THROW(somato::parseSto("t\nendheader\ntime\ttime\n0\t1\n", "tt.sto"), InputError);
}

TEST(StoSharedData, EveryOpenSimTableReadsOrFailsCleanly) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  int read = 0;
  for (const auto& entry : fs::recursive_directory_iterator(data + "/opensim")) {
    const auto ext = entry.path().extension().string();
    if (ext != ".sto" && ext != ".mot") continue;
    const std::string path = entry.path().string();
    // Every file loads (the relaxations cover the three that used to be rejected).
    const Table t = somato::readSto(path);
    EXPECT_GT(t.rows(), 0) << path;
    EXPECT_EQ(t.data.rows(), t.rows()) << path;
    for (const auto& [k, v] : t.header) {
      if (k == "nRows") {
        // The two kinematics files count the dropped repeated last row in nRows.
        const bool dropped = !t.warnings.empty() && t.warnings.back().element == "row";
        EXPECT_EQ(t.rows() + (dropped ? 1 : 0), std::stoi(v)) << path;
      }
    }
    ++read;
  }
  EXPECT_EQ(read, 37);
}

}  // namespace table_test
