// Marker trials for the somato subcommands (ik, model scale, ...): one reader for .trc and
// .c3d, the marker map (core/motion/marker_map.h) and the lab frame (core/motion/lab_frame.h),
// so that every tool reads markers the same way. docs/motion-capture.md, "Marker maps" and
// "Lab frames".
//
// Use:
//   MarkerInputOptions in = markerInputOptionsFromArgs(args, "--marker-map");
//   Model model = loadModel(path);
//   addMarkerMapMarkers(model, in);                // markers the map creates
//   SomatoSystem system(std::move(model));
//   MarkerTrial trial = readMarkerTrial(marker_path, system, in);
//   std::cout << trial.lab_decision << "\n";       // always printed
//   for (const Diagnostic& w : trial.warnings) std::cerr << "somato ik: warning: " << w.str();
#pragma once

#include "cli.h"

#include <somato/core/model/diagnostics.h>
#include <somato/core/motion/marker_map.h>
#include <somato/plugin/system/system.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace somato::cli {

struct MarkerInputOptions {
  std::string map_path;             ///< --marker-map / --map ("" none)
  bool strip_prefix = false;        ///< --strip-prefix
  std::string lab_up, lab_forward;  ///< --lab-up/--lab-forward; "auto" or "" = detect
};

/// A marker trial in the model frame.
struct MarkerTrial {
  std::vector<std::string> labels;       ///< as in the file
  std::vector<std::string> model_names;  ///< mapped model marker per label ("" unused)
  Eigen::VectorXd time_s;
  Eigen::MatrixXd xyz_m;        ///< frames x 3*labels, in the MODEL frame (rotated), m; NaN missing
  Eigen::Matrix3d R_model_lab;  ///< applied rotation (v_model = R v_lab)
  std::string units, lab_decision;  ///< units of the file; printed lab-frame decision
  MarkerNameMapping mapping;        ///< weights and max errors from the map
  /// Problems that did not stop reading: the file's own warnings, a detected up axis that
  /// differs from the one the file type implies (.trc: +y, OpenSim; .c3d: +z).
  std::vector<Diagnostic> warnings;
};

/// The marker options of a tool: `map_option` ("--marker-map" or "--map"), --strip-prefix,
/// --lab-up, --lab-forward. Throws UsageError for a bad axis name, parallel axes, or
/// --lab-forward without --lab-up.
MarkerInputOptions markerInputOptionsFromArgs(const Args& args, const std::string& map_option);
/// --lab-up and --lab-forward of `args` ("auto" when absent), checked: UsageError for a bad
/// axis name, parallel axes, or --lab-forward without --lab-up. Shared by ik, model scale and
/// inverse-dynamics (C3D force plates).
struct LabAxesArgs {
  std::string up = "auto", forward = "auto";
  bool upGiven() const;       ///< up is an axis, not auto
  bool forwardGiven() const;  ///< forward is an axis, not auto
};
LabAxesArgs labAxesFromArgs(const Args& args);

/// The option names (with values) these are read from, to list in Args.
std::vector<std::string> markerInputOptionNames(const std::string& map_option);
/// The flag names (without values): --strip-prefix.
std::vector<std::string> markerInputFlagNames();
/// Usage text for the options, for --help (lines indented by two blanks).
std::string markerInputHelp(const std::string& map_option);

/// Adds to `model` the markers the map of `options` creates (addMapMarkers); no map: nothing.
/// Call before building the SomatoSystem. Throws InputError for a bad map.
void addMarkerMapMarkers(Model& model, const MarkerInputOptions& options);

/// Reads .trc/.c3d, maps names (the model of `system` must already have the map's created
/// markers: addMarkerMapMarkers), rotates into the model frame: explicit axes, or detection
/// (detectLabFrameInTrial: the model's markers at its default pose against the mapped markers
/// in up to 10 frames of the trial's first 2 s; with --lab-up alone: up given, forward
/// detected). Throws
/// InputError for a bad file or map, when no label maps to a model marker, and when the frame
/// cannot be detected.
MarkerTrial readMarkerTrial(const std::string& path, const SomatoSystem& system,
                            const MarkerInputOptions& options);

/// The columns of the labels that map to a model marker, in file order: `names` their model
/// markers, `xyz_m` frames x 3*names (model frame, m).
struct MappedMarkers {
  std::vector<std::string> names;
  Eigen::MatrixXd xyz_m;
};
MappedMarkers mappedMarkers(const MarkerTrial& trial);

}  // namespace somato::cli
