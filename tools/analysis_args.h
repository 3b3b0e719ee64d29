// The options `somato inverse-dynamics` and `somato distribute` share: the model, the motion,
// its filter and its external loads, parsed into the library's AnalysisOptions
// (plugin/analysis/analysis.h).
#pragma once

#include "cli.h"

#include <somato/plugin/analysis/analysis.h>

#include <string>
#include <vector>

namespace somato::cli {

/// --model, --motion, and into `options`: --cutoff, --rate (filter), the external loads:
/// --loads (somato's <body>.fx table), --external-loads (OpenSim ExternalLoads .xml) with
/// optional --grf (its data file, overriding <datafile>), --c3d with --platform N=body,... or
/// --platform auto (and --platform-bodies, --platform-markers, --platform-threshold (N),
/// --platform-distance (m)), --body-map from=to,... (renames the loads' bodies onto the
/// model's), --lab-frame or --lab-up/--lab-forward (marker_input.h; auto: detected) and
/// --lab-origin (C3D lab -> model, m), --loads-cutoff (Hz, 0 = unfiltered).
struct AnalysisArgs {
  std::string model_path, motion_path;
  AnalysisOptions options;
};
/// Option names these are read from (to list in Args).
std::vector<std::string> analysisOptionNames();
/// Reads them from parsed arguments (UsageError on bad numbers and inconsistent options).
AnalysisArgs analysisArgsFromArgs(const Args& args);

/// analysis.prepare(motion_path), its lab frame, plate assignment, warnings and floor printed to
/// stderr. Throws InputError for bad files.
AnalysisInput prepareAnalysis(const Analysis& analysis, const std::string& motion_path);
/// prepareAnalysis then analysis.run.
AnalysisResult runAnalysis(const Analysis& analysis, const std::string& motion_path);

}  // namespace somato::cli
