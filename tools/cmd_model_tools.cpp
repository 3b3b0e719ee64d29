// somato model moment-arms --model M --wire W --dof D --range a:b:n [--out F.csv] [--digits N]
// somato model picture --model M [--pose P.sto] [--frame K] [--markers T.trc] --out file.png|svg
//                      [--height PX]
// (docs/model-tools.md)
#include <somato/core/io/files.h>
#include "cli.h"
#include "marker_input.h"

#include <somato/core/io/osim_import.h>
#include <somato/core/io/pose_table.h>
#include <somato/core/io/text.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/moment_arms.h>
#include "picture/model_views.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

namespace somato::cli {

namespace {

// ---- moment-arms -------------------------------------------------------------------------

struct Range {
  double from = 0, to = 0;
  int n = 0;
};

// "a:b:n": from a to b (rad, or m for a position coordinate) in n >= 1 samples.
Range parseRange(const std::string& text) {
  const std::string what = "--range '" + text + "': expected from:to:count (e.g. 0:2.5:26; " +
                           "radians, or metres for a position coordinate)";
  const std::vector<std::string> parts = text::split(text, ':');
  if (parts.size() != 3 || text.back() == ':') throw UsageError(what);
  Range r;
  double n = 0;
  if (!parseDouble(parts[0], r.from) || !parseDouble(parts[1], r.to) || !parseDouble(parts[2], n) ||
      !std::isfinite(r.from) || !std::isfinite(r.to))
    throw UsageError(what);
  if (n != std::floor(n) || n < 1 || n > 1e6)
    throw UsageError(what + "; count must be an integer in 1..1000000");
  r.n = static_cast<int>(n);
  return r;
}

std::string listSome(const std::vector<std::string>& names, size_t max = 12) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < max; ++i) s += (i ? ", " : "") + names[i];
  if (names.size() > max) s += ", ... (" + std::to_string(names.size()) + " in all)";
  return s;
}

const char* kMomentArmsUsage =
    "usage: somato model moment-arms --model M.xml --wire W --dof D --range a:b:n\n"
    "                                [--out F.csv] [--digits N] [--virtual-links balanced|fixed]\n"
    "  Length and moment arm -dl/dq of wire (or cartilage) W while the pose coordinate of\n"
    "  DOF D (a DOF name such as shoulder.wz or elbow.angle, or a coordinate name such as\n"
    "  shoulder.rz) goes from a to b in n equal steps (rad; m for a free joint's position);\n"
    "  every other coordinate stays at the model's default pose. CSV columns:\n"
    "  <coordinate>_rad (or _m), length_m, moment_arm_m (m/rad; m/m for a position).\n"
    "  Written to F.csv, or to standard output without --out. W may be several paths\n"
    "  joined by '+' (e.g. a muscle and its tendons through virtual links): their lengths\n"
    "  and moment arms are summed. --virtual-links balanced (default): the virtual links are\n"
    "  re-balanced at every sample and the moment arm is the total derivative -dl/dq along\n"
    "  the balanced motion; fixed: the links stay at their default pose relative to their\n"
    "  parent (the partial derivative).\n";

}  // namespace

int runModelMomentArms(int argc, char** argv) {
  const std::string usage = kMomentArmsUsage;
  Args args(argc, argv, 3,
            {"--model", "--wire", "--dof", "--range", "--out", "--digits", "--virtual-links"}, {},
            usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::string model_path = args.required("--model"), wire = args.required("--wire");
  const std::string dof = args.required("--dof");
  const Range range = parseRange(args.required("--range"));
  const int digits = args.digits();
  MomentArmOptions options;
  const std::string vl_mode = args.get("--virtual-links", "balanced");
  if (vl_mode == "fixed")
    options.virtual_links = VirtualLinkMode::Fixed;
  else if (vl_mode != "balanced")
    throw UsageError("--virtual-links '" + vl_mode + "': expected balanced or fixed");

  SomatoSystem system(loadModelFile(model_path));
  const Model& m = system.model();
  const Topology& t = system.topology();
  MomentArms arms(system, options);
  MomentArmsWorkspace ws(arms);
  const std::vector<std::string>& paths = arms.paths().names();
  // W may be several paths joined by '+': their lengths and moment arms are summed (e.g. a
  // muscle and the tendons it drives through virtual links, the links held in their pose).
  std::vector<int> selected;
  {
    std::stringstream s(wire);
    std::string name;
    while (std::getline(s, name, '+')) {
      const auto it = std::find(paths.begin(), paths.end(), name);
      if (it == paths.end())
        throw UsageError("--wire '" + name + "': " + model_path +
                         " has no wire or cartilage of that name" + didYouMean(name, paths) +
                         " (it has " + listSome(paths) + ")");
      selected.push_back(static_cast<int>(it - paths.begin()));
    }
    if (selected.empty() || wire.back() == '+')
      throw UsageError("--wire '" + wire + "': expected a name or names joined by '+'");
  }
  const int c = findSweepCoordinate(t, dof);
  if (c < 0) {
    std::vector<std::string> known = t.dof_names;
    known.insert(known.end(), t.coordinate_names.begin(), t.coordinate_names.end());
    throw UsageError("--dof '" + dof + "': " + model_path +
                     " has no DOF or pose coordinate of that name" + didYouMean(dof, known) +
                     " (DOFs: " + listSome(t.dof_names) + ")");
  }
  MomentArmSweep sweep(range.n);
  int unconverged = 0;
  Eigen::VectorXd q = defaultCoordinates(m, t);
  for (int k = 0; k < range.n; ++k) {
    const double v =
        range.n == 1 ? range.from : range.from + (range.to - range.from) * k / (range.n - 1);
    q[c] = v;
    arms.compute(q, c, ws);
    if (!ws.status().ok()) {
      ++unconverged;
      std::cerr << "moment-arms: warning: at " << t.coordinate_names[c] << " = " << v
                << " the virtual-link balance did not converge (" << ws.status().status.message
                << "); the sample uses its best iterate\n";
    }
    sweep[k].coordinate = v;
    for (int i : selected) {
      sweep[k].length_m += ws.length_m()[i];
      sweep[k].moment_arm_m += ws.moment_arm_m()[i];
    }
    sweep[k].moment_arm_m += 0.0;  // no "-0" in the output
  }

  const bool rotational = isRotationalCoordinate(t, c);
  std::ostringstream csv;
  csv << t.coordinate_names[c] << (rotational ? "_rad" : "_m") << ",length_m,"
      << (rotational ? "moment_arm_m" : "moment_arm_m_per_m") << '\n';
  char buf[128];
  for (const MomentArmSample& s : sweep) {
    std::snprintf(buf, sizeof buf, "%.*g,%.*g,%.*g\n", digits, s.coordinate, digits, s.length_m,
                  digits, s.moment_arm_m);
    csv << buf;
  }
  if (!args.has("--out")) {
    std::cout << csv.str();
    return 0;
  }
  const std::string out = args.get("--out", "");
  writeFileAtomically(out, csv.str());
  std::cout << "moment-arms: " << wire << " about " << t.coordinate_names[c] << ", " << sweep.size()
            << " samples"
            << (arms.balanced() ? ", virtual links balanced" : ", virtual links fixed")
            << (unconverged ? " (" + std::to_string(unconverged) + " not converged)"
                            : std::string())
            << " -> " << out << '\n';
  return 0;
}

// ---- picture -----------------------------------------------------------------------------

namespace {

/// The frame whose time is nearest t_s (the first on a tie; frame 0 if t_s is NaN).
int nearestFrame(const Eigen::VectorXd& time_s, double t_s) {
  int best = 0;
  if (std::isnan(t_s)) return best;
  for (int k = 1; k < time_s.size(); ++k)
    if (std::abs(time_s[k] - t_s) < std::abs(time_s[best] - t_s)) best = k;
  return best;
}

const char* kPictureUsage =
    "usage: somato model picture --model M.xml [--pose P.sto [--frame K]] --out F.png|F.svg\n"
    "                            [--markers T.trc|T.c3d [--marker-map MAP] [--strip-prefix]\n"
    "                             [--lab-up AXIS] [--lab-forward AXIS]]\n"
    "                            [--height PX] [--wire-width PX] [--title TEXT]\n"
    "  Front view (from anterior) and side view (from the right) of the model, orthographic,\n"
    "  in the default pose or in frame K (default 0) of pose file P.sto: bones from the\n"
    "  bodies' display geometry (bodies without geometry as a dot and a line to their joint),\n"
    "  wires as polylines (muscles red, tendons orange, ligaments blue, cartilages green),\n"
    "  markers as purple dots. --height: height of the views in pixels (default 700).\n"
    "  --wire-width: line width of the wires in px (default 2, or 1 for models with more\n"
    "  than 100 paths; cartilages 1 px wider). --title: replaces the title line.\n"
    "  --markers: a marker trial drawn over the model at the trial frame nearest in time\n"
    "  to the pose frame (the first frame without --pose): experimental markers as teal\n"
    "  dots, each joined by a teal line to the model marker it maps to (the marker error\n"
    "  of that pose). Names, lab axes and created markers as for `somato ik`:\n";

}  // namespace

std::vector<TrialMarker> readTrialMarkers(const std::string& trial_path, const SomatoSystem& system,
                                          const MarkerInputOptions& marker_input, double t_s,
                                          const std::string& command, std::string& note) {
  const MarkerTrial trial = readMarkerTrial(trial_path, system, marker_input);
  std::cout << "picture: " << trial.lab_decision << "\n";
  for (const Diagnostic& w : trial.warnings)
    std::cerr << command << ": warning: " << w.str() << "\n";
  const int k = nearestFrame(trial.time_s, t_s);
  std::vector<TrialMarker> trial_markers;
  for (size_t i = 0; i < trial.labels.size(); ++i) {
    const Vec3 p = trial.xyz_m.block<1, 3>(k, 3 * i).transpose();
    if (p.allFinite()) trial_markers.push_back({trial.model_names[i], p});
  }
  char buf[96];
  std::snprintf(buf, sizeof buf, "; markers of frame %d (t = %.4g s) of ", k, trial.time_s[k]);
  note += buf + trial_path;
  return trial_markers;
}

int runModelPicture(int argc, char** argv) {
  std::vector<std::string> names = {"--model",  "--pose",  "--frame",      "--out",
                                    "--height", "--title", "--wire-width", "--markers"};
  for (const std::string& o : markerInputOptionNames("--marker-map")) names.push_back(o);
  std::vector<std::string> flags = markerInputFlagNames();
  const std::string usage = std::string(kPictureUsage) + markerInputHelp("--marker-map");
  Args args(argc, argv, 3, names, flags, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const MarkerInputOptions marker_input = markerInputOptionsFromArgs(args, "--marker-map");
  if (!args.has("--markers"))
    for (const std::string& o : markerInputOptionNames("--marker-map"))
      if (args.has(o)) throw UsageError(o + " needs --markers");
  const std::string model_path = args.required("--model"), out = args.required("--out");
  const std::string ext = out.size() >= 4 ? out.substr(out.size() - 4) : "";
  if (ext != ".png" && ext != ".svg")
    throw UsageError("--out '" + out + "' must end in .png or .svg");
  const int height = args.integer("--height", 700);
  if (height < 100 || height > 8000) throw UsageError("--height must be in 100..8000 px");
  if (args.has("--frame") && !args.has("--pose")) throw UsageError("--frame needs --pose");
  const double wire_width = args.number("--wire-width", 0);
  if (wire_width < 0 || wire_width > 20) throw UsageError("--wire-width must be in 0..20 px");

  Model loaded = loadModelFile(model_path);
  if (args.has("--markers")) addMarkerMapMarkers(loaded, marker_input);  // the map's markers
  SomatoSystem system(std::move(loaded));
  const Model& m = system.model();
  const Topology& t = system.topology();
  Eigen::VectorXd q = defaultCoordinates(m, t);
  std::string pose_note = "default pose";
  double pose_time_s = std::numeric_limits<double>::quiet_NaN();
  if (args.has("--pose")) {
    const std::string pose_path = args.get("--pose", "");
    const Table table = readSto(pose_path);
    PoseTableOptions columns;  // OpenSim's coordinate files: marker and force columns too
    columns.skip_unknown_columns = isOsimPath(model_path);
    const Eigen::MatrixXd coords = poseCoordinatesFromTable(table, m, t, pose_path, columns);
    const int frame = args.integer("--frame", 0);
    if (frame < 0 || frame >= table.rows())
      throw InputError({{pose_path, 0, "frame", "",
                         "frame " + std::to_string(frame) + " requested, the file has " +
                             std::to_string(table.rows()) + " frames (0.." +
                             std::to_string(table.rows() - 1) + ")"}});
    q = coords.row(frame).transpose();
    pose_time_s = table.time_s[frame];
    char buf[64];
    std::snprintf(buf, sizeof buf, " frame %d (t = %.4g s)", frame, table.time_s[frame]);
    pose_note = pose_path + buf;
  }
  // The trial's markers at the frame nearest the pose's time (m, model axes).
  std::vector<TrialMarker> trial_markers;
  if (args.has("--markers"))
    trial_markers = readTrialMarkers(args.get("--markers", ""), system, marker_input, pose_time_s,
                                     "somato model picture", pose_note);
  ModelViewsStyle style;
  kindStyle(m, wire_width, style);
  style.title = args.get("--title", "somato model '" + m.name + "' - " + pose_note);
  style.legend = kindLegend();
  style.height_px = height;
  const ModelViews views = drawModelViews(system, q, trial_markers, style);
  const Canvas& canvas = views.canvas;
  const int width = canvas.width(), total_h = canvas.height();
  const int npaths = static_cast<int>(style.path_colour.size());

  if (ext == ".png")
    canvas.writePng(out);
  else
    canvas.writeSvg(out);
  std::cout << "picture: " << m.bodies.size() << " bodies, " << npaths << " paths -> " << out
            << " (" << width << " x " << total_h << " px)\n";
  return 0;
}

}  // namespace somato::cli
