// Test/benchmark-only helper (header only): force-distribution frames of a real model over a
// smooth motion -- the length Jacobian J and the generalized forces tau_G that Simbody's
// inverse dynamics asks of the wires, frame by frame.
//
// The motion is the one `somato motion synth` writes (tools/cmd_motion.cpp): every skeletal
// pose coordinate oscillates about the middle of its range (else its default) with amplitude
// 0.4 x range (else 0.3 rad / 0.02 m), angular frequency 2 pi (0.4 + 0.15 (i mod 5)) rad/s and
// phase 0.9 i; virtual links keep their default pose relative to their parent. Speeds u are
// exact (w = J_left(r) rdot for rotation vectors), accelerations are central differences of u
// (step 1e-5 s). Free-joint rows of tau_G are residuals (not asked of the wires): the
// DistributionProblem gets a_tau = 0 there, as `somato distribute` does.
#pragma once

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/system/system.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace somato::test {

struct ModelMotionFrames {
  std::unique_ptr<SomatoSystem> system;
  DistributionProblem problem;      ///< from the model, a_tau = 0 on free-joint DOFs
  std::vector<double> time_s;
  std::vector<SparseMatrixRM> J;    ///< per frame, N_l x N_G (compressed, same pattern)
  std::vector<Eigen::VectorXd> tau; ///< per frame, N_G (N m, N)
  int nl() const { return static_cast<int>(problem.kind.size()); }
  int ng() const { return system->ndof(); }
};

namespace detail {

struct Oscillation {
  double centre = 0, amplitude = 0, omega = 0, phase = 0;
};

inline void synthMotion(const Model& model, const Topology& topo,
                        const std::vector<Oscillation>& osc, const Eigen::VectorXd& c0, double t,
                        Eigen::VectorXd& q, Eigen::VectorXd& u) {
  Eigen::VectorXd qdot(topo.ncoord);
  q.resize(topo.ncoord);
  u.setZero(topo.ndof);
  for (int i = 0; i < topo.ncoord; ++i) {
    const Oscillation& o = osc[i];
    q[i] = o.amplitude == 0 ? c0[i] : o.centre + o.amplitude * std::sin(o.omega * t + o.phase);
    qdot[i] = o.amplitude * o.omega * std::cos(o.omega * t + o.phase);
  }
  for (const Link& L : topo.links) {
    const int c = L.coord_offset, d = L.dof_offset;
    if (L.is_virtual) continue;  // default pose, zero speed
    switch (L.type) {
      case JointType::Free:
        u.segment<3>(d + 3) = qdot.segment<3>(c + 3);
        [[fallthrough]];
      case JointType::Ball:
        u.segment<3>(d) = angularVelocityFromRotationVectorRate(q.segment<3>(c),
                                                                qdot.segment<3>(c));
        break;
      case JointType::Pin: u[d] = qdot[c]; break;
      case JointType::Weld: break;
    }
  }
  (void)model;
}

}  // namespace detail

/// `frames` frames at `rate_Hz` of the synthetic motion of the model in `model_path`.
inline ModelMotionFrames makeModelMotionFrames(const std::string& model_path, int frames,
                                               double rate_Hz = 100) {
  ModelMotionFrames m;
  m.system = std::make_unique<SomatoSystem>(loadModel(model_path));
  const Model& model = m.system->model();
  const Topology& topo = m.system->topology();
  m.problem = makeDistributionProblem(model);
  m.problem.a_tau = Eigen::VectorXd::Ones(topo.ndof);
  for (const Link& L : topo.links)
    if (!L.is_virtual && L.type == JointType::Free)
      for (int k = 0; k < L.dof_count; ++k) m.problem.a_tau[L.dof_offset + k] = 0;

  const Eigen::VectorXd c0 = defaultCoordinates(model, topo);
  std::vector<detail::Oscillation> osc(topo.ncoord);
  for (const Link& L : topo.links) {
    if (L.is_virtual) continue;
    const Joint& J = model.joints[L.joint];
    for (int k = 0; k < L.coord_count; ++k) {
      const int i = L.coord_offset + k;
      const std::string coord = topo.coordinate_names[i].substr(J.name.size() + 1);
      detail::Oscillation& o = osc[i];
      o.centre = c0[i];
      o.amplitude = coord[0] == 'p' ? 0.02 : 0.3;
      for (const CoordinateRange& r : J.ranges)
        if (r.coordinate == coord) {
          o.centre = 0.5 * (r.min + r.max);
          o.amplitude = 0.4 * (r.max - r.min);
        }
      o.omega = 2 * M_PI * (0.4 + 0.15 * (i % 5));
      o.phase = 0.9 * i;
    }
  }
  WireKinematics kin(*m.system);
  InverseDynamics id(*m.system);
  SimTK::State s = m.system->makeDefaultState();
  Eigen::VectorXd q, u, qa, ua, qb, ub, udot, tau;
  const double h = 1e-5;
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate_Hz;
    detail::synthMotion(model, topo, osc, c0, t, q, u);
    detail::synthMotion(model, topo, osc, c0, t - h, qa, ua);
    detail::synthMotion(model, topo, osc, c0, t + h, qb, ub);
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
