// somato distribute --model M.xml --motion Q.sto --method lp|qp|both [--compare] ... --out DIR
#include "analysis_args.h"
#include "cli.h"

#include <somato/core/io/files.h>
#include <somato/core/distribution/force_distribution.h>
#include <somato/core/io/json.h>
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/io/text.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/analysis/analysis.h>
#include <somato/plugin/analysis/outputs.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <tuple>

namespace somato::cli {

namespace {

std::vector<std::string> dofNames(const Topology& topo, const std::vector<int>& dofs) {
  std::vector<std::string> names;
  for (int j : dofs) names.push_back(topo.dof_names[j]);
  return names;
}

Eigen::MatrixXd columns(const Eigen::MatrixXd& m, const std::vector<int>& cols) {
  Eigen::MatrixXd out(m.rows(), static_cast<Eigen::Index>(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) out.col(k) = m.col(cols[k]);
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

/// The physiological checks of one method over the frames it solved: muscles and F_max,
/// passive paths and their failure loads, reserves against the joint torques, the root
/// residual against body weight.
void physiologySummary(std::ostream& os, const Analysis& analysis, const AnalysisResult& id,
                       const DistributionRun& r) {
  const Model& model = analysis.system().model();
  const Topology& topo = analysis.system().topology();
  const DistributionProblem& problem = analysis.problem();
  const int n = static_cast<int>(id.motion.time_s.size());
  const int nl = analysis.pathCount();  // wires and cartilages (contact unknowns follow)
  const int nw = static_cast<int>(model.wires.size());
  std::vector<int> solved;
  for (int f = 0; f < n; ++f)
    if (r.status[f].ok()) solved.push_back(f);
  if (solved.empty()) return;
  const auto& labels = distributionMetricLabels();
  auto col = [&](const char* name) {
    return static_cast<int>(std::find(labels.begin(), labels.end(), name) - labels.begin());
  };
  // Muscles against F_max.
  int over_fmax = 0;
  double worst = 0;
  std::string worst_name;
  for (int i = 0; i < nw; ++i) {
    if (model.wires[i].kind != WireKind::Muscle) continue;
    double m = 0;
    for (int f : solved) {
      const double cap = id.max_force_N.size() ? id.max_force_N(f, i) : problem.max_force_N[i];
      m = std::max(m, r.tension_N(f, i) / cap);
    }
    over_fmax += m > 1 + 1e-9;
    if (m > worst) {
      worst = m;
      worst_name = problem.names[i];
    }
  }
  const char* cap_name = id.max_force_N.size() ? "F_max fl fv cos(alpha)" : "F_max";
  os << "  muscles above " << cap_name << ": " << over_fmax << "; largest T/(" << cap_name << ") "
     << worst << " (" << worst_name << ")\n";
  if (id.max_force_N.size()) {  // how far the fibres take the capacities from F_max
    int estimated = 0;
    std::vector<double> frac;
    for (const Analysis::FiberMuscle& fm : analysis.fiberMuscles()) {
      estimated += fm.estimated;
      for (int f : solved)
        frac.push_back(id.max_force_N(f, fm.path) / problem.max_force_N[fm.path]);
    }
    std::sort(frac.begin(), frac.end());
    if (!frac.empty())
      os << "  force-length-velocity: " << analysis.fiberMuscles().size() << " muscles ("
         << estimated << " with l_opt estimated from the default pose); capacity / F_max "
         << "median " << frac[frac.size() / 2] << ", 5th percentile " << frac[frac.size() / 20]
         << ", min " << frac.front() << "\n";
  }
  // Passive paths against their failure loads.
  const Eigen::VectorXd& fail = analysis.failureLoads();
  int frames_over = 0;
  for (int f : solved) frames_over += r.metrics(f, col("over_failure")) > 0;
  std::vector<std::tuple<double, int, int>> over;  // (largest load / failure, path, frames)
  for (int i = 0; i < nl; ++i) {
    if (!analysis.passivePaths()[i]) continue;
    double m = 0;
    int frames = 0;
    for (int f : solved) {
      const double load =
          problem.kind[i] == PathKind::FreeSign ? -r.tension_N(f, i) : r.tension_N(f, i);
      m = std::max(m, load / fail[i]);
      frames += load > fail[i];
    }
    if (m > 1) over.emplace_back(m, i, frames);
  }
  std::sort(over.rbegin(), over.rend());
  os << "  passive paths beyond their failure load: " << over.size() << " (in " << frames_over
     << " frames)" << (over.empty() ? "" : "; largest load/failure load (frames):");
  for (std::size_t k = 0; k < std::min<std::size_t>(8, over.size()); ++k)
    os << " " << problem.names[std::get<1>(over[k])] << " " << std::get<0>(over[k]) << " ("
       << std::get<2>(over[k]) << ")";
  os << "\n";
  // Reserves against the joint torques (RMS over the solved frames), worst DOFs first.
  std::vector<std::pair<double, int>> ratio;
  double res_sq = 0, tau_sq = 0;
  for (int j : analysis.reserveDofs()) {
    double rr = 0, tt = 0;
    for (int f : solved) {
      rr += r.residual(f, j) * r.residual(f, j);
      tt += r.joint_torque(f, j) * r.joint_torque(f, j);
    }
    res_sq += rr;
    tau_sq += tt;
    ratio.emplace_back(std::sqrt(rr / std::max(tt, 1e-300)), j);
  }
  std::sort(ratio.rbegin(), ratio.rend());
  os << "  reserves: RMS over all distributed DOFs " << std::sqrt(res_sq / solved.size())
     << " (joint torques " << std::sqrt(tau_sq / solved.size()) << "); largest reserve/torque "
     << "RMS ratios:";
  for (std::size_t k = 0; k < std::min<std::size_t>(5, ratio.size()); ++k)
    os << " " << topo.dof_names[ratio[k].second] << " " << ratio[k].first;
  os << "\n  reserve/torque RMS at the large joints' flexion (wz):";
  for (const auto& [value, j] : ratio) {
    const std::string& name = topo.dof_names[j];
    for (const char* joint : {"hip_", "knee_", "ankle_", "L5_S1.", "L4_L5.", "L3_L4."})
      if (name.rfind(joint, 0) == 0 && name.size() > 3 && name.substr(name.size() - 3) == ".wz")
        os << " " << name << " " << value;
  }
  os << "\n";
  // The root residual against body weight.
  double mass = 0;
  for (const Body& b : model.bodies) mass += b.mass_kg;
  const double weight = mass * model.gravity_m_per_s2.norm();
  std::vector<double> force;
  for (int f : solved) force.push_back(r.metrics(f, col("root_force_N")));
  double bal = 0;
  for (int f : solved) bal = std::max(bal, r.metrics(f, col("balance_rel")));
  if (analysis.groundContact() && r.ground_reaction.cols() > 0) {
    std::vector<double> vertical;
    const Vec3 n = analysis.groundContact()->options().floor_normal_G.normalized();
    for (int f : solved) {
      double fn = 0;
      for (Eigen::Index c = 0; c + 6 < r.ground_reaction.cols(); c += 7)
        fn += n.dot(r.ground_reaction.block<1, 3>(f, c).transpose());
      vertical.push_back(fn);
    }
    os << "  predicted ground reaction: normal force median " << median(vertical) / weight
       << " body weights, largest " << *std::max_element(vertical.begin(), vertical.end()) / weight
       << "\n";
  }
  os << "  root residual force: median " << median(force) << " N = " << median(force) / weight
     << " body weights (" << weight << " N)\n"
     << "  balance on the distributed DOFs: largest ||tau + J^T T - R|| / ||tau|| " << bal << "\n";
}

/// A table as CSV: a "time" column, then its labels.
void writeTableCsv(const Table& t, const std::string& path, int digits) {
  std::vector<std::string> header = {"time"}, rows;
  header.insert(header.end(), t.labels.begin(), t.labels.end());
  for (Eigen::Index f = 0; f < t.time_s.size(); ++f)
    rows.push_back(text::roundTripNumber(t.time_s[f]));
  writeCsv(path, header, rows, t.data, digits);
}

/// The joint contact peaks of one run in body weights: the largest joints and the hips, knees
/// and lumbar joints.
void contactSummary(std::ostream& os, const SomatosensoryOutputs& outputs,
                    const Eigen::MatrixXd& contact, const DistributionRun& r) {
  const Model& model = outputs.analysis().system().model();
  double mass = 0;
  for (const Body& b : model.bodies) mass += b.mass_kg;
  const double weight = mass * model.gravity_m_per_s2.norm();
  std::vector<std::pair<double, std::string>> peaks;
  for (std::size_t k = 0; k < outputs.reactionJoints().size(); ++k) {
    double m = 0;
    for (Eigen::Index f = 0; f < contact.rows(); ++f)
      if (r.status[f].ok() && std::isfinite(contact(f, 4 * k + 3)))
        m = std::max(m, contact(f, 4 * k + 3));
    peaks.emplace_back(m / weight, model.joints[outputs.reactionJoints()[k]].name);
  }
  os << "  joint contact force peaks (reaction + cartilages, body weights):";
  std::string named;
  for (const auto& [bw, joint] : peaks)
    for (const char* j :
         {"hip_r", "hip_l", "knee_r", "knee_l", "ankle_r", "ankle_l", "L4_L5", "L5_S1"})
      if (joint == j) named += " " + joint + " " + text::significantNumber(bw, 6);
  if (!named.empty()) os << named << ";";
  std::sort(peaks.rbegin(), peaks.rend());
  os << " largest:";
  for (std::size_t k = 0; k < std::min<std::size_t>(3, peaks.size()); ++k)
    os << " " << peaks[k].second << " " << peaks[k].first;
  os << "\n";
}

/// --method / --criterion text -> a criterion formulation (pow2, pow3, minmax and the long
/// names); nullopt for anything else.
std::optional<DistributionFormulation> criterionOf(const std::string& text) {
  if (text == "pow2" || text == "weighted-squares") return DistributionFormulation::WeightedSquares;
  if (text == "pow3" || text == "weighted-cubes") return DistributionFormulation::WeightedCubes;
  if (text == "minmax" || text == "min-max") return DistributionFormulation::MinMax;
  return std::nullopt;
}

}  // namespace

int runDistribute(int argc, char** argv) {
  std::vector<std::string> names = analysisOptionNames();
  names.insert(
      names.end(),
      {"--method", "--out", "--digits", "--w-lp", "--w-qp", "--w-residual", "--lp-solver",
       "--qp-solver", "--criterion", "--solver", "--nominal-tension", "--max-force", "--preset",
       "--reserve-torque", "--reserve-force", "--passive-deformation", "--cartilage-deformation"});
  const std::string usage =
      "usage: somato distribute --model M.xml --motion Q.sto [--preset physiological|paper]\n"
      "         physiological (the default): [--method pow2|pow3|minmax] [--solver S]\n"
      "           [--reserve-torque NM] [--reserve-force N] [--passive-deformation M]\n"
      "           [--cartilage-deformation M]\n"
      "           [--unbounded] [--force-length-velocity]\n"
      "           [--grf predict [--floor auto|H] [--friction MU]\n"
      "           [--floor-velocity vx,vy,vz]]\n"
      "         paper: [--method lp|qp|both] [--compare] [--exact] [--w-lp W] [--w-qp W]\n"
      "           [--lp-solver glpk|ipopt] [--qp-solver active-set|ipopt]\n"
      "           [--criterion weighted-squares|weighted-cubes|min-max [--solver S]\n"
      "           [--w-residual W] [--max-force N]] [--nominal-tension N]\n"
      "         [--cutoff HZ] [--rate HZ] [external loads as `somato inverse-dynamics`:\n"
      "          --loads L.sto | --external-loads X.xml [--grf G.mot] | --c3d T.c3d\n"
      "          --platform N=body,...] --out DIR [--digits N]\n"
      "  Inverse dynamics as `somato inverse-dynamics`, then per frame the wire tensions T\n"
      "  (N, positive pulls) with tau_G = -J^T T + R.\n"
      "  physiological: min sum (T/F_max)^p (pow2 = OpenSim's static optimisation, the\n"
      "  default; pow3; minmax = AnyBody's min-max) with 0 <= T <= F_max for muscles\n"
      "  (--unbounded: T >= 0), passive tissues (ligaments, cartilages) held at their\n"
      "  path-law tension (a deviation of k x 0.25 mm, cartilages k x 1 mm, costs as much\n"
      "  as one muscle at F_max;\n"
      "  --passive-deformation, --cartilage-deformation), tendons that continue a muscle\n"
      "  carrying its tension, a virtual link's wrap reaction on its bone (100 N scale),\n"
      "  reserve actuators R on every skeletal DOF but the root's (cost (R/R_opt)^2,\n"
      "  R_opt 1 N m and 10 N; --reserve-torque, --reserve-force), virtual links balanced\n"
      "  exactly, only the root's six rows residual. Solver: active-set (default) or ipopt.\n"
      "  --force-length-velocity: F_max per frame scaled by the active force-length-velocity\n"
      "  curves with a rigid tendon (OpenSim's physiological static optimisation; muscles\n"
      "  without optimal_fiber_length: l_opt = the muscle wire at the default pose); writes\n"
      "  DIR/capacity.sto (each muscle's F_max fl fv cos(alpha), N).\n"
      "  --grf predict (no force plates): the model's contact points push on the floor\n"
      "  (unilateral, friction cone mu = 0.5) as extra unknowns; contact from height and\n"
      "  speed; the floor from the motion (--floor auto) or at H m; writes DIR/grf.sto.\n"
      "  --floor-velocity: a treadmill belt's velocity (m/s, model axes, e.g. -1.1,0,0):\n"
      "  contact speeds are taken relative to it.\n"
      "  paper: the paper's forms; lp = relaxed LP (eq. 25-30), qp = relaxed QP (eq. 31-32);\n"
      "  --exact: eq. 11-13, 20-24; free-joint rows residual. Defaults: w_LP 1e8, w_QP 1e6,\n"
      "  GLPK, active set. (--method lp|qp|both and --compare select the paper preset.)\n"
      "  Writes DIR/tensions.sto (every wire and cartilage), reserves.sto (N m or N per\n"
      "  distributed skeletal DOF), residuals.sto (the root's six generalized forces),\n"
      "  pose.sto (the coordinates used, virtual links balanced), tau.sto, metrics.sto and\n"
      "  summary.txt; with two methods tensions_<m>.sto etc.; --compare (or --method both)\n"
      "  also compare.sto and the side-by-side summary.\n"
      "  metrics: status (0 solved, 1 infeasible, 2 iteration limit, 3 invalid input,\n"
      "  4 numerical failure, 5 unsupported, 6 frame failed before the solve), iterations,\n"
      "  time_s, ||tau - J^T f||^2, ||f - f_s||^2 (N^2), at_bound, objective, kkt_residual,\n"
      "  balance_rel, max_activation (T/F_max), over_failure (passive paths beyond their\n"
      "  failure load), reserve_max, root_force_N, root_moment_Nm.\n"
      "  Somatosensory outputs (docs/outputs.md), per method: muscle_lengths.sto,\n"
      "  muscle_speeds.sto (musculotendon units, m, m/s), fiber_lengths.sto,\n"
      "  fiber_lengths_normalized.sto, fiber_speeds.sto (elastic tendons), \n"
      "  muscle_force_fraction.sto (T/F_max), strain.sto, failure_fraction.sto (tendons,\n"
      "  ligaments), cartilage.sto (force N, pressure Pa), joint_reactions.sto (N, N m, child\n"
      "  and parent frames), joint_contact.sto (reaction + cartilages, N), bone_stress.sto\n"
      "  (long-bone mid-shaft sections, N, N m, Pa) and summary.json; --csv: also .csv of\n"
      "  these and of tensions.\n";
  Args args(argc, argv, 2, names,
            {"--compare", "--exact", "--unbounded", "--force-length-velocity", "--csv"}, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  AnalysisArgs in = analysisArgsFromArgs(args);
  const std::string out = args.required("--out");
  const int digits = args.digits();
  const bool exact = args.has("--exact");
  std::vector<DistributionMethod>& runs = in.options.distribution.methods;
  DistributionSettings& settings = in.options.distribution;
  auto solverOf = [](const std::string& text) {
    try {
      return parseSolver(text);
    } catch (const std::exception& e) {
      throw UsageError(e.what());
    }
  };
  // The preset: given, or implied by the paper's options.
  const std::string method_text = args.get("--method", "");
  const bool paper_method = method_text == "lp" || method_text == "qp" || method_text == "both";
  const bool paper_options = paper_method || args.has("--compare") || exact || args.has("--w-lp") ||
                             args.has("--w-qp") || args.has("--lp-solver") ||
                             args.has("--qp-solver") || args.has("--nominal-tension");
  const std::string preset = args.get("--preset", paper_options ? "paper" : "physiological");
  if (preset != "physiological" && preset != "paper")
    throw UsageError("--preset must be physiological or paper, not '" + preset + "'");
  const bool physiological = preset == "physiological";
  if (physiological) {
    if (paper_options)
      throw UsageError(
          "--method lp|qp|both, --compare, --exact, --w-lp, --w-qp, --lp-solver, --qp-solver "
          "and --nominal-tension are the paper preset's (--preset paper)");
    settings.preset = DistributionPreset::Physiological;
    const std::string text = args.has("--criterion") ? args.get("--criterion", "")
                                                     : (method_text.empty() ? "pow2" : method_text);
    const std::optional<DistributionFormulation> f = criterionOf(text);
    if (!f)
      throw UsageError(
          "--method must be pow2, pow3 or minmax (physiological preset) or lp, qp, "
          "both (paper preset), not '" +
          text + "'");
    runs.push_back({text, *f, solverOf(args.get("--solver", "active-set"))});
    PhysiologicalOptions& ph = settings.physiological;
    ph.reserve_optimal_torque_Nm = args.number("--reserve-torque", ph.reserve_optimal_torque_Nm);
    ph.reserve_optimal_force_N = args.number("--reserve-force", ph.reserve_optimal_force_N);
    ph.passive_deformation_m = args.number("--passive-deformation", ph.passive_deformation_m);
    ph.cartilage_deformation_m = args.number("--cartilage-deformation", ph.cartilage_deformation_m);
    ph.bound_muscles = !args.has("--unbounded");
    ph.force_length_velocity = args.has("--force-length-velocity");
  } else {
    settings.preset = DistributionPreset::Paper;
    if (args.has("--reserve-torque") || args.has("--reserve-force") ||
        args.has("--passive-deformation") || args.has("--cartilage-deformation") ||
        args.has("--unbounded") || args.has("--force-length-velocity"))
      throw UsageError(
          "--reserve-torque, --reserve-force, --passive-deformation, --unbounded "
          "and --force-length-velocity are the physiological preset's");
    if (args.has("--criterion")) {
      DistributionFormulation f;
      try {
        f = parseFormulation(args.get("--criterion", ""));
      } catch (const std::exception& e) {
        throw UsageError(e.what());
      }
      const DistributionSolver s = solverOf(args.get("--solver", "ipopt"));
      runs.push_back({args.get("--criterion", ""), f, s});
    } else {
      const std::string method =
          method_text.empty() ? (args.has("--compare") ? "both" : "qp") : method_text;
      if (method != "lp" && method != "qp" && method != "both")
        throw UsageError("--method must be lp, qp or both (paper preset), not '" + method + "'");
      if (method == "lp" || method == "both")
        runs.push_back(
            {"lp", exact ? DistributionFormulation::ExactLP : DistributionFormulation::RelaxedLP,
             solverOf(args.get("--lp-solver", "glpk"))});
      if (method == "qp" || method == "both")
        runs.push_back(
            {"qp", exact ? DistributionFormulation::ExactQP : DistributionFormulation::RelaxedQP,
             solverOf(args.get("--qp-solver", exact ? "ipopt" : "active-set"))});
    }
  }
  const bool compare = args.has("--compare") || runs.size() == 2;
  if (args.has("--compare") && runs.size() != 2)
    throw UsageError("--compare needs --method both (LP and QP)");
  for (const DistributionMethod& r : runs)
    if (!isSupported(r.formulation, r.solver))
      throw UsageError(std::string("solver ") + toString(r.solver) + " does not implement " +
                       toString(r.formulation));

  settings.default_max_force_N = args.number("--max-force", 1000);
  settings.w_LP = args.number("--w-lp", settings.w_LP);
  settings.w_QP = args.number("--w-qp", settings.w_QP);
  settings.w_residual = args.number("--w-residual", settings.w_residual);
  if (args.has("--nominal-tension"))
    settings.nominal_tension_N = args.number("--nominal-tension", 0);

  SomatoSystem system(loadModelFile(in.model_path));
  const Topology& topo = system.topology();
  const Analysis analysis(system, in.options);
  const DistributionProblem& problem = analysis.problem();
  const int nl = analysis.pathCount();
  const std::vector<std::string> path_names(problem.names.begin(), problem.names.begin() + nl);
  // The somatosensory outputs of every frame and method, computed as the frames are analysed.
  const SomatosensoryOutputs outputs(analysis);
  const AnalysisInput input = prepareAnalysis(analysis, in.motion_path);
  const int n = static_cast<int>(input.motion.time_s.size());
  const std::size_t nm = runs.size();
  std::vector<OutputsWorkspace> out_ws(nm, OutputsWorkspace(outputs));
  std::vector<OutputsFrame> out_row(nm, OutputsFrame(outputs));
  std::vector<std::vector<Eigen::MatrixXd>> out_values(nm);
  for (std::vector<Eigen::MatrixXd>& v : out_values)
    for (int g = 0; g < kOutputGroupCount; ++g)
      v.push_back(Eigen::MatrixXd::Constant(
          n, static_cast<Eigen::Index>(outputs.labels(static_cast<OutputGroup>(g)).size()),
          std::numeric_limits<double>::quiet_NaN()));
  const AnalysisResult id =
      analysis.run(input, [&](const FrameResult& frame, const AnalysisWorkspace& ws) {
        const int f = frame.status.frame;
        for (std::size_t m = 0; m < nm; ++m) {
          outputs.compute(ws, frame, static_cast<int>(m),
                          input.motion.accelerations.row(f).transpose(), out_ws[m], out_row[m]);
          for (int g = 0; g < kOutputGroupCount; ++g)
            out_values[m][g].row(f) = out_row[m].values[g].transpose();
        }
      });
  const std::vector<DistributionRun>& dist = id.distributions;
  const bool csv = args.has("--csv");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  makeDirectory(out);
  const Eigen::VectorXd& time = id.motion.time_s;
  writeSto(makeTable("generalized forces tau_G (N m, N)", topo.dof_names, time, id.tau_G),
           out + "/tau.sto", digits);
  if (id.max_force_N.size()) {  // the muscles' capacities of each frame
    std::vector<std::string> labels;
    Eigen::MatrixXd cap(n, analysis.fiberMuscles().size());
    for (const Analysis::FiberMuscle& fm : analysis.fiberMuscles()) {
      cap.col(labels.size()) = id.max_force_N.col(fm.path);
      labels.push_back(path_names[fm.path]);
    }
    writeSto(makeTable("active force capacity F_max fl fv cos(alpha) (N)", labels, time, cap),
             out + "/capacity.sto", digits);
  }
  for (const DistributionRun& r : dist) {
    const DistributionMethod& m = r.method;
    const std::string suffix = dist.size() == 1 ? "" : "_" + m.tag;
    const Table tensions = makeTable(
        std::string("tensions (N), ") + toString(m.formulation) + " / " + toString(m.solver),
        path_names, time, r.tension_N);
    writeSto(tensions, out + "/tensions" + suffix + ".sto", digits);
    if (csv) writeTableCsv(tensions, out + "/tensions" + suffix + ".csv", digits);
    const std::size_t k = &r - dist.data();
    for (int g = 0; g < kOutputGroupCount; ++g) {
      const OutputGroup group = static_cast<OutputGroup>(g);
      const Table t = makeTable(std::string(SomatosensoryOutputs::title(group)) + ", " + m.tag,
                                outputs.labels(group), time, out_values[k][g]);
      const std::string stem = out + "/" + SomatosensoryOutputs::fileStem(group) + suffix;
      writeSto(t, stem + ".sto", digits);
      if (csv) writeTableCsv(t, stem + ".csv", digits);
    }
    writeSto(
        makeTable(std::string("metrics, ") + toString(m.formulation) + " / " + toString(m.solver),
                  distributionMetricLabels(), time, r.metrics),
        out + "/metrics" + suffix + ".sto", digits);
    writeSto(makeTable("reserve actuators R = tau + J^T T (N m, N), " + m.tag,
                       dofNames(topo, analysis.reserveDofs()), time,
                       columns(r.residual, analysis.reserveDofs())),
             out + "/reserves" + suffix + ".sto", digits);
    writeSto(makeTable("root residual generalized forces (N m, N), " + m.tag,
                       dofNames(topo, analysis.residualDofs()), time,
                       columns(r.residual, analysis.residualDofs())),
             out + "/residuals" + suffix + ".sto", digits);
  }
  for (const DistributionRun& r : dist)
    if (analysis.groundContact()) {
      const std::string suffix = dist.size() == 1 ? "" : "_" + r.method.tag;
      writeSto(makeTable("predicted ground reaction per foot, in ground: force (N), centre of "
                         "pressure (m), free moment (N m), " +
                             r.method.tag,
                         analysis.groundReactionLabels(), time, r.ground_reaction),
               out + "/grf" + suffix + ".sto", digits);
      writeSto(
          makeTable("joint torques with the predicted ground reaction (N m, N), " + r.method.tag,
                    topo.dof_names, time, r.joint_torque),
          out + "/tau_grf" + suffix + ".sto", digits);
    }
  writeSto(makeTable("pose coordinates used (rad, m), virtual links balanced",
                     topo.coordinate_names, time, id.motion.coordinates),
           out + "/pose.sto", digits);
  int failed = 0;
  for (const DistributionRun& r : dist)
    for (const FrameStatus& st : r.status)
      if (!st.ok()) {
        ++failed;
        std::cerr << "somato distribute: " << in.motion_path << ": frame " << st.frame << " (time "
                  << st.time_s << " s), " << r.method.tag << ": " << st.message << "\n";
      }
  // Per-method summary over the frames that method solved (every run, also without --compare).
  std::ostringstream summary;
  summary << std::setprecision(6) << "somato distribute: " << in.motion_path << " on "
          << system.model().name << ", " << n << " frames\n";
  for (const DistributionRun& r : dist) {
    const DistributionMethod& m = r.method;
    std::vector<double> t;
    double res_sum = 0, res_max = 0, dev_sum = 0, dev_max = 0, it_sum = 0, bound_sum = 0;
    for (int f = 0; f < n; ++f) {
      if (!r.status[f].ok()) continue;
      t.push_back(r.metrics(f, 2));
      res_sum += r.metrics(f, 3);
      res_max = std::max(res_max, r.metrics(f, 3));
      dev_sum += r.metrics(f, 4);
      dev_max = std::max(dev_max, r.metrics(f, 4));
      it_sum += r.metrics(f, 1);
      bound_sum += r.metrics(f, 5);
    }
    const int solved = static_cast<int>(t.size());
    summary << m.tag << " (" << toString(m.formulation) << " / " << toString(m.solver)
            << "): solved " << solved << ", failed " << n - solved << "\n";
    if (solved == 0) {
      summary << "  no frame solved: no means\n";
      continue;
    }
    const double mean_t = std::accumulate(t.begin(), t.end(), 0.0) / solved;
    std::nth_element(t.begin(), t.begin() + solved / 2, t.end());
    summary << "  time per frame (s): mean " << mean_t << " median " << t[solved / 2] << "\n"
            << "  iterations: mean " << it_sum / solved << "; wires at a bound: mean "
            << bound_sum / solved << "\n"
            << "  ||tau - J^T f||^2: mean " << res_sum / solved << " max " << res_max << "\n"
            << "  ||f - f_s||^2 (N^2): mean " << dev_sum / solved << " max " << dev_max << "\n";
    physiologySummary(summary, analysis, id, r);
    contactSummary(summary, outputs,
                   out_values[&r - dist.data()][static_cast<int>(OutputGroup::JointContact)], r);
  }
  {  // summary.json: every method's peaks, means, reserves and residuals
    JsonWriter w;
    w.beginObject().key("program").value("somato distribute");
    w.key("motion").value(in.motion_path).key("model").value(system.model().name);
    w.key("frames").value(n);
    w.key("null_means").value("no solved frame gave a finite value (JSON has no NaN)");
    w.key("bone_sections").beginArray();  // the geometry behind bone_stress.sto
    for (std::size_t k = 0; k < outputs.sections().size(); ++k) {
      const BoneSectionSpec& b = outputs.sections()[k];
      const SectionProperties& p = outputs.sectionProperties()[k];
      w.beginObject().key("name").value(b.name).key("body").value(b.body);
      w.key("outer_a_m").value(p.a_m).key("outer_b_m").value(p.b_m);
      w.key("cortical_m").value(p.thickness_m).key("area_m2").value(p.area_m2);
      w.key("I1_m4").value(p.I1_m4).key("I2_m4").value(p.I2_m4);
      w.key("source").value(b.source).endObject();
    }
    w.endArray();
    w.key("methods").beginArray();
    for (std::size_t k = 0; k < dist.size(); ++k)
      writeOutputsSummary(w, outputs, id, static_cast<int>(k), out_values[k]);
    w.endArray().endObject();
    writeFileAtomically(out + "/summary.json", w.str() + "\n");
  }
  if (!compare) {
    writeFileAtomically(out + "/summary.txt", summary.str());
    std::cout << summary.str();
  }
  if (compare) {
    const DistributionRun &lp = dist[0], &qp = dist[1];
    std::vector<std::string> labels;
    Eigen::MatrixXd side(n, 8);
    for (const char* m : {"time_s", "torque_residual_sq", "tension_deviation_sq", "status"})
      for (const char* t : {"lp_", "qp_"}) labels.push_back(std::string(t) + m);
    const int cols[4] = {2, 3, 4, 0};
    for (int c = 0; c < 4; ++c) {
      side.col(2 * c) = lp.metrics.col(cols[c]);
      side.col(2 * c + 1) = qp.metrics.col(cols[c]);
    }
    writeSto(makeTable("LP vs QP per frame", labels, time, side), out + "/compare.sto", digits);
    // Summary over frames both solved.
    auto stats = [&](const DistributionRun& r, int col, double* mean, double* max) {
      double s = 0, m = -std::numeric_limits<double>::infinity();
      int c = 0;
      for (int f = 0; f < n; ++f)
        if (lp.status[f].ok() && qp.status[f].ok()) {
          s += r.metrics(f, col);
          m = std::max(m, r.metrics(f, col));
          ++c;
        }
      *mean = c ? s / c : nan;
      *max = c ? m : nan;
      return c;
    };
    double lt, lmx, qt, qmx, a, b;
    const int common = stats(lp, 2, &lt, &lmx);
    stats(qp, 2, &qt, &qmx);
    std::ostringstream os;
    os << std::setprecision(6);
    os << "somato distribute --compare: " << in.motion_path << " on " << system.model().name << "\n"
       << "LP: " << toString(lp.method.formulation) << " / " << toString(lp.method.solver)
       << ", w_LP = " << problem.w_LP << "\n"
       << "QP: " << toString(qp.method.formulation) << " / " << toString(qp.method.solver)
       << ", w_QP = " << problem.w_QP << "\n"
       << "frames: " << n << ", solved by both: " << common << "\n";
    if (common == 0) {  // no means over an empty set
      os << "no frame solved by both: no side-by-side means\n";
    } else {
      os << "mean time per frame (s): LP " << lt << "  QP " << qt << "  ratio LP/QP " << lt / qt
         << "\n";
      stats(lp, 3, &a, &b);
      os << "||tau - J^T f||^2: LP mean " << a << " max " << b;
      stats(qp, 3, &a, &b);
      os << "  QP mean " << a << " max " << b << "\n";
      stats(lp, 4, &a, &b);
      os << "||f - f_s||^2 (N^2): LP mean " << a << " max " << b;
      stats(qp, 4, &a, &b);
      os << "  QP mean " << a << " max " << b << "\n";
    }
    os << "\n" << summary.str();
    writeFileAtomically(out + "/summary.txt", os.str());
    std::cout << os.str();
  }
  std::cout << "distribute: " << n << " frames, " << nl << " paths, " << topo.ndof << " DOF -> "
            << out << "\n";
  return failed ? 1 : 0;
}

}  // namespace somato::cli
