// Retargeting through Simbody: the kicking foot's speed on the retargeted human53 motion.
#include <somato/core/motion/bvh.h>
#include <somato/core/motion/retarget.h>
#include <somato/plugin/system/system.h>

#include <cmath>

#include "../core/motion/retarget_fixtures.h"
#include "test_support.h"

namespace somato {
namespace retarget_kinematics_test {

using test::human53;
using test::kTrials;
using test::mapPath;
using test::peakSpeedFrame;
using test::topo53;
using test::Trial;

TEST(RetargetKick, KickingFootPeakSpeedAtTheKick) {
  SOMATO_REQUIRE_SHARED_DATA(data);
  const SomatoSystem system(human53());
  SimTK::State state = system.makeDefaultState();
  const Model& m = human53();
  int toe = -1;
  for (size_t i = 0; i < m.markers.size(); ++i)
    if (m.markers[i].name == "RTOE") toe = static_cast<int>(i);
  ASSERT_GE(toe, 0);
  const int toe_link = topo53().findLink(m.markers[toe].body);
  const Vec3 p_marker = m.markers[toe].position_m;
  for (const Trial& trial : kTrials) {
    const BvhFile bvh = readBvh(data + "/" + trial.bvh);
    const Retargeter rt(readRetargetMap(mapPath(trial.map)), bvh, human53(), topo53());
    for (const bool clamped : {false, true}) {
      RetargetOptions opt;
      opt.clamp = clamped;
      const RetargetResult r = rt.run(opt);
      const double dt = bvh.frame_time_s;
      // The BVH's own right toe, and the model's RTOE marker through Simbody.
      std::vector<Eigen::Vector3d> x_bvh, x_model;
      BvhPose pose;
      const int j = bvh.findJoint(trial.toe_joint);
      for (int row = 0; row < r.q.rows(); ++row) {
        bvhPose(bvh, r.bvh_frame[row], pose);
        x_bvh.push_back(trial.end_site ? bvhEndSitePosition(bvh, pose, j) : pose.p_GJ[j]);
        system.setCoordinates(state, r.q.row(row).transpose());
        system.system().realize(state, SimTK::Stage::Position);
        const SimTK::Vec3 s = system.mobilizedBody(toe_link).findStationLocationInGround(
            state, SimTK::Vec3(p_marker[0], p_marker[1], p_marker[2]));
        x_model.emplace_back(s[0], s[1], s[2]);
      }
      double v_bvh, v_model;
      const int f_bvh = peakSpeedFrame(x_bvh, dt, &v_bvh),
                f_model = peakSpeedFrame(x_model, dt, &v_model);
      const double t_bvh = r.time_s[f_bvh], t_model = r.time_s[f_model];
      std::cout << trial.bvh << (clamped ? " (clamped)" : "") << ": BVH toe peak " << v_bvh
                << " units/s at " << t_bvh << " s; model RTOE peak " << v_model << " m/s at "
                << t_model << " s\n";
      EXPECT_NEAR(t_bvh, trial.bvh_peak_s, 0.005) << trial.bvh;
      EXPECT_LE(std::abs(f_model - f_bvh), 3) << trial.bvh << ": model peak at " << t_model << " s";
      // A kick: the toe moves several m/s.
      EXPECT_GT(v_model, 5.0) << trial.bvh;
    }
  }
}

}  // namespace retarget_kinematics_test
}  // namespace somato
