// MuJoCo as an independent oracle for the wire kinematics: each model is exported to MJCF
// (core/src/io/mjcf_export.cpp), loaded in MuJoCo (libmujoco 2.2), and for random poses and
// speeds MuJoCo's spatial tendon lengths, velocities and Jacobians are compared with
// somato's StateWireKinematics on the Simbody state of the same pose.
//
// Pose mapping (docs/mjcf-export.md): pin -> hinge qpos = angle; ball -> quaternion of R_FM;
// free under the world -> qpos = (p_GM, q_GM); nested free (virtual links) -> slides
// (p_FM) + ball (q_FM). Speed mapping: MuJoCo's ball qvel is the angular velocity in the
// child frame M, somato's u is w_FM in F: qvel = R_FM^T w; a top-level free joint's linear
// qvel is in the world: R_GF v. The Jacobians then satisfy J_mj = J_somato * D, where
// u = D qvel.
#include <somato/core/io/mjcf_export.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/kinematics/kinematics.h>

#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <fstream>
#include <memory>
#include <random>

#include "random_model.h"
#include "test_support.h"

namespace somato {
namespace mujoco_oracle_test {

struct MjDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
  void operator()(mjData* d) const { mj_deleteData(d); }
};

struct Errors {
  double length = 0, velocity = 0, jacobian = 0, frames = 0;
  void max(const Errors& o) {
    length = std::max(length, o.length);
    velocity = std::max(velocity, o.velocity);
    jacobian = std::max(jacobian, o.jacobian);
    frames = std::max(frames, o.frames);
  }
};

Eigen::Vector4d mjQuat(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
}

Mat3 toEigen(const SimTK::Rotation& R) {
  Mat3 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = R.asMat33()(i, j);
  return m;
}

class Oracle {
 public:
  Oracle(Model model, const std::string& label)
      : label_(label), system_(std::move(model)), kin_(system_) {
    const std::string dir = test::tempDir("mujoco_oracle_" + label);
    const std::string path = dir + "/" + label + ".mjcf.xml";
    std::ofstream(path) << exportMjcf(system_.model());
    char error[1000] = "";
    m_.reset(mj_loadXML(path.c_str(), nullptr, error, sizeof error));
    if (!m_) {
      ADD_FAILURE() << label << ": MuJoCo rejects the export: " << error;
      return;
    }
    m_->opt.jacobian = mjJAC_DENSE;  // ten_J dense (nten x nv)
    d_.reset(mj_makeData(m_.get()));
  }

  bool ok() const { return m_ && d_; }
  const Topology& topo() const { return system_.topology(); }

  int joint(const std::string& name) const {
    const int id = mj_name2id(m_.get(), mjOBJ_JOINT, name.c_str());
    EXPECT_GE(id, 0) << "no MuJoCo joint " << name;
    return id;
  }

  /// Runs one pose (coordinates c, speeds u) through both and returns the largest errors.
  Errors compare(const Eigen::VectorXd& c, const Eigen::VectorXd& u) {
    const Topology& T = topo();
    // somato on Simbody.
    SimTK::State s = system_.makeDefaultState();
    system_.setCoordinates(s, c);
    system_.setSpeeds(s, u);
    system_.system().realize(s, SimTK::Stage::Velocity);
    kin_.compute(s, true);
    const WireKinematicsData& k = kin_.data();

    // MuJoCo: qpos, qvel and D (u = D qvel).
    const int nv = m_->nv;
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(T.ndof, nv);
    mju_zero(d_->qpos, m_->nq);
    mju_zero(d_->qvel, nv);
    for (const Link& L : T.links) {
      const int o = L.coord_offset, du = L.dof_offset;
      switch (L.type) {
        case JointType::Weld:
          break;
        case JointType::Custom:  // hinge-only custom joints: one hinge per coordinate
          for (int i = 0; i < L.dof_count; ++i) {
            const int j = joint(T.coordinate_names[o + i]);
            d_->qpos[m_->jnt_qposadr[j]] = c[o + i];
            d_->qvel[m_->jnt_dofadr[j]] = u[du + i];
            D(du + i, m_->jnt_dofadr[j]) = 1;
          }
          break;
        case JointType::Pin: {
          const int j = joint(L.joint_name);
          d_->qpos[m_->jnt_qposadr[j]] = c[o];
          d_->qvel[m_->jnt_dofadr[j]] = u[du];
          D(du, m_->jnt_dofadr[j]) = 1;
          break;
        }
        case JointType::Ball: {
          const int j = joint(L.joint_name);
          const Mat3 R_FM = rotationFromVector(c.segment<3>(o));
          Eigen::Map<Eigen::Vector4d>(d_->qpos + m_->jnt_qposadr[j]) = mjQuat(R_FM);
          Eigen::Map<Vec3>(d_->qvel + m_->jnt_dofadr[j]) = R_FM.transpose() * u.segment<3>(du);
          D.block<3, 3>(du, m_->jnt_dofadr[j]) = R_FM;
          break;
        }
        case JointType::Free: {
          const Mat3 R_FM = rotationFromVector(c.segment<3>(o));
          const Vec3 p_FM = c.segment<3>(o + 3);
          const Vec3 w = u.segment<3>(du), v = u.segment<3>(du + 3);
          if (L.parent < 0) {
            const int j = joint(L.joint_name);
            EXPECT_EQ(m_->jnt_type[j], mjJNT_FREE);
            const Mat3 R_GF = rotationFromVector(L.X_PF.rotation_rad);
            const Vec3 p_GF = L.X_PF.position_m;
            const int q = m_->jnt_qposadr[j], dv = m_->jnt_dofadr[j];
            Eigen::Map<Vec3>(d_->qpos + q) = p_GF + R_GF * p_FM;
            Eigen::Map<Eigen::Vector4d>(d_->qpos + q + 3) = mjQuat(R_GF * R_FM);
            Eigen::Map<Vec3>(d_->qvel + dv) = R_GF * v;
            Eigen::Map<Vec3>(d_->qvel + dv + 3) = R_FM.transpose() * w;
            D.block<3, 3>(du + 3, dv) = R_GF.transpose();
            D.block<3, 3>(du, dv + 3) = R_FM;
          } else {
            const char* suffix[] = {"_tx", "_ty", "_tz"};
            for (int a = 0; a < 3; ++a) {
              const int j = joint(L.joint_name + suffix[a]);
              EXPECT_EQ(m_->jnt_type[j], mjJNT_SLIDE);
              d_->qpos[m_->jnt_qposadr[j]] = p_FM[a];
              d_->qvel[m_->jnt_dofadr[j]] = v[a];
              D(du + 3 + a, m_->jnt_dofadr[j]) = 1;
            }
            const int j = joint(L.joint_name);
            EXPECT_EQ(m_->jnt_type[j], mjJNT_BALL);
            Eigen::Map<Eigen::Vector4d>(d_->qpos + m_->jnt_qposadr[j]) = mjQuat(R_FM);
            Eigen::Map<Vec3>(d_->qvel + m_->jnt_dofadr[j]) = R_FM.transpose() * w;
            D.block<3, 3>(du, m_->jnt_dofadr[j]) = R_FM;
          }
          break;
        }
      }
    }
    // The test's own mapping is consistent: u = D qvel.
    const Eigen::VectorXd qvel = Eigen::Map<const Eigen::VectorXd>(d_->qvel, nv);
    EXPECT_LT((D * qvel - u).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, u.norm()));

    mj_fwdPosition(m_.get(), d_.get());
    mj_fwdVelocity(m_.get(), d_.get());

    Errors e;
    // Frames: MuJoCo's body frame is the link's M frame.
    for (size_t l = 0; l < T.links.size(); ++l) {
      const SimTK::MobilizedBody& mb = system_.mobilizedBody(static_cast<int>(l));
      const SimTK::Transform X_GM = mb.getBodyTransform(s) * mb.getOutboardFrame(s);
      const int b = mj_name2id(m_.get(), mjOBJ_BODY, T.links[l].name.c_str());
      EXPECT_GE(b, 0);
      if (b < 0) continue;
      const Vec3 p(X_GM.p()[0], X_GM.p()[1], X_GM.p()[2]);
      Mat3 R_mj;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R_mj(i, j) = d_->xmat[9 * b + 3 * i + j];
      // Pin frames inside Simbody are turned (Z onto the axis); compare positions, and for
      // the rotation the frame of the link's body B: R_GB = R_GM R_BM^T.
      const Mat3 R_GB_mj = R_mj * rotationFromVector(T.links[l].X_LM.rotation_rad).transpose();
      const Mat3 R_GB = toEigen(mb.getBodyTransform(s).R());
      e.frames = std::max({e.frames, (Eigen::Map<const Vec3>(d_->xpos + 3 * b) - p).norm(),
                           (R_GB_mj - R_GB).norm()});
    }
    // Tendons, rows in model order.
    const int np = kin_.paths().size();
    EXPECT_EQ(m_->ntendon, np);
    if (m_->ntendon != np) return e;
    const Eigen::MatrixXd Js = Eigen::MatrixXd(k.J);
    const Eigen::MatrixXd Jmj_expected = Js * D;
    for (int i = 0; i < np; ++i) {
      const int t = mj_name2id(m_.get(), mjOBJ_TENDON, kin_.paths().names()[i].c_str());
      EXPECT_EQ(t, i);
      e.length = std::max(e.length, std::abs(d_->ten_length[i] - k.length_m[i]));
      const double v = k.lengthening_speed_m_per_s[i];
      e.velocity =
          std::max(e.velocity, std::abs(d_->ten_velocity[i] - v) / std::max(1.0, std::abs(v)));
      for (int j = 0; j < nv; ++j)
        e.jacobian = std::max(e.jacobian, std::abs(d_->ten_J[i * nv + j] - Jmj_expected(i, j)));
    }
    return e;
  }

  /// Random pose coordinates: rotations up to 2.5 rad, pin angles in [-pi, pi], free
  /// positions moved up to 0.1 m from the default.
  Eigen::VectorXd randomCoordinates(std::mt19937& rng) const {
    Eigen::VectorXd c = defaultCoordinates(system_.model(), topo());
    std::uniform_real_distribution<double> angle(-M_PI, M_PI), move(-0.1, 0.1);
    for (const Link& L : topo().links) {
      const int o = L.coord_offset;
      if (L.type == JointType::Pin) c[o] = angle(rng);
      if (L.type == JointType::Ball || L.type == JointType::Free)
        c.segment<3>(o) = test::randomRotationVector(rng, 2.5);
      if (L.type == JointType::Free)
        for (int a = 0; a < 3; ++a) c[o + 3 + a] += move(rng);
    }
    return c;
  }

  Eigen::VectorXd randomSpeeds(std::mt19937& rng) const {
    std::uniform_real_distribution<double> speed(-3, 3);
    Eigen::VectorXd u(topo().ndof);
    for (int i = 0; i < u.size(); ++i) u[i] = speed(rng);
    return u;
  }

  /// The default pose plus `poses` random ones; the largest errors over them.
  Errors run(int poses, unsigned seed) {
    std::mt19937 rng(seed);
    Errors all = compare(defaultCoordinates(system_.model(), topo()), randomSpeeds(rng));
    for (int p = 0; p < poses; ++p) all.max(compare(randomCoordinates(rng), randomSpeeds(rng)));
    return all;
  }

 private:
  std::string label_;
  SomatoSystem system_;
  StateWireKinematics kin_;
  std::unique_ptr<mjModel, MjDeleter> m_;
  std::unique_ptr<mjData, MjDeleter> d_;
};

void expectSmall(const Errors& e, const std::string& label) {
  std::printf(
      "[ oracle ] %-22s max |dl| %.2e m, max |dldot| %.2e (rel. to max(1,|v|)), "
      "max |dJ| %.2e, max frame error %.2e\n",
      label.c_str(), e.length, e.velocity, e.jacobian, e.frames);
  EXPECT_LE(e.length, 1e-9) << label;
  EXPECT_LE(e.velocity, 1e-9) << label;
  EXPECT_LE(e.jacobian, 1e-9) << label;
  EXPECT_LE(e.frames, 1e-9) << label;
}

class SmallModel : public ::testing::TestWithParam<const char*> {};

TEST_P(SmallModel, MatchesMuJoCo) {
  const std::string file = GetParam();
  const std::string label = file.substr(0, file.find('.'));
  Oracle oracle(loadModel(test::modelPath(file)), label);
  ASSERT_TRUE(oracle.ok());
  expectSmall(oracle.run(25, 12345), label);
}

INSTANTIATE_TEST_SUITE_P(Oracle, SmallModel,
                         ::testing::Values("arm_biceps.xml", "elbow_ligaments.xml",
                                           "pectoralis.xml", "leg_cartilage.xml"));

TEST(MuJoCoOracle, RandomModels) {
  // Every joint type, free joints at the root (MuJoCo free joint) and nested (slides + ball),
  // virtual links under ground and under bodies, via-points, cartilages.
  Errors all;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    test::RandomModelSpec spec;
    spec.bodies = 4 + seed % 6;
    spec.virtual_links = seed % 4;
    spec.wires = 12;
    spec.cartilages = 3;
    Oracle oracle(test::makeRandomModel(spec, seed), "random_" + std::to_string(seed));
    ASSERT_TRUE(oracle.ok());
    all.max(oracle.run(10, 1000 + seed));
  }
  expectSmall(all, "random models");
}

}  // namespace mujoco_oracle_test
}  // namespace somato
