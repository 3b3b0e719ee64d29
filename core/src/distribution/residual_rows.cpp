// The residual-row rule (see residual_rows.h).
#include <somato/core/distribution/residual_rows.h>

namespace somato {

std::vector<int> residualDofs(const Topology& topology, ResidualRows rule) {
  std::vector<int> dofs;
  if (rule == ResidualRows::None) return dofs;
  for (const Link& L : topology.links)
    if (!L.is_virtual && L.type == JointType::Free)
      for (int i = 0; i < L.dof_count; ++i) dofs.push_back(L.dof_offset + i);
  return dofs;
}

Eigen::VectorXd distributedDofWeights(const Topology& topology, ResidualRows rule) {
  Eigen::VectorXd a_tau = Eigen::VectorXd::Ones(topology.ndof);
  for (int d : residualDofs(topology, rule)) a_tau[d] = 0;
  return a_tau;
}

}  // namespace somato
