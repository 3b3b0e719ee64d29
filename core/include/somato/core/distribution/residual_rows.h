// somato/core/distribution/residual_rows.h -- which rows of the generalized forces tau_G are
// residuals: reported by inverse dynamics, not asked of the paths by the force distribution.
//
// The rule is topological. A skeletal free joint (the root of a human model) is treated as
// actuated: its six rows of tau_G (moment in F, N m, then force in F, N) are the residual
// force and moment that the model's joints cannot explain, so the distribution gives them
// the weight a_tau = 0 and sees them as 0. Virtual links are never residual rows.
#pragma once

#include <somato/core/model/topology.h>

#include <Eigen/Core>

#include <vector>

namespace somato {

/// Which rows of tau_G are residuals.
enum class ResidualRows {
  FreeJoints,  ///< the six rows of every skeletal free joint (default)
  None,        ///< no row: every row of tau_G is asked of the paths
};

/// The residual rows (DOF indices into tau_G, ascending, link order) of `topology`.
std::vector<int> residualDofs(const Topology& topology,
                              ResidualRows rule = ResidualRows::FreeJoints);

/// Per-DOF weights a_tau (size ndof) of DistributionProblem: 1, and 0 on the residual rows.
Eigen::VectorXd distributedDofWeights(const Topology& topology,
                                      ResidualRows rule = ResidualRows::FreeJoints);

}  // namespace somato
