// somato/core/external_loads.h -- external loads (ground reaction forces) for inverse
// dynamics: OpenSim ExternalLoads .xml + GRF .mot, C3D force platforms, somato's own
// <body>.fx table. See docs/inverse-dynamics.md, section "External loads".
//
// Every source becomes a list of LoadTrack: the samples of one load (force N, point m,
// torque N m, each expressed in a named frame) acting on one named body. A track is then
// resampled onto a motion's frames (resampleLoadTrack); turning the frame-expressed values
// into ground vectors needs the model's pose and is done per frame by the caller
// (tools/id_pipeline.h).
//
// OpenSim rules followed (ExternalForce.cpp, Storage::getColumnIndicesForIdentifier):
//  * an identifier selects the data columns whose label STARTS with it; it must select
//    exactly 3. Components are taken x, y, z by the labels' last letter when the three
//    remainders are x, y and z in some order, otherwise in file order (OpenSim's rule);
//  * an empty force_identifier means no force, an empty torque_identifier no torque, an empty
//    point_identifier a force at the applied body's origin; a force or a torque is required,
//    a point without a force is an error;
//  * the torque is expressed in force_expressed_in_body (as OpenSim does);
//  * <datafile> of ExternalLoads names the data (relative to the XML file's folder);
//    data_source_name is ignored; isDisabled=true skips the force with a warning.
// Both layouts in ../shared/data/opensim are read: OpenSimDocument Version 20302 (values
// padded with blanks, <defaults> block, ignored), 30000 (isDisabled, data_source_name) and
// 40000 (neither); the older <external_loads_model_kinematics_file> and
// <lowpass_cutoff_frequency_for_load_kinematics> are kept for information.
#pragma once

#include <somato/core/c3d.h>
#include <somato/core/diagnostics.h>
#include <somato/core/table.h>

#include <Eigen/Core>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace somato {

/// One <ExternalForce> element of an OpenSim ExternalLoads file.
struct ExternalForceSpec {
  std::string name;                 ///< name attribute
  int line = 0;                     ///< line of the element in the XML file
  bool disabled = false;            ///< <isDisabled>true</isDisabled>
  std::string applied_to_body;
  std::string force_expressed_in_body = "ground";  ///< empty in the file -> ground
  std::string point_expressed_in_body = "ground";
  std::string force_identifier, point_identifier, torque_identifier;
  std::string data_source_name;     ///< informative only
};

/// An OpenSim ExternalLoads .xml file.
struct ExternalLoadsFile {
  std::string path;                 ///< the XML file (as given)
  std::string name;                 ///< ExternalLoads name attribute
  int version = 0;                  ///< OpenSimDocument Version (0 if absent)
  std::string datafile;             ///< <datafile> as written (trimmed), may be empty
  std::string datafile_path;        ///< datafile resolved against the XML file's folder
  std::string model_kinematics_file;      ///< older layout, informative
  double load_kinematics_cutoff_Hz = -1;  ///< older layout, informative (-1: absent)
  std::vector<ExternalForceSpec> forces;  ///< in file order, disabled ones included
};

/// Reads an ExternalLoads file. Throws InputError naming file:line and element for: missing
/// file, XML syntax errors, no <ExternalLoads> element, an <objects> child other than
/// <ExternalForce>, an ExternalForce without applied_to_body or with neither a force nor a
/// torque identifier, a point identifier without a force identifier, a bad isDisabled.
ExternalLoadsFile readExternalLoadsXml(const std::string& path);
/// The same from text; `base_dir` resolves <datafile> ("" = as written).
ExternalLoadsFile parseExternalLoadsXml(const std::string& text, const std::string& file_label,
                                        const std::string& base_dir = "");

/// The samples of one external load.
struct LoadTrack {
  std::string name;                 ///< ExternalForce name, "platform 1", or the body
  std::string body;                 ///< body the load acts on
  std::string force_frame = "ground";  ///< body the force and torque are expressed in
  std::string point_frame = "ground";  ///< body the point is expressed in
  bool has_force = true, has_point = false, has_torque = false;
  std::string source;               ///< "file: element 'ExternalForce' name='right'" etc.
  std::string file;                 ///< data file (for messages)
  Eigen::VectorXd time_s;           ///< strictly increasing
  /// frames x 9: force fx fy fz (N), point px py pz (m), torque tx ty tz (N m); parts the
  /// load does not have are 0.
  Eigen::MatrixXd values;
};

/// Tracks of the enabled forces of `loads` from the data table `data` (read from
/// `data_path`, for messages). Throws InputError naming the XML file, line and
/// ExternalForce, the identifier and the data file when an identifier does not select
/// exactly 3 columns. Disabled forces are skipped; `warnings` (optional) gets a line each.
std::vector<LoadTrack> loadTracksFromOpenSim(const ExternalLoadsFile& loads, const Table& data,
                                             const std::string& data_path,
                                             std::vector<Diagnostic>* warnings = nullptr);
/// readExternalLoadsXml + the data file (`datafile_override` if not empty, else the XML's
/// <datafile>; an error naming the XML file if neither) + loadTracksFromOpenSim. The table's
/// own warnings are appended to `warnings`.
std::vector<LoadTrack> readExternalLoads(const std::string& xml_path,
                                         const std::string& datafile_override = "",
                                         std::vector<Diagnostic>* warnings = nullptr);

/// somato's own load table: columns <body>.fx .fy .fz (N, required), optional .mx .my .mz
/// (N m) and .px .py .pz (m; all or none), all in ground; one track per body, in column
/// order. Throws InputError naming the file and column for other columns and incomplete
/// sets, and -- all in one error -- for every body for which `body_problem` (optional)
/// returns a non-empty message (e.g. "unknown body").
std::vector<LoadTrack> loadTracksFromSomatoTable(
    const Table& table, const std::string& path,
    const std::function<std::string(const std::string& body)>& body_problem = {});

/// The rotation R_ML taking lab-frame vectors into the model frame (v_M = R_ML v_L). Names:
/// "z-up" (default; lab X anterior, Z up -> model X anterior, Y up: v_M = (x, z, -y)),
/// "y-up" (identity: the lab already has the model's axes), or nine comma-separated
/// numbers, the rows of R_ML (checked orthonormal with determinant +1 to 1e-6). Throws
/// std::invalid_argument naming the problem.
Eigen::Matrix3d labToModelRotation(const std::string& spec);

/// How C3D force platforms become loads.
struct C3dLoadOptions {
  /// Platform number (1-based, the order of C3dFile::force_plates, i.e. the usable plates of
  /// FORCE_PLATFORM:USED) -> body it pushes on. Plates not listed are ignored.
  std::vector<std::pair<int, std::string>> plate_bodies;
  Eigen::Matrix3d R_model_lab = labToModelRotation("z-up");  ///< v_M = R v_L
  Eigen::Vector3d lab_origin_in_model_m = Eigen::Vector3d::Zero();  ///< p_M = R p_L + this
  double time_offset_s = 0;  ///< time of the first analog sample (s)
};

/// One track per mapped platform, in ground (= model frame), at the analog rate (times
/// time_offset_s + k / analog_rate_Hz): the force is the reader's force_N (the reaction on
/// the subject: it points up when someone stands on the plate), applied at the plate
/// centre C with torque = moment_Nm about C -- an exact equivalent of "force at the centre of
/// pressure plus free moment" that stays finite when the plate is unloaded (the CoP is
/// undefined there). All rotated by R_model_lab. The reader already gives SI units (mm ->
/// m, N mm -> N m). Throws InputError naming the C3D file for an unknown platform number, a
/// platform mapped twice, or a file without analog samples.
std::vector<LoadTrack> loadTracksFromC3d(const C3dFile& c3d, const C3dLoadOptions& options);

/// The track's values at `time_s` (frames x 9). With cutoff_Hz > 0 the track is first
/// low-passed (zero-lag 4th-order Butterworth, core/filter.h) at its own sample rate
/// (irregular samples are first put on a uniform grid at the median step); 0 = no filtering
/// (OpenSim's inverse dynamics does not filter loads). Interpolation: natural cubic spline
/// with >= 4 samples (OpenSim fits a GCV spline), linear with 2-3, constant with 1. Times
/// outside the track by more than 1e-6 s are an InputError naming track.file and the
/// track; within that they take the end values.
Eigen::MatrixXd resampleLoadTrack(const LoadTrack& track, const Eigen::VectorXd& time_s,
                                  double cutoff_Hz = 0);

}  // namespace somato
