// hanging_statics: the static equilibrium of a model hanging from a fixed body:
// minimises gravity + elastic energy of all wires and cartilages (plugin/dynamics/statics.h)
// instead of letting a damped simulation settle, then checks that the weld reaction equals the
// total weight and that the generalized-force residual vanishes.
//
//   hanging_statics [model.xml] [fixed body or "-"] [relative tolerance] [widths]
// widths: the smoothing continuation (StaticsOptions::smoothing_widths_m), comma-separated in
// m (e.g. 1e-3,1e-4,1e-5, the default), or "-" for the exact law from the start.
// A fifth argument sets StaticsOptions::smoothed_relative_tolerance (default 3e-3).
// Defaults: models/human53.xml fixing "head" if it exists, else models/arm_biceps.xml (whose
// ground is the thorax, so nothing extra is fixed); tolerance 1e-9 (of weight x 1 m).
// Exit status 1 if the solve does not converge (the message names iterations and residual).
#include "arguments.h"

#include <somato/core/model/model_xml.h>
#include <somato/plugin/dynamics/statics.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <numeric>
#include <string>

const char* kUsage =
    "usage: hanging_statics [model.xml] [fixed body or -] [relative tolerance] [widths]\n"
    "                       [smoothed relative tolerance]\n"
    "  The static equilibrium of a model hanging from a fixed body; checks the weld reaction\n"
    "  against the total weight. widths: smoothing widths in m, comma-separated, or - for the\n"
    "  exact law. Defaults: models/human53.xml fixing head (else models/arm_biceps.xml),\n"
    "  1e-9, 1e-3,1e-4,1e-5, 3e-3.\n";

// `text`, argument k, as a number (a usage error, exit status 2, otherwise).
double number(const std::string& text, int k) {
  return somato::examples::numberArgument(text, k, "hanging_statics", kUsage);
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
  StaticsOptions opt;
  if (fixed != "-") opt.fixed_bodies.push_back(fixed);
  if (argc > 3) opt.relative_tolerance = number(argv[3], 3);
  if (argc > 5) opt.smoothed_relative_tolerance = number(argv[5], 5);
  if (argc > 4) {
    opt.smoothing_widths_m.clear();
    for (std::string w = argv[4]; w != "-" && !w.empty();) {
      const size_t c = w.find(',');
      opt.smoothing_widths_m.push_back(number(w.substr(0, c), 4));
      w = c == std::string::npos ? "" : w.substr(c + 1);
    }
  }
  try {
    const StaticSolver statics(loadModel(path), opt);  // the model: only read
    StaticsWorkspace ws(statics);                      // the scratch: one per thread
    SimTK::State s = statics.makeDefaultState();
    const double V0 = statics.energy(s, ws);
    const auto t0 = std::chrono::steady_clock::now();
    const StaticsReport st = statics.solve(s, ws);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Model& m = statics.modelSystem().model();
    std::printf(
        "model %s: %d DOF solved (%zu wires, %zu cartilages, %zu virtual links); fixed: %s\n",
        m.name.c_str(), statics.system().ndof(), m.wires.size(), m.cartilages.size(),
        m.virtual_links.size(), statics.fixedBody().empty() ? "-" : statics.fixedBody().c_str());
    std::printf("%s after %d Newton iterations (%d gradient evaluations), %.3f s wall\n",
                st.status.ok() ? "converged" : "NOT converged", st.iterations,
                st.gradient_evaluations, wall);
    std::printf("  iterations per stage (smoothing widths, then the exact law):");
    for (int k : st.stage_iterations) std::printf(" %d", k);
    std::printf("\n");
    if (!st.status.ok()) std::printf("  %s\n", st.status.message.c_str());
    std::printf("max |generalized force residual| %.3g N m (tolerance %.3g)\n", st.max_gradient,
                st.tolerance);
    std::printf("energy: default pose %.6f J, static pose %.6f J (gravity %.6f, elastic %.6f)\n",
                V0, st.energy_J, st.gravity_energy_J, st.elastic_energy_J);
    Vec3 f, mo;
    statics.fixedBodyReaction(s, ws, f, mo);
    std::printf(
        "weld reaction (%.6f, %.6f, %.6f) N, |reaction| %.6f N, weight %.6f N "
        "(relative difference %.3g)\n",
        f.x(), f.y(), f.z(), f.norm(), statics.weight(),
        std::abs(f.norm() - statics.weight()) / statics.weight());
    Eigen::VectorXd l, T;
    statics.tensions(s, ws, l, T);
    std::vector<int> order(T.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return std::abs(T[a]) > std::abs(T[b]); });
    std::printf("%d of %d paths carry load; the largest (N):\n", int((T.array() != 0).count()),
                int(T.size()));
    for (int k = 0; k < std::min<int>(15, T.size()); ++k)
      std::printf("  %-28s %12.3f   length %.5f m\n", statics.parameters()[order[k]].name.c_str(),
                  T[order[k]], l[order[k]]);
    return st.status.ok() ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "hanging_statics: " << e.what() << "\n";
    return 1;
  }
}
