// somato distribute --model M.xml --motion Q.sto --method lp|qp|both [--compare] ... --out DIR
#include "cli.h"
#include "id_pipeline.h"

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <numeric>
#include <sstream>

namespace somato::cli {
namespace {

struct Run {
  std::string tag;  // "lp", "qp" or the criterion's name
  DistributionFormulation formulation;
  DistributionSolver solver;
  Eigen::MatrixXd tension, metrics;
  std::vector<std::string> failure;
};

const std::vector<std::string> kMetricLabels = {
    "status", "iterations", "time_s", "torque_residual_sq", "tension_deviation_sq",
    "at_bound", "objective", "kkt_residual"};

}  // namespace

int runDistribute(int argc, char** argv) {
  std::vector<std::string> names = idOptionNames();
  names.insert(names.end(), {"--method", "--out", "--digits", "--w-lp", "--w-qp", "--w-residual",
                             "--lp-solver", "--qp-solver", "--criterion", "--solver",
                             "--nominal-tension", "--max-force"});
  Args args(argc, argv, 2, names, {"--help", "--compare", "--exact"});
  if (args.has("--help")) {
    std::cout
        << "usage: somato distribute --model M.xml --motion Q.sto [--method lp|qp|both] [--compare]\n"
           "         [--exact] [--w-lp W] [--w-qp W] [--lp-solver glpk|ipopt]\n"
           "         [--qp-solver active-set|ipopt] [--criterion weighted-squares|weighted-cubes|\n"
           "         min-max [--solver S] [--w-residual W] [--max-force N]] [--nominal-tension N]\n"
           "         [--cutoff HZ] [--rate HZ] [external loads as `somato inverse-dynamics`:\n"
           "          --loads L.sto | --external-loads X.xml [--grf G.mot] | --c3d T.c3d\n"
           "          --platform N=body,...] --out DIR [--digits N]\n"
           "  Inverse dynamics as `somato inverse-dynamics`, then per frame the wire tensions T\n"
           "  (N, positive pulls) with tau_G = -J^T T (free-joint rows excluded: residuals).\n"
           "  lp = relaxed LP (eq. 25-30), qp = relaxed QP (eq. 31-32); --exact: the exact\n"
           "  forms (eq. 11-13, 20-24). Defaults: w_LP 1e8, w_QP 1e6 (the paper), GLPK, active set.\n"
           "  Writes DIR/tensions.sto and metrics.sto (one method) or tensions_<m>.sto and\n"
           "  metrics_<m>.sto, and summary.txt (per method: solved/failed frames, mean and median\n"
           "  time, mean and max of both error measures); --compare (or --method both) also\n"
           "  compare.sto and the side-by-side summary in summary.txt.\n"
           "  metrics: status (0 solved, 1 infeasible, 2 iteration limit, 3 invalid input,\n"
           "  4 numerical failure, 5 unsupported, 6 frame failed before the solve), iterations,\n"
           "  time_s, ||tau - J^T f||^2, ||f - f_s||^2 (N^2), at_bound, objective, kkt_residual.\n";
    return 0;
  }
  if (!args.positional().empty()) throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const IdInputs in = idInputsFromArgs(args);
  const std::string out = args.required("--out");
  const int digits = args.digits();
  const bool exact = args.has("--exact");
  std::vector<Run> runs;
  auto solverOf = [](const std::string& text) {
    try { return parseSolver(text); } catch (const std::exception& e) { throw UsageError(e.what()); }
  };
  if (args.has("--criterion")) {
    DistributionFormulation f;
    try { f = parseFormulation(args.get("--criterion", "")); } catch (const std::exception& e) { throw UsageError(e.what()); }
    const DistributionSolver s = solverOf(args.get("--solver", "ipopt"));
    runs.push_back({args.get("--criterion", ""), f, s, {}, {}, {}});
  } else {
    const std::string method = args.get("--method", args.has("--compare") ? "both" : "qp");
    if (method != "lp" && method != "qp" && method != "both")
      throw UsageError("--method must be lp, qp or both, not '" + method + "'");
    if (method == "lp" || method == "both")
      runs.push_back({"lp", exact ? DistributionFormulation::ExactLP : DistributionFormulation::RelaxedLP,
                      solverOf(args.get("--lp-solver", "glpk")), {}, {}, {}});
    if (method == "qp" || method == "both")
      runs.push_back({"qp", exact ? DistributionFormulation::ExactQP : DistributionFormulation::RelaxedQP,
                      solverOf(args.get("--qp-solver", exact ? "ipopt" : "active-set")), {}, {}, {}});
  }
  const bool compare = args.has("--compare") || runs.size() == 2;
  if (args.has("--compare") && runs.size() != 2) throw UsageError("--compare needs --method both (LP and QP)");
  for (const Run& r : runs)
    if (!isSupported(r.formulation, r.solver))
      throw UsageError(std::string("solver ") + toString(r.solver) + " does not implement " + toString(r.formulation));

  SomatoSystem system(loadModel(in.model_path));
  const Topology& topo = system.topology();
  DistributionProblem problem = makeDistributionProblem(system.model(), args.number("--max-force", 1000));
  const int nl = static_cast<int>(problem.kind.size());
  problem.w_LP = args.number("--w-lp", problem.w_LP);
  problem.w_QP = args.number("--w-qp", problem.w_QP);
  problem.w_residual = args.number("--w-residual", problem.w_residual);
  if (args.has("--nominal-tension"))
    problem.nominal_tension_N = Eigen::VectorXd::Constant(nl, args.number("--nominal-tension", 0));
  // Free joints are actuated: their rows of tau_G are residuals, not asked of the wires.
  problem.a_tau = Eigen::VectorXd::Ones(topo.ndof);
  std::vector<int> free_dofs;
  for (const Link& L : topo.links)
    if (!L.is_virtual && L.type == JointType::Free)
      for (int i = 0; i < 6; ++i) free_dofs.push_back(L.dof_offset + i);
  for (int d : free_dofs) problem.a_tau[d] = 0;

  std::vector<ForceDistributor> solvers;
  for (const Run& r : runs) solvers.emplace_back(problem, r.formulation, r.solver);
  WireKinematics kin(system);
  Eigen::VectorXd tau_w;
  std::vector<int> frame_done;
  // Sized after the pipeline knows the frame count: grow as frames come.
  std::vector<std::vector<DistributionResult>> results(runs.size());
  auto per_frame = [&](int f, const SimTK::State& state, const Eigen::VectorXd& tau) {
    kin.compute(state, false);
    tau_w = tau;
    for (int d : free_dofs) tau_w[d] = 0;
    DistributionFrame frame;
    frame.time_s = state.getTime();
    frame.index = f;
    frame.theta = system.getCoordinates(state);
    frame.theta_dot = system.getSpeeds(state);
    for (size_t k = 0; k < runs.size(); ++k) {
      if (static_cast<int>(results[k].size()) <= f) results[k].resize(f + 1);
      results[k][f] = solvers[k].solve(kin.data().J, tau_w, frame);
    }
    frame_done.push_back(f);
  };
  const IdResults id = runIdPipeline(system, in, per_frame);
  const int n = static_cast<int>(id.motion.time_s.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t k = 0; k < runs.size(); ++k) {
    Run& r = runs[k];
    results[k].resize(n);
    r.tension = Eigen::MatrixXd::Constant(n, nl, nan);
    r.metrics = Eigen::MatrixXd::Constant(n, kMetricLabels.size(), nan);
    r.failure.assign(n, "");
    std::vector<char> solved(n, 0);
    for (int f : frame_done) solved[f] = 1;
    for (int f = 0; f < n; ++f) {
      if (!solved[f]) {
        r.metrics(f, 0) = 6;
        r.failure[f] = "inverse dynamics failed: " + id.failure[f];
        continue;
      }
      const DistributionResult& d = results[k][f];
      if (d.tension_N.size() == nl) r.tension.row(f) = d.tension_N.transpose();
      r.metrics.row(f) << static_cast<int>(d.status), d.iterations, d.solve_time_s,
          d.torque_residual_sq, d.tension_deviation_sq, d.at_bound, d.objective, d.kkt_residual;
      if (d.status != DistributionStatus::Solved)
        r.failure[f] = std::string(toString(d.status)) + (d.reason.empty() ? "" : ": " + d.reason);
      if (!id.failure[f].empty())  // e.g. virtual links not balanced: J is of the last iterate
        r.failure[f] += (r.failure[f].empty() ? "" : "; ") + id.failure[f];
    }
  }
  makeDirectory(out);
  const Eigen::VectorXd& time = id.motion.time_s;
  writeSto(makeTable("generalized forces tau_G (N m, N)", topo.dof_names, time, id.tau), out + "/tau.sto", digits);
  for (const Run& r : runs) {
    const std::string suffix = runs.size() == 1 ? "" : "_" + r.tag;
    writeSto(makeTable(std::string("tensions (N), ") + toString(r.formulation) + " / " + toString(r.solver),
                       problem.names, time, r.tension), out + "/tensions" + suffix + ".sto", digits);
    writeSto(makeTable(std::string("metrics, ") + toString(r.formulation) + " / " + toString(r.solver),
                       kMetricLabels, time, r.metrics), out + "/metrics" + suffix + ".sto", digits);
  }
  int failed = 0;
  for (const Run& r : runs)
    for (int f = 0; f < n; ++f)
      if (!r.failure[f].empty()) {
        ++failed;
        std::cerr << "somato distribute: " << in.motion_path << ": frame " << f << " (time " << time[f]
                  << " s), " << r.tag << ": " << r.failure[f] << "\n";
      }
  // Per-method summary over the frames that method solved (every run, also without --compare).
  std::ostringstream summary;
  summary << std::setprecision(6) << "somato distribute: " << in.motion_path << " on " << system.model().name
          << ", " << n << " frames\n";
  for (const Run& r : runs) {
    std::vector<double> t;
    double res_sum = 0, res_max = 0, dev_sum = 0, dev_max = 0, it_sum = 0, bound_sum = 0;
    for (int f = 0; f < n; ++f) {
      if (!r.failure[f].empty()) continue;
      t.push_back(r.metrics(f, 2));
      res_sum += r.metrics(f, 3);
      res_max = std::max(res_max, r.metrics(f, 3));
      dev_sum += r.metrics(f, 4);
      dev_max = std::max(dev_max, r.metrics(f, 4));
      it_sum += r.metrics(f, 1);
      bound_sum += r.metrics(f, 5);
    }
    const int solved = static_cast<int>(t.size());
    summary << r.tag << " (" << toString(r.formulation) << " / " << toString(r.solver) << "): solved " << solved
            << ", failed " << n - solved << "\n";
    if (solved == 0) continue;
    const double mean_t = std::accumulate(t.begin(), t.end(), 0.0) / solved;
    std::nth_element(t.begin(), t.begin() + solved / 2, t.end());
    summary << "  time per frame (s): mean " << mean_t << " median " << t[solved / 2] << "\n"
            << "  iterations: mean " << it_sum / solved << "; wires at a bound: mean " << bound_sum / solved << "\n"
            << "  ||tau - J^T f||^2: mean " << res_sum / solved << " max " << res_max << "\n"
            << "  ||f - f_s||^2 (N^2): mean " << dev_sum / solved << " max " << dev_max << "\n";
  }
  if (!compare) {
    std::ofstream(out + "/summary.txt") << summary.str();
    std::cout << summary.str();
  }
  if (compare) {
    const Run &lp = runs[0], &qp = runs[1];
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
    auto stats = [&](const Run& r, int col, double* mean, double* max) {
      double s = 0, m = -std::numeric_limits<double>::infinity();
      int c = 0;
      for (int f = 0; f < n; ++f)
        if (lp.failure[f].empty() && qp.failure[f].empty()) {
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
       << "LP: " << toString(lp.formulation) << " / " << toString(lp.solver) << ", w_LP = " << problem.w_LP << "\n"
       << "QP: " << toString(qp.formulation) << " / " << toString(qp.solver) << ", w_QP = " << problem.w_QP << "\n"
       << "frames: " << n << ", solved by both: " << common << "\n"
       << "mean time per frame (s): LP " << lt << "  QP " << qt << "  ratio LP/QP " << lt / qt << "\n";
    stats(lp, 3, &a, &b);
    os << "||tau - J^T f||^2: LP mean " << a << " max " << b;
    stats(qp, 3, &a, &b);
    os << "  QP mean " << a << " max " << b << "\n";
    stats(lp, 4, &a, &b);
    os << "||f - f_s||^2 (N^2): LP mean " << a << " max " << b;
    stats(qp, 4, &a, &b);
    os << "  QP mean " << a << " max " << b << "\n";
    os << "\n" << summary.str();
    std::ofstream(out + "/summary.txt") << os.str();
    std::cout << os.str();
  }
  std::cout << "distribute: " << n << " frames, " << nl << " paths, " << topo.ndof << " DOF -> " << out << "\n";
  return failed ? 1 : 0;
}

}  // namespace somato::cli
