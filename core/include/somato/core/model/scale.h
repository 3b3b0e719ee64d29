// somato/core/model/scale.h -- scaling a model to a subject (docs/scaling.md).
//
// A body B gets a scale factor per body axis, s_B = (s_x, s_y, s_z) (uniform: all equal), i.e.
// the scaling matrix S_B = diag(s_B) acting on positions in B's frame. Every position fixed in
// a link is mapped p -> S_L p, with S_L the link's scaling matrix in its own frame:
//   body               S_B = diag(s_B)   (bodies without a factor: s_B = 1, unchanged)
//   virtual link V     S_V = R_PV^T S_P R_PV, P its parent link, R_PV the orientation of V's
//                      default pose in P (a virtual link takes the factor of the body it hangs
//                      from; for a uniform factor S_V = S_P)
//   ground             identity
// Mapped that way: body COM; joint frames (X_PF's origin with the parent's S, X_CM's with the
// child's; orientations kept); a free joint's default position p_FM (expressed in F: with
// R_PF^T S_P R_PF; a joint on ground keeps it, as OpenSim keeps default coordinate values);
// wire and cartilage points; markers; contact points; virtual links' default positions (with
// their parent's S); display geometry (pose origin with S, sizes with the lengths of the
// shape frame's axes under S). Pin axes, rotations and coordinate ranges are kept.
//
// Mass: with ScaleOptions::mass_kg every body mass is multiplied by k = M' / M (M the model's
// total mass): the mass distribution is kept (OpenSim's "preserve mass distribution").
// Without it masses stay (k = 1).
//
// Inertia about the COM: with the second-moment matrix C = integral rho x x^T dV (x from the
// COM, body axes) the inertia is I = tr(C) 1 - C, i.e. C = tr(I)/2 1 - I. Scaling the positions
// by S and the density by k / (s_x s_y s_z) gives C' = k S C S, hence
//     I' = tr(C') 1 - C',   C' = k S (tr(I)/2 1 - I) S.
// In principal body axes with radii of gyration r (C = m diag(r^2)) this is
//     I'_xx = k m (s_y^2 r_y^2 + s_z^2 r_z^2)   (and cyclically);
// a uniform factor s gives I' = k s^2 I.
//
// Path lengths: a wire's slack length and a cartilage's rest length, where set, are multiplied
// by the ratio of the path length after / before scaling at the default pose (OpenSim's
// semantics: the strain at the default pose is kept); unset lengths stay unset (they follow
// the default pose anyway). A muscle's optimal fibre length and tendon slack length, where
// set, are multiplied by the ratio of its musculotendon length (the muscle wire plus the
// tendons coupled to it) after / before, as OpenSim scales them. The default-pose geometry comes from the forward kinematics of
// the topology (linkPoses, motion/retarget.h). Maximum isometric forces are multiplied by
// k^(2/3) with ScaleOptions::scale_max_force (force ~ cross-section ~ mass^(2/3)).
//
// The model file has no model-wide stature or mass fields: the stature the height scaling
// needs is an input of the scale setup (plugin/kinematics/model_scaling.h).
#pragma once

#include <somato/core/model/model.h>

#include <map>
#include <optional>
#include <string>

namespace somato {

/// Scale factor per body axis (x, y, z of the body frame; > 0, dimensionless), by body name.
/// Bodies not listed are not scaled; virtual links follow the body they hang from.
using ScaleFactors = std::map<std::string, Vec3>;

struct ScaleOptions {
  /// Total mass of the scaled model (kg, > 0); every body mass is multiplied by
  /// mass_kg / (the model's total mass). Empty: masses are kept.
  std::optional<double> mass_kg;
  /// Multiply max_isometric_force_N by (mass ratio)^(2/3).
  bool scale_max_force = false;
  /// Name of the scaled model; empty: the input's name.
  std::string name;
};

/// The scaled model (see the file comment). Requires a model that passed validation. Throws
/// InputError naming the factor for an unknown body or a factor that is not finite and > 0,
/// and for a mass that is not finite and > 0.
Model scaleModel(const Model& model, const ScaleFactors& body_factors,
                 const ScaleOptions& options = {});

/// The inertia about the COM of a body whose positions are scaled by diag(s) and whose mass
/// is multiplied by mass_ratio (see the file comment): I' = tr(C') 1 - C',
/// C' = mass_ratio S (tr(I)/2 1 - I) S. kg m^2.
Mat3 scaleInertia(const Mat3& inertia_com_kgm2, const Vec3& s, double mass_ratio);

/// Lengths (m) of every wire then every cartilage (Model::wires, Model::cartilages order) at
/// the model's default pose, as the sum of the straight segments between consecutive points.
std::vector<double> defaultPathLengths(const Model& model);

/// Sum of the body masses (kg).
double totalMass(const Model& model);

}  // namespace somato
