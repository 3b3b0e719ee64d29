// Tests of core/src/motion/external_loads.cpp: OpenSim ExternalLoads .xml (all three layouts in
// ../shared/data/opensim) with their GRF .mot files, C3D force platforms -> loads, the lab
// frame rotation, resampling and filtering, and bad inputs.
#include <somato/core/io/table.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/external_loads.h>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace somato {
namespace external_loads_test {

/// The fields of the data line whose first field is `time_text` in a whitespace-separated
/// file (an oracle independent of the table reader). Empty if absent.
std::vector<double> rawRow(const std::string& path, const std::string& time_text) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string first;
    if (!(s >> first) || first != time_text) continue;
    std::vector<double> v{std::stod(first)};
    std::string x;
    while (s >> x) v.push_back(std::stod(x));
    return v;
  }
  return {};
}

/// Column index (0 = time) of `label` in the label line of a raw file.
int rawColumn(const std::string& path, const std::string& label) {
  std::ifstream in(path);
  std::string line;
  bool after = false;
  while (std::getline(in, line)) {
    if (!after) {
      after = line.find("endheader") != std::string::npos;
      continue;
    }
    std::istringstream s(line);
    std::string x;
    int c = 0;
    while (s >> x) {
      if (x == label) return c;
      ++c;
    }
    return -1;
  }
  return -1;
}

TEST(ExternalLoadsShared, Gait10dofVersion30000WithItsGrfMot) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string dir = data + "/opensim/gait10dof18musc";
  const ExternalLoadsFile f = readExternalLoadsXml(dir + "/subject01_walk_grf.xml");
  EXPECT_EQ(f.version, 30000);
  EXPECT_EQ(f.name, "WalkingGRF");
  EXPECT_EQ(f.datafile, "subject01_walk_grf.mot");
  EXPECT_EQ(f.datafile_path, dir + "/subject01_walk_grf.mot");
  ASSERT_EQ(f.forces.size(), 2u);
  EXPECT_EQ(f.forces[0].name, "right");
  EXPECT_EQ(f.forces[0].line, 5);
  EXPECT_EQ(f.forces[0].applied_to_body, "calcn_r");
  EXPECT_EQ(f.forces[0].force_expressed_in_body, "ground");
  EXPECT_EQ(f.forces[0].point_expressed_in_body, "ground");
  EXPECT_EQ(f.forces[0].force_identifier, "ground_force_v");
  EXPECT_EQ(f.forces[0].point_identifier, "ground_force_p");
  EXPECT_EQ(f.forces[0].torque_identifier, "ground_torque_");
  EXPECT_EQ(f.forces[0].data_source_name, "Unassigned");
  EXPECT_FALSE(f.forces[0].disabled);
  EXPECT_EQ(f.forces[1].applied_to_body, "calcn_l");
  EXPECT_EQ(f.forces[1].force_identifier, "1_ground_force_v");

  const std::vector<LoadTrack> t = readExternalLoads(dir + "/subject01_walk_grf.xml");
  ASSERT_EQ(t.size(), 2u);
  const std::string mot = dir + "/subject01_walk_grf.mot";
  const char* right[9] = {"ground_force_vx", "ground_force_vy", "ground_force_vz",
                          "ground_force_px", "ground_force_py", "ground_force_pz",
                          "ground_torque_x", "ground_torque_y", "ground_torque_z"};
  const char* left[9] = {"1_ground_force_vx", "1_ground_force_vy", "1_ground_force_vz",
                         "1_ground_force_px", "1_ground_force_py", "1_ground_force_pz",
                         "1_ground_torque_x", "1_ground_torque_y", "1_ground_torque_z"};
  EXPECT_EQ(t[0].body, "calcn_r");
  EXPECT_EQ(t[1].body, "calcn_l");
  for (const LoadTrack& tr : t) {
    EXPECT_TRUE(tr.has_force && tr.has_point && tr.has_torque);
    EXPECT_EQ(tr.force_frame, "ground");
    EXPECT_EQ(tr.time_s.size(), 1501);
    EXPECT_EQ(tr.file, mot);
  }
  // Values at given times equal the file's text (rows found independently of the reader).
  for (const char* time : {"0", "0.0017", "1.2", "2.5"}) {
    const std::vector<double> raw = rawRow(mot, time);
    ASSERT_EQ(raw.size(), 19u) << time;
    int row = -1;
    for (int k = 0; k < t[0].time_s.size(); ++k)
      if (t[0].time_s[k] == raw[0]) row = k;
    ASSERT_GE(row, 0) << time;
    for (int c = 0; c < 9; ++c) {
      EXPECT_EQ(t[0].values(row, c), raw[rawColumn(mot, right[c])]) << time << " " << right[c];
      EXPECT_EQ(t[1].values(row, c), raw[rawColumn(mot, left[c])]) << time << " " << left[c];
    }
  }
  // At t = 0 the right foot bears 745 N vertically at CoP (0.379, -0.0075, 0.128) m.
  EXPECT_EQ(t[0].values(0, 1), 745.4661142);
  EXPECT_EQ(t[0].values(0, 3), 0.37898285);
  EXPECT_EQ(t[0].values(0, 4), -0.0075);
  EXPECT_EQ(t[0].values(0, 5), 0.12774652);
  // Resampled at the file's own time stamps: the samples back (spline through them).
  const Eigen::VectorXd times = t[0].time_s.segment(100, 50);
  const Eigen::MatrixXd v = resampleLoadTrack(t[0], times);
  EXPECT_LT((v - t[0].values.middleRows(100, 50)).cwiseAbs().maxCoeff(), 1e-9);
  // Between samples (every 1/600 s): within the range of the neighbours' values plus 1 N.
  Eigen::VectorXd mid(1);
  mid[0] = 0.5 * (t[0].time_s[700] + t[0].time_s[701]);
  const Eigen::MatrixXd m = resampleLoadTrack(t[0], mid);
  const double lo = std::min(t[0].values(700, 1), t[0].values(701, 1)) - 1;
  const double hi = std::max(t[0].values(700, 1), t[0].values(701, 1)) + 1;
  EXPECT_GT(m(0, 1), lo);
  EXPECT_LT(m(0, 1), hi);
}

TEST(ExternalLoadsShared, Version40000AndSimmHeaderMot) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string dir = data + "/opensim/gait10dof18musc_SO_spring_core_test";
  const ExternalLoadsFile f = readExternalLoadsXml(dir + "/externalForces.xml");
  EXPECT_EQ(f.version, 40000);
  ASSERT_EQ(f.forces.size(), 2u);
  EXPECT_EQ(f.forces[1].name, "LeftForce");
  EXPECT_EQ(f.forces[1].torque_identifier, "l_ground_torque_");
  EXPECT_TRUE(f.forces[1].data_source_name.empty());
  const std::vector<LoadTrack> t = readExternalLoads(dir + "/externalForces.xml");
  ASSERT_EQ(t.size(), 2u);
  ASSERT_EQ(t[1].time_s.size(), 9009);
  const std::string mot = dir + "/subject01_walk1_grf.mot";
  const std::vector<double> raw = rawRow(mot, "0.00830000");
  ASSERT_EQ(raw.size(), 19u);
  EXPECT_EQ(t[1].time_s[5], 0.0083);
  EXPECT_EQ(t[1].values(5, 1), raw[rawColumn(mot, "l_ground_force_vy")]);
  EXPECT_EQ(t[1].values(5, 3), raw[rawColumn(mot, "l_ground_force_px")]);
  EXPECT_EQ(t[1].values(5, 8), raw[rawColumn(mot, "l_ground_torque_z")]);
}

TEST(ExternalLoadsShared, Version20302PaddedValuesAndDuplicateLabelFile) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string dir = data + "/opensim/gait2392_pipeline";
  const ExternalLoadsFile f = readExternalLoadsXml(dir + "/subject01_walk1_grf.xml");
  EXPECT_EQ(f.version, 20302);
  EXPECT_EQ(f.datafile, "subject01_walk1_grf.mot");  // written " subject01_walk1_grf.mot "
  ASSERT_EQ(f.forces.size(), 2u);
  EXPECT_EQ(f.forces[0].applied_to_body, "calcn_r");
  EXPECT_EQ(f.forces[1].force_identifier, "1_ground_force_v");
  const std::vector<LoadTrack> t = readExternalLoads(dir + "/subject01_walk1_grf.xml");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].values(0, 0), 101.5119767);
  // The IK file of the same trial repeats ground_force_* per foot; the reader renames the
  // repeats 1_ground_force_*, so the same ExternalLoads identifiers select them.
  std::vector<Diagnostic> warnings;
  const std::vector<LoadTrack> ik = readExternalLoads(dir + "/subject01_walk1_grf.xml",
                                                      dir + "/subject01_walk1_ik.mot", &warnings);
  ASSERT_EQ(ik.size(), 2u);
  EXPECT_EQ(warnings.size(), 10u);  // 9 renamed labels + SIMM header read in degrees
  const std::string path = dir + "/subject01_walk1_ik.mot";
  const int c_first = rawColumn(path, "ground_force_vy");
  const std::vector<double> raw = rawRow(path, "0.51700000000000002000");
  ASSERT_GT(raw.size(), 100u);
  EXPECT_EQ(ik[0].values(1, 1), raw[c_first]);
  // The second ground_force_vy column is 6 after the first (vx..pz of the first plate).
  EXPECT_EQ(ik[1].values(1, 1), raw[c_first + 6]);
}

// ---- bad inputs -------------------------------------------------------------------------

const char* kXml = R"(<?xml version="1.0"?>
<OpenSimDocument Version="40000">
  <ExternalLoads name="x">
    <objects>
      <ExternalForce name="right">
        <applied_to_body>calcn_r</applied_to_body>
        <force_identifier>F_</force_identifier>
        <point_identifier>P_</point_identifier>
        <torque_identifier>T_</torque_identifier>
      </ExternalForce>
    </objects>
    <datafile>grf.mot</datafile>
  </ExternalLoads>
</OpenSimDocument>
)";

Table grfTable(const std::string& labels) {
  std::istringstream s(labels);
  int n = 0;
  std::string x, text = "grf\nendheader\ntime";
  while (s >> x) {
    ++n;
    text += "\t" + x;
  }
  text += "\n";
  for (int r = 0; r < 5; ++r) {
    text += std::to_string(0.1 * r);
    for (int c = 0; c < n; ++c) text += "\t" + std::to_string(r + 10 * c);
    text += "\n";
  }
  return parseSto(text, "grf.mot");
}

TEST(ExternalLoadsBadInput, XmlProblemsNameFileLineAndElement) {
  test::expectInputError([] { parseExternalLoadsXml("<OpenSimDocument><ExternalLoads>", "a.xml"); },
                         {"a.xml", "XML syntax error"});
  // An empty file: our words, not the XML library's dump.
  try {
    parseExternalLoadsXml("", "empty.xml");
    ADD_FAILURE() << "accepted an empty file";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("empty.xml: element 'xml': XML syntax error: the document is empty"),
              std::string::npos)
        << what;
    EXPECT_EQ(what.find("ErrorID="), std::string::npos) << what;
  }
  test::expectInputError([] { parseExternalLoadsXml("<OpenSimDocument/>", "b.xml"); },
                         {"b.xml:1", "no <ExternalLoads> element"});
  std::string s = kXml;
  s.replace(s.find("<applied_to_body>calcn_r</applied_to_body>"), 42, "");
  test::expectInputError([&] { parseExternalLoadsXml(s, "c.xml"); },
                         {"c.xml:5", "ExternalForce", "right", "no <applied_to_body>"});
  s = kXml;
  s.replace(s.find("<force_identifier>F_</force_identifier>"), 39, "");
  test::expectInputError([&] { parseExternalLoadsXml(s, "d.xml"); },
                         {"d.xml:5", "point_identifier", "without a <force_identifier>"});
  s = kXml;
  s.replace(s.find("ExternalForce name"), 13, "PrescribedForce");
  s.replace(s.find("</ExternalForce>"), 16, "</PrescribedForce>");
  test::expectInputError([&] { parseExternalLoadsXml(s, "e.xml"); },
                         {"e.xml:5", "PrescribedForce", "only <ExternalForce>"});
  test::expectInputError([] { readExternalLoadsXml("/nonexistent/loads.xml"); },
                         {"/nonexistent/loads.xml", "cannot read the ExternalLoads file: the file does not exist"});
}

TEST(ExternalLoadsBadInput, MissingOrAmbiguousColumnsNameTheForceAndDataFile) {
  const ExternalLoadsFile f = parseExternalLoadsXml(kXml, "loads.xml");
  // Good: 9 columns, suffixes in a shuffled order are put back to x, y, z.
  const Table good = grfTable("F_z F_x F_y P_x P_y P_z T_x T_y T_z");
  const std::vector<LoadTrack> t = loadTracksFromOpenSim(f, good, "grf.mot");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].values(2, 0), good.data(2, 1));  // fx from column F_x
  EXPECT_EQ(t[0].values(2, 2), good.data(2, 0));  // fz from column F_z
  // Missing torque column.
  test::expectInputError(
      [&] { loadTracksFromOpenSim(f, grfTable("F_x F_y F_z P_x P_y P_z T_x T_y"), "grf.mot"); },
      {"loads.xml:5", "ExternalForce", "right", "torque_identifier 'T_'", "grf.mot",
       "selects 2 columns (T_x, T_y)"});
  // An identifier selecting 4 columns.
  test::expectInputError(
      [&] {
        loadTracksFromOpenSim(f, grfTable("F_x F_y F_z F_w P_x P_y P_z T_x T_y T_z"), "grf.mot");
      },
      {"force_identifier 'F_'", "selects 4 columns"});
  // No datafile anywhere.
  std::string s = kXml;
  s.replace(s.find("<datafile>grf.mot</datafile>"), 28, "");
  const std::string path = test::tempDir("extloads_nodata") + "/loads.xml";
  std::ofstream(path) << s;
  test::expectInputError([&] { readExternalLoads(path); }, {path, "no <datafile>"});
  // Times not covering the motion.
  Eigen::VectorXd motion = Eigen::VectorXd::LinSpaced(11, 0.0, 0.5);
  test::expectInputError(
      [&] { resampleLoadTrack(t[0], motion); },
      {"grf.mot", "right", "cover 0 to 0.4 s", "does not cover the motion's 0 to 0.5 s"});
  EXPECT_NO_THROW(resampleLoadTrack(t[0], Eigen::VectorXd::LinSpaced(5, 0.0, 0.4 + 5e-7)));
}

TEST(ExternalLoads, SomatoTableAndDisabledForce) {
  const Table t = parseSto(
      "l\nendheader\ntime\tfoot.fx\tfoot.fy\tfoot.fz\tfoot.mz\n0\t1\t2\t3\t4\n1\t1\t2\t3\t5\n",
      "l.sto");
  const std::vector<LoadTrack> tr = loadTracksFromSomatoTable(t, "l.sto");
  ASSERT_EQ(tr.size(), 1u);
  EXPECT_EQ(tr[0].body, "foot");
  EXPECT_FALSE(tr[0].has_point);
  EXPECT_TRUE(tr[0].has_torque);
  EXPECT_EQ(tr[0].values(1, 8), 5.0);
  test::expectInputError(
      [] {
        loadTracksFromSomatoTable(
            parseSto("l\nendheader\ntime\tfoot.fx\tfoot.q\n0\t1\t2\n", "m.sto"), "m.sto");
      },
      {"m.sto", "foot.q", "expected <body>.fx"});
  std::string s = kXml;
  s.insert(s.find("<applied_to_body>"), "<isDisabled> true </isDisabled>");
  const ExternalLoadsFile f = parseExternalLoadsXml(s, "loads.xml");
  EXPECT_TRUE(f.forces[0].disabled);
  std::vector<Diagnostic> w;
  EXPECT_TRUE(
      loadTracksFromOpenSim(f, grfTable("F_x F_y F_z P_x P_y P_z T_x T_y T_z"), "grf.mot", &w)
          .empty());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].str().find("isDisabled"), std::string::npos);
}

// ---- lab frame, C3D ---------------------------------------------------------------------

TEST(ExternalLoads, LabToModelRotation) {
  const Eigen::Matrix3d R = labToModelRotation("z-up");
  EXPECT_EQ(R * Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 1, 0));   // up stays up
  EXPECT_EQ(R * Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 0, 0));   // anterior kept
  EXPECT_EQ(R * Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, -1));  // lab left -> -z
  EXPECT_DOUBLE_EQ(R.determinant(), 1.0);
  EXPECT_EQ(labToModelRotation("y-up"), Eigen::Matrix3d::Identity());
  EXPECT_EQ(labToModelRotation("0,1,0, -1,0,0, 0,0,1") * Eigen::Vector3d(1, 0, 0),
            Eigen::Vector3d(0, -1, 0));
  EXPECT_THROW(labToModelRotation("1,0,0,0,1,0,0,0,-1"), std::invalid_argument);  // reflection
  EXPECT_THROW(labToModelRotation("x-up"), std::invalid_argument);
  EXPECT_THROW(labToModelRotation("1,0,0"), std::invalid_argument);
}

TEST(ExternalLoadsShared, C3dPlatformsMatchTheReader) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string path = data + "/c3d/ezc3d/Qualisys.c3d";
  const C3dFile c3d = readC3d(path);
  ASSERT_EQ(c3d.force_plates.size(), 2u);
  C3dLoadOptions o;
  o.plate_bodies = {{2, "foot_l"}, {1, "foot_r"}};
  o.lab_origin_in_model_m = Eigen::Vector3d(0.1, 0.2, 0.3);
  const std::vector<LoadTrack> t = loadTracksFromC3d(c3d, o);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].body, "foot_l");
  EXPECT_EQ(t[1].name, "platform1");
  const Eigen::Matrix3d R = labToModelRotation("z-up");
  double worst_wrench = 0, max_up = 0;
  int loaded = 0;
  for (int k = 0; k < 2; ++k) {
    const C3dForcePlate& p = c3d.force_plates[k == 0 ? 1 : 0];
    const LoadTrack& tr = t[k];
    ASSERT_EQ(tr.time_s.size(), p.force_N.cols());
    EXPECT_DOUBLE_EQ(tr.time_s[10], 10 / c3d.analog_rate_Hz);
    for (int s = 0; s < tr.time_s.size(); s += 7) {
      const Eigen::Vector3d F = tr.values.block<1, 3>(s, 0).transpose();
      const Eigen::Vector3d C = tr.values.block<1, 3>(s, 3).transpose();
      const Eigen::Vector3d T = tr.values.block<1, 3>(s, 6).transpose();
      EXPECT_LT((F - R * p.force_N.col(s)).norm(), 1e-12);
      EXPECT_LT((C - (R * p.centre_m + o.lab_origin_in_model_m)).norm(), 1e-12);
      // The same wrench as the reader's force at its CoP plus its free moment.
      if (std::isfinite(p.cop_m(0, s))) {
        const Eigen::Vector3d cop = R * p.cop_m.col(s) + o.lab_origin_in_model_m;
        const Eigen::Vector3d about_cop = T + (C - cop).cross(F);
        worst_wrench = std::max(worst_wrench,
                                (about_cop - R * p.free_moment_Nm.col(s)).norm() / (1 + F.norm()));
      }
      // The force holds the subject up: with Z up in the lab it points along model +Y.
      if (F.norm() > 100) {
        ++loaded;
        EXPECT_GT(F.y(), 0.5 * F.norm()) << "plate " << k << " sample " << s;
        max_up = std::max(max_up, F.y());
      }
    }
  }
  EXPECT_LT(worst_wrench, 1e-9);
  EXPECT_GT(loaded, 10);
  EXPECT_GT(max_up, 300);
  o.plate_bodies = {{3, "foot_r"}};
  test::expectInputError([&] { loadTracksFromC3d(c3d, o); },
                         {path, "no force platform 3", "2 usable"});
  o.plate_bodies = {{1, "foot_r"}, {1, "foot_l"}};
  test::expectInputError([&] { loadTracksFromC3d(c3d, o); }, {path, "platform 1 is mapped twice"});
}

TEST(ExternalLoads, FilteringRemovesNoiseAndKeepsSlowLoads) {
  LoadTrack tr;
  tr.name = "t";
  tr.file = "x.mot";
  const int n = 1001;  // 1 kHz, 1 s
  tr.time_s = Eigen::VectorXd::LinSpaced(n, 0.0, 1.0);
  tr.values = Eigen::MatrixXd::Zero(n, 9);
  for (int k = 0; k < n; ++k) {
    const double t = tr.time_s[k];
    tr.values(k, 1) =
        700 + 100 * std::sin(2 * M_PI * 1.0 * t) + 20 * std::sin(2 * M_PI * 120.0 * t);
    tr.values(k, 4) = 0.25;  // constant point
  }
  const Eigen::VectorXd grid = Eigen::VectorXd::LinSpaced(101, 0.0, 1.0);
  const Eigen::MatrixXd raw = resampleLoadTrack(tr, grid, 0),
                        filt = resampleLoadTrack(tr, grid, 6.0);
  double err_raw = 0, err_filt = 0;
  for (int k = 10; k < 91; ++k) {  // away from the edges
    const double clean = 700 + 100 * std::sin(2 * M_PI * grid[k]);
    err_raw = std::max(err_raw, std::abs(raw(k, 1) - clean));
    err_filt = std::max(err_filt, std::abs(filt(k, 1) - clean));
    EXPECT_NEAR(filt(k, 4), 0.25, 1e-12);
  }
  EXPECT_GT(err_raw, 5.0);
  EXPECT_LT(err_filt, 0.5);
  test::expectInputError([&] { resampleLoadTrack(tr, grid, 600.0); },
                         {"x.mot", "filtering the loads"});
}

// ---------------------------------------------------------------------------------------
// Automatic plate-to-body assignment.

/// Two plates along model x (Y up), 2 s at 1 kHz; two feet (origins 5 cm above the floor,
/// z = +-0.1 m) at 100 Hz. Plate 1: foot_r (samples 200-600), then foot_l (1000-1400);
/// plate 2: foot_l (500-900, overlapping plate 1's first contact: double support), then a
/// load nobody stands near (1550-1800). Below-threshold noise everywhere else.
struct WalkScene {
  std::vector<PlateSignal> plates;
  std::vector<CandidatePoints> feet;
  C3dFile c3d;  // the same plates as a C3D file (lab = model frame, "y-up")
  struct Contact {
    int plate, first, last, foot;  // foot -1: nobody
  };
  std::vector<Contact> truth = {
      {1, 200, 600, 0}, {1, 1000, 1400, 1}, {2, 500, 900, 1}, {2, 1550, 1800, -1}};
  Eigen::Vector3d far_cop{0.85, 0, 0};
};

Eigen::Vector3d footAt(int foot, double t) {
  auto ramp = [](double t, double t0, double t1, double x0, double x1) {
    if (t <= t0) return x0;
    if (t >= t1) return x1;
    return x0 + (x1 - x0) * (t - t0) / (t1 - t0);
  };
  double x;
  if (foot == 0) {
    x = ramp(t, 0.65, 1.0, 0.2, 1.5);
  } else {
    x = t < 0.5   ? ramp(t, 0.2, 0.45, -0.4, 0.8)
        : t < 1.2 ? ramp(t, 0.92, 0.98, 0.8, 0.2)
                  : ramp(t, 1.45, 1.5, 0.2, -0.4);
  }
  return {x, 0.05, foot == 0 ? 0.1 : -0.1};
}

WalkScene walkScene() {
  WalkScene w;
  const int n = 2001;
  const Eigen::Vector3d centres[2] = {{0.25, 0, 0}, {0.85, 0, 0}};
  w.c3d.path = "walk.c3d";
  w.c3d.analog_rate_Hz = 1000;
  w.c3d.analog_per_frame = 10;
  w.c3d.point_rate_Hz = 100;
  for (int p = 0; p < 2; ++p) {
    PlateSignal s;
    s.plate = p + 1;
    s.time_s = Eigen::VectorXd::LinSpaced(n, 0.0, 2.0);
    s.force_N = Eigen::Matrix3Xd::Zero(3, n);
    s.cop_m = Eigen::Matrix3Xd::Constant(3, n, std::numeric_limits<double>::quiet_NaN());
    s.samples_per_frame = 10;
    s.first_frame = 1;
    C3dForcePlate fp;
    fp.type = 2;
    fp.centre_m = centres[p];
    fp.moment_Nm = Eigen::Matrix3Xd::Zero(3, n);
    for (int k = 0; k < n; ++k) {
      const double t = s.time_s[k];
      s.force_N.col(k) =
          Eigen::Vector3d(3 * std::sin(40 * t + p), 15 * std::sin(7 * t + p), 2 * std::cos(30 * t));
      for (const auto& c : w.truth) {
        if (c.plate != p + 1 || k < c.first || k > c.last) continue;
        const double a = static_cast<double>(k - c.first) / (c.last - c.first);  // heel -> toe
        s.force_N.col(k) = Eigen::Vector3d(30 * (a - 0.5), 650 * (1 + 0.2 * std::sin(M_PI * a)), 5);
        const Eigen::Vector3d cop =
            c.foot >= 0
                ? Eigen::Vector3d(footAt(c.foot, t) + Eigen::Vector3d(-0.05 + 0.2 * a, -0.05, 0))
                : w.far_cop;
        s.cop_m.col(k) = cop;
      }
      fp.moment_Nm.col(k) =
          s.cop_m.col(k).allFinite()
              ? Eigen::Vector3d((s.cop_m.col(k) - fp.centre_m).cross(s.force_N.col(k)))
              : Eigen::Vector3d(0.01, 0.02, 0.03);
    }
    fp.force_N = s.force_N;
    fp.cop_m = s.cop_m;
    w.c3d.force_plates.push_back(fp);
    w.plates.push_back(s);
  }
  for (int f = 0; f < 2; ++f) {
    CandidatePoints c;
    c.body = f == 0 ? "foot_r" : "foot_l";
    c.what = "origin";
    c.time_s = Eigen::VectorXd::LinSpaced(201, 0.0, 2.0);
    c.point_m.resize(3, 201);
    for (int k = 0; k < 201; ++k) c.point_m.col(k) = footAt(f, c.time_s[k]);
    w.feet.push_back(c);
  }
  // foot_l's point is missing (marker drop-out) for 0.1 s in the middle of its plate-1 contact.
  for (int k = 110; k <= 120; ++k)
    w.feet[1].point_m.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
  return w;
}

TEST(PlateAssignment, AlternatingFeetSharedPlateAndAFarContact) {
  const WalkScene w = walkScene();
  const PlateAssignment a = assignPlatesToBodies(w.plates, w.feet, {}, "walk.c3d");
  ASSERT_EQ(a.contacts.size(), w.truth.size());
  for (std::size_t i = 0; i < w.truth.size(); ++i) {
    const PlateContact& c = a.contacts[i];
    SCOPED_TRACE(i);
    EXPECT_EQ(c.plate, w.truth[i].plate);
    EXPECT_EQ(c.first_sample, w.truth[i].first);
    EXPECT_EQ(c.last_sample, w.truth[i].last);
    EXPECT_NEAR(c.start_s, w.truth[i].first / 1000.0, 1e-12);
    EXPECT_EQ(c.candidate, w.truth[i].foot);
    EXPECT_EQ(c.other_nearer_fraction, 0.0);
    if (w.truth[i].foot >= 0) {
      // Brute-force median of |CoP - point| over the contact at the candidate's own samples
      // (CoP offset from the foot point: dx = -0.05 .. 0.15 m, dy = -0.05 m): between 0.05
      // and 0.16 m.
      EXPECT_GT(c.median_distance_m, 0.05);
      EXPECT_LT(c.median_distance_m, 0.16);
    }
  }
  // Contact 0: dx runs linearly over [-0.05, 0.15] at a foot that does not move, so the
  // median is the distance at the middle sample: |(0.05, -0.05, 0)|.
  EXPECT_NEAR(a.contacts[0].median_distance_m, std::hypot(0.05, 0.05), 1e-9);
  // The far contact: nearest is foot_r at (1.5, 0.05, 0.1), a constant distance.
  const PlateContact& far = a.contacts[3];
  EXPECT_EQ(far.nearest, 0);
  EXPECT_NEAR(far.median_distance_m, (Eigen::Vector3d(1.5, 0.05, 0.1) - w.far_cop).norm(), 1e-12);
  ASSERT_EQ(a.warnings.size(), 1u);
  const std::string msg = a.warnings[0].str();
  for (const char* part : {"walk.c3d", "force platform 2", "frames 156-181", "1.55-1.8 s", "foot_r",
                           "0.6595452979", "limit 0.25 m", "not applied"})
    EXPECT_NE(msg.find(part), std::string::npos) << part << " in: " << msg;
  // A larger limit takes the far contact too; a high threshold shortens the contacts.
  PlateAssignmentOptions wide;
  wide.max_distance_m = 0.7;
  EXPECT_EQ(assignPlatesToBodies(w.plates, w.feet, wide, "walk.c3d").contacts[3].candidate, 0);
  PlateAssignmentOptions high;
  high.force_threshold_N = 700;  // only the middle of each contact (650 (1 + 0.2 sin) > 700)
  const PlateAssignment h = assignPlatesToBodies(w.plates, w.feet, high, "walk.c3d");
  ASSERT_EQ(h.contacts.size(), 4u);
  EXPECT_GT(h.contacts[0].first_sample, 200);
  EXPECT_LT(h.contacts[0].last_sample, 600);
  // Bad options.
  PlateAssignmentOptions bad;
  bad.force_threshold_N = 0;
  EXPECT_THROW(assignPlatesToBodies(w.plates, w.feet, bad, "walk.c3d"), std::invalid_argument);
  bad = {};
  bad.max_distance_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(assignPlatesToBodies(w.plates, w.feet, bad, "walk.c3d"), std::invalid_argument);
  EXPECT_THROW(assignPlatesToBodies(w.plates, {}, {}, "walk.c3d"), std::invalid_argument);
}

TEST(PlateAssignment, TracksCarryEachContactOnItsBodyOnly) {
  const WalkScene w = walkScene();
  const PlateAssignment a = assignPlatesToBodies(w.plates, w.feet, {}, "walk.c3d");
  C3dLoadOptions o;
  o.R_model_lab = labToModelRotation("y-up");
  const std::vector<LoadTrack> t = loadTracksFromC3dAssignment(w.c3d, o, w.feet, a);
  // Plate 1 -> foot_r and foot_l, plate 2 -> foot_l only (its far contact is dropped).
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].name, "platform1");
  EXPECT_EQ(t[0].body, "foot_r");
  EXPECT_EQ(t[1].name, "platform1");
  EXPECT_EQ(t[1].body, "foot_l");
  EXPECT_EQ(t[2].name, "platform2");
  EXPECT_EQ(t[2].body, "foot_l");
  const LoadTrack* on[2][2] = {{&t[0], &t[1]}, {nullptr, &t[2]}};
  for (int p = 0; p < 2; ++p) {
    const C3dForcePlate& fp = w.c3d.force_plates[p];
    for (int k = 0; k <= 2000; ++k) {
      int owner = -2;  // -2: unloaded
      for (const auto& c : w.truth)
        if (c.plate == p + 1 && k >= c.first && k <= c.last) owner = c.foot;
      for (int f = 0; f < 2; ++f) {
        const LoadTrack* tr = on[p][f];
        if (!tr) continue;
        ASSERT_EQ(tr->time_s.size(), 2001);
        const Eigen::Vector3d F = tr->values.block<1, 3>(k, 0).transpose();
        const Eigen::Vector3d C = tr->values.block<1, 3>(k, 3).transpose();
        const Eigen::Vector3d M = tr->values.block<1, 3>(k, 6).transpose();
        EXPECT_EQ(C, fp.centre_m);
        if (owner == f) {
          EXPECT_EQ(F, fp.force_N.col(k)) << "plate " << p + 1 << " sample " << k;
          EXPECT_EQ(M, fp.moment_Nm.col(k));
        } else {
          EXPECT_EQ(F.norm() + M.norm(), 0.0)
              << "plate " << p + 1 << " foot " << f << " sample " << k;
        }
      }
    }
  }
  // The wrench of a track about its CoP is the free moment only (here 0): the load acts at
  // the CoP the plate measured, on the body that stands there.
  const Eigen::Index k = 300;
  const Eigen::Vector3d F = t[0].values.block<1, 3>(k, 0).transpose();
  const Eigen::Vector3d M_C = t[0].values.block<1, 3>(k, 6).transpose();
  const Eigen::Vector3d cop = w.c3d.force_plates[0].cop_m.col(k);
  EXPECT_LT((M_C - (cop - w.c3d.force_plates[0].centre_m).cross(F)).norm(), 1e-9);
}

TEST(PlateAssignment, TwoFeetOnOnePlateWithoutUnloadingAreReported) {
  // One contact 0-1 s: the CoP is under foot_r for the first 60 %, then under foot_l.
  PlateSignal s;
  s.plate = 1;
  const int n = 101;
  s.time_s = Eigen::VectorXd::LinSpaced(n, 0.0, 1.0);
  s.force_N = Eigen::Matrix3Xd::Zero(3, n);
  s.cop_m.resize(3, n);
  for (int k = 0; k < n; ++k) {
    s.force_N.col(k) << 0, 500, 0;
    s.cop_m.col(k) = k <= 60 ? Eigen::Vector3d(0, 0, 0.1) : Eigen::Vector3d(0, 0, -0.1);
  }
  std::vector<CandidatePoints> feet(2);
  for (int f = 0; f < 2; ++f) {
    feet[f].body = f ? "foot_l" : "foot_r";
    feet[f].what = "origin";
    feet[f].time_s = Eigen::VectorXd::LinSpaced(2, 0.0, 1.0);
    feet[f].point_m = Eigen::Vector3d(0, 0.05, f ? -0.1 : 0.1).replicate(1, 2);
  }
  const PlateAssignment a = assignPlatesToBodies({s}, feet, {}, "t.c3d");
  ASSERT_EQ(a.contacts.size(), 1u);
  EXPECT_EQ(a.contacts[0].candidate, 0);
  EXPECT_NEAR(a.contacts[0].median_distance_m, 0.05, 1e-12);
  EXPECT_NEAR(a.contacts[0].other_nearer_fraction, 40.0 / 101.0, 1e-12);
  ASSERT_EQ(a.warnings.size(), 1u);
  EXPECT_NE(a.warnings[0].str().find("another body was nearer at 40%"), std::string::npos)
      << a.warnings[0].str();
  EXPECT_NE(a.warnings[0].str().find("samples 0-100"), std::string::npos) << a.warnings[0].str();
  // A candidate with no point anywhere in the contact is never chosen; with none at all the
  // contact is unassigned and reported.
  for (auto& f : feet) f.point_m.setConstant(std::numeric_limits<double>::quiet_NaN());
  const PlateAssignment b = assignPlatesToBodies({s}, feet, {}, "t.c3d");
  ASSERT_EQ(b.contacts.size(), 1u);
  EXPECT_EQ(b.contacts[0].candidate, -1);
  ASSERT_EQ(b.warnings.size(), 1u);
  EXPECT_NE(b.warnings[0].str().find("no candidate body has a known point"), std::string::npos);
}

TEST(PlateAssignmentShared, GaitTrialsMatchTheirFootEventsAndStanceFeet) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  // Five trials with force plates and foot markers. Oracles independent of the CoP
  // distance: the foot strike / foot off events the labs' software wrote (gait-pig: EVENT
  // with contexts Left/Right; the others: LHS/LTO/RHS/RTO/RIC labels, absolute times), and
  // the stance foot's markers staying in place over the contact while the other foot steps.
  // Sample01/02 plates carry a ~30 N offset over the whole trial: threshold 50 N there.
  struct Case {
    const char* file;
    const char* lab;
    std::vector<std::string> right, left;
    double threshold_N;
    std::vector<int> plates, feet;  // per contact in time order: plate, 0 right / 1 left
    double event_tol_s;             // -1: the file has no foot events
    bool off_events;                // a foot-off event closes every contact
  };
  const Case cases[] = {{"c3d_org_misc/gait-pig.c3d",
                         "z-up",
                         {"A22:RTOE", "A22:RANK"},
                         {"A22:LTOE", "A22:LANK"},
                         20,
                         {1, 2},
                         {1, 0},
                         1.5 / 800,
                         true},
                        {"ezc3d/Qualisys.c3d",
                         "z-up",
                         {"R_FCC", "R_FM1", "R_FM5"},
                         {"L_FCC", "L_FM1", "L_FM5"},
                         20,
                         {1, 2},
                         {1, 0},
                         0.03,
                         true},
                        {"ezc3d/BTS.c3d",
                         "y-up",
                         {"r heel", "r met"},
                         {"l heel", "l met"},
                         20,
                         {1, 4, 5},
                         {1, 0, 1},
                         -1,
                         false},
                        {"c3d_org_sample02/pc_real.c3d",
                         "z-up",
                         {"RFT1", "RFT2", "RFT3"},
                         {"LFT1", "LFT2", "LFT3"},
                         50,
                         {2, 1},
                         {0, 1},
                         0.03,
                         true},
                        {"c3d_org_sample01/Eb015pi.c3d",
                         "z-up",
                         {"RFT1", "RFT2", "RFT3"},
                         {"LFT1", "LFT2", "LFT3"},
                         50,
                         {2, 1},
                         {0, 0},
                         0.03,
                         false}};
  for (const Case& k : cases) {
    SCOPED_TRACE(k.file);
    const C3dFile c3d = readC3d(data + "/c3d/" + k.file);
    C3dLoadOptions o;
    o.R_model_lab = labToModelRotation(k.lab);
    const std::vector<CandidatePoints> feet = {markerCentroidPoints(c3d, "foot_r", k.right, o),
                                               markerCentroidPoints(c3d, "foot_l", k.left, o)};
    PlateAssignmentOptions ao;
    ao.force_threshold_N = k.threshold_N;
    const PlateAssignment a = assignPlatesToBodies(plateSignalsFromC3d(c3d, o), feet, ao, c3d.path);
    EXPECT_TRUE(a.warnings.empty()) << a.warnings[0].str();
    ASSERT_EQ(a.contacts.size(), k.plates.size());
    std::vector<const PlateContact*> by_time;
    for (const PlateContact& c : a.contacts) by_time.push_back(&c);
    std::sort(by_time.begin(), by_time.end(),
              [](const PlateContact* x, const PlateContact* y) { return x->start_s < y->start_s; });
    const double t_first = (c3d.first_frame - 1) / c3d.point_rate_Hz;  // events count from frame 1
    for (std::size_t i = 0; i < by_time.size(); ++i) {
      const PlateContact& c = *by_time[i];
      SCOPED_TRACE("plate " + std::to_string(c.plate));
      EXPECT_EQ(c.plate, k.plates[i]);
      EXPECT_EQ(c.candidate, k.feet[i]);
      ASSERT_GE(c.candidate, 0);
      EXPECT_LT(c.median_distance_m, 0.12);  // measured 0.05-0.11 m
      EXPECT_LT(c.other_nearer_fraction, 0.05);
      // The stance foot hardly moves during the contact; the other foot takes a step.
      auto path = [&](const CandidatePoints& f) {
        double len = 0;
        const int f0 = static_cast<int>(std::ceil(c.start_s * c3d.point_rate_Hz));
        const int f1 = static_cast<int>(std::floor(c.end_s * c3d.point_rate_Hz));
        for (int m = f0; m < f1; ++m) len += (f.point_m.col(m + 1) - f.point_m.col(m)).norm();
        return len;
      };
      const double stance = path(feet[c.candidate]), other = path(feet[1 - c.candidate]);
      EXPECT_LT(stance, 0.3) << "m";  // measured 0.12-0.24 m, the other foot 0.90-1.79 m
      EXPECT_GT(other, 3 * stance) << "m";
      if (k.event_tol_s < 0) continue;
      // A foot strike (and a foot off) of the assigned side bracket the contact.
      const bool right = c.candidate == 0;
      double strike = 1e9, off = 1e9;
      for (const C3dEvent& e : c3d.events) {
        const bool side = e.context.empty() ? e.label[0] == (right ? 'R' : 'L')
                                            : e.context == (right ? "Right" : "Left");
        const bool is_strike =
            e.label == "Foot Strike" || e.label == "LHS" || e.label == "RHS" || e.label == "RIC";
        const bool is_off = e.label == "Foot Off" || e.label == "LTO" || e.label == "RTO";
        if (!side) continue;
        if (is_strike) strike = std::min(strike, std::abs(e.time_s - (t_first + c.start_s)));
        if (is_off) off = std::min(off, std::abs(e.time_s - (t_first + c.end_s)));
      }
      EXPECT_LT(strike, k.event_tol_s);
      if (k.off_events) {
        EXPECT_LT(off, k.event_tol_s);
      }
    }
  }
  // Unknown marker names are all reported, with the file.
  const C3dFile q = readC3d(data + "/c3d/ezc3d/Qualisys.c3d");
  test::expectInputError(
      [&] {
        markerCentroidPoints(q, "foot_r", {"R_FCC", "RHEE", "RTOE"}, {});
      },
      {q.path, "marker 'RHEE' (for body 'foot_r') is not in POINT:LABELS", "'RTOE'"});
}

}  // namespace external_loads_test
}  // namespace somato
