// Tests of core/src/paths/path_law.cpp: the path law's derivatives against central differences, its
// continuity at slack and at the toe's end, the smoothed law against the exact one, and a
// cartilage's energy in closed form. Links core alone.
#include <somato/core/paths/path_law.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace somato {
namespace path_law_test {

PathLaw wire(double toe_m) {
  PathLaw w;
  w.stiffness_N_per_m = 2000;
  w.damping_Ns_per_m = 20;
  w.slack_length_m = 0.2;
  w.toe_stretch_m = toe_m;
  return w;
}

PathLaw cartilage() {
  PathLaw c = wire(0);
  c.kind = PathKind::FreeSign;
  c.stiffness_N_per_m = 5e4;
  c.damping_Ns_per_m = 100;
  c.slack_length_m = 0.01;
  return c;
}

// Stretches (m) inside and beyond a 1 mm toe region, away from the kinks.
const std::vector<double> kStretches = {2e-4, 7e-4, 1.3e-3, 0.01};

TEST(PathLaw, TensionPartialsMatchCentralDifferences) {
  for (const PathLaw& law : {wire(1e-3), wire(0), cartilage()}) {
    std::vector<double> stretches = kStretches;
    if (law.freeSign()) stretches.insert(stretches.end(), {-3e-3, -2e-4});
    for (double s : stretches)
      for (double ldot : {0.0, 0.05, -0.005, -0.1}) {  // -0.1 clamps the wires at small stretch
        const double l = law.slack_length_m + s;
        const PathTensionPartials d = passiveTensionPartials(law, l, ldot);
        if (!(passiveTension(law, l, ldot) > 0) && !law.freeSign()) {
          EXPECT_EQ(d.dT_dl_N_per_m, 0.0) << s << " " << ldot;  // clamped: no slope
          EXPECT_EQ(d.dT_dldot_Ns_per_m, 0.0) << s << " " << ldot;
          continue;
        }
        const double h = 1e-8, hv = 1e-6;
        const double fd_l =
            (passiveTension(law, l + h, ldot) - passiveTension(law, l - h, ldot)) / (2 * h);
        const double fd_v =
            (passiveTension(law, l, ldot + hv) - passiveTension(law, l, ldot - hv)) / (2 * hv);
        EXPECT_NEAR(d.dT_dl_N_per_m, fd_l, 1e-6 * (1 + std::abs(fd_l))) << s << " " << ldot;
        EXPECT_NEAR(d.dT_dldot_Ns_per_m, fd_v, 1e-6 * (1 + std::abs(fd_v))) << s << " " << ldot;
        EXPECT_EQ(d.dT_dldot_Ns_per_m, dampingCoefficient(law, l));
      }
  }
  // A slack wire has no slopes at all.
  const PathTensionPartials slack = passiveTensionPartials(wire(1e-3), 0.19, 1.0);
  EXPECT_EQ(slack.dT_dl_N_per_m, 0.0);
  EXPECT_EQ(slack.dT_dldot_Ns_per_m, 0.0);
}

TEST(PathLaw, EnergyDerivativeIsSpringTensionAndStiffnessItsSlope) {
  for (const PathLaw& law : {wire(1e-3), wire(0), cartilage()}) {
    std::vector<double> stretches = kStretches;
    stretches.push_back(law.freeSign() ? -2e-3 : -1e-3);  // compressed / slack
    for (double s : stretches) {
      const double l = law.slack_length_m + s, h = 1e-8;
      const double fd_E = (elasticEnergy(law, l + h) - elasticEnergy(law, l - h)) / (2 * h);
      EXPECT_NEAR(fd_E, springTension(law, l), 1e-6 * (1 + std::abs(fd_E))) << s;
      EXPECT_EQ(springTension(law, l), passiveTension(law, l, 0.0)) << s;
      const double fd_T = (springTension(law, l + h) - springTension(law, l - h)) / (2 * h);
      EXPECT_NEAR(fd_T, springStiffness(law, l), 1e-6 * (1 + std::abs(fd_T))) << s;
    }
  }
}

TEST(PathLaw, ContinuousAtSlackAndAtTheToeEnd) {
  const PathLaw w = wire(1e-3);
  const double l0 = w.slack_length_m, d = w.toe_stretch_m, eps = 1e-12;
  for (double ldot : {0.0, 0.5}) {
    // At slack: 0 on both sides (the damper engages with the spring, no jump of c ldot).
    EXPECT_EQ(passiveTension(w, l0, ldot), 0.0);
    EXPECT_NEAR(passiveTension(w, l0 + eps, ldot), 0.0, 1e-7);
    // At the toe's end: k delta + c ldot from both sides.
    const double at = w.stiffness_N_per_m * d + w.damping_Ns_per_m * ldot;
    EXPECT_NEAR(passiveTension(w, l0 + d - eps, ldot), at, 1e-6);
    EXPECT_NEAR(passiveTension(w, l0 + d + eps, ldot), at, 1e-6);
  }
  // The energy and its slope (the spring tension) are continuous at both ends too.
  EXPECT_NEAR(elasticEnergy(w, l0 + eps), 0.0, 1e-20);
  EXPECT_NEAR(elasticEnergy(w, l0 + d - eps), elasticEnergy(w, l0 + d + eps),
              3 * w.stiffness_N_per_m * d * eps);
  EXPECT_NEAR(elasticEnergy(w, l0 + d), w.stiffness_N_per_m * d * d / 3, 1e-15);
  // Without a toe region the linear law jumps by c ldot at slack.
  EXPECT_NEAR(passiveTension(wire(0), l0 + eps, 0.5), wire(0).damping_Ns_per_m * 0.5, 1e-6);
}

TEST(PathLaw, RegionsAndTheirContinuations) {
  const PathLaw w = wire(1e-3);
  const double l0 = w.slack_length_m;
  EXPECT_EQ(pathLawRegion(w, l0 - 1e-3), PathLawRegion::Slack);
  EXPECT_EQ(pathLawRegion(w, l0), PathLawRegion::Slack);
  EXPECT_EQ(pathLawRegion(w, l0 + 5e-4), PathLawRegion::Toe);
  EXPECT_EQ(pathLawRegion(w, l0 + 2e-3), PathLawRegion::Linear);
  EXPECT_EQ(pathLawRegion(wire(0), l0 + 5e-4), PathLawRegion::Linear);
  EXPECT_EQ(pathLawRegion(cartilage(), 0.0), PathLawRegion::Linear);
  for (double s : {-1e-3, 5e-4, 2e-3}) {  // on its own branch: the law itself
    const double l = l0 + s;
    EXPECT_NEAR(springTensionOnRegion(w, l, pathLawRegion(w, l)), springTension(w, l), 1e-13);
  }
  // Continued past the toe's end: still k s^2 / delta.
  EXPECT_NEAR(springTensionOnRegion(w, l0 + 2e-3, PathLawRegion::Toe), 2000 * 4e-6 / 1e-3, 1e-12);
}

TEST(PathLaw, SmoothedLawIsC1AndTendsToTheExactLaw) {
  const PathLaw w = wire(0);
  const double l0 = w.slack_length_m, k = w.stiffness_N_per_m;
  double previous = 1e300;
  for (double width : {1e-3, 1e-4, 1e-5, 1e-6}) {
    // Away from the blend the laws agree; inside it they differ by at most k w / 4 (at slack).
    double worst_T = 0, worst_E = 0;
    for (int i = -200; i <= 200; ++i) {
      const double l = l0 + 1e-2 * i / 200.0;
      worst_T =
          std::max(worst_T, std::abs(smoothedSpringTension(w, l, width) - springTension(w, l)));
      worst_E =
          std::max(worst_E, std::abs(smoothedElasticEnergy(w, l, width) - elasticEnergy(w, l)));
    }
    EXPECT_LE(worst_T, 0.25 * k * width * (1 + 1e-12)) << width;
    EXPECT_LE(worst_E, k * width * width / 6 + 1e-14) << width;  // 1e-14 J: round-off of E
    EXPECT_NEAR(smoothedSpringTension(w, l0, width), 0.25 * k * width, 1e-9 * k * width);
    EXPECT_LT(worst_T, previous);
    previous = worst_T;
    // C1 at both ends of the blend, and its analytic slope and energy derivative.
    for (double s : {-width, width}) {
      const double e = 1e-6 * width;
      double dm = 0, dp = 0;
      const double tm = smoothedSpringTension(w, l0 + s - e, width, &dm);
      const double tp = smoothedSpringTension(w, l0 + s + e, width, &dp);
      EXPECT_NEAR(tm, tp, 1e-5 * k * width) << width << " " << s;
      EXPECT_NEAR(dm, dp, 1e-5 * k) << width << " " << s;
    }
    for (double f : {-0.5, 0.0, 0.7, 3.0}) {
      const double l = l0 + f * width, h = 1e-3 * width;
      double slope = 0;
      const double t = smoothedSpringTension(w, l, width, &slope);
      const double fd_T =
          (smoothedSpringTension(w, l + h, width) - smoothedSpringTension(w, l - h, width)) /
          (2 * h);
      const double fd_E =
          (smoothedElasticEnergy(w, l + h, width) - smoothedElasticEnergy(w, l - h, width)) /
          (2 * h);
      EXPECT_NEAR(slope, fd_T, 1e-6 * k) << width << " " << f;
      EXPECT_NEAR(t, fd_E, 1e-6 * (1 + std::abs(t))) << width << " " << f;
    }
  }
  // Width 0 is the exact law, the toe region included; a cartilage is never smoothed.
  const PathLaw toe = wire(1e-3);
  for (double s : {-1e-3, 4e-4, 3e-3}) {
    EXPECT_EQ(smoothedSpringTension(toe, l0 + s, 0.0), springTension(toe, l0 + s));
    EXPECT_EQ(smoothedElasticEnergy(toe, l0 + s, 0.0), elasticEnergy(toe, l0 + s));
    const PathLaw c = cartilage();
    EXPECT_EQ(smoothedSpringTension(c, c.slack_length_m + s, 1e-3),
              springTension(c, c.slack_length_m + s));
  }
}

TEST(PathLaw, CartilageEnergyAndPush) {
  const PathLaw c = cartilage();
  const double k = c.stiffness_N_per_m, l0 = c.slack_length_m;
  for (double s : {-2e-3, -1e-4, 0.0, 1e-4, 2e-3}) {
    EXPECT_NEAR(elasticEnergy(c, l0 + s), 0.5 * k * s * s, 1e-15) << s;
    EXPECT_NEAR(springTension(c, l0 + s), k * s, 1e-12) << s;
  }
  EXPECT_LT(passiveTension(c, l0 - 1e-3, 0.0), 0.0);  // compressed: pushes
  EXPECT_NEAR(passiveTension(c, l0 - 1e-3, -0.1), -k * 1e-3 - c.damping_Ns_per_m * 0.1, 1e-9);
  EXPECT_EQ(dampingCoefficient(c, l0 - 1e-3), c.damping_Ns_per_m);
  PathLaw toe = c;  // a cartilage ignores a toe region
  toe.toe_stretch_m = 1e-3;
  EXPECT_EQ(passiveTension(toe, l0 + 5e-4, 0.1), passiveTension(c, l0 + 5e-4, 0.1));
  EXPECT_EQ(elasticEnergy(toe, l0 + 5e-4), elasticEnergy(c, l0 + 5e-4));
}

TEST(PathLaw, ApplyToeRegionOnlyToWiresWithoutOne) {
  PathLaw w = wire(0), own = wire(2e-3), c = cartilage();
  applyToeRegion(w, 1e-3);
  applyToeRegion(own, 1e-3);
  applyToeRegion(c, 1e-3);
  EXPECT_EQ(w.toe_stretch_m, 1e-3);
  EXPECT_EQ(own.toe_stretch_m, 2e-3);
  EXPECT_EQ(c.toe_stretch_m, 0.0);
  PathLaw none = wire(0);
  applyToeRegion(none, 0.0);
  EXPECT_EQ(none.toe_stretch_m, 0.0);
}

TEST(PathLaw, LawAtLengthGivesThePassiveTension) {
  for (const PathLaw& law : {wire(1e-3), wire(0), cartilage()})
    for (double s : {-1e-3, 0.0, 3e-4, 5e-3})
      for (double ldot : {-1.0, 0.0, 0.3}) {
        const double l = law.slack_length_m + s;
        const PathLawAtLength at = pathLawAt(law, l);
        EXPECT_EQ(at.tension(ldot), passiveTension(law, l, ldot));
        EXPECT_EQ(at.spring_N, springTension(law, l));
        EXPECT_EQ(at.engaged, law.freeSign() || s > 0);
        if (!law.freeSign()) {
          EXPECT_GE(at.tension(ldot), 0.0);
        }
      }
}

}  // namespace path_law_test
}  // namespace somato
