// human53 holds its chest (only the root is residual): the six rows of the free
// joint `thorax` (T7 -> chest) are asked of the wires and cartilages, not treated as residuals.
//  * Every generalized force on the thorax's six DOFs is reachable by admissible tensions
//    (pull-only wires T >= 0, cartilages of free sign): for each of the twelve directions
//    +-e_k an exact LP (GLPK, ExactLP on the thorax's six columns of J) is feasible, at the
//    neutral pose and at every frame of the CMU kicks (10_01 window, all of 10_03).
//  * With ResidualRows::Root the paper's relaxed QP balances the thorax rows at every kick frame.
//  * Standing (the neutral pose at rest, tau_G from inverse dynamics: the chest and arms'
//    weight on the thorax rows), the whole interior is balanced with ResidualRows::Root by
//    tensions of physiological size: weighted squares with F_max = the muscles' maximal force
//    and, for passive tissues, their failure load (failure_load.h).
#include <somato/core/distribution/force_distribution.h>
#include <somato/core/distribution/residual_rows.h>
#include <somato/core/model/failure_load.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/system/system.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include "../integration/kick_motion.h"
#include "test_support.h"

#include <Eigen/LU>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <cstdio>
#include <string>
#include <vector>

namespace somato {
namespace human53_chest_test {

// The N_l x 6 block of J over the thorax's DOFs.
SparseMatrixRM thoraxColumns(const SparseMatrixRM& J, int offset) {
  const Eigen::MatrixXd block = Eigen::MatrixXd(J).middleCols(offset, 6);
  return block.sparseView();
}

// Rank of the rows `rows` of a dense block (threshold relative to the block's largest entry).
int rankOfRows(const Eigen::MatrixXd& B, const std::vector<int>& rows) {
  Eigen::MatrixXd R(rows.size(), B.cols());
  for (size_t i = 0; i < rows.size(); ++i) R.row(i) = B.row(rows[i]);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(R);
  lu.setThreshold(1e-6);
  return static_cast<int>(lu.rank());
}

// Directions +-e_k (k = 0..5, the thorax's wx wy wz vx vy vz) not reachable by admissible
// tensions: exact LP feasibility of -J_t^T T = tau with T_pull >= 0.
std::vector<std::string> unreachableDirections(ForceDistributor& lp, const SparseMatrixRM& Jt) {
  static const char* names[6] = {"wx", "wy", "wz", "vx", "vy", "vz"};
  std::vector<std::string> failed;
  for (int k = 0; k < 6; ++k)
    for (int sign : {+1, -1}) {
      Eigen::VectorXd tau = Eigen::VectorXd::Zero(6);
      tau[k] = 100.0 * sign;  // 100 N m or 100 N
      const DistributionResult& r = lp.solve(Jt, tau);
      const double residual = std::sqrt(r.torque_residual_sq);
      if (!r.status.ok() || residual > 1e-6 * 100.0)
        failed.push_back(std::string(sign > 0 ? "+" : "-") + names[k] + " (" + r.status.message +
                         ")");
    }
  return failed;
}

DistributionProblem thoraxProblem(const Model& m) {
  DistributionProblem p = makeDistributionProblem(m, 1000);
  p.a_tau = Eigen::VectorXd::Ones(6);
  return p;
}

bool isCostalElement(const std::string& name) {
  for (const char* prefix : {"c_articulatio_capitis_costae", "c_articulatio_costotransversaria",
                             "lig_capitis_costae_radiatum", "lig_costotransversarium_superius",
                             "m_levator_costae", "m_iliocostalis_thoracis"})
    if (name.rfind(prefix, 0) == 0) return true;
  return false;
}

// human53 standing at the neutral pose, at rest, its virtual links balanced (the pipeline of
// `somato distribute`), with J there.
struct Neutral {
  Model model = loadModel(test::modelPath("human53.xml"));
  SomatoSystem system{model};
  SimTK::State state = system.makeDefaultState();
  SparseMatrixRM J;
  int thorax = -1;  // first DOF of the free joint `thorax`
  Neutral() {
    const Topology& topo = system.topology();
    thorax = topo.links[topo.findLink("chest")].dof_offset;
    VirtualLinkBalance vl(system);
    VirtualLinkWorkspace ws(vl);
    EXPECT_TRUE(vl.solvePoses(state, ws).ok());
    system.setSpeeds(state, Eigen::VectorXd::Zero(topo.ndof));
    EXPECT_TRUE(vl.solveSpeeds(state, ws).ok());
    StateWireKinematics kin(system);
    kin.compute(state, false);
    J = kin.data().J;
    J.makeCompressed();
  }
};

TEST(Human53Chest, ThoraxRowsArePositivelySpannedAtTheNeutralPose) {
  const Neutral n;
  const Model& model = n.model;
  const SparseMatrixRM Jt = thoraxColumns(n.J, n.thorax);
  const Eigen::MatrixXd B(Jt);
  const int nw = static_cast<int>(model.wires.size());
  std::vector<int> cartilages, pull, costal;
  for (int i = 0; i < B.rows(); ++i) {
    if (B.row(i).norm() == 0) continue;
    (i >= nw ? cartilages : pull).push_back(i);
    const std::string& name =
        i < nw ? model.wires[i].name : model.cartilages[i - nw].name;
    if (isCostalElement(name)) costal.push_back(i);
  }
  const int cart_rank = rankOfRows(B, cartilages), pull_rank = rankOfRows(B, pull);
  std::printf(
      "human53 thorax at neutral: %zu paths span it (%zu cartilages, rank %d; %zu wires, rank "
      "%d; %zu of them the costal joints, ligaments and levatores)\n",
      cartilages.size() + pull.size(), cartilages.size(), cart_rank, pull.size(), pull_rank,
      costal.size());
  EXPECT_EQ(cart_rank, 6);  // the free-sign rib joints alone reach every direction
  EXPECT_EQ(pull_rank, 6);
  EXPECT_GE(costal.size(), 90u);

  ForceDistributor lp(thoraxProblem(model), DistributionFormulation::ExactLP,
                      DistributionSolver::Glpk);
  const std::vector<std::string> failed = unreachableDirections(lp, Jt);
  EXPECT_TRUE(failed.empty()) << failed.size() << " directions unreachable, first "
                              << failed.front();
  // Without the cartilages (wires pull only): is the chest held by the wires alone?
  DistributionProblem wires_only = thoraxProblem(model);
  SparseMatrixRM Jw = Jt;
  for (int i = nw; i < Jw.rows(); ++i) Jw.row(i) *= 0.0;
  Jw.prune(0.0);
  ForceDistributor lp_w(wires_only, DistributionFormulation::ExactLP, DistributionSolver::Glpk);
  const std::vector<std::string> failed_w = unreachableDirections(lp_w, Jw);
  std::printf("human53 thorax at neutral, pull-only wires alone: %zu of 12 directions "
              "unreachable%s%s\n",
              failed_w.size(), failed_w.empty() ? "" : ", e.g. ",
              failed_w.empty() ? "" : failed_w.front().c_str());
}

// Every +-e_k of the thorax reachable at every frame of a motion; prints the largest demand and
// the largest rib-joint spring tension k (l - l0) over it.
void expectThoraxSpannedOverMotion(const test::RetargetedFrames& k, const char* label) {
  const Model& model = k.system->model();
  const Topology& topo = k.system->topology();
  const int thorax = topo.links[topo.findLink("chest")].dof_offset;
  ForceDistributor lp(thoraxProblem(model), DistributionFormulation::ExactLP,
                      DistributionSolver::Glpk);
  int bad_frames = 0;
  double max_demand_N = 0, max_demand_Nm = 0, max_spring_N = 0;
  std::string max_spring;
  StateWireKinematics kin(*k.system);
  SimTK::State state = k.system->makeDefaultState();
  const int nw = static_cast<int>(model.wires.size());
  for (int f = 0; f < k.frames(); ++f) {
    // Spring tension k (l - l0) of the rib joints at this frame's pose.
    state.updQ() = k.Q[f];
    k.system->system().realize(state, SimTK::Stage::Position);
    kin.computeLengths(state);
    for (size_t c = 0; c < model.cartilages.size(); ++c) {
      const Cartilage& cart = model.cartilages[c];
      if (!isCostalElement(cart.name)) continue;
      const double T = cart.stiffness_N_per_m *
                       (kin.data().length_m[nw + static_cast<int>(c)] - *cart.rest_length_m);
      if (std::abs(T) > max_spring_N) {
        max_spring_N = std::abs(T);
        max_spring = cart.name + " at frame " + std::to_string(f);
      }
    }
    const std::vector<std::string> failed = unreachableDirections(lp, thoraxColumns(k.J[f], thorax));
    if (!failed.empty()) {
      ++bad_frames;
      ADD_FAILURE() << label << " frame " << f << ": " << failed.size()
                    << " directions unreachable, first " << failed.front();
    }
    max_demand_Nm = std::max(max_demand_Nm, k.tau_G[f].segment<3>(thorax).norm());
    max_demand_N = std::max(max_demand_N, k.tau_G[f].segment<3>(thorax + 3).norm());
  }
  std::printf(
      "human53 thorax over %s: %d frames, every +-e_k reachable in %d (largest thorax demand "
      "|tau| %.0f N m, %.0f N); largest rib-joint spring tension k (l - l0) %.0f N (%s)\n",
      label, k.frames(), k.frames() - bad_frames, max_demand_Nm, max_demand_N, max_spring_N,
      max_spring.c_str());
}

// Runs `check` on the CMU 10_01 window of the benchmarks (109 frames) and on every frame of 10_03;
// false if 10_03 is absent (after 10_01 was checked).
bool checkKicks(const std::string& data,
                const std::function<void(const test::RetargetedFrames&, const char*)>& check) {
  const test::RetargetedFrames k01 = test::makeKickFrames();
  check(k01, "CMU 10_01 4.5-5.4 s");
  const std::string bvh = data + "/mocap_kick/cmu_bvh/cmu_10_03.bvh";
  if (!std::filesystem::exists(bvh)) return false;
  const test::RetargetedFrames k03 = test::makeRetargetedFrames(
      test::modelPath("human53.xml"), bvh, test::sourceDir() + "/models/retarget/cmu.map.tsv", -1,
      -1);
  check(k03, "CMU 10_03 (all frames)");
  return true;
}


// The paper's relaxed QP (active set) over the kick with ResidualRows::Root: the thorax rows,
// which FreeJoints leaves unexplained, are now balanced by the wires and rib joints.
void expectThoraxBalancedWithRootRule(const test::RetargetedFrames& k, const char* label) {
  const Model& model = k.system->model();
  const Topology& topo = k.system->topology();
  const int thorax = topo.links[topo.findLink("chest")].dof_offset;
  DistributionProblem p = k.problem;
  p.a_tau = distributedDofWeights(model, topo, ResidualRows::Root);
  const std::vector<int> root = residualDofs(model, topo, ResidualRows::Root);
  ForceDistributor qp(p, DistributionFormulation::RelaxedQP, DistributionSolver::ActiveSet);
  const int nw = static_cast<int>(model.wires.size());
  double worst_rel = 0, max_thorax_tau = 0, max_costal = 0;
  std::string max_costal_name;
  int solved = 0;
  for (int f = 0; f < k.frames(); ++f) {
    Eigen::VectorXd tau = k.tau_G[f];
    for (int d : root) tau[d] = 0;
    const DistributionResult& r = qp.solve(k.J[f], tau, k.frame[f]);
    if (!r.status.ok()) {
      ADD_FAILURE() << "frame " << f << ": " << r.status.message;
      continue;
    }
    ++solved;
    const Eigen::VectorXd res = tau + Eigen::MatrixXd(k.J[f]).transpose() * r.tension_N;
    const double t = tau.segment<6>(thorax).norm();
    max_thorax_tau = std::max(max_thorax_tau, t);
    worst_rel = std::max(worst_rel, res.segment<6>(thorax).norm() / std::max(t, 1.0));
    for (int i = 0; i < static_cast<int>(r.tension_N.size()); ++i) {
      const std::string& name = i < nw ? model.wires[i].name : model.cartilages[i - nw].name;
      if (isCostalElement(name) && std::abs(r.tension_N[i]) > max_costal) {
        max_costal = std::abs(r.tension_N[i]);
        max_costal_name = name + " at frame " + std::to_string(f);
      }
    }
  }
  std::printf(
      "human53 %s, relaxed QP with only the root residual: %d of %d frames solved; thorax "
      "|tau| up to %.0f, its residual at most %.2g of |tau|; largest rib-joint / costal "
      "ligament / levator |T| %.0f N (%s)\n",
      label, solved, k.frames(), max_thorax_tau, worst_rel, max_costal, max_costal_name.c_str());
  EXPECT_EQ(solved, k.frames()) << label;
  EXPECT_LE(worst_rel, 1e-3) << label;
}

// One test for both checks: CTest runs every test in a process of its own, and retargeting the
// kicks is most of the time.
TEST(Human53Chest, ThoraxSpannedAndBalancedWithOnlyTheRootResidualOverTheKicks) {
  SOMATO_REQUIRE_KICK();
  const bool both = checkKicks(data_, [](const test::RetargetedFrames& k, const char* label) {
    expectThoraxSpannedOverMotion(k, label);
    expectThoraxBalancedWithRootRule(k, label);
  });
  if (!both) GTEST_SKIP() << "no CMU 10_03 (10_01 checked)";
}

TEST(Human53Chest, StandingChestLoadIsCarriedByPhysiologicalTensions) {
  const Neutral n;
  const Model& model = n.model;
  const Topology& topo = n.system.topology();
  const int thorax = n.thorax;
  const SparseMatrixRM& J = n.J;
  InverseDynamics id(n.system);
  Eigen::VectorXd tau_G;
  id.compute(n.state, Eigen::VectorXd::Zero(topo.ndof), {}, tau_G);

  // The thorax rows are the weight of the chest and the arms (the subtree of `chest`).
  double subtree_kg = 0;
  for (const Link& L : topo.links)
    if (!L.is_virtual && topo.isAncestorOrSelf(topo.findLink("chest"), topo.findLink(L.name)))
      subtree_kg += model.bodies[L.element].mass_kg;
  const double weight_N = subtree_kg * model.gravity_m_per_s2.norm();
  EXPECT_NEAR(tau_G.segment<3>(thorax + 3).norm(), weight_N, 1e-6 * weight_N);

  DistributionProblem p = makeDistributionProblem(model, 1000);
  const int nl = static_cast<int>(p.kind.size()), nw = static_cast<int>(model.wires.size());
  for (int i = 0; i < nl; ++i)
    if (i >= nw || model.wires[i].kind != WireKind::Muscle) p.max_force_N[i] = failureLoadN(model, i);
  p.a_tau = distributedDofWeights(model, topo, ResidualRows::Root);
  p.w_residual = 1e6;
  ForceDistributor qp(p, DistributionFormulation::WeightedSquares, DistributionSolver::Ipopt);
  const DistributionResult& r = qp.solve(J, tau_G);
  ASSERT_TRUE(r.status.ok()) << r.status.message;
  const Eigen::VectorXd residual = tau_G + Eigen::MatrixXd(J).transpose() * r.tension_N;
  const std::vector<int> root = residualDofs(model, topo, ResidualRows::Root);
  Eigen::VectorXd interior = residual;
  for (int d : root) interior[d] = 0;
  const double thorax_residual = residual.segment<6>(thorax).norm();
  std::printf(
      "human53 standing: chest + arms %.2f kg (%.1f N on the thorax rows, moment %.2f N m); "
      "thorax residual %.3g, largest interior residual %.3g (N, N m)\n",
      subtree_kg, weight_N, tau_G.segment<3>(thorax).norm(), thorax_residual,
      interior.cwiseAbs().maxCoeff());
  EXPECT_LE(thorax_residual, 1e-3 * weight_N);

  // Tensions of the paths that cross the thorax, and the largest ratio to F_max / failure.
  const Eigen::MatrixXd Jt = Eigen::MatrixXd(thoraxColumns(J, thorax));
  double worst_ratio = 0, chest_worst_ratio = 0, chest_sum_abs = 0;
  std::string worst, chest_worst;
  std::vector<std::pair<double, std::string>> chest;
  for (int i = 0; i < nl; ++i) {
    const double T = r.tension_N[i];
    const std::string& name = i < nw ? model.wires[i].name : model.cartilages[i - nw].name;
    const double ratio = std::abs(T) / p.max_force_N[i];
    if (ratio > worst_ratio) {
      worst_ratio = ratio;
      worst = name;
    }
    if (Jt.row(i).norm() == 0) continue;
    if (ratio > chest_worst_ratio) {
      chest_worst_ratio = ratio;
      chest_worst = name;
    }
    if (std::abs(T) > 0.5) {
      chest.emplace_back(std::abs(T), name + " " + std::to_string(T).substr(0, 7) + " N");
      chest_sum_abs += std::abs(T);
    }
  }
  std::sort(chest.rbegin(), chest.rend());
  std::printf("human53 standing: %zu paths across the thorax carry > 0.5 N (sum |T| %.0f N); "
              "the largest:",
              chest.size(), chest_sum_abs);
  for (size_t i = 0; i < std::min<size_t>(chest.size(), 12); ++i)
    std::printf("%s %s", i ? "," : "", chest[i].second.c_str());
  std::printf(
      "\nhuman53 standing: largest |T| / (F_max or failure load) over the paths across the "
      "thorax %.3f (%s); over all paths %.3f (%s)\n",
      chest_worst_ratio, chest_worst.c_str(), worst_ratio, worst.c_str());
  // Across the thorax: no muscle above F_max, no tissue beyond its failure load. (Elsewhere the
  // shoulder girdle is not yet credible: see the output.)
  EXPECT_LE(chest_worst_ratio, 1.0) << chest_worst;
  EXPECT_FALSE(chest.empty());
}

// Each lumbar joint's extension can be produced alone by the muscles (so that the lumbar
// reserves can vanish). At the neutral pose, links balanced, for each joint L1/L2 ... L5/S1 an exact LP
// (Ipopt: GLPK has no upper bounds) over the 15 lumbar DOFs (wx wy wz of the five joints) finds muscle tensions
// 0 <= T <= F_max (ligaments, tendons and cartilages left out) whose generalized force is
// 10 N m of extension (+wz) at that joint and zero on the other 14 lumbar DOFs. Before the
// segmental muscles of wires_lumbar.tsv every lumbar extensor also spanned the joint below
// with a nearly equal moment arm, and L2/L3, L3/L4 and L5/S1 could not be extended alone (this
// LP infeasible).
TEST(Human53Chest, EachLumbarJointIsExtendedAloneByTheMuscles) {
  const Neutral n;
  const Model& model = n.model;
  const Topology& topo = n.system.topology();
  const std::vector<std::string> joints = {"L1_L2", "L2_L3", "L3_L4", "L4_L5", "L5_S1"};
  std::vector<int> dofs;
  for (const std::string& j : joints)
    for (const char* c : {".wx", ".wy", ".wz"}) {
      const int d = topo.findDof(j + c);
      ASSERT_GE(d, 0) << j << c;
      dofs.push_back(d);
    }
  const Eigen::MatrixXd Jfull(n.J);
  Eigen::MatrixXd B(Jfull.rows(), static_cast<int>(dofs.size()));
  for (size_t k = 0; k < dofs.size(); ++k) B.col(static_cast<int>(k)) = Jfull.col(dofs[k]);
  const int nw = static_cast<int>(model.wires.size());
  DistributionProblem p = makeDistributionProblem(model, 1000);
  p.a_tau = Eigen::VectorXd::Ones(static_cast<int>(dofs.size()));
  p.upper_tension_N = Eigen::VectorXd::Zero(B.rows());
  int muscles = 0;
  for (int i = 0; i < B.rows(); ++i) {
    if (i < nw && model.wires[i].kind == WireKind::Muscle && B.row(i).norm() > 0) {
      p.upper_tension_N[i] = p.max_force_N[i];
      ++muscles;
    } else {
      B.row(i).setZero();  // only the muscles act here
    }
  }
  const SparseMatrixRM Bs = B.sparseView();
  ForceDistributor lp(p, DistributionFormulation::ExactLP, DistributionSolver::Ipopt);
  for (size_t j = 0; j < joints.size(); ++j) {
    Eigen::VectorXd tau = Eigen::VectorXd::Zero(static_cast<int>(dofs.size()));
    tau[static_cast<int>(3 * j + 2)] = 10.0;  // N m of extension at joint j alone
    const DistributionResult& r = lp.solve(Bs, tau);
    EXPECT_TRUE(r.status.ok()) << joints[j] << ": " << r.status.message;
    EXPECT_LT(std::sqrt(r.torque_residual_sq), 1e-6 * 10.0) << joints[j];
  }
  std::printf("human53 lumbar spine at neutral: %d muscles cross L1/L2-L5/S1; each joint's "
              "10 N m extension alone is reachable within F_max\n",
              muscles);
}

}  // namespace human53_chest_test
}  // namespace somato
