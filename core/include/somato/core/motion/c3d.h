// somato/core/motion/c3d.h -- C3D motion capture files (c3d.org): reader and writer, written by
// us.
//
// A C3D file is a sequence of 512-byte blocks: a header block, a parameter section
// (groups and typed, multi-dimensional parameters) and a data section (per 3-D frame:
// npoints x (x, y, z, residual word), then the analog samples of that frame). Numbers are
// stored in one of three processor formats (byte 4 of the parameter section): Intel
// (little-endian, IEEE floats), DEC (little-endian integers, VAX F floats) or MIPS/SGI
// (big-endian, IEEE floats); data are integers scaled by POINT:SCALE (scale > 0) or floats
// (scale < 0). See docs/motion-capture.md for the conventions and the files rejected.
//
// Example:
//   somato::C3dFile c3d = somato::readC3d("walk.c3d");
//   Eigen::Vector3d p_LM = c3d.pointM(frame, c3d.findPoint("RHEE"));  // metres, lab frame
#pragma once

#include <somato/core/model/diagnostics.h>

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace somato {

/// Number format of a C3D file (parameter section byte 4: 84, 85, 86).
enum class C3dProcessor { Intel, Dec, Mips };

/// One parameter of the parameter section, e.g. POINT:LABELS.
struct C3dParameter {
  std::string group;  ///< group name, upper case as stored, e.g. "POINT"
  std::string name;   ///< parameter name, e.g. "LABELS"
  std::string description;
  int type = 0;           ///< -1 char, 1 byte (signed), 2 int16, 4 float
  bool locked = false;    ///< negative name length in the file
  std::vector<int> dims;  ///< dimensions, first fastest; empty = scalar
  /// Numeric values (types 1, 2, 4), first dimension fastest; empty for char parameters.
  std::vector<double> numbers;
  /// Char parameters: dims[0] characters per string, one string per remaining element
  /// (trailing blanks removed). A 1-D char parameter is one string.
  std::vector<std::string> strings;
};

/// One event (header event table or EVENT group).
struct C3dEvent {
  std::string label;
  std::string context;  ///< EVENT:CONTEXTS entry ("Left", "Right", ...), empty from the header
  double time_s = 0;    ///< time from the start of the trial
  bool display = true;
};

/// A force platform (FORCE_PLATFORM group) and its loads per analog sample.
///
/// Notation: L = lab frame (the C3D point frame), P = plate frame (axes from the corners:
/// x = c1->c0, z = x cross (c3->c0), y = z cross x; for most plates z points down),
/// C = geometric centre of the plate surface (mean of the corners). The loads are those the
/// plate measures (the force on the plate, plate sign convention), all expressed in L:
/// force_N, moment_Nm about C, centre of pressure cop_m (point of L, on the plate surface)
/// and the free moment free_moment_Nm (moment about the CoP, along the plate normal), so
/// that moment = (cop - C) x force + free_moment.
struct C3dForcePlate {
  int type = 0;  ///< 1..4 (FORCE_PLATFORM:TYPE)
  /// p_LCorner per column (m)
  Eigen::Matrix<double, 3, 4> corners_m = Eigen::Matrix<double, 3, 4>::Zero();
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();  ///< p_LC, mean of the corners (m)
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();  ///< ORIGIN in P (m), normalised z <= 0
  Eigen::Matrix3d R_LP = Eigen::Matrix3d::Identity();  ///< plate axes in L (columns x, y, z)
  std::vector<int> channels;  ///< 0-based analog channels (6, or 8 for type 3)
  Eigen::Matrix<double, 6, 6> cal_matrix =
      Eigen::Matrix<double, 6, 6>::Identity();  ///< type 4 only (identity otherwise)
  Eigen::Matrix3Xd force_N;                     ///< 3 x analog samples
  Eigen::Matrix3Xd moment_Nm;                   ///< 3 x analog samples, about C
  Eigen::Matrix3Xd cop_m;                       ///< 3 x analog samples (NaN where |Fz| is ~0)
  Eigen::Matrix3Xd free_moment_Nm;              ///< 3 x analog samples
};

/// A whole C3D file.
struct C3dFile {
  std::string path;
  C3dProcessor processor = C3dProcessor::Intel;
  bool float_storage = false;             ///< true if the data section holds floats
  double point_scale = 1;                 ///< POINT:SCALE (header scale if the parameter is absent)
  int first_frame = 1;                    ///< header word 4 (1-based frame number)
  int frames = 0;                         ///< 3-D frames (POINT:FRAMES trusted over the header)
  double point_rate_Hz = 0;               ///< POINT:RATE (header rate if absent)
  std::string point_units;                ///< POINT:UNITS, e.g. "mm"
  double point_to_m = 1e-3;               ///< metres per point unit
  std::vector<std::string> point_labels;  ///< npoints (POINT:LABELS, LABELS2, ...)
  /// frames x 3*npoints: x, y, z of each point in point_units, lab frame; NaN where the
  /// point is invalid (negative residual word) in that frame.
  Eigen::MatrixXd points;
  /// frames x npoints residuals in point_units (NaN where invalid).
  Eigen::MatrixXd residuals;

  int analog_per_frame = 0;   ///< analog samples per channel per 3-D frame
  double analog_rate_Hz = 0;  ///< ANALOG:RATE (point rate x analog_per_frame if absent)
  std::vector<std::string> analog_labels;  ///< nchannels
  std::vector<std::string> analog_units;   ///< nchannels ("" if ANALOG:UNITS is absent)
  /// (frames*analog_per_frame) x nchannels, scaled: (raw - OFFSET) * SCALE * GEN_SCALE.
  Eigen::MatrixXd analog;

  std::vector<C3dParameter> parameters;
  std::vector<C3dEvent> events;
  std::vector<C3dForcePlate> force_plates;  ///< FORCE_PLATFORM:USED plates of types 1..4
  /// Problems that did not stop reading (e.g. header and POINT:FRAMES disagree).
  std::vector<Diagnostic> warnings;

  int pointCount() const { return static_cast<int>(point_labels.size()); }
  int analogCount() const { return static_cast<int>(analog_labels.size()); }
  /// Index of the point labelled `label` (trailing blanks ignored), -1 if absent.
  int findPoint(const std::string& label) const;
  /// The parameter GROUP:NAME (case-insensitive), nullptr if absent.
  const C3dParameter* findParameter(const std::string& group, const std::string& name) const;
  /// Point `point` at 0-based `frame`, in metres (NaN if invalid). No bounds check beyond
  /// Eigen's.
  Eigen::Vector3d pointM(int frame, int point) const {
    return points.block<1, 3>(frame, 3 * point).transpose() * point_to_m;
  }
};

/// Reads a C3D file. Every read is bounds-checked. Throws InputError naming the file and
/// what is wrong (byte offset, parameter, frame) for: missing/unreadable file, a file
/// shorter than its header, wrong key byte (not 0x50), unknown processor type, parameter
/// records or data running past the end, unknown parameter types, inconsistent sizes
/// (points, analog channels, frames), force platform parameters that do not fit.
C3dFile readC3d(const std::string& path);
/// The same from bytes in memory; `file_label` names the input in messages.
C3dFile parseC3d(const std::vector<std::uint8_t>& bytes, const std::string& file_label);

/// Writes a C3D file in Intel format with float storage (POINT:SCALE < 0): the header block,
/// a parameter section with the groups POINT (USED, SCALE, RATE, DATA_START, FRAMES, UNITS,
/// LABELS/LABELS2..., DESCRIPTIONS, X_SCREEN, Y_SCREEN), ANALOG (USED, RATE, GEN_SCALE and,
/// with channels, LABELS, DESCRIPTIONS, UNITS, SCALE = 1, OFFSET = 0, FORMAT) and TRIAL
/// (ACTUAL_START_FIELD, ACTUAL_END_FIELD, CAMERA_RATE), then the frames. Uses of `c3d`:
/// point_labels, point_units (empty: "mm"), point_rate_Hz, first_frame, points (NaN x, y or z:
/// the point is written invalid, residual word -1), residuals (optional, point units; absent
/// or NaN: 0), analog_per_frame, analog_rate_Hz, analog_labels, analog_units, analog (values
/// as stored, since the scale is 1 and the offset 0). Frames: points.rows(), or
/// analog.rows() / analog_per_frame without points. Every other field is ignored. Throws
/// std::invalid_argument for inconsistent sizes, a non-positive rate, more than 65535 frames,
/// points or analog words per frame, a label longer than 255 characters, and
/// std::runtime_error if the file cannot be written.
std::vector<std::uint8_t> formatC3d(const C3dFile& c3d);
void writeC3d(const C3dFile& c3d, const std::string& path);

/// Metres per unit for a length unit name ("mm", "cm", "m", "in"; case-insensitive,
/// blanks ignored); returns 0 for an unknown unit.
double lengthUnitToMetres(const std::string& unit);

}  // namespace somato
