// The residual-row rules (see residual_rows.h).
#include <somato/core/distribution/residual_rows.h>

namespace somato {

namespace {
// A free joint, or a custom joint that translates (an imported OpenSim pelvis: FreeJoint,
// PlanarJoint or a CustomJoint with translations): a floating base where it joins ground.
bool isFloatingJoint(const Topology& topology, const Link& L) {
  if (L.type == JointType::Free) return true;
  if (L.type != JointType::Custom) return false;
  for (int i = 0; i < L.dof_count; ++i)
    if (topology.dof_translation.size() > size_t(L.dof_offset + i) &&
        topology.dof_translation[L.dof_offset + i])
      return true;
  return false;
}
}  // namespace

std::vector<int> residualDofs(const Topology& topology, ResidualRows rule) {
  std::vector<int> dofs;
  if (rule == ResidualRows::None) return dofs;
  for (const Link& L : topology.links) {
    if (L.is_virtual || !isFloatingJoint(topology, L)) continue;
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
