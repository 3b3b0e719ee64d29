// Tests for lab frames (core/src/motion/lab_frame.cpp): the axis language, its use by
// labToModelRotation, and the automatic detection of every proper axis permutation from
// noisy, turned point sets.
#include <somato/core/motion/external_loads.h>
#include <somato/core/motion/lab_frame.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "test_support.h"

namespace somato {
namespace lab_frame_test {

using test::expectInputError;

const char* const kAxes[] = {"+x", "-x", "+y", "-y", "+z", "-z"};

TEST(LabFrame, AxisNames) {
  EXPECT_EQ(labAxis("x"), Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(labAxis("+Y"), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(labAxis(" - z "), Eigen::Vector3d(0, 0, -1));
  for (const char* a : kAxes) EXPECT_EQ(labAxisName(labAxis(a)), a);
  EXPECT_EQ(labAxisName(Eigen::Vector3d(1, 1, 0)), "");
  for (const char* bad : {"", "w", "+", "xy", "++x", "1"})
    EXPECT_THROW(labAxis(bad), std::invalid_argument) << bad;
}

TEST(LabFrame, RotationFromAxesMapsUpToYAndForwardToX) {
  // z-up, forward +x: v_M = (x, z, -y), the existing "z-up" convention.
  Eigen::Matrix3d zup;
  zup << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  EXPECT_EQ(labRotationFromAxes("z", "x"), zup);
  EXPECT_EQ(labRotationFromAxes("+y", "+x"), Eigen::Matrix3d::Identity());
  int count = 0;
  for (const char* up : kAxes)
    for (const char* fwd : kAxes) {
      if (labAxis(up).cwiseAbs() == labAxis(fwd).cwiseAbs()) {
        EXPECT_THROW(labRotationFromAxes(up, fwd), std::invalid_argument) << up << " " << fwd;
        continue;
      }
      ++count;
      const Eigen::Matrix3d R = labRotationFromAxes(up, fwd);
      EXPECT_EQ(R * labAxis(up), Eigen::Vector3d::UnitY());
      EXPECT_EQ(R * labAxis(fwd), Eigen::Vector3d::UnitX());
      EXPECT_EQ(R * R.transpose(), Eigen::Matrix3d::Identity());
      EXPECT_EQ(R.determinant(), 1);
    }
  EXPECT_EQ(count, 24);  // every proper signed permutation once
}

TEST(LabFrame, LabToModelRotationSpeaksTheAxisLanguage) {
  EXPECT_EQ(labToModelRotation("up=+z,forward=+x"), labToModelRotation("z-up"));
  EXPECT_EQ(labToModelRotation("forward=x, up=y"), labToModelRotation("y-up"));
  EXPECT_EQ(labToModelRotation("UP=Z FORWARD=-Y"), labRotationFromAxes("+z", "-y"));
  EXPECT_EQ(labToModelRotation("0,1,0, -1,0,0, 0,0,1"),
            (Eigen::Matrix3d() << 0, 1, 0, -1, 0, 0, 0, 0, 1).finished());
  for (const char* bad : {"up=z", "forward=x", "up=z,forward=z", "up=z,forward=w",
                          "up=z,up=y,forward=x", "up=z,side=x", "x-up"}) {
    try {
      labToModelRotation(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

// 30 points of a standing body (m, model frame: X forward, Y up, Z right): not symmetric
// front to back (toes forward), much taller than wide.
Eigen::Matrix3Xd bodyPoints(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::Matrix3Xd p(3, 30);
  for (int k = 0; k < 30; ++k) {
    const double y = 1.75 * u(rng);
    p.col(k) << (y < 0.1 ? 0.2 : 0.12) * (u(rng) - 0.3), y, 0.4 * (u(rng) - 0.5);
  }
  return p;
}

TEST(LabFrame, DetectsEveryProperAxisPermutationFromNoisyTurnedPoints) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.01);  // 1 cm per coordinate
  std::uniform_real_distribution<double> heading(-40, 40), offset(-3, 3);
  double worst_tilt = 0, worst_heading_error = 0;
  int cases = 0;
  for (const char* up : kAxes)
    for (const char* fwd : kAxes) {
      if (labAxis(up).cwiseAbs() == labAxis(fwd).cwiseAbs()) continue;
      for (int trial = 0; trial < 4; ++trial) {
        ++cases;
        const Eigen::Matrix3d R_true = labRotationFromAxes(up, fwd);
        const Eigen::Matrix3Xd model = bodyPoints(rng);
        const double theta_deg = trial == 0 ? 40 : heading(rng);  // subject's heading
        const Eigen::Matrix3d turn =
            Eigen::AngleAxisd(theta_deg * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
        const Eigen::Vector3d shift(offset(rng), offset(rng), offset(rng));
        Eigen::Matrix3Xd lab = R_true.transpose() * (turn * model);
        lab.colwise() += shift;
        for (Eigen::Index k = 0; k < lab.size(); ++k) lab.data()[k] += noise(rng);
        const LabFrameDetection d = detectLabFrame(model, lab, "synthetic");
        SCOPED_TRACE(std::string(up) + " " + fwd + " heading " + std::to_string(theta_deg));
        EXPECT_EQ(d.up, up);
        EXPECT_EQ(d.forward, fwd);
        EXPECT_EQ(d.R_model_lab, R_true);
        EXPECT_EQ(d.points, 30);
        EXPECT_LT(d.tilt_deg, 3);
        EXPECT_NEAR(d.heading_deg, std::abs(theta_deg), 5);
        EXPECT_NEAR(d.misfit_deg, std::abs(theta_deg), 5);
        worst_tilt = std::max(worst_tilt, d.tilt_deg);
        worst_heading_error =
            std::max(worst_heading_error, std::abs(d.heading_deg - std::abs(theta_deg)));
        EXPECT_NE(d.decision.find("up = " + std::string(up) + ", forward = " + fwd),
                  std::string::npos)
            << d.decision;
        EXPECT_NE(d.decision.find("30 points, synthetic"), std::string::npos) << d.decision;
        // Facing between two lab axes (more than 30 deg off the nearest) is said.
        if (std::abs(std::abs(theta_deg) - 30) > 5) {
          EXPECT_EQ(d.decision.find("faces between") != std::string::npos, std::abs(theta_deg) > 30)
              << d.decision;
        }
      }
    }
  EXPECT_EQ(cases, 96);
  std::cout << "lab frame detection, 96 cases (1 cm noise, heading up to 40 deg): worst tilt "
            << worst_tilt << " deg, worst heading error " << worst_heading_error << " deg\n";
}

TEST(LabFrame, DetectionWithAGivenUpAxis) {
  std::mt19937 rng(3);
  const Eigen::Matrix3Xd model = bodyPoints(rng);
  const Eigen::Matrix3d R_true = labRotationFromAxes("-x", "+z");
  const Eigen::Matrix3Xd lab = R_true.transpose() * model;
  const LabFrameDetection d = detectLabFrame(model, lab, "", "-x");
  EXPECT_EQ(d.R_model_lab, R_true);
  EXPECT_NE(d.decision.find("up = -x (given), forward = +z (detected from 30 points;"),
            std::string::npos)
      << d.decision;
  EXPECT_NEAR(d.misfit_deg, 0, 1e-9);
  // A wrong given up axis is kept (only forward is detected), and the tilt shows it.
  const LabFrameDetection w = detectLabFrame(model, lab, "", "+y");
  EXPECT_EQ(w.up, "+y");
  EXPECT_NEAR(w.tilt_deg, 90, 1e-6);
  EXPECT_THROW(detectLabFrame(model, lab, "", "up"), std::invalid_argument);
}

TEST(LabFrame, DetectionErrors) {
  const Eigen::Matrix3d R = labRotationFromAxes("+z", "+x");
  Eigen::Matrix3Xd two(3, 2);
  two << 0, 1, 0, 1, 0, 0;
  expectInputError([&] { detectLabFrame(two, R.transpose() * two, "t.c3d"); },
                   {"t.c3d", "cannot detect the lab frame: 2 usable points", "at least 3"});
  // NaN columns are not usable: 5 points, 3 missing.
  Eigen::Matrix3Xd five(3, 5);
  five << 0, 1, 0, 0.3, 0.1, 0, 0, 1, 0.2, 0.5, 0, 0, 0, 1, 0.7;
  Eigen::Matrix3Xd lab = R.transpose() * five;
  lab.col(1).setConstant(NAN);
  Eigen::Matrix3Xd model = five;
  model.col(2).x() = NAN;
  model.col(4).z() = NAN;
  expectInputError([&] { detectLabFrame(model, lab, "t.c3d"); }, {"2 usable points"});
  // Collinear and coincident points.
  Eigen::Matrix3Xd line(3, 6);
  for (int k = 0; k < 6; ++k) line.col(k) = Eigen::Vector3d(0.1, 0.3, -0.2) * k;
  expectInputError([&] { detectLabFrame(line, R.transpose() * line); },
                   {"6 usable points of the model are collinear or coincide"});
  expectInputError([&] { detectLabFrame(five, Eigen::Matrix3Xd::Zero(3, 5)); },
                   {"of the trial are collinear or coincide"});
  EXPECT_THROW(detectLabFrame(five, two), std::invalid_argument);
  EXPECT_THROW(labRotationFromAxes("z", "-z"), std::invalid_argument);
  EXPECT_THROW(labRotationFromAxes("y", "y"), std::invalid_argument);
}

}  // namespace lab_frame_test
}  // namespace somato
