// The per-frame inverse dynamics pipeline shared by `somato inverse-dynamics` and
// `somato distribute`: read and smooth a motion, balance the virtual links, compute tau_G.
#pragma once

#include "cli.h"

#include <somato/core/model/diagnostics.h>
#include <somato/core/motion/filter.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace somato::cli {

/// Options common to both commands: --model, --motion, --cutoff, --rate, and the external
/// loads: --loads (somato's <body>.fx table), --external-loads (OpenSim ExternalLoads .xml)
/// with optional --grf (its data file, overriding <datafile>), --c3d with --platform
/// N=body,... or --platform auto (and --platform-bodies, --platform-markers,
/// --platform-threshold, --platform-distance), --body-map from=to,... (renames the loads'
/// bodies onto the model's), --lab-frame and --lab-origin (C3D lab -> model), --loads-cutoff
/// (Hz, 0 = unfiltered).
struct IdInputs {
  std::string model_path, motion_path, loads_path;
  MotionFilterOptions filter;
  std::string external_loads_path, grf_path, c3d_path;
  std::vector<std::pair<int, std::string>> platforms;              ///< 1-based plate -> body
  /// --platform auto: plates assigned per contact to the nearest candidate body
  /// (assignPlatesToBodies). Candidates: --platform-bodies (default: the model's bodies named
  /// calcn* or foot*) and the bodies of --platform-markers; their point is the centroid of
  /// the listed C3D markers, else the body origin from the motion.
  bool auto_platforms = false;
  std::vector<std::string> platform_bodies;
  std::vector<std::pair<std::string, std::vector<std::string>>> platform_markers;  ///< body -> markers
  double platform_threshold_N = 20;    ///< --platform-threshold: loaded while |F| > this (N)
  double platform_distance_m = 0.25;   ///< --platform-distance: median CoP distance limit (m)
  std::vector<std::pair<std::string, std::string>> body_map;       ///< load body -> model body
  std::string lab_frame = "z-up";                                  ///< labToModelRotation spec
  Vec3 lab_origin_m = Vec3::Zero();                                ///< lab origin in model (m)
  double loads_cutoff_Hz = 0;                                      ///< low-pass of the loads
};
/// Option names the pipeline reads (to list in Args).
std::vector<std::string> idOptionNames();
/// Reads them from parsed arguments (UsageError on bad numbers).
IdInputs idInputsFromArgs(const Args& args);

/// Results per frame of the motion's uniform grid.
struct IdResults {
  FilteredMotion motion;        ///< time, coordinates (links balanced), u (links balanced), udot
  Eigen::MatrixXd tau;          ///< frames x ndof (NaN rows for failed frames)
  std::vector<std::string> failure;  ///< per frame: empty, or why the frame failed
  std::vector<VirtualLinkStatus> vl_pose, vl_speed;  ///< per frame
  double max_virtual_row = 0;   ///< largest |tau| on virtual-link rows before zeroing
  /// Applied external loads per frame, in ground: per load 9 columns <label>.fx .fy .fz (N),
  /// .px .py .pz (m, point of application), .mx .my .mz (N m); labels in load_labels.
  Eigen::MatrixXd applied_loads;
  std::vector<std::string> load_labels;
  std::vector<Diagnostic> warnings;  ///< from reading the motion and the loads (also printed)
};

/// Runs the pipeline on `system`; calls `per_frame(frame, state, tau)` after each frame that
/// succeeded (state realized to Velocity, links balanced). Throws InputError for bad files.
IdResults runIdPipeline(const SomatoSystem& system, const IdInputs& in,
                        const std::function<void(int, const SimTK::State&,
                                                 const Eigen::VectorXd&)>& per_frame = {});

}  // namespace somato::cli
