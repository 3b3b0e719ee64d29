// somato/core/motion/trc.h -- OpenSim .trc marker files: reader and writer.
//
// Layout (tab-separated): line 1 "PathFileType 4 (X/Y/Z) <name>", line 2 the header keys
// (DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame
// OrigNumFrames), line 3 their values, line 4 "Frame# Time <marker> <tab> <tab> ...", line 5
// "X1 Y1 Z1 X2 ...", then (after an optional blank line) one row per frame: frame number,
// time (s), x y z per marker in `units`. A missing marker is written as empty fields (or
// NaN) and read as NaN.
#pragma once

#include <somato/core/model/diagnostics.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace somato {

/// A marker trajectory file.
struct TrcFile {
  std::string name;  ///< line 1's file name field (informational)
  double data_rate_Hz = 0;
  double camera_rate_Hz = 0;
  double orig_data_rate_Hz = 0;
  int orig_data_start_frame = 1;
  int orig_num_frames = 0;
  std::string units = "mm";               ///< "mm", "m", ...
  double unit_to_m = 1e-3;                ///< metres per unit
  std::vector<std::string> marker_names;  ///< nmarkers
  Eigen::VectorXi frame_numbers;          ///< nframes (the Frame# column)
  Eigen::VectorXd time_s;                 ///< nframes
  /// nframes x 3*nmarkers: x, y, z of each marker in `units`; NaN where missing.
  Eigen::MatrixXd positions;
  std::vector<Diagnostic> warnings;  ///< problems that did not stop reading

  int frames() const { return static_cast<int>(time_s.size()); }
  int markerCount() const { return static_cast<int>(marker_names.size()); }
  /// Index of `marker`, -1 if absent.
  int findMarker(const std::string& marker) const;
  /// Marker `m` at `frame` in metres (NaN if missing).
  Eigen::Vector3d positionM(int frame, int m) const {
    return positions.block<1, 3>(frame, 3 * m).transpose() * unit_to_m;
  }
};

/// Reads a .trc file. Throws InputError naming file:line and what is wrong for: missing
/// file, missing header lines, unknown units, marker labels that disagree with NumMarkers,
/// a row with too many fields or text that is not a number, non-finite or non-increasing
/// time, duplicate marker names, no data rows. A row shorter than the labels (trailing
/// markers missing) is read with NaN and reported in `warnings`.
TrcFile readTrc(const std::string& path);
TrcFile parseTrc(const std::string& text, const std::string& file_label = "<string>");

/// Writes a .trc (OpenSim layout, tabs; NaN markers as empty fields). NumFrames and
/// NumMarkers are taken from the data; numbers with `digits` significant digits. Throws
/// std::invalid_argument if the sizes of names, times and positions disagree, and
/// std::runtime_error if the file cannot be written.
std::string formatTrc(const TrcFile& trc, int digits = 17);
void writeTrc(const TrcFile& trc, const std::string& path, int digits = 17);

}  // namespace somato
