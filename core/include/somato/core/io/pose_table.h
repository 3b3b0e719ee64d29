// somato/core/io/pose_table.h -- pose and speed tables (.sto/.mot) mapped onto a model.
//
// Pose files name their columns by pose coordinate (Topology::coordinate_names:
// "<joint>.rx/.ry/.rz" rotation vector in the parent joint frame, "<joint>.px/.py/.pz",
// "<joint>.angle"); speed files by generalized speed (Topology::dof_names: "<joint>.wx" ...).
// Omitted coordinates take the model's default pose; omitted speeds are zero. With
// inDegrees=yes in the header, angles (and angular speeds) are converted to radians.
#pragma once

#include <somato/core/io/table.h>
#include <somato/core/model/topology.h>

namespace somato {

/// frames x ncoord matrix of pose coordinates (rad, m). Throws InputError naming the file
/// and every unknown column label.
Eigen::MatrixXd poseCoordinatesFromTable(const Table& table, const Model& model,
                                         const Topology& topology, const std::string& file);

/// frames x ndof matrix of generalized speeds (rad/s, m/s). Throws InputError naming the
/// file and every unknown column label.
Eigen::MatrixXd speedsFromTable(const Table& table, const Topology& topology,
                                const std::string& file);

/// A table with the given column labels, one row per frame (for writing results).
Table makeTable(const std::string& name, const std::vector<std::string>& labels,
                const Eigen::VectorXd& time_s, const Eigen::MatrixXd& data);

}  // namespace somato
