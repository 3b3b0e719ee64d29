// The analysis pipeline (see analysis.h).
#include <somato/plugin/analysis/analysis.h>

#include <somato/core/model/musculotendon.h>

#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/failure_load.h>
#include <somato/core/model/musculotendon.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/lab_frame.h>
#include <somato/core/motion/marker_map.h>
#include <somato/plugin/kinematics/marker_ik.h>
#include <somato/plugin/system/convert.h>

#include <algorithm>
#include <cctype>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace somato {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The median of `v` (the upper one of an even count; NaN if empty).
double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

/// Automatic plates: candidate points (marker centroids from the C3D, else body origins from
/// the motion, both in the model frame), the assignment (reported, its warnings kept) and
/// the tracks it gives.
std::vector<LoadTrack> automaticPlateTracks(const ExternalLoadsSpec& spec, const C3dFile& c3d,
                                            const C3dLoadOptions& o, const SomatoSystem& system,
                                            const InverseDynamics& id, AnalysisInput& input) {
  const Topology& topo = system.topology();
  const PlateAssignmentSpec& ps = spec.plates;
  std::vector<std::string> bodies = ps.candidate_bodies;
  if (bodies.empty())
    for (const Link& L : topo.links) {
      std::string n = L.name;
      for (char& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (!L.is_virtual && (n.rfind("calcn", 0) == 0 || n.rfind("foot", 0) == 0))
        bodies.push_back(L.name);
    }
  for (const auto& bm : ps.candidate_markers)
    if (std::find(bodies.begin(), bodies.end(), bm.first) == bodies.end())
      bodies.push_back(bm.first);
  const std::string& model_file = system.model().source_file;
  if (bodies.empty())
    throw InputError(
        {{model_file, 0, "", "",
          "--platform auto: the model has no body named calcn* or foot*; name the candidates "
          "with --platform-bodies"}});
  // Candidate links (every unknown body reported at once).
  std::vector<Diagnostic> problems;
  std::vector<int> links;
  for (const std::string& b : bodies) {
    try {
      links.push_back(id.loadLink(b));
    } catch (const std::invalid_argument& e) {
      problems.push_back(
          {model_file, 0, "", "", "--platform auto: candidate body: " + std::string(e.what())});
    }
  }
  if (!problems.empty()) throw InputError(problems);
  // Their points: marker centroids, or body origins along the motion.
  const FilteredMotion& motion = input.motion;
  std::vector<CandidatePoints> candidates;
  std::vector<std::size_t> from_motion;
  const Eigen::Index n = motion.time_s.size();
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const auto it = std::find_if(ps.candidate_markers.begin(), ps.candidate_markers.end(),
                                 [&](const auto& bm) { return bm.first == bodies[i]; });
    if (it != ps.candidate_markers.end()) {
      candidates.push_back(markerCentroidPoints(c3d, bodies[i], it->second, o));
    } else {
      CandidatePoints c;
      c.body = bodies[i];
      c.what = "body origin";
      c.time_s = motion.time_s;
      c.point_m.resize(3, n);
      candidates.push_back(std::move(c));
      from_motion.push_back(i);
    }
  }
  if (!from_motion.empty()) {
    SimTK::State state = system.makeDefaultState();
    for (Eigen::Index f = 0; f < n; ++f) {
      system.setCoordinates(state, motion.coordinates.row(f).transpose());
      system.system().realize(state, SimTK::Stage::Position);
      for (std::size_t i : from_motion)
        candidates[i].point_m.col(f) =
            toEigen(system.mobilizedBody(links[i]).getBodyOriginLocation(state));
    }
  }
  // The assignment and its tracks.
  const PlateAssignment a =
      assignPlatesToBodies(plateSignalsFromC3d(c3d, o), candidates, ps.thresholds, c3d.path);
  PlateAssignmentReport report;
  report.file = c3d.path;
  for (const CandidatePoints& c : candidates) {
    report.body.push_back(c.body);
    report.what.push_back(c.what);
  }
  report.assignment = a;
  input.plate_assignment = std::move(report);
  input.warnings.insert(input.warnings.end(), a.warnings.begin(), a.warnings.end());
  return loadTracksFromC3dAssignment(c3d, o, candidates, a);
}

/// R_ML of a C3D lab detected from its markers (ExternalLoadsSpec::lab_frame "auto" or
/// "auto,up=A"): labels without subject prefixes that name model markers (first of each).
Eigen::Matrix3d detectedC3dLab(const std::string& spec, const C3dFile& c3d,
                               const SomatoSystem& system, AnalysisInput& input) {
  std::string fixed_up;
  const std::string rest = spec.substr(4);  // after "auto"
  if (!rest.empty()) {
    if (rest.rfind(",up=", 0) != 0)
      throw std::invalid_argument("lab frame '" + spec + "': expected auto or auto,up=A");
    fixed_up = rest.substr(4);
  }
  const Model& model = system.model();
  std::vector<std::string> names;
  std::vector<int> points;
  for (int k = 0; k < c3d.pointCount(); ++k) {
    const std::string name = stripSubjectPrefix(c3d.point_labels[k]);
    if (model.findMarker(name) >= 0 && std::find(names.begin(), names.end(), name) == names.end()) {
      names.push_back(name);
      points.push_back(k);
    }
  }
  if (names.empty())
    throw InputError({{c3d.path, 0, "lab frame", "",
                       "cannot detect the lab frame: no point label names a marker of model '" +
                           model.name + "'; give --lab-up and --lab-forward"}});
  SimTK::State state = system.makeDefaultState();
  system.system().realize(state, SimTK::Stage::Position);
  const Eigen::Matrix3Xd model_points = MarkerIk(system, names).markerPositions(state).transpose();
  Eigen::MatrixXd lab(c3d.frames, 3 * names.size());
  Eigen::VectorXd time_s(c3d.frames);
  for (int f = 0; f < c3d.frames; ++f) time_s[f] = f / c3d.point_rate_Hz;
  for (size_t j = 0; j < names.size(); ++j)
    lab.middleCols<3>(3 * j) = c3d.points.middleCols<3>(3 * points[j]) * c3d.point_to_m;
  const LabFrameDetection d = detectLabFrameInTrial(model_points, lab, time_s, c3d.path, fixed_up);
  input.lab_decision = d.decision;
  return d.R_model_lab;
}

/// The tracks of every source of `spec`, bodies renamed by spec.body_map.
std::vector<LoadTrack> gatherTracks(const ExternalLoadsSpec& spec, const SomatoSystem& system,
                                    const InverseDynamics& id, AnalysisInput& input) {
  std::vector<Diagnostic>& warnings = input.warnings;
  std::vector<LoadTrack> tracks;
  if (!spec.somato_table_path.empty()) {
    const Table t = readSto(spec.somato_table_path);
    warnings.insert(warnings.end(), t.warnings.begin(), t.warnings.end());
    auto body_problem = [&](const std::string& body) -> std::string {
      try {
        id.loadLink(body);
        return "";
      } catch (const std::invalid_argument& e) {
        return e.what();
      }
    };
    for (LoadTrack& tr : loadTracksFromSomatoTable(t, spec.somato_table_path, body_problem))
      tracks.push_back(std::move(tr));
  }
  if (!spec.opensim_xml_path.empty())
    for (LoadTrack& tr :
         readExternalLoads(spec.opensim_xml_path, spec.opensim_data_path, &warnings))
      tracks.push_back(std::move(tr));
  if (!spec.c3d_path.empty()) {
    const C3dFile c3d = readC3d(spec.c3d_path);
    warnings.insert(warnings.end(), c3d.warnings.begin(), c3d.warnings.end());
    C3dLoadOptions o;
    o.plate_bodies = spec.plates.plates;
    o.R_model_lab = spec.lab_frame.rfind("auto", 0) == 0
                        ? detectedC3dLab(spec.lab_frame, c3d, system, input)
                        : labToModelRotation(spec.lab_frame);
    o.lab_origin_in_model_m = spec.lab_origin_m;
    for (LoadTrack& tr : spec.plates.automatic
                             ? automaticPlateTracks(spec, c3d, o, system, id, input)
                             : loadTracksFromC3d(c3d, o))
      tracks.push_back(std::move(tr));
  }
  for (LoadTrack& tr : tracks)
    for (const auto& [from, to] : spec.body_map) {
      if (tr.body == from) tr.body = to;
      if (tr.force_frame == from) tr.force_frame = to;
      if (tr.point_frame == from) tr.point_frame = to;
    }
  return tracks;
}

/// Resolves the tracks' bodies against the model and resamples them onto the motion's grid
/// (every problem reported at once).
void resolveLoads(const std::vector<LoadTrack>& tracks, const InverseDynamics& id, double cutoff_Hz,
                  AnalysisInput& input) {
  std::vector<Diagnostic> problems;
  auto frameLink = [&](const std::string& name, const LoadTrack& tr, const char* what) {
    if (name == "ground") return -1;
    try {
      return id.loadLink(name);
    } catch (const std::invalid_argument& e) {
      problems.push_back({"", 0, "", "", tr.source + ": " + what + ": " + e.what()});
      return -2;
    }
  };
  for (const LoadTrack& tr : tracks) {
    SourceLoad r;
    int bad = 0;
    try {
      r.link = id.loadLink(tr.body);
    } catch (const std::invalid_argument& e) {
      problems.push_back({"", 0, "", "", tr.source + ": applied to body: " + e.what()});
      bad = 1;
    }
    r.force_link = frameLink(tr.force_frame, tr, "force expressed in");
    r.point_link = tr.has_point ? frameLink(tr.point_frame, tr, "point expressed in") : -1;
    if (bad || r.force_link == -2 || r.point_link == -2) continue;
    r.has_force = tr.has_force;
    r.has_point = tr.has_point;
    r.has_torque = tr.has_torque;
    try {
      input.load_values.push_back(resampleLoadTrack(tr, input.motion.time_s, cutoff_Hz));
    } catch (const InputError& e) {
      problems.insert(problems.end(), e.problems().begin(), e.problems().end());
      continue;
    }
    input.loads.push_back(r);
  }
  if (!problems.empty()) throw InputError(problems);
  // Labels: the body, or body_<name> when several loads act on one body.
  for (std::size_t k = 0; k < tracks.size(); ++k) {
    int same = 0;
    for (const LoadTrack& o : tracks) same += o.body == tracks[k].body;
    input.load_labels.push_back(same > 1 ? tracks[k].body + "_" + tracks[k].name : tracks[k].body);
  }
}

/// A source load in ground at a state realized to Position.
void toGround(const SomatoSystem& system, const SimTK::State& state, const SourceLoad& L,
              ExternalLoad& e) {
  e.link = L.link;
  Vec3 F = L.force_N, T = L.torque_Nm;
  if (!L.has_force) F.setZero();
  if (!L.has_torque) T.setZero();
  if (L.force_link >= 0) {
    const SimTK::Rotation& R = system.mobilizedBody(L.force_link).getBodyRotation(state);
    F = toEigen(R * toSimTK(F));
    T = toEigen(R * toSimTK(T));
  }
  e.force_G_N = F;
  e.moment_G_Nm = T;
  if (L.has_point)
    e.point_G_m = L.point_link >= 0
                      ? toEigen(system.mobilizedBody(L.point_link).getBodyTransform(state) *
                                toSimTK(L.point_m))
                      : L.point_m;
  else
    e.point_G_m = toEigen(system.mobilizedBody(L.link).getBodyOriginLocation(state));
}

/// True if DOF `dof` is a translation (N) rather than a rotation (N m): the last three DOFs of
/// a free joint, a custom joint's translational coordinates.
bool isTranslationDof(const Topology& topo, int dof) { return topo.dof_translation[dof] != 0; }

void checkSize(const Eigen::VectorXd& v, int n, const char* what) {
  if (v.size() != n)
    throw std::invalid_argument(std::string("analyzeFrame: ") + what + " has size " +
                                std::to_string(v.size()) + ", expected " + std::to_string(n));
}

}  // namespace

std::vector<std::string> PlateAssignmentReport::lines() const {
  std::vector<std::string> out;
  for (const PlateContact& c : assignment.contacts)
    if (c.candidate >= 0) {
      std::ostringstream os;
      os << file << ": force platform " << c.plate << ", " << c.start_s << "-" << c.end_s
         << " s: on '" << body[c.candidate] << "' (" << what[c.candidate]
         << ", median distance to the CoP " << c.median_distance_m << " m)";
      out.push_back(os.str());
    }
  return out;
}

namespace {
int countFailed(const std::vector<FrameStatus>& status) {
  return static_cast<int>(
      std::count_if(status.begin(), status.end(), [](const FrameStatus& s) { return !s.ok(); }));
}
}  // namespace

int DistributionRun::failedFrames() const { return countFailed(status); }

int AnalysisResult::failedFrames() const { return countFailed(status); }

const std::vector<std::string>& distributionMetricLabels() {
  static const std::vector<std::string> labels = {
      "status",      "iterations",     "time_s",       "torque_residual_sq",
      "tension_deviation_sq", "at_bound", "objective", "kkt_residual",
      "balance_rel", "max_activation", "over_failure", "reserve_max",
      "root_force_N", "root_moment_Nm"};
  return labels;
}

// ---- workspace --------------------------------------------------------------------------

AnalysisWorkspace::AnalysisWorkspace(const Analysis& analysis)
    : analysis_(analysis),
      state_(analysis.system().makeDefaultState()),
      id_(analysis.system()),
      vl_(analysis.virtualLinks()),
      kin_(analysis.system()) {
  for (const DistributionMethod& m : analysis.options().distribution.methods)
    distributors_.emplace_back(analysis.problem(), m.formulation, m.solver,
                               analysis.options().distribution.solver);
  q_links_ = analysis.system().getCoordinates(state_);
}

void AnalysisWorkspace::reset() {
  state_ = analysis_.system().makeDefaultState();
  q_links_ = analysis_.system().getCoordinates(state_);
  for (ForceDistributor& d : distributors_) d.resetWarmStart();
}

// ---- analysis ---------------------------------------------------------------------------

Analysis::Analysis(const SomatoSystem& system, AnalysisOptions options)
    : system_(system),
      options_(std::move(options)),
      vl_(system_, options_.virtual_links),  // throws for bad options
      loads_check_(system) {
  const DistributionSettings& d = options_.distribution;
  for (const DistributionMethod& m : d.methods)
    if (!isSupported(m.formulation, m.solver))
      throw std::invalid_argument(std::string("solver ") + toString(m.solver) +
                                  " does not implement " + toString(m.formulation));
  buildProblem();
  for (const DistributionMethod& m : d.methods) {
    std::string why;
    if (!isSupported(problem_, m.formulation, m.solver, &why))
      throw std::invalid_argument(std::string("solver ") + toString(m.solver) + " cannot solve " +
                                  toString(m.formulation) + " for this problem: " + why);
  }
}

void Analysis::buildProblem() {
  const DistributionSettings& d = options_.distribution;
  problem_ = makeDistributionProblem(system_.model(), d.default_max_force_N);
  problem_.w_LP = d.w_LP;
  problem_.w_QP = d.w_QP;
  problem_.w_residual = d.w_residual;
  const Model& model = system_.model();
  const Topology& topo = system_.topology();
  const int nw = static_cast<int>(model.wires.size());
  const int nl = static_cast<int>(problem_.kind.size());
  path_count_ = nl;
  Eigen::VectorXd default_length_m;  // every path at the default pose
  {  // every path's law (lengths at the default pose for slack lengths the model leaves out)
    StateWireKinematics kin(system_);
    const SimTK::State s0 = system_.makeDefaultState();
    system_.system().realize(s0, SimTK::Stage::Position);
    kin.computeLengths(s0);
    default_length_m = kin.data().length_m;
    laws_ = resolveForceParameters(model, default_length_m);
  }
  passive_.assign(nl, false);
  muscle_.assign(nl, false);
  failure_N_.resize(nl);
  for (int i = 0; i < nl; ++i) {
    failure_N_[i] = failureLoadN(model, i);
    muscle_[i] = i < nw && model.wires[i].kind == WireKind::Muscle;
  }
  const bool physiological = d.preset == DistributionPreset::Physiological;
  const ResidualRows rows = physiological ? ResidualRows::Root : options_.residual_rows;
  residual_dofs_ = somato::residualDofs(model, topo, rows);
  problem_.a_tau = distributedDofWeights(model, topo, rows);
  for (int j = 0; j < topo.ndof; ++j)
    if (!topo.links[topo.dof_link[j]].is_virtual &&
        !std::binary_search(residual_dofs_.begin(), residual_dofs_.end(), j))
      reserve_dofs_.push_back(j);
  if (!physiological) {
    if (options_.ground.predict)
      throw std::invalid_argument(
          "predicted ground contact needs the physiological preset (its criterion forms)");
    if (d.nominal_tension_N)
      problem_.nominal_tension_N = Eigen::VectorXd::Constant(nl, *d.nominal_tension_N);
    problem_.nominal_tension = d.nominal_tension;
    return;
  }
  // The physiological preset (docs/force-distribution.md, "Physiological preset").
  for (const DistributionMethod& m : d.methods)
    if (m.formulation != DistributionFormulation::WeightedSquares &&
        m.formulation != DistributionFormulation::WeightedCubes &&
        m.formulation != DistributionFormulation::MinMax)
      throw std::invalid_argument(std::string("the physiological preset solves the criterion "
                                              "forms (weighted-squares, weighted-cubes, "
                                              "min-max), not ") +
                                  toString(m.formulation) + "; use the paper preset");
  if (d.nominal_tension_N || d.nominal_tension)
    throw std::invalid_argument(
        "nominal tensions are the paper preset's: the physiological preset takes them from "
        "the path law");
  const PhysiologicalOptions& ph = d.physiological;
  if (!(ph.passive_deformation_m > 0) || !(ph.cartilage_deformation_m > 0) ||
      !(ph.passive_weight > 0) ||
      !(ph.reserve_optimal_torque_Nm > 0) || !(ph.reserve_optimal_force_N > 0) ||
      !(ph.link_tendon_scale > 0))
    throw std::invalid_argument("physiological options: every constant must be > 0");
  const double inf = std::numeric_limits<double>::infinity();
  problem_.role.assign(nl, PathRole::Criterion);
  problem_.series_with.assign(nl, -1);
  problem_.upper_tension_N = Eigen::VectorXd::Constant(nl, inf);
  problem_.a_f = Eigen::VectorXd::Ones(nl);
  auto onSkeleton = [&](const AttachmentPoint& p) {
    const int link = topo.findLink(p.body);
    return link >= 0 && !topo.links[link].is_virtual;
  };
  auto samePoint = [&](const AttachmentPoint& a, const AttachmentPoint& b) {
    return a.body == b.body && (a.position_m - b.position_m).norm() <= 1e-9 && onSkeleton(a);
  };
  auto makePassive = [&](int i) {
    passive_[i] = true;
    problem_.role[i] = PathRole::Deviation;
    problem_.a_f[i] = ph.passive_weight;
    const double delta =
        i < nw ? ph.passive_deformation_m : ph.cartilage_deformation_m;  // wires, cartilages
    problem_.max_force_N[i] = std::max(laws_[i].stiffness_N_per_m, 1.0) * delta;
  };
  for (int i = 0; i < nw; ++i) {
    const Wire& w = model.wires[i];
    if (w.kind == WireKind::Muscle) {
      if (ph.bound_muscles) problem_.upper_tension_N[i] = problem_.max_force_N[i];
      continue;
    }
    const int m = w.kind == WireKind::Tendon && !w.muscle.empty() ? model.findWire(w.muscle) : -1;
    if (m < 0) {
      makePassive(i);
      continue;
    }
    const Wire& mw = model.wires[m];
    if (samePoint(w.points.front(), mw.points.back()) ||
        samePoint(w.points.back(), mw.points.front())) {
      problem_.series_with[i] = m;  // continues its muscle over a bone point: one tension
      continue;
    }
    problem_.max_force_N[i] = ph.link_tendon_scale * problem_.max_force_N[m];
  }
  for (int i = nw; i < nl; ++i) makePassive(i);
  if (ph.force_length_velocity) {  // muscles whose capacity follows the fibre
    const MuscleCurveParams& c = ph.curves;
    if (!(c.width_gamma > 0) || !(c.af > 0) || !(c.lengthening_plateau > 1) ||
        !(c.min_fraction > 0 && c.min_fraction <= 1))
      throw std::invalid_argument("force-length-velocity curves: gamma and A_f must be > 0, "
                                  "the lengthening plateau > 1, the floor in (0, 1]");
    for (const MusculotendonUnit& u : musculotendonUnits(model)) {
      const int i = u.muscle;
      const Wire& w = model.wires[i];
      FiberMuscle fm;
      fm.path = i;
      fm.unit = u.wires;
      fm.params = c;
      double unit0 = 0;
      for (int p : fm.unit) unit0 += default_length_m[p];
      if (w.optimal_fiber_length_m) {
        fm.params.optimal_fiber_length_m = *w.optimal_fiber_length_m;
        fm.params.tendon_slack_length_m = w.tendon_slack_length_m.value_or(
            std::max(0.0, unit0 - *w.optimal_fiber_length_m));
      } else if (ph.estimate_fiber_lengths) {
        fm.estimated = true;
        fm.params.optimal_fiber_length_m = default_length_m[i];
        fm.params.tendon_slack_length_m = unit0 - default_length_m[i];
      } else {
        continue;
      }
      fm.params.pennation_angle_rad = w.pennation_angle_rad.value_or(0);
      fm.params.max_contraction_velocity_per_s = w.max_contraction_velocity_per_s.value_or(10);
      if (!(fm.params.optimal_fiber_length_m > 0))
        throw std::invalid_argument("force-length-velocity: muscle '" + w.name +
                                    "' has no positive optimal fibre length");
      fiber_muscles_.push_back(std::move(fm));
    }
  }
  for (int j : reserve_dofs_) {
    const double R =
        isTranslationDof(topo, j) ? ph.reserve_optimal_force_N : ph.reserve_optimal_torque_Nm;
    problem_.a_tau[j] = 1.0 / (problem_.w_residual * R * R);
  }
  if (!(ph.link_reaction_force_N >= 0))
    throw std::invalid_argument("physiological options: link_reaction_force_N must be >= 0");
  for (int j = 0; j < topo.ndof; ++j) {
    const Link& L = topo.links[topo.dof_link[j]];
    if (!L.is_virtual) continue;
    problem_.a_tau[j] = inf;  // exact balance
    const bool on_bone = L.parent >= 0 && !topo.links[L.parent].is_virtual;
    if (on_bone && ph.link_reaction_force_N > 0 && isTranslationDof(topo, j))  // wrap reaction
      problem_.a_tau[j] =
          1.0 / (problem_.w_residual * ph.link_reaction_force_N * ph.link_reaction_force_N);
  }
  if (!options_.ground.predict) return;
  // Predicted ground contact: the pyramid-edge unknowns after the paths, the root's rows
  // penalised (the contacts are to carry them).
  const GroundContactSettings& g = options_.ground;
  if (!(g.root_optimal_force_N > 0) || !(g.root_optimal_moment_Nm > 0) ||
      !(g.floor_percentile >= 0 && g.floor_percentile <= 1))
    throw std::invalid_argument("ground contact: root optimal forces must be > 0 and the floor "
                                "percentile in [0, 1]");
  contact_ = std::make_shared<const GroundContact>(system_, g.contact);
  const int nc = contact_->edgeCount();
  const int n_all = nl + nc;
  problem_.kind.resize(n_all, PathKind::PullOnly);
  problem_.names.insert(problem_.names.end(), contact_->unknownNames().begin(),
                        contact_->unknownNames().end());
  problem_.max_force_N.conservativeResize(n_all);
  problem_.max_force_N.tail(nc) = contact_->capacity_N();
  problem_.upper_tension_N.conservativeResize(n_all);
  problem_.upper_tension_N.tail(nc) = contact_->capacity_N();
  problem_.a_f.conservativeResize(n_all);
  problem_.a_f.tail(nc).setOnes();
  problem_.role.resize(n_all, PathRole::Criterion);
  problem_.series_with.resize(n_all, -1);
  failure_N_.conservativeResize(n_all);
  failure_N_.tail(nc).setConstant(inf);
  passive_.resize(n_all, false);
  muscle_.resize(n_all, false);
  for (int j : residual_dofs_) {
    const double R =
        isTranslationDof(topo, j) ? g.root_optimal_force_N : g.root_optimal_moment_Nm;
    problem_.a_tau[j] = 1.0 / (problem_.w_residual * R * R);
  }
  for (const ContactFoot& foot : contact_->feet())
    for (const char* q : {"_fx", "_fy", "_fz", "_copx", "_copy", "_copz", "_tn"})
      grf_labels_.push_back(foot.name + q);
}

namespace {
/// out = [A; B] (rows of B under A's), both row-major with fixed patterns: built once, then
/// only the values are copied.
void stackRows(const SparseMatrixRM& A, const SparseMatrixRM& B, SparseMatrixRM& out) {
  const Eigen::Index nnz = A.nonZeros() + B.nonZeros();
  if (out.rows() != A.rows() + B.rows() || out.cols() != A.cols() || out.nonZeros() != nnz ||
      !out.isCompressed() || !A.isCompressed() || !B.isCompressed()) {
    std::vector<Eigen::Triplet<double, int>> t;
    t.reserve(static_cast<std::size_t>(nnz));
    for (int r = 0; r < A.outerSize(); ++r)
      for (SparseMatrixRM::InnerIterator it(A, r); it; ++it) t.emplace_back(r, it.col(), 1.0);
    for (int r = 0; r < B.outerSize(); ++r)
      for (SparseMatrixRM::InnerIterator it(B, r); it; ++it)
        t.emplace_back(static_cast<int>(A.rows()) + r, it.col(), 1.0);
    out.resize(A.rows() + B.rows(), A.cols());
    out.setFromTriplets(t.begin(), t.end());  // explicit entries, values set below
    out.makeCompressed();
    if (out.nonZeros() != nnz)
      throw std::logic_error("stackRows: duplicate entries in the rows' patterns");
  }
  std::copy(A.valuePtr(), A.valuePtr() + A.nonZeros(), out.valuePtr());
  std::copy(B.valuePtr(), B.valuePtr() + B.nonZeros(), out.valuePtr() + A.nonZeros());
}
}  // namespace

AnalysisInput Analysis::prepare(const std::string& motion_path) const {
  const Table table = readSto(motion_path);
  const Eigen::MatrixXd coords =
      poseCoordinatesFromTable(table, system_.model(), system_.topology(), motion_path);
  std::vector<Diagnostic> warnings = table.warnings;
  AnalysisInput input = prepare(table.time_s, coords, motion_path);
  warnings.insert(warnings.end(), input.warnings.begin(), input.warnings.end());
  input.warnings = std::move(warnings);
  return input;
}

AnalysisInput Analysis::prepare(const Eigen::VectorXd& time_s, const Eigen::MatrixXd& coordinates,
                                const std::string& label) const {
  AnalysisInput input;
  input.label = label;
  try {
    input.motion = filterMotion(system_.topology(), time_s, coordinates, options_.filter);
  } catch (const std::invalid_argument& e) {
    throw InputError({{label, 0, "", "", e.what()}});
  }
  gatherLoads(input);
  if (contact_) chooseFloor(input);
  return input;
}

void Analysis::chooseFloor(AnalysisInput& input) const {
  const GroundContactSettings& g = options_.ground;
  input.floor_height_m = g.contact.floor_height_m;
  std::ostringstream os;
  if (!g.floor_from_motion || input.motion.time_s.size() == 0) {
    os << "floor at " << input.floor_height_m << " m (given)";
    input.floor_decision = os.str();
    return;
  }
  // The lowest contact point that stands still (speed below the contact's full-strength
  // speed) in every frame where one does, along the floor normal.
  SimTK::State state = system_.makeDefaultState();
  GroundContactFrame frame;
  const Eigen::Index n = input.motion.time_s.size();
  std::vector<double> lowest;
  std::vector<double> lowest_v[3];  // velocity (relative to the floor) of each frame's lowest point
  const double h0 = g.contact.floor_height_m;
  for (Eigen::Index f = 0; f < n; ++f) {
    system_.setCoordinates(state, input.motion.coordinates.row(f).transpose());
    system_.setSpeeds(state, input.motion.speeds.row(f).transpose());
    system_.system().realize(state, SimTK::Stage::Position);
    contact_->evaluate(state, frame);
    double h = std::numeric_limits<double>::infinity();
    for (Eigen::Index c = 0; c < frame.height_m.size(); ++c)
      if (frame.speed_m_per_s[c] <= g.contact.speed_full_m_per_s)
        h = std::min(h, frame.height_m[c] + h0);  // height above the plane n . p = 0
    if (std::isfinite(h)) lowest.push_back(h);
    Eigen::Index c_low = 0;
    frame.height_m.minCoeff(&c_low);
    const Vec3 v = frame.v_GP_m_per_s[c_low] - g.contact.floor_velocity_G_m_per_s;
    for (int i = 0; i < 3; ++i) lowest_v[i].push_back(v[i]);
  }
  // Few points standing still: say how the lowest ones move (a treadmill's belt carries them).
  std::string hint;
  if (static_cast<Eigen::Index>(lowest.size()) < n / 2) {
    std::ostringstream h;
    h << "; only " << lowest.size() << " of " << n
      << " frames have a contact point standing still: the lowest point of each frame moves at a "
         "median ("
      << median(lowest_v[0]) << ", " << median(lowest_v[1]) << ", " << median(lowest_v[2])
      << ") m/s relative to the floor; on a treadmill give the belt's velocity "
         "(GroundContactOptions::floor_velocity_G_m_per_s, --floor-velocity)";
    hint = h.str();
  }
  if (lowest.empty()) {
    os << "floor at " << input.floor_height_m << " m (given: no contact point stands still in "
       << "any frame)" << hint;
    input.floor_decision = os.str();
    return;
  }
  input.floor_height_m = estimateFloorHeight(lowest, g.floor_percentile);
  os << "floor at " << input.floor_height_m << " m: the quantile " << g.floor_percentile
     << " (estimateFloorHeight) of the lowest contact point standing still, over the "
     << lowest.size()
     << " of " << n << " frames that have one (lowest "
     << *std::min_element(lowest.begin(), lowest.end()) << " m, highest "
     << *std::max_element(lowest.begin(), lowest.end()) << " m)" << hint;
  input.floor_decision = os.str();
}

void Analysis::gatherLoads(AnalysisInput& input) const {
  const std::vector<LoadTrack> tracks = gatherTracks(options_.loads, system_, loads_check_, input);
  resolveLoads(tracks, loads_check_, options_.loads.cutoff_Hz, input);
}

void Analysis::frameMaxForces(const Eigen::VectorXd& length_m,
                              const Eigen::VectorXd& speed_m_per_s,
                              Eigen::VectorXd& max_force_N) const {
  max_force_N = problem_.max_force_N;
  for (const FiberMuscle& fm : fiber_muscles_) {
    double l = 0, v = 0;
    for (int p : fm.unit) {
      l += length_m[p];
      v += speed_m_per_s[p];
    }
    max_force_N[fm.path] *= muscleFiberState(fm.params, l, v).capacity_fraction;
  }
}

void Analysis::analyzeFrame(AnalysisWorkspace& ws, const FrameInput& in, FrameResult& out) const {
  const Topology& topo = system_.topology();
  checkSize(in.q, topo.ncoord, "q");
  checkSize(in.u, topo.ndof, "u");
  checkSize(in.udot, topo.ndof, "udot");
  const int nm = static_cast<int>(ws.distributors_.size());
  out.status = FrameStatus{};
  out.status.frame = in.index;
  out.status.time_s = in.time_s;
  out.vl_pose = out.vl_speed = VirtualLinkReport{};
  out.q = in.q;
  out.u = in.u;
  out.tau_G.setConstant(topo.ndof, kNaN);
  out.virtual_row_max_abs = 0;
  out.applied_loads.resize(in.loads.size());
  for (ExternalLoad& e : out.applied_loads)
    e.force_G_N = e.moment_G_Nm = e.point_G_m = Vec3::Constant(kNaN);
  out.distribution.resize(nm);
  out.distribution_status.resize(nm);
  out.checks.assign(nm, DistributionChecks{});
  SimTK::State& state = ws.state_;
  bool distributed = false;
  try {
    // 1-2. Skeletal pose and speeds; the virtual links balanced from the last frame's pose.
    state.setTime(in.time_s);  // nominal-tension callbacks and messages see the frame's time
    const VirtualLinkBalance::FrameReport vr =
        vl_.balanceFrame(state, ws.vl_, in.q, &in.u, ws.q_links_, ws.q_);
    out.vl_pose = vr.pose;
    out.vl_speed = vr.speed;
    out.q = ws.q_links_;
    out.u = system_.getSpeeds(state);
    // 3. External loads in ground, with the balanced pose.
    for (std::size_t k = 0; k < in.loads.size(); ++k)
      toGround(system_, state, in.loads[k], out.applied_loads[k]);
    // 4. Inverse dynamics.
    ws.id_.compute(state, in.udot, out.applied_loads, out.tau_G);
    out.virtual_row_max_abs = ws.id_.virtualLinkRowMaxAbs();
    if (!out.vl_pose.ok()) out.status.message = "virtual links: " + out.vl_pose.status.message;
    // 5. Force distribution of tau_G without its residual rows.
    if (nm > 0) {
      const bool physiological =
          options_.distribution.preset == DistributionPreset::Physiological;
      ws.kin_.compute(state, physiological);
      const WireKinematicsData& kd = ws.kin_.data();
      ws.tau_w_ = out.tau_G;
      for (int d : residual_dofs_) ws.tau_w_[d] = 0;
      DistributionFrame& frame = ws.frame_;
      frame.time_s = state.getTime();
      frame.index = in.index;
      frame.theta = out.q;  // the balanced pose and speeds, read from the state above
      frame.theta_dot = out.u;
      if (physiological) {  // passive tissues at their path-law tension
        const int nl = static_cast<int>(problem_.kind.size());
        frame.nominal_tension_N.setZero(nl);
        for (int i = 0; i < path_count_; ++i)
          if (passive_[i])
            frame.nominal_tension_N[i] =
                passiveTension(laws_[i], kd.length_m[i], kd.lengthening_speed_m_per_s[i]);
      }
      if (!fiber_muscles_.empty()) {  // capacities at the frame's fibre lengths and speeds
        frameMaxForces(kd.length_m, kd.lengthening_speed_m_per_s, out.max_force_N);
        frame.max_force_N = out.max_force_N;
        if (options_.distribution.physiological.bound_muscles) {
          frame.upper_tension_N = problem_.upper_tension_N;
          for (const FiberMuscle& fm : fiber_muscles_)
            frame.upper_tension_N[fm.path] = out.max_force_N[fm.path];
        }
      }
      const SparseMatrixRM* J = &kd.J;
      if (contact_) {  // the contact rows under the paths'; the root is theirs to carry
        contact_->evaluate(state, ws.contact_frame_, in.floor_height_m);
        stackRows(kd.J, ws.contact_frame_.rows, ws.J_all_);
        J = &ws.J_all_;
        ws.tau_w_ = out.tau_G;
      }
      out.ground.resize(contact_ ? nm : 0);
      for (int k = 0; k < nm; ++k) {
        out.distribution[k] = ws.distributors_[k].solve(*J, ws.tau_w_, frame);
        checkDistribution(*J, out.tau_G,
                          out.max_force_N.size() ? out.max_force_N : problem_.max_force_N,
                          out.distribution[k], out.checks[k], ws.produced_);
        if (contact_ && out.distribution[k].tension_N.size() == J->rows()) {
          ws.x_contact_ = out.distribution[k].tension_N.tail(contact_->edgeCount());
          contact_->resolve(ws.contact_frame_, ws.x_contact_, out.ground[k]);
        }
      }
      distributed = true;
    }
  } catch (const std::exception& e) {
    out.status.code = StatusCode::InverseDynamicsFailed;
    out.status.message = e.what();
  }
  // Per method: the distribution's code, its reason, the inverse dynamics' message.
  for (int k = 0; k < nm; ++k) {
    FrameStatus& s = out.distribution_status[k];
    s = FrameStatus{};
    s.frame = in.index;
    s.time_s = in.time_s;
    if (!distributed) {
      s.code = StatusCode::InverseDynamicsFailed;
      s.message = "inverse dynamics failed: " + out.status.message;
      continue;
    }
    const DistributionResult& d = out.distribution[k];
    s.code = d.status.code;
    if (d.status.code != StatusCode::Ok) s.message = d.status.str();
    if (!out.status.message.empty())  // e.g. virtual links not balanced: J is of the last iterate
      s.message += (s.message.empty() ? "" : "; ") + out.status.message;
  }
}

void Analysis::checkDistribution(const SparseMatrixRM& J, const Eigen::VectorXd& tau_G,
                                 const Eigen::VectorXd& max_force,
                                 DistributionResult& d, DistributionChecks& c,
                                 Eigen::VectorXd& produced) const {
  const double nan = kNaN;
  c = DistributionChecks{};
  const Eigen::Index nl = J.rows();
  if (d.tension_N.size() != nl || !d.tension_N.allFinite()) {
    c.balance_rel = c.max_activation = c.reserve_max = c.root_force_N = c.root_moment_Nm = nan;
    return;
  }
  const Eigen::VectorXd& T = d.tension_N;
  produced.noalias() = J.transpose() * T;  // -(what the paths produce)
  const Topology& topo = system_.topology();
  double bal = 0;
  const bool have_r = d.residual.size() == topo.ndof;
  for (int j = 0; j < topo.ndof; ++j) {
    if (std::binary_search(residual_dofs_.begin(), residual_dofs_.end(), j)) continue;
    const double R = have_r ? d.residual[j] : 0.0;
    const double e = tau_G[j] + produced[j] - R;
    bal += e * e;
  }
  c.balance_rel = std::sqrt(bal) / std::max(tau_G.norm(), 1e-300);
  for (Eigen::Index i = 0; i < nl; ++i) {
    if (muscle_[i]) c.max_activation = std::max(c.max_activation, T[i] / max_force[i]);
    if (passive_[i]) {
      const double load = problem_.kind[i] == PathKind::FreeSign ? -T[i] : T[i];
      c.over_failure += load > failure_N_[i];
    }
  }
  // r = tau_G + J^T T, the true residual on every row. The solver saw the residual rows as 0:
  // their residual is the root's generalized force that the paths leave.
  for (int j : reserve_dofs_)
    c.reserve_max = std::max(c.reserve_max, std::abs(tau_G[j] + produced[j]));
  double f2 = 0, m2 = 0;
  for (int j : residual_dofs_) {
    const double r = tau_G[j] + produced[j];
    if (have_r) d.residual[j] = r;
    (isTranslationDof(topo, j) ? f2 : m2) += r * r;
  }
  c.root_force_N = std::sqrt(f2);
  c.root_moment_Nm = std::sqrt(m2);
}

AnalysisResult Analysis::run(const std::string& motion_path, const FrameCallback& per_frame) const {
  return run(prepare(motion_path), per_frame);
}

AnalysisResult Analysis::run(const AnalysisInput& input, const FrameCallback& per_frame) const {
  const Topology& topo = system_.topology();
  AnalysisResult r;
  r.motion = input.motion;
  r.load_labels = input.load_labels;
  r.plate_assignment = input.plate_assignment;
  r.warnings = input.warnings;
  const int n = static_cast<int>(r.motion.time_s.size());
  const int nl = static_cast<int>(problem_.kind.size());
  const std::size_t nloads = input.loads.size();
  r.tau_G = Eigen::MatrixXd::Constant(n, topo.ndof, kNaN);
  r.applied_loads = Eigen::MatrixXd::Constant(n, 9 * static_cast<Eigen::Index>(nloads), kNaN);
  r.status.resize(n);
  r.vl_pose.resize(n);
  r.vl_speed.resize(n);
  for (const DistributionMethod& m : options_.distribution.methods) {
    DistributionRun d;
    d.method = m;
    d.tension_N = Eigen::MatrixXd::Constant(n, path_count_, kNaN);
    d.metrics = Eigen::MatrixXd::Constant(n, distributionMetricLabels().size(), kNaN);
    d.residual = Eigen::MatrixXd::Constant(n, topo.ndof, kNaN);
    d.joint_torque = Eigen::MatrixXd::Constant(n, topo.ndof, kNaN);
    if (contact_)
      d.ground_reaction =
          Eigen::MatrixXd::Constant(n, static_cast<Eigen::Index>(grf_labels_.size()), kNaN);
    d.status.resize(n);
    r.distributions.push_back(std::move(d));
  }
  if (!fiber_muscles_.empty()) r.max_force_N = Eigen::MatrixXd::Constant(n, path_count_, kNaN);
  AnalysisWorkspace ws(*this);
  FrameInput in;
  in.loads = input.loads;
  in.floor_height_m = input.floor_height_m;
  FrameResult out;
  Eigen::VectorXd joint_torque(topo.ndof);  // scratch: tau_G with the predicted contacts
  for (int f = 0; f < n; ++f) {
    // The frame's input from the prepared motion.
    in.index = f;
    in.time_s = r.motion.time_s[f];
    in.q = r.motion.coordinates.row(f).transpose();
    in.u = r.motion.speeds.row(f).transpose();
    in.udot = r.motion.accelerations.row(f).transpose();
    for (std::size_t k = 0; k < nloads; ++k) {
      const auto v = input.load_values[k].row(f);
      in.loads[k].force_N = v.segment<3>(0).transpose();
      in.loads[k].point_m = v.segment<3>(3).transpose();
      in.loads[k].torque_Nm = v.segment<3>(6).transpose();
    }
    analyzeFrame(ws, in, out);
    // Its results into the motion's tables.
    r.status[f] = out.status;
    r.vl_pose[f] = out.vl_pose;
    r.vl_speed[f] = out.vl_speed;
    r.motion.coordinates.row(f) = out.q.transpose();
    r.motion.speeds.row(f) = out.u.transpose();
    r.tau_G.row(f) = out.tau_G.transpose();
    r.max_virtual_row = std::max(r.max_virtual_row, out.virtual_row_max_abs);
    if (r.max_force_N.size() && out.status.code != StatusCode::InverseDynamicsFailed &&
        out.max_force_N.size() >= path_count_)
      r.max_force_N.row(f) = out.max_force_N.head(path_count_).transpose();
    for (std::size_t k = 0; k < nloads; ++k) {
      const ExternalLoad& e = out.applied_loads[k];
      r.applied_loads.block<1, 3>(f, 9 * k) = e.force_G_N.transpose();
      r.applied_loads.block<1, 3>(f, 9 * k + 3) = e.point_G_m.transpose();
      r.applied_loads.block<1, 3>(f, 9 * k + 6) = e.moment_G_Nm.transpose();
    }
    for (std::size_t k = 0; k < r.distributions.size(); ++k) {
      DistributionRun& d = r.distributions[k];
      d.status[f] = out.distribution_status[k];
      if (d.status[f].code == StatusCode::InverseDynamicsFailed) {
        d.metrics(f, 0) = static_cast<int>(StatusCode::InverseDynamicsFailed);
        continue;
      }
      const DistributionResult& s = out.distribution[k];
      if (s.tension_N.size() == nl) d.tension_N.row(f) = s.tension_N.head(path_count_).transpose();
      if (contact_ && k < out.ground.size() && s.tension_N.size() == nl) {
        const GroundReaction& g = out.ground[k];
        for (std::size_t foot = 0; foot < g.feet.size(); ++foot) {
          const FootReaction& fr = g.feet[foot];
          d.ground_reaction.block<1, 3>(f, 7 * foot) = fr.force_G_N.transpose();
          d.ground_reaction.block<1, 3>(f, 7 * foot + 3) = fr.cop_G_m.transpose();
          d.ground_reaction(f, 7 * foot + 6) = fr.free_moment_Nm;
        }
      }
      const DistributionChecks& c = out.checks[k];
      d.metrics.row(f) << static_cast<int>(s.status.code), s.iterations, s.solve_time_s,
          s.torque_residual_sq, s.tension_deviation_sq, s.at_bound, s.objective, s.kkt_residual,
          c.balance_rel, c.max_activation, c.over_failure, c.reserve_max, c.root_force_N,
          c.root_moment_Nm;
      if (s.residual.size() == topo.ndof) d.residual.row(f) = s.residual.transpose();
      joint_torque = out.tau_G;
      if (contact_ && k < out.ground.size() && s.tension_N.size() == nl)
        joint_torque.noalias() +=
            ws.contact_frame_.rows.transpose() * s.tension_N.tail(contact_->edgeCount());
      d.joint_torque.row(f) = joint_torque.transpose();
    }
    if (per_frame) per_frame(out, ws);
  }
  return r;
}

}  // namespace somato
