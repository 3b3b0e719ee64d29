// Test-only helper (header only) shared by the force-distribution tests: realistic length
// Jacobians J from random models (SomatoSystem + StateWireKinematics at random poses), and
// generalized forces that are reachable (tau = -J^T T*, T* >= 0) or random.
#pragma once

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/model/topology.h>
#include <somato/plugin/kinematics/kinematics.h>

#include "random_model.h"

#include <memory>
#include <random>

namespace somato::test {

struct DistributionCase {
  std::unique_ptr<SomatoSystem> system;
  std::unique_ptr<StateWireKinematics> kin;
  DistributionProblem problem;
  int nl() const { return static_cast<int>(problem.kind.size()); }
  int ng() const { return system->ndof(); }

  /// J at the pose whose ball/free rotations are base + amplitude * direction(seed), i.e.
  /// random poses (phase ignored) or, with `phase`, a smooth sequence in phase.
  SparseMatrixRM jacobian(unsigned seed, double phase = -1, double max_angle = 1.0) const {
    std::mt19937 rng(seed);
    SimTK::State s = system->makeDefaultState();
    Eigen::VectorXd c = defaultCoordinates(system->model(), system->topology());
    for (const Link& L : system->topology().links)
      if (L.type == JointType::Ball || L.type == JointType::Free) {
        Vec3 r = randomRotationVector(rng, max_angle);
        if (phase >= 0) r *= std::sin(phase + L.coord_offset);
        c.segment<3>(L.coord_offset) = r;
      } else if (L.type == JointType::Pin) {
        std::uniform_real_distribution<double> u(-1, 1);
        double a = u(rng);
        if (phase >= 0) a *= std::sin(phase + L.coord_offset);
        c[L.coord_offset] = a;
      }
    system->setCoordinates(s, c);
    system->system().realize(s, SimTK::Stage::Position);
    kin->compute(s, false);
    SparseMatrixRM J = kin->data().J;
    J.makeCompressed();
    return J;
  }
};

/// A random model of `spec` with its system and kinematics; problem from the model.
inline DistributionCase makeFdCase(const RandomModelSpec& spec, unsigned seed) {
  DistributionCase c;
  c.system = std::make_unique<SomatoSystem>(makeRandomModel(spec, seed));
  c.kin = std::make_unique<StateWireKinematics>(*c.system);
  c.problem = makeDistributionProblem(c.system->model());
  return c;
}

/// The reference human's size (N_l = 547, N_G = 155 + virtual links; see humanSizedSpec).
inline DistributionCase makeHumanSizedCase(unsigned seed = 53) {
  return makeFdCase(humanSizedSpec(), seed);
}

/// A small model (20 wires, 4 cartilages).
inline DistributionCase makeSmallCase(unsigned seed, int wires = 20, int cartilages = 4) {
  RandomModelSpec spec;
  spec.wires = wires;
  spec.cartilages = cartilages;
  return makeFdCase(spec, seed);
}

/// Tensions T* with pull-only entries >= 0 (uniform in [0, T_max], a fraction zero) and
/// cartilage entries of either sign.
inline Eigen::VectorXd randomTensions(const DistributionProblem& p, unsigned seed,
                                      double T_max = 200, double zero_fraction = 0.3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::VectorXd T(p.kind.size());
  for (int i = 0; i < T.size(); ++i) {
    if (p.kind[i] == PathKind::PullOnly)
      T[i] = u(rng) < zero_fraction ? 0 : T_max * u(rng);
    else
      T[i] = T_max * (2 * u(rng) - 1);
  }
  return T;
}

/// Random generalized forces, entries uniform in [-scale, scale] (N m / N).
inline Eigen::VectorXd randomTorques(int ng, unsigned seed, double scale = 50) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  Eigen::VectorXd t(ng);
  for (int j = 0; j < ng; ++j) t[j] = u(rng);
  return t;
}

/// One cold solve of one frame.
inline DistributionResult solveOnce(const DistributionProblem& p, DistributionFormulation f,
                                    DistributionSolver s, const SparseMatrixRM& J,
                                    const Eigen::VectorXd& tau) {
  ForceDistributor distributor(p, f, s);
  return distributor.solve(J, tau);
}

}  // namespace somato::test
