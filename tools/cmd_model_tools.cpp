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
#include "picture/picture.h"

#include <Eigen/Eigenvalues>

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

struct Vec2 {
  double h = 0, v = 0;  // view-plane coordinates (m): horizontal to the right, vertical up
};

// An orthographic view: screen-right axis, screen-up axis, towards-the-viewer axis (ground).
struct View {
  const char* label;
  const char* left_mark;   // what lies at the left edge of the panel
  const char* right_mark;  // and at the right edge
  Vec3 right, up, toward;
};
// Front: looking at the subject from anterior (+X): the subject's right (+Z) is on the left.
// Side: looking from the subject's right (+Z): anterior (+X) is on the right.
const View kViews[2] = {
    {"FRONT (FROM ANTERIOR)", "R", "L", Vec3(0, 0, -1), Vec3(0, 1, 0), Vec3(1, 0, 0)},
    {"SIDE (FROM THE RIGHT)", "POST", "ANT", Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)},
};

Vec2 project(const View& view, const Vec3& p) { return {view.right.dot(p), view.up.dot(p)}; }

// Convex hull (Andrew's monotone chain), counter-clockwise in (h, v).
std::vector<Vec2> convexHull(std::vector<Vec2> p) {
  if (p.size() < 3) return p;
  std::sort(p.begin(), p.end(),
            [](const Vec2& a, const Vec2& b) { return a.h < b.h || (a.h == b.h && a.v < b.v); });
  auto cross = [](const Vec2& o, const Vec2& a, const Vec2& b) {
    return (a.h - o.h) * (b.v - o.v) - (a.v - o.v) * (b.h - o.h);
  };
  std::vector<Vec2> hull(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (size_t i = p.size() - 1, lower = k + 1; i > 0; --i) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], p[i - 1]) <= 0) --k;
    hull[k++] = p[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

// The outline of a display shape in a view (m, view plane), and its depth (m towards the
// viewer) of the shape's centre.
struct Outline {
  std::vector<Vec2> points;
  double depth = 0;
};

Outline shapeOutline(const View& view, const Geometry& g, const Mat3& R_GB, const Vec3& p_GB) {
  const int kSegments = 40;
  const Mat3 R = R_GB * rotationFromVector(g.pose.rotation_rad);  // shape frame in ground
  const Vec3 c = p_GB + R_GB * g.pose.position_m;
  Outline out;
  out.depth = view.toward.dot(c);
  const Vec2 c2 = project(view, c);
  std::vector<Vec2> pts;
  auto circleAround = [&](const Vec2& centre, double r) {
    for (int k = 0; k < kSegments; ++k) {
      const double a = 2 * M_PI * k / kSegments;
      pts.push_back({centre.h + r * std::cos(a), centre.v + r * std::sin(a)});
    }
  };
  switch (g.shape) {
    case Geometry::Shape::Sphere:
      circleAround(c2, g.size_m[0]);
      out.points = pts;
      return out;
    case Geometry::Shape::Capsule: {
      const Vec3 axis = R.col(1) * g.size_m[1];
      circleAround(project(view, c + axis), g.size_m[0]);
      circleAround(project(view, c - axis), g.size_m[0]);
      break;
    }
    case Geometry::Shape::Cylinder:
      for (int end = -1; end <= 1; end += 2)
        for (int k = 0; k < kSegments; ++k) {
          const double a = 2 * M_PI * k / kSegments;
          const Vec3 q =
              c + R * Vec3(g.size_m[0] * std::cos(a), end * g.size_m[1], g.size_m[0] * std::sin(a));
          pts.push_back(project(view, q));
        }
      break;
    case Geometry::Shape::Box:
      for (int i = 0; i < 8; ++i)
        pts.push_back(project(
            view, c + R * Vec3((i & 1 ? 1 : -1) * g.size_m[0], (i & 2 ? 1 : -1) * g.size_m[1],
                               (i & 4 ? 1 : -1) * g.size_m[2])));
      break;
    case Geometry::Shape::Ellipsoid: {
      // The projection of {c + R diag(a) s : |s| <= 1} is the ellipse with covariance
      // A A^T, A = P R diag(a) (P: the view's 2 x 3 projection).
      Eigen::Matrix<double, 2, 3> P;
      P.row(0) = view.right.transpose();
      P.row(1) = view.up.transpose();
      const Eigen::Matrix<double, 2, 3> A = P * R * g.size_m.asDiagonal();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(A * A.transpose());
      const Eigen::Vector2d ev = eig.eigenvalues().cwiseMax(0).cwiseSqrt();
      for (int k = 0; k < kSegments; ++k) {
        const double a = 2 * M_PI * k / kSegments;
        const Eigen::Vector2d y =
            eig.eigenvectors() * Eigen::Vector2d(ev[0] * std::cos(a), ev[1] * std::sin(a));
        pts.push_back({c2.h + y[0], c2.v + y[1]});
      }
      out.points = pts;
      return out;
    }
  }
  out.points = convexHull(pts);
  return out;
}

Rgb wireColour(WireKind kind) {
  switch (kind) {
    case WireKind::Muscle:
      return {220, 40, 40};
    case WireKind::Tendon:
      return {255, 140, 0};
    case WireKind::Ligament:
      return {40, 90, 220};
  }
  return {0, 0, 0};
}
const Rgb kCartilageColour{30, 160, 60};
const Rgb kBoneColour{232, 220, 190}, kBoneOutline{120, 108, 84};
const Rgb kStickColour{90, 90, 90}, kMarkerColour{150, 60, 170}, kInk{20, 20, 20};
const Rgb kTrialMarkerColour{0, 160, 160};

Rgb shade(Rgb c, double f) {
  auto s = [f](std::uint8_t x) { return static_cast<std::uint8_t>(std::lround(x * f)); };
  return {s(c.r), s(c.g), s(c.b)};
}

/// An experimental marker of the trial drawn over the model (m, in G).
struct TrialMarker {
  std::string model_marker;  ///< the model marker it maps to ("" none)
  Vec3 p_G_m;
};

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
  if (args.has("--markers")) {
    const std::string trial_path = args.get("--markers", "");
    const MarkerTrial trial = readMarkerTrial(trial_path, system, marker_input);
    std::cout << "picture: " << trial.lab_decision << "\n";
    for (const Diagnostic& w : trial.warnings)
      std::cerr << "somato model picture: warning: " << w.str() << "\n";
    const int k = nearestFrame(trial.time_s, pose_time_s);
    for (size_t i = 0; i < trial.labels.size(); ++i) {
      const Vec3 p = trial.xyz_m.block<1, 3>(k, 3 * i).transpose();
      if (p.allFinite()) trial_markers.push_back({trial.model_names[i], p});
    }
    char buf[96];
    std::snprintf(buf, sizeof buf, "; markers of frame %d (t = %.4g s) of ", k, trial.time_s[k]);
    pose_note += buf + trial_path;
  }
  SimTK::State state = system.makeDefaultState();
  system.setCoordinates(state, q);
  system.system().realize(state, SimTK::Stage::Position);
  PoseGeometry pose;
  system.fillPoseGeometry(state, pose);
  std::vector<Mat3> R_GB;
  std::vector<Vec3> p_GB;
  computeBodyPoses(system, state, R_GB, p_GB);
  WirePaths paths(m, t);
  WireKinematicsData path_points(paths);
  computeWireKinematics(paths, pose, path_points);
  // Thin wires on big models, so that the bones stay visible.
  const double muscle_w = wire_width > 0 ? wire_width : paths.size() > 100 ? 1 : 2;
  const double cartilage_w = wire_width > 0 ? wire_width : paths.size() > 100 ? 2 : 3;

  // World-space content, then per view: outlines and polylines in view-plane metres.
  struct ViewContent {
    std::vector<Outline> bones;             // sorted far to near
    std::vector<std::vector<Vec2>> sticks;  // bodies without geometry
    std::vector<Vec2> dots;                 // body origins without geometry
    std::vector<std::vector<Vec2>> wires;   // one per path
    std::vector<Vec2> markers;
    std::vector<std::vector<Vec2>> trial;  // per trial marker: it, then its model marker if any
    double hmin = 1e300, hmax = -1e300, vmin = 1e300, vmax = -1e300;
    double dmin = 1e300, dmax = -1e300;
    void extend(const Vec2& p) {
      hmin = std::min(hmin, p.h), hmax = std::max(hmax, p.h);
      vmin = std::min(vmin, p.v), vmax = std::max(vmax, p.v);
    }
  } content[2];
  for (int vi = 0; vi < 2; ++vi) {
    const View& view = kViews[vi];
    ViewContent& vc = content[vi];
    for (size_t b = 0; b < m.bodies.size(); ++b) {
      const Body& body = m.bodies[b];
      for (const Geometry& g : body.geometry) {
        vc.bones.push_back(shapeOutline(view, g, R_GB[b], p_GB[b]));
        vc.dmin = std::min(vc.dmin, vc.bones.back().depth);
        vc.dmax = std::max(vc.dmax, vc.bones.back().depth);
        for (const Vec2& p : vc.bones.back().points) vc.extend(p);
      }
      if (!body.geometry.empty()) continue;
      const int link = t.findLink(body.name);
      std::vector<Vec2> stick = {project(view, p_GB[b]),
                                 project(view, pose.joint_origin_G_m[link])};
      const int parent = t.links[link].parent;
      if (parent >= 0) stick.push_back(project(view, pose.p_GL_m[parent]));
      for (const Vec2& p : stick) vc.extend(p);
      vc.dots.push_back(stick[0]);
      vc.sticks.push_back(stick);
    }
    std::stable_sort(vc.bones.begin(), vc.bones.end(),
                     [](const Outline& a, const Outline& b) { return a.depth < b.depth; });
    for (int i = 0; i < paths.size(); ++i) {  // the current points (wraps, conditions)
      std::vector<Vec2> line;
      for (int k = 0; k < path_points.point_count[i]; ++k) {
        line.push_back(project(view, path_points.point_G_m[paths.pointOffset(i) + k]));
        vc.extend(line.back());
      }
      vc.wires.push_back(line);
    }
    for (const Marker& mk : m.markers) {
      const int b = m.findBody(mk.body);
      vc.markers.push_back(project(view, p_GB[b] + R_GB[b] * mk.position_m));
      vc.extend(vc.markers.back());
    }
    for (const TrialMarker& tm : trial_markers) {
      vc.trial.push_back({project(view, tm.p_G_m)});
      vc.extend(vc.trial.back()[0]);
      const int i = tm.model_marker.empty() ? -1 : m.findMarker(tm.model_marker);
      if (i >= 0) vc.trial.back().push_back(vc.markers[i]);
    }
    if (vc.hmin > vc.hmax) vc.hmin = -0.1, vc.hmax = 0.1, vc.vmin = -0.1, vc.vmax = 0.1;
  }

  // Layout: one scale (px/m) for both views, fitted to the common vertical extent.
  const int margin = 30, title_h = 44, label_h = 22, legend_h = 30;
  const double vmin = std::min(content[0].vmin, content[1].vmin);
  const double vmax = std::max(content[0].vmax, content[1].vmax);
  double scale = (height - 2 * margin) / std::max(vmax - vmin, 1e-3);
  for (const ViewContent& vc : content)  // keep each view at most 2 x height wide
    scale = std::min(scale, (2.0 * height - 2 * margin) / std::max(vc.hmax - vc.hmin, 1e-3));
  int panel_w[2];
  for (int vi = 0; vi < 2; ++vi)
    panel_w[vi] =
        std::max(240, static_cast<int>(std::ceil((content[vi].hmax - content[vi].hmin) * scale)) +
                          2 * margin);
  const int width = panel_w[0] + panel_w[1];
  const int total_h = title_h + label_h + height + legend_h;
  Canvas canvas(width, total_h);

  const std::string title = args.get("--title", "somato model '" + m.name + "' - " + pose_note);
  canvas.text(10, 10, title, kInk, Canvas::textWidth(title, 2) + 20 <= width ? 2 : 1);
  char scale_note[96];
  std::snprintf(scale_note, sizeof scale_note,
                "%zu bodies, %zu wires, %zu cartilages, %zu markers; 10 cm = %.0f px",
                m.bodies.size(), m.wires.size(), m.cartilages.size(), m.markers.size(),
                0.1 * scale);
  canvas.text(10, 30, scale_note, kInk, 1);

  for (int vi = 0; vi < 2; ++vi) {
    const ViewContent& vc = content[vi];
    const double x0 = vi == 0 ? 0 : panel_w[0];
    const double content_w = (vc.hmax - vc.hmin) * scale;
    const double left = x0 + (panel_w[vi] - content_w) / 2;
    const double top = title_h + label_h + margin;
    auto px = [&](const Vec2& p) {
      return Point2{left + (p.h - vc.hmin) * scale, top + (vmax - p.v) * scale};
    };
    auto pxs = [&](const std::vector<Vec2>& ps) {
      std::vector<Point2> out;
      out.reserve(ps.size());
      for (const Vec2& p : ps) out.push_back(px(p));
      return out;
    };
    if (vi == 1) canvas.line(x0, title_h, x0, total_h - legend_h, {200, 200, 200}, 1);
    canvas.text(x0 + 10, title_h + 4, kViews[vi].label, kInk, 1);
    canvas.text(x0 + 6, top + height / 2.0 - margin, kViews[vi].left_mark, {120, 120, 120}, 1);
    canvas.text(x0 + panel_w[vi] - 6 - Canvas::textWidth(kViews[vi].right_mark),
                top + height / 2.0 - margin, kViews[vi].right_mark, {120, 120, 120}, 1);
    // Bones far to near, the far ones a little darker.
    for (const Outline& o : vc.bones) {
      const double f =
          vc.dmax > vc.dmin ? 0.78 + 0.22 * (o.depth - vc.dmin) / (vc.dmax - vc.dmin) : 1.0;
      canvas.fillPolygon(pxs(o.points), shade(kBoneColour, f), 1, kBoneOutline);
    }
    for (const auto& s : vc.sticks) canvas.polyline(pxs(s), kStickColour, 2);
    for (const Vec2& d : vc.dots) {
      const Point2 p = px(d);
      canvas.fillCircle(p.x, p.y, 4, kStickColour);
    }
    for (int i = 0; i < static_cast<int>(vc.wires.size()); ++i) {
      const int nw = static_cast<int>(m.wires.size());
      const Rgb colour = i < nw ? wireColour(m.wires[i].kind) : kCartilageColour;
      canvas.polyline(pxs(vc.wires[i]), colour, i < nw ? muscle_w : cartilage_w);
    }
    for (const Vec2& mk : vc.markers) {
      const Point2 p = px(mk);
      canvas.fillCircle(p.x, p.y, 3, kMarkerColour);
    }
    for (const std::vector<Vec2>& tm : vc.trial) {
      const Point2 p = px(tm[0]);
      if (tm.size() > 1) canvas.line(p.x, p.y, px(tm[1]).x, px(tm[1]).y, kTrialMarkerColour, 1);
      canvas.fillCircle(p.x, p.y, 4, kTrialMarkerColour);
    }
  }
  // Legend.
  const double ly = total_h - legend_h / 2.0;
  double lx = 10;
  std::vector<std::pair<const char*, Rgb>> legend = {{"muscle", wireColour(WireKind::Muscle)},
                                                     {"tendon", wireColour(WireKind::Tendon)},
                                                     {"ligament", wireColour(WireKind::Ligament)},
                                                     {"cartilage", kCartilageColour},
                                                     {"marker", kMarkerColour}};
  if (!trial_markers.empty()) legend.push_back({"trial marker", kTrialMarkerColour});
  for (const auto& [name, colour] : legend) {
    canvas.line(lx, ly, lx + 24, ly, colour, 3);
    canvas.text(lx + 30, ly - 3.5, name, kInk, 1);
    lx += 40 + Canvas::textWidth(name) + 16;
  }

  if (ext == ".png")
    canvas.writePng(out);
  else
    canvas.writeSvg(out);
  std::cout << "picture: " << m.bodies.size() << " bodies, " << paths.size() << " paths -> " << out
            << " (" << width << " x " << total_h << " px)\n";
  return 0;
}

}  // namespace somato::cli
