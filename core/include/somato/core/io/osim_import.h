// somato/core/io/osim_import.h -- importing OpenSim models (.osim) into a somato Model.
//
// Reads OpenSim model files of Version 20300 to 3xxxx (joints inside their child bodies:
// location_in_parent / orientation_in_parent, location / orientation) and 4xxxx (a JointSet,
// PhysicalOffsetFrames in each joint's `frames`, socket_* references by component path).
// docs/opensim.md has the whole mapping; in short:
//   Body -> Body (mass, mass_center, inertia about the COM); Ground -> "ground"; gravity
//   PinJoint, UniversalJoint, BallJoint, GimbalJoint, FreeJoint, SliderJoint, PlanarJoint,
//   CustomJoint -> JointType::Custom (one JointCoordinate per OpenSim Coordinate, named as in
//   OpenSim, so OpenSim's .mot/.sto coordinate files map column for column); WeldJoint -> Weld
//   Coordinate: default_value, range, clamped; locked -> baked as a constant at its default
//   value; CoordinateCouplerConstraint -> the dependent coordinate's functions composed with
//   the coupler function, the dependent coordinate removed
//   Thelen2003Muscle, Millard2012EquilibriumMuscle, ... -> Wire (kind muscle) with F_max,
//   l_opt, l_ts, pennation, v_max; PathPoint / ConditionalPathPoint / MovingPathPoint ->
//   AttachmentPoint; PathWrap -> WireWrap; Ligament -> Wire (kind ligament)
//   WrapCylinder / WrapSphere / WrapEllipsoid / WrapTorus -> WrapSurface; Marker -> Marker
// Orientations in OpenSim files are body-fixed X-Y-Z rotation angles (rad): R = Rx Ry Rz.
// Everything the model cannot hold (actuators, other forces, controllers, probes, contact
// geometry, inactive wrap objects, markers on ground, ...) is left out with a warning naming
// the element, its name and its line. Units: SI (the files' length_units must be meters).
#pragma once

#include <somato/core/model/diagnostics.h>
#include <somato/core/model/model.h>

#include <string>
#include <vector>

namespace somato {

/// How to fill in what OpenSim allows and a somato model does not.
struct OsimImportOptions {
  /// A body of mass <= 0 that is not merged into ground (below) gets this mass (kg), with a
  /// warning; somato's bodies need mass > 0.
  double min_mass_kg = 1e-4;
  /// Inertias that are not positive definite or violate the triangle inequality (e.g. the
  /// zero inertia of a point mass) get the smallest isotropic inertia (kg m^2) that makes them
  /// valid, at least this much, added, with a warning.
  double min_inertia_kgm2 = 1e-8;
  /// A massless body welded to ground (directly or through other such bodies; OpenSim 4's
  /// arm26 "base") becomes part of ground: its joint disappears, whatever is attached to it
  /// (joints, path points, wrap surfaces) moves to ground at the same place, and its markers
  /// are dropped (somato's markers are on moving bodies), each with a warning.
  bool merge_massless_ground_welds = true;
};

/// An imported model and what the import had to change or leave out.
struct OsimImport {
  Model model;      ///< passes validate() (model_xml.h)
  int version = 0;  ///< the file's OpenSimDocument Version, e.g. 30000, 40000
  /// Every element left out or changed, and every coordinate baked or removed: file, line,
  /// the OpenSim element (e.g. "CoordinateLimitForce"), its name, and what was done.
  std::vector<Diagnostic> warnings;
};

/// Imports an OpenSim model file. Throws InputError (file, line, OpenSim element and name;
/// "did you mean" for unknown names) listing every problem found for: an unreadable file or
/// XML syntax error, a missing or unsupported Version, a bad number or vector, a reference
/// to an unknown body, frame, coordinate or wrap object, an unsupported joint type or
/// function class, a transform axis with more than one coordinate, and whatever the
/// imported model fails in validate().
OsimImport importOsim(const std::string& path, const OsimImportOptions& options = {});

/// The same from a string; `file_label` is used in messages and in each element's `where`;
/// Model::source_file stays empty.
OsimImport parseOsim(const std::string& xml, const std::string& file_label = "<string>",
                     const OsimImportOptions& options = {});

/// True if `path` ends in ".osim" (any case): the file is an OpenSim model.
bool isOsimPath(const std::string& path);

/// A readable report: one line with the counts of the imported model (bodies, joints,
/// coordinates, muscles and other wires, path points by kind, wrap surfaces, markers), then
/// one line per warning ("file:line: element 'X' name='n': what was done").
std::string formatOsimReport(const OsimImport& import);

}  // namespace somato
