// Scaling a model to a subject from a static trial (see model_scaling.h).
#include <somato/core/io/files.h>
#include <somato/plugin/kinematics/model_scaling.h>

#include <somato/core/io/table.h>
#include <somato/core/io/text.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace somato {

namespace {

Diagnostic problem(const ScaleSetup& s, int line, const std::string& name, const std::string& msg) {
  return {s.file, line, "measurement", name, msg};
}

// Mean over frames of the distance between two columns (frames with both observed); NaN if none.
double meanDistance(const Eigen::MatrixXd& xyz, int a, int b) {
  double sum = 0;
  int n = 0;
  for (Eigen::Index f = 0; f < xyz.rows(); ++f) {
    const Vec3 pa = xyz.block<1, 3>(f, 3 * a).transpose(),
               pb = xyz.block<1, 3>(f, 3 * b).transpose();
    if (!pa.allFinite() || !pb.allFinite()) continue;
    sum += (pa - pb).norm();
    ++n;
  }
  return n > 0 ? sum / n : std::nan("");
}

int column(const StaticTrial& t, const std::string& marker) {
  for (size_t k = 0; k < t.marker_names.size(); ++k)
    if (t.marker_names[k] == marker) return static_cast<int>(k);
  return -1;
}

// Model marker positions (frames x 3 columns) at the solved states, NaN for unknown names.
Eigen::MatrixXd modelPositions(const SomatoSystem& system, MarkerIk& ik,
                               std::vector<SimTK::State>& states, int ncol) {
  Eigen::MatrixXd xyz(states.size(), 3 * ncol);
  for (size_t f = 0; f < states.size(); ++f) {
    system.system().realize(states[f], SimTK::Stage::Position);  // a copied state's cache
    const Eigen::MatrixX3d p = ik.markerPositions(states[f]);
    for (int k = 0; k < ncol; ++k) xyz.block<1, 3>(f, 3 * k) = p.row(k);
  }
  return xyz;
}

std::vector<std::string> ikNames(const StaticTrial& t) {
  std::vector<std::string> names = t.marker_names;
  for (std::string& n : names)
    if (n.empty()) n = "\x01unused";  // never a model marker
  return names;
}

}  // namespace

IkOptions scalingIkOptions() {
  IkOptions o;
  o.regularization = 1e-3;
  return o;
}

ScaleSetup parseScaleSetup(const std::string& text, const std::string& file_label) {
  ScaleSetup s;
  s.file = file_label;
  std::vector<Diagnostic> problems;
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::vector<std::string> tok;
    for (std::string_view t : text::splitWhitespace(line)) tok.emplace_back(t);
    if (tok.empty()) continue;
    if (tok[0] == "stature") {
      double v = 0;
      if (tok.size() != 2 || !parseDouble(tok[1], v) || !std::isfinite(v) || !(v > 0))
        problems.push_back({s.file, n, "stature", "", "expected 'stature <metres>' (> 0)"});
      else if (s.model_stature_m)
        problems.push_back({s.file, n, "stature", "", "stature given twice"});
      else
        s.model_stature_m = v;
      continue;
    }
    if (tok[0] != "measurement") {
      problems.push_back({s.file, n, tok[0], "",
                          "unknown directive '" + tok[0] + "' (expected measurement or stature)"});
      continue;
    }
    if (tok.size() < 4) {
      problems.push_back({s.file, n, "measurement", tok.size() > 1 ? tok[1] : "",
                          "expected 'measurement <name> <A>-<B>[,...] bodies=<b>[,...] "
                          "[axes=xyz]'"});
      continue;
    }
    ScaleMeasurement m;
    m.name = tok[1];
    m.line = n;
    bool ok = true;
    for (const std::string& pair : text::splitNonEmpty(tok[2], ',')) {
      const std::vector<std::string> ab = text::split(pair, '-');
      if (ab.size() != 2 || ab[0].empty() || ab[1].empty() || ab[0] == ab[1]) {
        problems.push_back(
            problem(s, n, m.name, "'" + pair + "' is not a marker pair <A>-<B> of two markers"));
        ok = false;
        continue;
      }
      m.marker_pairs.emplace_back(ab[0], ab[1]);
    }
    for (size_t k = 3; k < tok.size(); ++k) {
      const size_t eq = tok[k].find('=');
      const std::string key = tok[k].substr(0, eq);
      const std::string value = eq == std::string::npos ? "" : tok[k].substr(eq + 1);
      if (key == "bodies" && !value.empty()) {
        m.bodies = text::splitNonEmpty(value, ',');
      } else if (key == "axes" && !value.empty()) {
        bool axes[3] = {false, false, false};
        for (char c : value) {
          if (c < 'x' || c > 'z' || axes[c - 'x']) {
            problems.push_back(
                problem(s, n, m.name, "axes='" + value + "': expected distinct letters x, y, z"));
            ok = false;
            break;
          }
          axes[c - 'x'] = true;
        }
        std::copy(axes, axes + 3, m.axes);
      } else {
        problems.push_back(problem(
            s, n, m.name, "unknown or empty key '" + tok[k] + "' (expected bodies=, axes=)"));
        ok = false;
      }
    }
    if (m.bodies.empty()) {
      problems.push_back(problem(s, n, m.name, "no bodies= given"));
      ok = false;
    }
    for (const ScaleMeasurement& other : s.measurements)
      if (other.name == m.name) {
        problems.push_back(problem(
            s, n, m.name, "duplicate measurement name (line " + std::to_string(other.line) + ")"));
        ok = false;
      }
    if (ok) s.measurements.push_back(std::move(m));
  }
  if (!problems.empty()) throw InputError(problems);
  return s;
}

ScaleSetup readScaleSetup(const std::string& path) {
  return parseScaleSetup(readInputFile(path, "scale setup"), path);
}

std::vector<std::string> measurementBodies(const ScaleSetup& setup, const ScaleMeasurement& m,
                                           const Model& model) {
  std::vector<std::string> out;
  std::vector<Diagnostic> problems;
  auto add = [&](const std::string& b) {
    if (std::find(out.begin(), out.end(), b) == out.end()) out.push_back(b);
  };
  for (const std::string& item : m.bodies) {
    if (!item.empty() && item[0] == '@') {
      const std::string region = item.substr(1);
      size_t before = out.size();
      for (const Body& b : model.bodies)
        if (b.region == region) add(b.name);
      if (out.size() == before)
        problems.push_back(problem(setup, m.line, m.name, "no body of region '" + region + "'"));
    } else if (model.findBody(item) >= 0) {
      add(item);
    } else {
      problems.push_back(problem(setup, m.line, m.name, "unknown body '" + item + "'"));
    }
  }
  if (!problems.empty()) throw InputError(problems);
  return out;
}

StaticFit fitStaticFrames(const SomatoSystem& system, const StaticTrial& trial, const IkOptions& ik,
                          std::vector<SimTK::State>* states) {
  const int ncol = static_cast<int>(trial.marker_names.size());
  if (trial.xyz_m.cols() != 3 * ncol)
    throw std::invalid_argument("fitStaticFrames: the trial has " +
                                std::to_string(trial.xyz_m.cols()) + " columns for " +
                                std::to_string(ncol) + " markers");
  MarkerIk solver(system, ikNames(trial), ik);
  SimTK::State state = system.makeDefaultState();
  StaticFit fit;
  Eigen::MatrixX3d obs(ncol, 3);
  if (states) states->clear();
  int frames = 0;
  std::vector<double> sum2(ncol, 0.0);
  std::vector<int> seen(ncol, 0);
  for (Eigen::Index f = 0; f < trial.xyz_m.rows(); ++f) {
    for (int k = 0; k < ncol; ++k) obs.row(k) = trial.xyz_m.block<1, 3>(f, 3 * k);
    const IkFrameResult r = solver.solveFrame(obs, state);
    if (states) states->push_back(state);
    if (ikFrameFailed(r.status.code)) continue;
    ++frames;
    fit.mean_rms_m += r.rms_error_m;
    const Eigen::MatrixX3d p = solver.markerPositions(state);
    for (int k = 0; k < ncol; ++k) {
      const double e = (p.row(k) - obs.row(k)).norm();
      if (!std::isfinite(e)) continue;
      sum2[k] += e * e;
      ++seen[k];
      if (e > fit.max_error_m) {
        fit.max_error_m = e;
        fit.worst_marker = trial.marker_names[k];
      }
    }
  }
  if (frames > 0) fit.mean_rms_m /= frames;
  for (int k = 0; k < ncol; ++k)
    if (seen[k] > 0)
      fit.marker_rms_m.emplace_back(trial.marker_names[k], std::sqrt(sum2[k] / seen[k]));
  std::sort(fit.marker_rms_m.begin(), fit.marker_rms_m.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  return fit;
}

ModelScalingResult scaleModelToTrial(const Model& model, const StaticTrial& trial,
                                     const ScaleSetup* setup, const ModelScalingOptions& options) {
  const int ncol = static_cast<int>(trial.marker_names.size());
  if (trial.xyz_m.cols() != 3 * ncol)
    throw std::invalid_argument("scaleModelToTrial: the trial has " +
                                std::to_string(trial.xyz_m.cols()) + " columns for " +
                                std::to_string(ncol) + " markers");
  if (options.height_m && (!std::isfinite(*options.height_m) || !(*options.height_m > 0)))
    throw InputError({{"", 0, "height", "", "the subject height must be finite and > 0 m"}});
  if (!std::isfinite(options.mass_kg))
    throw InputError({{"", 0, "mass", "", "the subject mass must be finite"}});

  ModelScalingResult result;
  // Measurements: bodies, axes and observed pairs.
  struct Active {
    const ScaleMeasurement* m;
    std::vector<std::string> bodies;
    std::vector<std::pair<int, int>> cols;
  };
  std::vector<Active> active;
  std::map<std::string, std::array<int, 3>> covered;  // body -> measurement per axis (-1 none)
  for (const Body& b : model.bodies) covered[b.name] = {-1, -1, -1};
  if (setup) {
    std::vector<Diagnostic> problems;
    for (const ScaleMeasurement& m : setup->measurements) {
      Active a{&m, measurementBodies(*setup, m, model), {}};
      for (const auto& [pa, pb] : m.marker_pairs) {
        for (const std::string& name : {pa, pb})
          if (model.findMarker(name) < 0)
            problems.push_back(
                problem(*setup, m.line, m.name, "unknown model marker '" + name + "'"));
        const int ca = column(trial, pa), cb = column(trial, pb);
        if (ca >= 0 && cb >= 0 && std::isfinite(meanDistance(trial.xyz_m, ca, cb)))
          a.cols.emplace_back(ca, cb);
      }
      if (a.cols.empty())
        problems.push_back(problem(*setup, m.line, m.name,
                                   "no marker pair of this measurement is observed in the trial"));
      for (const std::string& b : a.bodies)
        for (int ax = 0; ax < 3; ++ax) {
          if (!m.axes[ax]) continue;
          int& c = covered[b][ax];
          if (c >= 0)
            problems.push_back(problem(*setup, m.line, m.name,
                                       "body '" + b + "' axis " + std::string(1, char('x' + ax)) +
                                           " is already scaled by measurement '" +
                                           setup->measurements[c].name + "'"));
          c = static_cast<int>(&m - setup->measurements.data());
        }
      active.push_back(std::move(a));
    }
    if (!problems.empty()) throw InputError(problems);
  }
  if (options.height_m) {
    const std::optional<double> stature =
        options.model_stature_m ? options.model_stature_m
                                : (setup ? setup->model_stature_m : std::optional<double>());
    if (!stature || !std::isfinite(*stature) || !(*stature > 0))
      throw InputError({{setup ? setup->file : "", 0, "stature", "",
                         "height scaling needs the model's stature (a 'stature' line in the "
                         "setup or the option)"}});
    result.height_factor = *options.height_m / *stature;
  }

  // Factors from the measurement factors s_m (index into `active`).
  std::vector<double> s(active.size(), 1.0);
  std::map<int, int> active_of;  // setup measurement index -> active index
  for (size_t i = 0; i < active.size(); ++i)
    active_of[static_cast<int>(active[i].m - setup->measurements.data())] = static_cast<int>(i);
  auto factors = [&]() {
    ScaleFactors f;
    for (const auto& [body, by_axis] : covered) {
      Vec3 v;
      for (int ax = 0; ax < 3; ++ax)
        v[ax] = by_axis[ax] >= 0 ? s[active_of[by_axis[ax]]] : result.height_factor;
      f[body] = v;
    }
    return f;
  };
  for (const auto& [body, by_axis] : covered)
    if (result.height_factor != 1 && (by_axis[0] < 0 || by_axis[1] < 0 || by_axis[2] < 0))
      result.height_bodies.push_back(body);

  ScaleOptions scale_options;
  if (options.mass_kg > 0) scale_options.mass_kg = options.mass_kg;
  scale_options.scale_max_force = options.scale_max_force;
  scale_options.name = options.name;

  const bool have_frames = ncol > 0 && trial.xyz_m.rows() > 0;
  const IkOptions& ik = options.ik;
  IkOptions measure_ik = options.ik;  // the model distances: joints the markers determine
  if (have_frames) {
    const SomatoSystem system0(model);
    if (measure_ik.joints.empty()) {
      measure_ik.joints = determinedJoints(system0);
      measure_ik.regularization = 0;
    }
    result.before = fitStaticFrames(system0, trial, ik);
  }
  for (const Active& a : active) {
    MeasurementResult r;
    r.name = a.m->name;
    r.bodies = a.bodies;
    for (const auto& [ca, cb] : a.cols)
      r.pairs.push_back({trial.marker_names[ca], trial.marker_names[cb],
                         meanDistance(trial.xyz_m, ca, cb), 0, 0});
    result.measurements.push_back(std::move(r));
  }

  // Scale passes: model distances at the IK poses of the model being scaled.
  const int passes = std::max(1, options.passes);
  bool converged = false;
  for (int pass = 0; pass <= passes && !active.empty() && !converged; ++pass) {
    converged = true;
    const SomatoSystem system(scaleModel(model, factors(), scale_options));
    std::vector<SimTK::State> states;
    fitStaticFrames(system, trial, measure_ik, &states);
    MarkerIk solver(system, ikNames(trial), measure_ik);
    const Eigen::MatrixXd p = modelPositions(system, solver, states, ncol);
    for (size_t i = 0; i < active.size(); ++i) {
      MeasurementResult& r = result.measurements[i];
      double ratio = 0;
      for (size_t k = 0; k < active[i].cols.size(); ++k) {
        const double d = meanDistance(p, active[i].cols[k].first, active[i].cols[k].second);
        if (pass == 0) r.pairs[k].model_unscaled_m = d;
        r.pairs[k].model_scaled_m = d;
        ratio += r.pairs[k].experimental_m / d;
      }
      ratio /= static_cast<double>(active[i].cols.size());
      r.last_ratio = ratio;
      if (std::abs(ratio - 1) > options.tolerance) converged = false;
    }
    // Converged (or out of passes): this evaluation reports the final model.
    if (converged || pass == passes) break;
    for (size_t i = 0; i < active.size(); ++i) s[i] *= result.measurements[i].last_ratio;
    result.passes = pass + 1;
  }
  for (size_t i = 0; i < active.size(); ++i) result.measurements[i].factor = s[i];
  result.factors = factors();
  Model scaled = scaleModel(model, result.factors, scale_options);

  // Marker placement: the mean body-frame position of the observations over the frames.
  if (options.placement != MarkerPlacement::None && have_frames) {
    std::vector<int> moved;  // trial columns
    for (int k = 0; k < ncol; ++k) {
      const std::string& name = trial.marker_names[k];
      if (name.empty() || scaled.findMarker(name) < 0) continue;
      if (options.placement == MarkerPlacement::Created && !options.created_markers.count(name))
        continue;
      moved.push_back(k);
    }
    // The poses of the placement: from the fixed markers alone when there are enough of them
    // (the markers being placed have weight 0), so that a cluster's first-guess position
    // cannot bend the joints it spans towards the regularised default pose (a walking trial's
    // swing knee); else every marker, iterated to a fixed point.
    IkOptions place_ik = ik;
    int fixed_observed = 0;
    for (int k = 0; k < ncol; ++k)
      if (!trial.marker_names[k].empty() &&
          std::find(moved.begin(), moved.end(), k) == moved.end())
        ++fixed_observed;
    const bool from_landmarks = options.place_from_fixed_markers && fixed_observed >= 3 &&
                                options.placement == MarkerPlacement::Created;
    if (from_landmarks)
      for (int k : moved) place_ik.weights[trial.marker_names[k]] = 0;
    double moved_by = 1;
    for (int round = 0; round < options.passes && !moved.empty() &&
                    moved_by > options.placement_tolerance_m;
         ++round) {
      moved_by = 0;
      result.placement_rounds = round + 1;
      const SomatoSystem system(scaled);
      std::vector<SimTK::State> states;
      fitStaticFrames(system, trial, place_ik, &states);
      for (SimTK::State& st : states) system.system().realize(st, SimTK::Stage::Position);
      for (int k : moved) {
        Marker& mk = scaled.markers[scaled.findMarker(trial.marker_names[k])];
        const int link = system.topology().findLink(mk.body);
        Vec3 sum = Vec3::Zero();
        int n = 0;
        for (size_t f = 0; f < states.size(); ++f) {
          const Vec3 o = trial.xyz_m.block<1, 3>(f, 3 * k).transpose();
          if (!o.allFinite()) continue;
          const SimTK::Transform X_GB = system.mobilizedBody(link).getBodyTransform(states[f]);
          const SimTK::Vec3 p_B = ~X_GB * SimTK::Vec3(o[0], o[1], o[2]);
          sum += Vec3(p_B[0], p_B[1], p_B[2]);
          ++n;
        }
        if (n == 0) continue;
        moved_by = std::max(moved_by, (sum / n - mk.position_m).norm());
        mk.position_m = sum / n;
      }
      if (from_landmarks) break;  // the poses do not depend on the placed markers: one round
    }
    for (int k : moved) result.placed_markers.push_back(trial.marker_names[k]);
  }
  if (have_frames) {
    const SomatoSystem system(scaled);
    result.after = fitStaticFrames(system, trial, ik);
  }
  result.mass_kg = totalMass(scaled);
  result.model = std::move(scaled);
  return result;
}

}  // namespace somato
