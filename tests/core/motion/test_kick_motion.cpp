// Tests for the authored kick (core/motion/kick_motion.h) and marker synthesis
// (core/motion/marker_synthesis.h) on human53: the planted feet's contact points stay on the
// floor without sliding (forward kinematics, linkPoses), the swinging foot stays above it, the
// speeds equal central differences of the sampled coordinates (an independent oracle: 1 kHz
// frames), no jumps in speed, peak knee and hip speeds of a real instep kick, every coordinate
// inside human53's ranges and joint limits; the markers' noise RMS, reproducibility by seed,
// the gaps and the lab axes; bad input.
#include <somato/core/model/joint_limit.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/kick_motion.h>
#include <somato/core/motion/marker_synthesis.h>
#include <somato/core/motion/retarget.h>  // linkPoses

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>

namespace somato {
namespace kick_motion_test {

constexpr double kRadToDeg = 180.0 / M_PI;

struct Fixture {
  Model model = loadModel(test::modelPath("human53.xml"));
  Topology topo = buildTopology(model);
};
const Fixture& human() {
  static const Fixture f;
  return f;
}

/// World positions of the contact points of `side` ('r' or 'l') at frame f.
std::vector<Vec3> contacts(const Fixture& h, const Eigen::MatrixXd& q, int f, char side) {
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  linkPoses(h.topo, q.row(f).transpose(), R, p);
  std::vector<Vec3> out;
  for (const ContactPoint& c : h.model.contact_points) {
    if (c.body.back() != side) continue;
    const int l = h.topo.findLink(c.body);
    out.push_back(p[l] + R[l] * c.position_m);
  }
  return out;
}

TEST(KickMotion, PlantedFeetStayOnTheFloorWithoutSliding) {
  const Fixture& h = human();
  const KickMotion k = authorKick(h.model, h.topo, KickOptions{});
  const KickPhases& P = k.phases;
  const Eigen::MatrixXd& q = k.motion.coordinates;
  ASSERT_EQ(q.rows(), 281);
  EXPECT_NEAR(P.contact_s / P.end_s, 0.6, 1e-12);
  double height = 0, slide = 0, swing_min = 1, step_max = 0;
  std::vector<Vec3> ref_l, ref_r;
  for (int f = 0; f < q.rows(); ++f) {
    const double t = k.motion.time_s[f];
    const std::vector<Vec3> l = contacts(h, q, f, 'l'), r = contacts(h, q, f, 'r');
    ASSERT_EQ(l.size(), 4u);
    if (t >= P.left_on_s) {  // support foot: planted from the approach step to the end
      if (ref_l.empty()) ref_l = l;
      for (std::size_t i = 0; i < l.size(); ++i) {
        height = std::max(height, std::abs(l[i].y()));
        slide = std::max(slide, std::hypot(l[i].x() - ref_l[i].x(), l[i].z() - ref_l[i].z()));
      }
    }
    if (t <= P.right_off_s) {  // kicking foot before toe-off
      if (ref_r.empty()) ref_r = r;
      for (std::size_t i = 0; i < r.size(); ++i) {
        height = std::max(height, std::abs(r[i].y()));
        slide = std::max(slide, (r[i] - ref_r[i]).norm());
      }
    }
    if (t > P.right_off_s && t < P.right_on_s)
      for (const Vec3& c : r) swing_min = std::min(swing_min, c.y());
    if (t > P.left_off_s && t < P.left_on_s)
      for (const Vec3& c : l) step_max = std::max(step_max, c.y());
  }
  std::cout << "planted feet: largest |height| " << height << " m, slide " << slide
            << " m; swinging foot lowest contact point " << swing_min
            << " m; approach step clearance " << step_max << " m\n";
  EXPECT_LT(height, 1e-9);
  EXPECT_LT(slide, 1e-9);
  EXPECT_GT(swing_min, -1e-3);  // the kicking foot does not go through the floor
  EXPECT_GT(step_max, 0.05);    // the approach step lifts the left foot
}

TEST(KickMotion, SpeedsAreTheRatesOfTheCoordinatesWithoutJumps) {
  const Fixture& h = human();
  KickOptions o;
  o.rate_Hz = 1000;
  const KickMotion k = authorKick(h.model, h.topo, o);
  const SampledMotion& m = k.motion;
  const double dt = 1e-3;
  double worst = 0, jump = 0, top = 0;
  for (int f = 1; f + 1 < m.time_s.size(); ++f)
    for (const Link& L : h.topo.links) {
      if (L.is_virtual || L.dof_count == 0) continue;
      Eigen::VectorXd fd(L.dof_count);
      if (L.type == JointType::Pin) {
        fd[0] = (m.coordinates(f + 1, L.coord_offset) - m.coordinates(f - 1, L.coord_offset)) /
                (2 * dt);
      } else {
        const Mat3 Rm =
            rotationFromVector(m.coordinates.row(f - 1).segment<3>(L.coord_offset).transpose());
        const Mat3 Rp =
            rotationFromVector(m.coordinates.row(f + 1).segment<3>(L.coord_offset).transpose());
        fd.head<3>() = vectorFromRotation(Rp * Rm.transpose()) / (2 * dt);
        if (L.type == JointType::Free)
          fd.tail<3>() = (m.coordinates.row(f + 1).segment<3>(L.coord_offset + 3) -
                          m.coordinates.row(f - 1).segment<3>(L.coord_offset + 3))
                             .transpose() /
                         (2 * dt);
      }
      const Eigen::VectorXd u = m.speeds.row(f).segment(L.dof_offset, L.dof_count).transpose();
      worst = std::max(worst, (u - fd).cwiseAbs().maxCoeff());
      top = std::max(top, u.cwiseAbs().maxCoeff());
      jump = std::max(jump, (u - m.speeds.row(f - 1).segment(L.dof_offset, L.dof_count).transpose())
                                .cwiseAbs()
                                .maxCoeff());
    }
  std::cout << "speeds vs central differences at 1 kHz: largest difference " << worst
            << " (largest speed " << top << "); largest change between 1 ms frames " << jump
            << " (rad/s, m/s)\n";
  EXPECT_LT(worst, 0.05);  // O(dt^2) of the 1 kHz stencil at ~2e3 rad/s^2 jerk-limited motion
  EXPECT_LT(jump, 2.0);    // accelerations below 2000 rad/s^2: no jump in the speeds
}

TEST(KickMotion, PeakSpeedsOfARealInstepKick) {
  const Fixture& h = human();
  KickOptions o;
  o.rate_Hz = 500;
  const KickMotion k = authorKick(h.model, h.topo, o);
  const SampledMotion& m = k.motion;
  auto peak = [&](const char* dof, double* when) {
    const int d = h.topo.findDof(dof);
    Eigen::Index f;
    const double v = m.speeds.col(d).maxCoeff(&f);
    *when = m.time_s[f];
    return v * kRadToDeg;
  };
  double tk, th;
  const double knee = peak("knee_r.wz", &tk), hip = peak("hip_r.wz", &th);
  std::cout << "knee extension peak " << knee << " deg/s at " << tk << " s, hip flexion peak "
            << hip << " deg/s at " << th << " s (contact " << k.phases.contact_s << " s)\n";
  // Knee extension 1500-2000 deg/s just before contact (Nunome et al. 2002; Lees & Nolan 1998);
  // hip flexion 600-900 deg/s earlier in the swing (proximal-to-distal sequence).
  EXPECT_GT(knee, 1500);
  EXPECT_LT(knee, 2000);
  EXPECT_GT(tk, k.phases.contact_s - 0.05);
  EXPECT_LE(tk, k.phases.contact_s);
  EXPECT_GT(hip, 600);
  EXPECT_LT(hip, 900);
  EXPECT_LT(th, tk);
}

TEST(KickMotion, CoordinatesStayInsideRangesAndJointLimits) {
  const Fixture& h = human();
  const KickMotion k = authorKick(h.model, h.topo, KickOptions{});
  const Eigen::MatrixXd& q = k.motion.coordinates;
  int checked = 0;
  for (const Joint& J : h.model.joints)
    for (const CoordinateRange& r : J.ranges) {
      const int c = h.topo.findCoordinate(J.name + "." + r.coordinate);
      ASSERT_GE(c, 0);
      EXPECT_GE(q.col(c).minCoeff(), r.min - 1e-12) << J.name << "." << r.coordinate;
      EXPECT_LE(q.col(c).maxCoeff(), r.max + 1e-12) << J.name << "." << r.coordinate;
      ++checked;
    }
  EXPECT_GT(checked, 100);
  for (const JointLimit& L : h.model.joint_limits) {
    const int link = h.topo.findLink(h.model.joints[h.model.findJoint(L.joint)].child);
    double worst = 0;
    for (int f = 0; f < q.rows(); ++f) {
      const Vec3 r = q.row(f).segment<3>(h.topo.links[link].coord_offset).transpose();
      worst =
          std::max(worst, jointLimitExcess(L, jointAngles(L, rotationFromVector(r))).maxCoeff());
    }
    EXPECT_EQ(worst, 0) << L.joint;
  }
  // The kick moves what it should: knee flexion past 100 deg in the backswing, hip flexion
  // past 45 deg in the follow-through, the pelvis turning more than 30 deg.
  EXPECT_LT(q.col(h.topo.findCoordinate("knee_r.rz")).minCoeff(), -100 / kRadToDeg);
  EXPECT_GT(q.col(h.topo.findCoordinate("hip_r.rz")).maxCoeff(), 45 / kRadToDeg);
  const Eigen::VectorXd yaw = q.col(h.topo.findCoordinate("pelvis.ry"));
  EXPECT_GT((yaw.maxCoeff() - yaw.minCoeff()) * kRadToDeg, 30);
}

TEST(KickMotion, MarkersHaveTheNoiseGapsAndLabAxesAsked) {
  const Fixture& h = human();
  const KickMotion k = authorKick(h.model, h.topo, KickOptions{});
  std::vector<std::pair<std::string, std::string>> labels;
  for (const Marker& m : h.model.markers) labels.push_back({m.name, m.name});
  MarkerSynthesisOptions o;
  o.noise_rms_m = 1e-3;
  o.seed = 7;
  o.gaps = kickMarkerGaps();
  const SynthesizedMarkers a = synthesizeMarkers(h.model, h.topo, k.motion, labels, o);
  const SynthesizedMarkers b = synthesizeMarkers(h.model, h.topo, k.motion, labels, o);
  o.seed = 8;
  const SynthesizedMarkers c = synthesizeMarkers(h.model, h.topo, k.motion, labels, o);
  o.noise_rms_m = 0;
  o.gaps.clear();
  const SynthesizedMarkers clean = synthesizeMarkers(h.model, h.topo, k.motion, labels, o);
  EXPECT_EQ((a.noise_m - b.noise_m).cwiseAbs().maxCoeff(), 0);  // same seed, same noise
  EXPECT_GT((a.noise_m - c.noise_m).cwiseAbs().maxCoeff(), 1e-4);
  // Noise RMS of the 3-D displacement, over the frames without gaps.
  double sum = 0;
  int n = 0;
  for (int f = 0; f < a.positions_m.rows(); ++f)
    for (int i = 0; i < static_cast<int>(labels.size()); ++i) {
      const Eigen::RowVector3d d =
          a.positions_m.block<1, 3>(f, 3 * i) - clean.positions_m.block<1, 3>(f, 3 * i);
      if (!d.allFinite()) continue;
      EXPECT_LT((d - a.noise_m.block<1, 3>(f, 3 * i)).norm(), 1e-12);
      sum += d.squaredNorm();
      ++n;
    }
  const double rms = std::sqrt(sum / n);
  std::cout << "marker noise: 3-D RMS " << rms * 1e3 << " mm over " << n << " marker-frames\n";
  EXPECT_NEAR(rms, 1e-3, 0.03e-3);
  // Gaps: 8, 12 and 15 frames at 100 Hz, NaN exactly there.
  ASSERT_EQ(a.gap_frames.size(), 3u);
  int nan_frames = 0;
  for (int f = 0; f < a.positions_m.rows(); ++f)
    for (int i = 0; i < a.positions_m.cols() / 3; ++i)
      nan_frames += std::isnan(a.positions_m(f, 3 * i)) ? 1 : 0;
  EXPECT_EQ(nan_frames, 8 + 12 + 15);
  EXPECT_EQ(a.gap_frames[0][1], 162);  // RTOE from 1.62 s
  EXPECT_EQ(a.gap_frames[0][2], 8);
  EXPECT_TRUE(std::isnan(a.positions_m(165, 3 * a.gap_frames[0][0] + 2)));
  // Lab frame: Z up (the model's Y), Y = -(the model's Z); the heel of the standing foot is
  // a few cm above the floor and the right-side markers have negative lab y.
  const int rhee = h.model.findMarker("RHEE");
  EXPECT_NEAR(clean.positions_m(0, 3 * rhee + 2), 0.045, 1e-9);  // 0.075 - 0.03 m
  EXPECT_LT(clean.positions_m(0, 3 * rhee + 1), 0);
}

TEST(KickMotion, BadInputIsRefused) {
  const Fixture& h = human();
  KickOptions o;
  o.rate_Hz = 0;
  EXPECT_THROW(authorKick(h.model, h.topo, o), std::invalid_argument);
  const Model arm = loadModel(test::modelPath("arm_biceps.xml"));
  try {
    authorKick(arm, buildTopology(arm), KickOptions{});
    ADD_FAILURE() << "no error for a model without a pelvis";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pelvis"), std::string::npos) << e.what();
  }
  const KickMotion k = authorKick(h.model, h.topo, KickOptions{});
  MarkerSynthesisOptions m;
  EXPECT_THROW(synthesizeMarkers(h.model, h.topo, k.motion, {{"X", "NOPE"}}, m),
               std::invalid_argument);
  m.gaps = {{"RASI", 5.0, 0.1}};
  EXPECT_THROW(synthesizeMarkers(h.model, h.topo, k.motion, {{"RASI", "RASI"}}, m),
               std::invalid_argument);
}

}  // namespace kick_motion_test
}  // namespace somato
