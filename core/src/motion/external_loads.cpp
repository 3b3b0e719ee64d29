// External loads: OpenSim ExternalLoads .xml + GRF tables, C3D force platforms, somato's
// load tables, resampling onto a motion (somato/core/motion/external_loads.h).
#include "io/xml_error.h"
#include <somato/core/io/files.h>
#include <somato/core/io/text.h>
#include <somato/core/motion/external_loads.h>
#include <somato/core/motion/filter.h>
#include <somato/core/motion/lab_frame.h>

#include <tinyxml2.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace somato {

namespace {

using tinyxml2::XMLElement;

// White space around XML text and option values.
constexpr std::string_view kSpace = " \t\r\n";

std::string trim(const std::string& s) { return std::string(text::trim(s, kSpace)); }

using text::lower;

std::string elementText(const XMLElement* e) { return e && e->GetText() ? trim(e->GetText()) : ""; }

std::string num(double v) { return text::significantNumber(v, 10); }

std::string describe(const ExternalLoadsFile& f, const ExternalForceSpec& s) {
  return f.path + ":" + std::to_string(s.line) + ": ExternalForce name='" + s.name + "'";
}

}  // namespace

ExternalLoadsFile parseExternalLoadsXml(const std::string& xml, const std::string& file_label,
                                        const std::string& base_dir) {
  tinyxml2::XMLDocument doc;
  doc.Parse(xml.data(), xml.size());
  if (doc.Error())
    throw InputError({{file_label, doc.ErrorLineNum(), "xml", "", describeXmlError(doc)}});
  ExternalLoadsFile out;
  out.path = file_label;
  const XMLElement* root = doc.RootElement();
  const XMLElement* el = nullptr;
  if (root && std::strcmp(root->Name(), "ExternalLoads") == 0) {
    el = root;
  } else if (root && std::strcmp(root->Name(), "OpenSimDocument") == 0) {
    out.version = root->IntAttribute("Version", 0);
    el = root->FirstChildElement("ExternalLoads");
  }
  if (!el)
    throw InputError({{file_label, root ? root->GetLineNum() : 1, root ? root->Name() : "", "",
                       "no <ExternalLoads> element (expected <OpenSimDocument><ExternalLoads> "
                       "or <ExternalLoads> as the root)"}});
  out.name = el->Attribute("name") ? el->Attribute("name") : "";
  std::vector<Diagnostic> problems;
  if (const XMLElement* d = el->FirstChildElement("datafile")) out.datafile = elementText(d);
  if (const XMLElement* d = el->FirstChildElement("external_loads_model_kinematics_file"))
    out.model_kinematics_file = elementText(d);
  if (const XMLElement* d = el->FirstChildElement("lowpass_cutoff_frequency_for_load_kinematics")) {
    const std::string t = elementText(d);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (t.empty() || *end != 0)
      problems.push_back({file_label, d->GetLineNum(), d->Name(), "", "not a number: '" + t + "'"});
    else
      out.load_kinematics_cutoff_Hz = v;
  }
  if (!out.datafile.empty()) {
    namespace fs = std::filesystem;
    const fs::path p(out.datafile);
    out.datafile_path =
        (p.is_absolute() || base_dir.empty()) ? p.string() : (fs::path(base_dir) / p).string();
  }
  const XMLElement* objects = el->FirstChildElement("objects");
  for (const XMLElement* f = objects ? objects->FirstChildElement() : nullptr; f;
       f = f->NextSiblingElement()) {
    const std::string fname = f->Attribute("name") ? f->Attribute("name") : "";
    if (std::strcmp(f->Name(), "ExternalForce") != 0) {
      problems.push_back({file_label, f->GetLineNum(), f->Name(), fname,
                          "only <ExternalForce> is supported inside <objects>"});
      continue;
    }
    ExternalForceSpec s;
    s.name = fname;
    s.line = f->GetLineNum();
    for (const XMLElement* c = f->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name(), v = elementText(c);
      if (tag == "isDisabled") {
        const std::string b = lower(v);
        if (b == "true" || b == "1")
          s.disabled = true;
        else if (b == "false" || b == "0")
          s.disabled = false;
        else
          problems.push_back({file_label, c->GetLineNum(), "ExternalForce", fname,
                              "isDisabled must be true or false, got '" + v + "'"});
      } else if (tag == "applied_to_body") {
        s.applied_to_body = v;
      } else if (tag == "force_expressed_in_body") {
        s.force_expressed_in_body = v.empty() ? "ground" : v;
      } else if (tag == "point_expressed_in_body") {
        s.point_expressed_in_body = v.empty() ? "ground" : v;
      } else if (tag == "force_identifier") {
        s.force_identifier = v;
      } else if (tag == "point_identifier") {
        s.point_identifier = v;
      } else if (tag == "torque_identifier") {
        s.torque_identifier = v;
      } else if (tag == "data_source_name") {
        s.data_source_name = v;
      }
      // Other children (appliesForce of some 4.x files, display properties) are ignored.
    }
    if (s.applied_to_body.empty())
      problems.push_back({file_label, s.line, "ExternalForce", fname, "no <applied_to_body>"});
    if (s.force_identifier.empty() && s.torque_identifier.empty())
      problems.push_back(
          {file_label, s.line, "ExternalForce", fname,
           "neither <force_identifier> nor <torque_identifier>: the force applies nothing"});
    if (s.force_identifier.empty() && !s.point_identifier.empty())
      problems.push_back(
          {file_label, s.line, "ExternalForce", fname,
           "<point_identifier> '" + s.point_identifier + "' without a <force_identifier>"});
    out.forces.push_back(std::move(s));
  }
  if (out.forces.empty() && problems.empty())
    problems.push_back({file_label, el->GetLineNum(), "ExternalLoads", out.name,
                        "no <ExternalForce> in <objects>"});
  if (!problems.empty()) throw InputError(problems);
  return out;
}

ExternalLoadsFile readExternalLoadsXml(const std::string& path) {
  return parseExternalLoadsXml(readInputFile(path, "ExternalLoads file"), path,
                               std::filesystem::path(path).parent_path().string());
}

namespace {

/// The 3 columns selected by `id` (OpenSim: labels starting with it), ordered x, y, z when
/// the remainders are exactly those letters, otherwise in file order. Empty on failure, with
/// `why` set.
std::vector<int> selectColumns(const Table& t, const std::string& id, std::string& why) {
  std::vector<int> cols;
  std::vector<std::string> rest;
  for (std::size_t c = 0; c < t.labels.size(); ++c)
    if (t.labels[c].compare(0, id.size(), id) == 0) {
      cols.push_back(static_cast<int>(c));
      rest.push_back(lower(t.labels[c].substr(id.size())));
    }
  if (cols.size() != 3) {
    why = "selects " + std::to_string(cols.size()) + " columns";
    if (!cols.empty()) {
      why += " (";
      for (std::size_t i = 0; i < cols.size() && i < 8; ++i)
        why += (i ? ", " : "") + t.labels[cols[i]];
      why += cols.size() > 8 ? ", ...)" : ")";
    }
    why += ", expected exactly 3 whose labels start with it";
    return {};
  }
  std::vector<int> xyz(3, -1);
  for (int i = 0; i < 3; ++i) {
    const std::string& r = rest[i];
    const int k = r == "x" ? 0 : r == "y" ? 1 : r == "z" ? 2 : -1;
    if (k < 0 || xyz[k] >= 0) return cols;  // not x/y/z: file order
    xyz[k] = cols[i];
  }
  return xyz;
}

}  // namespace

std::vector<LoadTrack> loadTracksFromOpenSim(const ExternalLoadsFile& loads, const Table& data,
                                             const std::string& data_path,
                                             std::vector<Diagnostic>* warnings) {
  std::vector<Diagnostic> problems;
  std::vector<LoadTrack> tracks;
  if (data.rows() < 1)
    throw InputError(
        {{data_path, 0, "", "", "no rows (the external loads of " + loads.path + " need data)"}});
  for (const ExternalForceSpec& s : loads.forces) {
    if (s.disabled) {
      if (warnings)
        warnings->push_back(
            {loads.path, s.line, "ExternalForce", s.name, "isDisabled is true: skipped"});
      continue;
    }
    LoadTrack tr;
    tr.name = s.name;
    tr.body = s.applied_to_body;
    tr.force_frame = s.force_expressed_in_body;
    tr.point_frame = s.point_expressed_in_body;
    tr.source = describe(loads, s);
    tr.file = data_path;
    tr.time_s = data.time_s;
    tr.values = Eigen::MatrixXd::Zero(data.rows(), 9);
    tr.has_force = !s.force_identifier.empty();
    tr.has_point = !s.point_identifier.empty();
    tr.has_torque = !s.torque_identifier.empty();
    const std::string* ids[3] = {&s.force_identifier, &s.point_identifier, &s.torque_identifier};
    const char* what[3] = {"force_identifier", "point_identifier", "torque_identifier"};
    bool ok = true;
    for (int part = 0; part < 3; ++part) {
      if (ids[part]->empty()) continue;
      std::string why;
      const std::vector<int> cols = selectColumns(data, *ids[part], why);
      if (cols.empty()) {
        problems.push_back(
            {loads.path, s.line, "ExternalForce", s.name,
             std::string(what[part]) + " '" + *ids[part] + "' in " + data_path + " " + why});
        ok = false;
        continue;
      }
      for (int k = 0; k < 3; ++k) tr.values.col(3 * part + k) = data.data.col(cols[k]);
    }
    if (ok) tracks.push_back(std::move(tr));
  }
  if (!problems.empty()) throw InputError(problems);
  return tracks;
}

std::vector<LoadTrack> readExternalLoads(const std::string& xml_path,
                                         const std::string& datafile_override,
                                         std::vector<Diagnostic>* warnings) {
  const ExternalLoadsFile f = readExternalLoadsXml(xml_path);
  const std::string data_path = !datafile_override.empty() ? datafile_override : f.datafile_path;
  if (data_path.empty())
    throw InputError({{xml_path, 0, "datafile", "",
                       "no <datafile> in <ExternalLoads> and no data file given (--grf)"}});
  const Table t = readSto(data_path);
  if (warnings) warnings->insert(warnings->end(), t.warnings.begin(), t.warnings.end());
  return loadTracksFromOpenSim(f, t, data_path, warnings);
}

std::vector<LoadTrack> loadTracksFromSomatoTable(
    const Table& t, const std::string& file,
    const std::function<std::string(const std::string& body)>& body_problem) {
  static const char* suffix[9] = {"fx", "fy", "fz", "px", "py", "pz", "mx", "my", "mz"};
  std::vector<Diagnostic> problems;
  std::vector<std::string> bodies;
  for (const std::string& label : t.labels) {
    const auto dot = label.rfind('.');
    const std::string s = dot == std::string::npos ? "" : label.substr(dot + 1);
    bool known = false;
    for (const char* x : suffix) known = known || s == x;
    if (!known) {
      problems.push_back(
          {file, 0, "column", label, "expected <body>.fx/.fy/.fz/.mx/.my/.mz/.px/.py/.pz"});
      continue;
    }
    const std::string body = label.substr(0, dot);
    if (std::find(bodies.begin(), bodies.end(), body) == bodies.end()) bodies.push_back(body);
  }
  std::vector<LoadTrack> tracks;
  for (const std::string& b : bodies) {
    if (body_problem) {
      const std::string why = body_problem(b);
      if (!why.empty()) problems.push_back({file, 0, "column", b, why});
    }
    int col[9];
    for (int i = 0; i < 9; ++i) col[i] = t.findColumn(b + "." + suffix[i]);
    if (col[0] < 0 || col[1] < 0 || col[2] < 0)
      problems.push_back({file, 0, "column", b, "needs all of .fx .fy .fz"});
    if ((col[3] < 0) != (col[4] < 0) || (col[3] < 0) != (col[5] < 0))
      problems.push_back({file, 0, "column", b, "give all or none of .px .py .pz"});
    LoadTrack tr;
    tr.name = tr.body = b;
    tr.source = file + ": column " + b;
    tr.file = file;
    tr.has_point = col[3] >= 0;
    tr.has_torque = col[6] >= 0 || col[7] >= 0 || col[8] >= 0;
    tr.time_s = t.time_s;
    tr.values = Eigen::MatrixXd::Zero(t.rows(), 9);
    for (int i = 0; i < 9; ++i)
      if (col[i] >= 0) tr.values.col(i) = t.data.col(col[i]);
    tracks.push_back(std::move(tr));
  }
  if (!problems.empty()) throw InputError(problems);
  return tracks;
}

Eigen::Matrix3d labToModelRotation(const std::string& spec_in) {
  const std::string spec = lower(trim(spec_in));
  const std::string expected =
      "expected z-up, y-up, up=A,forward=B (A, B lab axes x, +y, -z, ...) or 9 comma-separated "
      "numbers (rows of R_ML)";
  if (spec == "z-up" || spec == "zup") return labRotationFromAxes("+z", "+x");
  if (spec == "y-up" || spec == "yup") return labRotationFromAxes("+y", "+x");
  if (spec.find('=') != std::string::npos) {
    // up=A,forward=B (either order; commas or blanks between)
    std::string up, forward;
    for (std::string item : text::splitNonEmpty(spec, ',')) {
      for (const std::string_view part : text::splitWhitespace(item)) {
        const std::string p(part);
        const size_t eq = p.find('=');
        const std::string key = p.substr(0, eq),
                          value = eq == std::string::npos ? "" : p.substr(eq + 1);
        if (key == "up" && up.empty())
          up = value;
        else if (key == "forward" && forward.empty())
          forward = value;
        else
          throw std::invalid_argument("lab frame '" + spec_in + "': '" + p + "': " + expected);
      }
    }
    if (up.empty() || forward.empty())
      throw std::invalid_argument("lab frame '" + spec_in + "': give both up= and forward=");
    try {
      return labRotationFromAxes(up, forward);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("lab frame '" + spec_in + "': " + e.what());
    }
  }
  Eigen::Matrix3d R;
  std::vector<double> v;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item = trim(item);
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != 0 || !std::isfinite(x))
      throw std::invalid_argument("lab frame '" + spec_in + "': " + expected);
    v.push_back(x);
  }
  if (v.size() != 9)
    throw std::invalid_argument("lab frame '" + spec_in + "': " + expected + ", got " +
                                std::to_string(v.size()) + " numbers");
  R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      std::abs(R.determinant() - 1) > 1e-6)
    throw std::invalid_argument("lab frame '" + spec_in +
                                "': not a rotation (R R^T = I and det R = +1 to 1e-6)");
  return R;
}

std::vector<LoadTrack> loadTracksFromC3d(const C3dFile& c3d, const C3dLoadOptions& o) {
  std::vector<Diagnostic> problems;
  std::vector<LoadTrack> tracks;
  const int nplates = static_cast<int>(c3d.force_plates.size());
  std::vector<int> seen;
  for (const auto& [number, body] : o.plate_bodies) {
    if (number < 1 || number > nplates) {
      problems.push_back({c3d.path, 0, "FORCE_PLATFORM", std::to_string(number),
                          "no force platform " + std::to_string(number) + " (the file has " +
                              std::to_string(nplates) + " usable platform" +
                              (nplates == 1 ? "" : "s") + ")"});
      continue;
    }
    if (std::find(seen.begin(), seen.end(), number) != seen.end()) {
      problems.push_back({c3d.path, 0, "FORCE_PLATFORM", std::to_string(number),
                          "platform " + std::to_string(number) + " is mapped twice"});
      continue;
    }
    seen.push_back(number);
    const C3dForcePlate& p = c3d.force_plates[number - 1];
    const Eigen::Index n = p.force_N.cols();
    if (n < 1 || !(c3d.analog_rate_Hz > 0)) {
      problems.push_back({c3d.path, 0, "FORCE_PLATFORM", std::to_string(number),
                          "platform " + std::to_string(number) + " has no analog samples"});
      continue;
    }
    LoadTrack tr;
    tr.name = "platform" + std::to_string(number);
    tr.body = body;
    tr.has_point = tr.has_torque = true;
    tr.source = c3d.path + ": force platform " + std::to_string(number);
    tr.file = c3d.path;
    tr.time_s.resize(n);
    tr.values.resize(n, 9);
    const Eigen::Vector3d C = o.R_model_lab * p.centre_m + o.lab_origin_in_model_m;
    for (Eigen::Index k = 0; k < n; ++k) {
      tr.time_s[k] = o.time_offset_s + static_cast<double>(k) / c3d.analog_rate_Hz;
      tr.values.block<1, 3>(k, 0) = (o.R_model_lab * p.force_N.col(k)).transpose();
      tr.values.block<1, 3>(k, 3) = C.transpose();
      tr.values.block<1, 3>(k, 6) = (o.R_model_lab * p.moment_Nm.col(k)).transpose();
    }
    tracks.push_back(std::move(tr));
  }
  if (!problems.empty()) throw InputError(problems);
  return tracks;
}

// ---------------------------------------------------------------------------------------
// Automatic plate assignment.

namespace {

/// "samples a-b (t0-t1 s)" or "frames a-b (t0-t1 s)" of a contact.
std::string contactSpan(const PlateSignal& p, const PlateContact& c) {
  std::string s;
  if (p.samples_per_frame > 0) {
    const Eigen::Index f0 = p.first_frame + c.first_sample / p.samples_per_frame;
    const Eigen::Index f1 = p.first_frame + c.last_sample / p.samples_per_frame;
    s = "frames " + std::to_string(f0) + "-" + std::to_string(f1);
  } else {
    s = "samples " + std::to_string(c.first_sample) + "-" + std::to_string(c.last_sample);
  }
  return s + " (" + num(c.start_s) + "-" + num(c.end_s) + " s)";
}

/// Candidate point at time t: linear between the neighbouring samples; NaN if a neighbour
/// is NaN or t is outside the samples by more than one step. `hint` is a moving start index.
Eigen::Vector3d pointAt(const CandidatePoints& c, double t, Eigen::Index& hint) {
  const Eigen::Index m = c.time_s.size();
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  if (m == 0) return nan;
  if (m == 1) return std::abs(t - c.time_s[0]) <= 1e-9 ? Eigen::Vector3d(c.point_m.col(0)) : nan;
  const double step0 = c.time_s[1] - c.time_s[0], step1 = c.time_s[m - 1] - c.time_s[m - 2];
  if (t < c.time_s[0]) return t >= c.time_s[0] - step0 ? Eigen::Vector3d(c.point_m.col(0)) : nan;
  if (t > c.time_s[m - 1])
    return t <= c.time_s[m - 1] + step1 ? Eigen::Vector3d(c.point_m.col(m - 1)) : nan;
  if (hint < 0 || hint >= m - 1 || c.time_s[hint] > t) hint = 0;
  while (hint + 2 < m && c.time_s[hint + 1] <= t) ++hint;
  const double a = (t - c.time_s[hint]) / (c.time_s[hint + 1] - c.time_s[hint]);
  return (1 - a) * c.point_m.col(hint) + a * c.point_m.col(hint + 1);
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::infinity();
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  const double hi = v[h];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + h));
}

}  // namespace

PlateAssignment assignPlatesToBodies(const std::vector<PlateSignal>& plates,
                                     const std::vector<CandidatePoints>& candidates,
                                     const PlateAssignmentOptions& o,
                                     const std::string& file_label) {
  if (!(o.force_threshold_N > 0) || !std::isfinite(o.force_threshold_N))
    throw std::invalid_argument("plate assignment: the force threshold must be > 0 N, got " +
                                num(o.force_threshold_N));
  if (!(o.max_distance_m > 0) || !std::isfinite(o.max_distance_m))
    throw std::invalid_argument("plate assignment: the distance limit must be > 0 m, got " +
                                num(o.max_distance_m));
  if (candidates.empty()) throw std::invalid_argument("plate assignment: no candidate bodies");
  for (const PlateSignal& p : plates)
    if (p.force_N.cols() != p.time_s.size() || p.cop_m.cols() != p.time_s.size())
      throw std::invalid_argument("plate assignment: platform " + std::to_string(p.plate) +
                                  ": force, CoP and time have different sample counts");
  for (const CandidatePoints& c : candidates) {
    if (c.point_m.cols() != c.time_s.size())
      throw std::invalid_argument("plate assignment: candidate '" + c.body +
                                  "': points and times have different counts");
    for (Eigen::Index k = 0; k + 1 < c.time_s.size(); ++k)
      if (!(c.time_s[k + 1] > c.time_s[k]))
        throw std::invalid_argument("plate assignment: candidate '" + c.body +
                                    "': times do not increase at " + std::to_string(k + 1));
  }
  PlateAssignment out;
  const std::size_t nc = candidates.size();
  std::vector<double> d_sc, finite;  // samples x candidates (row-major), scratch
  std::vector<Eigen::Index> hints(nc, 0);
  for (std::size_t pi = 0; pi < plates.size(); ++pi) {
    const PlateSignal& p = plates[pi];
    const Eigen::Index n = p.time_s.size();
    Eigen::Index k = 0;
    while (k < n) {
      // NaN forces (invalid samples) never count as loaded.
      if (!(p.force_N.col(k).norm() > o.force_threshold_N)) {
        ++k;
        continue;
      }
      PlateContact c;
      c.plate = p.plate;
      c.plate_index = static_cast<int>(pi);
      c.first_sample = k;
      while (k + 1 < n && p.force_N.col(k + 1).norm() > o.force_threshold_N) ++k;
      c.last_sample = k;
      c.start_s = p.time_s[c.first_sample];
      c.end_s = p.time_s[c.last_sample];
      ++k;
      // Distances per sample (with a finite CoP) and candidate; inf where the point is unknown.
      const double inf = std::numeric_limits<double>::infinity();
      d_sc.clear();
      for (Eigen::Index s = c.first_sample; s <= c.last_sample; ++s) {
        const Eigen::Vector3d cop = p.cop_m.col(s);
        if (!cop.allFinite()) continue;
        for (std::size_t j = 0; j < nc; ++j) {
          const Eigen::Vector3d q = pointAt(candidates[j], p.time_s[s], hints[j]);
          d_sc.push_back(q.allFinite() ? (q - cop).norm() : inf);
        }
      }
      const std::size_t ns = d_sc.size() / nc;
      c.median_distance_m = inf;
      for (std::size_t j = 0; j < nc; ++j) {
        finite.clear();
        for (std::size_t i = 0; i < ns; ++i)
          if (d_sc[i * nc + j] < inf) finite.push_back(d_sc[i * nc + j]);
        const double m = median(finite);
        if (m < c.median_distance_m) {
          c.median_distance_m = m;
          c.nearest = static_cast<int>(j);
        }
      }
      if (c.nearest >= 0) {
        int with_point = 0, other = 0;
        for (std::size_t i = 0; i < ns; ++i) {
          const double mine = d_sc[i * nc + static_cast<std::size_t>(c.nearest)];
          if (!(mine < inf)) continue;
          ++with_point;
          for (std::size_t j = 0; j < nc; ++j)
            if (d_sc[i * nc + j] < mine) {
              ++other;
              break;
            }
        }
        if (with_point) c.other_nearer_fraction = static_cast<double>(other) / with_point;
      }
      const std::string where =
          "force platform " + std::to_string(p.plate) + ", " + contactSpan(p, c);
      if (c.nearest < 0) {
        out.warnings.push_back(
            {file_label, 0, "", "",
             where + ": loaded, but no candidate body has a known point there (no CoP or "
                     "no valid points); the load is not applied"});
      } else if (c.median_distance_m > o.max_distance_m) {
        out.warnings.push_back(
            {file_label, 0, "", "",
             where + ": loaded, but the nearest body '" + candidates[c.nearest].body + "' (" +
                 candidates[c.nearest].what + ") is " + num(c.median_distance_m) +
                 " m from the CoP (median), more than the limit " + num(o.max_distance_m) +
                 " m; the load is not applied"});
      } else {
        c.candidate = c.nearest;
        if (c.other_nearer_fraction > 0.25)
          out.warnings.push_back(
              {file_label, 0, "", "",
               where + ": given to '" + candidates[c.nearest].body + "' (median " +
                   num(c.median_distance_m) + " m), but another body was nearer at " +
                   num(std::round(100 * c.other_nearer_fraction)) +
                   "% of the samples (two feet on the plate without unloading it?)"});
      }
      out.contacts.push_back(c);
    }
  }
  return out;
}

std::vector<PlateSignal> plateSignalsFromC3d(const C3dFile& c3d, const C3dLoadOptions& o) {
  if (c3d.force_plates.empty())
    throw InputError({{c3d.path, 0, "FORCE_PLATFORM", "", "no usable force platforms"}});
  if (!(c3d.analog_rate_Hz > 0))
    throw InputError({{c3d.path, 0, "ANALOG", "RATE",
                       "no analog rate: the force platforms have no sample times"}});
  std::vector<PlateSignal> out;
  for (std::size_t i = 0; i < c3d.force_plates.size(); ++i) {
    const C3dForcePlate& fp = c3d.force_plates[i];
    PlateSignal s;
    s.plate = static_cast<int>(i) + 1;
    const Eigen::Index n = fp.force_N.cols();
    s.time_s.resize(n);
    for (Eigen::Index k = 0; k < n; ++k)
      s.time_s[k] = o.time_offset_s + static_cast<double>(k) / c3d.analog_rate_Hz;
    s.force_N = o.R_model_lab * fp.force_N;
    s.cop_m = (o.R_model_lab * fp.cop_m).colwise() + o.lab_origin_in_model_m;
    s.samples_per_frame = c3d.analog_per_frame;
    s.first_frame = c3d.first_frame;
    out.push_back(std::move(s));
  }
  return out;
}

CandidatePoints markerCentroidPoints(const C3dFile& c3d, const std::string& body,
                                     const std::vector<std::string>& markers,
                                     const C3dLoadOptions& o) {
  std::vector<int> idx;
  std::vector<Diagnostic> problems;
  std::string what;
  for (const std::string& m : markers) {
    const int k = c3d.findPoint(m);
    if (k < 0)
      problems.push_back({c3d.path, 0, "POINT", m,
                          "marker '" + m + "' (for body '" + body + "') is not in POINT:LABELS"});
    idx.push_back(k);
    what += (what.empty() ? "" : "+") + m;
  }
  if (markers.empty())
    problems.push_back({c3d.path, 0, "POINT", "", "body '" + body + "': no markers given"});
  if (!problems.empty()) throw InputError(problems);
  if (!(c3d.point_rate_Hz > 0))
    throw InputError({{c3d.path, 0, "POINT", "RATE", "no point rate: the markers have no times"}});
  CandidatePoints c;
  c.body = body;
  c.what = "markers " + what;
  c.time_s.resize(c3d.frames);
  c.point_m.resize(3, c3d.frames);
  for (int f = 0; f < c3d.frames; ++f) {
    c.time_s[f] = o.time_offset_s + f / c3d.point_rate_Hz;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int valid = 0;
    for (int k : idx) {
      const Eigen::Vector3d p = c3d.pointM(f, k);
      if (!p.allFinite()) continue;
      sum += p;
      ++valid;
    }
    c.point_m.col(f) =
        valid ? Eigen::Vector3d(o.R_model_lab * (sum / valid) + o.lab_origin_in_model_m)
              : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return c;
}

std::vector<LoadTrack> loadTracksFromC3dAssignment(const C3dFile& c3d, const C3dLoadOptions& o,
                                                   const std::vector<CandidatePoints>& candidates,
                                                   const PlateAssignment& a) {
  std::vector<LoadTrack> tracks;
  const int nplates = static_cast<int>(c3d.force_plates.size());
  for (int pi = 0; pi < nplates; ++pi) {
    const C3dForcePlate& p = c3d.force_plates[pi];
    for (std::size_t j = 0; j < candidates.size(); ++j) {
      std::vector<const PlateContact*> mine;
      for (const PlateContact& c : a.contacts)
        if (c.plate_index == pi && c.candidate == static_cast<int>(j)) mine.push_back(&c);
      if (mine.empty()) continue;
      const Eigen::Index n = p.force_N.cols();
      LoadTrack tr;
      tr.name = "platform" + std::to_string(pi + 1);
      tr.body = candidates[j].body;
      tr.has_point = tr.has_torque = true;
      tr.source = c3d.path + ": force platform " + std::to_string(pi + 1) + " (automatic, on '" +
                  tr.body + "')";
      tr.file = c3d.path;
      tr.time_s.resize(n);
      tr.values = Eigen::MatrixXd::Zero(n, 9);
      const Eigen::Vector3d C = o.R_model_lab * p.centre_m + o.lab_origin_in_model_m;
      for (Eigen::Index k = 0; k < n; ++k) {
        tr.time_s[k] = o.time_offset_s + static_cast<double>(k) / c3d.analog_rate_Hz;
        tr.values.block<1, 3>(k, 3) = C.transpose();
      }
      for (const PlateContact* c : mine) {
        if (c->last_sample >= n)
          throw std::invalid_argument("plate assignment does not match the C3D file's samples");
        for (Eigen::Index k = c->first_sample; k <= c->last_sample; ++k) {
          tr.values.block<1, 3>(k, 0) = (o.R_model_lab * p.force_N.col(k)).transpose();
          tr.values.block<1, 3>(k, 6) = (o.R_model_lab * p.moment_Nm.col(k)).transpose();
        }
      }
      tracks.push_back(std::move(tr));
    }
  }
  return tracks;
}

Eigen::MatrixXd resampleLoadTrack(const LoadTrack& track, const Eigen::VectorXd& t,
                                  double cutoff_Hz) {
  const Eigen::Index n = track.time_s.size();
  if (n < 1 || track.values.rows() != n || track.values.cols() != 9)
    throw InputError({{track.file, 0, "", "", track.source + ": no samples"}});
  const double tol = 1e-6;
  const double t0 = track.time_s[0], t1 = track.time_s[n - 1];
  if (t.size() > 0 && (t.minCoeff() < t0 - tol || t.maxCoeff() > t1 + tol))
    throw InputError({{track.file, 0, "", "",
                       track.source + ": the loads cover " + num(t0) + " to " + num(t1) +
                           " s, which does not cover the motion's " + num(t.minCoeff()) + " to " +
                           num(t.maxCoeff()) + " s"}});
  Eigen::VectorXd ts = track.time_s;
  Eigen::MatrixXd v = track.values;
  if (cutoff_Hz > 0 && n >= 2) {
    try {
      if (!isUniformGrid(ts)) {
        std::vector<double> steps(static_cast<std::size_t>(n - 1));
        for (Eigen::Index k = 0; k + 1 < n; ++k)
          steps[static_cast<std::size_t>(k)] = ts[k + 1] - ts[k];
        std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
        const double h = steps[steps.size() / 2];
        const Eigen::Index m = static_cast<Eigen::Index>(std::floor((t1 - t0) / h + 1e-9)) + 1;
        Eigen::VectorXd u = Eigen::VectorXd::LinSpaced(m, t0, t0 + h * static_cast<double>(m - 1));
        v = resampleCubic(ts, v, u);
        ts = u;
      }
      const double rate = static_cast<double>(ts.size() - 1) / (ts[ts.size() - 1] - ts[0]);
      lowPassZeroLag(v, rate, cutoff_Hz);
    } catch (const std::invalid_argument& e) {
      throw InputError(
          {{track.file, 0, "", "", track.source + ": filtering the loads: " + e.what()}});
    }
  }
  const Eigen::Index m = ts.size();
  Eigen::VectorXd tc = t;
  for (Eigen::Index i = 0; i < tc.size(); ++i) tc[i] = std::min(std::max(tc[i], ts[0]), ts[m - 1]);
  if (m == 1) return v.row(0).replicate(t.size(), 1);
  if (m >= 4) return resampleCubic(ts, v, tc);
  Eigen::MatrixXd out(t.size(), 9);
  Eigen::Index lo = 0;
  for (Eigen::Index i = 0; i < tc.size(); ++i) {
    lo = 0;
    while (lo + 2 < m && ts[lo + 1] <= tc[i]) ++lo;
    const double a = (tc[i] - ts[lo]) / (ts[lo + 1] - ts[lo]);
    out.row(i) = (1 - a) * v.row(lo) + a * v.row(lo + 1);
  }
  return out;
}

}  // namespace somato
