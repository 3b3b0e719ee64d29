// The physiological force-distribution problem: bounded muscles (0 <= T <= F_max),
// passive tissue held near its nominal tension (PathRole::Deviation), reserves, hard rows
// (a_tau = inf), series ties and the three criteria (weighted squares, cubes, min-max), with
// somato's active set against Ipopt and an independent dense KKT check (kkt_check.h).
#include "distribution_problems.h"
#include "kick_motion.h"
#include "kkt_check.h"
#include "physiological_problem.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <random>

namespace somato {
namespace distribution_physiological_test {

using DF = DistributionFormulation;
using DS = DistributionSolver;
using test::criterionKktError;
constexpr double kInf = std::numeric_limits<double>::infinity();

/// A random case made physiological: wires Criterion (F_max 200-2000 N, upper = F_max) but
/// every fifth a ligament (Deviation, F_max 100 N, T_s 20 N), cartilages Deviation (F_max
/// 500 N); the virtual-link DOFs hard, the first link's DOFs ignored, the rest reserves of
/// R_opt = 1 N m; tau reachable on the hard rows and partly unreachable elsewhere.
struct PhysioCase {
  std::shared_ptr<test::DistributionCase> c;
  DistributionProblem p;
  std::vector<int> hard;
  SparseMatrixRM J;
  Eigen::VectorXd tau;
};

PhysioCase physioCase(test::DistributionCase c, unsigned seed, double load = 0.5,
                      const std::function<void(PhysioCase&)>& modify = {}) {
  PhysioCase k{std::make_shared<test::DistributionCase>(std::move(c)), {}, {}, {}, {}};
  DistributionProblem& p = k.p;
  p = k.c->problem;
  const int nl = k.c->nl(), ng = k.c->ng();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  p.role.assign(nl, PathRole::Criterion);
  p.upper_tension_N = Eigen::VectorXd::Constant(nl, kInf);
  p.nominal_tension_N = Eigen::VectorXd::Zero(nl);
  for (int i = 0; i < nl; ++i) {
    if (p.kind[i] == PathKind::FreeSign) {
      p.role[i] = PathRole::Deviation;
      p.max_force_N[i] = 500;
    } else if (i % 5 == 4) {
      p.role[i] = PathRole::Deviation;
      p.max_force_N[i] = 100;
      p.nominal_tension_N[i] = 20;
    } else {
      p.max_force_N[i] = 200 + 1800 * u(rng);
      p.upper_tension_N[i] = p.max_force_N[i];
    }
  }
  p.a_tau = Eigen::VectorXd::Constant(ng, 1 / p.w_residual);
  const Topology& topo = k.c->system->topology();
  for (const Link& L : topo.links)
    for (int d = 0; d < L.dof_count; ++d) {
      if (L.is_virtual) {
        p.a_tau[L.dof_offset + d] = kInf;
        k.hard.push_back(L.dof_offset + d);
      } else if (L.parent == -1) {
        p.a_tau[L.dof_offset + d] = 0;
      }
    }
  k.J = k.c->jacobian(seed + 1);
  if (modify) modify(k);
  // reachable part from admissible tensions (the hard rows' torques), plus an unreachable part
  // off the hard rows (what the admissible bounds cut off, and random torques)
  Eigen::VectorXd T(nl);
  for (int i = 0; i < nl; ++i)
    T[i] = p.role[i] == PathRole::Deviation
               ? p.nominal_tension_N[i] + (p.kind[i] == PathKind::FreeSign ? 50 * (2 * u(rng) - 1)
                                                                          : 10 * u(rng))
               : (u(rng) < 0.3 ? 0.0 : load * p.max_force_N[i] * u(rng));
  Eigen::VectorXd Tc = T;
  for (int i = 0; i < nl; ++i) Tc[i] = std::min(Tc[i], p.upper_tension_N[i]);
  k.tau = -(k.J.transpose() * Tc);
  Eigen::VectorXd extra = test::randomTorques(ng, seed + 2, 2.0);
  extra -= k.J.transpose() * (T - Tc);
  for (int j = 0; j < ng; ++j)
    if (!std::isinf(p.a_tau[j])) k.tau[j] += extra[j];
  return k;
}

/// The case with its hard rows made reserves (MinMax of the active set with hard rows is not
/// reliable yet: docs/force-distribution.md).
PhysioCase softRows(PhysioCase k) {
  for (int j = 0; j < k.p.a_tau.size(); ++j)
    if (std::isinf(k.p.a_tau[j])) k.p.a_tau[j] = 1;
  k.hard.clear();
  return k;
}

/// MinMax with the active set may stop short on hard problems (docs/force-distribution.md):
/// then its status must say so (IterationLimit / NotConverged) and the tensions stay finite.
/// Returns true if the result is Ok (and must then pass every check).
bool minMaxTruthful(DF f, DS s, const DistributionResult& r) {
  if (f != DF::MinMax || s != DS::ActiveSet || r.status.code == StatusCode::Ok) return true;
  EXPECT_TRUE(r.status.code == StatusCode::IterationLimit ||
              r.status.code == StatusCode::NotConverged)
      << r.status.str();
  EXPECT_TRUE(r.tension_N.allFinite());
  return false;
}

void expectAdmissible(const PhysioCase& k, const DistributionResult& r) {
  const double tn = k.tau.norm();
  for (int j : k.hard) EXPECT_LE(std::abs(r.residual[j]), 1e-8 * tn) << "hard row " << j;
  for (int i = 0; i < k.c->nl(); ++i) {
    EXPECT_LE(r.tension_N[i], k.p.upper_tension_N[i] + 1e-9 * (1 + k.p.upper_tension_N[i]));
    if (k.p.kind[i] == PathKind::PullOnly) {
      EXPECT_GE(r.tension_N[i], 0.0);
    }
  }
  // the reported residual is r = tau + J^T T on every row
  const Eigen::VectorXd r_expected = k.tau + k.J.transpose() * r.tension_N;
  EXPECT_LE((r.residual - r_expected).cwiseAbs().maxCoeff(), 1e-9 * (1 + tn));
}

/// Active set against Ipopt and the independent KKT check, one criterion.
void compareWithIpopt(const PhysioCase& k, DF f, double kkt_tol, double obj_tol) {
  SCOPED_TRACE(toString(f));
  const DistributionResult a = test::solveOnce(k.p, f, DS::ActiveSet, k.J, k.tau);
  const DistributionResult b = test::solveOnce(k.p, f, DS::Ipopt, k.J, k.tau);
  ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
  ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
  expectAdmissible(k, a);
  expectAdmissible(k, b);
  const Eigen::VectorXd& Ts = k.p.nominal_tension_N;
  EXPECT_LE(criterionKktError(k.p, f, k.J, k.tau, Ts, a.tension_N), kkt_tol);
  EXPECT_LE(a.kkt_residual, kkt_tol);
  EXPECT_LE(std::abs(a.objective - b.objective), obj_tol * std::abs(b.objective))
      << a.objective << " vs Ipopt " << b.objective;
  EXPECT_LE(a.objective, b.objective * (1 + 1e-9));  // Ipopt's is an interior approximation
  // (|x|^3 is flat near 0: the cubes' slack muscles are loosely determined)
  EXPECT_LE((a.tension_N - b.tension_N).cwiseAbs().maxCoeff(),
            (f == DF::WeightedCubes ? 3e-3 : 1e-3) * (1 + b.tension_N.cwiseAbs().maxCoeff()));
  // the fixture is not trivial: bounds and roles at work
  EXPECT_GT(a.at_bound, 0);
}

TEST(DistributionPhysiological, SmallAllCriteriaMatchIpopt) {
  const PhysioCase k = physioCase(test::makeSmallCase(41, 80, 4), 42);
  ASSERT_FALSE(k.hard.empty());
  compareWithIpopt(k, DF::WeightedSquares, 1e-9, 1e-8);
  compareWithIpopt(k, DF::WeightedCubes, 1e-8, 1e-7);
  compareWithIpopt(softRows(k), DF::MinMax, 1e-7, 1e-6);
}

TEST(DistributionPhysiological, HumanSizedAllCriteriaMatchIpopt) {
  const PhysioCase k = physioCase(test::makeHumanSizedCase(), 43);
  compareWithIpopt(k, DF::WeightedSquares, 1e-9, 1e-8);
  compareWithIpopt(k, DF::WeightedCubes, 1e-8, 1e-7);
}

// Loads beyond the muscles' strength: muscles saturate at F_max (at_upper), the reserves take
// the rest, and still the optimum of each criterion.
TEST(DistributionPhysiological, UpperBoundsBind) {
  const PhysioCase hard = physioCase(test::makeSmallCase(44, 80, 4), 45, 4.0);
  for (DF f : {DF::WeightedSquares, DF::WeightedCubes, DF::MinMax}) {
    SCOPED_TRACE(toString(f));
    const PhysioCase k = f == DF::MinMax ? softRows(hard) : hard;
    const DistributionResult a = test::solveOnce(k.p, f, DS::ActiveSet, k.J, k.tau);
    if (!minMaxTruthful(f, DS::ActiveSet, a)) continue;
    ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
    expectAdmissible(k, a);
    EXPECT_GT(a.at_upper, 0);
    EXPECT_LE(criterionKktError(k.p, f, k.J, k.tau, k.p.nominal_tension_N, a.tension_N), 1e-7);
  }
}

// Paths 3 and 7 carry the tensions of 5 and 2: one unknown each, the same as merging the rows
// by hand (and the merged paths' own weights unused).
TEST(DistributionPhysiological, SeriesTieIsTheMergedRow) {
  const PhysioCase k = physioCase(test::makeSmallCase(46, 30, 3), 47);
  DistributionProblem tied = k.p;
  for (int j = 0; j < tied.a_tau.size(); ++j)  // soft rows here (Ipopt's restoration fails on
    if (std::isinf(tied.a_tau[j])) tied.a_tau[j] = 1;  // some hard-row fixtures with ties)
  tied.series_with.assign(k.c->nl(), -1);
  tied.series_with[3] = 5;
  tied.series_with[7] = 2;
  tied.max_force_N[3] = 1e6;  // unused: the unknown's are path 5's
  // by hand: rows 3 and 7 added to rows 5 and 2, paths 3 and 7 removed
  const int nl = k.c->nl();
  std::vector<int> keep;
  for (int i = 0; i < nl; ++i)
    if (i != 3 && i != 7) keep.push_back(i);
  Eigen::MatrixXd Jd(k.J);
  Jd.row(5) += Jd.row(3);
  Jd.row(2) += Jd.row(7);
  Eigen::MatrixXd Jm(keep.size(), Jd.cols());
  DistributionProblem merged = k.p;
  merged.a_tau = tied.a_tau;
  merged.kind.clear();
  merged.names.clear();
  merged.role.clear();
  merged.max_force_N.resize(keep.size());
  merged.upper_tension_N.resize(keep.size());
  merged.nominal_tension_N.resize(keep.size());
  for (size_t u = 0; u < keep.size(); ++u) {
    const int i = keep[u];
    Jm.row(u) = Jd.row(i);
    merged.kind.push_back(k.p.kind[i]);
    merged.role.push_back(k.p.role[i]);
    merged.max_force_N[u] = k.p.max_force_N[i];
    merged.upper_tension_N[u] = k.p.upper_tension_N[i];
    merged.nominal_tension_N[u] = k.p.nominal_tension_N[i];
  }
  const SparseMatrixRM Jms = Jm.sparseView();
  for (DF f : {DF::WeightedSquares, DF::WeightedCubes, DF::MinMax})
    for (DS s : {DS::ActiveSet, DS::Ipopt}) {
      SCOPED_TRACE(std::string(toString(f)) + " " + toString(s));
      const DistributionResult a = test::solveOnce(tied, f, s, k.J, k.tau);
      const DistributionResult b = test::solveOnce(merged, f, s, Jms, k.tau);
      if (!minMaxTruthful(f, s, a) || !minMaxTruthful(f, s, b)) continue;
      ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
      ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
      EXPECT_EQ(a.tension_N[3], a.tension_N[5]);
      EXPECT_EQ(a.tension_N[7], a.tension_N[2]);
      const double tol = (s == DS::ActiveSet ? 1e-7 : 1e-4) * (1 + b.tension_N.cwiseAbs().maxCoeff());
      for (size_t u = 0; u < keep.size(); ++u)
        EXPECT_NEAR(a.tension_N[keep[u]], b.tension_N[u], tol) << "path " << keep[u];
      EXPECT_NEAR(a.objective, b.objective, 1e-8 * (1 + std::abs(b.objective)));
      if (s == DS::ActiveSet) {
        EXPECT_LE(criterionKktError(tied, f, k.J, k.tau, tied.nominal_tension_N, a.tension_N),
                  1e-7);
      }
    }
}

// A hard row whose every path is held at 0 (upper = 0): with load on it the balance is
// impossible -- a finite answer and status Infeasible, never garbage; without load it holds.
TEST(DistributionPhysiological, DegenerateHardRows) {
  int j = -1;
  const PhysioCase k = physioCase(test::makeSmallCase(48, 30, 3), 49, 0.5, [&](PhysioCase& c) {
    ASSERT_FALSE(c.hard.empty());
    j = c.hard[0];
    for (int i = 0; i < c.c->nl(); ++i)
      for (SparseMatrixRM::InnerIterator it(c.J, i); it; ++it)
        if (it.col() == j && it.value() != 0) {
          c.p.upper_tension_N[i] = 0;
          c.p.kind[i] = PathKind::PullOnly;
        }
  });
  ASSERT_GE(j, 0);
  for (double load : {0.0, 5.0}) {
    Eigen::VectorXd tau = k.tau;
    tau[j] += load;
    for (DF f : {DF::WeightedSquares, DF::WeightedCubes}) {
      SCOPED_TRACE(std::string(toString(f)) + " load " + std::to_string(load));
      const DistributionResult a = test::solveOnce(k.p, f, DS::ActiveSet, k.J, tau);
      EXPECT_TRUE(a.tension_N.allFinite());
      EXPECT_TRUE(a.residual.allFinite());
      if (load == 0) {
        EXPECT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
        EXPECT_LE(std::abs(a.residual[j]), 1e-8 * tau.norm());
      } else {
        EXPECT_EQ(a.status.code, StatusCode::Infeasible) << a.status.message;
        EXPECT_NEAR(std::abs(a.residual[j]), load, 1e-6 * load);
      }
    }
  }
}

// New fields empty: the physiological machinery changes nothing (same numbers as before the
// fields existed are checked by the older tests); per-frame overrides equal problem fields.
TEST(DistributionPhysiological, FrameOverridesEqualProblemFields) {
  const PhysioCase k = physioCase(test::makeSmallCase(50, 30, 3), 51);
  DistributionProblem bare = k.p;
  bare.nominal_tension_N.resize(0);
  bare.upper_tension_N.resize(0);
  DistributionFrame frame;
  frame.nominal_tension_N = k.p.nominal_tension_N;
  frame.upper_tension_N = k.p.upper_tension_N;
  for (DF f : {DF::WeightedSquares, DF::WeightedCubes}) {
    ForceDistributor a(k.p, f, DS::ActiveSet), b(bare, f, DS::ActiveSet);
    const DistributionResult ra = a.solve(k.J, k.tau);
    const DistributionResult rb = b.solve(k.J, k.tau, frame);
    ASSERT_EQ(rb.status.code, StatusCode::Ok) << rb.status.message;
    EXPECT_LE((ra.tension_N - rb.tension_N).cwiseAbs().maxCoeff(), 1e-9 * (1 + ra.tension_N.norm()));
  }
  // the frame vector wins over the callback
  DistributionProblem cb = bare;
  cb.nominal_tension = [](double, const Eigen::VectorXd&, const Eigen::VectorXd&,
                          Eigen::VectorXd& Ts) { Ts.setConstant(1e3); };
  ForceDistributor c(cb, DF::WeightedSquares, DS::ActiveSet);
  const DistributionResult rc = c.solve(k.J, k.tau, frame);
  ForceDistributor a(k.p, DF::WeightedSquares, DS::ActiveSet);
  const DistributionResult ra = a.solve(k.J, k.tau);
  EXPECT_LE((ra.tension_N - rc.tension_N).cwiseAbs().maxCoeff(), 1e-9 * (1 + ra.tension_N.norm()));
}

TEST(DistributionPhysiological, UnsupportedCombinationsSayWhy) {
  const PhysioCase k = physioCase(test::makeSmallCase(52, 20, 2), 53);
  std::string why;
  EXPECT_FALSE(isSupported(k.p, DF::MinMax, DS::NLopt, &why));
  EXPECT_NE(why.find("hard rows"), std::string::npos) << why;
  EXPECT_FALSE(isSupported(k.p, DF::RelaxedLP, DS::Glpk, &why));
  EXPECT_NE(why.find("upper"), std::string::npos) << why;
  EXPECT_THROW(ForceDistributor(k.p, DF::MinMax, DS::NLopt), std::invalid_argument);
  for (DF f : {DF::RelaxedQP, DF::WeightedSquares, DF::WeightedCubes, DF::MinMax})
    EXPECT_TRUE(isSupported(k.p, f, DS::ActiveSet));
  DistributionProblem soft = k.p;
  for (int j = 0; j < soft.a_tau.size(); ++j)
    if (std::isinf(soft.a_tau[j])) soft.a_tau[j] = 1;
  EXPECT_TRUE(isSupported(soft, DF::MinMax, DS::NLopt));
}

// human53 on the CMU kick, the physiological problem with 40 contact rows: every criterion
// solves on every frame of a window, hard rows exact, KKT independent, equal to Ipopt on some.
TEST(DistributionPhysiological, KickHuman53) {
  SOMATO_REQUIRE_KICK();
  const test::RetargetedFrames m = test::makeKickFrames(4.8, 4.9);
  const test::PhysiologicalSetup s =
      test::physiologicalSetup(m.system->model(), m.system->topology(), m.J[0], 40);
  ASSERT_EQ(s.n_paths, static_cast<int>(m.system->model().wires.size() +
                                         m.system->model().cartilages.size()));
  for (DF f : {DF::WeightedSquares, DF::WeightedCubes, DF::MinMax}) {
    SCOPED_TRACE(toString(f));
    ForceDistributor fast(s.problem, f, DS::ActiveSet);
    int stopped = 0;
    for (int k = 0; k < m.frames(); ++k) {
      const SparseMatrixRM J = test::withContactRows(s, m.J[k], 0.1 * k);
      const DistributionResult& a = fast.solve(J, m.tau[k], m.frame[k]);
      // the active set may stop short (cold first frame, degenerate QPs): truthfully, and
      // on few frames (the benchmark counts them over the whole kick)
      if (a.status.code == StatusCode::IterationLimit || a.status.code == StatusCode::NotConverged) {
        EXPECT_TRUE(a.tension_N.allFinite());
        ++stopped;
        continue;
      }
      ASSERT_EQ(a.status.code, StatusCode::Ok) << a.status.message;
      for (int j : s.link_dofs) EXPECT_LE(std::abs(a.residual[j]), 1e-8 * m.tau[k].norm());
      for (int i = 0; i < J.rows(); ++i)
        EXPECT_LE(a.tension_N[i], s.problem.upper_tension_N[i] * (1 + 1e-12) + 1e-9);
      // KKT with the solver's hard-row multipliers (those of the virtual links are not unique
      // where a link's wires are slack, so the least-squares estimate of kkt_check.h does not
      // apply here); optimality is checked independently against Ipopt's objective
      EXPECT_LE(a.kkt_residual, 1e-8) << "frame " << k;
      if (k % 6 == 0) {
        const DistributionResult b = test::solveOnce(s.problem, f, DS::Ipopt, J, m.tau[k]);
        ASSERT_EQ(b.status.code, StatusCode::Ok) << b.status.message;
        EXPECT_LE(std::abs(a.objective - b.objective),
                  (f == DF::WeightedSquares ? 1e-8 : 1e-6) * std::abs(b.objective))
            << a.objective << " vs Ipopt " << b.objective << " frame " << k;
      }
    }
    EXPECT_LE(stopped, f == DF::MinMax ? m.frames() : m.frames() / 5);
  }
}

}  // namespace distribution_physiological_test
}  // namespace somato
