// The path law (see path_law.h).
#include <somato/core/paths/path_law.h>

namespace somato {

namespace {
/// Engagement of a wire at stretch s > 0: min(1, s / delta), 1 without a toe region.
double engagement(const PathLaw& law, double s) {
  return law.toe_stretch_m > 0 && s < law.toe_stretch_m ? s / law.toe_stretch_m : 1.0;
}
}  // namespace

PathLawAtLength pathLawAt(const PathLaw& law, double l) {
  PathLawAtLength at;
  at.pull_only = !law.freeSign();
  const double s = l - law.slack_length_m;
  if (law.freeSign()) {
    at.spring_N = law.stiffness_N_per_m * s;
    at.damping_Ns_per_m = law.damping_Ns_per_m;
    at.engaged = true;
    return at;
  }
  if (!(s > 0)) return at;  // slack (or NaN): no force
  const double e = engagement(law, s);
  at.spring_N = e * law.stiffness_N_per_m * s;
  at.damping_Ns_per_m = e * law.damping_Ns_per_m;
  at.engaged = true;
  return at;
}

double springTension(const PathLaw& law, double l) { return pathLawAt(law, l).spring_N; }

double dampingCoefficient(const PathLaw& law, double l) {
  return pathLawAt(law, l).damping_Ns_per_m;
}

double passiveTension(const PathLaw& law, double l, double ldot) {
  return pathLawAt(law, l).tension(ldot);
}

double elasticEnergy(const PathLaw& law, double l) {
  double s = l - law.slack_length_m;
  if (!law.freeSign() && s < 0) s = 0;
  const double k = law.stiffness_N_per_m, d = law.toe_stretch_m;
  if (!law.freeSign() && d > 0) {  // integral of k x^2/d up to d, then of k x
    if (s < d) return k * s * s * s / (3 * d);
    return k * d * d / 3 + 0.5 * k * (s * s - d * d);
  }
  return 0.5 * k * s * s;
}

double springStiffness(const PathLaw& law, double l) {
  const double s = l - law.slack_length_m;
  if (!law.freeSign() && !(s > 0)) return 0.0;
  const bool toe = !law.freeSign() && law.toe_stretch_m > 0 && s < law.toe_stretch_m;
  return law.stiffness_N_per_m * (toe ? 2 * s / law.toe_stretch_m : 1.0);
}

PathTensionPartials passiveTensionPartials(const PathLaw& law, double l, double ldot) {
  PathTensionPartials d;
  const PathLawAtLength at = pathLawAt(law, l);
  if (!at.engaged) return d;
  const double t = at.spring_N + at.damping_Ns_per_m * ldot;
  if (at.pull_only && !(t > 0)) return d;  // clamped at 0
  const double s = l - law.slack_length_m;
  const bool toe = !law.freeSign() && law.toe_stretch_m > 0 && s < law.toe_stretch_m;
  // T = e (k s + c ldot): dT/dl = e' (k s + c ldot) + e k, e' = 1/delta in the toe region.
  d.dT_dl_N_per_m =
      toe ? (2 * law.stiffness_N_per_m * s + law.damping_Ns_per_m * ldot) / law.toe_stretch_m
          : law.stiffness_N_per_m;
  d.dT_dldot_Ns_per_m = at.damping_Ns_per_m;
  return d;
}

PathLawRegion pathLawRegion(const PathLaw& law, double l) {
  if (law.freeSign()) return PathLawRegion::Linear;
  const double s = l - law.slack_length_m;
  if (!(s > 0)) return PathLawRegion::Slack;
  return law.toe_stretch_m > 0 && s < law.toe_stretch_m ? PathLawRegion::Toe
                                                        : PathLawRegion::Linear;
}

double springTensionOnRegion(const PathLaw& law, double l, PathLawRegion region) {
  const double s = l - law.slack_length_m;
  switch (region) {
    case PathLawRegion::Slack:
      return 0.0;
    case PathLawRegion::Toe:
      return law.stiffness_N_per_m * s * s / law.toe_stretch_m;
    case PathLawRegion::Linear:
      break;
  }
  return law.stiffness_N_per_m * s;
}

double smoothedSpringTension(const PathLaw& law, double l, double w, double* dT_dl) {
  if (law.freeSign() || !(w > 0)) {
    if (dT_dl) *dT_dl = springStiffness(law, l);
    return springTension(law, l);
  }
  const double k = law.stiffness_N_per_m, s = l - law.slack_length_m;
  if (s <= -w) {
    if (dT_dl) *dT_dl = 0;
    return 0;
  }
  if (s < w) {  // the C1 blend k (s + w)^2 / (4 w)
    if (dT_dl) *dT_dl = k * (s + w) / (2 * w);
    return k * (s + w) * (s + w) / (4 * w);
  }
  if (dT_dl) *dT_dl = k;
  return k * s;
}

double smoothedElasticEnergy(const PathLaw& law, double l, double w) {
  if (law.freeSign() || !(w > 0)) return elasticEnergy(law, l);
  const double k = law.stiffness_N_per_m, s = l - law.slack_length_m;
  if (s <= -w) return 0;
  if (s < w) return k * (s + w) * (s + w) * (s + w) / (12 * w);
  return k * (0.5 * s * s + w * w / 6);
}

void applyToeRegion(PathLaw& law, double toe_stretch_m) {
  if (!(toe_stretch_m > 0)) return;
  if (!law.freeSign() && !(law.toe_stretch_m > 0)) law.toe_stretch_m = toe_stretch_m;
}

}  // namespace somato
