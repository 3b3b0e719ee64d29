// Tests of core/filter.cpp: the zero-lag Butterworth low-pass, resampling and derivatives.
#include <somato/core/model/model.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/filter.h>

#include <gtest/gtest.h>
#include <Eigen/QR>

#include <cmath>
#include <random>

namespace somato {
namespace filter_test {

// Amplitude and phase of the component at frequency f (Hz) of x(t) over samples [a, b).
void fitSine(const Eigen::VectorXd& t, const Eigen::VectorXd& x, double f, int a, int b,
             double* amplitude, double* phase) {
  Eigen::MatrixXd A(b - a, 2);
  for (int k = a; k < b; ++k) {
    A(k - a, 0) = std::sin(2 * M_PI * f * t[k]);
    A(k - a, 1) = std::cos(2 * M_PI * f * t[k]);
  }
  const Eigen::Vector2d c = A.colPivHouseholderQr().solve(x.segment(a, b - a));
  *amplitude = c.norm();
  *phase = std::atan2(c[1], c[0]);  // x = amp sin(wt + phase)
}

TEST(Filter, ButterworthIsMinus6dBAtCutoffAndZeroLag) {
  const double fs = 1000, fc = 6;
  const int n = 10000;
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(n, 0, (n - 1) / fs);
  for (double f : {fc, 0.5 * fc, 2.0 * fc, 2.0}) {
    Eigen::MatrixXd x(n, 1);
    for (int k = 0; k < n; ++k) x(k, 0) = std::sin(2 * M_PI * f * t[k] + 0.3);
    lowPassZeroLag(x, fs, fc);
    double amp, phase;
    fitSine(t, x.col(0), f, 2000, 8000, &amp, &phase);
    // Forward-backward: |H|^2 = 1 / (1 + (f/fc)^8) for the pre-warped bilinear design
    // (exact at f = fc; within the warping error elsewhere, tiny at f << fs).
    const double w = std::tan(M_PI * f / fs) / std::tan(M_PI * fc / fs);
    const double expected = 1.0 / (1.0 + std::pow(w, 8));
    EXPECT_NEAR(amp, expected, 1e-6) << "f = " << f;
    if (f == fc) {
      EXPECT_NEAR(20 * std::log10(amp), -6.0206, 1e-4);
    }
    EXPECT_NEAR(phase, 0.3, 1e-6) << "zero lag at f = " << f;
  }
}

TEST(Filter, ConstantAndRampPassUnchanged) {
  const int n = 300;
  Eigen::MatrixXd x(n, 2);
  for (int k = 0; k < n; ++k) {
    x(k, 0) = 1.5;
    x(k, 1) = -0.2 + 0.01 * k;
  }
  const Eigen::MatrixXd x0 = x;
  lowPassZeroLag(x, 100, 6);
  EXPECT_LT((x - x0).cwiseAbs().maxCoeff(), 1e-11);
}

TEST(Filter, RejectsCutoffAboveNyquist) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(20, 1);
  EXPECT_THROW(lowPassZeroLag(x, 100, 50), std::invalid_argument);
  EXPECT_THROW(lowPassZeroLag(x, 100, -1), std::invalid_argument);
}

TEST(Filter, DerivativesExactOnQuarticAndAccurateOnSine) {
  const int n = 40;
  const double h = 0.01;
  Eigen::MatrixXd x(n, 2), d1, d2;
  for (int k = 0; k < n; ++k) {
    const double t = 0.3 + k * h;
    x(k, 0) = 1 - 2 * t + 3 * t * t - 0.5 * t * t * t + 0.25 * t * t * t * t;
    x(k, 1) = std::sin(3 * t);
  }
  differentiateUniform(x, h, d1, d2);
  for (int k = 0; k < n; ++k) {
    const double t = 0.3 + k * h;
    EXPECT_NEAR(d1(k, 0), -2 + 6 * t - 1.5 * t * t + t * t * t, 1e-9) << k;
    EXPECT_NEAR(d2(k, 0), 6 - 3 * t + 3 * t * t, 1e-7) << k;
    // Truncation (f = sin 3t, h = 0.01): first derivative h^4 |f^(5)| / 30 = 8.1e-8 at the
    // centre, h^4 |f^(5)| / 5 = 4.9e-7 at the ends; second derivative h^4 |f^(6)| / 90 =
    // 8.1e-8 at the centre, (5/6) h^3 |f^(5)| = 2.0e-4 at the ends (third order there).
    const bool centre = k >= 2 && k < n - 2;
    EXPECT_NEAR(d1(k, 1), 3 * std::cos(3 * t), centre ? 1e-7 : 6e-7) << k;
    EXPECT_NEAR(d2(k, 1), -9 * std::sin(3 * t), centre ? 1e-7 : 2.5e-4) << k;
  }
  EXPECT_THROW(differentiateUniform(x.topRows(4), h, d1, d2), std::invalid_argument);
}

TEST(Filter, CubicResamplingOfIrregularSamples) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.4, 0.4);
  const int n = 400;
  Eigen::VectorXd t(n);
  for (int k = 0; k < n; ++k) t[k] = 0.005 * (k + (k > 0 && k < n - 1 ? jitter(rng) : 0.0));
  Eigen::MatrixXd y(n, 1);
  for (int k = 0; k < n; ++k) y(k, 0) = std::sin(2 * M_PI * 1.3 * t[k]);
  EXPECT_FALSE(isUniformGrid(t));
  const Eigen::VectorXd tn = Eigen::VectorXd::LinSpaced(1000, t[0], t[n - 1]);
  const Eigen::MatrixXd yn = resampleCubic(t, y, tn);
  for (int k = 0; k < tn.size(); ++k) {
    const double tol = (tn[k] < 0.05 || tn[k] > t[n - 1] - 0.05) ? 1e-4 : 2e-7;
    EXPECT_NEAR(yn(k, 0), std::sin(2 * M_PI * 1.3 * tn[k]), tol) << tn[k];
  }
  // Interpolation at the samples returns the samples.
  EXPECT_NEAR((resampleCubic(t, y, t) - y).cwiseAbs().maxCoeff(), 0, 1e-14);
  EXPECT_THROW(resampleCubic(t, y, Eigen::VectorXd::Constant(1, 10.0)), std::invalid_argument);
}

// A model with a ball joint, a pin and a free joint, in code.
Model threeJointModel() {
  Model m;
  m.name = "three";
  for (const char* b : {"a", "b", "c"}) {
    Body body;
    body.name = b;
    body.mass_kg = 1;
    m.bodies.push_back(body);
  }
  Joint j;
  j.name = "ja";
  j.type = JointType::Ball;
  j.parent = "ground";
  j.child = "a";
  m.joints.push_back(j);
  j.name = "jb";
  j.type = JointType::Pin;
  j.parent = "a";
  j.child = "b";
  m.joints.push_back(j);
  j.name = "jc";
  j.type = JointType::Free;
  j.parent = "ground";
  j.child = "c";
  m.joints.push_back(j);
  return m;
}

// r(t): a rotation whose angle passes through pi (where rotation vectors wrap) with a
// turning axis.
Vec3 rotationPath(double t) {
  const double angle = 2.6 + 1.2 * t;
  const Vec3 axis = Vec3(std::cos(t), std::sin(0.7 * t), 0.5).normalized();
  return angle * axis;
}

TEST(Filter, BallSpeedsMatchRotationVectorRateThroughPi) {
  const Model m = threeJointModel();
  const Topology topo = buildTopology(m);
  const int n = 1001;
  const double h = 1e-3;
  Eigen::VectorXd time(n);
  Eigen::MatrixXd q(n, topo.ncoord);
  const int ja = topo.findLink("a"), jb = topo.findLink("b"), jc = topo.findLink("c");
  for (int k = 0; k < n; ++k) {
    const double t = k * h;
    time[k] = t;
    // Feed the wrapped form (angle in [0, pi]) as a pose file would.
    q.row(k).segment<3>(topo.links[ja].coord_offset) =
        vectorFromRotation(rotationFromVector(rotationPath(t))).transpose();
    q(k, topo.links[jb].coord_offset) = std::sin(2 * t);
    q.row(k).segment<3>(topo.links[jc].coord_offset) =
        vectorFromRotation(rotationFromVector(-rotationPath(1.3 * t))).transpose();
    q.row(k).segment<3>(topo.links[jc].coord_offset + 3) =
        Vec3(t * t, std::cos(t), 0.1).transpose();
  }
  MotionFilterOptions opt;
  opt.cutoff_Hz = 0;  // differentiation only
  const FilteredMotion fm = filterMotion(topo, time, q, opt);
  ASSERT_EQ(fm.speeds.rows(), n);
  EXPECT_FALSE(fm.resampled);
  auto wAt = [&](double t) {
    const double e = 1e-5;
    const Vec3 r = rotationPath(t);
    return angularVelocityFromRotationVectorRate(
        r, (rotationPath(t + e) - rotationPath(t - e)) / (2 * e));
  };
  double max_w = 0, max_a = 0;
  for (int k = 0; k < n; ++k) {
    const double t = k * h;
    const Vec3 w = wAt(t);
    const Vec3 wdot = (wAt(t + 1e-4) - wAt(t - 1e-4)) / 2e-4;
    max_w = std::max(
        max_w, (fm.speeds.row(k).segment<3>(topo.links[ja].dof_offset).transpose() - w).norm());
    max_a = std::max(
        max_a,
        (fm.accelerations.row(k).segment<3>(topo.links[ja].dof_offset).transpose() - wdot).norm());
    EXPECT_NEAR(fm.speeds(k, topo.links[jb].dof_offset), 2 * std::cos(2 * t), 1e-9);
    EXPECT_NEAR(fm.accelerations(k, topo.links[jc].dof_offset + 3), 2.0, 1e-6);
    // The pose is reproduced (as a rotation).
    const Mat3 R = rotationFromVector(
        fm.coordinates.row(k).segment<3>(topo.links[ja].coord_offset).transpose());
    EXPECT_LT((R - rotationFromVector(rotationPath(t))).norm(), 1e-12);
  }
  EXPECT_LT(max_w, 1e-8);
  EXPECT_LT(max_a, 1e-5);
}

TEST(Filter, MotionOnIrregularGridIsResampledUniformly) {
  const Model m = threeJointModel();
  const Topology topo = buildTopology(m);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const int n = 300;
  Eigen::VectorXd time(n);
  for (int k = 0; k < n; ++k) time[k] = 0.01 * (k + (k > 0 && k < n - 1 ? jitter(rng) : 0.0));
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(n, topo.ncoord);
  const int pin = topo.links[topo.findLink("b")].coord_offset;
  for (int k = 0; k < n; ++k) q(k, pin) = std::sin(2 * M_PI * 0.5 * time[k]);
  const FilteredMotion fm = filterMotion(topo, time, q);  // 6 Hz default
  EXPECT_TRUE(fm.resampled);
  EXPECT_TRUE(isUniformGrid(fm.time_s));
  const int dof = topo.links[topo.findLink("b")].dof_offset;
  const double w = 2 * M_PI * 0.5;
  // Away from the ends (0.4 s): filtfilt edge transients are not what is tested here.
  for (int k = 40; k < fm.time_s.size() - 40; ++k) {
    EXPECT_NEAR(fm.coordinates(k, pin), std::sin(w * fm.time_s[k]), 1e-5);
    EXPECT_NEAR(fm.speeds(k, dof), w * std::cos(w * fm.time_s[k]), 1e-4);
    EXPECT_NEAR(fm.accelerations(k, dof), -w * w * std::sin(w * fm.time_s[k]), 2e-3);
  }
  // Noise above the cut-off is removed.
  std::normal_distribution<double> noise(0, 1e-3);
  Eigen::MatrixXd qn = q;
  for (int k = 0; k < n; ++k) qn(k, pin) += noise(rng);
  const FilteredMotion fn = filterMotion(topo, time, qn);
  double err = 0;
  for (int k = 20; k < fn.time_s.size() - 20; ++k)
    err = std::max(err, std::abs(fn.coordinates(k, pin) - std::sin(w * fn.time_s[k])));
  EXPECT_LT(err, 1e-3);
  EXPECT_THROW(filterMotion(topo, time.head(4), q.topRows(4)), std::invalid_argument);
}

}  // namespace filter_test
}  // namespace somato
