#include <somato/core/io/pose_table.h>

#include <cmath>
#include <unordered_map>
#include <unordered_set>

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

// The rotational coordinates of custom joints (their names are also their speeds' names).
std::unordered_set<std::string> rotationalCoordinates(const Model* model) {
  std::unordered_set<std::string> names;
  if (!model) return names;
  for (const Joint& j : model->joints)
    if (j.type == JointType::Custom)
      for (const JointCoordinate& c : j.coordinates)
        if (c.rotational) names.insert(c.name);
  return names;
}

Eigen::MatrixXd mapColumns(const Table& table, const std::vector<std::string>& names,
                           const Model* model, const Eigen::VectorXd& fill, const std::string& file,
                           const char* what, const PoseTableOptions& options,
                           std::vector<std::string>* skipped) {
  std::unordered_map<std::string, int> index;
  for (size_t k = 0; k < names.size(); ++k) index.emplace(names[k], static_cast<int>(k));
  const std::unordered_set<std::string> rotational = rotationalCoordinates(model);
  std::vector<Diagnostic> problems;
  std::vector<int> target(table.labels.size(), -1);
  for (size_t c = 0; c < table.labels.size(); ++c) {
    const auto it = index.find(table.labels[c]);
    if (it != index.end()) {
      target[c] = it->second;
    } else if (options.skip_unknown_columns) {
      if (skipped) skipped->push_back(table.labels[c]);
    } else {
      problems.push_back(
          {file, 0, "column", table.labels[c],
           std::string("unknown ") + what + " '" + table.labels[c] + "' (not in the model)"});
    }
  }
  if (!problems.empty()) throw InputError(std::move(problems));
  const double scale = table.in_degrees ? M_PI / 180.0 : 1.0;
  Eigen::MatrixXd out = fill.transpose().replicate(table.rows(), 1);
  for (size_t c = 0; c < table.labels.size(); ++c) {
    if (target[c] < 0) continue;
    const bool angular = isAngular(table.labels[c]) || rotational.count(table.labels[c]) > 0;
    out.col(target[c]) = (angular ? scale : 1.0) * table.data.col(c);
  }
  return out;
}

}  // namespace

Eigen::MatrixXd poseCoordinatesFromTable(const Table& table, const Model& model,
                                         const Topology& topology, const std::string& file) {
  return poseCoordinatesFromTable(table, model, topology, file, PoseTableOptions{});
}

Eigen::MatrixXd poseCoordinatesFromTable(const Table& table, const Model& model,
                                         const Topology& topology, const std::string& file,
                                         const PoseTableOptions& options,
                                         std::vector<std::string>* skipped) {
  return mapColumns(table, topology.coordinate_names, &model, defaultCoordinates(model, topology),
                    file, "pose coordinate", options, skipped);
}

Eigen::MatrixXd speedsFromTable(const Table& table, const Topology& topology,
                                const std::string& file) {
  return mapColumns(table, topology.dof_names, nullptr, Eigen::VectorXd::Zero(topology.ndof), file,
                    "generalized speed", PoseTableOptions{}, nullptr);
}

Eigen::MatrixXd speedsFromTable(const Table& table, const Model& model, const Topology& topology,
                                const std::string& file, const PoseTableOptions& options,
                                std::vector<std::string>* skipped) {
  return mapColumns(table, topology.dof_names, &model, Eigen::VectorXd::Zero(topology.ndof), file,
                    "generalized speed", options, skipped);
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
