// somato/plugin/dynamics/inverse_dynamics.h -- generalized forces tau_G that produce a motion
// (docs/method.md section 5, step 1), with Simbody's O(N) inverse dynamics.
//
//   tau_G = M(q) udot + c(q, u) - tau_gravity(q) - tau_external(q)
// is the generalized force (size N_G; N m for rotational DOFs, N for translational ones) the
// wires must supply: tau_G = -J^T T. It is Simbody's
// SimbodyMatterSubsystem::calcResidualForceIgnoringConstraints with gravity (from the model,
// applied at every body's centre of mass) and the external loads as applied body forces.
// The tree is open (somato models have no loops; fixed_body boundary conditions are for
// forward simulation and are ignored here). Free joints are treated as actuated: their six
// rows of tau_G are the residual force and moment (w rows: moment in F, N m; v rows: force
// in F, N) that the model's joints cannot explain -- reported, not distributed.
//
// Virtual links: the system must be built with virtual_link_mass_kg = 0 (the default); the
// constructor checks it. A massless link on which nothing hangs (loading guarantees that no
// body has a virtual link as parent) carries no inertial or gravitational load, so its rows
// of tau_G are zero whatever its acceleration: they are computed (and their largest
// magnitude reported as virtual_link_row_max_abs, round-off only) and then set to exactly 0.
// External loads may not act on virtual links (rejected by loadLink).
#pragma once

#include <somato/plugin/system/system.h>

#include <string>
#include <vector>

namespace somato {

/// An external load on one body in one frame, all in ground: force (N) acting at point
/// point_G_m (m; e.g. a centre of pressure) plus a free moment (N m).
struct ExternalLoad {
  int link = -1;  ///< topology link index (InverseDynamics::loadLink)
  Vec3 force_G_N = Vec3::Zero();
  Vec3 moment_G_Nm = Vec3::Zero();
  Vec3 point_G_m = Vec3::Zero();
};

/// Inverse dynamics of one SomatoSystem; holds its own scratch (one per thread).
///
///   InverseDynamics id(system);
///   system.setCoordinates(state, q); system.setSpeeds(state, u);
///   system.system().realize(state, SimTK::Stage::Velocity);
///   id.compute(state, udot, loads, tau);   // tau: N_G generalized forces
class InverseDynamics {
 public:
  /// Throws std::invalid_argument if the system gives its virtual links a mass.
  explicit InverseDynamics(const SomatoSystem& system);

  /// The link of a body that may carry an external load. Throws std::invalid_argument if
  /// `body` is unknown, ground or a virtual link.
  int loadLink(const std::string& body) const;

  /// tau_G (resized to N_G; N m, N) for a state realized to at least Stage::Velocity,
  /// accelerations udot (size N_G, rad/s^2, m/s^2; virtual-link entries are ignored) and
  /// external loads (may be empty). Throws std::invalid_argument on a wrong size or an
  /// invalid load link. No allocation after the first call.
  void compute(const SimTK::State& state, const Eigen::VectorXd& udot,
               const std::vector<ExternalLoad>& loads, Eigen::VectorXd& tau);

  /// Largest |tau| over virtual-link rows in the last compute(), before they were zeroed
  /// (N m or N; round-off).
  double virtualLinkRowMaxAbs() const { return virtual_row_max_abs_; }

 private:
  const SomatoSystem& system_;
  std::vector<int> virtual_dofs_;
  SimTK::Vector mobility_forces_, udot_, residual_;
  SimTK::Vector_<SimTK::SpatialVec> body_forces_;
  double virtual_row_max_abs_ = 0;
};

}  // namespace somato
