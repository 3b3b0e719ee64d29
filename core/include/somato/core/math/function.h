// somato/core/math/function.h -- scalar functions of one variable, OpenSim's Function family:
// what a custom joint's transform axes, a moving path point's coordinates and a coupled
// coordinate are functions of.
//
//   constant         f(x) = c
//   linear           f(x) = a x + b                       (OpenSim LinearFunction "a b")
//   polynomial       f(x) = c_0 x^n + c_1 x^(n-1) + ... + c_n   (highest power first, as
//                                                          OpenSim's PolynomialFunction)
//   piecewise linear through knots (x_i, y_i)             (PiecewiseLinearFunction)
//   natural cubic    cubic spline through the knots, f'' = 0 at both ends
//                                                         (NaturalCubicSpline)
//   simm spline      cubic spline through the knots with Forsythe, Malcolm & Moler's end
//                    conditions (the end cubics match the third divided differences of the
//                    first and last four knots; SIMM's and OpenSim's SimmSpline)
// Splines and piecewise-linear functions continue beyond the first and last knot along the
// end tangent (linear extrapolation, f'' = 0 there), as OpenSim's do. Two knots make any
// spline the straight line through them. A function can be scaled (OpenSim's
// MultiplierFunction: s f(x)) and composed (f(g(x)), a coordinate coupled to another).
//
// Values are immutable after construction; copying is cheap (the knots and coefficients are
// shared). Units are the caller's: a rotation axis's function maps a coordinate (rad or m) to
// an angle (rad), a translation's to metres.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace somato {

class ScalarFunction {
 public:
  enum class Kind { Constant, Linear, Polynomial, PiecewiseLinear, NaturalCubicSpline, SimmSpline };

  /// The identity f(x) = x (linear 1, 0).
  ScalarFunction();

  static ScalarFunction constant(double value);
  static ScalarFunction linear(double slope, double intercept);
  /// Coefficients from the highest power down to the constant term (>= 1 of them).
  static ScalarFunction polynomial(std::vector<double> coefficients);
  /// Knots: x strictly increasing, x.size() == y.size() >= 2 (>= 1 for piecewise linear
  /// with one knot: a constant). Throws std::invalid_argument (saying what is wrong) otherwise
  /// or on a non-finite value.
  static ScalarFunction piecewiseLinear(std::vector<double> x, std::vector<double> y);
  static ScalarFunction naturalCubicSpline(std::vector<double> x, std::vector<double> y);
  static ScalarFunction simmSpline(std::vector<double> x, std::vector<double> y);

  /// s * f(x) (scales multiply when applied twice).
  ScalarFunction scaled(double factor) const;
  /// f(inner(x)).
  ScalarFunction composed(const ScalarFunction& inner) const;

  /// f(x).
  double value(double x) const;
  /// d^order f / dx^order at x, order 0, 1 or 2 (throws std::invalid_argument otherwise).
  double derivative(double x, int order = 1) const;

  Kind kind() const { return kind_; }
  /// Knots (splines, piecewise linear), or empty.
  const std::vector<double>& x() const;
  const std::vector<double>& y() const;
  /// Constant: {c}; linear: {a, b}; polynomial: the coefficients, highest power first;
  /// splines: empty.
  const std::vector<double>& coefficients() const;
  /// The multiplier s (1 unless scaled()).
  double scale() const { return scale_; }
  /// The inner function of a composition, or nullptr.
  const ScalarFunction* inner() const { return inner_.get(); }
  /// True when f does not depend on x (a constant, however scaled or composed).
  bool isConstant() const { return kind_ == Kind::Constant; }

  /// A one-line description, e.g. "simm_spline(7 knots, x in [-2.094, 0.174])".
  std::string describe() const;

 private:
  struct Data;
  ScalarFunction(Kind kind, std::shared_ptr<const Data> data);
  /// Value and first two derivatives of the unscaled, uncomposed function at x.
  void evaluate(double x, double* f, double* df, double* ddf) const;

  Kind kind_ = Kind::Linear;
  std::shared_ptr<const Data> data_;
  double scale_ = 1;
  std::shared_ptr<const ScalarFunction> inner_;
};

/// Name of a kind as in model files: "constant", "linear", "polynomial", "piecewise_linear",
/// "natural_cubic_spline", "simm_spline".
const char* toString(ScalarFunction::Kind kind);

}  // namespace somato
