// Tests of the external-load options of `somato inverse-dynamics` (plugin/analysis/analysis.h,
// tools/cmd_inverse_dynamics.cpp): OpenSim ExternalLoads .xml + GRF .mot with a body map and a
// load expressed in a moving body, C3D force platforms, and bad inputs.
//
// Physics: a two-legged model standing still whose ground reaction (split over both feet,
// with shear and free moments that cancel) balances its weight about its centre of mass.
// Its free-joint residual must vanish and its joint torques must equal the statics oracle
//   tau = -sum_b J_com,b^T m_b g - sum_loads (J_p^T F + J_w^T T)
// built from Simbody's station and frame Jacobians (not the inverse dynamics code path).
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/external_loads.h>
#include <somato/plugin/system/system.h>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "legs_model.h"
#include "test_support.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace somato {
namespace cmd_id_external_loads_test {

std::string bin() { return test::somatoBinary(); }

/// A fixed, non-trivial standing pose (pose coordinates by name).
Eigen::VectorXd standingPose(const Topology& topo) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(topo.ncoord);
  const std::vector<std::pair<std::string, double>> v = {
      {"root.px", 0.3},        {"root.py", 0.88},      {"root.pz", -0.1},  {"root.rx", 0.05},
      {"root.ry", 0.3},        {"root.rz", -0.08},     {"hip_r.rz", 0.35}, {"hip_r.rx", -0.1},
      {"knee_r.angle", -0.5},  {"ankle_r.angle", 0.2}, {"hip_l.rz", -0.2}, {"hip_l.ry", 0.15},
      {"knee_l.angle", -0.15}, {"ankle_l.angle", 0.3}};
  for (const auto& [name, x] : v) {
    int k = -1;
    for (int i = 0; i < topo.ncoord; ++i)
      if (topo.coordinate_names[i] == name) k = i;
    EXPECT_GE(k, 0) << name;
    if (k >= 0) q[k] = x;
  }
  return q;
}

Eigen::Vector3d toE(const SimTK::Vec3& v) { return {v[0], v[1], v[2]}; }
SimTK::Vec3 toS(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }

/// Writes the motion (constant pose, 0..duration at rate) and returns the system's state.
void writeStandingMotion(const SomatoSystem& sys, const std::string& path, double duration,
                         double rate) {
  const Topology& topo = sys.topology();
  const Eigen::VectorXd q = standingPose(topo);
  const int n = static_cast<int>(std::lround(duration * rate)) + 1;
  Eigen::VectorXd t(n);
  Eigen::MatrixXd Q(n, topo.ncoord);
  for (int k = 0; k < n; ++k) {
    t[k] = k / rate;
    Q.row(k) = q.transpose();
  }
  writeSto(makeTable("standing", topo.coordinate_names, t, Q), path);
}

const char* kLoadsXml = R"(<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="30000">
  <ExternalLoads name="standing">
    <objects>
      <ExternalForce name="right">
        <isDisabled>false</isDisabled>
        <applied_to_body>calcn_r</applied_to_body>
        <force_expressed_in_body>ground</force_expressed_in_body>
        <point_expressed_in_body>ground</point_expressed_in_body>
        <force_identifier>ground_force_v</force_identifier>
        <point_identifier>ground_force_p</point_identifier>
        <torque_identifier>ground_torque_</torque_identifier>
      </ExternalForce>
      <ExternalForce name="left">
        <applied_to_body>calcn_l</applied_to_body>
        <force_expressed_in_body>calcn_l</force_expressed_in_body>
        <point_expressed_in_body>calcn_l</point_expressed_in_body>
        <force_identifier>1_ground_force_v</force_identifier>
        <point_identifier>1_ground_force_p</point_identifier>
        <torque_identifier>1_ground_torque_</torque_identifier>
      </ExternalForce>
    </objects>
    <datafile>grf.mot</datafile>
  </ExternalLoads>
</OpenSimDocument>
)";

struct Standing {
  std::string dir;
  double weight = 0;
  Eigen::VectorXd oracle;  // static tau with the loads of frame `oracle_time`
  double oracle_time = 0.37;
};

/// Writes model, motion (100 Hz, 1 s), GRF .mot (1 kHz, 0..grf_end) and loads XML into dir.
/// The loads at time t: right foot 60 % of the weight plus shear -s(t), left foot 40 % plus
/// s(t) and a free moment, expressed in the left foot's frame; the right torque closes the
/// moment balance about the centre of mass.
Standing makeStanding(const std::string& name, double grf_end = 1.0) {
  Standing st;
  st.dir = test::tempDir(name);
  std::ofstream(st.dir + "/stander.xml") << test::kTwoLegsXml;
  std::ofstream(st.dir + "/loads.xml") << kLoadsXml;
  SomatoSystem sys(parseModel(test::kTwoLegsXml, "stander.xml"));
  const Topology& topo = sys.topology();
  writeStandingMotion(sys, st.dir + "/q.sto", 1.0, 100.0);
  SimTK::State s = sys.makeDefaultState();
  sys.setCoordinates(s, standingPose(topo));
  sys.system().realize(s, SimTK::Stage::Velocity);
  const Model& m = sys.model();
  const Eigen::Vector3d g = m.gravity_m_per_s2;
  double M = 0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Body& b : m.bodies) {
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(topo.findLink(b.name));
    M += b.mass_kg;
    c += b.mass_kg * toE(mb.findStationLocationInGround(s, toS(b.com_B_m)));
  }
  c /= M;
  st.weight = M * g.norm();
  const SimTK::MobilizedBody& fr = sys.mobilizedBody(topo.findLink("foot_r"));
  const SimTK::MobilizedBody& fl = sys.mobilizedBody(topo.findLink("foot_l"));
  Eigen::Vector3d pr = toE(fr.getBodyOriginLocation(s)), pl = toE(fl.getBodyOriginLocation(s));
  pr.y() = pl.y() = 0.01;  // on the floor below each foot
  pr.x() += 0.04;
  Eigen::Matrix3d R_GL;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R_GL(i, j) = fl.getBodyRotation(s)[i][j];
  const Eigen::Vector3d ol = toE(fl.getBodyOriginLocation(s));
  auto loadsAt = [&](double t, Eigen::Vector3d& Fr, Eigen::Vector3d& Tr, Eigen::Vector3d& Fl,
                     Eigen::Vector3d& Tl) {
    const Eigen::Vector3d shear(20 * std::sin(2 * M_PI * t), 0, 10 * std::cos(2 * M_PI * 1.5 * t));
    Fr = -0.6 * M * g - shear;
    Fl = -0.4 * M * g + shear;
    Tl = Eigen::Vector3d(0, 3 + std::sin(4 * t), 0);
    Tr = -((pr - c).cross(Fr) + (pl - c).cross(Fl) + Tl);
  };
  {
    std::ofstream f(st.dir + "/grf.mot");
    f.precision(17);
    const int n = static_cast<int>(std::lround(grf_end * 1000)) + 1;
    f << "grf.mot\nversion=1\nnRows=" << n << "\nnColumns=19\ninDegrees=yes\nendheader\ntime";
    for (const char* p : {"", "1_"})
      for (const char* q : {"ground_force_vx", "ground_force_vy", "ground_force_vz",
                            "ground_force_px", "ground_force_py", "ground_force_pz",
                            "ground_torque_x", "ground_torque_y", "ground_torque_z"})
        f << "\t" << p << q;
    f << "\n";
    for (int k = 0; k < n; ++k) {
      const double t = k / 1000.0;
      Eigen::Vector3d Fr, Tr, Fl, Tl;
      loadsAt(t, Fr, Tr, Fl, Tl);
      const Eigen::Vector3d Fl_B = R_GL.transpose() * Fl, pl_B = R_GL.transpose() * (pl - ol),
                            Tl_B = R_GL.transpose() * Tl;
      f << t;
      const Eigen::Vector3d cols[6] = {Fr, pr, Tr, Fl_B, pl_B, Tl_B};
      for (const Eigen::Vector3d& v : cols) f << "\t" << v[0] << "\t" << v[1] << "\t" << v[2];
      f << "\n";
    }
  }
  // Statics oracle at oracle_time.
  const SimTK::SimbodyMatterSubsystem& matter = sys.matter();
  st.oracle = Eigen::VectorXd::Zero(topo.ndof);
  SimTK::Matrix J;
  auto addForce = [&](const SimTK::MobilizedBody& mb, const Eigen::Vector3d& p_G,
                      const Eigen::Vector3d& F) {
    const SimTK::Vec3 p_B = mb.findStationAtGroundPoint(s, toS(p_G));
    matter.calcStationJacobian(s, mb.getMobilizedBodyIndex(), p_B, J);
    for (int d = 0; d < topo.ndof; ++d)
      st.oracle[d] -= J(0, d) * F[0] + J(1, d) * F[1] + J(2, d) * F[2];
  };
  auto addTorque = [&](const SimTK::MobilizedBody& mb, const Eigen::Vector3d& T) {
    matter.calcFrameJacobian(s, mb.getMobilizedBodyIndex(), SimTK::Vec3(0), J);
    for (int d = 0; d < topo.ndof; ++d)
      st.oracle[d] -= J(0, d) * T[0] + J(1, d) * T[1] + J(2, d) * T[2];
  };
  for (const Body& b : m.bodies) {
    const SimTK::MobilizedBody& mb = sys.mobilizedBody(topo.findLink(b.name));
    addForce(mb, toE(mb.findStationLocationInGround(s, toS(b.com_B_m))), b.mass_kg * g);
  }
  Eigen::Vector3d Fr, Tr, Fl, Tl;
  loadsAt(st.oracle_time, Fr, Tr, Fl, Tl);
  addForce(fr, pr, Fr);
  addTorque(fr, Tr);
  addForce(fl, pl, Fl);
  addTorque(fl, Tl);
  return st;
}

int row(const Table& t, double time) {
  for (int k = 0; k < t.rows(); ++k)
    if (std::abs(t.time_s[k] - time) < 1e-9) return k;
  ADD_FAILURE() << "no row at " << time;
  return 0;
}

TEST(CmdIdExternalLoads, StandingStillWithOpenSimLoadsHasZeroResidualAndStaticTorques) {
  const Standing st = makeStanding("cmd_id_xl_standing");
  const std::string d = st.dir;
  std::string out;
  const std::string base =
      bin() + " inverse-dynamics --model " + d + "/stander.xml --motion " + d + "/q.sto";
  ASSERT_EQ(test::run(base + " --external-loads " + d +
                          "/loads.xml --body-map calcn_r=foot_r,calcn_l=foot_l --out " + d + "/id",
                      &out),
            0)
      << out;
  ASSERT_EQ(test::run(base + " --out " + d + "/none", &out), 0) << out;
  const Table tau = readSto(d + "/id/tau.sto"), res = readSto(d + "/id/residuals.sto"),
              res0 = readSto(d + "/none/residuals.sto"), loads = readSto(d + "/id/loads.sto");
  ASSERT_EQ(tau.rows(), 101);
  ASSERT_EQ(res.labels.size(), 6u);
  // Without the loads the free joint carries the weight; with them, nothing.
  EXPECT_NEAR(res0.data.row(50).norm(), st.weight, 0.5 * st.weight);
  const double resid = res.data.cwiseAbs().maxCoeff();
  EXPECT_LT(resid, 1e-6 * st.weight)
      << "largest free-joint residual " << resid << " (weight " << st.weight << " N)";
  // Joint torques: the statics oracle at t = 0.37 s (a GRF sample, loads time-varying).
  const Eigen::VectorXd t = tau.data.row(row(tau, st.oracle_time)).transpose();
  const double scale = st.oracle.cwiseAbs().maxCoeff();
  EXPECT_GT(scale, 10.0);
  EXPECT_LT((t - st.oracle).cwiseAbs().maxCoeff(), 1e-6 * scale) << "tau\n"
                                                                 << t.transpose() << "\noracle\n"
                                                                 << st.oracle.transpose();
  // loads.sto: the left load rotated into ground, at the right time.
  ASSERT_EQ(loads.labels.size(), 18u);
  EXPECT_EQ(loads.labels[0], "foot_r.fx");
  EXPECT_EQ(loads.labels[9], "foot_l.fx");
  const int f = row(loads, st.oracle_time);
  EXPECT_NEAR(loads.data(f, loads.findColumn("foot_l.fy")), 0.4 * st.weight, 1e-9 * st.weight);
  EXPECT_NEAR(loads.data(f, loads.findColumn("foot_l.fx")),
              20 * std::sin(2 * M_PI * st.oracle_time), 1e-9 * st.weight);
  EXPECT_NEAR(loads.data(f, loads.findColumn("foot_l.py")), 0.01, 1e-12);
  std::printf(
      "standing: weight %.3f N, max free-joint residual %.3g N(m), tau vs statics oracle %.3g (max "
      "|tau| %.3f)\n",
      st.weight, resid, (t - st.oracle).cwiseAbs().maxCoeff(), scale);
  // Filtering the loads at 6 Hz changes the torques only by the filtered-out part of the
  // (smooth, 1-1.5 Hz) shear: still balanced to far better than 1 % of the weight.
  ASSERT_EQ(
      test::run(base + " --external-loads " + d +
                    "/loads.xml --body-map calcn_r=foot_r,calcn_l=foot_l --loads-cutoff 6 --out " +
                    d + "/f",
                &out),
      0)
      << out;
  const Table resf = readSto(d + "/f/residuals.sto");
  EXPECT_LT(resf.data.middleRows(20, 60).cwiseAbs().maxCoeff(), 0.01 * st.weight);
}

TEST(CmdIdExternalLoads, BadInputsNameTheFileAndElement) {
  const Standing st = makeStanding("cmd_id_xl_bad", 0.5);  // GRF only to 0.5 s
  const std::string d = st.dir;
  std::string out;
  const std::string base =
      bin() + " inverse-dynamics --model " + d + "/stander.xml --motion " + d + "/q.sto";
  // Unknown body (the OpenSim names without --body-map).
  EXPECT_NE(test::run(base + " --external-loads " + d + "/loads.xml --out " + d + "/a", &out), 0);
  EXPECT_NE(out.find(d + "/loads.xml:5: ExternalForce name='right': applied to body: external load "
                         "on unknown body 'calcn_r'"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("name='left'"), std::string::npos) << out;
  // Times not covering the motion (0..1 s).
  EXPECT_NE(test::run(base + " --external-loads " + d +
                          "/loads.xml --body-map calcn_r=foot_r,calcn_l=foot_l --out " + d + "/b",
                      &out),
            0);
  EXPECT_NE(out.find(d + "/grf.mot"), std::string::npos) << out;
  EXPECT_NE(out.find("the loads cover 0 to 0.5 s, which does not cover the motion's 0 to 1 s"),
            std::string::npos)
      << out;
  // A missing column: the GRF file given by --grf lacks the left torque.
  {
    const Table g = readSto(d + "/grf.mot");
    std::vector<std::string> labels;
    std::vector<int> keep;
    for (int c = 0; c < static_cast<int>(g.labels.size()); ++c)
      if (g.labels[c] != "1_ground_torque_z") {
        labels.push_back(g.labels[c]);
        keep.push_back(c);
      }
    Eigen::MatrixXd v(g.rows(), keep.size());
    for (size_t j = 0; j < keep.size(); ++j) v.col(j) = g.data.col(keep[j]);
    writeSto(makeTable("grf", labels, g.time_s, v), d + "/short.mot");
  }
  EXPECT_NE(test::run(base + " --external-loads " + d + "/loads.xml --grf " + d +
                          "/short.mot --body-map calcn_r=foot_r,calcn_l=foot_l --out " + d + "/c",
                      &out),
            0);
  EXPECT_NE(out.find(d +
                     "/loads.xml:14: element 'ExternalForce' name='left': torque_identifier "
                     "'1_ground_torque_' in " +
                     d + "/short.mot selects 2 columns"),
            std::string::npos)
      << out;
  // Usage errors.
  EXPECT_NE(test::run(base + " --grf " + d + "/grf.mot --out " + d + "/d", &out), 0);
  EXPECT_NE(out.find("--grf needs --external-loads"), std::string::npos) << out;
  EXPECT_NE(test::run(base + " --c3d x.c3d --out " + d + "/e", &out), 0);
  EXPECT_NE(out.find("--c3d needs --platform"), std::string::npos) << out;
  EXPECT_NE(
      test::run(base + " --c3d x.c3d --platform 1=foot_r --lab-frame sideways --out " + d + "/e",
                &out),
      0);
  EXPECT_NE(out.find("--lab-frame"), std::string::npos) << out;
}

TEST(CmdIdExternalLoads, C3dPlatformsBecomeLoadsOnTheMappedFeet) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const std::string c3d_path = data + "/c3d/ezc3d/Qualisys.c3d";
  const C3dFile c3d = readC3d(c3d_path);
  ASSERT_EQ(c3d.force_plates.size(), 2u);
  const std::string d = test::tempDir("cmd_id_xl_c3d");
  std::ofstream(d + "/stander.xml") << test::kTwoLegsXml;
  SomatoSystem sys(parseModel(test::kTwoLegsXml, "stander.xml"));
  const double duration = (c3d.frames - 1) / c3d.point_rate_Hz;
  writeStandingMotion(sys, d + "/q.sto", duration, c3d.point_rate_Hz);
  std::string out;
  ASSERT_EQ(test::run(bin() + " inverse-dynamics --model " + d + "/stander.xml --motion " + d +
                          "/q.sto --c3d " + c3d_path +
                          " --platform 1=foot_r,2=foot_l --lab-origin 0.5,0,0.2 --out " + d + "/id",
                      &out),
            0)
      << out;
  const Table loads = readSto(d + "/id/loads.sto");
  ASSERT_EQ(loads.rows(), c3d.frames);
  const Eigen::Matrix3d R = labToModelRotation("z-up");
  const Eigen::Vector3d origin(0.5, 0, 0.2);
  double worst = 0;
  for (int f = 0; f < loads.rows(); f += 13)
    for (int p = 0; p < 2; ++p) {
      const C3dForcePlate& fp = c3d.force_plates[p];
      const int sample = f * c3d.analog_per_frame;
      const std::string b = p == 0 ? "foot_r" : "foot_l";
      const Eigen::Vector3d F(loads.data(f, loads.findColumn(b + ".fx")),
                              loads.data(f, loads.findColumn(b + ".fy")),
                              loads.data(f, loads.findColumn(b + ".fz")));
      const Eigen::Vector3d P(loads.data(f, loads.findColumn(b + ".px")),
                              loads.data(f, loads.findColumn(b + ".py")),
                              loads.data(f, loads.findColumn(b + ".pz")));
      const Eigen::Vector3d M(loads.data(f, loads.findColumn(b + ".mx")),
                              loads.data(f, loads.findColumn(b + ".my")),
                              loads.data(f, loads.findColumn(b + ".mz")));
      worst = std::max({worst, (F - R * fp.force_N.col(sample)).norm() / (1 + F.norm()),
                        (P - (R * fp.centre_m + origin)).norm(),
                        (M - R * fp.moment_Nm.col(sample)).norm() / (1 + M.norm())});
    }
  EXPECT_LT(worst, 1e-9);
  // Unknown platform.
  EXPECT_NE(test::run(bin() + " inverse-dynamics --model " + d + "/stander.xml --motion " + d +
                          "/q.sto --c3d " + c3d_path + " --platform 3=foot_r --out " + d + "/x",
                      &out),
            0);
  EXPECT_NE(out.find(c3d_path), std::string::npos) << out;
  EXPECT_NE(out.find("no force platform 3"), std::string::npos) << out;
}

}  // namespace cmd_id_external_loads_test
}  // namespace somato
