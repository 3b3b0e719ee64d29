// Acceptance test of model scaling (docs/scaling.md) on OpenSim's subject01 walk: human53 scaled
// from the first 10 frames of subject01_walk1.trc (no static capture) with the OpenSim map and
// setup, then IK of all 151 frames with the scaled model; segment lengths and mass against
// OpenSim's own scaled model of the subject (subject01_simbody.osim, read here with tinyxml2);
// and OpenSim's IK marker error on the same trial as the reference (its coordinates in
// subject01_walk1_ik.mot through the forward kinematics of subject01_simbody.osim).
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/trc.h>
#include <somato/plugin/kinematics/model_scaling.h>

#include "marker_input.h"

#include <gtest/gtest.h>
#include <tinyxml2.h>

#include <Eigen/Geometry>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

namespace somato {
namespace scale_subject01_test {

using tinyxml2::XMLElement;

std::string dataDir(const std::string& shared) { return shared + "/opensim/gait2392_pipeline/"; }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

std::vector<double> numbers(const char* text) {
  std::vector<double> v;
  std::istringstream in(text ? text : "");
  for (double x; in >> x;) v.push_back(x);
  return v;
}

Vec3 vec3(const XMLElement* e) {
  const std::vector<double> v = numbers(e ? e->GetText() : nullptr);
  return v.size() == 3 ? Vec3(v[0], v[1], v[2]) : Vec3::Constant(std::nan(""));
}

// ---- a small reader of OpenSim 4 CustomJoint models (enough for gait2392) -----------------

// y(x) of a function element: Constant, LinearFunction, SimmSpline (a natural cubic spline),
// MultiplierFunction.
std::function<double(double)> osimFunction(const XMLElement* f) {
  const std::string tag = f->Name();
  if (tag == "Constant") {
    const double v = numbers(f->FirstChildElement("value")->GetText())[0];
    return [v](double) { return v; };
  }
  if (tag == "LinearFunction") {
    const std::vector<double> c = numbers(f->FirstChildElement("coefficients")->GetText());
    return [c](double q) { return c[0] * q + c[1]; };
  }
  if (tag == "MultiplierFunction") {
    const double s = numbers(f->FirstChildElement("scale")->GetText())[0];
    const auto inner = osimFunction(f->FirstChildElement("function")->FirstChildElement());
    return [s, inner](double q) { return s * inner(q); };
  }
  EXPECT_EQ(tag, "SimmSpline");
  const std::vector<double> x = numbers(f->FirstChildElement("x")->GetText());
  const std::vector<double> y = numbers(f->FirstChildElement("y")->GetText());
  const size_t n = x.size();
  // Natural cubic spline: second derivatives M with M_0 = M_{n-1} = 0 (Thomas algorithm).
  std::vector<double> h(n - 1), b(n, 1), c(n, 0), d(n, 0), M(n, 0);
  for (size_t i = 0; i + 1 < n; ++i) h[i] = x[i + 1] - x[i];
  std::vector<double> a(n, 0);
  for (size_t i = 1; i + 1 < n; ++i) {
    a[i] = h[i - 1];
    b[i] = 2 * (h[i - 1] + h[i]);
    c[i] = h[i];
    d[i] = 6 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
  }
  for (size_t i = 1; i < n; ++i) {
    const double w = a[i] / b[i - 1];
    b[i] -= w * c[i - 1];
    d[i] -= w * d[i - 1];
  }
  M[n - 1] = d[n - 1] / b[n - 1];
  for (size_t i = n - 1; i-- > 0;) M[i] = (d[i] - c[i] * M[i + 1]) / b[i];
  return [x, y, h, M](double t) {
    size_t i = 0;
    while (i + 2 < x.size() && t > x[i + 1]) ++i;
    const double A = (x[i + 1] - t) / h[i], B = (t - x[i]) / h[i];
    return A * y[i] + B * y[i + 1] +
           ((A * A * A - A) * M[i] + (B * B * B - B) * M[i + 1]) * h[i] * h[i] / 6;
  };
}

struct OsimModel {
  struct Axis {
    bool rotation = false;
    Vec3 axis;
    std::string coordinate;  // "" = constant
    std::function<double(double)> f;
  };
  struct Joint {
    std::string parent, child;
    Vec3 p_PF, r_PF, p_CM, r_CM;  // offset frames: translation (m), XYZ body-fixed angles (rad)
    std::vector<Axis> axes;
  };
  std::vector<Joint> joints;  // parent before child (file order in gait2392)
  std::map<std::string, std::pair<std::string, Vec3>> markers;
  std::map<std::string, double> masses;

  const Joint& joint(const std::string& child) const {
    for (const Joint& j : joints)
      if (j.child == child) return j;
    throw std::runtime_error("no joint for " + child);
  }
};

Mat3 xyz(const Vec3& r) {
  return (Eigen::AngleAxisd(r[0], Vec3::UnitX()) * Eigen::AngleAxisd(r[1], Vec3::UnitY()) *
          Eigen::AngleAxisd(r[2], Vec3::UnitZ()))
      .toRotationMatrix();
}

std::string lastPart(const char* path) {
  const std::string s = path ? path : "";
  return s.substr(s.find_last_of('/') + 1);
}

OsimModel readOsim(const std::string& path) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile(path.c_str()), tinyxml2::XML_SUCCESS) << path;
  OsimModel m;
  const XMLElement* model = doc.RootElement()->FirstChildElement("Model");
  for (const XMLElement* b =
           model->FirstChildElement("BodySet")->FirstChildElement("objects")->FirstChildElement(
               "Body");
       b; b = b->NextSiblingElement("Body"))
    m.masses[b->Attribute("name")] = numbers(b->FirstChildElement("mass")->GetText())[0];
  for (const XMLElement* j = model->FirstChildElement("JointSet")
                                 ->FirstChildElement("objects")
                                 ->FirstChildElement("CustomJoint");
       j; j = j->NextSiblingElement("CustomJoint")) {
    OsimModel::Joint J;
    std::map<std::string, std::pair<std::string, std::pair<Vec3, Vec3>>> frames;
    for (const XMLElement* f = j->FirstChildElement("frames")->FirstChildElement(); f;
         f = f->NextSiblingElement())
      frames[f->Attribute("name")] = {
          lastPart(f->FirstChildElement("socket_parent")->GetText()),
          {vec3(f->FirstChildElement("translation")), vec3(f->FirstChildElement("orientation"))}};
    const auto& P = frames.at(j->FirstChildElement("socket_parent_frame")->GetText());
    const auto& C = frames.at(j->FirstChildElement("socket_child_frame")->GetText());
    J.parent = P.first;
    J.child = C.first;
    J.p_PF = P.second.first;
    J.r_PF = P.second.second;
    J.p_CM = C.second.first;
    J.r_CM = C.second.second;
    for (const XMLElement* t = j->FirstChildElement("SpatialTransform")->FirstChildElement(); t;
         t = t->NextSiblingElement()) {
      OsimModel::Axis a;
      a.rotation = std::string(t->Attribute("name")).rfind("rotation", 0) == 0;
      a.axis = vec3(t->FirstChildElement("axis"));
      const char* coord = t->FirstChildElement("coordinates")->GetText();
      a.coordinate = coord ? std::string(coord) : "";
      a.coordinate.erase(std::remove(a.coordinate.begin(), a.coordinate.end(), ' '),
                         a.coordinate.end());
      const XMLElement* f = t->FirstChildElement("axis")->NextSiblingElement();
      a.f = osimFunction(f);
      J.axes.push_back(a);
    }
    m.joints.push_back(J);
  }
  for (const XMLElement* k = model->FirstChildElement("MarkerSet")
                                 ->FirstChildElement("objects")
                                 ->FirstChildElement("Marker");
       k; k = k->NextSiblingElement("Marker"))
    m.markers[k->Attribute("name")] = {
        lastPart(k->FirstChildElement("socket_parent_frame")->GetText()),
        vec3(k->FirstChildElement("location"))};
  return m;
}

// X_FM of a joint at coordinates q (rad, m): rotations body-fixed in order, translations in F.
void jointTransform(const OsimModel::Joint& j, const std::map<std::string, double>& q, Mat3& R,
                    Vec3& p) {
  R.setIdentity();
  p.setZero();
  for (const OsimModel::Axis& a : j.axes) {
    const double v = a.f(a.coordinate.empty() ? 0.0 : q.at(a.coordinate));
    if (a.rotation)
      R = R * Eigen::AngleAxisd(v, a.axis.normalized()).toRotationMatrix();
    else
      p += v * a.axis;
  }
}

// Distance between the joint centres of `a` (parent side) and `b` (child side) of one body at
// zero coordinates: b's parent offset minus a's child offset (both in the body frame).
double osimSegment(const OsimModel& m, const std::string& body, const std::string& next_child) {
  const OsimModel::Joint& in = m.joint(body);
  const OsimModel::Joint& out = m.joint(next_child);
  Mat3 R;
  Vec3 p;
  jointTransform(out,
                 {{"knee_angle_r", 0.0},
                  {"knee_angle_l", 0.0},
                  {"ankle_angle_r", 0.0},
                  {"ankle_angle_l", 0.0}},
                 R, p);
  // The child's joint centre in the body frame: its offset frame plus the translation at 0.
  const Vec3 centre = out.p_PF + xyz(out.r_PF) * p;
  return (centre - in.p_CM).norm();
}

// A SIMM / OpenSim motion file: the labels after "endheader", then rows of numbers.
struct Mot {
  std::vector<std::string> labels;
  std::vector<std::vector<double>> rows;
};

Mot readMot(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  Mot m;
  std::string line;
  while (std::getline(in, line) && line.rfind("endheader", 0) != 0) {
  }
  if (std::getline(in, line)) {
    std::istringstream ss(line);
    for (std::string l; ss >> l;) m.labels.push_back(l);
  }
  while (std::getline(in, line)) {
    std::vector<double> v = numbers(line.c_str());
    if (v.size() == m.labels.size()) m.rows.push_back(std::move(v));
  }
  return m;
}

// ---- the test ---------------------------------------------------------------------------------

struct Fit {
  std::vector<double> rms, max;
  std::map<std::string, double> worst;  // per model marker, largest error (m)
};

TEST(ScaleSubject01, WalkScaledFromItsFirstFramesFitsWithinTwoCentimetres) {
  SOMATO_REQUIRE_SHARED_DATA(shared);
  const std::string dir = dataDir(shared);
  cli::MarkerInputOptions in;
  in.map_path = test::modelPath("markers/opensim_gait.map.tsv");
  Model model = loadModel(test::modelPath("human53.xml"));
  std::set<std::string> before;
  for (const Marker& m : model.markers) before.insert(m.name);
  cli::addMarkerMapMarkers(model, in);
  ModelScalingOptions opt;
  for (const Marker& m : model.markers)
    if (!before.count(m.name)) opt.created_markers.insert(m.name);
  EXPECT_EQ(opt.created_markers.size(), 14u);  // thigh, shank and upper-arm clusters

  cli::MarkerTrial trial;
  {
    const SomatoSystem system(model);
    trial = cli::readMarkerTrial(dir + "subject01_walk1.trc", system, in);
  }
  ASSERT_EQ(trial.xyz_m.rows(), 151);
  StaticTrial frames{trial.model_names, trial.xyz_m.topRows(10)};
  opt.mass_kg = 72.6;
  opt.height_m = 1.80;
  opt.ik.weights = trial.mapping.weights;
  const ScaleSetup setup = readScaleSetup(test::modelPath("scale/opensim_gait.scale.tsv"));
  const ModelScalingResult r = scaleModelToTrial(model, frames, &setup, opt);
  EXPECT_TRUE(validate(r.model).empty());
  EXPECT_NEAR(r.mass_kg, 72.6, 1e-9);
  EXPECT_EQ(r.placed_markers.size(), 14u);
  EXPECT_LT(r.after.mean_rms_m, 0.6 * r.before.mean_rms_m);
  std::printf("static frames: mean RMS %.4f m before, %.4f m after (created markers placed)\n",
              r.before.mean_rms_m, r.after.mean_rms_m);
  {
    // Every marker placed: the static frames fit to a few millimetres (1.9 mm measured).
    ModelScalingOptions all = opt;
    all.placement = MarkerPlacement::All;
    const ModelScalingResult ra = scaleModelToTrial(model, frames, &setup, all);
    std::printf("static frames, all markers placed: mean RMS %.4f m, max %.4f m (%s)\n",
                ra.after.mean_rms_m, ra.after.max_error_m, ra.after.worst_marker.c_str());
    EXPECT_EQ(ra.placed_markers.size(), 41u);
    EXPECT_LT(ra.after.mean_rms_m, 0.003);
    EXPECT_LT(ra.after.max_error_m, 0.015);
  }

  // IK of every frame with the scaled model (the scaling's IK options: all marked joints).
  const SomatoSystem scaled(r.model);
  std::vector<std::string> ik_names = trial.model_names;
  for (std::string& n : ik_names)
    if (n.empty()) n = "(unused)";  // a label the map does not use: no model marker
  MarkerIk ik(scaled, ik_names, opt.ik);
  SimTK::State state = scaled.makeDefaultState();
  const int nobs = static_cast<int>(trial.model_names.size());
  Eigen::MatrixX3d obs(nobs, 3);
  Fit ours;
  for (Eigen::Index f = 0; f < trial.xyz_m.rows(); ++f) {
    for (int k = 0; k < nobs; ++k) obs.row(k) = trial.xyz_m.block<1, 3>(f, 3 * k);
    const IkFrameResult fr = ik.solveFrame(obs, state);
    ASSERT_FALSE(ikFrameFailed(fr.status.code)) << "frame " << f << ": " << fr.status.str();
    ours.rms.push_back(fr.rms_error_m);
    ours.max.push_back(fr.max_error_m);
    const Eigen::MatrixX3d p = ik.markerPositions(state);
    for (int k = 0; k < nobs; ++k) {
      const double e = (p.row(k) - obs.row(k)).norm();
      if (std::isfinite(e))
        ours.worst[trial.model_names[k]] = std::max(ours.worst[trial.model_names[k]], e);
    }
  }
  const double our_median = median(ours.rms);
  const double our_max_rms = *std::max_element(ours.rms.begin(), ours.rms.end());
  const double our_max = *std::max_element(ours.max.begin(), ours.max.end());
  auto worst = std::max_element(ours.worst.begin(), ours.worst.end(),
                                [](const auto& a, const auto& b) { return a.second < b.second; });
  std::printf("somato: median RMS %.4f m, max RMS %.4f m, max error %.4f m (%s)\n", our_median,
              our_max_rms, our_max, worst->first.c_str());
  EXPECT_LE(our_median, 0.02);
  EXPECT_LE(our_max, 0.05) << worst->first;

  // Segment lengths and mass against OpenSim's scaled subject.
  const OsimModel os = readOsim(dir + "subject01_simbody.osim");
  double os_mass = 0;
  for (const auto& [b, kg] : os.masses) os_mass += kg;
  EXPECT_NEAR(os_mass, 72.6, 1e-3);
  auto ours_segment = [&](const std::string& in_joint, const std::string& out_joint) {
    const Joint& a = r.model.joints[r.model.findJoint(in_joint)];
    const Joint& b = r.model.joints[r.model.findJoint(out_joint)];
    EXPECT_EQ(a.child, b.parent);
    return (b.parent_frame.position_m - a.child_frame.position_m).norm();
  };
  for (const char* side : {"r", "l"}) {
    const std::string s = side;
    const double thigh = ours_segment("hip_" + s, "knee_" + s);
    const double shank = ours_segment("knee_" + s, "ankle_" + s);
    const double os_thigh = osimSegment(os, "femur_" + s, "tibia_" + s);
    const double os_shank = osimSegment(os, "tibia_" + s, "talus_" + s);
    std::printf("%s: thigh %.4f m (OpenSim %.4f), shank %.4f m (OpenSim %.4f)\n", side, thigh,
                os_thigh, shank, os_shank);
    EXPECT_NEAR(os_thigh, 0.4543, 5e-4);  // 0.396 (gait2392) x 1.14724
    EXPECT_NEAR(os_shank, 0.4251, 5e-4);  // 0.43 x 0.98852
    // The leg (hip to ankle) within 2 %; its split between thigh and shank is not observed in
    // a walking trial without knee markers (one leg factor): within 6 %.
    EXPECT_NEAR(thigh + shank, os_thigh + os_shank, 0.02 * (os_thigh + os_shank));
    EXPECT_NEAR(thigh, os_thigh, 0.06 * os_thigh);
    EXPECT_NEAR(shank, os_shank, 0.06 * os_shank);
  }
  // Hip joint centre distance: human53's hip centres sit wider behind the ASIS than
  // gait2392's, and the pelvis factor comes from the ASIS and sacral markers.
  const double hips = (r.model.joints[r.model.findJoint("hip_r")].parent_frame.position_m -
                       r.model.joints[r.model.findJoint("hip_l")].parent_frame.position_m)
                          .norm();
  const double os_hips = (os.joint("femur_r").p_PF - os.joint("femur_l").p_PF).norm();
  std::printf("hip centres %.4f m apart (OpenSim %.4f)\n", hips, os_hips);
  EXPECT_NEAR(hips, os_hips, 0.12 * os_hips);

  // OpenSim's IK of the same trial: its coordinates (subject01_walk1_ik.mot, degrees and m)
  // through subject01_simbody.osim, against the TRC at the same times.
  const Mot mot = readMot(dir + "subject01_walk1_ik.mot");
  const TrcFile trc = readTrc(dir + "subject01_walk1.trc");
  Fit theirs;
  for (size_t row = 0; row < mot.rows.size(); ++row) {
    const double t = mot.rows[row][0];
    int f = -1;
    for (int k = 0; k < trc.frames(); ++k)
      if (std::abs(trc.time_s[k] - t) < 1e-3) f = k;
    if (f < 0) continue;  // the .mot runs past the end of the TRC
    std::map<std::string, double> q;
    for (size_t c = 0; c < mot.labels.size(); ++c) {
      const std::string& name = mot.labels[c];
      const bool translation = name == "pelvis_tx" || name == "pelvis_ty" || name == "pelvis_tz";
      q[name] = translation ? mot.rows[row][c] : mot.rows[row][c] * M_PI / 180;
    }
    std::map<std::string, std::pair<Mat3, Vec3>> X = {{"ground", {Mat3::Identity(), Vec3::Zero()}}};
    for (const OsimModel::Joint& j : os.joints) {
      const auto& [R_GP, p_GP] = X.at(j.parent);
      Mat3 R_FM;
      Vec3 p_FM;
      jointTransform(j, q, R_FM, p_FM);
      const Mat3 R_GF = R_GP * xyz(j.r_PF);
      const Mat3 R_GC = R_GF * R_FM * xyz(j.r_CM).transpose();
      const Vec3 p_GM = p_GP + R_GP * j.p_PF + R_GF * p_FM;
      X[j.child] = {R_GC, p_GM - R_GC * j.p_CM};
    }
    double sum2 = 0, mx = 0;
    int n = 0;
    for (int k = 0; k < trc.markerCount(); ++k) {
      const auto it = os.markers.find(trc.marker_names[k]);
      const Vec3 o = trc.positionM(f, k);
      if (it == os.markers.end() || !o.allFinite()) continue;
      const auto& [R, p] = X.at(it->second.first);
      const double e = (p + R * it->second.second - o).norm();
      sum2 += e * e;
      mx = std::max(mx, e);
      theirs.worst[trc.marker_names[k]] = std::max(theirs.worst[trc.marker_names[k]], e);
      ++n;
    }
    theirs.rms.push_back(std::sqrt(sum2 / n));
    theirs.max.push_back(mx);
  }
  ASSERT_EQ(theirs.rms.size(), 121u);  // 0.5 .. 2.5 s
  const double their_max = *std::max_element(theirs.max.begin(), theirs.max.end());
  auto their_worst =
      std::max_element(theirs.worst.begin(), theirs.worst.end(),
                       [](const auto& a, const auto& b) { return a.second < b.second; });
  std::printf("OpenSim: median RMS %.4f m, max RMS %.4f m, max error %.4f m (%s), %zu frames\n",
              median(theirs.rms), *std::max_element(theirs.rms.begin(), theirs.rms.end()),
              their_max, their_worst->first.c_str(), theirs.rms.size());
  // The reference is OpenSim's solution, so it fits its own model well (a broken reader would
  // give decimetres): a sanity bound, and ours is no worse than it.
  EXPECT_LT(median(theirs.rms), 0.03);
  EXPECT_LE(our_median, median(theirs.rms) + 0.002);
}

}  // namespace scale_subject01_test
}  // namespace somato
