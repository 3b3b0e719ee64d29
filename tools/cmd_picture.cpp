// somato picture --model M --results DIR [--frame K | --time S] [--quantity tension|fraction]
//                --out F.png|F.svg [--markers T.trc] ...
// The paper's Figure 13: the front and side views of the model in a frame of a
// `somato distribute` result, muscles coloured yellow -> red by tension (or T / F_max), passive
// wires light -> dark blue, cartilages green, with colour bars and the ten most loaded muscles
// (docs/pictures.md). The results' reading is shared with `somato view` (results_input.h).
#include "cli.h"
#include "picture/model_views.h"
#include "results_input.h"

#include <somato/core/model/model_xml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <numeric>

namespace somato::cli {

namespace {

const Rgb kPassiveLight{198, 219, 239}, kPassiveDark{8, 48, 107};
const Rgb kCartilageGreen{30, 160, 60}, kNoValueGrey{150, 150, 150};
const Rgb kPictureInk{20, 20, 20};

const char* kResultsPictureUsage =
    "usage: somato picture --model M.xml --results DIR [--frame K | --time S]\n"
    "                      [--quantity tension|fraction] [--method NAME] --out F.png|F.svg\n"
    "                      [--markers T.trc|T.c3d [--marker-map MAP] [--strip-prefix]\n"
    "                       [--lab-up AXIS] [--lab-forward AXIS]] [--height PX] [--title TEXT]\n"
    "  One frame of a `somato distribute --out DIR` result drawn as the paper's Figure 13:\n"
    "  front and side views of the model in the frame's pose (DIR/pose.sto), muscles coloured\n"
    "  yellow -> red by tension (N; --quantity fraction: T / F_max, F_max the muscle's\n"
    "  max_isometric_force), tendons and ligaments light -> dark blue by tension (N),\n"
    "  cartilages green; colour bars with their scale, and the ten most loaded muscles\n"
    "  numbered on the front view. --frame K (0-based, default 0) or --time S (s; the\n"
    "  nearest frame). --method NAME reads DIR/tensions_NAME.sto (results of --compare).\n"
    "  --markers: experimental markers of the trial frame nearest in time, as for\n"
    "  `somato model picture`:\n";

}  // namespace

Rgb muscleRamp(double f) {
  if (!std::isfinite(f)) return kNoValueGrey;
  f = std::clamp(f, 0.0, 1.0);
  // Yellow (255, 230, 0) -> orange (255, 140, 0) -> red (200, 0, 0).
  auto lerp = [](double a, double b, double s) {
    return static_cast<std::uint8_t>(std::lround(a + (b - a) * s));
  };
  if (f <= 0.5) return {255, lerp(230, 140, 2 * f), 0};
  return {lerp(255, 200, 2 * f - 1), lerp(140, 0, 2 * f - 1), 0};
}

Rgb passiveRamp(double f) {
  if (!std::isfinite(f)) return kNoValueGrey;
  f = std::clamp(f, 0.0, 1.0);
  auto lerp = [f](std::uint8_t a, std::uint8_t b) {
    return static_cast<std::uint8_t>(std::lround(a + (double(b) - a) * f));
  };
  return {lerp(kPassiveLight.r, kPassiveDark.r), lerp(kPassiveLight.g, kPassiveDark.g),
          lerp(kPassiveLight.b, kPassiveDark.b)};
}

namespace {

// A vertical colour bar at (x, y), 18 x h px, value 0 at the bottom and vmax at the top,
// with five tick labels; `title` above it.
void colourBar(Canvas& c, double x, double y, double h, const std::string& title, double vmax,
               Rgb (*ramp)(double)) {
  c.text(x, y - 14, title, kPictureInk, 1);
  const int steps = 40;
  for (int k = 0; k < steps; ++k) {
    const double y0 = y + h - (k + 1) * h / steps, y1 = y + h - k * h / steps;
    c.fillPolygon({{x, y0}, {x + 18, y0}, {x + 18, y1}, {x, y1}}, ramp((k + 0.5) / steps));
  }
  c.polyline({{x, y}, {x + 18, y}, {x + 18, y + h}, {x, y + h}, {x, y}}, kPictureInk, 1);
  for (int k = 0; k <= 4; ++k) {
    const double ty = y + h - k * h / 4;
    c.line(x + 18, ty, x + 23, ty, kPictureInk, 1);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", vmax * k / 4);
    c.text(x + 27, ty - 3.5, buf, kPictureInk, 1);
  }
}

}  // namespace

int runResultsPicture(int argc, char** argv) {
  std::vector<std::string> names = {"--model",  "--results", "--frame",  "--time",  "--quantity",
                                    "--method", "--out",     "--height", "--title", "--markers"};
  for (const std::string& o : markerInputOptionNames("--marker-map")) names.push_back(o);
  const std::string usage = std::string(kResultsPictureUsage) + markerInputHelp("--marker-map");
  Args args(argc, argv, 2, names, markerInputFlagNames(), usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const MarkerInputOptions marker_input = markerInputOptionsFromArgs(args, "--marker-map");
  if (!args.has("--markers"))
    for (const std::string& o : markerInputOptionNames("--marker-map"))
      if (args.has(o)) throw UsageError(o + " needs --markers");
  const std::string model_path = args.required("--model"), out = args.required("--out");
  const std::string dir = args.required("--results");
  const std::string ext = out.size() >= 4 ? out.substr(out.size() - 4) : "";
  if (ext != ".png" && ext != ".svg")
    throw UsageError("--out '" + out + "' must end in .png or .svg");
  const int height = args.integer("--height", 700);
  if (height < 100 || height > 8000) throw UsageError("--height must be in 100..8000 px");
  const std::string quantity = args.get("--quantity", "tension");
  if (quantity != "tension" && quantity != "fraction")
    throw UsageError("--quantity '" + quantity + "': expected tension or fraction");
  if (args.has("--frame") && args.has("--time"))
    throw UsageError("give --frame or --time, not both");

  Model loaded = loadModel(model_path);
  if (args.has("--markers")) addMarkerMapMarkers(loaded, marker_input);
  SomatoSystem system(std::move(loaded));
  const Model& m = system.model();
  const DistributeResults res = readDistributeResults(dir, args.get("--method", ""), system);
  const int frame = args.has("--time") ? res.frameAtTime(args.number("--time", 0))
                                       : res.checkFrame(args.integer("--frame", 0));
  const Eigen::VectorXd q = res.q.row(frame).transpose();
  const Eigen::VectorXd T = res.T_N.row(frame).transpose();
  const int nw = static_cast<int>(m.wires.size()), np = static_cast<int>(T.size());

  // The muscles' values (N or T / F_max) and the passive wires' tensions (N).
  Eigen::VectorXd value = T;
  if (quantity == "fraction")
    for (int i = 0; i < nw; ++i) {
      const Wire& w = m.wires[i];
      if (w.kind != WireKind::Muscle) continue;
      if (!w.max_isometric_force_N || !(*w.max_isometric_force_N > 0))
        throw InputError({{model_path, w.where.line, "wire", w.name,
                           "--quantity fraction needs the muscle's max_isometric_force (> 0 N)"}});
      value[i] = T[i] / *w.max_isometric_force_N;
    }
  double muscle_max = 0, passive_max = 0;
  for (int i = 0; i < nw; ++i) {
    if (!std::isfinite(value[i])) continue;
    double& mx = m.wires[i].kind == WireKind::Muscle ? muscle_max : passive_max;
    mx = std::max(mx, value[i]);
  }
  ModelViewsStyle style;
  kindStyle(m, 0, style);
  for (int i = 0; i < nw; ++i) {
    const bool muscle = m.wires[i].kind == WireKind::Muscle;
    const double vmax = muscle ? muscle_max : passive_max;
    const double f = vmax > 0 ? value[i] / vmax : 0.0;
    style.path_colour[i] = muscle ? muscleRamp(f) : passiveRamp(f);
  }
  for (int i = nw; i < np; ++i) style.path_colour[i] = kCartilageGreen;
  // Low values first, so that the loaded wires lie on top.
  style.path_order.resize(np);
  std::iota(style.path_order.begin(), style.path_order.end(), 0);
  std::stable_sort(style.path_order.begin(), style.path_order.end(), [&](int a, int b) {
    const double va = a < nw && std::isfinite(value[a]) ? value[a] : -1;
    const double vb = b < nw && std::isfinite(value[b]) ? value[b] : -1;
    const bool ca = a >= nw, cb = b >= nw;  // cartilages first (under the wires)
    if (ca != cb) return ca;
    return va < vb;
  });
  std::vector<int> top;  // the ten most loaded muscles
  for (int i = 0; i < nw; ++i)
    if (m.wires[i].kind == WireKind::Muscle && std::isfinite(value[i]) && value[i] > 0)
      top.push_back(i);
  std::stable_sort(top.begin(), top.end(), [&](int a, int b) { return value[a] > value[b]; });
  if (top.size() > 10) top.resize(10);

  char note[96];
  std::snprintf(note, sizeof note, " frame %d (t = %.4g s) of %d", frame, res.time_s[frame],
                static_cast<int>(res.time_s.size()));
  std::string marker_note;  // "; markers of frame ..." with --markers
  std::vector<TrialMarker> trial_markers;
  if (args.has("--markers"))
    trial_markers = readTrialMarkers(args.get("--markers", ""), system, marker_input,
                                     res.time_s[frame], "somato picture", marker_note);
  style.title = args.get("--title", "somato '" + m.name + "' - " + res.tensions_file + note);
  if (!marker_note.empty()) style.note = marker_note.substr(2) + "; ";
  style.legend = {{"cartilage", kCartilageGreen}, {"marker", {150, 60, 170}}};
  style.height_px = height;
  style.right_panel_px = 300;
  ModelViews views = drawModelViews(system, q, trial_markers, style);
  Canvas& c = views.canvas;

  // Numbers on the ten muscles (front view), their names and values in the panel.
  const std::string unit = quantity == "fraction" ? "" : " N";
  for (size_t k = 0; k < top.size(); ++k) {
    const Point2 p = views.path_middle_px[0][top[k]];
    const std::string label = std::to_string(k + 1);
    const double w = Canvas::textWidth(label) + 2;
    c.fillPolygon(
        {{p.x + 3, p.y - 5}, {p.x + 3 + w, p.y - 5}, {p.x + 3 + w, p.y + 5}, {p.x + 3, p.y + 5}},
        {255, 255, 255}, 1, kPictureInk);
    c.text(p.x + 4, p.y - 3.5, label, kPictureInk, 1);
  }
  const double x = views.views_width_px + 16;
  double y = views.views_top_px + 16;
  const double bar_h = std::min(200.0, (height - 60) / 4.0);
  colourBar(c, x, y, bar_h, quantity == "fraction" ? "muscle T/Fmax (1)" : "muscle tension (N)",
            muscle_max, muscleRamp);
  y += bar_h + 36;
  colourBar(c, x, y, bar_h, "tendon, ligament tension (N)", passive_max, passiveRamp);
  y += bar_h + 30;
  c.text(x, y, "most loaded muscles", kPictureInk, 1);
  y += 14;
  for (size_t k = 0; k < top.size(); ++k, y += 12) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%zu ", k + 1);
    char val[48];
    std::snprintf(val, sizeof val, " %.4g%s", value[top[k]], unit.c_str());
    c.text(x, y, buf + m.wires[top[k]].name + val, kPictureInk, 1);
  }
  if (top.empty()) c.text(x, y, "(no muscle carries tension)", kPictureInk, 1);

  if (ext == ".png")
    c.writePng(out);
  else
    c.writeSvg(out);
  std::cout << "picture: frame " << frame << " (t = " << res.time_s[frame] << " s), "
            << (top.empty() ? std::string("no loaded muscle")
                            : "most loaded " + m.wires[top[0]].name)
            << " -> " << out << " (" << c.width() << " x " << c.height() << " px)\n";
  return 0;
}

}  // namespace somato::cli
