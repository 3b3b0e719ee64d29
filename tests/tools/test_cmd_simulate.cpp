// `somato simulate`: runs the built binary on a small model and on bad input.
#include <somato/core/model_xml.h>
#include <somato/core/table.h>
#include <somato/plugin/simulation.h>

#include <cmath>

#include "test_support.h"

namespace somato {
namespace {

using test::run;

TEST(CmdSimulate, WritesTrajectoryTensionsLengthsEnergy) {
  const std::string dir = test::tempDir("cmd_simulate_leg");
  std::string out;
  const int rc = run(test::somatoBinary() + " simulate --model " + test::modelPath("leg_cartilage.xml") +
                         " --duration 0.2 --out " + dir, &out);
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

// --toe-stretch: the written tensions follow the toe law T = min(1, s/delta) k s (dampers off,
// so no c ldot term) of the model's resolved wire parameters at the written lengths, some
// frame has a wire inside the toe (where the linear law k s would differ), and the energy
// budget stays closed (the elastic energy is the toe law's integral).
TEST(CmdSimulate, ToeStretch) {
  const std::string dir = test::tempDir("cmd_simulate_toe");
  const std::string model = test::modelPath("leg_cartilage.xml");
  const double delta = 0.01;
  std::string out;
  const int rc = run(test::somatoBinary() + " simulate --model " + model +
                         " --duration 0.2 --no-dampers --toe-stretch 0.01 --out " + dir, &out);
  ASSERT_EQ(rc, 0) << out;
  const Table tensions = readSto(dir + "/tensions.sto"), lengths = readSto(dir + "/lengths.sto");
  const Table energy = readSto(dir + "/energy.sto");
  SimulationOptions opt;
  opt.forces.dampers = false;  // the parameters as resolved, without the toe region
  opt.forces.toe_stretch_m = 0;
  const Simulation sim(loadModel(model), opt);
  const std::vector<PathForceParameters>& params = sim.forces().parameters();
  ASSERT_EQ(params.size(), tensions.labels.size());
  double worst = 0, largest = 0, toe_gap = 0;
  int in_toe = 0;
  for (int i = 0; i < tensions.rows(); ++i)
    for (size_t j = 0; j < params.size(); ++j) {
      PathForceParameters p = params[j];
      ASSERT_EQ(p.toe_stretch_m, 0.0);
      if (!p.is_cartilage) p.toe_stretch_m = delta;
      const double l = lengths.data(i, j), t = tensions.data(i, j);
      const double expected = springTension(p, l);
      worst = std::max(worst, std::abs(t - expected));
      largest = std::max(largest, std::abs(t));
      const double s = l - p.slack_length_m;
      if (!p.is_cartilage && s > 0 && s < delta && t > 1e-3) {
        ++in_toe;
        toe_gap = std::max(toe_gap, std::abs(springTension(params[j], l) - t));
      }
    }
  std::printf("toe 1 cm: |T - toe law| <= %.3g N (largest %.3g N); %d wire samples in the toe, "
              "linear law off by up to %.3g N\n", worst, largest, in_toe, toe_gap);
  EXPECT_GT(largest, 0.1);  // measured 0.73 N (wires inside the toe carry little)
  EXPECT_LT(worst, 1e-9 * largest);
  EXPECT_GT(in_toe, 0);
  EXPECT_GT(toe_gap, 1e3 * worst + 1e-6);
  const int e = energy.findColumn("total_J");
  ASSERT_GE(e, 0);
  const int last = energy.rows() - 1;
  EXPECT_NEAR(energy.data(last, e), energy.data(0, e), 1e-5 * std::abs(energy.data(0, e)));
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + model +
                    " --duration 0.1 --toe-stretch -0.001 --out " + dir, &out), 2);
  EXPECT_NE(out.find("--toe-stretch must be >= 0 m"), std::string::npos) << out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --help", &out), 0);
  EXPECT_NE(out.find("--toe-stretch M"), std::string::npos) << out;
}

TEST(CmdSimulate, BadInput) {
  const std::string dir = test::tempDir("cmd_simulate_bad");
  std::string out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + test::modelPath("arm_biceps.xml") +
                    " --fix hed --duration 0.1 --out " + dir, &out), 1);
  EXPECT_NE(out.find("'hed' is not a body"), std::string::npos) << out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + test::modelPath("arm_biceps.xml") +
                    " --duration 0.1 --integrator euler --out " + dir, &out), 2);
  EXPECT_NE(out.find("unknown integrator 'euler'"), std::string::npos) << out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model " + test::modelPath("arm_biceps.xml") +
                    " --duration -1 --out " + dir, &out), 2);
  EXPECT_NE(out.find("--duration"), std::string::npos) << out;
  EXPECT_EQ(run(test::somatoBinary() + " simulate --model nothere.xml --duration 1 --out " + dir, &out), 1);
  EXPECT_NE(out.find("nothere.xml"), std::string::npos) << out;
}

}  // namespace
}  // namespace somato
