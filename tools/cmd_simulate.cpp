// somato simulate --model M.xml [--fix B1,B2] --duration S --out DIR [--accuracy A]
//                 [--integrator I] [--interval S] [--vl-mass KG] [--no-dampers]
//                 [--toe-stretch M] [--digits N]
#include "cli.h"

#include <somato/core/io/pose_table.h>
#include <somato/core/io/text.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/simulation/simulation.h>

#include <cmath>
#include <iostream>
#include <sstream>

namespace somato::cli {

namespace {
Eigen::MatrixXd stack(const std::vector<Eigen::VectorXd>& rows, int cols) {
  Eigen::MatrixXd m(rows.size(), cols);
  for (size_t r = 0; r < rows.size(); ++r) m.row(r) = rows[r].transpose();
  return m;
}
}  // namespace

int runSimulate(int argc, char** argv) {
  const std::string usage =
      "usage: somato simulate --model M.xml [--fix B1,B2,...] --duration S --out DIR\n"
      "         [--accuracy A] [--integrator "
      "dopri5|rkmerson|rosenbrock|rkfeldberg|rk3|cpodes|verlet]\n"
      "         [--interval S] [--vl-mass KG] [--no-dampers] [--toe-stretch M] [--digits N]\n"
      "  Forward dynamics from the default pose at rest, all active muscle tensions zero\n"
      "  (the gravity-drop test). --fix welds bodies to ground (besides the model's\n"
      "  <fixed> bodies; the first becomes the root of the simulated tree). Defaults:\n"
      "  accuracy 1e-6, dopri5 (explicit Dormand-Prince 5(4)), interval 0.01 s, massless\n"
      "  quasi-static virtual links (--vl-mass KG gives them a regularising mass instead;\n"
      "  --no-dampers implies 0.01 kg), toe region 0.001 m. --toe-stretch M (m): spring\n"
      "  and damper of every wire engage linearly over the first M of stretch,\n"
      "  T = min(1, s/M) (k s + c ldot), so tensions are continuous at slack; 0 = none\n"
      "  (the linear law; the human53 drop then takes ~3x longer). Writes DIR/states.sto\n"
      "  (model pose coordinates, rad and m, then generalized speeds, rad/s and m/s),\n"
      "  tensions.sto (N), lengths.sto (m) and energy.sto (J: kinetic, gravity, elastic,\n"
      "  dissipated, active work, total).\n"
      "  On a failure every frame before it is written and the exit status is 1.\n";
  Args args(argc, argv, 2,
            {"--model", "--fix", "--duration", "--out", "--accuracy", "--integrator", "--interval",
             "--vl-mass", "--toe-stretch", "--digits"},
            {"--no-dampers"}, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::string model_path = args.required("--model"), out = args.required("--out");
  const double duration = args.number("--duration", 0);
  if (!args.has("--duration")) throw UsageError("missing required option --duration");
  if (!(duration > 0)) throw UsageError("--duration must be > 0 s");
  const int digits = args.digits();
  SimulationOptions opt;
  opt.accuracy = args.number("--accuracy", opt.accuracy);
  if (!(opt.accuracy > 0 && opt.accuracy < 1)) throw UsageError("--accuracy must be in (0, 1)");
  opt.report_interval_s = args.number("--interval", opt.report_interval_s);
  if (!(opt.report_interval_s > 0)) throw UsageError("--interval must be > 0 s");
  opt.virtual_link_mass_kg = args.number("--vl-mass", opt.virtual_link_mass_kg);
  if (!(opt.virtual_link_mass_kg > 0)) throw UsageError("--vl-mass must be > 0 kg");
  if (args.has("--vl-mass")) opt.quasi_static_virtual_links = false;
  try {
    opt.integrator = integratorFromString(args.get("--integrator", toString(opt.integrator)));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--integrator: ") + e.what());
  }
  opt.forces.dampers = !args.has("--no-dampers");
  opt.forces.toe_stretch_m = args.number("--toe-stretch", opt.forces.toe_stretch_m);
  if (!(opt.forces.toe_stretch_m >= 0 && std::isfinite(opt.forces.toe_stretch_m)))
    throw UsageError("--toe-stretch must be >= 0 m (0 = no toe region)");
  if (args.has("--fix")) {
    for (std::string& b : text::splitNonEmpty(args.get("--fix", ""), ','))
      opt.fixed_bodies.push_back(std::move(b));
  }
  Model model = loadModelFile(model_path);
  for (const std::string& b : opt.fixed_bodies)
    if (model.findBody(b) < 0)
      throw InputError({{"--fix", 0, "fixed", b, "'" + b + "' is not a body of " + model_path}});
  Simulation sim(std::move(model), opt);
  for (const Diagnostic& d : sim.warnings()) std::cerr << "warning: " << d.str() << "\n";
  makeDirectory(out);
  SimulationRecord rec;
  const SimulationReport st = sim.run(duration, rec);

  const Topology& topo = sim.system().topology();
  const int n = static_cast<int>(rec.time_s.size());
  Eigen::VectorXd time(n);
  for (int i = 0; i < n; ++i) time[i] = rec.time_s[i];
  std::vector<std::string> state_labels = topo.coordinate_names;
  state_labels.insert(state_labels.end(), topo.dof_names.begin(), topo.dof_names.end());
  Eigen::MatrixXd states(n, topo.ncoord + topo.ndof);
  for (int i = 0; i < n; ++i) {
    states.row(i).head(topo.ncoord) = rec.coordinates[i].transpose();
    states.row(i).tail(topo.ndof) = rec.speeds[i].transpose();
  }
  std::vector<std::string> path_names;
  for (const PathForceParameters& p : sim.forces().parameters()) path_names.push_back(p.name);
  const int nl = static_cast<int>(path_names.size());
  Eigen::MatrixXd energy(n, 6);
  for (int i = 0; i < n; ++i) energy.row(i) = rec.energy_J[i].transpose();
  writeSto(makeTable("states (rad, m; rad/s, m/s)", state_labels, time, states),
           out + "/states.sto", digits);
  writeSto(makeTable("tensions (N)", path_names, time, stack(rec.tensions_N, nl)),
           out + "/tensions.sto", digits);
  writeSto(makeTable("lengths (m)", path_names, time, stack(rec.lengths_m, nl)),
           out + "/lengths.sto", digits);
  writeSto(makeTable("energy budget (J)", SimulationRecord::energyLabels(), time, energy),
           out + "/energy.sto", digits);
  std::cout << "simulate: " << n << " frames to t = " << st.time_s << " s, " << st.steps
            << " steps, " << st.rejected_steps << " rejected, " << st.evaluations
            << " evaluations (" << toString(opt.integrator) << ", accuracy " << opt.accuracy
            << "), " << topo.ndof << " DOF, " << nl << " wires+cartilages -> " << out
            << "/states.sto, tensions.sto, lengths.sto, energy.sto\n";
  if (!st.status.ok()) throw std::runtime_error(model_path + ": " + st.status.message);
  return 0;
}

}  // namespace somato::cli
