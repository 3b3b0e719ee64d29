// The muscle-tension feedback controller (plugin/simulation/controller.h): tracks desired tensions
// by computing the active input; tensions are measured independently from the recorded states.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/simulation/controller.h>

#include <cmath>

#include "test_support.h"

namespace somato {
namespace controller_test {

TEST(Controller, TracksConstantAndVaryingTensions) {
  SimulationOptions opt;
  opt.report_interval_s = 0.002;
  Simulation sim(loadModel(test::modelPath("arm_biceps.xml")), opt);
  const Model& m = sim.system().model();
  const int bra = m.findWire("brachialis"), tri = m.findWire("triceps_lateral_head");
  MuscleTensionController ctl(sim);
  ctl.setDesiredTension(bra, 80.0);
  ctl.setDesiredTension(tri, [](double t) { return 40.0 + 10.0 * std::sin(6.0 * t); });
  sim.setControl(ctl.asControl());
  SimulationRecord rec;
  const SimulationReport st = sim.run(0.3, rec);
  ASSERT_TRUE(st.status.ok()) << st.status.message;
  // The recorded tension at the end of each control interval against the target at its start:
  // the error is what the passive tension changed within one interval.
  double worst_bra = 0, worst_tri = 0;
  for (size_t k = 1; k < rec.time_s.size(); ++k) {
    const double t_prev = rec.time_s[k - 1];
    worst_bra = std::max(worst_bra, std::abs(rec.tensions_N[k][bra] - 80.0));
    worst_tri =
        std::max(worst_tri, std::abs(rec.tensions_N[k][tri] - ctl.desiredTension(tri, t_prev)));
  }
  std::printf("worst tracking error: brachialis %.3g N, triceps lateral %.3g N\n", worst_bra,
              worst_tri);
  EXPECT_LT(worst_bra, 0.8);  // 1 % of 80 N
  EXPECT_LT(worst_tri, 1.0);  // the target moves up to 0.12 N per interval
  // The tensions were tracked while the elbow moved (flexes, then extends as the triceps
  // target rises): the passive parts changed and the controller compensated.
  const int elbow = sim.system().topology().findCoordinate("elbow.angle");
  double swing = 0;
  for (const auto& c : rec.coordinates) swing = std::max(swing, std::abs(c[elbow]));
  EXPECT_GT(swing, 0.04);
  // Active input + passive = measured; active >= 0.
  EXPECT_GE(sim.forces().activeTensions(sim.state())[bra], 0.0);
}

TEST(Controller, PartialGainConvergesGeometrically) {
  SimulationOptions opt;
  opt.report_interval_s = 0.001;
  Simulation sim(loadModel(test::modelPath("arm_biceps.xml")), opt);
  const int bra = sim.system().model().findWire("brachialis");
  MuscleTensionController ctl(sim, 0.5);
  ctl.setDesiredTension(bra, 40.0);
  sim.setControl(ctl.asControl());
  SimulationRecord rec;
  ASSERT_TRUE(sim.run(0.01, rec).status.ok());
  // After k updates with gain 1/2 the error is about 40 / 2^k (plus the passive drift).
  EXPECT_NEAR(rec.tensions_N[1][bra], 20.0, 0.5);
  EXPECT_NEAR(rec.tensions_N[2][bra], 30.0, 0.5);
  EXPECT_NEAR(rec.tensions_N.back()[bra], 40.0, 0.5);
}

TEST(Controller, BadTargets) {
  Simulation sim(loadModel(test::modelPath("arm_biceps.xml")));
  MuscleTensionController ctl(sim);
  const Model& m = sim.system().model();
  EXPECT_THROW(ctl.setDesiredTension(m.findWire("biceps_tendon"), 10.0), std::invalid_argument);
  try {
    ctl.setDesiredTension(m.findWire("brachialis"), std::nan(""));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("brachialis"), std::string::npos);
  }
  EXPECT_THROW(MuscleTensionController(sim, 0.0), std::invalid_argument);
  // A target that turns NaN mid-run stops the run with the muscle and the time named.
  ctl.setDesiredTension(m.findWire("brachialis"),
                        [](double t) { return t > 0.02 ? std::nan("") : 5.0; });
  sim.setControl(ctl.asControl());
  SimulationRecord rec;
  const SimulationReport st = sim.run(0.1, rec);
  EXPECT_FALSE(st.status.ok());
  EXPECT_NE(st.status.message.find("brachialis"), std::string::npos) << st.status.message;
  EXPECT_EQ(rec.time_s.size(), 4u);  // 0, 0.01, 0.02, 0.03 (the NaN appears at t = 0.03)
}

}  // namespace controller_test
}  // namespace somato
