// somato/core/io/pose_table.h -- pose and speed tables (.sto/.mot) mapped onto a model.
//
// Pose files name their columns by pose coordinate (Topology::coordinate_names:
// "<joint>.rx/.ry/.rz" rotation vector in the parent joint frame, "<joint>.px/.py/.pz",
// "<joint>.angle"); speed files by generalized speed (Topology::dof_names: "<joint>.wx" ...).
// Custom joints' coordinates (OpenSim's, core/io/osim_import.h) are at once pose coordinates
// and generalized speeds, named as in the model ("knee_angle_r"), so OpenSim's .mot/.sto
// coordinate files map column for column. Omitted coordinates take the model's default pose;
// omitted speeds are zero. With inDegrees=yes in the header (or a SIMM motion header, which
// stores degrees: table.h), angles and angular speeds -- rotation-vector components, pin
// angles and the rotational coordinates of custom joints -- are converted to radians;
// translational and coupled coordinates are taken as they are (as OpenSim does).
#pragma once

#include <somato/core/io/table.h>
#include <somato/core/model/topology.h>

namespace somato {

/// How columns map onto a model.
struct PoseTableOptions {
  /// A column that names no coordinate (speed): false = InputError (the default); true = the
  /// column is skipped and its label appended to the `skipped` list of the call. OpenSim's
  /// coordinate files carry marker positions and forces next to the coordinates.
  bool skip_unknown_columns = false;
};

/// frames x ncoord matrix of pose coordinates (rad, m). Throws InputError naming the file
/// and every unknown column label.
Eigen::MatrixXd poseCoordinatesFromTable(const Table& table, const Model& model,
                                         const Topology& topology, const std::string& file);

/// The same with options; the labels of skipped columns are appended to `skipped` (may be
/// null).
Eigen::MatrixXd poseCoordinatesFromTable(const Table& table, const Model& model,
                                         const Topology& topology, const std::string& file,
                                         const PoseTableOptions& options,
                                         std::vector<std::string>* skipped = nullptr);

/// frames x ndof matrix of generalized speeds (rad/s, m/s). Throws InputError naming the
/// file and every unknown column label. Without the model, a custom joint's speed columns
/// are not converted from degrees (use the overload with the model).
Eigen::MatrixXd speedsFromTable(const Table& table, const Topology& topology,
                                const std::string& file);

/// The same knowing the model (custom joints' rotational speeds convert from degrees), with
/// options; the labels of skipped columns are appended to `skipped` (may be null).
Eigen::MatrixXd speedsFromTable(const Table& table, const Model& model, const Topology& topology,
                                const std::string& file, const PoseTableOptions& options = {},
                                std::vector<std::string>* skipped = nullptr);

/// A table with the given column labels, one row per frame (for writing results).
Table makeTable(const std::string& name, const std::vector<std::string>& labels,
                const Eigen::VectorXd& time_s, const Eigen::MatrixXd& data);

}  // namespace somato
