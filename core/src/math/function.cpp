#include <somato/core/math/function.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace somato {

struct ScalarFunction::Data {
  std::vector<double> x, y;  ///< knots
  std::vector<double> coefficients;
  /// Splines: on [x_i, x_{i+1}], f = y_i + b_i t + c_i t^2 + d_i t^3 with t = x - x_i
  /// (b, c, d also at the last knot: the end tangent b_{n-1}).
  std::vector<double> b, c, d;
};

namespace {

const std::vector<double>& emptyVector() {
  static const std::vector<double> empty;
  return empty;
}

void checkKnots(const std::vector<double>& x, const std::vector<double>& y, size_t min_count,
                const char* what) {
  if (x.size() != y.size())
    throw std::invalid_argument(std::string(what) + ": " + std::to_string(x.size()) +
                                " x values but " + std::to_string(y.size()) + " y values");
  if (x.size() < min_count)
    throw std::invalid_argument(std::string(what) + ": needs at least " +
                                std::to_string(min_count) + " knots, has " +
                                std::to_string(x.size()));
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]))
      throw std::invalid_argument(std::string(what) + ": knot " + std::to_string(i + 1) +
                                  " is not a finite number");
    if (i > 0 && !(x[i] > x[i - 1]))
      throw std::invalid_argument(std::string(what) + ": x values must increase strictly (knot " +
                                  std::to_string(i + 1) + ")");
  }
}

/// Forsythe, Malcolm & Moler's cubic spline (Computer Methods for Mathematical Computations,
/// 1977, routine SPLINE), n >= 3: the end cubics match the third divided differences of the
/// first and last four knots (n > 3; n = 3: zero third derivative). Writes b, c, d (size n).
void fmmSpline(const std::vector<double>& x, const std::vector<double>& y, std::vector<double>& b,
               std::vector<double>& c, std::vector<double>& d) {
  const int n = static_cast<int>(x.size());
  b.assign(n, 0);
  c.assign(n, 0);
  d.assign(n, 0);
  const int last = n - 1;
  // Tridiagonal system: d the interval widths (off-diagonal), b the diagonal, c the
  // right-hand side.
  d[0] = x[1] - x[0];
  c[1] = (y[1] - y[0]) / d[0];
  for (int i = 1; i < last; ++i) {
    d[i] = x[i + 1] - x[i];
    b[i] = 2.0 * (d[i - 1] + d[i]);
    c[i + 1] = (y[i + 1] - y[i]) / d[i];
    c[i] = c[i + 1] - c[i];
  }
  b[0] = -d[0];
  b[last] = -d[n - 2];
  c[0] = 0;
  c[last] = 0;
  if (n > 3) {
    c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
    c[last] = c[n - 2] / (x[last] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
    c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
    c[last] = -c[last] * d[n - 2] * d[n - 2] / (x[last] - x[n - 4]);
  }
  for (int i = 1; i < n; ++i) {
    const double t = d[i - 1] / b[i - 1];
    b[i] -= t * d[i - 1];
    c[i] -= t * c[i - 1];
  }
  c[last] /= b[last];
  for (int i = n - 2; i >= 0; --i) c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
  // Polynomial coefficients on each interval.
  b[last] = (y[last] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[last]);
  for (int i = 0; i < last; ++i) {
    b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
    d[i] = (c[i + 1] - c[i]) / d[i];
    c[i] = 3.0 * c[i];
  }
  c[last] = 3.0 * c[last];
  d[last] = d[n - 2];
}

/// The natural cubic spline (f'' = 0 at both ends), n >= 3: second derivatives M_i from the
/// tridiagonal system h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
/// = 6 (s_i - s_{i-1}), s_i the slope of interval i (Thomas algorithm). Writes b, c, d
/// (size n; at the last knot b is the end slope, c = d = 0).
void naturalSpline(const std::vector<double>& x, const std::vector<double>& y,
                   std::vector<double>& b, std::vector<double>& c, std::vector<double>& d) {
  const int n = static_cast<int>(x.size());
  std::vector<double> h(n - 1), s(n - 1), M(n, 0.0), diag(n, 1.0), rhs(n, 0.0);
  for (int i = 0; i + 1 < n; ++i) {
    h[i] = x[i + 1] - x[i];
    s[i] = (y[i + 1] - y[i]) / h[i];
  }
  for (int i = 1; i + 1 < n; ++i) {
    diag[i] = 2.0 * (h[i - 1] + h[i]);
    rhs[i] = 6.0 * (s[i] - s[i - 1]);
  }
  // Forward elimination over the interior rows (M_0 = 0, so row 1 has no sub-diagonal).
  for (int i = 2; i + 1 < n; ++i) {
    const double t = h[i - 1] / diag[i - 1];
    diag[i] -= t * h[i - 1];
    rhs[i] -= t * rhs[i - 1];
  }
  for (int i = n - 2; i >= 1; --i) M[i] = (rhs[i] - (i + 1 < n - 1 ? h[i] * M[i + 1] : 0.0)) / diag[i];
  b.assign(n, 0);
  c.assign(n, 0);
  d.assign(n, 0);
  for (int i = 0; i + 1 < n; ++i) {
    b[i] = s[i] - h[i] * (2.0 * M[i] + M[i + 1]) / 6.0;
    c[i] = 0.5 * M[i];
    d[i] = (M[i + 1] - M[i]) / (6.0 * h[i]);
  }
  const int k = n - 2;
  b[n - 1] = b[k] + h[k] * (2.0 * c[k] + 3.0 * h[k] * d[k]);
}

}  // namespace

ScalarFunction::ScalarFunction() : ScalarFunction(linear(1, 0)) {}

ScalarFunction::ScalarFunction(Kind kind, std::shared_ptr<const Data> data)
    : kind_(kind), data_(std::move(data)) {}

ScalarFunction ScalarFunction::constant(double value) {
  if (!std::isfinite(value)) throw std::invalid_argument("constant: value is not a finite number");
  auto data = std::make_shared<Data>();
  data->coefficients = {value};
  return ScalarFunction(Kind::Constant, std::move(data));
}

ScalarFunction ScalarFunction::linear(double slope, double intercept) {
  if (!std::isfinite(slope) || !std::isfinite(intercept))
    throw std::invalid_argument("linear: coefficients must be finite numbers");
  auto data = std::make_shared<Data>();
  data->coefficients = {slope, intercept};
  return ScalarFunction(Kind::Linear, std::move(data));
}

ScalarFunction ScalarFunction::polynomial(std::vector<double> coefficients) {
  if (coefficients.empty()) throw std::invalid_argument("polynomial: needs at least one coefficient");
  for (double c : coefficients)
    if (!std::isfinite(c)) throw std::invalid_argument("polynomial: coefficients must be finite numbers");
  auto data = std::make_shared<Data>();
  data->coefficients = std::move(coefficients);
  return ScalarFunction(Kind::Polynomial, std::move(data));
}

ScalarFunction ScalarFunction::piecewiseLinear(std::vector<double> x, std::vector<double> y) {
  checkKnots(x, y, 1, "piecewise_linear");
  auto data = std::make_shared<Data>();
  const size_t n = x.size();
  data->b.assign(n, 0);
  for (size_t i = 0; i + 1 < n; ++i) data->b[i] = (y[i + 1] - y[i]) / (x[i + 1] - x[i]);
  if (n >= 2) data->b[n - 1] = data->b[n - 2];
  data->c.assign(n, 0);
  data->d.assign(n, 0);
  data->x = std::move(x);
  data->y = std::move(y);
  return ScalarFunction(Kind::PiecewiseLinear, std::move(data));
}

namespace {

/// Coefficients of a cubic spline through the knots (two knots: the straight line).
void splineCoefficients(const std::vector<double>& x, const std::vector<double>& y, bool natural,
                        std::vector<double>& b, std::vector<double>& c, std::vector<double>& d) {
  if (x.size() == 2) {
    const double s = (y[1] - y[0]) / (x[1] - x[0]);
    b = {s, s};
    c = {0, 0};
    d = {0, 0};
  } else if (natural) {
    naturalSpline(x, y, b, c, d);
  } else {
    fmmSpline(x, y, b, c, d);
  }
}

}  // namespace

ScalarFunction ScalarFunction::naturalCubicSpline(std::vector<double> x, std::vector<double> y) {
  checkKnots(x, y, 2, "natural_cubic_spline");
  auto data = std::make_shared<Data>();
  splineCoefficients(x, y, true, data->b, data->c, data->d);
  data->x = std::move(x);
  data->y = std::move(y);
  return ScalarFunction(Kind::NaturalCubicSpline, std::move(data));
}

ScalarFunction ScalarFunction::simmSpline(std::vector<double> x, std::vector<double> y) {
  checkKnots(x, y, 2, "simm_spline");
  auto data = std::make_shared<Data>();
  splineCoefficients(x, y, false, data->b, data->c, data->d);
  data->x = std::move(x);
  data->y = std::move(y);
  return ScalarFunction(Kind::SimmSpline, std::move(data));
}

ScalarFunction ScalarFunction::scaled(double factor) const {
  if (!std::isfinite(factor)) throw std::invalid_argument("scale factor is not a finite number");
  ScalarFunction f = *this;
  f.scale_ *= factor;
  return f;
}

ScalarFunction ScalarFunction::composed(const ScalarFunction& inner) const {
  ScalarFunction f = *this;
  if (kind_ == Kind::Constant) return f;  // a constant of anything is the constant
  f.inner_ = inner_ ? std::make_shared<const ScalarFunction>(inner_->composed(inner))
                    : std::make_shared<const ScalarFunction>(inner);
  return f;
}

void ScalarFunction::evaluate(double x, double* f, double* df, double* ddf) const {
  const Data& D = *data_;
  switch (kind_) {
    case Kind::Constant:
      *f = D.coefficients[0];
      *df = 0;
      *ddf = 0;
      return;
    case Kind::Linear:
      *f = D.coefficients[0] * x + D.coefficients[1];
      *df = D.coefficients[0];
      *ddf = 0;
      return;
    case Kind::Polynomial: {
      // Horner for the value and both derivatives.
      double p = 0, dp = 0, ddp = 0;
      for (double c : D.coefficients) {
        ddp = ddp * x + 2.0 * dp;
        dp = dp * x + p;
        p = p * x + c;
      }
      *f = p;
      *df = dp;
      *ddf = ddp;
      return;
    }
    case Kind::PiecewiseLinear:
    case Kind::NaturalCubicSpline:
    case Kind::SimmSpline: {
      const std::vector<double>& X = D.x;
      const size_t n = X.size();
      if (n == 1) {
        *f = D.y[0];
        *df = 0;
        *ddf = 0;
        return;
      }
      if (x <= X[0]) {
        const double t = x - X[0];
        *f = D.y[0] + D.b[0] * t;
        *df = D.b[0];
        *ddf = t == 0 ? 2.0 * D.c[0] : 0.0;
        return;
      }
      if (x >= X[n - 1]) {
        const double t = x - X[n - 1];
        *f = D.y[n - 1] + D.b[n - 1] * t;
        *df = D.b[n - 1];
        *ddf = t == 0 ? 2.0 * D.c[n - 1] : 0.0;
        return;
      }
      const size_t i = static_cast<size_t>(std::upper_bound(X.begin(), X.end(), x) - X.begin()) - 1;
      const double t = x - X[i];
      *f = D.y[i] + t * (D.b[i] + t * (D.c[i] + t * D.d[i]));
      *df = D.b[i] + t * (2.0 * D.c[i] + 3.0 * t * D.d[i]);
      *ddf = 2.0 * D.c[i] + 6.0 * t * D.d[i];
      return;
    }
  }
  *f = *df = *ddf = 0;
}

double ScalarFunction::value(double x) const { return derivative(x, 0); }

double ScalarFunction::derivative(double x, int order) const {
  if (order < 0 || order > 2)
    throw std::invalid_argument("ScalarFunction::derivative: order must be 0, 1 or 2");
  double g = x, dg = 1, ddg = 0;
  if (inner_) {
    g = inner_->value(x);
    dg = inner_->derivative(x, 1);
    ddg = order == 2 ? inner_->derivative(x, 2) : 0.0;
  }
  double f, df, ddf;
  evaluate(g, &f, &df, &ddf);
  switch (order) {
    case 0:
      return scale_ * f;
    case 1:
      return scale_ * df * dg;
    default:
      return scale_ * (ddf * dg * dg + df * ddg);
  }
}

const std::vector<double>& ScalarFunction::x() const { return data_ ? data_->x : emptyVector(); }
const std::vector<double>& ScalarFunction::y() const { return data_ ? data_->y : emptyVector(); }
const std::vector<double>& ScalarFunction::coefficients() const {
  return data_ ? data_->coefficients : emptyVector();
}

std::string ScalarFunction::describe() const {
  char buf[160];
  const Data& D = *data_;
  switch (kind_) {
    case Kind::Constant:
      std::snprintf(buf, sizeof buf, "constant(%.6g)", D.coefficients[0]);
      break;
    case Kind::Linear:
      std::snprintf(buf, sizeof buf, "linear(%.6g x + %.6g)", D.coefficients[0], D.coefficients[1]);
      break;
    case Kind::Polynomial:
      std::snprintf(buf, sizeof buf, "polynomial(degree %zu)", D.coefficients.size() - 1);
      break;
    default:
      std::snprintf(buf, sizeof buf, "%s(%zu knots, x in [%.6g, %.6g])", toString(kind_), D.x.size(),
                    D.x.front(), D.x.back());
  }
  std::string s = buf;
  if (scale_ != 1) {
    std::snprintf(buf, sizeof buf, " * %.6g", scale_);
    s += buf;
  }
  if (inner_) s += " of " + inner_->describe();
  return s;
}

const char* toString(ScalarFunction::Kind kind) {
  switch (kind) {
    case ScalarFunction::Kind::Constant:
      return "constant";
    case ScalarFunction::Kind::Linear:
      return "linear";
    case ScalarFunction::Kind::Polynomial:
      return "polynomial";
    case ScalarFunction::Kind::PiecewiseLinear:
      return "piecewise_linear";
    case ScalarFunction::Kind::NaturalCubicSpline:
      return "natural_cubic_spline";
    case ScalarFunction::Kind::SimmSpline:
      return "simm_spline";
  }
  return "?";
}

}  // namespace somato
