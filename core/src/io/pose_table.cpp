#include <somato/core/io/pose_table.h>

#include <cmath>

namespace somato {

namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool isAngular(const std::string& name) {
  for (const char* s : {".rx", ".ry", ".rz", ".angle", ".wx", ".wy", ".wz"})
    if (endsWith(name, s)) return true;
  return false;
}

Eigen::MatrixXd mapColumns(const Table& table, const std::vector<std::string>& names,
                           const Eigen::VectorXd& fill, const std::string& file, const char* what) {
  std::vector<Diagnostic> problems;
  std::vector<int> target(table.labels.size(), -1);
  for (size_t c = 0; c < table.labels.size(); ++c) {
    for (size_t k = 0; k < names.size(); ++k)
      if (names[k] == table.labels[c]) target[c] = static_cast<int>(k);
    if (target[c] < 0)
      problems.push_back(
          {file, 0, "column", table.labels[c],
           std::string("unknown ") + what + " '" + table.labels[c] + "' (not in the model)"});
  }
  if (!problems.empty()) throw InputError(std::move(problems));
  const double scale = table.in_degrees ? M_PI / 180.0 : 1.0;
  Eigen::MatrixXd out = fill.transpose().replicate(table.rows(), 1);
  for (size_t c = 0; c < table.labels.size(); ++c) {
    const double s = isAngular(table.labels[c]) ? scale : 1.0;
    out.col(target[c]) = s * table.data.col(c);
  }
  return out;
}

}  // namespace

Eigen::MatrixXd poseCoordinatesFromTable(const Table& table, const Model& model,
                                         const Topology& topology, const std::string& file) {
  return mapColumns(table, topology.coordinate_names, defaultCoordinates(model, topology), file,
                    "pose coordinate");
}

Eigen::MatrixXd speedsFromTable(const Table& table, const Topology& topology,
                                const std::string& file) {
  return mapColumns(table, topology.dof_names, Eigen::VectorXd::Zero(topology.ndof), file,
                    "generalized speed");
}

Table makeTable(const std::string& name, const std::vector<std::string>& labels,
                const Eigen::VectorXd& time_s, const Eigen::MatrixXd& data) {
  Table t;
  t.name = name;
  t.labels = labels;
  t.time_s = time_s;
  t.data = data;
  return t;
}

}  // namespace somato
