// somato/core/motion/external_loads.h -- external loads (ground reaction forces) for inverse
// dynamics: OpenSim ExternalLoads .xml + GRF .mot, C3D force platforms, somato's own
// <body>.fx table. See docs/inverse-dynamics.md, section "External loads".
//
// Every source becomes a list of LoadTrack: the samples of one load (force N, point m,
// torque N m, each expressed in a named frame) acting on one named body. A track is then
// resampled onto a motion's frames (resampleLoadTrack); turning the frame-expressed values
// into ground vectors needs the model's pose and is done per frame by the caller
// (plugin/analysis/analysis.h).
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

#include <somato/core/io/table.h>
#include <somato/core/model/diagnostics.h>
#include <somato/core/motion/c3d.h>

#include <Eigen/Core>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace somato {

/// One <ExternalForce> element of an OpenSim ExternalLoads file.
struct ExternalForceSpec {
  std::string name;       ///< name attribute
  int line = 0;           ///< line of the element in the XML file
  bool disabled = false;  ///< <isDisabled>true</isDisabled>
  std::string applied_to_body;
  std::string force_expressed_in_body = "ground";  ///< empty in the file -> ground
  std::string point_expressed_in_body = "ground";
  std::string force_identifier, point_identifier, torque_identifier;
  std::string data_source_name;  ///< informative only
};

/// An OpenSim ExternalLoads .xml file.
struct ExternalLoadsFile {
  std::string path;                       ///< the XML file (as given)
  std::string name;                       ///< ExternalLoads name attribute
  int version = 0;                        ///< OpenSimDocument Version (0 if absent)
  std::string datafile;                   ///< <datafile> as written (trimmed), may be empty
  std::string datafile_path;              ///< datafile resolved against the XML file's folder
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
  std::string name;                    ///< ExternalForce name, "platform 1", or the body
  std::string body;                    ///< body the load acts on
  std::string force_frame = "ground";  ///< body the force and torque are expressed in
  std::string point_frame = "ground";  ///< body the point is expressed in
  bool has_force = true, has_point = false, has_torque = false;
  std::string source;      ///< "file: element 'ExternalForce' name='right'" etc.
  std::string file;        ///< data file (for messages)
  Eigen::VectorXd time_s;  ///< strictly increasing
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
/// "y-up" (identity: the lab already has the model's axes), "up=A,forward=B" with lab axes
/// A, B in the language of lab_frame.h ("+z", "-y", ...; labRotationFromAxes: "z-up" is
/// "up=+z,forward=+x"), or nine comma-separated numbers, the rows of R_ML (checked
/// orthonormal with determinant +1 to 1e-6). Throws std::invalid_argument naming the problem.
Eigen::Matrix3d labToModelRotation(const std::string& spec);

/// How C3D force platforms become loads.
struct C3dLoadOptions {
  /// Platform number (1-based, the order of C3dFile::force_plates, i.e. the usable plates of
  /// FORCE_PLATFORM:USED) -> body it pushes on. Plates not listed are ignored.
  std::vector<std::pair<int, std::string>> plate_bodies;
  Eigen::Matrix3d R_model_lab = labToModelRotation("z-up");         ///< v_M = R v_L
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

// ---------------------------------------------------------------------------------------
// Automatic force-platform-to-body assignment (docs/motion-capture.md, "Assigning plates").
//
// Notation: F = one common frame for the plates and the candidate points (the tool uses the
// model frame). A *contact* is a maximal run of samples of one plate with |force| above the
// threshold. Each contact is given as a whole to the candidate body whose point (the body
// origin, or a centroid of foot markers) has the smallest median distance to the centre of
// pressure over the contact's samples, if that median is within max_distance_m. Contacts
// nobody is near enough to are left unassigned (with a warning naming plate, frames and the
// nearest distance) and contribute no load.

/// One force platform's samples in frame F.
struct PlateSignal {
  int plate = 0;              ///< 1-based platform number (for messages and track names)
  Eigen::VectorXd time_s;     ///< N sample times, increasing (s)
  Eigen::Matrix3Xd force_N;   ///< 3 x N force on the subject (N)
  Eigen::Matrix3Xd cop_m;     ///< 3 x N centre of pressure, point of F (m; NaN unloaded)
  int samples_per_frame = 0;  ///< analog samples per 3-D frame (0: report samples only)
  int first_frame = 1;        ///< C3D number of the frame of sample 0 (for messages)
};

/// One candidate body and its point in frame F over time.
struct CandidatePoints {
  std::string body;          ///< body the plate's load is applied to when assigned
  std::string what;          ///< how the point was made, for messages ("origin", "RHEE+RTOE")
  Eigen::VectorXd time_s;    ///< M times, increasing (s)
  Eigen::Matrix3Xd point_m;  ///< 3 x M point of F (m); NaN where unknown (missing marker)
};

/// Thresholds of the assignment.
struct PlateAssignmentOptions {
  double force_threshold_N = 20;  ///< a plate is loaded while |force| > this (N)
  double max_distance_m = 0.25;   ///< largest accepted median CoP-to-point distance (m)
};

/// One contact (loaded interval) of one plate and the body it was given to.
struct PlateContact {
  int plate = 0;                                   ///< PlateSignal::plate
  int plate_index = 0;                             ///< index in the `plates` argument
  Eigen::Index first_sample = 0, last_sample = 0;  ///< inclusive sample range
  double start_s = 0, end_s = 0;                   ///< times of first_sample and last_sample (s)
  int candidate = -1;                              ///< index in `candidates`; -1 = unassigned
  int nearest = -1;              ///< candidate with the smallest median (-1: none had points)
  double median_distance_m = 0;  ///< median CoP distance of `nearest` (inf if nearest < 0)
  /// Fraction of the contact's samples (those where `nearest` has a point) at which another
  /// candidate was nearer (near 0 for one foot; large when two feet shared the plate without
  /// unloading it).
  double other_nearer_fraction = 0;
};

/// The result: contacts ordered by plate then time, and the warnings (unassigned contacts,
/// contacts where another body was nearer for more than a quarter of the samples).
struct PlateAssignment {
  std::vector<PlateContact> contacts;
  std::vector<Diagnostic> warnings;
};

/// Assigns every contact of `plates` to one of `candidates` (no Simbody: the caller computes
/// the points). Candidate points are interpolated linearly to each sample time (NaN if a
/// neighbour is NaN or the time lies outside the candidate's times by more than one of its
/// steps). `file_label` names the source in warnings. Throws std::invalid_argument for
/// mismatched sizes, non-positive thresholds or no candidates.
PlateAssignment assignPlatesToBodies(const std::vector<PlateSignal>& plates,
                                     const std::vector<CandidatePoints>& candidates,
                                     const PlateAssignmentOptions& options,
                                     const std::string& file_label);

/// The usable plates of `c3d` as PlateSignals in the model frame of `options` (R_model_lab,
/// lab_origin_in_model_m, time_offset_s; plate_bodies is ignored). Throws InputError naming
/// the file if it has no plates or no analog samples.
std::vector<PlateSignal> plateSignalsFromC3d(const C3dFile& c3d, const C3dLoadOptions& options);

/// A candidate point from C3D markers: the centroid of the valid ones among `markers` per
/// frame (NaN in frames where none is valid), in metres in the model frame of `options`, at
/// times time_offset_s + f / point rate. Throws InputError naming the file and every marker
/// not in POINT:LABELS.
CandidatePoints markerCentroidPoints(const C3dFile& c3d, const std::string& body,
                                     const std::vector<std::string>& markers,
                                     const C3dLoadOptions& options);

/// Load tracks of an assignment: one per (plate, body) pair that received a contact, named
/// "platform<k>" and applied to the candidate's body. Inside the body's contacts the values
/// are those of loadTracksFromC3d (force, plate centre, moment about the centre, model
/// frame); elsewhere the force and torque are 0 (unloaded or given to another body). Plates
/// with no assigned contact give no track.
std::vector<LoadTrack> loadTracksFromC3dAssignment(const C3dFile& c3d,
                                                   const C3dLoadOptions& options,
                                                   const std::vector<CandidatePoints>& candidates,
                                                   const PlateAssignment& assignment);

/// The track's values at `time_s` (frames x 9). With cutoff_Hz > 0 the track is first
/// low-passed (zero-lag 4th-order Butterworth, core/motion/filter.h) at its own sample rate
/// (irregular samples are first put on a uniform grid at the median step); 0 = no filtering
/// (OpenSim's inverse dynamics does not filter loads). Interpolation: natural cubic spline
/// with >= 4 samples (OpenSim fits a GCV spline), linear with 2-3, constant with 1. Times
/// outside the track by more than 1e-6 s are an InputError naming track.file and the
/// track; within that they take the end values.
Eigen::MatrixXd resampleLoadTrack(const LoadTrack& track, const Eigen::VectorXd& time_s,
                                  double cutoff_Hz = 0);

}  // namespace somato
