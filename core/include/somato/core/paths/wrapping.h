// somato/core/paths/wrapping.h -- the shortest path of a wire segment over a wrapping surface
// (docs/wrapping.md): a sphere, a cylinder (infinite along its axis) or an ellipsoid, in the
// surface's frame S.
//
// For a segment from P to Q (both outside the surface) the wrapped path is the straight line
// from P to the tangent point T1, a geodesic of the surface from T1 to T2, and the straight
// line from T2 to Q, the shortest such path on the chosen side. Closed forms:
//   sphere   : the great circle in the plane through the centre, P and Q;
//   cylinder : a helix (a straight line on the unrolled cylinder), the tangent points from
//              the circle in the XY plane;
// the ellipsoid's geodesic is computed numerically (a discretised minimal path, below).
//
// When it wraps (OpenSim's WrapSphere / WrapCylinder / WrapEllipsoid semantics):
//   - P or Q inside the surface: no wrap;
//   - quadrant "all": only when the straight segment passes through the surface;
//   - quadrant "+a" / "-a" (a = x, y, z of S): the wrapped path goes round the side where the
//     coordinate a has that sign. Sphere and ellipsoid: still only when the straight segment
//     passes through the surface. Cylinder (a = x or y): also when the segment misses the
//     cylinder but passes it on the wrong side (P and Q on opposite sides of the plane a = 0
//     and the line's closest approach to the axis on the wrong side), and always when neither
//     P nor Q is on the allowed side.
//
// Units: metres. Thread-safe; no allocation after a thread's first ellipsoid.
#pragma once

#include <somato/core/model/model.h>

#include <string>

namespace somato {

/// A wrapping surface's shape for the computation (the data of a WrapSurface, in S).
struct WrapShape {
  WrapSurface::Shape shape = WrapSurface::Shape::Sphere;
  /// Sphere: radius in x; cylinder: radius in x (its length is not used: infinite along Z);
  /// ellipsoid: semi-axes along S's x, y, z (m).
  Vec3 dimensions_m = Vec3::Zero();
  int quadrant_axis = -1;  ///< 0, 1, 2 (x, y, z of S), or -1 for "all"
  int quadrant_sign = 0;   ///< +1 or -1 with an axis, 0 for "all"
};

/// Parses OpenSim's quadrant names: "all", "x", "+x", "-x", "y", ... ("x" = "+x").
/// Returns false for anything else.
bool parseWrapQuadrant(const std::string& text, int& axis, int& sign);

/// Why a segment wraps: not at all, because the straight segment passes through the surface,
/// or because the quadrant forces it round the allowed side (cylinder only).
enum class WrapStatus { None, Intersecting, Forced };

/// A wrapped segment, in S.
struct WrapSegment {
  WrapStatus status = WrapStatus::None;
  Vec3 t1_S_m = Vec3::Zero();     ///< tangent point after P (m)
  Vec3 t2_S_m = Vec3::Zero();     ///< tangent point before Q (m)
  double surface_length_m = 0;    ///< length of the path on the surface from T1 to T2 (m)
  /// Gradient of the wrapped length |T1 - P| + surface + |Q - T2| by P and by Q (in S,
  /// dimensionless): for the closed forms the unit vectors (P - T1) / |P - T1| and
  /// (Q - T2) / |Q - T2| (envelope theorem), for the ellipsoid the exact derivative of its
  /// discretised length (which includes its end constraints' multipliers).
  Vec3 dl_dp_S = Vec3::Zero(), dl_dq_S = Vec3::Zero();
  /// True (the ellipsoid) when the gradients are not along the straight parts: the path acts
  /// on the surface's body through points at P and Q rather than at T1 and T2.
  bool anchored_at_ends = false;
};

/// Nodes of the ellipsoid's discretised geodesic (wrapSegment): its relative length error
/// against the exact geodesic is about (theta / (n - 1))^2 / 24 for an arc turning by theta
/// (rad), below 3e-5 for theta <= pi/2 (docs/wrapping.md).
constexpr int kEllipsoidGeodesicNodes = 64;

/// The shortest path from p to q (in S, m) over the surface (the header comment). Torus
/// shapes are not supported (std::invalid_argument).
WrapSegment wrapSegment(const WrapShape& shape, const Vec3& p_S_m, const Vec3& q_S_m);

/// The ellipsoid wrap with an explicit number of geodesic nodes (>= 3), for accuracy studies.
WrapSegment wrapEllipsoid(const WrapShape& shape, const Vec3& p_S_m, const Vec3& q_S_m, int nodes);

}  // namespace somato
