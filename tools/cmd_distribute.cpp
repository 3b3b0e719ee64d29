// somato distribute --model M.xml --motion Q.sto --method lp|qp|both [--compare] ... --out DIR
#include "analysis_args.h"
#include "cli.h"

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/analysis/analysis.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <numeric>
#include <sstream>

namespace somato::cli {

int runDistribute(int argc, char** argv) {
  std::vector<std::string> names = analysisOptionNames();
  names.insert(names.end(),
               {"--method", "--out", "--digits", "--w-lp", "--w-qp", "--w-residual", "--lp-solver",
                "--qp-solver", "--criterion", "--solver", "--nominal-tension", "--max-force"});
  Args args(argc, argv, 2, names, {"--help", "--compare", "--exact"});
  if (args.has("--help")) {
    std::cout
        << "usage: somato distribute --model M.xml --motion Q.sto [--method lp|qp|both] "
           "[--compare]\n"
           "         [--exact] [--w-lp W] [--w-qp W] [--lp-solver glpk|ipopt]\n"
           "         [--qp-solver active-set|ipopt] [--criterion weighted-squares|weighted-cubes|\n"
           "         min-max [--solver S] [--w-residual W] [--max-force N]] [--nominal-tension N]\n"
           "         [--cutoff HZ] [--rate HZ] [external loads as `somato inverse-dynamics`:\n"
           "          --loads L.sto | --external-loads X.xml [--grf G.mot] | --c3d T.c3d\n"
           "          --platform N=body,...] --out DIR [--digits N]\n"
           "  Inverse dynamics as `somato inverse-dynamics`, then per frame the wire tensions T\n"
           "  (N, positive pulls) with tau_G = -J^T T (free-joint rows excluded: residuals).\n"
           "  lp = relaxed LP (eq. 25-30), qp = relaxed QP (eq. 31-32); --exact: the exact\n"
           "  forms (eq. 11-13, 20-24). Defaults: w_LP 1e8, w_QP 1e6 (the paper), GLPK, active "
           "set.\n"
           "  Writes DIR/tensions.sto and metrics.sto (one method) or tensions_<m>.sto and\n"
           "  metrics_<m>.sto, and summary.txt (per method: solved/failed frames, mean and median\n"
           "  time, mean and max of both error measures); --compare (or --method both) also\n"
           "  compare.sto and the side-by-side summary in summary.txt.\n"
           "  metrics: status (0 solved, 1 infeasible, 2 iteration limit, 3 invalid input,\n"
           "  4 numerical failure, 5 unsupported, 6 frame failed before the solve), iterations,\n"
           "  time_s, ||tau - J^T f||^2, ||f - f_s||^2 (N^2), at_bound, objective, kkt_residual.\n";
    return 0;
  }
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  AnalysisArgs in = analysisArgsFromArgs(args);
  const std::string out = args.required("--out");
  const int digits = args.digits();
  const bool exact = args.has("--exact");
  std::vector<DistributionMethod>& runs = in.options.distribution.methods;
  auto solverOf = [](const std::string& text) {
    try {
      return parseSolver(text);
    } catch (const std::exception& e) {
      throw UsageError(e.what());
    }
  };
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
    const std::string method = args.get("--method", args.has("--compare") ? "both" : "qp");
    if (method != "lp" && method != "qp" && method != "both")
      throw UsageError("--method must be lp, qp or both, not '" + method + "'");
    if (method == "lp" || method == "both")
      runs.push_back({"lp",
                      exact ? DistributionFormulation::ExactLP : DistributionFormulation::RelaxedLP,
                      solverOf(args.get("--lp-solver", "glpk"))});
    if (method == "qp" || method == "both")
      runs.push_back({"qp",
                      exact ? DistributionFormulation::ExactQP : DistributionFormulation::RelaxedQP,
                      solverOf(args.get("--qp-solver", exact ? "ipopt" : "active-set"))});
  }
  const bool compare = args.has("--compare") || runs.size() == 2;
  if (args.has("--compare") && runs.size() != 2)
    throw UsageError("--compare needs --method both (LP and QP)");
  for (const DistributionMethod& r : runs)
    if (!isSupported(r.formulation, r.solver))
      throw UsageError(std::string("solver ") + toString(r.solver) + " does not implement " +
                       toString(r.formulation));

  DistributionSettings& settings = in.options.distribution;
  settings.default_max_force_N = args.number("--max-force", 1000);
  settings.w_LP = args.number("--w-lp", settings.w_LP);
  settings.w_QP = args.number("--w-qp", settings.w_QP);
  settings.w_residual = args.number("--w-residual", settings.w_residual);
  if (args.has("--nominal-tension"))
    settings.nominal_tension_N = args.number("--nominal-tension", 0);

  SomatoSystem system(loadModel(in.model_path));
  const Topology& topo = system.topology();
  const Analysis analysis(system, in.options);
  const DistributionProblem& problem = analysis.problem();
  const int nl = static_cast<int>(problem.kind.size());
  const AnalysisResult id = runAnalysis(analysis, in.motion_path);
  const std::vector<DistributionRun>& dist = id.distributions;
  const int n = static_cast<int>(id.motion.time_s.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  makeDirectory(out);
  const Eigen::VectorXd& time = id.motion.time_s;
  writeSto(makeTable("generalized forces tau_G (N m, N)", topo.dof_names, time, id.tau_G),
           out + "/tau.sto", digits);
  for (const DistributionRun& r : dist) {
    const DistributionMethod& m = r.method;
    const std::string suffix = dist.size() == 1 ? "" : "_" + m.tag;
    writeSto(makeTable(std::string("tensions (N), ") + toString(m.formulation) + " / " +
                           toString(m.solver),
                       problem.names, time, r.tension_N),
             out + "/tensions" + suffix + ".sto", digits);
    writeSto(
        makeTable(std::string("metrics, ") + toString(m.formulation) + " / " + toString(m.solver),
                  distributionMetricLabels(), time, r.metrics),
        out + "/metrics" + suffix + ".sto", digits);
  }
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
    if (solved == 0) continue;
    const double mean_t = std::accumulate(t.begin(), t.end(), 0.0) / solved;
    std::nth_element(t.begin(), t.begin() + solved / 2, t.end());
    summary << "  time per frame (s): mean " << mean_t << " median " << t[solved / 2] << "\n"
            << "  iterations: mean " << it_sum / solved << "; wires at a bound: mean "
            << bound_sum / solved << "\n"
            << "  ||tau - J^T f||^2: mean " << res_sum / solved << " max " << res_max << "\n"
            << "  ||f - f_s||^2 (N^2): mean " << dev_sum / solved << " max " << dev_max << "\n";
  }
  if (!compare) {
    std::ofstream(out + "/summary.txt") << summary.str();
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
       << "frames: " << n << ", solved by both: " << common << "\n"
       << "mean time per frame (s): LP " << lt << "  QP " << qt << "  ratio LP/QP " << lt / qt
       << "\n";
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
  std::cout << "distribute: " << n << " frames, " << nl << " paths, " << topo.ndof << " DOF -> "
            << out << "\n";
  return failed ? 1 : 0;
}

}  // namespace somato::cli
