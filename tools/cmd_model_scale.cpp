// somato model scale --model M.xml [--static T.trc|T.c3d [--frames a:b] [--map MAP]
//                    [--setup S.tsv] [--strip-prefix] [--lab-up A [--lab-forward B]]]
//                    --mass KG [--height M] [--model-stature M] [--scale-max-force]
//                    [--place-markers none|created|all] [--passes N] --out S.xml
//                    (docs/scaling.md)
#include "cli.h"
#include "marker_input.h"

#include <somato/core/io/table.h>
#include <somato/core/io/text.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/model_scaling.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <set>

namespace somato::cli {

namespace {

const char* kScaleUsage =
    "usage: somato model scale --model M.xml --mass KG --out S.xml\n"
    "         [--static T.trc|T.c3d [--frames a:b] [--map MAP] [--setup S.tsv]]\n"
    "         [--height M] [--model-stature M] [--scale-max-force]\n"
    "         [--place-markers none|created|all] [--passes N]\n"
    "  Scales a model to a subject (docs/scaling.md): per-body factors from the setup's marker\n"
    "  distances in the static frames (model distances at their IK pose, iterated until the\n"
    "  ratios are within 1e-5 of 1, at most --passes times, default 20), subject height /\n"
    "  model stature for bodies no measurement covers, masses scaled to --mass (kg) keeping\n"
    "  the mass distribution; then the markers are placed on the static frames (created:\n"
    "  those the map creates, the default; all; none).\n"
    "  --frames a:b: frames a .. b-1 of the trial (default: all). --height alone (no --static)\n"
    "  scales every body by height / stature (--model-stature, or the setup's 'stature').\n"
    "  Writes a model file; prints the factors, measurements, mass and the IK fit of the\n"
    "  static frames before and after. The output model has the map's created markers at\n"
    "  their placed positions (a map used with it later keeps them).\n";

void parseFrames(const std::string& text, int& from, int& to) {
  const std::vector<std::string> p = text::split(text, ':');
  double a = 0, b = 0;
  if (p.size() != 2 || !parseDouble(p[0], a) || !parseDouble(p[1], b) || a != std::floor(a) ||
      b != std::floor(b) || a < 0 || b <= a)
    throw UsageError("--frames '" + text + "': expected a:b with integers 0 <= a < b");
  from = static_cast<int>(a);
  to = static_cast<int>(b);
}

std::string vec(const Vec3& v) {
  char buf[64];
  if (v[0] == v[1] && v[1] == v[2])
    std::snprintf(buf, sizeof buf, "%.4f", v[0]);
  else
    std::snprintf(buf, sizeof buf, "%.4f %.4f %.4f", v[0], v[1], v[2]);
  return buf;
}

void printResult(const ModelScalingResult& r, std::ostream& out) {
  char buf[256];
  if (!r.measurements.empty()) {
    out << "measurements (distances in m; model at the IK pose of the static frames; " << r.passes
        << " pass(es)):\n";
    for (const MeasurementResult& m : r.measurements) {
      std::snprintf(buf, sizeof buf, "  %-14s factor %.4f (last ratio %.5f), %zu bodies\n",
                    m.name.c_str(), m.factor, m.last_ratio, m.bodies.size());
      out << buf;
      for (const MeasuredPair& p : m.pairs) {
        std::snprintf(buf, sizeof buf, "    %-24s experiment %.4f  model %.4f -> scaled %.4f\n",
                      (p.a + "-" + p.b).c_str(), p.experimental_m, p.model_unscaled_m,
                      p.model_scaled_m);
        out << buf;
      }
    }
  }
  if (r.height_factor != 1) {
    std::snprintf(buf, sizeof buf,
                  "height factor %.4f on %zu bodies (axes no measurement covers)\n",
                  r.height_factor, r.height_bodies.size());
    out << buf;
  }
  out << "body factors (x y z):\n";
  for (const Body& b : r.model.bodies)
    out << "  " << b.name << " " << vec(r.factors.at(b.name)) << "\n";
  std::snprintf(buf, sizeof buf, "mass %.3f kg\n", r.mass_kg);
  out << buf;
  if (!r.placed_markers.empty()) {
    out << "placed " << r.placed_markers.size() << " marker(s) (" << r.placement_rounds
        << " round(s)):";
    for (const std::string& n : r.placed_markers) out << " " << n;
    out << "\n";
  }
  if (r.before.mean_rms_m > 0 || r.after.mean_rms_m > 0) {
    std::snprintf(buf, sizeof buf,
                  "static frames IK: mean RMS %.4f m, max %.4f m (%s) before; "
                  "mean RMS %.4f m, max %.4f m (%s) after\n",
                  r.before.mean_rms_m, r.before.max_error_m, r.before.worst_marker.c_str(),
                  r.after.mean_rms_m, r.after.max_error_m, r.after.worst_marker.c_str());
    out << buf << "largest marker RMS after:";
    for (size_t k = 0; k < r.after.marker_rms_m.size() && k < 6; ++k) {
      std::snprintf(buf, sizeof buf, " %s %.4f", r.after.marker_rms_m[k].first.c_str(),
                    r.after.marker_rms_m[k].second);
      out << buf;
    }
    out << " (m)\n";
  }
}

}  // namespace

int runModelScale(int argc, char** argv) {
  std::vector<std::string> options = {
      "--model",         "--static", "--frames",        "--mass",   "--height",
      "--model-stature", "--setup",  "--place-markers", "--passes", "--out"};
  for (const std::string& o : markerInputOptionNames("--map")) options.push_back(o);
  std::vector<std::string> flags = markerInputFlagNames();
  flags.push_back("--scale-max-force");
  const std::string usage = std::string(kScaleUsage) + markerInputHelp("--map");
  Args args(argc, argv, 3, options, flags, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const MarkerInputOptions marker_input = markerInputOptionsFromArgs(args, "--map");
  Model model = loadModelFile(args.required("--model"));
  const std::string out_path = args.required("--out");
  ModelScalingOptions opt;
  opt.mass_kg = args.number("--mass", 0);
  if (!(opt.mass_kg > 0)) throw UsageError("--mass KG is required (> 0)");
  if (args.has("--height")) {
    opt.height_m = args.number("--height", 0);
    if (!(*opt.height_m > 0)) throw UsageError("--height must be > 0 (m)");
  }
  if (args.has("--model-stature")) {
    opt.model_stature_m = args.number("--model-stature", 0);
    if (!(*opt.model_stature_m > 0)) throw UsageError("--model-stature must be > 0 (m)");
  }
  opt.scale_max_force = args.has("--scale-max-force");
  opt.passes = args.integer("--passes", opt.passes);
  if (opt.passes < 1) throw UsageError("--passes must be >= 1");
  const std::string place = args.get("--place-markers", "created");
  if (place == "none")
    opt.placement = MarkerPlacement::None;
  else if (place == "created")
    opt.placement = MarkerPlacement::Created;
  else if (place == "all")
    opt.placement = MarkerPlacement::All;
  else
    throw UsageError("--place-markers must be none, created or all, got '" + place + "'");

  std::optional<ScaleSetup> setup;
  if (args.has("--setup")) setup = readScaleSetup(args.get("--setup", ""));
  StaticTrial trial;
  if (args.has("--static")) {
    int from = 0, to = -1;
    if (args.has("--frames")) parseFrames(args.get("--frames", ""), from, to);
    // The markers the map creates are the ones placement moves (--place-markers created).
    std::set<std::string> before;
    for (const Marker& m : model.markers) before.insert(m.name);
    addMarkerMapMarkers(model, marker_input);
    for (const Marker& m : model.markers)
      if (!before.count(m.name)) opt.created_markers.insert(m.name);
    const std::string path = args.get("--static", "");
    const SomatoSystem system(model);
    const MarkerTrial mt = readMarkerTrial(path, system, marker_input);
    std::cout << mt.lab_decision << "\n";
    for (const Diagnostic& w : mt.warnings)
      std::cerr << "somato model scale: warning: " << w.str() << "\n";
    const int frames = static_cast<int>(mt.xyz_m.rows());
    if (to < 0) to = frames;
    if (from >= frames || to > frames)
      throw UsageError("--frames " + std::to_string(from) + ":" + std::to_string(to) +
                       " is outside the trial's " + std::to_string(frames) + " frames");
    trial.marker_names = mt.model_names;
    trial.xyz_m = mt.xyz_m.middleRows(from, to - from);
    opt.ik.weights = mt.mapping.weights;
    std::cout << "static frames " << from << ".." << to - 1 << " of " << path << " (" << mt.units
              << " -> m)\n";
  } else {
    if (setup) throw UsageError("--setup needs --static (the measurements need marker data)");
    if (!opt.height_m) throw UsageError("give --static T.trc (and --setup) or --height M");
  }
  const ModelScalingResult r = scaleModelToTrial(model, trial, setup ? &*setup : nullptr, opt);
  printResult(r, std::cout);
  saveModel(r.model, out_path);
  std::cout << "wrote " << out_path << "\n";
  return 0;
}

}  // namespace somato::cli
