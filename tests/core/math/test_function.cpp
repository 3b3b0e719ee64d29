// Scalar functions (core/math/function.h): interpolation, end conditions, extrapolation,
// derivatives against finite differences, scaling and composition.
#include <somato/core/math/function.h>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace function_test {

using somato::ScalarFunction;

double centralDifference(const ScalarFunction& f, double x, int order) {
  const double h = 1e-5;
  if (order == 1) return (f.value(x + h) - f.value(x - h)) / (2 * h);
  return (f.derivative(x + h, 1) - f.derivative(x - h, 1)) / (2 * h);
}

void expectDerivativesMatch(const ScalarFunction& f, const std::vector<double>& xs) {
  for (double x : xs) {
    EXPECT_NEAR(f.derivative(x, 1), centralDifference(f, x, 1), 1e-6 * (1 + std::abs(f.derivative(x, 1))))
        << f.describe() << " at x = " << x;
    EXPECT_NEAR(f.derivative(x, 2), centralDifference(f, x, 2), 1e-5 * (1 + std::abs(f.derivative(x, 2))))
        << f.describe() << " at x = " << x;
  }
}

// Knots of the shape of a knee translation (OpenSim's gait models): x in rad, y in m.
const std::vector<double> kX = {-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066,
                                -0.174533, 0.197344, 0.337395, 0.490178, 1.52146, 2.0944};
const std::vector<double> kY = {-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031,
                                -0.005227, -0.005435, -0.005574, -0.005435, -0.00525};

TEST(ScalarFunction, ElementaryKindsAndTheirDerivatives) {
  EXPECT_DOUBLE_EQ(ScalarFunction().value(0.7), 0.7);
  EXPECT_DOUBLE_EQ(ScalarFunction::constant(2.5).value(-3), 2.5);
  EXPECT_DOUBLE_EQ(ScalarFunction::constant(2.5).derivative(1, 1), 0);
  const ScalarFunction lin = ScalarFunction::linear(-1.5, 0.25);
  EXPECT_DOUBLE_EQ(lin.value(2), -2.75);
  EXPECT_DOUBLE_EQ(lin.derivative(2), -1.5);
  // 2 x^3 - x + 4, highest power first.
  const ScalarFunction p = ScalarFunction::polynomial({2, 0, -1, 4});
  for (double x : {-1.3, 0.0, 0.4, 2.2}) {
    EXPECT_NEAR(p.value(x), 2 * x * x * x - x + 4, 1e-12);
    EXPECT_NEAR(p.derivative(x, 1), 6 * x * x - 1, 1e-12);
    EXPECT_NEAR(p.derivative(x, 2), 12 * x, 1e-12);
  }
}

TEST(ScalarFunction, SplinesInterpolateTheirKnots) {
  for (const ScalarFunction& f :
       {ScalarFunction::simmSpline(kX, kY), ScalarFunction::naturalCubicSpline(kX, kY),
        ScalarFunction::piecewiseLinear(kX, kY)}) {
    for (size_t i = 0; i < kX.size(); ++i) EXPECT_NEAR(f.value(kX[i]), kY[i], 1e-15) << f.describe();
  }
}

TEST(ScalarFunction, SimmSplineReproducesACubicExactly) {
  // Forsythe-Malcolm-Moler end conditions match third differences: a cubic is reproduced.
  std::vector<double> x = {-1, -0.4, 0.1, 0.3, 0.9, 1.6}, y;
  auto cubic = [](double t) { return 0.5 * t * t * t - t * t + 0.25 * t - 2; };
  for (double t : x) y.push_back(cubic(t));
  const ScalarFunction f = ScalarFunction::simmSpline(x, y);
  for (double t = -1; t <= 1.6; t += 0.037) {
    EXPECT_NEAR(f.value(t), cubic(t), 1e-12);
    EXPECT_NEAR(f.derivative(t, 1), 1.5 * t * t - 2 * t + 0.25, 1e-11);
  }
}

TEST(ScalarFunction, NaturalSplineHasZeroCurvatureAtItsEnds) {
  const ScalarFunction f = ScalarFunction::naturalCubicSpline(kX, kY);
  EXPECT_NEAR(f.derivative(kX.front() + 1e-9, 2), 0, 1e-6);
  EXPECT_NEAR(f.derivative(kX.back() - 1e-9, 2), 0, 1e-6);
  // Curvature is continuous at interior knots (C2).
  for (size_t i = 1; i + 1 < kX.size(); ++i)
    EXPECT_NEAR(f.derivative(kX[i] - 1e-10, 2), f.derivative(kX[i] + 1e-10, 2), 1e-5);
  // A straight line is reproduced.
  const ScalarFunction line = ScalarFunction::naturalCubicSpline({0, 1, 3, 4}, {1, 3, 7, 9});
  EXPECT_NEAR(line.value(2.2), 5.4, 1e-14);
}

TEST(ScalarFunction, DerivativesMatchFiniteDifferences) {
  const std::vector<double> xs = {-2.0, -1.5, -0.9, -0.2, 0.0, 0.25, 0.41, 1.0, 1.9};
  expectDerivativesMatch(ScalarFunction::simmSpline(kX, kY), xs);
  expectDerivativesMatch(ScalarFunction::naturalCubicSpline(kX, kY), xs);
  expectDerivativesMatch(ScalarFunction::polynomial({0.3, -2, 1, 0.5}), xs);
  expectDerivativesMatch(ScalarFunction::simmSpline(kX, kY).scaled(1.07), xs);
}

TEST(ScalarFunction, ExtrapolatesAlongTheEndTangent) {
  const ScalarFunction f = ScalarFunction::simmSpline(kX, kY);
  const double s0 = f.derivative(kX.front(), 1), s1 = f.derivative(kX.back(), 1);
  EXPECT_NEAR(f.value(kX.front() - 0.5), kY.front() - 0.5 * s0, 1e-15);
  EXPECT_NEAR(f.value(kX.back() + 0.3), kY.back() + 0.3 * s1, 1e-15);
  EXPECT_DOUBLE_EQ(f.derivative(kX.back() + 0.3, 2), 0);
  const ScalarFunction pl = ScalarFunction::piecewiseLinear({0, 1, 2}, {0, 2, 1});
  EXPECT_DOUBLE_EQ(pl.value(3), 0);  // slope -1 continued
  EXPECT_DOUBLE_EQ(pl.value(-1), -2);
  EXPECT_DOUBLE_EQ(pl.value(0.5), 1);
}

TEST(ScalarFunction, ScaledAndComposedFollowTheChainRule) {
  const ScalarFunction outer = ScalarFunction::simmSpline(kX, kY).scaled(0.9);
  const ScalarFunction inner = ScalarFunction::polynomial({0.2, 1.1, -0.3});
  const ScalarFunction f = outer.composed(inner);
  for (double x : {-1.2, -0.3, 0.4, 1.1}) {
    const double g = inner.value(x);
    EXPECT_NEAR(f.value(x), outer.value(g), 1e-15);
    EXPECT_NEAR(f.derivative(x, 1), outer.derivative(g, 1) * inner.derivative(x, 1), 1e-13);
  }
  expectDerivativesMatch(f, {-1.2, -0.3, 0.4, 1.1});
  EXPECT_DOUBLE_EQ(outer.scaled(2).scale(), 1.8);
  // A constant stays constant under composition.
  EXPECT_TRUE(ScalarFunction::constant(3).composed(inner).isConstant());
  EXPECT_EQ(f.inner()->kind(), ScalarFunction::Kind::Polynomial);
}

TEST(ScalarFunction, RejectsBadKnots) {
  EXPECT_THROW(ScalarFunction::simmSpline({0, 1}, {0}), std::invalid_argument);
  EXPECT_THROW(ScalarFunction::simmSpline({0}, {0}), std::invalid_argument);
  EXPECT_THROW(ScalarFunction::naturalCubicSpline({0, 1, 1}, {0, 1, 2}), std::invalid_argument);
  EXPECT_THROW(ScalarFunction::piecewiseLinear({0, NAN}, {0, 1}), std::invalid_argument);
  EXPECT_THROW(ScalarFunction::polynomial({}), std::invalid_argument);
  EXPECT_THROW(ScalarFunction::linear(1, INFINITY), std::invalid_argument);
  try {
    ScalarFunction::simmSpline({0, 2, 1}, {0, 1, 2});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("knot 3"), std::string::npos) << e.what();
  }
}

}  // namespace function_test
