// Zero-lag Butterworth low-pass, resampling and differentiation (see filter.h).
#include <somato/core/motion/filter.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <somato/core/model/model.h>

namespace somato {
namespace {

/// One second-order section, direct form II transposed, a0 = 1.
struct Biquad {
  double b0, b1, b2, a1, a2;
};

/// The two sections of a 4th-order Butterworth low-pass (bilinear transform, pre-warped so
/// that |H| = 1/sqrt(2) exactly at the cut-off).
void designButterworth4(double sample_rate_Hz, double cutoff_Hz, Biquad sections[2]) {
  const double K = std::tan(M_PI * cutoff_Hz / sample_rate_Hz);
  // Analog prototype: (s^2 + 2 zeta s + 1) with 2 zeta = -2 cos(5 pi/8), -2 cos(7 pi/8).
  const double two_zeta[2] = {-2.0 * std::cos(5.0 * M_PI / 8.0), -2.0 * std::cos(7.0 * M_PI / 8.0)};
  for (int s = 0; s < 2; ++s) {
    const double a0 = 1.0 + two_zeta[s] * K + K * K;
    sections[s].b0 = K * K / a0;
    sections[s].b1 = 2.0 * K * K / a0;
    sections[s].b2 = K * K / a0;
    sections[s].a1 = 2.0 * (K * K - 1.0) / a0;
    sections[s].a2 = (1.0 - two_zeta[s] * K + K * K) / a0;
  }
}

/// Runs both sections over x in place (forward if step = +1, backward if -1), starting in
/// the steady state of a constant input equal to the first sample processed.
void runCascade(std::vector<double>& x, const Biquad sections[2], int step) {
  const int n = static_cast<int>(x.size());
  for (int s = 0; s < 2; ++s) {
    const Biquad& q = sections[s];
    const double c = step > 0 ? x.front() : x.back();
    // Steady state for constant input c (DC gain 1, so y = c).
    double z2 = (q.b2 - q.a2) * c;
    double z1 = (q.b1 - q.a1) * c + z2;
    for (int k = 0; k < n; ++k) {
      double& v = x[step > 0 ? k : n - 1 - k];
      const double in = v;
      const double y = q.b0 * in + z1;
      z1 = q.b1 * in - q.a1 * y + z2;
      z2 = q.b2 * in - q.a2 * y;
      v = y;
    }
  }
}

}  // namespace

bool isUniformGrid(const Eigen::VectorXd& t) {
  const int n = static_cast<int>(t.size());
  if (n < 3) return true;
  const double dt = (t[n - 1] - t[0]) / (n - 1);
  for (int k = 1; k < n; ++k)
    if (std::abs(t[k] - t[k - 1] - dt) >
        1e-9 * std::max(std::abs(dt), 1e-300) + 1e-12 * std::abs(t[k]))
      return false;
  return true;
}

Eigen::MatrixXd resampleCubic(const Eigen::VectorXd& t, const Eigen::MatrixXd& y,
                              const Eigen::VectorXd& tn) {
  const int n = static_cast<int>(t.size());
  if (n < 2 || y.rows() != n)
    throw std::invalid_argument("resampleCubic: need >= 2 samples and one row per time");
  for (int k = 1; k < n; ++k)
    if (!(t[k] > t[k - 1]))
      throw std::invalid_argument("resampleCubic: time not strictly increasing at sample " +
                                  std::to_string(k));
  const double span = t[n - 1] - t[0], eps = 1e-9 * span;
  for (int k = 0; k < tn.size(); ++k)
    if (tn[k] < t[0] - eps || tn[k] > t[n - 1] + eps)
      throw std::invalid_argument("resampleCubic: time " + std::to_string(tn[k]) +
                                  " s outside the samples' range");
  // Second derivatives M of the natural spline: tridiagonal system (Thomas algorithm).
  const int m = static_cast<int>(y.cols());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, m);
  if (n > 2) {
    std::vector<double> diag(n), upper(n);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, m);
    for (int k = 1; k < n - 1; ++k) {
      const double h0 = t[k] - t[k - 1], h1 = t[k + 1] - t[k];
      diag[k] = (h0 + h1) / 3.0;
      upper[k] = h1 / 6.0;
      rhs.row(k) = (y.row(k + 1) - y.row(k)) / h1 - (y.row(k) - y.row(k - 1)) / h0;
    }
    // Forward sweep over rows 1..n-2 (lower coefficient of row k is h0/6).
    for (int k = 2; k < n - 1; ++k) {
      const double lower = (t[k] - t[k - 1]) / 6.0;
      const double w = lower / diag[k - 1];
      diag[k] -= w * upper[k - 1];
      rhs.row(k) -= w * rhs.row(k - 1);
    }
    for (int k = n - 2; k >= 1; --k) {
      Eigen::RowVectorXd r = rhs.row(k);
      if (k < n - 2) r -= upper[k] * M.row(k + 1);
      M.row(k) = r / diag[k];
    }
  }
  Eigen::MatrixXd out(tn.size(), m);
  int seg = 0;
  for (int k = 0; k < tn.size(); ++k) {
    const double x = std::min(std::max(tn[k], t[0]), t[n - 1]);
    while (seg < n - 2 && x > t[seg + 1]) ++seg;
    while (seg > 0 && x < t[seg]) --seg;
    const double h = t[seg + 1] - t[seg];
    const double a = (t[seg + 1] - x) / h, b = (x - t[seg]) / h;
    out.row(k) = a * y.row(seg) + b * y.row(seg + 1) +
                 ((a * a * a - a) * M.row(seg) + (b * b * b - b) * M.row(seg + 1)) * (h * h / 6.0);
  }
  return out;
}

void lowPassZeroLag(Eigen::Ref<Eigen::MatrixXd> columns, double fs, double fc) {
  if (!(fs > 0) || !(fc > 0) || !(fc < 0.5 * fs))
    throw std::invalid_argument("low-pass cut-off " + std::to_string(fc) + " Hz must be in (0, " +
                                std::to_string(0.5 * fs) + ") Hz (half the sampling rate " +
                                std::to_string(fs) + " Hz)");
  const int n = static_cast<int>(columns.rows());
  if (n < 2) throw std::invalid_argument("low-pass: need at least 2 frames");
  Biquad sections[2];
  designButterworth4(fs, fc, sections);
  // The straight line through the first and last samples passes a zero-phase low-pass
  // unchanged (|H|^2 is flat to second order at 0 Hz), so it is taken out and put back: the
  // remainder is zero at both ends. Odd reflection of the remainder about both ends keeps
  // value and slope continuous, and the filter starts in its (zero) steady state.
  const int pad = std::min(n - 1, std::max(12, static_cast<int>(std::ceil(6.0 * fs / fc))));
  std::vector<double> x(n + 2 * pad);
  for (int c = 0; c < columns.cols(); ++c) {
    const double first = columns(0, c), slope = (columns(n - 1, c) - first) / (n - 1);
    auto rem = [&](int k) { return columns(k, c) - (first + slope * k); };
    for (int k = 0; k < pad; ++k) {
      x[k] = -rem(pad - k);
      x[pad + n + k] = -rem(n - 2 - k);
    }
    for (int k = 0; k < n; ++k) x[pad + k] = rem(k);
    runCascade(x, sections, +1);
    runCascade(x, sections, -1);
    for (int k = 0; k < n; ++k) columns(k, c) = x[pad + k] + first + slope * k;
  }
}

void differentiateUniform(const Eigen::MatrixXd& x, double h, Eigen::MatrixXd& d1,
                          Eigen::MatrixXd& d2) {
  const int n = static_cast<int>(x.rows());
  if (n < 5)
    throw std::invalid_argument("differentiation needs at least 5 frames, got " +
                                std::to_string(n));
  if (!(h > 0)) throw std::invalid_argument("differentiation: time step must be positive");
  d1.resize(n, x.cols());
  d2.resize(n, x.cols());
  const double i12h = 1.0 / (12.0 * h), i12hh = 1.0 / (12.0 * h * h);
  for (int k = 2; k < n - 2; ++k) {
    d1.row(k) = (x.row(k - 2) - 8.0 * x.row(k - 1) + 8.0 * x.row(k + 1) - x.row(k + 2)) * i12h;
    d2.row(k) = (-x.row(k - 2) + 16.0 * x.row(k - 1) - 30.0 * x.row(k) + 16.0 * x.row(k + 1) -
                 x.row(k + 2)) *
                i12hh;
  }
  // One-sided 5-point stencils on the samples 0..4 (offsets s = 0, 1 from the edge),
  // exact for polynomials of degree 4; mirrored (sign of d1 flipped) at the other end.
  static const double c1[2][5] = {{-25, 48, -36, 16, -3}, {-3, -10, 18, -6, 1}};
  static const double c2[2][5] = {{35, -104, 114, -56, 11}, {11, -20, 6, 4, -1}};
  for (int s = 0; s < 2; ++s) {
    d1.row(s).setZero();
    d2.row(s).setZero();
    d1.row(n - 1 - s).setZero();
    d2.row(n - 1 - s).setZero();
    for (int j = 0; j < 5; ++j) {
      d1.row(s) += c1[s][j] * x.row(j);
      d2.row(s) += c2[s][j] * x.row(j);
      d1.row(n - 1 - s) -= c1[s][j] * x.row(n - 1 - j);
      d2.row(n - 1 - s) += c2[s][j] * x.row(n - 1 - j);
    }
    d1.row(s) *= i12h;
    d2.row(s) *= i12hh;
    d1.row(n - 1 - s) *= i12h;
    d2.row(n - 1 - s) *= i12hh;
  }
}

FilteredMotion filterMotion(const Topology& topo, const Eigen::VectorXd& time_s,
                            const Eigen::MatrixXd& coordinates, const MotionFilterOptions& opt) {
  const int n = static_cast<int>(time_s.size());
  if (coordinates.rows() != n || coordinates.cols() != topo.ncoord)
    throw std::invalid_argument("filterMotion: coordinates must be " + std::to_string(n) + " x " +
                                std::to_string(topo.ncoord) + ", got " +
                                std::to_string(coordinates.rows()) + " x " +
                                std::to_string(coordinates.cols()));
  if (n < 5)
    throw std::invalid_argument("the motion has " + std::to_string(n) +
                                " frames; inverse dynamics needs at least 5");
  for (int k = 1; k < n; ++k)
    if (!(time_s[k] > time_s[k - 1]))
      throw std::invalid_argument("time not strictly increasing at frame " + std::to_string(k));
  if (opt.resample_rate_Hz < 0) throw std::invalid_argument("resample rate must be >= 0 Hz");

  // Channels: quaternions (4 per ball/free link, sign-continuous) and scalars (positions,
  // pin angles, custom joints' coordinates).
  struct Chan {
    int link, coord, col;
    bool rotation;
  };
  std::vector<Chan> chans;
  int ncols = 0;
  for (int l = 0; l < static_cast<int>(topo.links.size()); ++l) {
    const Link& L = topo.links[l];
    if (L.type == JointType::Free || L.type == JointType::Ball) {
      chans.push_back({l, L.coord_offset, ncols, true});
      ncols += 4;
      if (L.type == JointType::Free) {
        for (int i = 0; i < 3; ++i) chans.push_back({l, L.coord_offset + 3 + i, ncols++, false});
      }
    } else if (L.type == JointType::Pin || L.type == JointType::Custom) {
      for (int i = 0; i < L.coord_count; ++i)
        chans.push_back({l, L.coord_offset + i, ncols++, false});
    }
  }
  Eigen::MatrixXd raw(n, ncols);
  for (const Chan& c : chans) {
    if (!c.rotation) {
      raw.col(c.col) = coordinates.col(c.coord);
      continue;
    }
    Eigen::Vector4d prev = Eigen::Vector4d::Zero();
    for (int k = 0; k < n; ++k) {
      const Vec3 r = coordinates.row(k).segment<3>(c.coord).transpose();
      const Eigen::Quaterniond q(rotationFromVector(r));
      Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
      if (k > 0 && v.dot(prev) < 0) v = -v;
      raw.row(k).segment<4>(c.col) = v.transpose();
      prev = v;
    }
  }

  FilteredMotion out;
  double rate = opt.resample_rate_Hz;
  const bool uniform = isUniformGrid(time_s);
  if (rate == 0 && !uniform) {
    std::vector<double> dt(n - 1);
    for (int k = 0; k + 1 < n; ++k) dt[k] = time_s[k + 1] - time_s[k];
    std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
    rate = 1.0 / dt[dt.size() / 2];
  }
  Eigen::MatrixXd x;
  if (rate > 0) {
    const double span = time_s[n - 1] - time_s[0];
    const int m = static_cast<int>(std::floor(span * rate * (1 + 1e-12))) + 1;
    if (m < 5)
      throw std::invalid_argument("resampling at " + std::to_string(rate) +
                                  " Hz leaves fewer than 5 frames");
    out.time_s = Eigen::VectorXd::LinSpaced(m, time_s[0], time_s[0] + (m - 1) / rate);
    x = resampleCubic(time_s, raw, out.time_s);
    out.resampled = true;
  } else {
    out.time_s = time_s;
    x = raw;
  }
  const int m = static_cast<int>(out.time_s.size());
  const double h = (out.time_s[m - 1] - out.time_s[0]) / (m - 1);
  if (opt.cutoff_Hz > 0) lowPassZeroLag(x, 1.0 / h, opt.cutoff_Hz);
  // Renormalise the quaternions before differentiating.
  for (const Chan& c : chans)
    if (c.rotation)
      for (int k = 0; k < m; ++k) x.row(k).segment<4>(c.col).normalize();
  Eigen::MatrixXd d1, d2;
  differentiateUniform(x, h, d1, d2);

  out.coordinates.resize(m, topo.ncoord);
  out.speeds.resize(m, topo.ndof);
  out.accelerations.resize(m, topo.ndof);
  // Coordinates not covered by a channel (none in practice) keep their first value.
  for (int k = 0; k < m; ++k) out.coordinates.row(k) = coordinates.row(0);
  for (const Chan& c : chans) {
    const Link& L = topo.links[c.link];
    if (!c.rotation) {
      const int dof = L.dof_offset + (c.coord - L.coord_offset);
      out.coordinates.col(c.coord) = x.col(c.col);
      out.speeds.col(dof) = d1.col(c.col);
      out.accelerations.col(dof) = d2.col(c.col);
      continue;
    }
    for (int k = 0; k < m; ++k) {
      const Eigen::Vector4d v = x.row(k).segment<4>(c.col).transpose();
      const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
      const Eigen::Vector4d vd = d1.row(k).segment<4>(c.col).transpose();
      const Eigen::Vector4d vdd = d2.row(k).segment<4>(c.col).transpose();
      const Eigen::Quaterniond qd(vd[0], vd[1], vd[2], vd[3]), qdd(vdd[0], vdd[1], vdd[2], vdd[3]);
      const Eigen::Quaterniond wq = qd * q.conjugate(), aq = qdd * q.conjugate();
      out.coordinates.row(k).segment<3>(c.coord) =
          vectorFromRotation(q.toRotationMatrix()).transpose();
      out.speeds.row(k).segment<3>(L.dof_offset) = 2.0 * wq.vec().transpose();
      out.accelerations.row(k).segment<3>(L.dof_offset) = 2.0 * aq.vec().transpose();
    }
  }
  return out;
}

}  // namespace somato
