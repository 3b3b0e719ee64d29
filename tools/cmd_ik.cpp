// somato ik --model M.xml --markers trial.trc|trial.c3d [--weights W.tsv] [--weight N=w,...]
//           [--marker-map MAP] [--strip-prefix] [--lab-up AXIS] [--lab-forward AXIS]
//           [--solver gn|assembler] [--joints auto|all|J1,J2,...] [--regularization L]
//           --out DIR [--digits N] [--strict]
#include <somato/core/io/files.h>
#include "cli.h"
#include "marker_input.h"

#include <somato/core/io/pose_table.h>
#include <somato/core/io/text.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/ik_quality.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

namespace somato::cli {

namespace {

double parseWeight(const std::string& text, const std::string& where) {
  char* end = nullptr;
  const double w = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(w) || w < 0)
    throw InputError({{where, 0, "weight", "", "'" + text + "' is not a weight (finite, >= 0)"}});
  return w;
}

/// W.tsv: one "<marker> <weight>" per line (tabs or blanks); '#' starts a comment.
void readWeights(const std::string& path, std::map<std::string, double>& weights) {
  std::istringstream in(readInputFile(path, "weights file"));
  std::string line;
  std::vector<Diagnostic> problems;
  for (int n = 1; std::getline(in, line); ++n) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::stringstream ss(line);
    std::string name, value, extra;
    if (!(ss >> name)) continue;
    if (!(ss >> value) || (ss >> extra)) {
      problems.push_back({path, n, "weight", name, "expected '<marker> <weight>'"});
      continue;
    }
    try {
      weights[name] = parseWeight(value, path + ":" + std::to_string(n));
    } catch (const InputError& e) {
      problems.push_back(
          {path, n, "weight", name, "'" + value + "' is not a weight (finite, >= 0)"});
    }
  }
  if (!problems.empty()) throw InputError(problems);
}

/// The marker columns IK fits: the labels that map to a model marker, renamed to it.
struct MarkerData {
  std::vector<std::string> names;  ///< model marker names
  Eigen::VectorXd time_s;
  Eigen::MatrixXd xyz_m;  ///< frames x 3*markers (m, model frame), NaN where missing
  std::string units;
};

MarkerData markerData(const MarkerTrial& trial) {
  MappedMarkers m = mappedMarkers(trial);
  return {std::move(m.names), trial.time_s, std::move(m.xyz_m), trial.units};
}

/// DIR/marker_errors.sto: per frame, one column per fitted marker, |p - o| (m), -1 where
/// the marker was not used (missing, failed frame).
void writeMarkerErrors(const MarkerIk& ik, const std::vector<IkFrameResult>& results,
                       const Eigen::VectorXd& time_s, const std::string& path, int digits) {
  const std::vector<std::string> fitted = ik.fittedMarkerNames();
  std::vector<std::string> columns;
  std::vector<int> rows;
  for (size_t i = 0; i < fitted.size(); ++i)
    if (!fitted[i].empty()) {
      columns.push_back(fitted[i]);
      rows.push_back(static_cast<int>(i));
    }
  Eigen::MatrixXd e(results.size(), columns.size());
  for (size_t f = 0; f < results.size(); ++f)
    for (size_t c = 0; c < rows.size(); ++c) {
      const Eigen::VectorXd& v = results[f].marker_errors_m;
      const double x = rows[c] < v.size() ? v[rows[c]] : std::nan("");
      e(f, c) = std::isfinite(x) ? x : -1;
    }
  writeSto(
      makeTable("inverse kinematics error per marker (m, -1 where missing)", columns, time_s, e),
      path, digits);
}

/// "marker RMS median 1.2 cm, max 2.3 cm; max marker error 3.9 cm (R.Toe.Tip, frame 88)".
std::string qualitySummary(const IkQuality& q) {
  if (q.solved == 0 || !std::isfinite(q.median_rms_m)) return "no solved frame";
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "marker RMS median %.1f cm, max %.1f cm; max marker error %.1f cm (",
                100 * q.median_rms_m, 100 * q.max_rms_m, 100 * q.max_error_m);
  return buf + q.max_error_marker + ", frame " + std::to_string(q.max_error_frame) + ")" +
         (q.acceptable() ? "; quality acceptable"
                         : "; " + std::to_string(q.warnings.size()) + " quality warning(s)");
}

}  // namespace

int runIk(int argc, char** argv) {
  std::vector<std::string> options = {"--model",          "--markers", "--weights",
                                      "--weight",         "--solver",  "--joints",
                                      "--regularization", "--out",     "--digits"};
  for (const std::string& o : markerInputOptionNames("--marker-map")) options.push_back(o);
  std::vector<std::string> flags = markerInputFlagNames();
  flags.push_back("--strict");
  const std::string usage =
      std::string(
          "usage: somato ik --model M.xml --markers trial.trc|trial.c3d --out DIR\n"
          "         [--marker-map MAP] [--strip-prefix] [--lab-up AXIS] [--lab-forward AXIS]\n"
          "         [--weights W.tsv] [--weight NAME=w,NAME2=w2] [--solver gn|assembler]\n"
          "         [--joints auto|all|J1,J2,...] [--regularization L] [--digits N] [--strict]\n"
          "  Marker-based inverse kinematics (docs/inverse-kinematics.md). Units of the marker\n"
          "  file (TRC Units, C3D POINT:UNITS) are converted to metres. W.tsv: '<marker> "
          "<weight>'\n"
          "  per line; weights replace the model's. --joints: auto (default: the joints the\n"
          "  markers determine), all (every joint with a marker beyond it; use with\n"
          "  --regularization, m^2/rad^2) or a list. Other joints and virtual links stay at the\n"
          "  model's default pose. Writes DIR/coordinates.sto (pose coordinates, rad and m;\n"
          "  input of 'somato inverse-dynamics --motion'; failed frames left out),\n"
          "  DIR/ik_errors.sto (every frame: RMS\n"
          "  and max marker error (m, -1 if none), markers used, iterations, status: 0 ok,\n"
          "  2 iteration limit, 4 solver failed, 8 underdetermined (a warning), 9 no usable\n"
          "  data), DIR/marker_errors.sto (per frame and marker |model - observed|, m; -1 where\n"
          "  missing) and DIR/ik_quality.txt (trial report; its warnings also go to stderr).\n"
          "  A marker exactly at (0,0,0) counts as missing when others are not. Exit status:\n"
          "  0, 1 if every frame failed, 3 with --strict if the report has a warning (after\n"
          "  writing every output).\n"
          "  Weights: the model's, then the map's, then W.tsv, then --weight.\n") +
      markerInputHelp("--marker-map");
  Args args(argc, argv, 2, options, flags, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::string model_path = args.required("--model"), marker_path = args.required("--markers");
  const std::string out = args.required("--out");
  const int digits = args.digits();

  IkOptions opt;
  const std::string solver = args.get("--solver", "gn");
  if (solver == "gn")
    opt.solver = IkSolver::GaussNewton;
  else if (solver == "assembler")
    opt.solver = IkSolver::Assembler;
  else
    throw UsageError("--solver must be gn or assembler, got '" + solver + "'");
  opt.regularization = args.number("--regularization", 0);
  if (!(opt.regularization >= 0)) throw UsageError("--regularization must be >= 0");
  const MarkerInputOptions marker_input = markerInputOptionsFromArgs(args, "--marker-map");
  std::map<std::string, double> cli_weights;  // --weights, --weight: over the map's
  if (args.has("--weights")) readWeights(args.get("--weights", ""), cli_weights);
  if (args.has("--weight"))
    for (const std::string& item : text::splitNonEmpty(args.get("--weight", ""), ',')) {
      const size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0)
        throw UsageError("--weight expects NAME=w, got '" + item + "'");
      cli_weights[item.substr(0, eq)] = parseWeight(item.substr(eq + 1), "--weight " + item);
    }

  Model model = loadModelFile(model_path);
  addMarkerMapMarkers(model, marker_input);
  SomatoSystem system(std::move(model));
  const std::string joints = args.get("--joints", "auto");
  if (joints == "auto")
    opt.joints = determinedJoints(system);
  else if (joints != "all")
    opt.joints = text::splitNonEmpty(joints, ',');

  const MarkerTrial trial = readMarkerTrial(marker_path, system, marker_input);
  std::cout << "somato ik: " << trial.lab_decision << "\n";
  for (const Diagnostic& w : trial.warnings) std::cerr << "somato ik: warning: " << w.str() << "\n";
  opt.weights = trial.mapping.weights;
  for (const auto& [name, w] : cli_weights) opt.weights[name] = w;
  const MarkerData data = markerData(trial);
  MarkerIk ik(system, data.names, opt);
  if (!trial.mapping.unmapped.empty()) {
    std::cerr << "somato ik: warning: " << marker_path << ": " << trial.mapping.unmapped.size()
              << " marker(s) not in the " << (marker_input.map_path.empty() ? "" : "map or the ")
              << "model, ignored:";
    for (const std::string& n : trial.mapping.unmapped) std::cerr << " " << n;
    std::cerr << "\n";
  }
  if (!ik.unobservedMarkers().empty()) {
    std::cerr << "somato ik: warning: " << ik.unobservedMarkers().size()
              << " model marker(s) not in " << marker_path << ":";
    for (const std::string& n : ik.unobservedMarkers()) std::cerr << " " << n;
    std::cerr << "\n";
  }
  makeDirectory(out);

  const int nframes = static_cast<int>(data.time_s.size());
  const int nobs = static_cast<int>(data.names.size());
  const Topology& topo = system.topology();
  Eigen::MatrixXd coords(nframes, topo.ncoord), errors(nframes, 5);
  SimTK::State state = system.makeDefaultState();
  Eigen::MatrixX3d obs(nobs, 3);
  int bad = 0, warned = 0;
  std::vector<char> frame_failed(nframes, 0);
  std::vector<IkFrameResult> results;
  results.reserve(nframes);
  for (int f = 0; f < nframes; ++f) {
    for (int k = 0; k < nobs; ++k) obs.row(k) = data.xyz_m.block<1, 3>(f, 3 * k);
    const IkFrameResult r = ik.solveFrame(obs, state);
    const bool failed = ikFrameFailed(r.status.code);
    frame_failed[f] = failed;
    coords.row(f) = failed ? Eigen::RowVectorXd::Constant(topo.ncoord, std::nan(""))
                           : Eigen::RowVectorXd(system.getCoordinates(state).transpose());
    // -1 where there is no error to report (no markers): .sto files hold finite numbers.
    errors.row(f) << (std::isfinite(r.rms_error_m) ? r.rms_error_m : -1),
        (std::isfinite(r.max_error_m) ? r.max_error_m : -1), r.markers_used, r.iterations,
        static_cast<int>(r.status.code);
    if (r.status.code != StatusCode::Ok) {
      failed ? ++bad : ++warned;
      std::cerr << "somato ik: " << (failed ? "frame failed: " : "warning: ") << marker_path
                << ": frame " << f << " (time " << data.time_s[f] << " s): " << r.status.str()
                << "\n";
    }
    results.push_back(r);
  }
  // Failed frames (no markers, solver failure) are left out of coordinates.sto, which
  // must hold finite numbers; ik_errors.sto lists every frame with its status.
  std::vector<int> good;
  for (int f = 0; f < nframes; ++f)
    if (!frame_failed[f]) good.push_back(f);
  Eigen::MatrixXd good_coords(good.size(), topo.ncoord);
  Eigen::VectorXd good_time(good.size());
  for (size_t k = 0; k < good.size(); ++k) {
    good_coords.row(k) = coords.row(good[k]);
    good_time[k] = data.time_s[good[k]];
  }
  writeSto(makeTable("inverse kinematics coordinates (rad, m)", topo.coordinate_names, good_time,
                     good_coords),
           out + "/coordinates.sto", digits);
  writeSto(makeTable("inverse kinematics marker errors (m)",
                     {"rms_error_m", "max_error_m", "markers_used", "iterations", "status"},
                     data.time_s, errors),
           out + "/ik_errors.sto", digits);
  writeMarkerErrors(ik, results, data.time_s, out + "/marker_errors.sto", digits);

  IkQualityOptions quality_options;
  quality_options.max_marker_errors_m = trial.mapping.max_errors_m;  // the map's max_error
  for (size_t k = 0; k < trial.labels.size(); ++k)  // name the markers as the trial does
    if (!trial.model_names[k].empty())
      quality_options.trial_labels[trial.model_names[k]] =
          marker_input.strip_prefix ? stripSubjectPrefix(trial.labels[k]) : trial.labels[k];
  const IkQuality quality = assessIkQuality(ik, results, data.time_s, quality_options);
  writeFileAtomically(out + "/ik_quality.txt",
                      formatIkQuality(quality, "somato ik quality report: " + marker_path +
                                                   " on " + model_path + " (" +
                                                   toString(opt.solver) + ", " +
                                                   std::to_string(ik.solvedDofCount()) + " DOF)"));
  for (const IkQualityWarning& w : quality.warnings)
    std::cerr << "somato ik: quality warning: " << w.message << "\n";
  std::cout << "ik (" << toString(opt.solver) << ", " << ik.solvedJoints().size() << " joints, "
            << ik.solvedDofCount() << " DOF): " << nframes << " frames, " << warned
            << " with warnings, " << bad << " failed; " << qualitySummary(quality)
            << "; marker units '" << data.units << "' -> m; wrote " << out
            << "/coordinates.sto, ik_errors.sto, marker_errors.sto, ik_quality.txt\n";
  if (bad == nframes && nframes > 0) return 1;
  if (args.has("--strict") && !quality.acceptable()) {
    std::cerr << "somato ik: --strict: " << quality.warnings.size()
              << " quality warning(s), exit status 3 (see " << out << "/ik_quality.txt)\n";
    return 3;
  }
  return 0;
}

}  // namespace somato::cli
