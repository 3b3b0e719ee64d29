// Tests of plugin/kinematics/model_scaling.cpp: recovery of known scale factors from synthetic
// static frames of a scaled, posed human53 (Plug-in-Gait setup shipped in models/scale), marker
// placement (moved markers found again, the static fit to a fraction of a millimetre), height-only
// scaling, and the setup file's errors.
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/model_scaling.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>

namespace somato {
namespace model_scaling_test {

const Model& human53() {
  static const Model m = loadModel(test::modelPath("human53.xml"));
  return m;
}

const ScaleSetup& pigSetup() {
  static const ScaleSetup s = readScaleSetup(test::modelPath("scale/plug_in_gait.scale.tsv"));
  return s;
}

// A mid-stance-like pose: pelvis moved and turned, hips and knees flexed, arms swung.
Eigen::VectorXd pose(const SomatoSystem& sys, double phase) {
  const Topology& t = sys.topology();
  Eigen::VectorXd q = defaultCoordinates(sys.model(), t);
  auto set = [&](const std::string& name, double v) {
    const int c = t.findCoordinate(name);
    ASSERT_GE(c, 0) << name;
    q[c] = v;
  };
  set("pelvis.px", 0.8 + 0.02 * phase);
  set("pelvis.pz", -0.1);
  set("pelvis.ry", 0.2);
  set("hip_r.rz", 0.35 + 0.02 * phase);
  set("knee_r.rz", -0.3);
  set("hip_l.rz", -0.15);
  set("knee_l.rz", -0.6 + 0.01 * phase);
  set("ankle_l.rz", 0.1);
  set("glenohumeral_r.rz", -0.2);
  set("elbow_r.rz", 0.4);
  return q;
}

// Static frames of `subject` at a few poses: all its markers, in model-marker names.
StaticTrial framesOf(const Model& subject, int frames) {
  const SomatoSystem sys(subject);
  StaticTrial trial;
  for (const Marker& m : subject.markers) trial.marker_names.push_back(m.name);
  MarkerIk ik(sys, trial.marker_names);
  trial.xyz_m.resize(frames, 3 * subject.markers.size());
  for (int f = 0; f < frames; ++f) {
    SimTK::State s = sys.makeDefaultState();
    sys.setCoordinates(s, pose(sys, f));
    sys.system().realize(s, SimTK::Stage::Position);
    const Eigen::MatrixX3d p = ik.markerPositions(s);
    for (Eigen::Index k = 0; k < p.rows(); ++k) trial.xyz_m.block<1, 3>(f, 3 * k) = p.row(k);
  }
  return trial;
}

TEST(ModelScaling, RecoversKnownFactorsFromPosedStaticFrames) {
  const Model& m = human53();
  // The subject: per-measurement factors on the measured bodies, height factor elsewhere.
  const double height = 1.80, hf = height / 1.741;
  const std::map<std::string, double> truth = {{"pelvis", 1.04},  {"thigh_r", 1.09},
                                               {"thigh_l", 1.09}, {"shank_r", 0.97},
                                               {"shank_l", 0.97}, {"torso", 1.06}};
  ScaleFactors f;
  for (const Body& b : m.bodies) f[b.name] = Vec3::Constant(hf);
  for (const ScaleMeasurement& sm : pigSetup().measurements) {
    const auto it = truth.find(sm.name);
    for (const std::string& b : measurementBodies(pigSetup(), sm, m))
      f[b] = Vec3::Constant(it == truth.end() ? hf : it->second);
  }
  ScaleOptions so;
  so.mass_kg = 81.0;
  const Model subject = scaleModel(m, f, so);
  const StaticTrial trial = framesOf(subject, 4);

  ModelScalingOptions opt;
  opt.mass_kg = 81.0;
  opt.height_m = height;
  opt.placement = MarkerPlacement::None;
  opt.passes = 40;
  const ModelScalingResult r = scaleModelToTrial(m, trial, &pigSetup(), opt);
  EXPECT_GE(r.passes, 2);
  EXPECT_LT(r.passes, opt.passes);  // converged before the limit
  EXPECT_NEAR(r.mass_kg, 81.0, 1e-9);
  EXPECT_NEAR(r.height_factor, hf, 1e-15);
  ASSERT_EQ(r.measurements.size(), pigSetup().measurements.size());
  for (const MeasurementResult& mr : r.measurements) {
    const auto it = truth.find(mr.name);
    const double expected = it == truth.end() ? hf : it->second;
    EXPECT_NEAR(mr.factor, expected, 1e-4 * expected) << mr.name;
    EXPECT_NEAR(mr.last_ratio, 1.0, 1e-5) << mr.name;
    for (const MeasuredPair& p : mr.pairs)
      EXPECT_NEAR(p.model_scaled_m, p.experimental_m, 1e-3 * p.experimental_m) << mr.name;
  }
  EXPECT_NEAR(r.factors.at("femur_r")[1], 1.09, 1e-4);
  EXPECT_NEAR(r.factors.at("T5")[0], 1.06, 1e-4);
  // The unscaled model fits the frames worse than the scaled one, which fits them closely.
  EXPECT_GT(r.before.mean_rms_m, 0.01);
  EXPECT_LT(r.after.mean_rms_m, 1e-3);
  EXPECT_TRUE(validate(r.model).empty());
}

TEST(ModelScaling, PlacementMovesMarkersOntoTheObservations) {
  const Model& m = human53();
  // The subject is human53 with three markers elsewhere on their bodies (3-4 cm).
  Model subject = m;
  const std::vector<std::pair<std::string, Vec3>> moves = {{"RTHI", Vec3(0.03, 0.02, -0.01)},
                                                           {"LTIB", Vec3(-0.02, 0.03, 0.01)},
                                                           {"RBAK", Vec3(0.0, -0.03, -0.02)}};
  for (const auto& [name, d] : moves) subject.markers[subject.findMarker(name)].position_m += d;
  const StaticTrial trial = framesOf(subject, 3);
  ModelScalingOptions opt;
  opt.placement = MarkerPlacement::Created;
  // Exact synthetic data: IK without the default regularisation (which would pull the poses,
  // hence the placement, towards the default pose), on the joints the markers determine.
  opt.ik.regularization = 0;
  opt.ik.joints = determinedJoints(SomatoSystem(m));
  for (const auto& mv : moves) opt.created_markers.insert(mv.first);
  const ModelScalingResult r = scaleModelToTrial(m, trial, nullptr, opt);
  EXPECT_EQ(r.placed_markers.size(), 3u);
  // The poses come from the other markers (the placed ones have weight 0): one round, and
  // each marker is found again exactly (the synthetic frames are exact).
  EXPECT_EQ(r.placement_rounds, 1);
  for (const auto& [name, d] : moves) {
    const Vec3 want = subject.markers[subject.findMarker(name)].position_m;
    EXPECT_LT((r.model.markers[r.model.findMarker(name)].position_m - want).norm(), 1e-9)
        << name;
  }
  // With every marker in the placement's fits (place_from_fixed_markers = false) the shank
  // marker, whose body pose the other markers determine, is found again; the thigh and back
  // markers largely set their body's rotation themselves, so IK poses and placement converge
  // slowly together (docs/scaling.md): within millimetres after the rounds.
  ModelScalingOptions every = opt;
  every.place_from_fixed_markers = false;
  const ModelScalingResult e = scaleModelToTrial(m, trial, nullptr, every);
  EXPECT_GE(e.placement_rounds, 2);
  const std::map<std::string, double> tolerance = {{"LTIB", 1e-3}, {"RTHI", 6e-3}, {"RBAK", 6e-3}};
  for (const auto& [name, d] : moves) {
    const Vec3 want = subject.markers[subject.findMarker(name)].position_m;
    const Vec3 was = m.markers[m.findMarker(name)].position_m;
    const Vec3 got = e.model.markers[e.model.findMarker(name)].position_m;
    EXPECT_LT((got - want).norm(), tolerance.at(name)) << name;
    EXPECT_LT((got - want).norm(), 0.2 * (was - want).norm()) << name;
  }
  EXPECT_GT(r.before.max_error_m, 0.02);
  EXPECT_LT(r.after.mean_rms_m, 5e-4);
  EXPECT_LT(r.after.max_error_m, 1.5e-3);
  // Without a height or measurements the geometry and masses are unchanged.
  EXPECT_EQ(r.model.joints[5].parent_frame.position_m, m.joints[5].parent_frame.position_m);
  EXPECT_NEAR(r.mass_kg, totalMass(m), 1e-12);
}

TEST(ModelScaling, HeightOnlyScalesEveryBodyByTheHeightRatio) {
  const Model& m = human53();
  StaticTrial empty;
  empty.xyz_m.resize(0, 0);
  ModelScalingOptions opt;
  opt.height_m = 1.60;
  opt.model_stature_m = 1.741;
  opt.mass_kg = 60;
  const ModelScalingResult r = scaleModelToTrial(m, empty, nullptr, opt);
  EXPECT_EQ(r.factors.size(), m.bodies.size());
  for (const auto& [body, s] : r.factors) EXPECT_EQ(s, Vec3::Constant(1.60 / 1.741)) << body;
  EXPECT_EQ(r.height_bodies.size(), m.bodies.size());
  EXPECT_NEAR(r.mass_kg, 60, 1e-9);
  const Joint& knee = r.model.joints[r.model.findJoint("knee_r")];
  const Joint& knee0 = m.joints[m.findJoint("knee_r")];
  EXPECT_NEAR(knee.parent_frame.position_m.norm(),
              1.60 / 1.741 * knee0.parent_frame.position_m.norm(), 1e-14);
  // A height without a stature is an error.
  opt.model_stature_m.reset();
  test::expectInputError([&] { scaleModelToTrial(m, empty, nullptr, opt); }, {"stature"});
}

TEST(ModelScaling, SetupErrorsNameFileAndLine) {
  test::expectInputError(
      [] { parseScaleSetup("stature 1.7\nmeasurment x A-B bodies=pelvis\n", "s.tsv"); },
      {"s.tsv:2", "unknown directive 'measurment'"});
  test::expectInputError([] { parseScaleSetup("measurement x A-B,CD bodies=pelvis\n", "s.tsv"); },
                         {"s.tsv:1", "'CD' is not a marker pair"});
  test::expectInputError([] { parseScaleSetup("measurement x A-B axes=xw bodies=p\n", "s.tsv"); },
                         {"s.tsv:1", "axes='xw'"});
  test::expectInputError([] { parseScaleSetup("measurement x A-B\n", "s.tsv"); },
                         {"s.tsv:1", "expected 'measurement"});
  test::expectInputError(
      [] { parseScaleSetup("measurement x A-B bodies=a\nmeasurement x C-D bodies=b\n", "s.tsv"); },
      {"s.tsv:2", "duplicate measurement name"});
  test::expectInputError([] { parseScaleSetup("stature -1\n", "s.tsv"); }, {"s.tsv:1", "stature"});
  test::expectInputError(
      [] { parseScaleSetup("measurement x A-B bodies=a colour=red\n", "s.tsv"); },
      {"s.tsv:1", "unknown or empty key 'colour=red'"});

  // Against a model and a trial: unknown body, region, marker; a body axis scaled twice.
  const Model& m = human53();
  StaticTrial trial = framesOf(m, 1);
  auto fails = [&](const std::string& text, const std::vector<std::string>& parts) {
    const ScaleSetup s = parseScaleSetup(text, "s.tsv");
    test::expectInputError([&] { scaleModelToTrial(m, trial, &s, {}); }, parts);
  };
  fails("measurement a RASI-LASI bodies=pelvis,femur_x\n", {"s.tsv:1", "unknown body 'femur_x'"});
  fails("measurement a RASI-LASI bodies=@legs\n", {"s.tsv:1", "no body of region 'legs'"});
  fails("measurement a RASI-LASX bodies=pelvis\n", {"s.tsv:1", "unknown model marker 'LASX'"});
  fails("measurement a RASI-LASI bodies=pelvis\nmeasurement b RKNE-RANK bodies=pelvis axes=y\n",
        {"s.tsv:2", "body 'pelvis' axis y is already scaled by measurement 'a'"});
  trial.marker_names[m.findMarker("LASI")] = "";
  fails("measurement a RASI-LASI bodies=@pelvis\n", {"s.tsv:1", "no marker pair"});
}

}  // namespace model_scaling_test
}  // namespace somato
