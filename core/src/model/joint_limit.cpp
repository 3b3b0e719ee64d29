// Anatomical joint limits in joint angles (somato/core/model/joint_limit.h, docs/model-format.md).
#include <somato/core/io/text.h>
#include <somato/core/model/joint_limit.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace somato {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void axesOrThrow(const std::string& sequence, int axes[3]) {
  std::string why;
  if (!parseAngleSequence(sequence, axes, &why)) throw std::invalid_argument(why);
}

std::string degrees(double rad) { return text::significantNumber(rad * 180.0 / M_PI, 6); }

/// Range of a coupled angle at `by_value` (piecewise linear, constant outside the knots).
void couplingRange(const JointAngleCoupling& c, double by_value, double* lo, double* hi) {
  const size_t n = c.by_rad.size();
  if (n == 0) {
    *lo = -kInf;
    *hi = kInf;
    return;
  }
  if (by_value <= c.by_rad.front()) {
    *lo = c.min_rad.front();
    *hi = c.max_rad.front();
    return;
  }
  if (by_value >= c.by_rad.back()) {
    *lo = c.min_rad.back();
    *hi = c.max_rad.back();
    return;
  }
  size_t k = 1;
  while (k < n - 1 && c.by_rad[k] < by_value) ++k;
  const double t = (by_value - c.by_rad[k - 1]) / (c.by_rad[k] - c.by_rad[k - 1]);
  *lo = c.min_rad[k - 1] + t * (c.min_rad[k] - c.min_rad[k - 1]);
  *hi = c.max_rad[k - 1] + t * (c.max_rad[k] - c.max_rad[k - 1]);
}

}  // namespace

bool parseAngleSequence(const std::string& sequence, int axes[3], std::string* why) {
  if (sequence.size() != 3) {
    if (why) *why = "sequence '" + sequence + "' is not three axes (e.g. ZXY, YXY)";
    return false;
  }
  for (int k = 0; k < 3; ++k) {
    const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(sequence[k])));
    if (c < 'X' || c > 'Z') {
      if (why) *why = "sequence '" + sequence + "': '" + sequence[k] + "' is not X, Y or Z";
      return false;
    }
    axes[k] = c - 'X';
  }
  if (axes[0] == axes[1] || axes[1] == axes[2]) {
    if (why) *why = "sequence '" + sequence + "': consecutive axes must differ";
    return false;
  }
  return true;
}

Mat3 rotationFromAngles(const std::string& sequence, const JointAngles& q) {
  int a[3];
  axesOrThrow(sequence, a);
  Mat3 R = Mat3::Identity();
  for (int k = 0; k < 3; ++k) R = R * Eigen::AngleAxisd(q[k], Vec3::Unit(a[k])).toRotationMatrix();
  return R;
}

JointAngles anglesFromRotation(const std::string& sequence, const Mat3& R) {
  int a[3];
  axesOrThrow(sequence, a);
  const int i = a[0], j = a[1];
  const int k = 3 - i - j;                           // the axis not in {i, j}
  const double e = (j == (i + 1) % 3) ? 1.0 : -1.0;  // parity of (i, j, k)
  JointAngles q;
  if (a[2] != i) {  // Cardan: R = Ri(q1) Rj(q2) Rk(q3)
    q[1] = std::asin(std::max(-1.0, std::min(1.0, e * R(i, k))));
    if (std::hypot(R(i, i), R(i, j)) < 1e-12) {  // gimbal lock: q3 = 0
      q[2] = 0;
      q[0] = std::atan2(e * R(k, j), R(j, j));
    } else {
      q[0] = std::atan2(-e * R(j, k), R(k, k));
      q[2] = std::atan2(-e * R(i, j), R(i, i));
    }
  } else {  // Euler: R = Ri(q1) Rj(q2) Ri(q3)
    q[1] = std::acos(std::max(-1.0, std::min(1.0, R(i, i))));
    if (std::hypot(R(i, j), R(i, k)) < 1e-12) {  // q2 = 0 or pi: q3 = 0
      q[2] = 0;
      q[0] = std::atan2(e * R(k, j), R(j, j));
    } else {
      q[0] = std::atan2(R(j, i), -e * R(k, i));
      q[2] = std::atan2(R(i, j), e * R(i, k));
    }
  }
  return q;
}

JointAngles jointAngles(const JointLimit& limit, const Mat3& R_FM) {
  return anglesFromRotation(limit.sequence, R_FM);
}

void jointAngleRanges(const JointLimit& limit, const JointAngles& q, JointAngles* lo,
                      JointAngles* hi, bool limited[3]) {
  lo->setConstant(-kInf);
  hi->setConstant(kInf);
  bool any[3] = {false, false, false};
  for (const JointAngleRange& r : limit.ranges) {
    if (r.angle < 0 || r.angle > 2) continue;
    (*lo)[r.angle] = std::max((*lo)[r.angle], r.min_rad);
    (*hi)[r.angle] = std::min((*hi)[r.angle], r.max_rad);
    any[r.angle] = any[r.angle] || std::isfinite(r.min_rad) || std::isfinite(r.max_rad);
  }
  for (const JointAngleCoupling& c : limit.couplings) {
    if (c.angle < 0 || c.angle > 2 || c.by < 0 || c.by > 2) continue;
    double l, h;
    couplingRange(c, q[c.by], &l, &h);
    (*lo)[c.angle] = std::max((*lo)[c.angle], l);
    (*hi)[c.angle] = std::min((*hi)[c.angle], h);
    any[c.angle] = true;
  }
  for (int k = 0; k < 3; ++k) {
    if ((*lo)[k] > (*hi)[k]) (*lo)[k] = (*hi)[k] = 0.5 * ((*lo)[k] + (*hi)[k]);
    if (limited) limited[k] = any[k];
  }
}

Vec3 jointLimitExcess(const JointLimit& limit, const JointAngles& q) {
  JointAngles lo, hi;
  jointAngleRanges(limit, q, &lo, &hi);
  Vec3 e;
  for (int k = 0; k < 3; ++k)
    e[k] = q[k] < lo[k] ? lo[k] - q[k] : q[k] > hi[k] ? q[k] - hi[k] : 0.0;
  return e;
}

JointAngles clampJointAngles(const JointLimit& limit, const JointAngles& q) {
  bool driver[3] = {false, false, false};
  for (const JointAngleCoupling& c : limit.couplings)
    if (c.by >= 0 && c.by <= 2) driver[c.by] = true;
  JointAngles out = q, lo, hi;
  // Pass 1: the angles others depend on; pass 2: the rest, at the clamped drivers.
  for (int pass = 0; pass < 2; ++pass) {
    jointAngleRanges(limit, out, &lo, &hi);
    for (int k = 0; k < 3; ++k)
      if (driver[k] == (pass == 0)) out[k] = std::min(std::max(out[k], lo[k]), hi[k]);
  }
  return out;
}

std::string jointAngleName(const JointLimit& limit, int k) {
  for (const JointAngleRange& r : limit.ranges)
    if (r.angle == k && !r.name.empty()) return r.name;
  return "q" + std::to_string(k + 1);
}

std::vector<std::string> checkJointLimit(const JointLimit& limit, const Model& model) {
  std::vector<std::string> out;
  if (limit.joint.empty()) {
    out.push_back("has no joint");
  } else {
    const int j = model.findJoint(limit.joint);
    if (j < 0)
      out.push_back("joint '" + limit.joint + "' is not in the model");
    else if (model.joints[j].type != JointType::Ball)
      out.push_back("joint '" + limit.joint + "' is a " + toString(model.joints[j].type) +
                    " joint; joint limits are for ball joints");
  }
  int axes[3];
  std::string why;
  if (!parseAngleSequence(limit.sequence, axes, &why)) out.push_back(why);
  bool seen[3] = {false, false, false};
  for (const JointAngleRange& r : limit.ranges) {
    const std::string what = "angle " + std::to_string(r.angle + 1);
    if (r.angle < 0 || r.angle > 2) {
      out.push_back("angle " + std::to_string(r.angle + 1) + " is not 1, 2 or 3");
      continue;
    }
    if (seen[r.angle]) out.push_back(what + " has more than one range");
    seen[r.angle] = true;
    if (std::isnan(r.min_rad) || std::isnan(r.max_rad) || r.min_rad == kInf || r.max_rad == -kInf)
      out.push_back(what + ": min and max must be numbers (min < +inf, max > -inf)");
    else if (r.min_rad > r.max_rad)
      out.push_back(what + ": min " + degrees(r.min_rad) + " deg is above max " +
                    degrees(r.max_rad) + " deg");
  }
  for (const JointAngleCoupling& c : limit.couplings) {
    const std::string what = "coupled range of angle " + std::to_string(c.angle + 1);
    if (c.angle < 0 || c.angle > 2 || c.by < 0 || c.by > 2) {
      out.push_back(what + ": angles are 1, 2 or 3 (angle " + std::to_string(c.angle + 1) +
                    ", by " + std::to_string(c.by + 1) + ")");
      continue;
    }
    if (c.angle == c.by) out.push_back(what + " depends on itself");
    if (c.by_rad.empty()) out.push_back(what + " has no points");
    if (c.by_rad.size() != c.min_rad.size() || c.by_rad.size() != c.max_rad.size()) {
      out.push_back(what + ": knots, minima and maxima differ in number");
      continue;
    }
    for (size_t k = 0; k < c.by_rad.size(); ++k) {
      const std::string p = what + ", point " + std::to_string(k + 1) + ": ";
      if (!std::isfinite(c.by_rad[k]) || !std::isfinite(c.min_rad[k]) ||
          !std::isfinite(c.max_rad[k]))
        out.push_back(p + "not finite");
      else if (c.min_rad[k] > c.max_rad[k])
        out.push_back(p + "min " + degrees(c.min_rad[k]) + " deg is above max " +
                      degrees(c.max_rad[k]) + " deg");
      if (k > 0 && !(c.by_rad[k] > c.by_rad[k - 1]))
        out.push_back(p + "'by' " + degrees(c.by_rad[k]) + " deg is not above the previous " +
                      degrees(c.by_rad[k - 1]) + " deg (knots must increase)");
    }
  }
  return out;
}

JointLimit mirrorJointLimit(const JointLimit& limit, const std::string& mirrored_joint) {
  JointLimit m = limit;
  m.joint = mirrored_joint;
  int axes[3];
  axesOrThrow(limit.sequence, axes);
  auto sign = [&](int k) { return axes[k] == 2 ? 1.0 : -1.0; };
  for (JointAngleRange& r : m.ranges) {
    if (sign(r.angle) < 0) {
      const double lo = r.min_rad;
      r.min_rad = -r.max_rad;
      r.max_rad = -lo;
    }
  }
  for (JointAngleCoupling& c : m.couplings) {
    const double sa = sign(c.angle), sb = sign(c.by);
    const size_t n = c.by_rad.size();
    for (size_t k = 0; k < n; ++k) {
      const size_t src = sb > 0 ? k : n - 1 - k;
      const JointAngleCoupling& o = limit.couplings[&c - m.couplings.data()];
      c.by_rad[k] = sb * o.by_rad[src];
      c.min_rad[k] = sa > 0 ? o.min_rad[src] : -o.max_rad[src];
      c.max_rad[k] = sa > 0 ? o.max_rad[src] : -o.min_rad[src];
    }
  }
  return m;
}

}  // namespace somato
