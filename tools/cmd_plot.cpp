// somato plot --sto F.sto[,G.sto...] --columns a,b,... --out P.svg|P.png [--title T] ...
// Line plots of .sto columns over time (tools/picture's canvas: the same picture as SVG and PNG).
#include "cli.h"
#include "picture/picture.h"

#include <somato/core/io/table.h>
#include <somato/core/io/text.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>

namespace somato::cli {
namespace {

/// A "nice" tick step (1, 2 or 5 x 10^k) for a range of `span` with about `target` ticks.
double tickStep(double span, int target) {
  const double raw = span / std::max(target, 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

std::string tickLabel(double v) {
  std::ostringstream os;
  os << std::setprecision(4) << (std::abs(v) < 1e-12 ? 0.0 : v);
  return os.str();
}

struct Series {
  std::string label;
  const Eigen::VectorXd* time = nullptr;
  Eigen::VectorXd values;
};

}  // namespace

int runPlot(int argc, char** argv) {
  const std::string usage =
      "usage: somato plot --sto F.sto[,G.sto,...] --columns a,b,... --out P.svg|P.png\n"
      "         [--title T] [--ylabel Y] [--scale S] [--labels l1,l2,...]\n"
      "         [--width PX] [--height PX] [--time FROM:TO]\n"
      "  Line plot over time of the named columns: each column is looked up in the given\n"
      "  files in order (with several files, 'file#column' picks file number file, from\n"
      "  1). --scale multiplies every value (e.g. 1/body weight); --labels renames the\n"
      "  legend entries. --time: only the samples with FROM <= t <= TO (s). Writes SVG or\n"
      "  PNG by the extension of --out.\n";
  Args args(argc, argv, 2,
            {"--sto", "--columns", "--out", "--title", "--ylabel", "--scale", "--width", "--height",
             "--labels", "--time"},
            {}, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::vector<std::string> files = text::split(args.required("--sto"), ',');
  const std::vector<std::string> columns = text::split(args.required("--columns"), ',');
  const std::string out = args.required("--out");
  const double scale = args.number("--scale", 1.0);
  const int width = args.integer("--width", 900), height = args.integer("--height", 420);
  if (width < 200 || height < 150 || width > 8000 || height > 8000)
    throw UsageError("--width and --height must be 200..8000 and 150..8000 px");
  std::vector<std::string> labels =
      args.has("--labels") ? text::split(args.get("--labels", ""), ',') : columns;
  if (labels.size() != columns.size())
    throw UsageError("--labels needs one label per column (" + std::to_string(columns.size()) +
                     ")");
  std::vector<Table> tables;
  for (const std::string& f : files) tables.push_back(readSto(f));
  std::vector<Series> series;
  for (std::size_t k = 0; k < columns.size(); ++k) {
    std::string name = columns[k];
    int file = -1;
    const std::size_t hash = name.find('#');
    if (hash != std::string::npos) {
      file = std::stoi(name.substr(0, hash)) - 1;
      name = name.substr(hash + 1);
      if (file < 0 || file >= static_cast<int>(tables.size()))
        throw UsageError("column '" + columns[k] + "': no file number " + std::to_string(file + 1));
    }
    int t = -1, c = -1;
    for (int i = 0; i < static_cast<int>(tables.size()); ++i) {
      if (file >= 0 && i != file) continue;
      c = tables[i].findColumn(name);
      if (c >= 0) {
        t = i;
        break;
      }
    }
    if (t < 0) throw UsageError("column '" + columns[k] + "' is in none of the --sto files");
    series.push_back({labels[k], &tables[t].time_s, tables[t].data.col(c) * scale});
  }
  if (args.has("--time")) {  // samples outside the window become gaps
    const std::string w = args.get("--time", "");
    const std::vector<std::string> ends = text::split(w, ':');
    double from = 0, to = 0;
    if (ends.size() != 2 || !parseDouble(ends[0], from) || !parseDouble(ends[1], to) ||
        !std::isfinite(from) || !std::isfinite(to) || !(to > from))
      throw UsageError("--time '" + w + "': expected FROM:TO in seconds with FROM < TO");
    for (Series& s : series)
      for (Eigen::Index i = 0; i < s.values.size(); ++i)
        if ((*s.time)[i] < from || (*s.time)[i] > to)
          s.values[i] = std::numeric_limits<double>::quiet_NaN();
  }
  // Ranges (finite values only).
  double t0 = std::numeric_limits<double>::infinity(), t1 = -t0, y0 = t0, y1 = -t0;
  for (const Series& s : series)
    for (Eigen::Index i = 0; i < s.values.size(); ++i)
      if (std::isfinite(s.values[i])) {
        t0 = std::min(t0, (*s.time)[i]);
        t1 = std::max(t1, (*s.time)[i]);
        y0 = std::min(y0, s.values[i]);
        y1 = std::max(y1, s.values[i]);
      }
  if (!(t1 > t0)) throw UsageError("nothing to plot: the columns have no finite values");
  if (!(y1 > y0)) {
    y0 -= 1;
    y1 += 1;
  }
  const double ystep = tickStep(y1 - y0, 6), tstep = tickStep(t1 - t0, 8);
  y0 = std::floor(y0 / ystep) * ystep;
  y1 = std::ceil(y1 / ystep) * ystep;
  // Layout: plot area with margins for ticks, title and legend.
  const double left = 70, right = 20, top = 36, bottom = 60;
  const double pw = width - left - right, ph = height - top - bottom;
  auto X = [&](double t) { return left + (t - t0) / (t1 - t0) * pw; };
  auto Y = [&](double y) { return top + (y1 - y) / (y1 - y0) * ph; };
  Canvas canvas(width, height);
  const Rgb grid{225, 225, 225}, ink{40, 40, 40};
  for (double y = y0; y <= y1 + 1e-9 * ystep; y += ystep) {
    canvas.line(left, Y(y), left + pw, Y(y), grid, 1);
    const std::string s = tickLabel(y);
    canvas.text(left - 6 - Canvas::textWidth(s, 1), Y(y) - 4, s, ink, 1);
  }
  for (double t = std::ceil(t0 / tstep) * tstep; t <= t1 + 1e-9 * tstep; t += tstep) {
    canvas.line(X(t), top, X(t), top + ph, grid, 1);
    const std::string s = tickLabel(t);
    canvas.text(X(t) - Canvas::textWidth(s, 1) / 2.0, top + ph + 6, s, ink, 1);
  }
  canvas.line(left, top, left, top + ph, ink, 1);
  canvas.line(left, top + ph, left + pw, top + ph, ink, 1);
  canvas.text(left + pw / 2 - Canvas::textWidth("time (s)", 1) / 2.0, top + ph + 20, "time (s)",
              ink, 1);
  if (args.has("--ylabel")) canvas.text(4, 6, args.get("--ylabel", ""), ink, 1);
  if (args.has("--title"))
    canvas.text(left + pw / 2 - Canvas::textWidth(args.get("--title", ""), 2) / 2.0, 4,
                args.get("--title", ""), ink, 2);
  static const Rgb palette[] = {{31, 119, 180},  {214, 39, 40}, {44, 160, 44},   {255, 127, 14},
                                {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127},
                                {188, 189, 34},  {23, 190, 207}};
  double legend_x = left;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Rgb color = palette[k % (sizeof(palette) / sizeof(palette[0]))];
    std::vector<Point2> line;
    auto flush = [&] {
      if (line.size() > 1) canvas.polyline(line, color, 1.5);
      line.clear();
    };
    for (Eigen::Index i = 0; i < series[k].values.size(); ++i) {
      if (!std::isfinite(series[k].values[i])) {  // gaps stay gaps
        flush();
        continue;
      }
      line.push_back({X((*series[k].time)[i]), Y(series[k].values[i])});
    }
    flush();
    canvas.line(legend_x, height - 14, legend_x + 18, height - 14, color, 3);
    canvas.text(legend_x + 22, height - 18, series[k].label, ink, 1);
    legend_x += 34 + Canvas::textWidth(series[k].label, 1);
  }
  const bool png = out.size() > 4 && text::lower(out.substr(out.size() - 4)) == ".png";
  if (png)
    canvas.writePng(out);
  else
    canvas.writeSvg(out);
  std::cout << "plot: " << series.size() << " series -> " << out << "\n";
  return 0;
}

}  // namespace somato::cli
