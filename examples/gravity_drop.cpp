// gravity_drop: the paper's gravity-drop test (Nakamura et al. 2005, Figure 9). All muscle
// tensions zero, one body welded to ground (the head, or what a small model has), the body
// hangs and stretches down under gravity. Prints the energy budget and the final tensions.
//
//   gravity_drop [model.xml] [fixed body or "-"] [duration_s] [virtual link mass kg, or "qs"]
//                [integrator] [accuracy] [link drag fraction] [wire toe region m]
// Defaults: models/human53.xml if it exists (fixing "head"), else models/arm_biceps.xml
// (whose ground is the thorax, so nothing extra is fixed); 2 s; quasi-static virtual links
// ("qs"; a mass in kg gives them that regularising mass instead); dopri5; 1e-6; 1e-4; 0.001 m
// (0 = the linear law).
#include "arguments.h"

#include <somato/core/model/model_xml.h>
#include <somato/plugin/simulation/simulation.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>

const char* kUsage =
    "usage: gravity_drop [model.xml] [fixed body or -] [duration_s] [virtual link mass kg, or qs]\n"
    "                    [integrator] [accuracy] [link drag fraction] [wire toe region m]\n"
    "  The gravity-drop test: all muscle tensions zero, one body welded to ground; prints the\n"
    "  energy budget and the final tensions. Defaults: models/human53.xml fixing head (else\n"
    "  models/arm_biceps.xml), 2 s, qs, dopri5, 1e-6, 1e-4, 0.001 m.\n";

// `text`, argument k, as a number (a usage error, exit status 2, otherwise).
double number(const std::string& text, int k) {
  return somato::examples::numberArgument(text, k, "gravity_drop", kUsage);
}

int main(int argc, char** argv) {
  if (somato::examples::helpRequested(argc, argv, kUsage)) return 0;
  using namespace somato;
  std::string path = std::string(SOMATO_MODELS_DIR) + "/human53.xml", fixed = "head";
  if (!std::ifstream(path)) {
    path = std::string(SOMATO_MODELS_DIR) + "/arm_biceps.xml";
    fixed = "-";
  }
  if (argc > 1) path = argv[1];
  if (argc > 2) fixed = argv[2];
  const double duration = argc > 3 ? number(argv[3], 3) : 2.0;
  SimulationOptions opt;
  if (argc > 4 && std::string(argv[4]) != "qs") {
    opt.virtual_link_mass_kg = number(argv[4], 4);
    opt.quasi_static_virtual_links = false;
  }
  if (argc > 5) {
    try {
      opt.integrator = integratorFromString(argv[5]);
    } catch (const std::exception& e) {
      std::cerr << "gravity_drop: argument 5: " << e.what() << "\n" << kUsage;
      return 2;
    }
  }
  if (argc > 6) opt.accuracy = number(argv[6], 6);
  if (argc > 7) opt.forces.link_drag_fraction = number(argv[7], 7);
  if (argc > 8) opt.forces.toe_stretch_m = number(argv[8], 8);  // 0: no toe region
  if (fixed != "-") opt.fixed_bodies.push_back(fixed);
  try {
    Simulation sim(loadModel(path), opt);
    for (const Diagnostic& d : sim.warnings()) std::cerr << "warning: " << d.str() << "\n";
    SimulationRecord rec;
    const auto t0 = std::chrono::steady_clock::now();
    const SimulationReport st = sim.run(duration, rec);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Model& m = sim.system().model();
    std::printf("model %s: %d DOF, %zu wires, %zu cartilages, %zu virtual links; fixed: %s\n",
                m.name.c_str(), sim.system().ndof(), m.wires.size(), m.cartilages.size(),
                m.virtual_links.size(), fixed.c_str());
    std::printf(
        "simulated %.3f s in %.3f s wall (real-time factor %.3g), %d steps (%d rejected, "
        "%ld evaluations), integrator %s accuracy %g, virtual links %s\n",
        st.time_s, wall, st.time_s / wall, st.steps, st.rejected_steps, st.evaluations,
        toString(opt.integrator), opt.accuracy,
        sim.quasiStaticVirtualLinks() ? "quasi-static" : "with regularising mass");
    if (!st.status.ok()) std::printf("FAILED: %s\n", st.status.message.c_str());
    const auto& e0 = rec.energy_J.front();
    const auto& e1 = rec.energy_J.back();
    std::printf("energy (J)      %14s %14s\n", "t=0", "end");
    for (int k = 0; k < 6; ++k)
      std::printf("  %-20s %14.6f %14.6f\n", SimulationRecord::energyLabels()[k].c_str(), e0[k],
                  e1[k]);
    std::printf("final tensions (N):\n");
    for (size_t i = 0; i < m.wires.size() + m.cartilages.size() && i < 40; ++i)
      std::printf("  %-28s %12.3f   length %.5f m\n", sim.forces().parameters()[i].name.c_str(),
                  rec.tensions_N.back()[i], rec.lengths_m.back()[i]);
    return st.status.ok() ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "gravity_drop: " << e.what() << "\n";
    return 1;
  }
}
