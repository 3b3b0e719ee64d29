// somato/core/io/table.h -- time series tables: OpenSim .sto/.mot files and CSV.
//
// .sto/.mot layout (OpenSim): header lines ("name", "key=value" such as version=1,
// nRows=, nColumns=, inDegrees=yes|no), a line "endheader", one line of tab- or
// space-separated column labels whose first is "time", then one row per frame.
// The reader accepts both OpenSim header styles (with or without the leading name line,
// key=value lines in any order) and tabs or spaces between fields.
// Relaxations for files OpenSim itself writes or reads (each leaves a warning in
// Table::warnings): (1) the last two rows share a time stamp (OpenSim analyses often append
// the final state twice) -- the last row is dropped; (2) a repeated column label (SIMM-era
// .mot files repeat ground_force_* once per foot) -- the k-th repeat is renamed "<k>_<label>"
// (OpenSim's GRF convention: 1_ground_force_vx for the second plate), or "<k>_<label>_<n>"
// if that name is taken; (3) no inDegrees key but a SIMM motion header ("# SIMM Motion File
// Header", or "datacolumns"/"datarows"/"range"/"otherdata" lines): SIMM motion files store
// angles in degrees, so in_degrees is set to true.
#pragma once

#include <somato/core/model/diagnostics.h>

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

namespace somato {

/// A table of frames: time (s) and named columns.
struct Table {
  std::string name;                                         ///< first header line (OpenSim "name")
  std::vector<std::pair<std::string, std::string>> header;  ///< key=value header entries
  bool in_degrees = false;           ///< header inDegrees=yes, or a SIMM header without it
  std::vector<Diagnostic> warnings;  ///< relaxations applied while reading (see above)
  std::vector<std::string> labels;   ///< column labels, excluding "time"
  Eigen::VectorXd time_s;            ///< nframes
  Eigen::MatrixXd data;              ///< nframes x labels.size()

  int rows() const { return static_cast<int>(time_s.size()); }
  int findColumn(const std::string& label) const;  ///< -1 if absent
};

/// Reads a .sto/.mot file. Throws InputError naming file:line for: missing file, missing
/// "endheader" or labels, a row with the wrong number of fields, text that is not a number,
/// NaN or infinite values, time not strictly increasing (except a repeated last time, see
/// above).
Table readSto(const std::string& path);
Table parseSto(const std::string& text, const std::string& file_label = "<string>");

/// Writes an OpenSim-compatible .sto (version=1, nRows, nColumns, inDegrees). Numbers are
/// written with `digits` significant digits (17 = lossless double).
std::string formatSto(const Table& table, int digits = 17);
void writeSto(const Table& table, const std::string& path, int digits = 17);

/// Writes a CSV: the header row, then rows (first column text, the rest numbers).
void writeCsv(const std::string& path, const std::vector<std::string>& header,
              const std::vector<std::string>& row_names, const Eigen::MatrixXd& values,
              int digits = 17);

/// Parses a number the way every somato reader does (C locale, whole string, finite or not).
/// Returns false if `text` is not entirely a number.
bool parseDouble(const std::string& text, double& value);
/// Parses "x,y,z": three finite numbers (parseDouble; blanks around each allowed). Returns
/// false (and leaves `value` unspecified) otherwise.
bool parseVec3(const std::string& text, Eigen::Vector3d& value);

}  // namespace somato
