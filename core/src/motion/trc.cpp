// OpenSim .trc marker files (somato/core/motion/trc.h).
#include <somato/core/io/files.h>
#include <somato/core/motion/trc.h>

#include <somato/core/io/table.h>  // parseDouble
#include <somato/core/io/text.h>
#include <somato/core/motion/c3d.h>  // lengthUnitToMetres

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace somato {

namespace {

// A marker coordinate beyond this (file units) is corrupt data (docs/motion-capture.md,
// "Plausibility checks").
constexpr double kMaxPlausibleCoordinate = 1e8;


/// Fields separated by tabs (empty fields kept) or, in a line without tabs, by spaces.
std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  if (line.find('\t') != std::string::npos) {
    std::size_t i = 0;
    while (true) {
      const std::size_t j = line.find('\t', i);
      out.emplace_back(
          text::trim(std::string_view(line).substr(i, j == std::string::npos ? j : j - i)));
      if (j == std::string::npos) break;
      i = j + 1;
    }
  } else {
    for (const std::string_view f : text::splitWhitespace(line)) out.emplace_back(f);
  }
  return out;
}

}  // namespace

int TrcFile::findMarker(const std::string& marker) const {
  for (std::size_t i = 0; i < marker_names.size(); ++i)
    if (marker_names[i] == marker) return static_cast<int>(i);
  return -1;
}

TrcFile parseTrc(const std::string& text, const std::string& file) {
  std::vector<std::string> lines;
  {
    std::size_t i = 0;
    while (i < text.size()) {
      std::size_t j = text.find('\n', i);
      if (j == std::string::npos) j = text.size();
      std::string l = text.substr(i, j - i);
      if (!l.empty() && l.back() == '\r') l.pop_back();
      lines.push_back(l);
      i = j + 1;
    }
  }
  std::vector<Diagnostic> problems;
  auto problem = [&](int line, const std::string& element, const std::string& msg) {
    problems.push_back({file, line, element, "", msg});
  };
  auto raise = [&]() { throw InputError(problems); };
  if (lines.size() < 5) {
    problem(static_cast<int>(lines.size()), "header",
            "a .trc file needs 5 header lines (PathFileType, keys, values, marker names, "
            "X/Y/Z labels); found " +
                std::to_string(lines.size()) + " lines");
    raise();
  }
  TrcFile out;
  {
    const std::vector<std::string> f = splitFields(lines[0]);
    if (f.empty() || f[0] != "PathFileType") {
      problem(1, "header", "line 1 must start with 'PathFileType'");
      raise();
    }
    if (f.size() >= 4) out.name = f[3];
  }
  const std::vector<std::string> keys = splitFields(lines[1]);
  const std::vector<std::string> values = splitFields(lines[2]);
  int num_frames = -1, num_markers = -1;
  for (std::size_t k = 0; k < keys.size(); ++k) {
    if (keys[k].empty()) continue;
    if (k >= values.size()) {
      problem(3, "header", "no value for '" + keys[k] + "'");
      continue;
    }
    const std::string& v = values[k];
    double d = 0;
    const bool numeric = parseDouble(v, d) && std::isfinite(d);
    auto need = [&](double& dst) {
      if (!numeric)
        problem(3, "header", "'" + keys[k] + "' = '" + v + "' is not a number");
      else
        dst = d;
    };
    // Counts must be whole numbers in int range.
    auto count = [&](int& dst) {
      if (!numeric || d < 0 || d > 1e9 || d != std::floor(d))
        problem(3, "header", "'" + keys[k] + "' = '" + v + "' is not a count");
      else
        dst = static_cast<int>(d);
    };
    if (keys[k] == "DataRate")
      need(out.data_rate_Hz);
    else if (keys[k] == "CameraRate")
      need(out.camera_rate_Hz);
    else if (keys[k] == "OrigDataRate")
      need(out.orig_data_rate_Hz);
    else if (keys[k] == "NumFrames")
      count(num_frames);
    else if (keys[k] == "NumMarkers")
      count(num_markers);
    else if (keys[k] == "OrigDataStartFrame")
      count(out.orig_data_start_frame);
    else if (keys[k] == "OrigNumFrames")
      count(out.orig_num_frames);
    else if (keys[k] == "Units") {
      out.units = v;
      out.unit_to_m = lengthUnitToMetres(v);
      if (out.unit_to_m <= 0)
        problem(3, "header", "unknown length unit '" + v + "' (mm, cm, m, in)");
    }
  }
  if (num_markers < 0) problem(2, "header", "no NumMarkers");
  if (!(out.data_rate_Hz > 0)) problem(3, "header", "DataRate must be a positive number");
  if (!problems.empty()) raise();

  {
    const std::vector<std::string> f = splitFields(lines[3]);
    if (f.size() < 2 || f[0] != "Frame#") {
      problem(4, "labels", "line 4 must start with 'Frame#' and 'Time'");
      raise();
    }
    std::set<std::string> seen;
    for (std::size_t k = 2; k < f.size(); ++k) {
      if (f[k].empty()) continue;
      if (!seen.insert(f[k]).second) problem(4, "labels", "duplicate marker name '" + f[k] + "'");
      out.marker_names.push_back(f[k]);
    }
    if (static_cast<int>(out.marker_names.size()) != num_markers)
      problem(4, "labels",
              std::to_string(out.marker_names.size()) +
                  " marker names but NumMarkers = " + std::to_string(num_markers));
  }
  if (!problems.empty()) raise();

  const int nm = out.markerCount();
  const std::size_t nfields = 2 + 3 * static_cast<std::size_t>(nm);
  std::vector<int> frame_numbers;
  std::vector<double> times, values_all;
  int short_rows = 0, first_short = 0;
  for (std::size_t li = 5; li < lines.size(); ++li) {
    const int line_no = static_cast<int>(li + 1);
    if (text::trim(lines[li]).empty()) continue;
    std::vector<std::string> f = splitFields(lines[li]);
    while (f.size() > nfields && f.back().empty()) f.pop_back();  // trailing tabs
    if (f.size() > nfields) {
      problem(line_no, "row",
              std::to_string(f.size()) + " fields, more than the " + std::to_string(nfields) +
                  " of Frame#, Time and " + std::to_string(nm) + " markers");
      if (problems.size() > 50) break;
      continue;
    }
    if (f.size() < 2) {
      problem(line_no, "row", "needs at least Frame# and Time");
      continue;
    }
    if (f.size() < nfields) {
      if (short_rows++ == 0) first_short = line_no;
      f.resize(nfields);
    }
    double fn = 0, t = 0;
    if (!parseDouble(f[0], fn) || !(std::abs(fn) < 2e9) || fn != std::floor(fn)) {
      problem(line_no, "row", "Frame# '" + f[0] + "' is not a frame number");
      fn = 0;
    }
    if (!parseDouble(f[1], t) || !std::isfinite(t))
      problem(line_no, "row", "Time '" + f[1] + "' is not a finite number");
    else if (!times.empty() && !(t > times.back()))
      problem(line_no, "row", "time " + f[1] + " s does not increase");
    for (std::size_t k = 2; k < nfields; ++k) {
      double v = std::numeric_limits<double>::quiet_NaN();
      if (!f[k].empty() && !parseDouble(f[k], v))
        problem(line_no, "row",
                "marker '" + out.marker_names[(k - 2) / 3] + "' " + "XYZ"[(k - 2) % 3] + ": '" +
                    f[k] + "' is not a number");
      if (std::isinf(v))
        problem(line_no, "row", "marker '" + out.marker_names[(k - 2) / 3] + "' is infinite");
      else if (std::abs(v) > kMaxPlausibleCoordinate)
        problem(line_no, "row",
                "marker '" + out.marker_names[(k - 2) / 3] + "' " + "XYZ"[(k - 2) % 3] + " = " +
                    f[k] + " is beyond 1e8 file units (100 km in mm): not a measurement");
      values_all.push_back(v);
    }
    frame_numbers.push_back(static_cast<int>(fn));
    times.push_back(t);
    if (problems.size() > 50) break;
  }
  if (times.empty()) problem(static_cast<int>(lines.size()), "row", "no data rows");
  if (!problems.empty()) raise();
  if (short_rows > 0)
    out.warnings.push_back({file, first_short, "row", "",
                            std::to_string(short_rows) + " rows have fewer fields than " +
                                std::to_string(nm) + " markers; the missing markers are NaN"});
  if (num_frames >= 0 && num_frames != static_cast<int>(times.size()))
    out.warnings.push_back({file, 3, "header", "",
                            "NumFrames = " + std::to_string(num_frames) + " but the file has " +
                                std::to_string(times.size()) + " rows; the rows are used"});
  const int n = static_cast<int>(times.size());
  out.frame_numbers = Eigen::Map<Eigen::VectorXi>(frame_numbers.data(), n);
  out.time_s = Eigen::Map<Eigen::VectorXd>(times.data(), n);
  out.positions =
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          values_all.data(), n, 3 * nm);
  // A last data row without a line break may have been cut inside a number.
  if (!text.empty() && text.back() != '\n') {
    int last = static_cast<int>(lines.size());
    while (last > 5 && text::trim(lines[last - 1]).empty()) --last;
    if (last > 5 && last == static_cast<int>(lines.size()))
      out.warnings.push_back(
          {file, last, "row", "",
           "the file does not end with a line break: the last row may be cut short "
           "(truncated file?)"});
  }
  // Markers with no position in any frame: a warning naming them; none at all: an error
  // (nothing in the file is usable).
  std::string never;
  int nnever = 0;
  for (int m = 0; m < nm; ++m)
    if (out.positions.middleCols(3 * m, 3).array().isNaN().rowwise().any().all()) {
      if (nnever < 10) never += (never.empty() ? "'" : ", '") + out.marker_names[m] + "'";
      ++nnever;
    }
  if (nm > 0 && nnever == nm)
    throw InputError(
        {{file, 0, "row", "",
          "every one of the " + std::to_string(nm) + " markers is missing (empty or NaN) in all " +
              std::to_string(n) + " rows; nothing to use"}});
  if (nnever > 0)
    out.warnings.push_back({file, 0, "row", "",
                            std::to_string(nnever) + " marker" + (nnever == 1 ? " is" : "s are") +
                                " missing in every row: " + never + (nnever > 10 ? ", ..." : "")});
  return out;
}

TrcFile readTrc(const std::string& path) {
  return parseTrc(readInputFile(path, "TRC marker file"), path);
}

std::string formatTrc(const TrcFile& trc, int digits) {
  const int n = trc.frames(), nm = trc.markerCount();
  if (trc.positions.rows() != n || trc.positions.cols() != 3 * nm ||
      (trc.frame_numbers.size() != 0 && trc.frame_numbers.size() != n))
    throw std::invalid_argument(
        "formatTrc: positions must be frames x 3*markers and frame numbers one per frame");
  std::ostringstream o;
  o << "PathFileType\t4\t(X/Y/Z)\t" << (trc.name.empty() ? "somato.trc" : trc.name) << "\n";
  o << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigN"
       "umFrames\n";
  o << text::significantNumber(trc.data_rate_Hz, digits) << '\t'
    << text::significantNumber(trc.camera_rate_Hz > 0 ? trc.camera_rate_Hz : trc.data_rate_Hz,
                               digits)
    << '\t' << n << '\t' << nm << '\t' << trc.units << '\t'
    << text::significantNumber(trc.orig_data_rate_Hz > 0 ? trc.orig_data_rate_Hz : trc.data_rate_Hz,
                               digits)
    << '\t' << trc.orig_data_start_frame << '\t'
    << (trc.orig_num_frames > 0 ? trc.orig_num_frames : n) << "\n";
  o << "Frame#\tTime";
  for (const std::string& m : trc.marker_names) o << '\t' << m << "\t\t";
  o << "\n\t";
  for (int m = 1; m <= nm; ++m) o << "\tX" << m << "\tY" << m << "\tZ" << m;
  o << "\n\n";
  for (int f = 0; f < n; ++f) {
    o << (trc.frame_numbers.size() ? trc.frame_numbers(f) : f + 1) << '\t'
      << text::significantNumber(trc.time_s(f), digits);
    for (int k = 0; k < 3 * nm; ++k) {
      o << '\t';
      if (!std::isnan(trc.positions(f, k)))
        o << text::significantNumber(trc.positions(f, k), digits);
    }
    o << "\n";
  }
  return o.str();
}

void writeTrc(const TrcFile& trc, const std::string& path, int digits) {
  writeFileAtomically(path, formatTrc(trc, digits));
}

}  // namespace somato
