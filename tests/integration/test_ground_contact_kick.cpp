// Ground contact (plugin/contact/ground_contact.h) on real motion: the CMU 10_01 kick retargeted
// onto human53 (tests/integration/kick_motion.h; 109 frames, BVH in ../shared/data). Per frame,
// the root's six rows of tau_G (what inverse dynamics leaves as the pelvis residual without
// force plates) are distributed over the contact unknowns alone (weighted squares, active
// set), and the root residual that remains is compared with the one before.
#include "kick_motion.h"

#include <somato/plugin/contact/ground_contact.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace somato {
namespace ground_contact_kick_test {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

/// Per-frame figures of one pass over the kick.
struct KickPass {
  std::vector<double> before, after, vertical, lowest, in_contact;  // residuals / BW, m
};

KickPass runKick(const test::RetargetedFrames& m, const GroundContactOptions& options) {
  const SomatoSystem& sys = *m.system;
  const GroundContact contact(sys, options);
  const double W = contact.bodyWeight_N();
  const Link& pelvis = sys.topology().links[sys.topology().findLink("pelvis")];
  DistributionProblem problem;
  problem.kind.assign(contact.edgeCount(), PathKind::PullOnly);
  problem.max_force_N = contact.capacity_N();
  problem.a_tau = Eigen::VectorXd::Zero(sys.ndof());
  for (int d = 0; d < 6; ++d) problem.a_tau[pelvis.dof_offset + d] = 1;
  problem.w_residual = 1e6;
  ForceDistributor fd(problem, DistributionFormulation::WeightedSquares,
                      DistributionSolver::ActiveSet);
  SimTK::State state = sys.makeDefaultState();
  GroundContactFrame frame;
  GroundReaction grf;
  KickPass p;
  for (int f = 0; f < m.frames(); ++f) {
    state.updQ() = m.Q[f];
    state.updU() = m.U[f];
    sys.system().realize(state, SimTK::Stage::Position);
    contact.evaluate(state, frame);
    const DistributionResult& r = fd.solve(frame.rows, m.tau_G[f]);
    EXPECT_TRUE(r.status.ok()) << f << ": " << r.status.message;
    contact.resolve(frame, r.tension_N, grf);
    const Eigen::VectorXd tau_contact = -(frame.rows.transpose() * r.tension_N);
    const Eigen::Vector3d F_root = m.tau_G[f].segment<3>(pelvis.dof_offset + 3);
    const Eigen::Vector3d F_left = F_root - tau_contact.segment<3>(pelvis.dof_offset + 3);
    p.before.push_back(F_root.norm() / W);
    p.after.push_back(F_left.norm() / W);
    p.vertical.push_back(grf.total.force_G_N.y() / W);
    p.lowest.push_back(frame.height_m.minCoeff() + options.floor_height_m);
    p.in_contact.push_back(static_cast<double>((frame.point_strength.array() > 0).count()));
  }
  return p;
}

void print(const char* label, const KickPass& p) {
  auto mx = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  auto mn = [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); };
  std::printf("kick (%s), %zu frames: root residual force / BW median %.3f -> %.3f (max %.3f -> "
              "%.3f); predicted vertical GRF / BW median %.3f; lowest contact point n.p median "
              "%.4f m (min %.4f, max %.4f); points in contact median %.0f (min %.0f)\n",
              label, p.before.size(), median(p.before), median(p.after), mx(p.before),
              mx(p.after), median(p.vertical), median(p.lowest), mn(p.lowest), mx(p.lowest),
              median(p.in_contact), mn(p.in_contact));
}

// The retargeted feet hover 1.5-2.6 cm above y = 0 (the BVH's floor is not human53's), so the
// floor is estimated from the motion (estimateFloorHeight) in a first pass.
TEST(GroundContactKick, ContactPredictionTakesOverTheRootForce) {
  SOMATO_REQUIRE_KICK();
  const test::RetargetedFrames m = test::makeKickFrames();
  const KickPass at_zero = runKick(m, GroundContactOptions{});
  print("floor y = 0", at_zero);
  GroundContactOptions estimated;
  estimated.floor_height_m = estimateFloorHeight(at_zero.lowest);
  const KickPass at_floor = runKick(m, estimated);
  std::printf("estimated floor: y = %.4f m\n", estimated.floor_height_m);
  print("estimated floor", at_floor);
  // Without contact the root carries about the body weight; with it, far less.
  EXPECT_GT(median(at_zero.before), 0.5);
  EXPECT_LT(median(at_zero.after), 0.5 * median(at_zero.before));
  EXPECT_LT(median(at_floor.after), median(at_zero.after));
  EXPECT_LT(median(at_floor.after), 0.15);
  EXPECT_GT(estimated.floor_height_m, 0.01);
  EXPECT_LT(estimated.floor_height_m, 0.03);
}

}  // namespace ground_contact_kick_test
}  // namespace somato
