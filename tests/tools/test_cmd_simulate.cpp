// `somato simulate`: runs the built binary on a small model and on bad input.
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/simulation/simulation.h>

#include <cmath>

#include "test_support.h"

namespace somato {
namespace cmd_simulate_test {

using test::run;

TEST(CmdSimulate, WritesTrajectoryTensionsLengthsEnergy) {
  const std::string dir = test::tempDir("cmd_simulate_leg");
  std::string out;
  const int rc = run(test::somatoBinary() + " simulate --model " +
                         test::modelPath("leg_cartilage.xml") + " --duration 0.2 --out " + dir,
                     &out);
  ASSERT_EQ(rc, 0) << out;
  const Table states = readSto(dir + "/states.sto"), tensions = readSto(dir + "/tensions.sto");
  const Table lengths = readSto(dir + "/lengths.sto"), energy = readSto(dir + "/energy.sto");
  EXPECT_EQ(states.rows(), 21);
  EXPECT_NEAR(states.time_s[20], 0.2, 1e-12);
  EXPECT_GE(states.findColumn("knee.rx"), 0);
  EXPECT_GE(states.findColumn("knee.wx"), 0);
  EXPECT_GE(tensions.findColumn("knee_medial"), 0);
  EXPECT_EQ(lengths.rows(), 21);
  // The leg falls: the hip's rotation changes; the energy budget closes.
  const int e = energy.findColumn("total_J");
  ASSERT_GE(e, 0);
  EXPECT_NEAR(energy.data(20, e), energy.data(0, e), 1e-5 * std::abs(energy.data(0, e)));
  EXPECT_GT(energy.data(20, energy.findColumn("kinetic_J")), 0);
}

/// What `somato simulate` wrote (leg_cartilage, 0.2 s, dampers off, so T = the spring law)
/// against the toe law with `delta` (m; 0 = the linear law) of the model's resolved wire
/// parameters at the written lengths.
struct ToeLawCheck {
  double worst = 0;    ///< max |T - law(delta)| (N)
  double largest = 0;  ///< max |T| (N)
  int in_toe = 0;      ///< wire samples with 0 < s < delta_other carrying tension
  double gap = 0;      ///< max |T - law(delta_other)| over those samples (N)
  double drift = 0;    ///< energy budget: |total(end) - total(0)| / |total(0)|
};
ToeLawCheck checkToeLaw(const std::string& toe_args, double delta, double delta_other) {
  const std::string dir = test::tempDir("cmd_simulate_toe");
  const std::string model = test::modelPath("leg_cartilage.xml");
  std::string out;
  const int rc = run(test::somatoBinary() + " simulate --model " + model +
                         " --duration 0.2 --no-dampers " + toe_args + " --out " + dir,
                     &out);
  EXPECT_EQ(rc, 0) << out;
  const Table tensions = readSto(dir + "/tensions.sto"), lengths = readSto(dir + "/lengths.sto");
  const Table energy = readSto(dir + "/energy.sto");
  SimulationOptions opt;
  opt.forces.dampers = false;  // the parameters as resolved, without the toe region
  opt.forces.toe_stretch_m = 0;
  const SimulationModel sim(loadModel(model), opt);
  const std::vector<PathForceParameters>& params = sim.forces().parameters();
  EXPECT_EQ(params.size(), tensions.labels.size());
  ToeLawCheck c;
  for (int i = 0; i < tensions.rows(); ++i)
    for (size_t j = 0; j < params.size() && j < tensions.labels.size(); ++j) {
      EXPECT_EQ(params[j].toe_stretch_m, 0.0);
      PathForceParameters p = params[j], q = params[j];
      if (!p.freeSign()) {
        p.toe_stretch_m = delta;
        q.toe_stretch_m = delta_other;
      }
      const double l = lengths.data(i, j), t = tensions.data(i, j);
      c.worst = std::max(c.worst, std::abs(t - springTension(p, l)));
      c.largest = std::max(c.largest, std::abs(t));
      const double s = l - p.slack_length_m;
      if (!p.freeSign() && s > 0 && s < std::max(delta, delta_other) && t > 1e-3) {
        ++c.in_toe;
        c.gap = std::max(c.gap, std::abs(springTension(q, l) - t));
      }
    }
  const int e = energy.findColumn("total_J");
  EXPECT_GE(e, 0);
  if (e >= 0)
    c.drift = std::abs(energy.data(energy.rows() - 1, e) - energy.data(0, e)) /
              std::abs(energy.data(0, e));
  return c;
}

// --toe-stretch: the written tensions follow the toe law T = min(1, s/delta) k s (dampers off,
// so no c ldot term) at the written lengths, some frame has a wire inside the toe (where the
// linear law k s would differ), and the energy budget stays closed (the elastic energy is the
// toe law's integral).
TEST(CmdSimulate, ToeStretch) {
  const ToeLawCheck c = checkToeLaw("--toe-stretch 0.01", 0.01, 0.0);
  std::printf(
      "toe 1 cm: |T - toe law| <= %.3g N (largest %.3g N); %d wire samples in the toe, "
      "linear law off by up to %.3g N\n",
      c.worst, c.largest, c.in_toe, c.gap);
  EXPECT_GT(c.largest, 0.1);  // measured 0.73 N (wires inside the toe carry little)
  EXPECT_LT(c.worst, 1e-9 * c.largest);
  EXPECT_GT(c.in_toe, 0);
  EXPECT_GT(c.gap, 1e3 * c.worst + 1e-6);
  EXPECT_LT(c.drift, 1e-5);
  std::string out;
  const std::string dir = test::tempDir("cmd_simulate_toe");
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + test::modelPath("leg_cartilage.xml") +
                    " --duration 0.1 --toe-stretch -0.001 --out " + dir,
                &out),
            2);
  EXPECT_NE(out.find("--toe-stretch must be >= 0 m"), std::string::npos) << out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --help", &out), 0);
  EXPECT_NE(out.find("--toe-stretch M"), std::string::npos) << out;
}

// Without --toe-stretch the default 1 mm toe region is used; --toe-stretch 0 is the linear law
// (and differs from the default where a wire is within 1 mm of slack).
TEST(CmdSimulate, ToeStretchZeroIsTheLinearLaw) {
  const ToeLawCheck def = checkToeLaw("", 1e-3, 0.0);
  const ToeLawCheck lin = checkToeLaw("--toe-stretch 0", 0.0, 1e-3);
  std::printf(
      "default: |T - 1 mm toe law| <= %.3g N; --toe-stretch 0: |T - linear law| <= %.3g N, "
      "%d samples within 1 mm of slack, 1 mm law off by up to %.3g N\n",
      def.worst, lin.worst, lin.in_toe, lin.gap);
  EXPECT_LT(def.worst, 1e-9 * def.largest);
  EXPECT_LT(lin.worst, 1e-9 * lin.largest);
  EXPECT_GT(lin.in_toe, 0);
  EXPECT_GT(lin.gap, 1e3 * lin.worst + 1e-6);
  EXPECT_LT(def.drift, 1e-5);
  EXPECT_LT(lin.drift, 1e-5);
}

TEST(CmdSimulate, BadInput) {
  const std::string dir = test::tempDir("cmd_simulate_bad");
  std::string out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + test::modelPath("arm_biceps.xml") +
                    " --fix hed --duration 0.1 --out " + dir,
                &out),
            1);
  EXPECT_NE(out.find("'hed' is not a body"), std::string::npos) << out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + test::modelPath("arm_biceps.xml") +
                    " --duration 0.1 --integrator euler --out " + dir,
                &out),
            2);
  EXPECT_NE(out.find("unknown integrator 'euler'"), std::string::npos) << out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + test::modelPath("arm_biceps.xml") +
                    " --duration -1 --out " + dir,
                &out),
            2);
  EXPECT_NE(out.find("--duration"), std::string::npos) << out;
  EXPECT_EQ(
      run(test::somatoBinary() + " simulate --model nothere.xml --duration 1 --out " + dir, &out),
      1);
  EXPECT_NE(out.find("nothere.xml"), std::string::npos) << out;
}

}  // namespace cmd_simulate_test
}  // namespace somato
