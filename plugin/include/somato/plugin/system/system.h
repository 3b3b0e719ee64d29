// somato/plugin/system/system.h -- a Simbody MultibodySystem built from a somato Model.
//
// Mobilizers: free -> MobilizedBody::Free, ball -> MobilizedBody::Ball (quaternions),
// pin -> MobilizedBody::Pin (its Z axis turned onto the model's axis), weld ->
// MobilizedBody::Weld, custom -> MobilizedBody::FunctionBased (its six axes and functions,
// core/model/custom_joint.h; a custom joint without coordinates -> Weld at its fixed
// transform); each virtual link -> MobilizedBody::Free with the link's (zero or
// regularising, see SystemOptions) mass.
//
// Generalized coordinates and speeds: the mobilized bodies are added in Topology link order
// (somato/core/model/topology.h), so Simbody's u and somato's DOF vector are the same vector:
//   ball:  u = (wx, wy, wz) = angular velocity of the child joint frame M relative to the
//          parent joint frame F, expressed in F (rad/s);
//   free:  u = (wx, wy, wz, vx, vy, vz): w_FM as for ball, then the velocity of M's origin
//          relative to F, expressed in F (m/s);
//   pin:   u = d(angle)/dt about the pin axis (rad/s);  weld: none;
//   custom: q = the joint's coordinates (rad or m), u = dq/dt.
// Simbody's q (quaternions for ball and free) is internal; read and write poses through the
// pose coordinates (rotation vectors, positions, angles) with set/getCoordinates.
#pragma once

#include <somato/core/model/model.h>
#include <somato/core/model/topology.h>
#include <somato/core/paths/wire_kinematics.h>

#include <Simbody.h>

#include <memory>
#include <vector>

namespace somato {

struct SystemOptions {
  /// Mass (kg) given to every virtual link, with inertia mass * (radius)^2 * identity about
  /// its origin. 0 (the default) keeps them massless: fine for kinematics and for applying
  /// forces, but the mass matrix is singular, so forward dynamics needs a treatment
  /// (see the forward dynamics documentation).
  double virtual_link_mass_kg = 0;
  double virtual_link_radius_m = 0.01;
};

/// Owns the Simbody system; immutable after construction (states are the mutable part).
class SomatoSystem {
 public:
  /// Builds the system. The model must be consistent (validate() empty); throws InputError
  /// with the problems otherwise.
  explicit SomatoSystem(Model model, SystemOptions options = {});
  ~SomatoSystem();
  SomatoSystem(const SomatoSystem&) = delete;
  SomatoSystem& operator=(const SomatoSystem&) = delete;

  const Model& model() const { return model_; }
  const Topology& topology() const { return topology_; }
  const SystemOptions& options() const { return options_; }
  int ndof() const { return topology_.ndof; }

  const SimTK::MultibodySystem& system() const { return *system_; }
  SimTK::MultibodySystem& updSystem() { return *system_; }
  const SimTK::SimbodyMatterSubsystem& matter() const { return *matter_; }
  SimTK::SimbodyMatterSubsystem& updMatter() { return *matter_; }
  SimTK::GeneralForceSubsystem& updForces() { return *forces_; }
  /// The mobilized body of a link (link index in Topology order; -1 = Ground).
  const SimTK::MobilizedBody& mobilizedBody(int link) const;

  /// A state realized to Stage::Position at the model's default pose with zero speeds.
  SimTK::State makeDefaultState() const;

  /// Sets q from pose coordinates (size ncoord: rotation vectors in rad, positions in m,
  /// pin angles in rad; order and names Topology::coordinate_names). Invalidates Position.
  void setCoordinates(SimTK::State& state, const Eigen::VectorXd& coordinates) const;
  /// Pose coordinates of a state realized to Stage::Position (rotation vectors with angle
  /// in [0, pi]).
  Eigen::VectorXd getCoordinates(const SimTK::State& state) const;
  /// Sets / gets the generalized speeds u (size ndof).
  void setSpeeds(SimTK::State& state, const Eigen::VectorXd& u) const;
  Eigen::VectorXd getSpeeds(const SimTK::State& state) const;

  /// Fills link poses and DOF twists (all in Ground; custom joints from Simbody's H_FM
  /// columns) from a state realized to at least Stage::Position. `pose` is resized on first use; no allocation afterwards.
  void fillPoseGeometry(const SimTK::State& state, PoseGeometry& pose) const;

 private:
  Model model_;
  Topology topology_;
  SystemOptions options_;
  std::unique_ptr<SimTK::MultibodySystem> system_;
  // Subsystem handles (the system owns the subsystems; destroyed before system_).
  std::unique_ptr<SimTK::SimbodyMatterSubsystem> matter_;
  std::unique_ptr<SimTK::GeneralForceSubsystem> forces_;
  std::vector<SimTK::MobilizedBodyIndex> mobod_;  ///< per link
};

}  // namespace somato
