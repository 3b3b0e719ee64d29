// Marker trials for the somato subcommands (marker_input.h).
#include "marker_input.h"

#include <somato/core/io/text.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/lab_frame.h>
#include <somato/core/motion/trc.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace somato::cli {

namespace {

constexpr int kDetectionFrames = 10;      // frames the lab-frame detection fits at most
constexpr double kDetectionSpan_s = 2.0;  // ... spread over the trial's first 2 s

bool isAuto(const std::string& axis) { return axis.empty() || text::lower(axis) == "auto"; }

// The file as read, lab frame (m), and the up axis its type implies.
struct RawMarkers {
  std::vector<std::string> labels;
  Eigen::VectorXd time_s;
  Eigen::MatrixXd xyz_m;  // frames x 3*labels, lab frame (m), NaN where missing
  std::string units, implied_up, implied_by;
  std::vector<Diagnostic> warnings;
};

RawMarkers readRawMarkers(const std::string& path) {
  RawMarkers d;
  const auto dot = path.find_last_of('.');
  const std::string ext = text::lower(dot == std::string::npos ? "" : path.substr(dot + 1));
  if (ext == "c3d") {
    const C3dFile c3d = readC3d(path);
    d.warnings = c3d.warnings;
    d.labels = c3d.point_labels;
    d.time_s.resize(c3d.frames);
    for (int f = 0; f < c3d.frames; ++f) d.time_s[f] = f / c3d.point_rate_Hz;
    d.xyz_m = c3d.points * c3d.point_to_m;
    d.units = c3d.point_units;
    d.implied_up = "+z";
    d.implied_by = "most C3D labs";
  } else if (ext == "trc") {
    const TrcFile trc = readTrc(path);
    d.warnings = trc.warnings;
    d.labels = trc.marker_names;
    d.time_s = trc.time_s;
    d.xyz_m = trc.positions * trc.unit_to_m;
    d.units = trc.units;
    d.implied_up = "+y";
    d.implied_by = "OpenSim's .trc files";
  } else {
    throw InputError(
        {{path, 0, "", "", "unknown marker file type '." + ext + "' (expected .trc or .c3d)"}});
  }
  return d;
}

// Checks one axis option (UsageError naming it).
void checkAxis(const std::string& option, const std::string& value) {
  if (isAuto(value)) return;
  try {
    labAxis(value);
  } catch (const std::invalid_argument& e) {
    throw UsageError(option + ": " + e.what() + " or auto");
  }
}

}  // namespace

bool LabAxesArgs::upGiven() const { return !isAuto(up); }
bool LabAxesArgs::forwardGiven() const { return !isAuto(forward); }

LabAxesArgs labAxesFromArgs(const Args& args) {
  LabAxesArgs a;
  a.up = args.get("--lab-up", "auto");
  a.forward = args.get("--lab-forward", "auto");
  checkAxis("--lab-up", a.up);
  checkAxis("--lab-forward", a.forward);
  if (!a.upGiven() && a.forwardGiven())
    throw UsageError(
        "--lab-forward needs --lab-up (the up axis decides; forward alone is not "
        "enough)");
  if (a.upGiven() && a.forwardGiven()) {
    try {
      labRotationFromAxes(a.up, a.forward);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--lab-up/--lab-forward: ") + e.what());
    }
  }
  return a;
}

MarkerInputOptions markerInputOptionsFromArgs(const Args& args, const std::string& map_option) {
  MarkerInputOptions o;
  o.map_path = args.get(map_option, "");
  if (args.has(map_option) && o.map_path.empty())
    throw UsageError(map_option + " needs a map file");
  o.strip_prefix = args.has("--strip-prefix");
  const LabAxesArgs lab = labAxesFromArgs(args);
  o.lab_up = lab.up;
  o.lab_forward = lab.forward;
  return o;
}

std::vector<std::string> markerInputOptionNames(const std::string& map_option) {
  return {map_option, "--lab-up", "--lab-forward"};
}

std::vector<std::string> markerInputFlagNames() { return {"--strip-prefix"}; }

std::string markerInputHelp(const std::string& map_option) {
  return "  " + map_option +
         " MAP: experimental marker names -> model markers (models/markers/*.map.tsv;\n"
         "  docs/motion-capture.md \"Marker maps\"); --strip-prefix drops subject prefixes\n"
         "  ('A22:RKNE' -> 'RKNE'). --lab-up/--lab-forward x|y|z|-x|...|auto: the lab axes\n"
         "  that point up and forward (default auto: detected from the markers at the model's\n"
         "  default pose; the decision is printed; --lab-up alone detects forward only).\n";
}

void addMarkerMapMarkers(Model& model, const MarkerInputOptions& options) {
  if (!options.map_path.empty()) addMapMarkers(model, readMarkerMap(options.map_path));
}

MarkerTrial readMarkerTrial(const std::string& path, const SomatoSystem& system,
                            const MarkerInputOptions& options) {
  RawMarkers raw = readRawMarkers(path);
  MarkerTrial t;
  t.labels = raw.labels;
  t.time_s = raw.time_s;
  t.units = raw.units;
  t.warnings = std::move(raw.warnings);
  const Model& model = system.model();
  if (options.map_path.empty()) {
    t.mapping = mapMarkerNames(raw.labels, model, nullptr, options.strip_prefix, path);
  } else {
    const MarkerMap map = readMarkerMap(options.map_path);
    t.mapping = mapMarkerNames(raw.labels, model, &map, options.strip_prefix, path);
  }
  t.model_names = t.mapping.model_names;
  const int nlabels = static_cast<int>(raw.labels.size());
  const int nframes = static_cast<int>(raw.time_s.size());
  std::vector<int> mapped;
  for (int k = 0; k < nlabels; ++k)
    if (!t.model_names[k].empty()) mapped.push_back(k);
  if (mapped.empty()) {
    std::string list;
    for (int k = 0; k < nlabels && k < 12; ++k) list += (k ? ", " : "") + raw.labels[k];
    if (nlabels > 12) list += ", ...";
    bool prefixed = false;
    for (const std::string& l : raw.labels)
      prefixed = prefixed || (!options.strip_prefix && l.find(':') != std::string::npos);
    throw InputError(
        {{path, 0, "markers", "",
          "none of the " + std::to_string(nlabels) + " marker names of the file (" + list +
              ") is a marker of model '" + model.name + "'" +
              (options.map_path.empty() ? " (no marker map given; shipped maps: models/markers/)"
                                        : "") +
              (prefixed ? " (subject prefixes: --strip-prefix)" : "")}});
  }

  bool any = false;
  for (int k : mapped) any = any || raw.xyz_m.middleCols<3>(3 * k).array().isFinite().any();
  if (!any)
    throw InputError({{path, 0, "markers", "",
                       "none of the " + std::to_string(mapped.size()) +
                           " labels that map to model markers has a position in any of the " +
                           std::to_string(nframes) +
                           " frames (every point invalid or missing): no marker data"}});

  if (!isAuto(options.lab_up) && !isAuto(options.lab_forward)) {
    t.R_model_lab = labRotationFromAxes(options.lab_up, options.lab_forward);
    t.lab_decision = "lab frame: up = " + labAxisName(labAxis(options.lab_up)) +
                     ", forward = " + labAxisName(labAxis(options.lab_forward)) + " (given)";
  } else {
    // The model's markers at the default pose against the trial's (detectLabFrameInTrial).
    const int n = static_cast<int>(mapped.size());
    std::vector<std::string> names;
    Eigen::MatrixXd lab(nframes, 3 * n);
    for (int j = 0; j < n; ++j) {
      names.push_back(t.model_names[mapped[j]]);
      lab.middleCols<3>(3 * j) = raw.xyz_m.middleCols<3>(3 * mapped[j]);
    }
    SimTK::State state = system.makeDefaultState();
    system.system().realize(state, SimTK::Stage::Position);
    const Eigen::Matrix3Xd model_points =
        MarkerIk(system, names).markerPositions(state).transpose();
    const LabFrameDetection d = detectLabFrameInTrial(model_points, lab, raw.time_s, path,
                                                      isAuto(options.lab_up) ? "" : options.lab_up);
    t.R_model_lab = d.R_model_lab;
    t.lab_decision = d.decision;
    if (isAuto(options.lab_up) && d.up != raw.implied_up)
      t.warnings.push_back({path, 0, "lab frame", "",
                            "the detected up axis " + d.up + " differs from " + raw.implied_up +
                                ", the up axis of " + raw.implied_by +
                                ": check the pose, or give --lab-up and --lab-forward"});
  }

  // Rotate every label's positions into the model frame.
  t.xyz_m.resize(nframes, 3 * nlabels);
  for (int k = 0; k < nlabels; ++k)
    t.xyz_m.middleCols<3>(3 * k) = raw.xyz_m.middleCols<3>(3 * k) * t.R_model_lab.transpose();
  return t;
}

MappedMarkers mappedMarkers(const MarkerTrial& trial) {
  MappedMarkers m;
  std::vector<int> cols;
  for (size_t k = 0; k < trial.model_names.size(); ++k)
    if (!trial.model_names[k].empty()) {
      m.names.push_back(trial.model_names[k]);
      cols.push_back(static_cast<int>(k));
    }
  m.xyz_m.resize(trial.xyz_m.rows(), 3 * static_cast<Eigen::Index>(cols.size()));
  for (size_t j = 0; j < cols.size(); ++j)
    m.xyz_m.middleCols<3>(3 * j) = trial.xyz_m.middleCols<3>(3 * cols[j]);
  return m;
}

}  // namespace somato::cli
