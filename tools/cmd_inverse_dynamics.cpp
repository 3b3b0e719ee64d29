// somato inverse-dynamics --model M.xml --motion Q.sto [--cutoff HZ] [--rate HZ]
//                          [--loads L.sto] [--external-loads X.xml [--grf G.mot]]
//                          [--c3d T.c3d --platform N=body,...|auto] ... --out DIR [--digits N]
#include "analysis_args.h"
#include "cli.h"

#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/analysis/analysis.h>

#include <iostream>

namespace somato::cli {

int runInverseDynamics(int argc, char** argv) {
  std::vector<std::string> names = analysisOptionNames();
  names.insert(names.end(), {"--out", "--digits"});
  const std::string usage =
      "usage: somato inverse-dynamics --model M.xml --motion Q.sto [--cutoff HZ] [--rate HZ]\n"
      "         [--loads L.sto] [--external-loads X.xml [--grf G.mot]]\n"
      "         [--c3d T.c3d --platform N=body[,N=body...]|auto [--lab-frame z-up|y-up|R]\n"
      "          [--lab-up AXIS|auto [--lab-forward AXIS]] [--lab-origin x,y,z]\n"
      "          [--platform-bodies B[,B...]] [--platform-markers B=M+M[,...]]\n"
      "          [--platform-threshold N] [--platform-distance M]]\n"
      "         [--body-map from=to[,...]] [--loads-cutoff HZ]\n"
      "         --out DIR [--digits N]\n"
      "  Q.sto: pose coordinates per frame (as `somato kinematics --pose`), any rate, may\n"
      "  be irregular (resampled at --rate Hz, default 1/median step). --cutoff: zero-lag\n"
      "  4th-order Butterworth cut-off (Hz, default 6; 0 = no filtering).\n"
      "  External loads (any combination; see docs/inverse-dynamics.md, External loads):\n"
      "  L.sto: columns <body>.fx .fy .fz (N), optional .mx .my .mz (N m) and .px .py .pz\n"
      "  (m, point of application; default body origin), all in ground.\n"
      "  X.xml: OpenSim ExternalLoads (ExternalForce: applied_to_body, *_expressed_in_body,\n"
      "  force/point/torque_identifier); data from its <datafile> or --grf G.mot.\n"
      "  T.c3d: force platforms, platform N (1-based) on the named body; lab axes to model\n"
      "  axes by --lab-frame (default z-up: lab Z up -> model Y up, X kept) or by the lab\n"
      "  axes that point up and forward, --lab-up/--lab-forward x|y|z|-x|... as for\n"
      "  'somato ik' (--lab-up auto: detected from the C3D's markers against the model's,\n"
      "  the decision printed; --lab-up alone: forward detected), lab origin at\n"
      "  --lab-origin (m, in model coordinates; default 0). --platform auto: each contact\n"
      "  (run of samples with |F| > --platform-threshold N, default 20) goes to the "
      "candidate\n"
      "  body nearest to the CoP (median over the contact, within --platform-distance m,\n"
      "  default 0.25); candidates --platform-bodies (default: bodies named calcn*/foot*),\n"
      "  their point the body origin from the motion or the centroid of C3D markers given by\n"
      "  --platform-markers (e.g. foot_r=RHEE+RTOE,foot_l=LHEE+LTOE).\n"
      "  --body-map renames the loads' bodies (e.g. calcn_r=foot_r). --loads-cutoff: "
      "low-pass\n"
      "  of the loads at their own rate before interpolation (Hz; default 0 = none, as "
      "OpenSim).\n"
      "  Writes DIR/tau.sto (generalized forces per DOF, N m / N), residuals.sto (the rows\n"
      "  of tau of the root, the free joint to ground: the external wrench the model's\n"
      "  tissues cannot produce), virtual_links.sto (balanced link poses, speeds and solver\n"
      "  status), motion.sto, speeds.sto, accelerations.sto (the smoothed motion), and with\n"
      "  loads loads.sto (applied loads in ground per frame: force N, point m, moment N m).\n";
  Args args(argc, argv, 2, names, {}, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const AnalysisArgs in = analysisArgsFromArgs(args);
  if (in.options.ground.predict)
    throw UsageError(
        "--grf predict makes the ground reaction an unknown of the force "
        "distribution: use `somato distribute --grf predict`");
  const std::string out = args.required("--out");
  const int digits = args.digits();
  SomatoSystem system(loadModelFile(in.model_path));
  const Topology& topo = system.topology();
  const Analysis analysis(system, in.options);
  const AnalysisResult r = runAnalysis(analysis, in.motion_path);
  makeDirectory(out);
  const Eigen::VectorXd& time = r.motion.time_s;
  const int n = static_cast<int>(time.size());
  writeSto(makeTable("generalized forces tau_G (N m, N)", topo.dof_names, time, r.tau_G),
           out + "/tau.sto", digits);
  writeSto(makeTable("smoothed pose coordinates (rad, m)", topo.coordinate_names, time,
                     r.motion.coordinates),
           out + "/motion.sto", digits);
  writeSto(makeTable("generalized speeds (rad/s, m/s)", topo.dof_names, time, r.motion.speeds),
           out + "/speeds.sto", digits);
  writeSto(makeTable("generalized accelerations (rad/s^2, m/s^2)", topo.dof_names, time,
                     r.motion.accelerations),
           out + "/accelerations.sto", digits);
  if (!r.load_labels.empty()) {
    std::vector<std::string> labels;
    for (const std::string& b : r.load_labels)
      for (const char* x : {".fx", ".fy", ".fz", ".px", ".py", ".pz", ".mx", ".my", ".mz"})
        labels.push_back(b + x);
    writeSto(makeTable("applied external loads in ground: force (N), point (m), moment (N m)",
                       labels, time, r.applied_loads),
             out + "/loads.sto", digits);
  }
  std::vector<std::string> free_names;
  const std::vector<int>& free_dofs = analysis.residualDofs();
  for (int d : free_dofs) free_names.push_back(topo.dof_names[d]);
  std::vector<std::string> vl_names;
  std::vector<int> vl_cols, vl_dofs;
  for (const Link& L : topo.links) {
    if (!L.is_virtual) continue;
    for (int i = 0; i < L.coord_count; ++i) {
      vl_names.push_back(topo.coordinate_names[L.coord_offset + i]);
      vl_cols.push_back(L.coord_offset + i);
    }
    for (int i = 0; i < L.dof_count; ++i) vl_dofs.push_back(L.dof_offset + i);
  }
  Eigen::MatrixXd res(n, free_dofs.size());
  for (size_t j = 0; j < free_dofs.size(); ++j) res.col(j) = r.tau_G.col(free_dofs[j]);
  writeSto(makeTable("root residuals (N m, N)", free_names, time, res), out + "/residuals.sto",
           digits);
  std::vector<std::string> vl_labels = vl_names;
  for (int d : vl_dofs) vl_labels.push_back(topo.dof_names[d]);
  vl_labels.insert(vl_labels.end(),
                   {"pose_converged", "pose_iterations", "pose_residual", "speed_residual"});
  Eigen::MatrixXd vlm(n, vl_labels.size());
  for (int f = 0; f < n; ++f) {
    int c = 0;
    for (int col : vl_cols) vlm(f, c++) = r.motion.coordinates(f, col);
    for (int d : vl_dofs) vlm(f, c++) = r.motion.speeds(f, d);
    vlm(f, c++) = r.vl_pose[f].ok() ? 1 : 0;
    vlm(f, c++) = r.vl_pose[f].iterations;
    vlm(f, c++) = r.vl_pose[f].max_residual;
    vlm(f, c++) = r.vl_speed[f].max_residual;
  }
  writeSto(makeTable("virtual links: balanced poses (rad, m), speeds (rad/s, m/s), solver status",
                     vl_labels, time, vlm),
           out + "/virtual_links.sto", digits);
  for (const FrameStatus& st : r.status)
    if (!st.ok())
      std::cerr << "somato inverse-dynamics: " << in.motion_path << ": " << st.str() << "\n";
  const int failed = r.failedFrames();
  std::cout << "inverse-dynamics: " << n - failed << " of " << n << " frames"
            << (r.motion.resampled ? " (resampled)" : "") << ", " << topo.ndof << " DOF, cut-off "
            << in.options.filter.cutoff_Hz << " Hz -> " << out
            << "/tau.sto, residuals.sto, virtual_links.sto\n";
  return failed ? 1 : 0;
}

}  // namespace somato::cli
