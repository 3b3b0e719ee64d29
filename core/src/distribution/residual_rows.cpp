// The residual-row rules (see residual_rows.h).
#include <somato/core/distribution/residual_rows.h>

namespace somato {

std::vector<int> residualDofs(const Topology& topology, ResidualRows rule) {
  std::vector<int> dofs;
  if (rule == ResidualRows::None) return dofs;
  for (const Link& L : topology.links) {
    if (L.is_virtual || L.type != JointType::Free) continue;
    if (rule == ResidualRows::Root && L.parent >= 0) continue;  // interior free joint
    for (int i = 0; i < L.dof_count; ++i) dofs.push_back(L.dof_offset + i);
  }
  return dofs;
}

std::vector<int> residualDofs(const Model& model, const Topology& topology, ResidualRows rule) {
  if (rule == ResidualRows::Root && !model.fixed_bodies.empty()) return {};
  return residualDofs(topology, rule);
}

namespace {
Eigen::VectorXd weightsWithoutRows(int ndof, const std::vector<int>& residual) {
  Eigen::VectorXd a_tau = Eigen::VectorXd::Ones(ndof);
  for (int d : residual) a_tau[d] = 0;
  return a_tau;
}
}  // namespace

Eigen::VectorXd distributedDofWeights(const Topology& topology, ResidualRows rule) {
  return weightsWithoutRows(topology.ndof, residualDofs(topology, rule));
}

Eigen::VectorXd distributedDofWeights(const Model& model, const Topology& topology,
                                      ResidualRows rule) {
  return weightsWithoutRows(topology.ndof, residualDofs(model, topology, rule));
}

}  // namespace somato
