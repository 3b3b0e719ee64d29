// somato/core/distribution/residual_rows.h -- which rows of the generalized forces tau_G are
// residuals: reported by inverse dynamics, not asked of the paths by the force distribution.
//
// The rules are topological. A residual row gets the weight a_tau = 0 in the distribution,
// which then sees it as 0; every other row is asked of the wires (and of reserves, where a
// solver has them). Virtual links are never residual rows.
//   FreeJoints: the six rows (moment in F, N m, then force in F, N) of every skeletal free
//               joint: the root of a human model and any interior free joint (human53's
//               `thorax`, T7 -> chest). The rule of the paper (its preset) and the default.
//   Root:       only the six rows of the free joint(s) whose parent is ground: the floating
//               base, whose generalized force is the external wrench the model's tissues cannot
//               produce (ground reaction missing from the inputs, modelling error). Interior
//               free joints are balanced by the wires like any other joint. A ball, pin or weld
//               joint to ground (a fixed-base model such as arm_biceps.xml) is an anatomical
//               joint and is not residual.
//               A model with a fixed body (`<fixed body=...>`, Model::fixed_bodies: a body
//               welded to ground, e.g. the head in the paper's gravity-drop test) is held by
//               that weld: the external wrench is the weld's constraint force, not a row of
//               tau_G, so under Root no skeletal row is residual -- the free joint to ground is
//               then an interior joint between two parts of a tree closed through ground. Only
//               the overloads that take the Model see fixed bodies; the Topology-only ones
//               apply the rule as for a model without one.
//   A custom joint with a translational coordinate (an imported OpenSim pelvis: FreeJoint,
//   PlanarJoint or a CustomJoint that translates) counts as a free joint here: all its rows
//   (OpenSim's residual actuators act on every pelvis coordinate).
//   None:       no row.
#pragma once

#include <somato/core/model/topology.h>

#include <Eigen/Core>

#include <vector>

namespace somato {

/// Which rows of tau_G are residuals.
enum class ResidualRows {
  FreeJoints,  ///< the six rows of every skeletal free joint (default; the paper's rule)
  Root,        ///< the six rows of the skeletal free joint(s) to ground; none with a fixed body
  None,        ///< no row: every row of tau_G is asked of the paths
};

/// The residual rows (DOF indices into tau_G, ascending, link order) of `topology`. Ignores
/// fixed bodies (see the overload with the Model).
std::vector<int> residualDofs(const Topology& topology,
                              ResidualRows rule = ResidualRows::FreeJoints);

/// As above; with `rule` == Root and a model that has a fixed body, none. `topology` is
/// buildTopology(model).
std::vector<int> residualDofs(const Model& model, const Topology& topology, ResidualRows rule);

/// Per-DOF weights a_tau (size ndof) of DistributionProblem: 1, and 0 on the residual rows.
Eigen::VectorXd distributedDofWeights(const Topology& topology,
                                      ResidualRows rule = ResidualRows::FreeJoints);

/// As above, fixed bodies of `model` taken into account (residualDofs(model, topology, rule)).
Eigen::VectorXd distributedDofWeights(const Model& model, const Topology& topology,
                                      ResidualRows rule);

}  // namespace somato
