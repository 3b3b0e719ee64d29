// Shared fixtures of the retargeting tests: the human53 model and the shipped kick trials.
#pragma once

#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "test_support.h"

namespace somato::test {

inline const Model& human53() {
  static const Model m = loadModel(test::modelPath("human53.xml"));
  return m;
}
inline const Topology& topo53() {
  static const Topology t = buildTopology(human53());
  return t;
}

struct Trial {
  const char* bvh;
  const char* map;
  const char* toe_joint;  // BVH joint whose End Site (or origin) is the right toe
  bool end_site;
  double bvh_peak_s;  // docs/motion-capture.md (measured by tests/core/motion/test_bvh.cpp)
};
inline const Trial kTrials[] = {
    {"mocap_kick/cmu_bvh/cmu_10_01.bvh", "cmu.map.tsv", "rFoot", true, 4.96},
    {"mocap_kick/cmu_bvh/cmu_10_03.bvh", "cmu.map.tsv", "rFoot", true, 1.12},
    {"mocap_kick/mass_snu/mass_kick.bvh", "mass.map.tsv", "Character1_RightToeBase", false, 0.51},
};

inline std::string mapPath(const char* map) {
  return test::sourceDir() + "/models/retarget/" + map;
}

/// Peak of |central difference over +-5 frames| of a trajectory (frames x 3): index.
inline int peakSpeedFrame(const std::vector<Eigen::Vector3d>& x, double dt,
                          double* peak = nullptr) {
  int best = -1;
  double vmax = -1;
  for (int f = 5; f + 5 < static_cast<int>(x.size()); ++f) {
    const double v = (x[f + 5] - x[f - 5]).norm() / (10 * dt);
    if (v > vmax) {
      vmax = v;
      best = f;
    }
  }
  if (peak) *peak = vmax;
  return best;
}

}  // namespace somato::test
