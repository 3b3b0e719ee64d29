// Tests for the .trc reader and writer (core/src/motion/trc.cpp).
#include <somato/core/motion/trc.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "test_support.h"

namespace somato {
namespace trc_test {

using test::expectInputError;

const char* kSmall =
    "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumF"
    "rames\n"
    "100\t100\t3\t2\tmm\t100\t1\t3\n"
    "Frame#\tTime\tA\t\t\tB\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "1\t0\t1\t2\t3\t4\t5\t6\n"
    "2\t0.01\t1.5\t2.5\t3.5\t\t\t\n"
    "3\t0.02\t1e3\t-2\tNaN\t7\t8\t9\n";

TEST(Trc, ParsesUnitsMissingMarkersAndRows) {
  const TrcFile t = parseTrc(kSmall, "small.trc");
  EXPECT_EQ(t.markerCount(), 2);
  EXPECT_EQ(t.marker_names[1], "B");
  EXPECT_EQ(t.frames(), 3);
  EXPECT_EQ(t.data_rate_Hz, 100);
  EXPECT_EQ(t.units, "mm");
  EXPECT_EQ(t.unit_to_m, 1e-3);
  EXPECT_EQ(t.positions(2, 0), 1000.0);
  EXPECT_TRUE(std::isnan(t.positions(1, 3)) && std::isnan(t.positions(1, 5)));
  EXPECT_TRUE(std::isnan(t.positions(2, 2)));
  EXPECT_EQ(t.positionM(0, 1), Eigen::Vector3d(0.004, 0.005, 0.006));
  EXPECT_TRUE(t.warnings.empty());
  EXPECT_EQ(t.findMarker("A"), 0);
  EXPECT_EQ(t.findMarker("C"), -1);
}

TEST(Trc, RoundTripIsExact) {
  TrcFile t = parseTrc(kSmall, "small.trc");
  t.units = "m";
  t.unit_to_m = 1;
  t.positions(0, 0) = 0.1 + 1e-17 * 3;  // a number needing 17 digits
  t.positions(1, 0) = std::nextafter(1.0, 2.0);
  const std::string dir = test::tempDir("trc_roundtrip");
  writeTrc(t, dir + "/out.trc");
  const TrcFile r = readTrc(dir + "/out.trc");
  EXPECT_EQ(r.marker_names, t.marker_names);
  EXPECT_EQ(r.units, "m");
  EXPECT_EQ(r.time_s, t.time_s);
  EXPECT_EQ(r.frame_numbers, t.frame_numbers);
  ASSERT_EQ(r.positions.rows(), 3);
  for (int i = 0; i < r.positions.size(); ++i) {
    const double a = t.positions.data()[i], b = r.positions.data()[i];
    EXPECT_TRUE((std::isnan(a) && std::isnan(b)) || a == b) << i << ": " << a << " vs " << b;
  }
  EXPECT_TRUE(r.warnings.empty());
}

TEST(Trc, OpenSimFilesMatchTheirHeaders) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  struct Case {
    const char* file;
    int markers, frames;
    double rate;
    const char *first, *last;
  };
  const Case cases[] = {
      {"opensim/gait10dof18musc/subject01_walk.trc", 41, 151, 60, "R.ASIS", nullptr},
      {"opensim/gait2392_pipeline/subject01_walk1.trc", 41, 151, 60, "R.ASIS", nullptr},
      {"opensim/arm26_tutorial/arm26_elbow_flex.trc", 3, 121, 120, "r_acromion",
       "r_radius_styloid"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const TrcFile t = readTrc(data + "/" + c.file);
    EXPECT_EQ(t.markerCount(), c.markers);
    EXPECT_EQ(t.frames(), c.frames);
    EXPECT_EQ(t.data_rate_Hz, c.rate);
    EXPECT_EQ(t.units, "mm");
    EXPECT_EQ(t.marker_names.front(), c.first);
    if (c.last) {
      EXPECT_EQ(t.marker_names.back(), c.last);
    }
    EXPECT_TRUE(t.warnings.empty());
    // Times advance by about one sample period.
    const double dt = (t.time_s(t.frames() - 1) - t.time_s(0)) / (t.frames() - 1);
    EXPECT_NEAR(dt, 1.0 / c.rate, 0.05 / c.rate);
    EXPECT_EQ(t.frame_numbers(0), 1);
  }
  const TrcFile w = readTrc(data + "/opensim/gait10dof18musc/subject01_walk.trc");
  // First row, first marker (R.ASIS): 617.247620 1055.275020 170.781980 mm.
  EXPECT_EQ(w.positions(0, 0), 617.247620);
  EXPECT_EQ(w.positions(0, 2), 170.781980);
  EXPECT_NEAR(w.positionM(0, 0).y(), 1.05527502, 1e-12);
}

TEST(Trc, BadInput) {
  expectInputError([] { readTrc("/nonexistent/a.trc"); }, {"/nonexistent/a.trc", "cannot read the TRC marker file: the file does not exist"});
  expectInputError([] { parseTrc("PathFileType\t4\n", "short.trc"); },
                   {"short.trc", "5 header lines"});
  std::string s = kSmall;
  std::string bad = s;
  bad.replace(bad.find("\tmm\t"), 4, "\tfurlong\t");
  expectInputError([&] { parseTrc(bad, "u.trc"); }, {"u.trc:3", "unknown length unit 'furlong'"});
  bad = s;
  bad.replace(bad.find("1.5\t2.5"), 3, "abc");
  expectInputError([&] { parseTrc(bad, "n.trc"); },
                   {"n.trc:8", "marker 'A' X: 'abc' is not a number"});
  bad = s;
  bad.replace(bad.find("0.02"), 4, "0.00");
  expectInputError([&] { parseTrc(bad, "t.trc"); }, {"t.trc:9", "does not increase"});
  bad = s;
  bad.replace(bad.find("\t3\t2\tmm"), 7, "\t3\t5\tmm");
  expectInputError([&] { parseTrc(bad, "m.trc"); },
                   {"m.trc:4", "2 marker names but NumMarkers = 5"});
  bad = s + "4\t0.03\t1\t2\t3\t4\t5\t6\t7\n";
  expectInputError([&] { parseTrc(bad, "f.trc"); }, {"f.trc:10", "more than the 8"});
  bad = s.substr(0, s.find("1\t0\t1"));
  expectInputError([&] { parseTrc(bad, "e.trc"); }, {"e.trc", "no data rows"});
  // A short row is read with NaN and reported.
  const TrcFile t = parseTrc(s + "4\t0.03\t1\t2\t3\n", "short_row.trc");
  EXPECT_TRUE(std::isnan(t.positions(3, 3)));
  ASSERT_EQ(t.warnings.size(), 2u);  // short row; NumFrames 3 vs 4 rows
  EXPECT_EQ(t.warnings[0].line, 10);
}

TEST(Trc, WrongMagicAndBinaryInput) {
  // A BVH file, and the first bytes of a C3D file, given as .trc.
  expectInputError([] { parseTrc("HIERARCHY\nROOT hips\n{\n}\nMOTION\nFrames: 0\n", "bvh.trc"); },
                   {"bvh.trc:1", "line 1 must start with 'PathFileType'"});
  std::string c3d("\x02\x50\x1a\x00\x00\x00\x01\x00", 8);
  c3d += std::string(504, '\0') + "\n\n\n\n\n";
  expectInputError([&] { parseTrc(c3d, "c3d.trc"); }, {"c3d.trc:1", "PathFileType"});
  // Right magic, unknown keys on line 2: no NumMarkers, no DataRate (both reported).
  std::string s = kSmall;
  s.replace(s.find("DataRate"), 8, "Rate");
  s.replace(s.find("NumMarkers"), 10, "Markers");
  expectInputError([&] { parseTrc(s, "keys.trc"); }, {"keys.trc:2", "no NumMarkers", "keys.trc:3",
                                                      "DataRate must be a positive number"});
  // The same marker name twice: which column a model marker means is ambiguous.
  s = kSmall;
  s.replace(s.find("\tB\t\t\n"), 5, "\tA\t\t\n");
  expectInputError([&] { parseTrc(s, "dup.trc"); }, {"dup.trc:4", "duplicate marker name 'A'"});
}

TEST(Trc, NanOnlyMarkersAreReportedOrRejected) {
  // Marker B empty in every row: read (NaN) with a warning naming it.
  std::string s = kSmall;
  s.replace(s.find("\t4\t5\t6\n"), 7, "\t\t\t\n");
  s.replace(s.find("\t7\t8\t9\n"), 7, "\tNaN\tNaN\tNaN\n");
  const TrcFile t = parseTrc(s, "b.trc");
  EXPECT_TRUE(t.positions.middleCols(3, 3).array().isNaN().all());
  ASSERT_EQ(t.warnings.size(), 1u);
  EXPECT_NE(t.warnings[0].str().find("1 marker is missing in every row: 'B'"), std::string::npos)
      << t.warnings[0].str();
  // A marker with one coordinate missing in each row counts as missing (IK drops it).
  s = kSmall;
  s.replace(s.find("\t4\t5\t6\n"), 7, "\t4\t\t6\n");
  s.replace(s.find("\t7\t8\t9\n"), 7, "\t7\t8\t\n");
  EXPECT_EQ(parseTrc(s, "b.trc").warnings.size(), 1u);
  // Every marker missing everywhere: nothing usable, an error.
  s = kSmall;
  s = s.substr(0, s.find("1\t0\t1")) + "1\t0\t\t\t\t\t\t\n2\t0.01\n3\t0.02\tNaN\t\t\t\t\t\n";
  expectInputError([&] { parseTrc(s, "none.trc"); },
                   {"none.trc", "every one of the 2 markers is missing", "all 3 rows"});
}

TEST(Trc, EveryTruncationLoadsWithAWarningOrFailsClearly) {
  // Each prefix of a valid file: an InputError naming the file, or a table of the right
  // shape; a prefix that drops a row must say so (NumFrames, short row or no final line
  // break), never return fewer rows silently.
  const std::string s = kSmall;
  const std::size_t last_row = s.find("3\t0.02");
  int loaded = 0, rejected = 0;
  for (std::size_t n = 0; n < s.size(); ++n) {
    SCOPED_TRACE(n);
    try {
      const TrcFile t = parseTrc(s.substr(0, n), "cut.trc");
      ++loaded;
      EXPECT_EQ(t.positions.rows(), t.frames());
      EXPECT_EQ(t.positions.cols(), 3 * t.markerCount());
      EXPECT_FALSE(t.warnings.empty()) << "prefix of " << n << " bytes read without a warning";
      if (n < last_row) {
        bool numframes = false;
        for (const Diagnostic& w : t.warnings)
          numframes |= w.str().find("NumFrames = 3") != std::string::npos;
        EXPECT_TRUE(numframes);
      }
    } catch (const InputError& e) {
      ++rejected;
      EXPECT_NE(std::string(e.what()).find("cut.trc"), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(loaded, 10);
  EXPECT_GT(rejected, 10);
}

TEST(Trc, ImplausibleCoordinatesAreRejectedWithTheirLine) {
  std::string text = kSmall;
  text.replace(text.find("1e3\t-2"), 3, "1e308");
  expectInputError([&] { parseTrc(text, "far.trc"); },
                   {"far.trc:9", "marker 'A' X = 1e308 is beyond 1e8 file units"});
}

}  // namespace trc_test
}  // namespace somato
