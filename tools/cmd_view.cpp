// somato view --model M --results DIR --out V.html [--max-frames N] [--method NAME]
// One self-contained HTML file (no network, no library) that plays a `somato distribute`
// result in 3-D: bones and wires per frame, wires coloured by tension (docs/pictures.md).
// The world positions are computed here per embedded frame (the pose of DIR/pose.sto, wire
// points through PoseGeometry, lengths by computeWireLengths) and embedded as JSON; the page
// (viewer_page.cpp) only projects and draws them.
#include <somato/core/io/files.h>
#include "cli.h"
#include "picture/model_views.h"
#include "results_input.h"

#include <somato/core/model/model_xml.h>
#include <somato/core/paths/wire_kinematics.h>
#include <somato/plugin/kinematics/moment_arms.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

namespace somato::cli {

const std::string& viewerPage();  // viewer_page.cpp

namespace {

const char* kViewUsage =
    "usage: somato view --model M.xml --results DIR --out V.html [--max-frames N]\n"
    "                   [--method NAME]\n"
    "  A 3-D player of a `somato distribute --out DIR` result in one HTML file (the data\n"
    "  embedded, no network): bones and wires of every frame, wires coloured by tension\n"
    "  (muscles yellow -> red, tendons and ligaments light -> dark blue, cartilages green),\n"
    "  a time slider, play/pause, orbit (drag) and zoom (wheel), a click on a wire shows its\n"
    "  name and its tension and length curves; filters by kind and region. At most N frames\n"
    "  are embedded (default 200, at most 5000): every k-th frame, k = ceil(frames / N).\n"
    "  --method NAME reads DIR/tensions_NAME.sto (results of --compare).\n";

// Appends v to a JSON text with `digits` significant digits (positions: 5, 0.01 mm on a 1 m
// model; tensions and lengths: 7), null if not finite.
void num(std::string& s, double v, int digits = 5) {
  if (!std::isfinite(v)) {
    s += "null";
    return;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  s += buf;
}

std::string quoted(const std::string& t) {
  std::string s = "\"";
  for (char c : t) {
    if (c == '"' || c == '\\') s += '\\';
    if (c == '<') {
      s += "\\u003c";  // never "</script>" inside the page
      continue;
    }
    if (static_cast<unsigned char>(c) < 0x20) continue;
    s += c;
  }
  return s + "\"";
}

// Points of a display shape in its body's frame (m) whose convex hull, seen from any
// direction, outlines the shape: the 26 directions of a cube's faces, edges and corners on a
// sphere or ellipsoid, two such spheres for a capsule, two 16-gons for a cylinder, a box's
// corners.
std::vector<Vec3> shapePoints(const Geometry& g) {
  std::vector<Vec3> local;
  auto ball = [&](const Vec3& centre, const Vec3& axes) {
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        for (int k = -1; k <= 1; ++k)
          if (i || j || k) {
            const Vec3 d = Vec3(i, j, k).normalized();
            local.push_back(centre + d.cwiseProduct(axes));
          }
  };
  const double r = g.size_m[0];
  switch (g.shape) {
    case Geometry::Shape::Sphere:
      ball(Vec3::Zero(), Vec3(r, r, r));
      break;
    case Geometry::Shape::Ellipsoid:
      ball(Vec3::Zero(), g.size_m);
      break;
    case Geometry::Shape::Capsule:
      ball(Vec3(0, g.size_m[1], 0), Vec3(r, r, r));
      ball(Vec3(0, -g.size_m[1], 0), Vec3(r, r, r));
      break;
    case Geometry::Shape::Cylinder:
      for (int end = -1; end <= 1; end += 2)
        for (int k = 0; k < 16; ++k)
          local.push_back(
              Vec3(r * std::cos(M_PI * k / 8), end * g.size_m[1], r * std::sin(M_PI * k / 8)));
      break;
    case Geometry::Shape::Box:
      for (int i = 0; i < 8; ++i)
        local.push_back(Vec3((i & 1 ? 1 : -1) * g.size_m[0], (i & 2 ? 1 : -1) * g.size_m[1],
                             (i & 4 ? 1 : -1) * g.size_m[2]));
      break;
  }
  const Mat3 R = rotationFromVector(g.pose.rotation_rad);
  for (Vec3& p : local) p = g.pose.position_m + R * p;
  return local;
}

const char* kindName(WireKind k) {
  switch (k) {
    case WireKind::Muscle:
      return "muscle";
    case WireKind::Tendon:
      return "tendon";
    case WireKind::Ligament:
      return "ligament";
  }
  return "";
}

}  // namespace

int runView(int argc, char** argv) {
  Args args(argc, argv, 2, {"--model", "--results", "--out", "--max-frames", "--method"}, {},
            kViewUsage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::string model_path = args.required("--model"), dir = args.required("--results");
  const std::string out = args.required("--out");
  if (out.size() < 5 || out.substr(out.size() - 5) != ".html")
    throw UsageError("--out '" + out + "' must end in .html");
  const int max_frames = args.integer("--max-frames", 200);
  if (max_frames < 1 || max_frames > 5000) throw UsageError("--max-frames must be in 1..5000");

  SomatoSystem system(loadModel(model_path));
  const Model& m = system.model();
  const Topology& t = system.topology();
  const DistributeResults res = readDistributeResults(dir, args.get("--method", ""), system);
  const int nframes = static_cast<int>(res.time_s.size());
  const int stride = (nframes + max_frames - 1) / max_frames;
  WirePaths paths(m, t);
  const int np = paths.size(), nw = static_cast<int>(m.wires.size());

  std::string js = "{\"model\":" + quoted(m.name) + ",\"source\":" + quoted(res.tensions_file) +
                   ",\"stride\":" + std::to_string(stride) +
                   ",\"frames_in_file\":" + std::to_string(nframes) + ",\"paths\":[";
  for (int i = 0; i < np; ++i) {
    const bool wire = i < nw;
    const std::string& first = wire ? m.wires[i].points.front().body : m.cartilages[i - nw].a.body;
    std::string reg = regionOfPoint(m, first);
    if (reg.empty() && wire && m.wires[i].points.size() > 1)
      reg = regionOfPoint(m, m.wires[i].points[1].body);
    if (reg.empty() && !wire) reg = regionOfPoint(m, m.cartilages[i - nw].b.body);
    js += std::string(i ? "," : "") + "{\"name\":" + quoted(paths.names()[i]) + ",\"kind\":\"" +
          (wire ? kindName(m.wires[i].kind) : "cartilage") +
          "\",\"region\":" + quoted(reg.empty() ? "(ground)" : reg) +
          ",\"n\":" + std::to_string(paths.points(i).size()) + "}";
  }
  js += "],\"shapes\":[";
  bool first_shape = true;
  for (size_t b = 0; b < m.bodies.size(); ++b)
    for (const Geometry& g : m.bodies[b].geometry) {
      js += std::string(first_shape ? "" : ",") + "{\"body\":" + std::to_string(b) + ",\"p\":[";
      first_shape = false;
      bool first = true;
      for (const Vec3& p : shapePoints(g))
        for (int k = 0; k < 3; ++k) {
          if (!first) js += ',';
          first = false;
          num(js, p[k]);
        }
      js += "]}";
    }
  std::string time = "[", bodies = "[", points = "[", tension = "[", length = "[";
  SimTK::State state = system.makeDefaultState();
  PoseGeometry pose;
  std::vector<Mat3> R_GB;
  std::vector<Vec3> p_GB;
  Eigen::VectorXd l(np);
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (int f = 0, e = 0; f < nframes; f += stride, ++e) {
    system.setCoordinates(state, res.q.row(f).transpose());
    system.system().realize(state, SimTK::Stage::Position);
    system.fillPoseGeometry(state, pose);
    computeBodyPoses(system, state, R_GB, p_GB);
    computeWireLengths(paths, pose, l);
    const char* sep = e ? "," : "";
    time += sep;
    num(time, res.time_s[f]);
    bodies += std::string(sep) + "[";
    for (size_t b = 0; b < R_GB.size(); ++b) {
      for (int k = 0; k < 12; ++k) {
        if (b || k) bodies += ',';
        num(bodies, k < 9 ? R_GB[b](k / 3, k % 3) : p_GB[b][k - 9]);
      }
      if (e == 0) lo = lo.cwiseMin(p_GB[b]), hi = hi.cwiseMax(p_GB[b]);
    }
    bodies += "]";
    points += std::string(sep) + "[";
    bool first = true;
    for (int i = 0; i < np; ++i)
      for (const WirePaths::Point& pt : paths.points(i)) {
        const Vec3 p = pose.pointInGround(pt.link, pt.p_L_m);
        if (e == 0) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
        for (int k = 0; k < 3; ++k) {
          if (!first) points += ',';
          first = false;
          num(points, p[k]);
        }
      }
    points += "]";
    tension += std::string(sep) + "[";
    length += std::string(sep) + "[";
    for (int i = 0; i < np; ++i) {
      if (i) tension += ',', length += ',';
      num(tension, res.T_N(f, i), 7);
      num(length, l[i], 7);
    }
    tension += "]";
    length += "]";
  }
  const Vec3 centre = 0.5 * (lo + hi);
  js += "],\"time\":" + time + "],\"bodies\":" + bodies + "],\"points\":" + points +
        "],\"tension\":" + tension + "],\"length\":" + length + "],\"centre\":[";
  for (int k = 0; k < 3; ++k) {
    if (k) js += ',';
    num(js, centre[k]);
  }
  js += "],\"size\":";
  num(js, std::max((hi - lo).maxCoeff(), 0.05));
  js += "}";

  std::string page = viewerPage();
  const size_t at = page.find("DATA_JSON");
  page.replace(at, 9, js);
  writeFileAtomically(out, page);
  const int embedded = (nframes + stride - 1) / stride;
  std::cout << "view: " << embedded << " of " << nframes << " frames, " << np << " paths, "
            << m.bodies.size() << " bodies -> " << out << " (" << page.size() / 1024 << " KiB)\n";
  return 0;
}

}  // namespace somato::cli
