// Inverse dynamics with Simbody (see inverse_dynamics.h).
#include <somato/plugin/dynamics/inverse_dynamics.h>
#include <somato/plugin/system/convert.h>

#include <cmath>
#include <stdexcept>

namespace somato {

InverseDynamics::InverseDynamics(const SomatoSystem& system) : system_(system) {
  const Topology& topo = system.topology();
  if (!topo.links.empty()) {
    bool has_virtual = false;
    for (const Link& l : topo.links) has_virtual = has_virtual || l.is_virtual;
    if (has_virtual && system.options().virtual_link_mass_kg != 0)
      throw std::invalid_argument(
          "inverse dynamics needs massless virtual links (SystemOptions::virtual_link_mass_kg "
          "= 0); this system gives them " +
          std::to_string(system.options().virtual_link_mass_kg) + " kg");
  }
  for (int d = 0; d < topo.ndof; ++d)
    if (topo.links[topo.dof_link[d]].is_virtual) virtual_dofs_.push_back(d);
  const int nb = system.matter().getNumBodies();
  mobility_forces_.resize(topo.ndof);
  mobility_forces_ = 0;
  udot_.resize(topo.ndof);
  residual_.resize(topo.ndof);
  body_forces_.resize(nb);
}

int InverseDynamics::loadLink(const std::string& body) const {
  const int link = system_.topology().findLink(body);
  if (link == -1) throw std::invalid_argument("external load on ground: name a body");
  if (link < 0) throw std::invalid_argument("external load on unknown body '" + body + "'");
  if (system_.topology().links[link].is_virtual)
    throw std::invalid_argument("external load on virtual link '" + body +
                                "': loads act on bodies");
  return link;
}

void InverseDynamics::compute(const SimTK::State& state, const Eigen::VectorXd& udot,
                              const std::vector<ExternalLoad>& loads, Eigen::VectorXd& tau) {
  const Topology& topo = system_.topology();
  const int n = topo.ndof;
  if (udot.size() != n)
    throw std::invalid_argument("inverse dynamics: udot has " + std::to_string(udot.size()) +
                                " entries, the model has " + std::to_string(n) + " DOF");
  for (int d = 0; d < n; ++d) udot_[d] = udot[d];
  for (int d : virtual_dofs_) udot_[d] = 0;
  // Gravity at every body's centre of mass, as Simbody body forces at the body origin.
  const SimTK::Vec3 g = toSimTK(system_.model().gravity_m_per_s2);
  body_forces_ = SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0));
  for (int l = 0; l < static_cast<int>(topo.links.size()); ++l) {
    const SimTK::MobilizedBody& mb = system_.mobilizedBody(l);
    const SimTK::MassProperties& mp = mb.getBodyMassProperties(state);
    if (mp.getMass() == 0) continue;
    const SimTK::Vec3 f = mp.getMass() * g;
    const SimTK::Vec3 com_G = mb.getBodyRotation(state) * mp.getMassCenter();
    body_forces_[mb.getMobilizedBodyIndex()] += SimTK::SpatialVec(com_G % f, f);
  }
  for (const ExternalLoad& load : loads) {
    if (load.link < 0 || load.link >= static_cast<int>(topo.links.size()) ||
        topo.links[load.link].is_virtual)
      throw std::invalid_argument("inverse dynamics: external load on an invalid link index " +
                                  std::to_string(load.link));
    const SimTK::MobilizedBody& mb = system_.mobilizedBody(load.link);
    const SimTK::Vec3 f = toSimTK(load.force_G_N);
    const SimTK::Vec3 r = toSimTK(load.point_G_m) - mb.getBodyOriginLocation(state);
    body_forces_[mb.getMobilizedBodyIndex()] +=
        SimTK::SpatialVec(toSimTK(load.moment_G_Nm) + r % f, f);
  }
  system_.matter().calcResidualForceIgnoringConstraints(state, mobility_forces_, body_forces_,
                                                        udot_, residual_);
  tau.resize(n);
  for (int d = 0; d < n; ++d) tau[d] = residual_[d];
  virtual_row_max_abs_ = 0;
  for (int d : virtual_dofs_) {
    virtual_row_max_abs_ = std::max(virtual_row_max_abs_, std::abs(tau[d]));
    tau[d] = 0;
  }
}

}  // namespace somato
