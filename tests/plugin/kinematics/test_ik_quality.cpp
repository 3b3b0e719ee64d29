// Tests of plugin/kinematics/ik_quality.cpp and of MarkerIk's degenerate-frame handling:
// frames whose markers are all at one point (all zeros) or too few fail with the reason; a
// marker exactly at the origin counts as missing; the trial report's numbers equal a direct
// recomputation from the model marker positions (MarkerIk::markerPositions) at the solved
// poses; an offset marker is named in a warning; the median-RMS and per-marker thresholds;
// coordinates on a range limit are reported by name.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/ik_quality.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>

namespace somato {
namespace ik_quality_test {

const SomatoSystem& human53() {
  static SomatoSystem sys(loadModel(test::modelPath("human53.xml")));
  return sys;
}

std::vector<std::string> markerNames(const SomatoSystem& sys) {
  std::vector<std::string> names;
  for (const Marker& m : sys.model().markers) names.push_back(m.name);
  return names;
}

int row(const std::vector<std::string>& names, const std::string& name) {
  return static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
}

// Model marker positions at pose c (m, n x 3) plus Gaussian noise sigma_m per axis.
Eigen::MatrixX3d markersAt(const SomatoSystem& sys, const MarkerIk& ik, const Eigen::VectorXd& c,
                           double sigma_m, std::mt19937& rng) {
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, c);
  sys.system().realize(s, SimTK::Stage::Position);
  Eigen::MatrixX3d o = ik.markerPositions(s);
  std::normal_distribution<double> N(0, sigma_m);
  if (sigma_m > 0)
    for (int i = 0; i < o.rows(); ++i)
      for (int k = 0; k < 3; ++k) o(i, k) += N(rng);
  return o;
}

// A walking-like pose at time t (hips, knees, pelvis translation).
Eigen::VectorXd poseAt(const SomatoSystem& sys, double t) {
  const Topology& topo = sys.topology();
  Eigen::VectorXd c = defaultCoordinates(sys.model(), topo);
  const double w = 2 * M_PI;
  c[topo.findCoordinate("pelvis.px")] = 1.2 * t;
  c[topo.findCoordinate("hip_r.rz")] = 0.2 + 0.4 * std::sin(w * t);
  c[topo.findCoordinate("hip_l.rz")] = 0.2 - 0.4 * std::sin(w * t);
  c[topo.findCoordinate("knee_r.rz")] = -0.6 + 0.5 * std::sin(w * t + 1);
  c[topo.findCoordinate("knee_l.rz")] = -0.6 - 0.5 * std::sin(w * t + 1);
  return c;
}

IkOptions determined() {
  IkOptions opt;
  opt.joints = determinedJoints(human53());
  return opt;
}

TEST(IkQuality, DegenerateFramesFailWithTheReason) {
  const SomatoSystem& sys = human53();
  const std::vector<std::string> names = markerNames(sys);
  MarkerIk ik(sys, names, determined());
  SimTK::State s = sys.makeDefaultState();
  const Eigen::VectorXd before = sys.getCoordinates(s);

  // Every marker at (0,0,0): the origin rule does not apply (no marker elsewhere), the frame
  // is degenerate.
  IkFrameResult r = ik.solveFrame(Eigen::MatrixX3d::Zero(names.size(), 3), s);
  EXPECT_EQ(r.status.code, StatusCode::NoData);
  EXPECT_TRUE(ikFrameFailed(r.status.code));
  EXPECT_TRUE(r.degenerate);
  const int nm = static_cast<int>(names.size());  // 58 on human53
  EXPECT_EQ(r.markers_used, nm);
  EXPECT_EQ(r.markers_at_origin, 0);
  EXPECT_NE(r.status.message.find("all " + std::to_string(nm) +
                                  " markers within 0.0 mm of (0, 0, 0) m: no usable data"),
            std::string::npos)
      << r.status.message;
  EXPECT_EQ((sys.getCoordinates(s) - before).norm(), 0);  // pose unchanged
  ASSERT_EQ(r.marker_errors_m.size(), nm);
  EXPECT_TRUE(r.marker_errors_m.array().isNaN().all());
  EXPECT_TRUE(std::isnan(r.rms_error_m));

  // All within 3 mm of (0.5, 1, -0.2): degenerate, the spread and centre in the message.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-0.0017, 0.0017);
  Eigen::MatrixX3d o(names.size(), 3);
  for (int i = 0; i < o.rows(); ++i) o.row(i) << 0.5 + U(rng), 1 + U(rng), -0.2 + U(rng);
  const Eigen::RowVector3d centre = o.colwise().mean();
  double spread = 0;
  for (int i = 0; i < o.rows(); ++i) spread = std::max(spread, (o.row(i) - centre).norm());
  ASSERT_LT(spread, 0.003);
  r = ik.solveFrame(o, s);
  EXPECT_TRUE(r.degenerate);
  char expect[128];
  std::snprintf(expect, sizeof expect, "all %d markers within %.1f mm of (%.4g, %.4g, %.4g) m", nm,
                1e3 * spread, centre[0], centre[1], centre[2]);
  EXPECT_NE(r.status.message.find(expect), std::string::npos)
      << r.status.message << " / " << expect;
  // Spread just above the threshold (IkOptions::min_marker_spread_m = 1 cm) is solved.
  o.row(0) = centre + Eigen::RowVector3d(0.0102, 0, 0);
  o.row(1) = centre - Eigen::RowVector3d(0.0102, 0, 0);
  r = ik.solveFrame(o, s);
  EXPECT_FALSE(r.degenerate) << r.status.message;
  EXPECT_FALSE(ikFrameFailed(r.status.code)) << r.status.message;

  // Two usable markers: too few for the determined joints (3 needed).
  s = sys.makeDefaultState();
  o = markersAt(sys, ik, poseAt(sys, 0), 0, rng);
  Eigen::MatrixX3d two = Eigen::MatrixX3d::Constant(o.rows(), 3, std::nan(""));
  two.row(0) = o.row(0);
  two.row(1) = o.row(1);
  r = ik.solveFrame(two, s);
  EXPECT_EQ(r.status.code, StatusCode::NoData);
  EXPECT_FALSE(r.degenerate);
  EXPECT_NE(r.status.message.find("only 2 usable markers (at least 3 needed for the " +
                                  std::to_string(ik.solvedDofCount()) + " solved DOF)"),
            std::string::npos)
      << r.status.message;
}

TEST(IkQuality, MarkerAtOriginIsMissing) {
  // One marker written as (0,0,0) while the others are real: treated exactly as a NaN
  // (missing) marker -- same pose, same errors, the marker's error NaN.
  const SomatoSystem& sys = human53();
  const std::vector<std::string> names = markerNames(sys);
  MarkerIk ik_a(sys, names, determined()), ik_b(sys, names, determined());
  std::mt19937 rng(4);
  const Eigen::MatrixX3d o = markersAt(sys, ik_a, poseAt(sys, 0.1), 0.002, rng);
  const int k = row(names, "LTOE");
  Eigen::MatrixX3d zero = o, nan = o;
  zero.row(k).setZero();
  nan.row(k).setConstant(std::nan(""));
  SimTK::State sa = sys.makeDefaultState(), sb = sys.makeDefaultState();
  const IkFrameResult a = ik_a.solveFrame(zero, sa), b = ik_b.solveFrame(nan, sb);
  EXPECT_EQ(a.markers_at_origin, 1);
  EXPECT_EQ(b.markers_at_origin, 0);
  EXPECT_EQ(a.markers_used, static_cast<int>(names.size()) - 1);
  EXPECT_EQ(a.status.code, b.status.code) << a.status.message;
  EXPECT_TRUE(std::isnan(a.marker_errors_m[k]));
  EXPECT_EQ((sys.getCoordinates(sa) - sys.getCoordinates(sb)).norm(), 0);
  EXPECT_EQ(a.rms_error_m, b.rms_error_m);
  EXPECT_GT(a.rms_error_m, 1e-4);  // a real fit of noisy data
  EXPECT_LT(a.rms_error_m, 0.005);
}

// Solves `frames` in order from the default pose; per frame the solved pose's model marker
// positions (n x 3), NaN rows for failed frames.
std::vector<IkFrameResult> solveAll(const SomatoSystem& sys, MarkerIk& ik,
                                    const std::vector<Eigen::MatrixX3d>& frames,
                                    std::vector<Eigen::MatrixX3d>* model_positions = nullptr) {
  SimTK::State s = sys.makeDefaultState();
  std::vector<IkFrameResult> out;
  for (const Eigen::MatrixX3d& o : frames) {
    out.push_back(ik.solveFrame(o, s));
    if (model_positions) model_positions->push_back(ik.markerPositions(s));
  }
  return out;
}

TEST(IkQuality, NumbersEqualDirectRecomputation) {
  // 40 frames, 2 mm noise; RFHD displaced by 10 cm in frames 10-19, LHEE missing (NaN) in
  // frames 5-7 and at (0,0,0) in frame 30. Every number of the report is recomputed from
  // the observations and MarkerIk::markerPositions at the solved pose.
  const SomatoSystem& sys = human53();
  const std::vector<std::string> names = markerNames(sys);
  MarkerIk ik(sys, names, determined());
  std::mt19937 rng(11);
  const int n = 40, head = row(names, "RFHD"), heel = row(names, "LHEE");
  std::vector<Eigen::MatrixX3d> frames;
  Eigen::VectorXd time(n);
  for (int f = 0; f < n; ++f) {
    time[f] = 0.01 * f;
    Eigen::MatrixX3d o = markersAt(sys, ik, poseAt(sys, time[f]), 0.002, rng);
    if (f >= 10 && f < 20) o(head, 1) += 0.10;
    if (f >= 5 && f <= 7) o.row(heel).setConstant(std::nan(""));
    if (f == 30) o.row(heel).setZero();
    frames.push_back(o);
  }
  std::vector<Eigen::MatrixX3d> P;
  const std::vector<IkFrameResult> res = solveAll(sys, ik, frames, &P);
  const IkQuality q = assessIkQuality(ik, res, time);

  // Direct recomputation.
  const int nm = static_cast<int>(names.size());
  std::vector<double> rms, sum(nm, 0), mx(nm, -1);
  std::vector<int> used(nm, 0), argmax(nm, -1);
  std::vector<std::vector<int>> missing(nm);
  double worst = -1;
  int worst_marker = -1, worst_frame = -1;
  for (int f = 0; f < n; ++f) {
    ASSERT_FALSE(ikFrameFailed(res[f].status.code)) << f << ": " << res[f].status.message;
    double ss = 0;
    int k = 0;
    for (int i = 0; i < nm; ++i) {
      const bool present = frames[f].row(i).allFinite() && !frames[f].row(i).isZero(0);
      if (!present) {
        missing[i].push_back(f);
        EXPECT_TRUE(std::isnan(res[f].marker_errors_m[i]));
        continue;
      }
      const double e = (P[f].row(i) - frames[f].row(i)).norm();
      EXPECT_NEAR(res[f].marker_errors_m[i], e, 1e-14);
      ss += e * e;
      ++k;
      ++used[i];
      sum[i] += e * e;
      if (e > mx[i]) mx[i] = e, argmax[i] = f;
      if (e > worst) worst = e, worst_marker = i, worst_frame = f;
    }
    rms.push_back(std::sqrt(ss / k));
    EXPECT_NEAR(res[f].rms_error_m, rms.back(), 1e-14);
  }
  std::vector<double> sorted = rms;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(q.frames, n);
  EXPECT_EQ(q.solved, n);
  EXPECT_NEAR(q.median_rms_m, 0.5 * (sorted[19] + sorted[20]), 1e-14);
  EXPECT_NEAR(q.p95_rms_m, sorted[37], 1e-14);  // nearest rank: ceil(0.95 * 40) = 38th
  EXPECT_NEAR(q.max_rms_m, sorted[39], 1e-14);
  EXPECT_NEAR(q.max_error_m, worst, 1e-14);
  EXPECT_EQ(q.max_error_marker, names[worst_marker]);
  EXPECT_EQ(q.max_error_frame, worst_frame);
  ASSERT_EQ(q.markers.size(), names.size());
  for (int i = 0; i < nm; ++i) {
    const IkMarkerQuality& m = q.markers[i];
    EXPECT_EQ(m.name, names[i]);
    EXPECT_EQ(m.frames_used, used[i]);
    EXPECT_EQ(m.missing_frames, missing[i]) << m.name;
    EXPECT_NEAR(m.rms_m, std::sqrt(sum[i] / used[i]), 1e-14) << m.name;
    EXPECT_NEAR(m.max_m, mx[i], 1e-14) << m.name;
    EXPECT_EQ(m.max_frame, argmax[i]) << m.name;
    EXPECT_EQ(m.expected_max_m, 0.04);
  }
  EXPECT_EQ(q.frames_with_missing, (std::vector<int>{5, 6, 7, 30}));

  // The displaced marker carries the largest error, in one of its frames, above 4 cm; the
  // fit spreads part of the 10 cm over the head (measured: RFHD up to 8.9 cm; the next
  // largest, RTMP, 1.7 cm).
  EXPECT_EQ(q.max_error_marker, "RFHD");
  EXPECT_GE(q.max_error_frame, 10);
  EXPECT_LT(q.max_error_frame, 20);
  EXPECT_GT(q.max_error_m, 0.05);
  const IkMarkerQuality* rfhd = q.findMarker("RFHD");
  ASSERT_NE(rfhd, nullptr);
  EXPECT_EQ(rfhd->frames_above, 10);
  double next = 0;
  std::string next_name;
  for (const IkMarkerQuality& m : q.markers)
    if (m.name != "RFHD" && m.max_m > next) next = m.max_m, next_name = m.name;
  std::cout << "displaced RFHD: max error " << 1e3 * q.max_error_m << " mm (frame "
            << q.max_error_frame << "); next largest " << next_name << " " << 1e3 * next
            << " mm; median RMS " << 1e3 * q.median_rms_m << " mm\n";
  // Warnings: RFHD's error and LHEE's missing frames, nothing else.
  std::vector<std::string> kinds;
  for (const IkQualityWarning& w : q.warnings)
    kinds.push_back(std::string(toString(w.issue)) + " " + w.marker);
  EXPECT_EQ(kinds, (std::vector<std::string>{"marker-error RFHD", "marker-missing LHEE"}));
  ASSERT_EQ(q.warnings.size(), 2u);
  EXPECT_FALSE(q.acceptable());
  const IkQualityWarning& we = q.warnings[0];
  EXPECT_EQ(we.frame, q.max_error_frame);
  EXPECT_NEAR(we.time_s, time[we.frame], 0);
  EXPECT_NE(we.message.find("marker RFHD: error up to"), std::string::npos) << we.message;
  EXPECT_NE(we.message.find("above its expected 4.0 cm in 10 of 40 frames"), std::string::npos)
      << we.message;
  const IkQualityWarning& wm = q.warnings[1];
  EXPECT_EQ(wm.frame, 5);
  EXPECT_NE(wm.message.find("missing in 4 of 40 solved frames (5-7, 30; first at frame 5 (time "
                            "0.05 s))"),
            std::string::npos)
      << wm.message;
  // The report holds the numbers.
  const std::string text = formatIkQuality(q, "trial");
  EXPECT_NE(text.find("verdict: NOT acceptable (2 warnings)"), std::string::npos) << text;
  EXPECT_NE(text.find("[marker-error] marker RFHD"), std::string::npos) << text;

  // RFHD's expected error raised to 10 cm (as a marker map's max_error would): that warning
  // goes; the marker's numbers do not change.
  IkQualityOptions opt;
  opt.max_marker_errors_m["RFHD"] = 0.10;
  const IkQuality q2 = assessIkQuality(ik, res, time, opt);
  ASSERT_EQ(q2.warnings.size(), 1u);
  EXPECT_EQ(q2.warnings[0].issue, IkQualityIssue::MarkerMissing);
  EXPECT_EQ(q2.findMarker("RFHD")->max_m, rfhd->max_m);
  EXPECT_EQ(q2.findMarker("RFHD")->expected_max_m, 0.10);
  // With the trial's label (a marker map's experimental name), the warnings use it.
  IkQualityOptions named;
  named.trial_labels["RFHD"] = "R.Head.Front";
  const IkQuality q3 = assessIkQuality(ik, res, time, named);
  EXPECT_EQ(q3.max_error_marker, "R.Head.Front (RFHD)");
  EXPECT_EQ(q3.warnings[0].marker, "RFHD");
  EXPECT_NE(q3.warnings[0].message.find("marker R.Head.Front (RFHD): error up to"),
            std::string::npos)
      << q3.warnings[0].message;
}

TEST(IkQuality, MedianRmsThreshold) {
  // Hand-made frame results (one marker "M", its error = the frame's RMS): the median of
  // {1, 2, 3.1, 4, 5} cm is 3.1 cm > 3 cm; with 3.2 cm allowed, no warning; an even count
  // takes the mean of the middle two.
  auto frame = [](double e) {
    IkFrameResult r;
    r.markers_used = 1;
    r.rms_error_m = r.max_error_m = e;
    r.marker_errors_m = Eigen::VectorXd::Constant(1, e);
    return r;
  };
  std::vector<IkFrameResult> fr;
  for (double e : {0.01, 0.05, 0.031, 0.04, 0.02}) fr.push_back(frame(e));
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(5, 0, 0.4);
  IkQualityOptions opt;
  opt.max_marker_errors_m["M"] = 1;  // no marker-error warning here
  IkQuality q = assessIkQuality({"M"}, {}, fr, t, opt);
  EXPECT_DOUBLE_EQ(q.median_rms_m, 0.031);
  EXPECT_DOUBLE_EQ(q.p95_rms_m, 0.05);
  EXPECT_DOUBLE_EQ(q.max_rms_m, 0.05);
  EXPECT_EQ(q.max_rms_frame, 1);
  ASSERT_EQ(q.warnings.size(), 1u);
  EXPECT_EQ(q.warnings[0].issue, IkQualityIssue::MedianRms);
  EXPECT_EQ(q.warnings[0].frame, 1);
  EXPECT_NE(q.warnings[0].message.find("median marker RMS 3.1 cm over 5 solved frames exceeds "
                                       "3.0 cm (largest 5.0 cm at frame 1 (time 0.1 s))"),
            std::string::npos)
      << q.warnings[0].message;
  opt.max_median_rms_m = 0.032;
  q = assessIkQuality({"M"}, {}, fr, t, opt);
  EXPECT_TRUE(q.acceptable());
  fr.pop_back();  // {1, 5, 3.1, 4}: median (3.1 + 4) / 2
  q = assessIkQuality({"M"}, {}, fr, t.head(4), opt);
  EXPECT_DOUBLE_EQ(q.median_rms_m, 0.0355);
  EXPECT_EQ(q.warnings.size(), 1u);
  // Default expected marker error 4 cm: frames 1 (5 cm) is above.
  q = assessIkQuality({"M"}, {}, fr, t.head(4));
  ASSERT_EQ(q.warnings.size(), 2u);
  EXPECT_EQ(q.warnings[1].issue, IkQualityIssue::MarkerError);
  EXPECT_EQ(q.markers[0].frames_above, 1);
  EXPECT_EQ(q.markers[0].max_frame, 1);
  // Sizes must agree.
  EXPECT_THROW(assessIkQuality({"M", "N"}, {}, fr, t.head(4)), std::invalid_argument);
  EXPECT_THROW(assessIkQuality({"M"}, {}, fr, t), std::invalid_argument);

  // A real fit: 4 cm noise per axis gives a median RMS above 3 cm (measured 6.0 cm); 2 mm
  // noise well below (2.7 mm). The fit minimises the sum of squares, so no frame's RMS exceeds
  // the RMS of the noise itself (the error at the true pose).
  const SomatoSystem& sys = human53();
  MarkerIk ik(sys, markerNames(sys), determined());
  std::mt19937 rng(12);
  for (double sigma : {0.04, 0.002}) {
    std::vector<Eigen::MatrixX3d> frames;
    std::vector<double> rms_truth;
    for (int f = 0; f < 10; ++f) {
      const Eigen::VectorXd c = poseAt(sys, 0.01 * f);
      frames.push_back(markersAt(sys, ik, c, sigma, rng));
      rms_truth.push_back(std::sqrt((frames.back() - markersAt(sys, ik, c, 0, rng)).squaredNorm() /
                                    static_cast<double>(frames.back().rows())));
    }
    const std::vector<IkFrameResult> res = solveAll(sys, ik, frames);
    for (int f = 0; f < 10; ++f) EXPECT_LE(res[f].rms_error_m, rms_truth[f] * (1 + 1e-9)) << f;
    const IkQuality qr = assessIkQuality(ik, res, Eigen::VectorXd::LinSpaced(10, 0, 0.09));
    std::cout << "noise " << 1e3 * sigma << " mm: median RMS " << 1e3 * qr.median_rms_m << " mm\n";
    bool median_warning = false;
    for (const IkQualityWarning& w : qr.warnings)
      median_warning |= w.issue == IkQualityIssue::MedianRms;
    if (sigma > 0.01) {
      EXPECT_GT(qr.median_rms_m, 0.035);
      EXPECT_TRUE(median_warning);
    } else {
      EXPECT_LT(qr.median_rms_m, 0.003);
      EXPECT_TRUE(qr.acceptable()) << formatIkQuality(qr, "2 mm noise");
    }
  }
}

TEST(IkQuality, FailedAndDegenerateFramesAreWarnings) {
  // 6 frames: 0-2 all at the origin (degenerate), 3 all NaN (no marker), 4-5 good.
  const SomatoSystem& sys = human53();
  const std::vector<std::string> names = markerNames(sys);
  MarkerIk ik(sys, names, determined());
  std::mt19937 rng(13);
  std::vector<Eigen::MatrixX3d> frames(3, Eigen::MatrixX3d::Zero(names.size(), 3));
  frames.push_back(Eigen::MatrixX3d::Constant(names.size(), 3, std::nan("")));
  for (int f = 4; f < 6; ++f)
    frames.push_back(markersAt(sys, ik, poseAt(sys, 0.01 * f), 0.001, rng));
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(6, 0, 0.05);
  const IkQuality q = assessIkQuality(ik, solveAll(sys, ik, frames), t);
  EXPECT_EQ(q.solved, 2);
  EXPECT_EQ(q.failed_frames, (std::vector<int>{0, 1, 2, 3}));
  ASSERT_EQ(q.warnings.size(), 2u) << formatIkQuality(q, "");
  EXPECT_EQ(q.warnings[0].issue, IkQualityIssue::DegenerateFrames);
  EXPECT_NE(q.warnings[0].message.find("3 of 6 frames failed, their markers all at one point "
                                       "(frames 0-2); frame 0 (time 0 s): all " +
                                       std::to_string(names.size()) +
                                       " markers within 0.0 mm of (0, 0, 0) m"),
            std::string::npos)
      << q.warnings[0].message;
  EXPECT_EQ(q.warnings[1].issue, IkQualityIssue::FailedFrames);
  EXPECT_NE(q.warnings[1].message.find("1 of 6 frames failed (no-data; frames 3)"),
            std::string::npos)
      << q.warnings[1].message;
  // Missing markers count over solved frames only: none here.
  EXPECT_TRUE(q.frames_with_missing.empty());
  EXPECT_EQ(formatFrameList({0, 1, 2, 5, 7, 8}), "0-2, 5, 7-8");
  EXPECT_EQ(formatFrameList({1, 3, 5, 7}, 2), "1, 3, ...");
}

TEST(IkQuality, RangeLimitsAreNamed) {
  // Frames 0-4: the right knee observed 0.3 rad beyond its limit (rz >= -110 deg); frames
  // 5-9 inside. knee_r.rz is reported at its limit in exactly frames 0-4; every entry of
  // the report equals a count over IkFrameResult::limited_coordinates, which in turn are the
  // coordinates of the solution on a range limit.
  const SomatoSystem& sys = human53();
  const Topology& topo = sys.topology();
  MarkerIk ik(sys, markerNames(sys), determined());
  const int knee = topo.findCoordinate("knee_r.rz");
  std::mt19937 rng(14);
  std::vector<Eigen::MatrixX3d> frames;
  for (int f = 0; f < 10; ++f) {
    Eigen::VectorXd c = poseAt(sys, 0.01 * f);
    c[knee] = f < 5 ? -110 * M_PI / 180 - 0.3 : -0.5;
    frames.push_back(markersAt(sys, ik, c, 0.001, rng));
  }
  SimTK::State s = sys.makeDefaultState();
  std::vector<IkFrameResult> res;
  std::map<std::string, int> count;
  for (int f = 0; f < 10; ++f) {
    res.push_back(ik.solveFrame(frames[f], s));
    const IkFrameResult& r = res.back();
    EXPECT_EQ(static_cast<int>(r.limited_coordinates.size()), r.ranges_active);
    const bool knee_at =
        std::count(r.limited_coordinates.begin(), r.limited_coordinates.end(), knee);
    EXPECT_EQ(knee_at, f < 5) << "frame " << f;
    const Eigen::VectorXd c = sys.getCoordinates(s);
    if (f < 5) {
      EXPECT_NEAR(c[knee], -110 * M_PI / 180, 1e-12);
    }
    for (int k : r.limited_coordinates) ++count[topo.coordinate_names[k]];
  }
  const IkQuality q = assessIkQuality(ik, res, Eigen::VectorXd::LinSpaced(10, 0, 0.09));
  const IkCoordinateAtLimit* k = nullptr;
  ASSERT_EQ(q.limits.size(), count.size());
  for (const IkCoordinateAtLimit& c : q.limits) {
    EXPECT_EQ(c.frames, count[c.coordinate]) << c.coordinate;
    if (c.coordinate == "knee_r.rz") k = &c;
  }
  ASSERT_NE(k, nullptr);
  EXPECT_EQ(k->frames, 5);
  EXPECT_EQ(k->first_frame, 0);
  const std::string text = formatIkQuality(q, "limits");
  EXPECT_NE(text.find("  knee_r.rz: 5 frames (first 0)"), std::string::npos) << text;
  // Without ranges: no coordinate is reported.
  IkOptions opt = determined();
  opt.respect_ranges = false;
  MarkerIk free_ik(sys, markerNames(sys), opt);
  EXPECT_TRUE(assessIkQuality(free_ik, solveAll(sys, free_ik, frames),
                              Eigen::VectorXd::LinSpaced(10, 0, 0.09))
                  .limits.empty());
}

}  // namespace ik_quality_test
}  // namespace somato
