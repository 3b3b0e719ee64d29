#include <somato/core/model/custom_joint.h>

#include <somato/core/model/diagnostics.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

namespace somato {

namespace {

const char* const kAxisNames[6] = {"rotation 1",    "rotation 2",    "rotation 3",
                                   "translation 1", "translation 2", "translation 3"};

bool parallel(const Vec3& a, const Vec3& b) {
  return a.cross(b).norm() <= kCustomAxisParallelTolerance;
}

/// Makes the axes first..first+2 of `map` pairwise non-parallel by replacing the ones that
/// cannot move and are at zero; reports the rest.
void makeIndependent(CustomJointMap& map, int first,
                     std::vector<std::string>& problems) {
  bool replaceable[3];
  for (int k = 0; k < 3; ++k) {
    const int a = first + k;
    replaceable[k] = map.coordinate[a] < 0 && map.function[a].value(0.0) == 0.0;
  }
  auto independentOf = [&](int k, const bool* chosen) {
    for (int m = 0; m < 3; ++m)
      if (m != k && chosen[m] && parallel(map.axis[first + k], map.axis[first + m])) return false;
    return true;
  };
  bool all[3] = {true, true, true};
  if (independentOf(0, all) && independentOf(1, all) && independentOf(2, all)) return;
  // The axes that stay: every non-replaceable one; they must be independent among themselves.
  bool chosen[3];
  for (int k = 0; k < 3; ++k) chosen[k] = !replaceable[k];
  for (int k = 0; k < 3; ++k)
    for (int m = k + 1; m < 3; ++m)
      if (chosen[k] && chosen[m] && parallel(map.axis[first + k], map.axis[first + m]))
        problems.push_back(std::string(kAxisNames[first + k]) + " and " + kAxisNames[first + m] +
                           " are parallel and both move or have a non-zero value");
  for (int k = 0; k < 3; ++k) {
    if (chosen[k]) continue;
    if (independentOf(k, chosen)) {  // keep the model's axis where it already fits
      chosen[k] = true;
      continue;
    }
    std::vector<Vec3> others;
    for (int m = 0; m < 3; ++m)
      if (chosen[m]) others.push_back(map.axis[first + m]);
    Vec3 a;
    if (others.size() >= 2) {
      a = others[0].cross(others[1]).normalized();
    } else if (others.size() == 1) {
      const Vec3& v = others[0];
      Eigen::Index least = 0;
      v.cwiseAbs().minCoeff(&least);
      const Vec3 e = Vec3::Unit(least);
      a = (e - e.dot(v) * v).normalized();
    } else {
      a = Vec3::Unit(k);
    }
    map.axis[first + k] = a;
    chosen[k] = true;
  }
}

}  // namespace

CustomJointMap resolveCustomJoint(const Joint& j) {
  CustomJointMap map;
  std::vector<std::string> problems;
  map.ncoord = static_cast<int>(j.coordinates.size());
  if (map.ncoord > 6)
    problems.push_back("has " + std::to_string(map.ncoord) + " coordinates (at most 6)");
  for (size_t i = 0; i < j.coordinates.size(); ++i) {
    const JointCoordinate& c = j.coordinates[i];
    if (c.name.empty()) problems.push_back("coordinate " + std::to_string(i + 1) + " has no name");
    for (size_t k = 0; k < i; ++k)
      if (!c.name.empty() && j.coordinates[k].name == c.name)
        problems.push_back("coordinate '" + c.name + "' is listed twice");
    if (std::isnan(c.min) || std::isnan(c.max) || c.min > c.max)
      problems.push_back("coordinate '" + c.name + "': range min must be <= max");
    else if (!(c.default_value >= c.min && c.default_value <= c.max))
      problems.push_back("coordinate '" + c.name + "': default value is outside its range");
  }
  std::vector<char> moves(j.coordinates.size(), 0);
  for (int a = 0; a < 6; ++a) {
    const TransformAxis& t = a < 3 ? j.rotations[a] : j.translations[a - 3];
    map.function[a] = t.function;
    const double n = t.axis.norm();
    if (!t.axis.allFinite() || !(n > 0)) {
      problems.push_back(std::string(kAxisNames[a]) + ": the axis is zero or not finite");
      map.axis[a] = Vec3::Unit(a % 3);
    } else {
      map.axis[a] = t.axis / n;
    }
    if (t.coordinate.empty()) continue;
    for (size_t i = 0; i < j.coordinates.size(); ++i)
      if (j.coordinates[i].name == t.coordinate) map.coordinate[a] = static_cast<int>(i);
    if (map.coordinate[a] < 0)
      problems.push_back(std::string(kAxisNames[a]) + ": unknown coordinate '" + t.coordinate +
                         "' (not a coordinate of this joint)");
    else if (!t.function.isConstant())
      moves[map.coordinate[a]] = 1;
  }
  for (size_t i = 0; i < j.coordinates.size(); ++i)
    if (!moves[i] && !j.coordinates[i].name.empty())
      problems.push_back("coordinate '" + j.coordinates[i].name +
                         "' moves no transform axis (no axis uses it with a non-constant "
                         "function)");
  if (problems.empty()) {
    makeIndependent(map, 0, problems);
    makeIndependent(map, 3, problems);
  }
  if (!problems.empty()) {
    std::vector<Diagnostic> d;
    for (const std::string& p : problems)
      d.push_back(Diagnostic{j.where.file, j.where.line, "joint", j.name, "custom joint: " + p});
    throw InputError(std::move(d));
  }
  return map;
}

namespace {
double axisValue(const CustomJointMap& map, int a, const double* q) {
  return map.function[a].value(map.coordinate[a] < 0 ? 0.0 : q[map.coordinate[a]]);
}
}  // namespace

void customJointTransform(const CustomJointMap& map, const double* q, Mat3& R_FM, Vec3& p_FM) {
  R_FM = Eigen::AngleAxisd(axisValue(map, 0, q), map.axis[0]).toRotationMatrix() *
         Eigen::AngleAxisd(axisValue(map, 1, q), map.axis[1]).toRotationMatrix() *
         Eigen::AngleAxisd(axisValue(map, 2, q), map.axis[2]).toRotationMatrix();
  p_FM = axisValue(map, 3, q) * map.axis[3] + axisValue(map, 4, q) * map.axis[4] +
         axisValue(map, 5, q) * map.axis[5];
}

void customJointTwists(const CustomJointMap& map, const double* q, Vec3* w_F, Vec3* v_F) {
  const Mat3 R1 = Eigen::AngleAxisd(axisValue(map, 0, q), map.axis[0]).toRotationMatrix();
  const Mat3 R12 = R1 * Eigen::AngleAxisd(axisValue(map, 1, q), map.axis[1]).toRotationMatrix();
  const Vec3 W[3] = {map.axis[0], R1 * map.axis[1], R12 * map.axis[2]};
  for (int i = 0; i < map.ncoord; ++i) {
    w_F[i].setZero();
    v_F[i].setZero();
  }
  for (int a = 0; a < 6; ++a) {
    const int i = map.coordinate[a];
    if (i < 0) continue;
    const double df = map.function[a].derivative(q[i], 1);
    if (a < 3)
      w_F[i] += df * W[a];
    else
      v_F[i] += df * map.axis[a];
  }
}

}  // namespace somato
