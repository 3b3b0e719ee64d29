// Time series tables: OpenSim .sto/.mot reader and writer, CSV writer (somato/core/io/table.h).
#include <somato/core/io/files.h>
#include <somato/core/io/table.h>
#include <somato/core/io/text.h>

#include <cctype>
#include <cerrno>
#include <clocale>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <unordered_map>

#if defined(__APPLE__)
#include <xlocale.h>
#endif

namespace somato {

namespace {

/// At most this many problems are collected before the reader gives up.
constexpr std::size_t kMaxProblems = 50;

using text::lower;
using text::splitWhitespace;
using text::trim;

bool isBlank(std::string_view s) { return trim(s).empty(); }

/// Column labels: tab-separated if the line has a tab (so labels may contain spaces),
/// otherwise whitespace-separated. Each label trimmed.
std::vector<std::string> splitLabels(std::string_view line) {
  std::vector<std::string> out;
  line = trim(line);
  if (line.find('\t') != std::string_view::npos) {
    std::size_t i = 0;
    while (true) {
      std::size_t j = line.find('\t', i);
      std::string_view field = line.substr(i, j == std::string_view::npos ? j : j - i);
      // Consecutive tabs (an empty field) are treated as one separator.
      if (!trim(field).empty()) out.emplace_back(trim(field));
      if (j == std::string_view::npos) break;
      i = j + 1;
    }
  } else {
    for (auto f : splitWhitespace(line)) out.emplace_back(f);
  }
  return out;
}

/// Collects problems of one file, up to kMaxProblems.
class Problems {
 public:
  explicit Problems(std::string file) : file_(std::move(file)) {}
  /// Adds a problem; returns false once the cap is reached (the caller should stop).
  bool add(int line, const char* element, std::string message) {
    if (list_.size() >= kMaxProblems) return false;
    Diagnostic d;
    d.file = file_;
    d.line = line;
    d.element = element;
    d.message = std::move(message);
    list_.push_back(std::move(d));
    if (list_.size() == kMaxProblems) {
      Diagnostic more;
      more.file = file_;
      more.line = line;
      more.element = element;
      more.message = "too many problems: stopped after " + std::to_string(kMaxProblems);
      list_.push_back(std::move(more));
      return false;
    }
    return true;
  }
  bool full() const { return list_.size() >= kMaxProblems; }
  bool empty() const { return list_.empty(); }
  [[noreturn]] void raise() { throw InputError(std::move(list_)); }
  void raiseIfAny() {
    if (!list_.empty()) raise();
  }

 private:
  std::string file_;
  std::vector<Diagnostic> list_;
};

/// The C locale, created once (strtod_l needs a locale_t).
locale_t cLocale() {
  static locale_t loc = newlocale(LC_ALL_MASK, "C", static_cast<locale_t>(0));
  return loc;
}

void checkLabelText(const std::string& label, const char* what) {
  if (label.empty() || label.find_first_of("\t\r\n") != std::string::npos)
    throw std::invalid_argument(std::string(what) + ": label '" + label +
                                "' is empty or contains a tab or line break");
}

void writeTextFile(const std::string& path, const std::string& text) {
  writeFileAtomically(path, text);
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  q += '"';
  return q;
}

}  // namespace

int Table::findColumn(const std::string& label) const {
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] == label) return static_cast<int>(i);
  return -1;
}

bool parseDouble(const std::string& text, double& value) {
  if (text.empty()) return false;
  const unsigned char c0 = static_cast<unsigned char>(text[0]);
  if (std::isspace(c0)) return false;  // strtod would skip it; the whole string must be a number
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = strtod_l(begin, &end, cLocale());
  // ERANGE: overflow gives +-inf, underflow a subnormal or zero -- both are numbers.
  if (end != begin + text.size()) return false;
  value = v;
  return true;
}

bool parseVec3(const std::string& text, Eigen::Vector3d& value) {
  const std::vector<std::string> parts = text::split(text, ',');
  if (parts.size() != 3) return false;
  for (int i = 0; i < 3; ++i)
    if (!parseDouble(std::string(text::trim(parts[i])), value[i]) || !std::isfinite(value[i]))
      return false;
  return true;
}

Table parseSto(const std::string& text, const std::string& file_label) {
  Problems problems(file_label);

  // Lines (LF or CRLF), numbered from 1.
  std::vector<std::string_view> lines;
  {
    std::string_view all(text);
    std::size_t i = 0;
    while (i < all.size()) {
      std::size_t j = all.find('\n', i);
      if (j == std::string_view::npos) j = all.size();
      std::string_view line = all.substr(i, j - i);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      lines.push_back(line);
      i = j + 1;
    }
  }
  bool all_blank = true;
  for (auto l : lines)
    if (!isBlank(l)) {
      all_blank = false;
      break;
    }
  if (all_blank) {
    problems.add(1, "header",
                 "empty file: expected an OpenSim header ending in 'endheader', "
                 "a line of column labels and rows");
    problems.raise();
  }

  Table table;

  // ---- header -------------------------------------------------------------------------
  std::size_t endheader = lines.size();
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (trim(lines[i]) == "endheader") {
      endheader = i;
      break;
    }
  if (endheader == lines.size()) {
    problems.add(static_cast<int>(lines.size()), "header",
                 "no 'endheader' line: an OpenSim .sto/.mot header must end with a line "
                 "'endheader' before the column labels");
    problems.raise();
  }
  bool have_in_degrees = false, simm_header = false;
  int simm_line = 0;
  for (std::size_t i = 0; i < endheader; ++i) {
    const int line_no = static_cast<int>(i) + 1;
    const std::string_view line = trim(lines[i]);
    if (line.empty()) continue;
    const auto eq = line.find('=');
    const bool is_kv = eq != std::string_view::npos && eq > 0;
    if (!is_kv && !simm_header) {
      const std::string first =
          splitWhitespace(line).empty() ? std::string() : lower(splitWhitespace(line)[0]);
      if (lower(line).find("simm motion file header") != std::string::npos ||
          first == "datacolumns" || first == "datarows" || first == "range" ||
          first == "otherdata") {
        simm_header = true;
        simm_line = line_no;
      }
    }
    if (!is_kv) {
      // The first line is the table's name (OpenSim style 1); other free text (units notes,
      // SIMM "name"/"datacolumns" lines) is a comment.
      if (i == 0) table.name = std::string(line);
      continue;
    }
    std::string key(trim(line.substr(0, eq)));
    std::string value(trim(line.substr(eq + 1)));
    if (key == "inDegrees") {
      have_in_degrees = true;
      const std::string v = lower(value);
      if (v == "yes" || v == "true")
        table.in_degrees = true;
      else if (v == "no" || v == "false")
        table.in_degrees = false;
      else
        problems.add(line_no, "header", "inDegrees must be 'yes' or 'no', got '" + value + "'");
    }
    table.header.emplace_back(std::move(key), std::move(value));
  }
  if (simm_header && !have_in_degrees) {
    table.in_degrees = true;
    table.warnings.push_back({file_label, simm_line, "header", "",
                              "SIMM motion header without inDegrees: angles read as degrees "
                              "(the SIMM convention)"});
  }

  // ---- labels -------------------------------------------------------------------------
  std::size_t label_line = endheader + 1;
  while (label_line < lines.size() && isBlank(lines[label_line])) ++label_line;
  if (label_line >= lines.size()) {
    problems.add(static_cast<int>(endheader) + 1, "labels",
                 "no column labels after 'endheader': expected a line 'time <label> ...'");
    problems.raise();
  }
  const int label_line_no = static_cast<int>(label_line) + 1;
  std::vector<std::string> labels = splitLabels(lines[label_line]);
  if (lower(labels.front()) != "time")
    problems.add(label_line_no, "labels",
                 "the first column label must be 'time', got '" + labels.front() + "'");
  {
    // A repeated label is renamed "<k>_<label>" for its k-th repeat (OpenSim's GRF naming:
    // the second plate's ground_force_vx is 1_ground_force_vx), "<k>_<label>_<n>" if taken.
    std::unordered_map<std::string, std::size_t> seen, repeats;
    for (std::size_t c = 0; c < labels.size(); ++c) seen.emplace(labels[c], c);
    std::unordered_map<std::string, bool> used;
    for (const auto& l : labels) used[l] = true;
    for (std::size_t c = 0; c < labels.size(); ++c) {
      const auto it = seen.find(labels[c]);
      if (it->second == c) continue;
      if (c == 0 || it->second == 0) {
        problems.add(label_line_no, "labels",
                     "duplicate column label '" + labels[c] + "' (columns " +
                         std::to_string(it->second + 1) + " and " + std::to_string(c + 1) + ")");
        continue;
      }
      const std::size_t k = ++repeats[labels[c]];
      std::string renamed = std::to_string(k) + "_" + labels[c];
      for (int n = 2; used.count(renamed); ++n)
        renamed = std::to_string(k) + "_" + labels[c] + "_" + std::to_string(n);
      used[renamed] = true;
      table.warnings.push_back({file_label, label_line_no, "labels", labels[c],
                                "duplicate column label '" + labels[c] + "' (columns " +
                                    std::to_string(it->second + 1) + " and " +
                                    std::to_string(c + 1) + "): column " + std::to_string(c + 1) +
                                    " renamed '" + renamed + "'"});
      labels[c] = renamed;
    }
  }
  table.labels.assign(labels.begin() + 1, labels.end());
  const std::size_t nfields = labels.size();
  const std::size_t ncols = nfields - 1;

  // ---- rows ---------------------------------------------------------------------------
  std::vector<double> times;
  std::vector<double> values;  // row-major
  times.reserve(lines.size() - label_line);
  values.reserve((lines.size() - label_line) * ncols);
  std::vector<double> row(nfields);
  bool have_prev_time = false;
  double prev_time = 0;
  int prev_time_line = 0;
  std::size_t last_row_line = label_line;
  for (std::size_t i = label_line + 1; i < lines.size(); ++i)
    if (!isBlank(lines[i])) last_row_line = i;
  for (std::size_t i = label_line + 1; i < lines.size() && !problems.full(); ++i) {
    const int line_no = static_cast<int>(i) + 1;
    if (isBlank(lines[i])) continue;
    const auto fields = splitWhitespace(lines[i]);
    if (fields.size() != nfields) {
      problems.add(line_no, "row",
                   "row has " + std::to_string(fields.size()) + " fields, expected " +
                       std::to_string(nfields) + " (time and " + std::to_string(ncols) +
                       " columns, as in the labels on line " + std::to_string(label_line_no) + ")");
      have_prev_time = false;
      continue;
    }
    bool ok = true;
    for (std::size_t c = 0; c < nfields; ++c) {
      const std::string field(fields[c]);
      if (!parseDouble(field, row[c])) {
        problems.add(line_no, "row", "column '" + labels[c] + "': '" + field + "' is not a number");
        ok = false;
      }
    }
    const bool time_ok = ok || parseDouble(std::string(fields[0]), row[0]);
    const bool time_finite = time_ok && std::isfinite(row[0]);
    if (time_ok && !time_finite) {
      problems.add(line_no, "row",
                   std::string("column '") + labels[0] + "': time is " +
                       (std::isnan(row[0]) ? "NaN" : "infinite"));
      ok = false;
    }
    for (std::size_t c = 1; c < nfields && ok; ++c) {
      if (std::isfinite(row[c])) continue;
      problems.add(line_no, "row",
                   "column '" + labels[c] + "' at time " + text::shortestNumber(row[0]) +
                       ": value is " + (std::isnan(row[c]) ? "NaN" : "infinite") +
                       " (only finite numbers are allowed)");
      ok = false;
    }
    if (time_finite) {
      if (have_prev_time && i == last_row_line && ok && !times.empty() && times.back() == row[0]) {
        table.warnings.push_back({file_label, line_no, "row", "",
                                  "the last row repeats the time " + text::shortestNumber(row[0]) +
                                      " of line " + std::to_string(prev_time_line) + ": dropped"});
        continue;
      }
      if (have_prev_time && !(row[0] > prev_time))
        problems.add(line_no, "row",
                     "time " + text::shortestNumber(row[0]) + " is not greater than the time " +
                         text::shortestNumber(prev_time) + " on line " +
                         std::to_string(prev_time_line) + " (time must increase strictly)");
      have_prev_time = true;
      prev_time = row[0];
      prev_time_line = line_no;
    } else {
      have_prev_time = false;
    }
    if (!ok) continue;
    times.push_back(row[0]);
    values.insert(values.end(), row.begin() + 1, row.end());
  }
  problems.raiseIfAny();

  const Eigen::Index n = static_cast<Eigen::Index>(times.size());
  table.time_s = Eigen::Map<const Eigen::VectorXd>(times.data(), n);
  table.data =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          values.data(), n, static_cast<Eigen::Index>(ncols));
  return table;
}

Table readSto(const std::string& path) {
  return parseSto(readInputFile(path, "storage file"), path);
}

std::string formatSto(const Table& table, int digits) {
  if (digits < 1 || digits > 17)
    throw std::invalid_argument("formatSto: digits must be in 1..17, got " +
                                std::to_string(digits));
  const Eigen::Index n = table.time_s.size();
  const Eigen::Index m = static_cast<Eigen::Index>(table.labels.size());
  if (table.data.rows() != n || table.data.cols() != m)
    throw std::invalid_argument("formatSto: data is " + std::to_string(table.data.rows()) + "x" +
                                std::to_string(table.data.cols()) + ", expected " +
                                std::to_string(n) + "x" + std::to_string(m) + " (frames x labels)");
  for (const auto& l : table.labels) checkLabelText(l, "formatSto");

  std::string name = table.name.empty() ? std::string("somato") : table.name;
  for (char& c : name)
    if (c == '\n' || c == '\r') c = ' ';

  std::string out;
  out.reserve(static_cast<std::size_t>(256 + (n + 1) * (m + 1) * (digits + 8)));
  out += name;
  out += "\nversion=1\nnRows=" + std::to_string(n) + "\nnColumns=" + std::to_string(m + 1) +
         "\ninDegrees=" + (table.in_degrees ? "yes" : "no") + "\n";
  for (const auto& [key, value] : table.header) {
    if (key == "version" || key == "nRows" || key == "nColumns" || key == "inDegrees") continue;
    if (key.empty() || (key + value).find_first_of("\r\n") != std::string::npos ||
        key == "endheader")
      continue;
    out += key + "=" + value + "\n";
  }
  out += "endheader\ntime";
  for (const auto& l : table.labels) {
    out += '\t';
    out += l;
  }
  out += '\n';
  for (Eigen::Index r = 0; r < n; ++r) {
    text::appendSignificant(out, table.time_s[r], digits);
    for (Eigen::Index c = 0; c < m; ++c) {
      out += '\t';
      text::appendSignificant(out, table.data(r, c), digits);
    }
    out += '\n';
  }
  return out;
}

void writeSto(const Table& table, const std::string& path, int digits) {
  writeTextFile(path, formatSto(table, digits));
}

void writeCsv(const std::string& path, const std::vector<std::string>& header,
              const std::vector<std::string>& row_names, const Eigen::MatrixXd& values,
              int digits) {
  if (digits < 1 || digits > 17)
    throw std::invalid_argument("writeCsv: digits must be in 1..17, got " + std::to_string(digits));
  if (header.size() != static_cast<std::size_t>(values.cols()) + 1)
    throw std::invalid_argument("writeCsv: header has " + std::to_string(header.size()) +
                                " names, expected " + std::to_string(values.cols() + 1) +
                                " (the row-name column and one per value column)");
  if (row_names.size() != static_cast<std::size_t>(values.rows()))
    throw std::invalid_argument("writeCsv: " + std::to_string(row_names.size()) +
                                " row names for " + std::to_string(values.rows()) + " rows");
  std::string out;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (i) out += ',';
    out += csvField(header[i]);
  }
  out += '\n';
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    out += csvField(row_names[static_cast<std::size_t>(r)]);
    for (Eigen::Index c = 0; c < values.cols(); ++c) {
      out += ',';
      text::appendSignificant(out, values(r, c), digits);
    }
    out += '\n';
  }
  writeTextFile(path, out);
}

}  // namespace somato
