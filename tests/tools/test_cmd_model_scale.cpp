// Tests of tools/cmd_model_scale.cpp: `somato model scale` on a synthetic static TRC (mm) of a
// scaled human53 with Plug-in-Gait labels: the factors it prints and the model it writes (which
// passes `somato model check`), height-only scaling, and bad options and setups.
#include <somato/core/model/model_xml.h>
#include <somato/core/model/scale.h>
#include <somato/core/motion/trc.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <fstream>

namespace somato {
namespace cmd_model_scale_test {

std::string bin() { return test::somatoBinary(); }
std::string human() { return test::modelPath("human53.xml"); }
std::string pigSetup() { return test::modelPath("scale/plug_in_gait.scale.tsv"); }

// Five frames (mm) of `subject` standing with the knees slightly flexed, walking forwards.
void writeStaticTrc(const Model& subject, const std::string& path) {
  const SomatoSystem sys(subject);
  const Topology& topo = sys.topology();
  std::vector<std::string> names;
  for (const Marker& m : subject.markers) names.push_back(m.name);
  MarkerIk ik(sys, names);
  TrcFile trc;
  trc.name = "static.trc";
  trc.data_rate_Hz = trc.camera_rate_Hz = trc.orig_data_rate_Hz = 100;
  trc.marker_names = names;
  const int n = 5;
  trc.orig_num_frames = n;
  trc.frame_numbers.resize(n);
  trc.time_s.resize(n);
  trc.positions.resize(n, 3 * names.size());
  for (int f = 0; f < n; ++f) {
    Eigen::VectorXd c = defaultCoordinates(subject, topo);
    c[topo.findCoordinate("knee_r.rz")] = -0.2;
    c[topo.findCoordinate("knee_l.rz")] = -0.25;
    c[topo.findCoordinate("hip_r.rz")] = 0.15;
    c[topo.findCoordinate("pelvis.px")] = 0.3 + 0.01 * f;
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, c);
    sys.system().realize(s, SimTK::Stage::Position);
    const Eigen::MatrixX3d p = ik.markerPositions(s);
    trc.frame_numbers[f] = f + 1;
    trc.time_s[f] = 0.01 * f;
    for (size_t k = 0; k < names.size(); ++k) trc.positions.block<1, 3>(f, 3 * k) = 1000 * p.row(k);
  }
  writeTrc(trc, path);
}

TEST(CmdModelScale, ScalesToAStaticTrialAndWritesACheckedModel) {
  const Model m = loadModel(human());
  ScaleFactors f;
  for (const Body& b : m.bodies) f[b.name] = Vec3::Constant(1.05);
  f["femur_r"] = f["femur_l"] = Vec3::Constant(1.10);
  const Model subject = scaleModel(m, f);
  const std::string dir = test::tempDir("cmd_model_scale");
  writeStaticTrc(subject, dir + "/static.trc");
  std::string out;
  ASSERT_EQ(test::run(bin() + " model scale --model " + human() + " --static " + dir +
                          "/static.trc --frames 0:4 --setup " + pigSetup() +
                          " --mass 80 --height 1.83 --place-markers all --out " + dir + "/s.xml",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("thigh_r        factor 1.1000"), std::string::npos) << out;
  EXPECT_NE(out.find("pelvis         factor 1.0500"), std::string::npos) << out;
  EXPECT_NE(out.find("RASI-RKNE"), std::string::npos) << out;
  EXPECT_NE(out.find("mass 80.000 kg"), std::string::npos) << out;
  EXPECT_NE(out.find("placed " + std::to_string(m.markers.size()) + " marker(s)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("static frames IK"), std::string::npos) << out;
  ASSERT_EQ(test::run(bin() + " model check " + dir + "/s.xml", &out), 0) << out;
  const Model s = loadModel(dir + "/s.xml");
  EXPECT_NEAR(totalMass(s), 80, 1e-9);
  const Joint& knee = s.joints[s.findJoint("knee_r")];
  const Joint& knee0 = m.joints[m.findJoint("knee_r")];
  EXPECT_NEAR(knee.parent_frame.position_m.norm(), 1.10 * knee0.parent_frame.position_m.norm(),
              1e-4);
}

TEST(CmdModelScale, HeightOnlyAndBadInput) {
  const std::string dir = test::tempDir("cmd_model_scale_bad");
  std::string out;
  ASSERT_EQ(test::run(bin() + " model scale --model " + human() +
                          " --height 1.60 --model-stature 1.741 --mass 60 --out " + dir + "/h.xml",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("height factor 0.9190 on 53 bodies"), std::string::npos) << out;
  EXPECT_NEAR(totalMass(loadModel(dir + "/h.xml")), 60, 1e-9);

  // Usage errors: exit status 2.
  EXPECT_EQ(
      test::run(bin() + " model scale --model " + human() + " --height 1.6 --out " + dir + "/x.xml",
                &out),
      2);
  EXPECT_NE(out.find("--mass KG is required"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " model scale --model " + human() + " --mass 70 --setup " +
                          pigSetup() + " --out " + dir + "/x.xml",
                      &out),
            2);
  EXPECT_NE(out.find("--setup needs --static"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " model scale --model " + human() + " --mass 70 --height 1.7" +
                          " --model-stature 1.7 --place-markers some --out " + dir + "/x.xml",
                      &out),
            2);
  EXPECT_NE(out.find("--place-markers must be"), std::string::npos) << out;

  // A bad setup names its file and line; a height without a stature is an error.
  writeStaticTrc(loadModel(human()), dir + "/static.trc");
  {
    std::ofstream(dir + "/bad.scale.tsv") << "# setup\nmeasurement pelvis RASI-LASI bodies=pelvis\n"
                                             "measurement thigh RASI-RKNE bodies=femur_q\n";
  }
  EXPECT_EQ(test::run(bin() + " model scale --model " + human() + " --static " + dir +
                          "/static.trc --frames 0:9 --mass 70 --out " + dir + "/x.xml",
                      &out),
            2);
  EXPECT_NE(out.find("outside the trial's 5 frames"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " model scale --model " + human() + " --static " + dir +
                          "/static.trc --setup " + dir + "/bad.scale.tsv --mass 70 --out " + dir +
                          "/x.xml",
                      &out),
            1);
  EXPECT_NE(out.find("bad.scale.tsv:3"), std::string::npos) << out;
  EXPECT_NE(out.find("unknown body 'femur_q'"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " model scale --model " + human() + " --static " + dir +
                          "/static.trc --height 1.8 --mass 70 --out " + dir + "/x.xml",
                      &out),
            1);
  EXPECT_NE(out.find("stature"), std::string::npos) << out;
}

}  // namespace cmd_model_scale_test
}  // namespace somato
