// Test/benchmark-only helper (header only): the force-distribution frames of a BVH motion
// retargeted onto a model -- the per-frame problem `somato distribute` solves, built from the
// same library calls in the same order:
//
//   somato motion retarget --bvh B --map M --model X --start S --end E --out q.sto
//     (tools/cmd_motion.cpp: Retargeter::run, the pose table written losslessly; here
//      formatted and parsed in memory, 17 digits)
//   somato distribute --model X --motion q.sto ...
//     (plugin/analysis.cpp Analysis::run without external loads: the pose table
//      mapped onto the model, filterMotion at the default 6 Hz, per frame the skeletal q with
//      the virtual links warm-started from the previous frame, VirtualLinkBalance::solvePoses,
//      the skeletal u, solveSpeeds, InverseDynamics::compute; then per distribution method:
//      StateWireKinematics::compute, free-joint rows of tau_G zeroed and a_tau = 0 there,
//      makeDistributionProblem(model, 1000 N)).
//
// tests/integration/test_distribution_kick.cpp checks that these frames are the command's (tau.sto
// and the tensions it writes). The CMU 10_01 kick (4.5-5.4 s, 109 frames on human53) is the case of
// the benchmarks; the BVH lives in ../shared/data (kickBvhPath() is "" when it is absent).
#pragma once

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/bvh.h>
#include <somato/core/motion/filter.h>
#include <somato/core/motion/retarget.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/system/system.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include "test_support.h"

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace somato::test {

struct RetargetedFrames {
  std::unique_ptr<SomatoSystem> system;
  DistributionProblem problem;           ///< as `somato distribute`: a_tau = 0 on free-joint DOFs
  std::vector<int> free_dofs;            ///< free-joint DOFs (their tau rows are residuals)
  Eigen::MatrixXd retargeted;            ///< frames x ncoord: the pose table as read back
  FilteredMotion motion;                 ///< smoothed; link coordinates and speeds balanced
  std::vector<SimTK::Vector> Q, U;       ///< per frame, the Simbody state's q and u
  std::vector<Eigen::VectorXd> udot;     ///< per frame (rad/s^2, m/s^2)
  std::vector<Eigen::VectorXd> tau_G;    ///< per frame, inverse dynamics (N m, N), as tau.sto
  std::vector<Eigen::VectorXd> tau;      ///< per frame, tau_G with the free-joint rows zeroed
  std::vector<SparseMatrixRM> J;         ///< per frame, N_l x N_G (compressed)
  std::vector<DistributionFrame> frame;  ///< per frame: time (s), index, theta, theta_dot
  std::vector<VirtualLinkReport> vl_pose, vl_speed;
  int nl() const { return static_cast<int>(problem.kind.size()); }
  int ng() const { return system->ndof(); }
  int frames() const { return static_cast<int>(J.size()); }
};

/// The pose table `somato motion retarget` writes, as `somato distribute` reads it back
/// (frames x ncoord; virtual links at their defaults).
inline Eigen::MatrixXd retargetedPoseTable(const SomatoSystem& system, const std::string& bvh_path,
                                           const std::string& map_path, double start_s,
                                           double end_s, Eigen::VectorXd& time_s) {
  const BvhFile bvh = readBvh(bvh_path);
  const RetargetMap map = readRetargetMap(map_path);
  const Retargeter retargeter(map, bvh, system.model(), system.topology());
  RetargetOptions opt;
  opt.start_s = start_s;
  opt.end_s = end_s;
  const RetargetResult res = retargeter.run(opt);
  Eigen::MatrixXd data(res.q.rows(), res.labels.size());
  for (size_t c = 0; c < res.labels.size(); ++c) data.col(c) = res.q.col(res.label_coordinate[c]);
  const Table table =
      parseSto(formatSto(makeTable("retargeted", res.labels, res.time_s, data), 17), bvh_path);
  time_s = table.time_s;
  return poseCoordinatesFromTable(table, system.model(), system.topology(), bvh_path);
}

/// The frames of `somato distribute --model model_path` on the retargeted motion (no
/// external loads, --cutoff cutoff_Hz). Frames whose inverse dynamics throws are not expected
/// (the exception propagates); non-converged virtual links are recorded in vl_pose.
inline RetargetedFrames makeRetargetedFrames(const std::string& model_path,
                                             const std::string& bvh_path,
                                             const std::string& map_path, double start_s,
                                             double end_s, double cutoff_Hz = 6.0) {
  RetargetedFrames m;
  m.system = std::make_unique<SomatoSystem>(loadModel(model_path));
  const SomatoSystem& system = *m.system;
  const Topology& topo = system.topology();
  m.problem = makeDistributionProblem(system.model(), 1000);
  m.problem.a_tau = Eigen::VectorXd::Ones(topo.ndof);
  for (const Link& L : topo.links)
    if (!L.is_virtual && L.type == JointType::Free)
      for (int i = 0; i < 6; ++i) m.free_dofs.push_back(L.dof_offset + i);
  for (int d : m.free_dofs) m.problem.a_tau[d] = 0;

  Eigen::VectorXd time_s;
  m.retargeted = retargetedPoseTable(system, bvh_path, map_path, start_s, end_s, time_s);
  MotionFilterOptions filter;
  filter.cutoff_Hz = cutoff_Hz;
  m.motion = filterMotion(topo, time_s, m.retargeted, filter);

  InverseDynamics id(system);
  VirtualLinkBalance vl(system);
  VirtualLinkWorkspace vl_ws(vl);
  StateWireKinematics kin(system);
  const int n = static_cast<int>(m.motion.time_s.size());
  SimTK::State state = system.makeDefaultState();
  Eigen::VectorXd q_links = system.getCoordinates(state), q(topo.ncoord), u(topo.ndof), tau;
  for (int f = 0; f < n; ++f) {
    q = m.motion.coordinates.row(f).transpose();
    for (const Link& L : topo.links)
      if (L.is_virtual)
        q.segment(L.coord_offset, L.coord_count) = q_links.segment(L.coord_offset, L.coord_count);
    system.setCoordinates(state, q);
    m.vl_pose.push_back(vl.solvePoses(state, vl_ws));
    u = m.motion.speeds.row(f).transpose();
    system.setSpeeds(state, u);
    m.vl_speed.push_back(vl.solveSpeeds(state, vl_ws));
    q_links = system.getCoordinates(state);
    m.motion.coordinates.row(f) = q_links.transpose();
    m.motion.speeds.row(f) = system.getSpeeds(state).transpose();
    m.udot.push_back(m.motion.accelerations.row(f).transpose());
    id.compute(state, m.udot.back(), {}, tau);
    m.tau_G.push_back(tau);
    m.Q.push_back(state.getQ());
    m.U.push_back(state.getU());
    // Analysis::analyzeFrame, step 5
    kin.compute(state, false);
    SparseMatrixRM J = kin.data().J;
    J.makeCompressed();
    m.J.push_back(std::move(J));
    for (int d : m.free_dofs) tau[d] = 0;
    m.tau.push_back(tau);
    DistributionFrame frame;
    // The motion's time (s). (`somato distribute` passes state.getTime(), which its pipeline
    // never sets: 0 for every frame; only a nominal-tension callback would see it.)
    frame.time_s = m.motion.time_s[f];
    frame.index = f;
    frame.theta = system.getCoordinates(state);
    frame.theta_dot = system.getSpeeds(state);
    m.frame.push_back(std::move(frame));
  }
  return m;
}

/// The CMU 10_01 kick (../shared/data/mocap_kick/cmu_bvh/cmu_10_01.bvh), or "" when the
/// shared data are absent.
inline std::string kickBvhPath() {
  const std::string data = sharedDataDir();
  return data.empty() ? "" : data + "/mocap_kick/cmu_bvh/cmu_10_01.bvh";
}
/// In a test: skips (or, with CI=true, fails) when the shared data or the kick's BVH are absent.
#define SOMATO_REQUIRE_KICK()                                      \
  SOMATO_REQUIRE_SHARED_DATA(data_);                               \
  if (!std::filesystem::exists(test::kickBvhPath())) {             \
    const char* ci_ = std::getenv("CI");                           \
    if (ci_ && std::string(ci_) == "true")                         \
      FAIL() << test::kickBvhPath() << " is missing (CI=true)";    \
    GTEST_SKIP() << test::kickBvhPath() << " not found: skipping"; \
  }
/// The kick window of docs/force-distribution.md (BVH time, s): 109 frames at 120 Hz.
constexpr double kKickStart_s = 4.5, kKickEnd_s = 5.4;

/// The kick on human53 (models/human53.xml, models/retarget/cmu.map.tsv) over [start, end].
inline RetargetedFrames makeKickFrames(double start_s = kKickStart_s, double end_s = kKickEnd_s) {
  return makeRetargetedFrames(modelPath("human53.xml"), kickBvhPath(),
                              sourceDir() + "/models/retarget/cmu.map.tsv", start_s, end_s);
}

}  // namespace somato::test
