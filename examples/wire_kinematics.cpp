// Wire lengths and moment arms at a model's default pose.
//
//   wire_kinematics [model.xml] [dof]
//
// Loads a model (default: models/arm_biceps.xml of the source tree), builds its Simbody
// system, computes the wire kinematics at the default pose and prints, for every wire, its
// length and its moment arm about one DOF (default: the elbow flexion angle "elbow.angle").
// The moment arm is r = -dl/dtheta (metres): a wire that shortens as the DOF increases has a
// positive moment arm and, pulling with tension T, produces the generalized force r T.
// A wire between a bone and a virtual link (the biceps heads and their common tendon in
// arm_biceps.xml) has no elbow moment arm of its own: the link's 6 DOF carry its motion.
#include "arguments.h"

#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/system/system.h>

#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#ifndef SOMATO_MODELS_DIR
#define SOMATO_MODELS_DIR "models"
#endif

const char* kUsage =
    "usage: wire_kinematics [model.xml] [dof]\n"
    "  Prints every wire's length (m) and moment arm r = -dl/dtheta (m) about one DOF at the\n"
    "  model's default pose (defaults: models/arm_biceps.xml, elbow.angle).\n";

int main(int argc, char** argv) {
  if (somato::examples::helpRequested(argc, argv, kUsage)) return 0;
  const std::string path = argc > 1 ? argv[1] : std::string(SOMATO_MODELS_DIR) + "/arm_biceps.xml";
  const std::string dof_name = argc > 2 ? argv[2] : "elbow.angle";
  try {
    // The model is plain data; the system owns its Simbody counterpart.
    const somato::SomatoSystem system(somato::loadModel(path));
    const int dof = system.topology().findDof(dof_name);
    if (dof < 0) {
      std::fprintf(stderr, "%s: no DOF named '%s'; the DOFs are:\n", path.c_str(),
                   dof_name.c_str());
      for (const auto& name : system.topology().dof_names)
        std::fprintf(stderr, "  %s\n", name.c_str());
      return 1;
    }

    // States are the mutable part: here the default pose, realized to Stage::Position.
    const SimTK::State state = system.makeDefaultState();
    somato::StateWireKinematics kinematics(system);
    kinematics.compute(state, /*with_speeds=*/false);
    const somato::WireKinematicsData& data = kinematics.data();

    std::printf("%s: %d DOF, %zu wires; moment arms about %s\n", system.model().name.c_str(),
                system.ndof(), system.model().wires.size(), dof_name.c_str());
    std::printf("%-22s %12s %16s\n", "wire", "length (m)", "moment arm (m)");
    // Rows of J: the wires in model order (then the cartilages, not printed here).
    for (std::size_t i = 0; i < system.model().wires.size(); ++i) {
      const int row = static_cast<int>(i);
      const double moment_arm_m = 0.0 - data.J.coeff(row, dof);  // 0.0 - x: no "-0"
      std::printf("%-22s %12.6f %16.6f\n", system.model().wires[i].name.c_str(), data.length_m[row],
                  moment_arm_m);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
