// Test/benchmark-only helper (header only): force-distribution frames of a real model over a
// smooth motion -- the length Jacobian J and the generalized forces tau_G that Simbody's
// inverse dynamics asks of the wires, frame by frame.
//
// The motion is the one `somato motion synth` writes (core/motion/synthetic_motion.h); virtual
// links keep their default pose relative to their parent. Speeds u are exact, accelerations are
// central differences of u (step 1e-5 s). The residual rows of tau_G
// (core/distribution/residual_rows.h: free joints) are not asked of the wires: the
// DistributionProblem gets a_tau = 0 there, as `somato distribute` does.
#pragma once

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/distribution/residual_rows.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/synthetic_motion.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/system/system.h>

#include <memory>
#include <string>
#include <vector>

namespace somato::test {

struct ModelMotionFrames {
  std::unique_ptr<SomatoSystem> system;
  DistributionProblem problem;  ///< from the model, a_tau = 0 on free-joint DOFs
  std::vector<double> time_s;
  std::vector<SparseMatrixRM> J;     ///< per frame, N_l x N_G (compressed, same pattern)
  std::vector<Eigen::VectorXd> tau;  ///< per frame, N_G (N m, N)
  int nl() const { return static_cast<int>(problem.kind.size()); }
  int ng() const { return system->ndof(); }
};

/// `frames` frames at `rate_Hz` of the synthetic motion of the model in `model_path`.
inline ModelMotionFrames makeModelMotionFrames(const std::string& model_path, int frames,
                                               double rate_Hz = 100) {
  ModelMotionFrames m;
  m.system = std::make_unique<SomatoSystem>(loadModel(model_path));
  const Model& model = m.system->model();
  const Topology& topo = m.system->topology();
  m.problem = makeDistributionProblem(model);
  m.problem.a_tau = distributedDofWeights(topo);
  const SyntheticMotion synth(model, topo);
  StateWireKinematics kin(*m.system);
  InverseDynamics id(*m.system);
  SimTK::State s = m.system->makeDefaultState();
  Eigen::VectorXd q, u, qa, ua, qb, ub, udot, tau;
  const double h = 1e-5;
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate_Hz;
    synth.evaluate(t, q, u);
    synth.evaluate(t - h, qa, ua);
    synth.evaluate(t + h, qb, ub);
    udot = (ub - ua) / (2 * h);
    m.system->setCoordinates(s, q);
    m.system->setSpeeds(s, u);
    m.system->system().realize(s, SimTK::Stage::Velocity);
    kin.compute(s, false);
    SparseMatrixRM J = kin.data().J;
    J.makeCompressed();
    id.compute(s, udot, {}, tau);
    m.time_s.push_back(t);
    m.J.push_back(std::move(J));
    m.tau.push_back(tau);
  }
  return m;
}

}  // namespace somato::test
