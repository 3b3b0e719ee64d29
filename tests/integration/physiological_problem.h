// Test/benchmark-only helper (header only): the "physiological" force-distribution problem
// built on a model's frames, for the solver tests and the benchmark (the preset itself lives in
// plugin/analysis; this is an emulation with the same structure):
//   muscles        Criterion, F_max from the model, 0 <= T <= F_max
//   ligaments,     Deviation, F_max := k x 1 mm (k the stiffness; 1e5 N/m if absent), a_f = 1,
//   tendons        T_s = 0.5 k x 1 mm (a plausible constant in place of the path law)
//   cartilages     Deviation, free sign, F_max := k x 1 mm, T_s = 0
//   contact rows   n_contact extra pull-only Criterion rows appended to J (F_max 1000 N), each
//                  on the root's six DOFs and on the DOFs of a few lower-limb wires (an
//                  emulation of the ground-contact unknowns' size and sparsity, not contact
//                  mechanics)
//   rows           root (free joint to ground) ignored (a_tau = 0), virtual-link DOFs hard
//                  (a_tau = inf), every other DOF a reserve of R_opt = 1 N m:
//                  a_tau = 1 / (w_residual R_opt^2)
#pragma once

#include <somato/core/distribution/force_distribution.h>
#include <somato/core/model/topology.h>

#include <algorithm>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace somato::test {

struct PhysiologicalSetup {
  DistributionProblem problem;
  std::vector<int> root_dofs, link_dofs;  ///< ignored rows, hard rows
  std::vector<int> contact_dofs;          ///< columns of the contact rows besides the root's
  int n_paths = 0, n_contact = 0;
};

/// The problem for `model` (J rows: wires, cartilages, then n_contact contact rows).
inline PhysiologicalSetup physiologicalSetup(const Model& model, const Topology& topo,
                                            const SparseMatrixRM& J_example, int n_contact = 40,
                                            double R_opt = 1.0) {
  PhysiologicalSetup s;
  const int nw = static_cast<int>(model.wires.size());
  const int nc = static_cast<int>(model.cartilages.size());
  s.n_paths = nw + nc;
  s.n_contact = n_contact;
  const int nl = s.n_paths + n_contact;
  DistributionProblem& p = s.problem;
  p = makeDistributionProblem(model, 1000);
  p.kind.resize(nl, PathKind::PullOnly);
  p.names.resize(nl);
  p.max_force_N.conservativeResize(nl);
  p.role.assign(nl, PathRole::Criterion);
  p.upper_tension_N = Eigen::VectorXd::Constant(nl, std::numeric_limits<double>::infinity());
  p.nominal_tension_N = Eigen::VectorXd::Zero(nl);
  const double mm = 1e-3;
  for (int i = 0; i < nw; ++i) {
    const Wire& w = model.wires[i];
    if (w.kind == WireKind::Muscle) {
      p.upper_tension_N[i] = p.max_force_N[i];
      continue;
    }
    const double k = w.stiffness_N_per_m && *w.stiffness_N_per_m > 0 ? *w.stiffness_N_per_m : 1e5;
    p.role[i] = PathRole::Deviation;
    p.max_force_N[i] = k * mm;
    p.nominal_tension_N[i] = 0.5 * k * mm;
  }
  for (int c = 0; c < nc; ++c) {
    const double k = model.cartilages[c].stiffness_N_per_m > 0 ? model.cartilages[c].stiffness_N_per_m : 1e5;
    p.role[nw + c] = PathRole::Deviation;
    p.max_force_N[nw + c] = k * mm;
  }
  for (int k = 0; k < n_contact; ++k) {
    p.kind[s.n_paths + k] = PathKind::PullOnly;
    p.names[s.n_paths + k] = "contact " + std::to_string(k);
    p.max_force_N[s.n_paths + k] = 1000;
  }
  p.a_tau = Eigen::VectorXd::Constant(topo.ndof, 1 / (p.w_residual * R_opt * R_opt));
  for (const Link& L : topo.links) {
    for (int d = 0; d < L.dof_count; ++d) {
      if (L.is_virtual) {
        s.link_dofs.push_back(L.dof_offset + d);
        p.a_tau[L.dof_offset + d] = std::numeric_limits<double>::infinity();
      } else if (L.type == JointType::Free && L.parent == -1) {
        s.root_dofs.push_back(L.dof_offset + d);
        p.a_tau[L.dof_offset + d] = 0;
      }
    }
  }
  // the contact rows' other columns: the DOFs of the lower-limb muscles' rows
  std::vector<char> seen(topo.ndof, 0);
  for (int i = 0; i < nw; ++i) {
    const std::string& n = model.wires[i].name;
    if (n.find("soleus") == std::string::npos && n.find("gastroc") == std::string::npos &&
        n.find("tibialis") == std::string::npos)
      continue;
    for (SparseMatrixRM::InnerIterator it(J_example, i); it; ++it)
      if (!seen[it.col()]) {
        seen[it.col()] = 1;
        s.contact_dofs.push_back(static_cast<int>(it.col()));
      }
  }
  std::sort(s.contact_dofs.begin(), s.contact_dofs.end());
  return s;
}

/// J with the setup's contact rows appended (values vary smoothly with `phase`).
inline SparseMatrixRM withContactRows(const PhysiologicalSetup& s, const SparseMatrixRM& J,
                                      double phase = 0) {
  std::vector<Eigen::Triplet<double, int>> t;
  t.reserve(J.nonZeros() + 20 * s.n_contact);
  for (int i = 0; i < J.rows(); ++i)
    for (SparseMatrixRM::InnerIterator it(J, i); it; ++it)
      t.emplace_back(i, static_cast<int>(it.col()), it.value());
  std::mt19937 rng(91);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < s.n_contact; ++k) {
    const int row = static_cast<int>(J.rows()) + k;
    for (int d : s.root_dofs) t.emplace_back(row, d, 0.5 * u(rng) + 0.1 * std::sin(phase + k));
    const int m = static_cast<int>(s.contact_dofs.size());
    for (int a = 0; a < std::min(m, 4); ++a) {
      const int d = s.contact_dofs[(k * 3 + a * 7) % std::max(1, m)];
      t.emplace_back(row, d, 0.2 * u(rng));
    }
  }
  SparseMatrixRM out(J.rows() + s.n_contact, J.cols());
  out.setFromTriplets(t.begin(), t.end());
  out.makeCompressed();
  return out;
}

}  // namespace somato::test
