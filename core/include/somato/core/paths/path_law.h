// somato/core/paths/path_law.h -- the tension law of a path (a wire or a cartilage) as a function
// of its length l (m) and lengthening speed ldot (m/s): the one law that forward dynamics, the
// statics, the virtual-link balance and every tension computed from a length share.
//
// Notation: s = l - l0 the stretch (m; l0 the slack length of a wire, the rest length of a
// cartilage), k the stiffness (N/m), c the damping (N s/m), delta the toe region (m, wires
// only; 0 = none) and e(s) = min(1, s / delta) its engagement (e = 1 without a toe region).
//   wire (pull only)        T = max(0, e (k s + c ldot)) for s > 0, else 0
//   cartilage (push-pull)   T = k s + c ldot                 (T < 0 while it pushes)
// The spring part (the tension at ldot = 0) is e k s (wire, s > 0) or k s (cartilage); the
// elastic energy E(l) is its integral from slack: k s^3 / (3 delta) in the toe region,
// k delta^2 / 3 + k (s^2 - delta^2) / 2 beyond it, 1/2 k max(0, s)^2 without a toe region,
// 1/2 k s^2 for a cartilage, so that dE/dl = spring tension. With a toe region T is
// continuous at slack and at the toe's end (C0; its slope jumps there), E is C1.
//
// Smoothed law (continuation and blending, a numerical aid; no damping): for a width w > 0 (m)
// a wire's kink of k max(0, s) is blended over |s| < w by the C1 quadratic
//   T_w = 0 for s <= -w,  k (s + w)^2 / (4 w) for |s| < w,  k s for s >= w,
// its energy the integral from s = -infinity. It replaces the toe region (the law is linear
// outside the blend) and tends to the linear law as w -> 0; a cartilage keeps its exact law.
// w = 0 gives the exact law (with its toe region).
//
// Units: SI throughout (N, m, s). No allocation; every function is thread-safe.
#pragma once

namespace somato {

/// What sign a path's tension may take: the kind of path, for its law and for the force
/// distribution alike.
enum class PathKind {
  PullOnly,  ///< wire (muscle, tendon, ligament): T >= 0, slack below its slack length
  FreeSign,  ///< cartilage: a linear spring || damper that pushes (T < 0) and pulls
};

/// Parameters of one path's law. Example:
///   PathLaw tendon;
///   tendon.stiffness_N_per_m = 2e5;  tendon.damping_Ns_per_m = 2e3;
///   tendon.slack_length_m = 0.25;    tendon.toe_stretch_m = 1e-3;
///   double T = passiveTension(tendon, 0.2504, 0.01);   // N
struct PathLaw {
  PathKind kind = PathKind::PullOnly;
  bool freeSign() const { return kind == PathKind::FreeSign; }  ///< a cartilage
  double stiffness_N_per_m = 0;                                 ///< k (N/m)
  double damping_Ns_per_m = 0;                                  ///< c (N s/m)
  double slack_length_m = 0;  ///< l0 (m): wires: slack length; cartilages: rest length
  /// Wires: toe region delta (m), 0 = none. With delta > 0 both the spring and the damper
  /// engage linearly over the first delta of stretch: T = min(1, s/delta) (k s + c ldot), so T
  /// is continuous at slack and the path's rate k/c is the same throughout. Ignored for a
  /// cartilage.
  double toe_stretch_m = 0;
};

/// The law at one length: its spring tension and the damping coefficient in effect.
struct PathLawAtLength {
  double spring_N = 0;          ///< e k s (wire, s > 0), k s (cartilage), else 0 (N)
  double damping_Ns_per_m = 0;  ///< e c (wire, s > 0), c (cartilage), else 0 (N s/m)
  bool engaged = false;         ///< a cartilage, or a wire with s > 0
  bool pull_only = true;        ///< a wire: the tension is clamped at 0
  /// Passive tension (N) at lengthening speed ldot (m/s): spring + damping ldot, for a wire
  /// clamped at 0 (0 while slack).
  double tension(double ldot_m_per_s) const {
    if (!pull_only) return spring_N + damping_Ns_per_m * ldot_m_per_s;
    if (!engaged) return 0.0;
    const double t = spring_N + damping_Ns_per_m * ldot_m_per_s;
    return t > 0.0 ? t : 0.0;
  }
};

/// Spring tension and damping in effect at length l (m); see PathLawAtLength.
PathLawAtLength pathLawAt(const PathLaw& law, double length_m);

/// Spring tension (N) at length l (m): the passive tension at ldot = 0, = dE/dl.
double springTension(const PathLaw& law, double length_m);
/// Damping coefficient (N s/m) in effect at length l (m): c (cartilage), e c (wire, s > 0),
/// else 0.
double dampingCoefficient(const PathLaw& law, double length_m);
/// Passive tension T (N) at length l (m) and lengthening speed ldot (m/s).
double passiveTension(const PathLaw& law, double length_m, double ldot_m_per_s);
/// Elastic potential energy E (J) at length l (m); 0 at slack (wire) or rest (cartilage).
double elasticEnergy(const PathLaw& law, double length_m);
/// Stiffness in effect (N/m) at length l (m): d(spring tension)/dl = d2E/dl2: k (cartilage;
/// wire beyond its toe region), 2 k s / delta in the toe region, 0 for a slack wire
/// (one-sided at the kinks: the value of the branch s lies on, s = 0 counts as slack).
double springStiffness(const PathLaw& law, double length_m);

/// Partial derivatives of passiveTension at (l, ldot).
struct PathTensionPartials {
  double dT_dl_N_per_m = 0;      ///< dT/dl (N/m)
  double dT_dldot_Ns_per_m = 0;  ///< dT/dldot (N s/m)
};
/// dT/dl and dT/dldot at length l (m) and speed ldot (m/s): for an engaged path whose tension
/// is not clamped, dT/dl = e' (k s + c ldot) + e k (= (2 k s + c ldot) / delta in the toe
/// region, k beyond it and for a cartilage) and dT/dldot = e c; both 0 for a slack wire or a
/// clamped one (T = 0 by the clamp). One-sided at the kinks.
PathTensionPartials passiveTensionPartials(const PathLaw& law, double length_m,
                                           double ldot_m_per_s);

/// The branch of the law a length lies on: a wire's slack (s <= 0), toe (0 < s < delta) or
/// linear part; a cartilage is always Linear.
enum class PathLawRegion { Slack, Toe, Linear };
PathLawRegion pathLawRegion(const PathLaw& law, double length_m);
/// Spring tension (N) of one branch's polynomial at length l (m), continued beyond the
/// branch's interval: 0, k s^2 / delta, or k s (on its own branch it equals springTension
/// up to round-off). For difference quotients that must not straddle a kink (statics' Hessian
/// keeps each path on the branch of the pose it linearises about).
double springTensionOnRegion(const PathLaw& law, double length_m, PathLawRegion region);

/// Smoothed law (file comment) of width w (m, >= 0; 0 = the exact law springTension): spring
/// tension T_w (N) at length l (m); writes dT_w/dl (N/m) if asked.
double smoothedSpringTension(const PathLaw& law, double length_m, double width_m,
                             double* dT_dl_N_per_m = nullptr);
/// Elastic energy (J) of the smoothed law of width w (m, >= 0; 0 = elasticEnergy) at length
/// l (m); its derivative in l is smoothedSpringTension.
double smoothedElasticEnergy(const PathLaw& law, double length_m, double width_m);

/// Gives a wire without a toe region of its own (toe_stretch_m = 0) the toe region
/// toe_stretch_m (m; 0: none); a cartilage or a wire with its own is left as it is.
void applyToeRegion(PathLaw& law, double toe_stretch_m);

}  // namespace somato
