#include <somato/plugin/kinematics/marker_ik.h>

#include <somato/core/math/so3.h>
#include <somato/core/model/custom_joint.h>
#include <somato/core/model/diagnostics.h>
#include <somato/plugin/system/convert.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace somato {

const char* toString(IkSolver s) { return s == IkSolver::GaussNewton ? "gn" : "assembler"; }

bool ikFrameFailed(StatusCode code) {
  return code == StatusCode::NoData || code == StatusCode::NumericalFailure;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A solved joint: its link, DOF block in the reduced vector, coordinate layout, ranges.
struct FreeJoint {
  int link = -1;
  JointType type = JointType::Ball;
  int dof = 0;  ///< first reduced DOF
  int ndof = 0;
  int coord = 0;  ///< first pose coordinate (full vector)
  int ncoord = 0;
  bool regularized = false;
  bool has_range = false;
  /// Steps in the pose coordinates c (rotation vector, position, angle) instead of u, so
  /// that the ranges are box bounds on the variables (joints with ranges, ranges on).
  bool cspace = false;
  double lo[6], hi[6];
  double ref[6];  ///< reference pose coordinates
  /// Custom joints: the resolved transform. Their variables are their coordinates (q = the
  /// u-integral, as a pin's angle) in u-space and c-space alike.
  std::shared_ptr<const CustomJointMap> custom;
};

/// Joints whose pose coordinates are Simbody's q, one per DOF (pin, custom).
bool scalarJoint(JointType t) { return t == JointType::Pin || t == JointType::Custom; }

/// The per-joint pose: rotation R_FM, position p_FM (free), angle (pin), coordinates (custom).
struct JointPose {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  double angle = 0;
  Vec3 r = Vec3::Zero();  ///< rotation vector of R (kept for c-space joints only)
  double q[6] = {0, 0, 0, 0, 0, 0};  ///< custom joints' coordinates (rad or m)
};

}  // namespace

// ---------------------------------------------------------------------------------------
// The Assembler's regularisation goal: lambda sum |c - c_ref|^2 / scale (scale = the
// Markers goal's normaliser, the sum of the used weights).
class IkRegularizationGoal : public SimTK::AssemblyCondition {
 public:
  IkRegularizationGoal(const SomatoSystem& sys, const std::vector<FreeJoint>& joints, double lambda)
      : SimTK::AssemblyCondition("somato regularization"),
        sys_(sys),
        joints_(joints),
        lambda_(lambda) {}
  double scale = 1;
  int calcGoal(const SimTK::State& s, SimTK::Real& goal) const override {
    goal = 0;
    for (const FreeJoint& j : joints_) {
      if (!j.regularized) continue;
      const SimTK::Transform X = sys_.mobilizedBody(j.link).getMobilizerTransform(s);
      double c[6] = {0};
      int n = 0;
      if (scalarJoint(j.type)) {
        for (int a = 0; a < j.ncoord; ++a) c[n++] = sys_.mobilizedBody(j.link).getOneQ(s, a);
      } else {
        const Vec3 r = vectorFromRotation(toEigen(X.R()));
        for (int a = 0; a < 3; ++a) c[n++] = r[a];
        if (j.type == JointType::Free)
          for (int a = 0; a < 3; ++a) c[n++] = X.p()[a];
      }
      for (int a = 0; a < n; ++a) goal += (c[a] - j.ref[a]) * (c[a] - j.ref[a]);
    }
    goal *= lambda_ / scale;
    return 0;
  }
  // dG/dq = N^-T dG/du (q'= N u), restricted to the Assembler's free q's.
  int calcGoalGradient(const SimTK::State& s, SimTK::Vector& gradient) const override {
    SimTK::Vector dGdu(s.getNU(), 0.0), dGdq;
    for (const FreeJoint& j : joints_) {
      if (!j.regularized) continue;
      const SimTK::MobilizedBody& mb = sys_.mobilizedBody(j.link);
      const int u0 = sys_.topology().links[j.link].dof_offset;
      if (scalarJoint(j.type)) {
        for (int a = 0; a < j.ncoord; ++a)
          dGdu[u0 + a] = 2 * lambda_ / scale * (mb.getOneQ(s, a) - j.ref[a]);
        continue;
      }
      const SimTK::Transform X = mb.getMobilizerTransform(s);
      const Vec3 r = vectorFromRotation(toEigen(X.R()));
      const Vec3 d = r - Vec3(j.ref[0], j.ref[1], j.ref[2]);
      const Vec3 gw = 2 * lambda_ / scale * (leftJacobianInverse(r).transpose() * d);
      for (int a = 0; a < 3; ++a) dGdu[u0 + a] = gw[a];
      if (j.type == JointType::Free)
        for (int a = 0; a < 3; ++a)
          dGdu[u0 + 3 + a] = 2 * lambda_ / scale * (X.p()[a] - j.ref[3 + a]);
    }
    sys_.matter().multiplyByNInv(s, true, dGdu, dGdq);
    const SimTK::Assembler& as = getAssembler();
    gradient.resize(as.getNumFreeQs());
    for (SimTK::Assembler::FreeQIndex fx(0); fx < as.getNumFreeQs(); ++fx)
      gradient[fx] = dGdq[as.getQIndexOfFreeQ(fx)];
    return 0;
  }

 private:
  const SomatoSystem& sys_;
  const std::vector<FreeJoint>& joints_;
  double lambda_;
};

struct MarkerIk::Impl {
  const SomatoSystem& sys;
  const Topology& topo;
  // Observed columns.
  struct Obs {
    int marker = -1;  ///< model marker, -1 unknown
    int link = -1;    ///< topology link (-1 ground)
    Vec3 p_L = Vec3::Zero();
    double weight = 0;
    int top = -1;  ///< deepest reduced DOF on its chain (-1: no solved DOF moves it)
  };
  std::vector<Obs> obs;
  std::vector<FreeJoint> joints;
  std::vector<int> reduced_of_full;  ///< full DOF -> reduced (-1)
  std::vector<int> full_of_reduced;
  std::vector<int> parent;  ///< reduced DOF -> previous reduced DOF on the chain
  std::vector<int> joint_of_reduced;
  std::vector<char> dof_rotation;      ///< reduced DOF is a rotation (else a translation)
  std::vector<double> var_lo, var_hi;  ///< box bounds of the variables (c-space joints), else -+inf
  int n = 0;
  int max_chain = 0;

  // Own forward kinematics of the links that carry markers and their ancestors (fk_links,
  // parent before child). Per link: X_PF, X_MB constant over a frame, X_FM of joints not
  // solved read from the state; X_GB, R_GF and the joint origin p_GM per evaluation.
  struct LinkFk {
    Mat3 R_PF = Mat3::Identity(), R_MB = Mat3::Identity(), R_FM = Mat3::Identity();
    Vec3 p_PF = Vec3::Zero(), p_MB = Vec3::Zero(), p_FM = Vec3::Zero();
    Mat3 R_GB = Mat3::Identity(), R_GF = Mat3::Identity();
    Vec3 p_GB = Vec3::Zero(), p_GM = Vec3::Zero();
  };
  /// Marker moments of a link's subtree (positions relative to the frame's centre c0, m):
  /// W = sum w, m = sum w p, M2 = sum w p p^T, f1 = sum w p x e, E = sum w e, N = sum w p e^T.
  struct LinkSums {
    double W = 0;
    Vec3 m = Vec3::Zero(), f1 = Vec3::Zero(), E = Vec3::Zero();
    Mat3 M2 = Mat3::Zero(), N = Mat3::Zero();
    void setZero() {
      W = 0;
      m.setZero();
      f1.setZero();
      E.setZero();
      M2.setZero();
      N.setZero();
    }
    void add(const LinkSums& o) {
      W += o.W;
      m += o.m;
      f1 += o.f1;
      E += o.E;
      M2 += o.M2;
      N += o.N;
    }
  };
  std::vector<int> fk_links;
  std::vector<int> link_joint;  ///< link -> solved joint (-1)
  std::vector<LinkFk> fk;
  std::vector<LinkSums> sums;
  Vec3 c0 = Vec3::Zero();  ///< centre of the frame's observations (m, G)

  // Scratch (no allocation per frame).
  PoseGeometry pose;
  // Symmetric n x n matrices with the tree's sparsity, stored by rows of the lower triangle:
  // row b holds (b,b), (b,anc_1(b)), (b,anc_2(b)), ... at row_start[b] + t, anc_t(b) =
  // anc[row_start[b] + t] (t = 0: b itself). The ancestors of anc_t(b) are anc_{t+1..}(b),
  // so the factorisation's updates are contiguous row operations.
  std::vector<int> row_start, anc;
  std::vector<double> H;   ///< J^T W J (+ lambda terms)
  std::vector<double> H2;  ///< second-order term sum w e . d2p
  std::vector<double> L;   ///< LTL factor of the damped, reduced matrix
  Eigen::VectorXd g, delta, work, step, pin, Hs;
  std::vector<Vec3> xi_w, xi_v, F1, F2,
      hh;              ///< per reduced DOF: twist (omega, v0 at c0), I_C xi, second-order vector
  Eigen::MatrixXd Jm;  ///< 3 x max_chain per observation, stacked: 3*nobs x max_chain
  Eigen::MatrixX3d err, pm;  ///< per observation: p - o, p (m, G)
  std::vector<char> used, fixed;
  std::vector<char> last_mask;
  StatusCode last_mask_status = StatusCode::Ok;
  std::string last_mask_message;
  std::vector<JointPose> cur, trial;

  // Assembler (made on first use).
  std::unique_ptr<SimTK::Assembler> assembler;
  SimTK::Markers* asm_markers = nullptr;
  IkRegularizationGoal* asm_reg = nullptr;
  SimTK::Array_<SimTK::Vec3> asm_obs;
  Eigen::VectorXd asm_last_q;

  bool root_only = false;  ///< cold start: only joints whose parent is ground move
  bool warm = false;       ///< the state holds a previous solution

  Impl(const SomatoSystem& s) : sys(s), topo(s.topology()) {}

  const SimTK::MobilizedBody& mb(int link) const { return sys.mobilizedBody(link); }

  void readPoses(const SimTK::State& s, std::vector<JointPose>& out) const {
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (j.type == JointType::Pin) {
        out[k].angle = mb(j.link).getOneQ(s, 0);
      } else if (j.type == JointType::Custom) {
        for (int a = 0; a < j.ndof; ++a) out[k].q[a] = mb(j.link).getOneQ(s, a);
      } else {
        const SimTK::Transform X = mb(j.link).getMobilizerTransform(s);
        out[k].R = toEigen(X.R());
        out[k].p = toEigen(X.p());
        if (j.cspace) out[k].r = vectorFromRotation(out[k].R);
      }
    }
  }

  /// Pose coordinates of joint k (size j.ncoord) into c.
  void coordinates(int k, const JointPose& P, double* c) const {
    const FreeJoint& j = joints[k];
    if (j.type == JointType::Pin) {
      c[0] = P.angle;
      return;
    }
    if (j.type == JointType::Custom) {
      for (int a = 0; a < j.ncoord; ++a) c[a] = P.q[a];
      return;
    }
    const Vec3 r = j.cspace ? P.r : vectorFromRotation(P.R);
    for (int a = 0; a < 3; ++a) c[a] = r[a];
    if (j.type == JointType::Free)
      for (int a = 0; a < 3; ++a) c[3 + a] = P.p[a];
  }

  /// Variable a of c-space joint k (pin angle, rotation-vector component, position).
  static double variable(const FreeJoint& j, const JointPose& P, int a) {
    if (j.type == JointType::Pin) return P.angle;
    if (j.type == JointType::Custom) return P.q[a];
    return a < 3 ? P.r[a] : P.p[a - 3];
  }
  /// Sets variable a of P (the rotation matrix is not updated).
  static void setVariable(const FreeJoint& j, JointPose& P, int a, double value) {
    if (j.type == JointType::Pin)
      P.angle = value;
    else if (j.type == JointType::Custom)
      P.q[a] = value;
    else if (a < 3)
      P.r[a] = value;
    else
      P.p[a - 3] = value;
  }

  void writePose(int k, const JointPose& P, SimTK::State& s) const {
    const FreeJoint& j = joints[k];
    const SimTK::MobilizedBody& m = mb(j.link);
    switch (j.type) {
      case JointType::Pin:
        m.setOneQ(s, 0, P.angle);
        break;
      case JointType::Ball:
        m.setQToFitRotation(s, toSimTK(P.R));
        break;
      case JointType::Free:
        m.setQToFitTransform(s, SimTK::Transform(toSimTK(P.R), toSimTK(P.p)));
        break;
      case JointType::Weld:
        break;
      case JointType::Custom:
        for (int a = 0; a < j.ndof; ++a) m.setOneQ(s, a, P.q[a]);
        break;
    }
  }

  /// Projects the c-space variables of P into their ranges; returns how many moved.
  int project(std::vector<JointPose>& P) const {
    int moved = 0;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (!j.cspace) continue;
      JointPose& T = P[k];
      bool any = false;
      for (int a = 0; a < j.ndof; ++a) {
        const double x = variable(j, T, a), y = std::min(std::max(x, j.lo[a]), j.hi[a]);
        if (y == x) continue;
        any = true;
        ++moved;
        setVariable(j, T, a, y);
      }
      if (any && !scalarJoint(j.type)) T.R = rotationFromVector(T.r);
    }
    return moved;
  }

  /// Number of c-space variables of P on a range limit.
  int activeLimits(const std::vector<JointPose>& P) const {
    int count = 0;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (!j.cspace) continue;
      for (int a = 0; a < j.ndof; ++a) {
        const double x = variable(j, P[k], a);
        if (x <= j.lo[a] || x >= j.hi[a]) ++count;
      }
    }
    return count;
  }

  /// Pose coordinates (indices into Topology::coordinate_names) of c-space variables of P on
  /// a range limit, appended to `out`.
  void limitedCoordinates(const std::vector<JointPose>& P, std::vector<int>& out) const {
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (!j.cspace) continue;
      for (int a = 0; a < j.ndof; ++a) {
        const double x = variable(j, P[k], a);
        if (x <= j.lo[a] || x >= j.hi[a]) out.push_back(j.coord + a);
      }
    }
  }

  /// Reads the per-frame constants of the own forward kinematics from a realized state.
  void readFrameConstants(const SimTK::State& s) {
    for (int l : fk_links) {
      const SimTK::MobilizedBody& m = mb(l);
      LinkFk& X = fk[l];
      const SimTK::Transform& X_PF = m.getInboardFrame(s);
      const SimTK::Transform X_MB = ~m.getOutboardFrame(s);
      X.R_PF = toEigen(X_PF.R());
      X.p_PF = toEigen(X_PF.p());
      X.R_MB = toEigen(X_MB.R());
      X.p_MB = toEigen(X_MB.p());
      if (link_joint[l] < 0) {
        const SimTK::Transform X_FM = m.getMobilizerTransform(s);
        X.R_FM = toEigen(X_FM.R());
        X.p_FM = toEigen(X_FM.p());
      }
    }
  }

  /// Forward kinematics of fk_links for joint poses P (the joints not solved as read).
  void forwardKinematics(const std::vector<JointPose>& P) {
    for (int l : fk_links) {
      LinkFk& X = fk[l];
      const int k = link_joint[l];
      if (k >= 0) {
        const FreeJoint& j = joints[k];
        if (j.type == JointType::Pin) {
          const double c = std::cos(P[k].angle), s = std::sin(P[k].angle);
          X.R_FM << c, -s, 0, s, c, 0, 0, 0, 1;  // Simbody's pin: about F's z axis
          X.p_FM.setZero();
        } else if (j.type == JointType::Custom) {
          customJointTransform(*j.custom, P[k].q, X.R_FM, X.p_FM);
        } else {
          X.R_FM = P[k].R;
          X.p_FM = j.type == JointType::Free ? P[k].p : Vec3::Zero();
        }
      }
      const int pl = topo.links[l].parent;
      if (pl < 0) {
        X.R_GF = X.R_PF;
        X.p_GM = X.p_PF + X.R_PF * X.p_FM;
      } else {
        const LinkFk& Pa = fk[pl];
        X.R_GF = Pa.R_GB * X.R_PF;
        X.p_GM = Pa.p_GB + Pa.R_GB * X.p_PF + X.R_GF * X.p_FM;
      }
      const Mat3 R_GM = X.R_GF * X.R_FM;
      X.R_GB = R_GM * X.R_MB;
      X.p_GB = X.p_GM + R_GM * X.p_MB;
    }
  }

  /// F at joint poses P: own forward kinematics, marker positions `pm` and errors `err`.
  double cost(const std::vector<JointPose>& P, const Eigen::MatrixX3d& o, double lambda) {
    forwardKinematics(P);
    double F = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!used[i]) continue;
      const Obs& m = obs[i];
      const Vec3 p = m.link < 0 ? m.p_L : Vec3(fk[m.link].p_GB + fk[m.link].R_GB * m.p_L);
      pm.row(i) = p.transpose();
      err.row(i) = (p - o.row(i).transpose()).transpose();
      F += m.weight * err.row(i).squaredNorm();
    }
    return F + regularizationCost(P, lambda);
  }

  /// Marker errors and weighted cost at a realized Simbody state (used markers only).
  double markerCost(const SimTK::State& s, const Eigen::MatrixX3d& o) {
    double F = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!used[i]) continue;
      const Obs& m = obs[i];
      const Vec3 p = toEigen(mb(m.link).getBodyTransform(s) * toSimTK(m.p_L));
      err.row(i) = (p - o.row(i).transpose()).transpose();
      F += m.weight * err.row(i).squaredNorm();
    }
    return F;
  }

  double regularizationCost(const std::vector<JointPose>& P, double lambda) const {
    if (lambda <= 0) return 0;
    double F = 0, c[6] = {0};
    for (size_t k = 0; k < joints.size(); ++k) {
      if (!joints[k].regularized) continue;
      coordinates(static_cast<int>(k), P[k], c);
      for (int a = 0; a < joints[k].ncoord; ++a)
        F += (c[a] - joints[k].ref[a]) * (c[a] - joints[k].ref[a]);
    }
    return lambda * F;
  }

  /// Fills Jm (per used observation, along its chain) at a realized state; uses `pose`.
  void markerChainJacobians(const SimTK::State& s) {
    sys.fillPoseGeometry(s, pose);
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!used[i]) continue;
      const Obs& m = obs[i];
      const Vec3 p = pose.pointInGround(m.link, m.p_L);
      int col = 0;
      for (int d = m.top; d >= 0; d = parent[d], ++col) {
        Jm.block<3, 1>(3 * i, col) = pose.dofPointVelocity(full_of_reduced[d], p);
      }
    }
  }

  /// Gradient g = J^T W e (+ lambda terms; half the gradient of F), the Gauss-Newton matrix
  /// H = J^T W J (+ lambda terms) and the second-order term H2 = sum_i w_i e_i . d2p_i over
  /// the variables (u, or c for c-space joints), at the pose of the last cost() call (`cur`).
  /// Composite-inertia form (as in the CRBA): a point of weight w at p contributes to every
  /// DOF above it, DOF a moves it by v_a = omega_a x p + v0_a, so
  ///   H_ab = xi_a^T I_C(b) xi_b, g_a = omega_a . sum w p x e + v0_a . sum w e,
  ///   H2_ab = omega_a . sum w (v_b x e)   (a above b in another joint),
  /// with the subtree moments of LinkSums; O(links + DOF x depth), no per-marker Jacobian.
  void buildModel(const std::vector<JointPose>& P, double lambda) {
    for (int l : fk_links) sums[l].setZero();
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!used[i] || obs[i].top < 0) continue;
      LinkSums& S = sums[obs[i].link];
      const double w = obs[i].weight;
      const Vec3 p = pm.row(i).transpose() - c0, e = err.row(i).transpose();
      S.W += w;
      S.m += w * p;
      S.M2 += (w * p) * p.transpose();
      S.f1 += w * p.cross(e);
      S.E += w * e;
      S.N += (w * p) * e.transpose();
    }
    for (size_t q = fk_links.size(); q-- > 0;) {
      const int l = fk_links[q], pl = topo.links[l].parent;
      if (pl >= 0) sums[pl].add(sums[l]);
    }
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      const LinkFk& X = fk[j.link];
      const LinkSums& S = sums[j.link];
      const Vec3 o = X.p_GM - c0;
      Vec3 w_u[6], v_u[6];
      if (j.type == JointType::Pin) {
        w_u[0] = X.R_GF.col(2);
        v_u[0] = o.cross(w_u[0]);
      } else if (j.type == JointType::Custom) {  // twist (w, v at M's origin) moved to c0
        Vec3 w_F[6], v_F[6];
        customJointTwists(*j.custom, P[k].q, w_F, v_F);
        for (int a = 0; a < j.ndof; ++a) {
          w_u[a] = X.R_GF * w_F[a];
          v_u[a] = o.cross(w_u[a]) + X.R_GF * v_F[a];
        }
      } else {
        for (int a = 0; a < 3; ++a) {
          w_u[a] = X.R_GF.col(a);
          v_u[a] = o.cross(w_u[a]);
        }
        if (j.type == JointType::Free)
          for (int a = 0; a < 3; ++a) {
            w_u[3 + a].setZero();
            v_u[3 + a] = X.R_GF.col(a);
          }
      }
      Mat3 Jl = Mat3::Identity();
      const bool crot = j.cspace && !scalarJoint(j.type);
      if (crot) Jl = leftJacobian(P[k].r);
      for (int a = 0; a < j.ndof; ++a) {
        const int d = j.dof + a;
        if (crot && a < 3) {  // d/dc = d/du Jl(c)
          xi_w[d] = w_u[0] * Jl(0, a) + w_u[1] * Jl(1, a) + w_u[2] * Jl(2, a);
          xi_v[d] = o.cross(xi_w[d]);
        } else {
          xi_w[d] = w_u[a];
          xi_v[d] = v_u[a];
        }
        const Vec3& w = xi_w[d];
        const Vec3& v = xi_v[d];
        const double trM2 = S.M2.trace(), trN = S.N.trace();
        F1[d] = trM2 * w - S.M2 * w + S.m.cross(v);
        F2[d] = S.W * v - S.m.cross(w);
        g[d] = w.dot(S.f1) + v.dot(S.E);
        hh[d] = S.N * w - trN * w + v.cross(S.E);
      }
      if (crot) {
        // Curvature of the map c -> R: sum_m g_u,m d2u_m/dc_i dc_j, symmetrised, with
        // dJl/dc_i by central differences (only on c-space joints).
        Vec3 gu;
        for (int m = 0; m < 3; ++m) gu[m] = w_u[m].dot(S.f1) + v_u[m].dot(S.E);
        Mat3 M;
        const double h = 1e-6;
        for (int i = 0; i < 3; ++i) {
          Vec3 rp = P[k].r, rm = P[k].r;
          rp[i] += h;
          rm[i] -= h;
          const Mat3 dJ = (leftJacobian(rp) - leftJacobian(rm)) / (2 * h);
          M.row(i) = (dJ.transpose() * gu).transpose();
        }
        curv[k] = 0.5 * (M + M.transpose());
      }
    }
    for (int b = 0; b < n; ++b) {
      const int jb = joint_of_reduced[b];
      for (int q = row_start[b]; q < row_start[b + 1]; ++q) {
        const int a = anc[q];
        H[q] = xi_w[a].dot(F1[b]) + xi_v[a].dot(F2[b]);
        double s = 0;
        if (joint_of_reduced[a] != jb)
          s = xi_w[a].dot(hh[b]);
        else if (dof_rotation[a] && dof_rotation[b])
          s = 0.5 * (xi_w[a].dot(hh[b]) + xi_w[b].dot(hh[a]));
        H2[q] = s;
      }
    }
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (!j.cspace || scalarJoint(j.type)) continue;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b <= a; ++b) H2[at(j.dof + a, j.dof + b)] += curv[k](a, b);
    }
    if (lambda <= 0) return;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (!j.regularized) continue;
      double c[6] = {0};
      coordinates(static_cast<int>(k), P[k], c);
      if (scalarJoint(j.type)) {
        for (int a = 0; a < j.ncoord; ++a) {
          H[at(j.dof + a, j.dof + a)] += lambda;
          g[j.dof + a] += lambda * (c[a] - j.ref[a]);
        }
        continue;
      }
      // c-space: dc/dvar = I; u-space: dc/du = Jl^-1(c).
      const Mat3 A = j.cspace ? Mat3::Identity() : leftJacobianInverse(Vec3(c[0], c[1], c[2]));
      const Mat3 AtA = A.transpose() * A;
      const Vec3 dr(c[0] - j.ref[0], c[1] - j.ref[1], c[2] - j.ref[2]);
      const Vec3 Atd = A.transpose() * dr;
      for (int a = 0; a < 3; ++a) {
        g[j.dof + a] += lambda * Atd[a];
        for (int b = 0; b <= a; ++b) H[at(j.dof + a, j.dof + b)] += lambda * AtA(a, b);
      }
      if (j.type == JointType::Free)
        for (int a = 3; a < 6; ++a) {
          H[at(j.dof + a, j.dof + a)] += lambda;
          g[j.dof + a] += lambda * (c[a] - j.ref[a]);
        }
    }
  }
  std::vector<Mat3> curv;  ///< per joint: c-space curvature term (see buildModel)

  /// Solves (H [+ H2] + mu I) x = rhs over the free variables (x = 0 on `fixed`) by
  /// Featherstone's LTL factorisation on the tree sparsity (no fill-in). Returns false if
  /// the matrix is not positive definite.
  bool solveDamped(double mu, bool newton, const Eigen::VectorXd& rhs, Eigen::VectorXd& x) {
    for (int b = 0; b < n; ++b)
      for (int q = row_start[b]; q < row_start[b + 1]; ++q)
        L[q] = fixed[b] || fixed[anc[q]] ? 0.0 : newton ? H[q] + H2[q] : H[q];
    for (int a = 0; a < n; ++a) L[row_start[a]] = fixed[a] ? 1.0 : L[row_start[a]] + mu;
    for (int k = n - 1; k >= 0; --k) {
      double* Lk = &L[row_start[k]];
      const int len = row_start[k + 1] - row_start[k];
      if (!(Lk[0] > 0)) return false;
      Lk[0] = std::sqrt(Lk[0]);
      const double inv = 1 / Lk[0];
      for (int t = 1; t < len; ++t) Lk[t] *= inv;
      for (int t = 1; t < len; ++t) {
        double* Li = &L[row_start[anc[row_start[k] + t]]];  // row of anc_t(k): length len - t
        const double c = Lk[t];
        for (int u = 0; u < len - t; ++u) Li[u] -= c * Lk[t + u];
      }
    }
    // H = L^T L: solve L^T z = rhs (from the leaves), then L x = z (from the root).
    x = rhs;
    for (int k = 0; k < n; ++k)
      if (fixed[k]) x[k] = 0;
    for (int k = n - 1; k >= 0; --k) {
      const int r0 = row_start[k], r1 = row_start[k + 1];
      x[k] /= L[r0];
      for (int q = r0 + 1; q < r1; ++q) x[anc[q]] -= L[q] * x[k];
    }
    for (int k = 0; k < n; ++k) {
      const int r0 = row_start[k], r1 = row_start[k + 1];
      for (int q = r0 + 1; q < r1; ++q) x[k] -= L[q] * x[anc[q]];
      x[k] /= L[r0];
    }
    return true;
  }

  /// Storage index of (row, col), col an ancestor of row or row itself in the same joint.
  int at(int row, int col) const { return row_start[row] + (row - col); }

  /// y = (H [+ H2]) d.
  void multiply(const Eigen::VectorXd& d, bool newton, Eigen::VectorXd& y) const {
    y.setZero();
    for (int b = 0; b < n; ++b) {
      const int r0 = row_start[b];
      y[b] += (newton ? H[r0] + H2[r0] : H[r0]) * d[b];
      for (int q = r0 + 1; q < row_start[b + 1]; ++q) {
        const double v = newton ? H[q] + H2[q] : H[q];
        y[b] += v * d[anc[q]];
        y[anc[q]] += v * d[b];
      }
    }
  }

  /// d^T (H [+ H2]) d.
  double quadratic(const Eigen::VectorXd& d, bool newton) const {
    double s = 0;
    for (int b = 0; b < n; ++b) {
      const int r0 = row_start[b];
      s += (newton ? H[r0] + H2[r0] : H[r0]) * d[b] * d[b];
      for (int q = r0 + 1; q < row_start[b + 1]; ++q)
        s += 2 * (newton ? H[q] + H2[q] : H[q]) * d[b] * d[anc[q]];
    }
    return s;
  }

  /// trial = cur (+) step, projected into the ranges when `bounded`; `step` becomes the
  /// variable change actually taken. Returns the largest change; `clipped` if a variable was
  /// stopped at a limit.
  double applyStep(Eigen::VectorXd& dx, bool bounded, bool& clipped) {
    double max_change = 0;
    clipped = false;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      JointPose& T = trial[k];
      const JointPose& C = cur[k];
      if (j.type == JointType::Pin) {
        T.angle = C.angle + dx[j.dof];
      } else if (j.type == JointType::Custom) {
        for (int a = 0; a < j.ndof; ++a) T.q[a] = C.q[a] + dx[j.dof + a];
      } else if (!j.cspace) {
        T.R = rotationFromVector(dx.segment<3>(j.dof)) * C.R;
        if (j.type == JointType::Free) T.p = C.p + dx.segment<3>(j.dof + 3);
      } else {
        T.r = C.r + dx.segment<3>(j.dof);
        if (j.type == JointType::Free) T.p = C.p + dx.segment<3>(j.dof + 3);
      }
      if (bounded && j.cspace)
        for (int a = 0; a < j.ndof; ++a) {
          const double x = variable(j, T, a), y = std::min(std::max(x, j.lo[a]), j.hi[a]);
          if (y == x) continue;
          clipped = true;
          setVariable(j, T, a, y);
          dx[j.dof + a] = y - variable(j, C, a);
        }
      if (j.cspace && !scalarJoint(j.type)) T.R = rotationFromVector(T.r);
      for (int a = 0; a < j.ndof; ++a) max_change = std::max(max_change, std::abs(dx[j.dof + a]));
    }
    return max_change;
  }

  /// Levenberg-Marquardt (projected Newton on the ranges) from the state's pose.
  void gaussNewton(const Eigen::MatrixX3d& o, SimTK::State& state, const IkOptions& opt,
                   IkFrameResult& res) {
    const SimTK::MultibodySystem& mbs = sys.system();
    const double lambda = opt.regularization;
    readPoses(state, cur);
    readFrameConstants(state);
    c0.setZero();
    int nu = 0;
    for (size_t i = 0; i < obs.size(); ++i)
      if (used[i]) {
        c0 += o.row(i).transpose();
        ++nu;
      }
    if (nu) c0 /= nu;
    res.iterations = 0;
    const bool bounded = opt.respect_ranges;
    if (bounded) project(cur);
    StatusCode st = StatusCode::Ok;
    if (!warm) {  // cold start: place the root first, with the rest of the body rigid
      root_only = true;
      st = runLM(o, opt, bounded, res);
      root_only = false;
    }
    st = runLM(o, opt, bounded, res);
    for (size_t k = 0; k < joints.size(); ++k) writePose(static_cast<int>(k), cur[k], state);
    mbs.realize(state, SimTK::Stage::Position);
    res.cost = markerCost(state, o) + regularizationCost(cur, lambda);
    res.ranges_active = bounded ? activeLimits(cur) : 0;
    if (res.ranges_active > 0) limitedCoordinates(cur, res.limited_coordinates);
    res.status.code = st;
    if (st == StatusCode::IterationLimit)
      res.status.message = "no convergence in " + std::to_string(opt.max_iterations) +
                           " iterations (pose = last iterate)";
  }

  /// One LM run from `cur`; leaves the best pose in `cur`. Per iteration: the variables at a
  /// range limit whose gradient points outwards are held (the active set), a damped Newton
  /// step (Gauss-Newton matrix + second-order term; Gauss-Newton alone where that is not
  /// positive definite) is taken on the others, projected into the ranges, and kept if F
  /// decreases; the damping follows Nielsen's rule on the ratio of actual to predicted
  /// decrease of the projected step.
  StatusCode runLM(const Eigen::MatrixX3d& o, const IkOptions& opt, bool bounded,
                   IkFrameResult& res) {
    const double lambda = opt.regularization;
    double F = cost(cur, o, lambda);
    buildModel(cur, lambda);
    double maxdiag = 0;
    for (int a = 0; a < n; ++a) maxdiag = std::max(maxdiag, H[row_start[a]]);
    const double mu_floor = 1e-14 * std::max(maxdiag, 1e-30);
    double mu = std::max(1e-9 * maxdiag, mu_floor), nu = 2;
    int rejected = 0;
    for (int it = 0; it < opt.max_iterations; ++it) {
      ++res.iterations;
      // Active set: held variables.
      for (int d = 0; d < n; ++d) {
        const FreeJoint& j = joints[joint_of_reduced[d]];
        fixed[d] = root_only && topo.links[j.link].parent >= 0;
        if (bounded && j.cspace && !fixed[d]) {
          const double x = variable(j, cur[joint_of_reduced[d]], d - j.dof);
          fixed[d] = (x <= var_lo[d] && g[d] > 0) || (x >= var_hi[d] && g[d] < 0);
        }
      }
      work = -g;
      // Newton where H + H2 + mu I is positive definite, else Gauss-Newton. (Measured on
      // bench_ik: raising mu until the Newton matrix is positive definite, or retrying a
      // rejected Newton step with Gauss-Newton, took more iterations.)
      bool newton = true;
      if (!solveDamped(mu, true, work, delta)) {
        newton = false;
        if (!solveDamped(mu, false, work, delta)) {
          mu = std::max(mu * 10, 1e-9 * maxdiag + mu_floor);
          continue;
        }
      }
      // Free variables the step would carry across a limit are put on it (held there) and
      // the others re-solved with that displacement: the minimiser of the damped model on
      // that face, instead of a projection that need not descend.
      bool pinned = false;
      if (bounded) {
        pin.setZero();
        for (int pass = 0; pass < 8; ++pass) {
          bool more = false;
          for (int d = 0; d < n; ++d) {
            if (fixed[d]) continue;
            const FreeJoint& j = joints[joint_of_reduced[d]];
            if (!j.cspace) continue;
            const double x = variable(j, cur[joint_of_reduced[d]], d - j.dof), y = x + delta[d];
            if (y < var_lo[d] || y > var_hi[d]) {
              pin[d] = (y < var_lo[d] ? var_lo[d] : var_hi[d]) - x;
              fixed[d] = 1;
              more = true;
            }
          }
          if (!more) break;
          pinned = true;
          multiply(pin, newton, Hs);
          work = -g - Hs;
          if (!solveDamped(mu, newton, work, delta)) break;
          for (int d = 0; d < n; ++d)
            if (pin[d] != 0) delta[d] = pin[d];
        }
      }
      // Trust limit: no variable moves more than 1 rad (or m) in one step, so that a cold
      // start far from the markers does not jump into a flipped pose.
      const double big = delta.cwiseAbs().maxCoeff();
      const double alpha = big > 1.0 ? 1.0 / big : 1.0;
      step = alpha * delta;
      bool clipped = false;
      const double change = applyStep(step, bounded, clipped);
      const double F_new = cost(trial, o, lambda);
      const double pred = -2 * g.dot(step) - quadratic(step, newton);
      // Stopping: the step is below step_tolerance, or a nearly undamped full Newton step that
      // no limit stops promises less than cost_tolerance * F (a noisy fit never reaches 0).
      const bool small_model = alpha == 1 && !clipped && !pinned && mu <= 1e-6 * maxdiag &&
                               pred <= opt.cost_tolerance * F + 1e-300;
      // (A small model ends the run even if F_new exceeds F by rounding: the current pose
      // already passes the test.)
      if (change <= opt.step_tolerance || small_model) {
        if (F_new <= F) cur.swap(trial);
        return StatusCode::Ok;
      }
      if (F_new < F) {
        const double rho = pred > 0 ? (F - F_new) / pred : 1;
        cur.swap(trial);
        F = F_new;
        buildModel(cur, lambda);
        mu *= std::max(1.0 / 3, 1 - std::pow(2 * rho - 1, 3));
        mu = std::max(mu, mu_floor);
        nu = 2;
        rejected = 0;
      } else {
        mu *= nu;
        nu *= 2;
        if (++rejected > 40) return StatusCode::Ok;  // no damped step decreases F
      }
    }
    return StatusCode::IterationLimit;
  }

  /// Rank of the weighted marker Jacobian over the solved DOF, for the used markers or for
  /// every known marker (after markerChainJacobians for those rows).
  int markerRank(const std::vector<char>& rows) const {
    int m = 0;
    for (size_t i = 0; i < obs.size(); ++i) m += rows[i] ? 3 : 0;
    if (m == 0 || n == 0) return 0;
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, n);
    int r = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!rows[i]) continue;
      const double sw = std::sqrt(obs[i].weight);
      int col = 0;
      for (int d = obs[i].top; d >= 0; d = parent[d], ++col)
        J.block<3, 1>(r, d) = sw * Jm.block<3, 1>(3 * i, col);
      r += 3;
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J);
    qr.setThreshold(1e-9);
    return static_cast<int>(qr.rank());
  }
};

MarkerIk::MarkerIk(const SomatoSystem& system, const std::vector<std::string>& observed_names,
                   IkOptions options)
    : system_(system), options_(std::move(options)), impl_(std::make_unique<Impl>(system)) {
  const Model& model = system.model();
  const Topology& topo = system.topology();
  Impl& I = *impl_;
  std::vector<Diagnostic> problems;
  const std::string file = model.source_file;

  // Weights.
  std::vector<double> weight(model.markers.size());
  for (size_t m = 0; m < model.markers.size(); ++m) weight[m] = model.markers[m].weight;
  for (const auto& [name, w] : options_.weights) {
    const int m = model.findMarker(name);
    if (m < 0)
      problems.push_back({file, 0, "weight", name, "no marker of that name in the model"});
    else if (!std::isfinite(w) || w < 0)
      problems.push_back(
          {file, 0, "weight", name, "weight must be finite and >= 0, got " + std::to_string(w)});
    else
      weight[m] = w;
  }

  // Observations.
  std::vector<char> seen(model.markers.size(), 0);
  int matched = 0;
  observed_ = observed_names;
  for (const std::string& name : observed_names) {
    Impl::Obs o;
    o.marker = model.findMarker(name);
    if (o.marker < 0) {
      unknown_.push_back(name);
    } else {
      const Marker& mk = model.markers[o.marker];
      o.link = topo.findLink(mk.body);
      o.p_L = mk.position_m;
      o.weight = weight[o.marker];
      seen[o.marker] = 1;
      ++matched;
    }
    I.obs.push_back(o);
  }
  for (size_t m = 0; m < model.markers.size(); ++m)
    if (!seen[m]) unobserved_.push_back(model.markers[m].name);
  if (observed_names.empty()) {
    problems.push_back(
        {file, 0, "markers", "",
         "the motion file has no markers (no point data to fit model '" + model.name + "' to)"});
  } else if (matched == 0) {
    std::string list;
    for (size_t k = 0; k < observed_names.size() && k < 12; ++k)
      list += (k ? ", " : "") + observed_names[k];
    if (observed_names.size() > 12) list += ", ...";
    problems.push_back({file, 0, "markers", "",
                        "none of the " + std::to_string(observed_names.size()) +
                            " marker names of the motion file (" + list +
                            ") is a marker of model '" + model.name + "' (" +
                            std::to_string(model.markers.size()) + " markers)"});
  }

  // Solved joints.
  std::vector<int> links;
  if (options_.joints.empty()) {
    std::vector<char> marked(topo.links.size(), 0);
    for (const Marker& mk : model.markers) {
      for (int l = topo.findLink(mk.body); l >= 0; l = topo.links[l].parent) marked[l] = 1;
    }
    for (size_t l = 0; l < topo.links.size(); ++l)
      if (marked[l] && !topo.links[l].is_virtual && topo.links[l].dof_count > 0)
        links.push_back(static_cast<int>(l));
  } else {
    for (const std::string& jn : options_.joints) {
      int found = -1;
      for (size_t l = 0; l < topo.links.size(); ++l)
        if (topo.links[l].joint_name == jn) found = static_cast<int>(l);
      if (found < 0)
        problems.push_back({file, 0, "joint", jn, "no joint of that name in the model"});
      else if (topo.links[found].is_virtual)
        problems.push_back({file, 0, "joint", jn, "is a virtual link; markers do not observe it"});
      else if (topo.links[found].dof_count == 0)
        problems.push_back({file, 0, "joint", jn, "has no degree of freedom"});
      else
        links.push_back(found);
    }
    std::sort(links.begin(), links.end());
    links.erase(std::unique(links.begin(), links.end()), links.end());
  }
  if (!problems.empty()) throw InputError(std::move(problems));

  const Eigen::VectorXd ref = defaultCoordinates(model, topo);
  I.reduced_of_full.assign(topo.ndof, -1);
  std::vector<int>& link_joint = I.link_joint;
  link_joint.assign(topo.links.size(), -1);
  for (int l : links) {
    const Link& L = topo.links[l];
    FreeJoint j;
    j.link = l;
    j.type = L.type;
    j.dof = I.n;
    j.ndof = L.dof_count;
    j.coord = L.coord_offset;
    j.ncoord = L.coord_count;
    j.regularized = L.parent >= 0 && options_.regularization > 0;
    for (int a = 0; a < 6; ++a) {
      j.lo[a] = -kInf;
      j.hi[a] = kInf;
      j.ref[a] = 0;
    }
    for (int a = 0; a < j.ncoord; ++a) j.ref[a] = ref[j.coord + a];
    static const char* kFree[6] = {"rx", "ry", "rz", "px", "py", "pz"};
    const Joint& J = model.joints[L.joint];
    if (L.type == JointType::Custom) {  // ranges of clamped coordinates
      j.custom = std::make_shared<const CustomJointMap>(resolveCustomJoint(J));
      for (int a = 0; a < j.ncoord; ++a)
        if (J.coordinates[a].clamped) {
          j.lo[a] = J.coordinates[a].min;
          j.hi[a] = J.coordinates[a].max;
          j.has_range = true;
        }
    }
    for (const CoordinateRange& r : J.ranges)
      for (int a = 0; a < j.ncoord; ++a)
        if ((L.type == JointType::Pin && r.coordinate == "angle") ||
            (L.type != JointType::Pin && r.coordinate == kFree[a])) {
          j.lo[a] = r.min;
          j.hi[a] = r.max;
          j.has_range = true;
        }
    j.cspace = j.has_range && options_.respect_ranges;
    for (int a = 0; a < L.dof_count; ++a) {
      I.reduced_of_full[L.dof_offset + a] = I.n + a;
      I.full_of_reduced.push_back(L.dof_offset + a);
      I.joint_of_reduced.push_back(static_cast<int>(I.joints.size()));
      // Custom joints: no second-order term between their own DOFs (Gauss-Newton there).
      I.dof_rotation.push_back(L.type == JointType::Pin || (L.type != JointType::Custom && a < 3));
      I.var_lo.push_back(j.cspace ? j.lo[a] : -kInf);
      I.var_hi.push_back(j.cspace ? j.hi[a] : kInf);
    }
    link_joint[l] = static_cast<int>(I.joints.size());
    I.joints.push_back(j);
    I.n += L.dof_count;
    joint_names_.push_back(L.joint_name);
  }
  nfree_ = I.n;
  // Chains: a DOF's parent is the previous DOF of its joint, else the last DOF of the
  // nearest solved ancestor joint.
  auto lastDofAbove = [&](int link) {  // deepest reduced DOF at or above `link`
    for (int l = link; l >= 0; l = topo.links[l].parent)
      if (link_joint[l] >= 0) {
        const FreeJoint& j = I.joints[link_joint[l]];
        return j.dof + j.ndof - 1;
      }
    return -1;
  };
  I.parent.assign(I.n, -1);
  for (const FreeJoint& j : I.joints)
    for (int a = 0; a < j.ndof; ++a)
      I.parent[j.dof + a] = a > 0 ? j.dof + a - 1 : lastDofAbove(topo.links[j.link].parent);
  for (Impl::Obs& o : I.obs) {
    if (o.marker < 0) continue;
    o.top = lastDofAbove(o.link);
    int len = 0;
    for (int d = o.top; d >= 0; d = I.parent[d]) ++len;
    I.max_chain = std::max(I.max_chain, len);
  }
  // Own forward kinematics: the links of the observed markers and their ancestors.
  std::vector<char> on_chain(topo.links.size(), 0);
  for (const Impl::Obs& o : I.obs)
    if (o.marker >= 0)
      for (int l = o.link; l >= 0; l = topo.links[l].parent) on_chain[l] = 1;
  for (size_t l = 0; l < topo.links.size(); ++l)
    if (on_chain[l]) I.fk_links.push_back(static_cast<int>(l));  // parent before child
  I.fk.resize(topo.links.size());
  I.sums.resize(topo.links.size());
  I.row_start.assign(1, 0);
  for (int b = 0; b < I.n; ++b) {
    for (int a = b; a >= 0; a = I.parent[a]) I.anc.push_back(a);
    I.row_start.push_back(static_cast<int>(I.anc.size()));
  }
  I.H.assign(I.anc.size(), 0.0);
  I.H2.assign(I.anc.size(), 0.0);
  I.L.assign(I.anc.size(), 0.0);
  I.pin = Eigen::VectorXd::Zero(I.n);
  I.Hs = Eigen::VectorXd::Zero(I.n);
  I.g = Eigen::VectorXd::Zero(I.n);
  I.delta.resize(I.n);
  I.work.resize(I.n);
  I.step.resize(I.n);
  for (auto* v : {&I.xi_w, &I.xi_v, &I.F1, &I.F2, &I.hh}) v->assign(I.n, Vec3::Zero());
  I.fixed.assign(I.n, 0);
  I.curv.assign(I.joints.size(), Mat3::Zero());
  I.Jm = Eigen::MatrixXd::Zero(3 * I.obs.size(), std::max(1, I.max_chain));
  I.err = Eigen::MatrixX3d::Zero(I.obs.size(), 3);
  I.pm = Eigen::MatrixX3d::Zero(I.obs.size(), 3);
  I.used.assign(I.obs.size(), 0);
  I.cur.resize(I.joints.size());
  I.trial.resize(I.joints.size());
}

MarkerIk::~MarkerIk() = default;

std::vector<std::string> MarkerIk::fittedMarkerNames() const {
  std::vector<std::string> names;
  for (const Impl::Obs& o : impl_->obs)
    names.push_back(o.marker >= 0 && o.weight > 0 ? system_.model().markers[o.marker].name : "");
  return names;
}

Eigen::MatrixX3d MarkerIk::markerPositions(const SimTK::State& state) const {
  Eigen::MatrixX3d P(impl_->obs.size(), 3);
  for (size_t i = 0; i < impl_->obs.size(); ++i) {
    const Impl::Obs& o = impl_->obs[i];
    if (o.marker < 0) {
      P.row(i).setConstant(kNaN);
      continue;
    }
    P.row(i) =
        toEigen(system_.mobilizedBody(o.link).getBodyTransform(state) * toSimTK(o.p_L)).transpose();
  }
  return P;
}

Eigen::MatrixXd MarkerIk::markerJacobian(const SimTK::State& state) const {
  const Topology& topo = system_.topology();
  PoseGeometry pose;
  system_.fillPoseGeometry(state, pose);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3 * impl_->obs.size(), topo.ndof);
  for (size_t i = 0; i < impl_->obs.size(); ++i) {
    const Impl::Obs& o = impl_->obs[i];
    if (o.marker < 0) continue;
    const Vec3 p = pose.pointInGround(o.link, o.p_L);
    for (int l = o.link; l >= 0; l = topo.links[l].parent) {
      const Link& L = topo.links[l];
      for (int D = L.dof_offset; D < L.dof_offset + L.dof_count; ++D)
        J.block<3, 1>(3 * i, D) = pose.dofPointVelocity(D, p);
    }
  }
  return J;
}

double MarkerIk::localModel(const Eigen::MatrixX3d& o, const SimTK::State& state,
                            Eigen::VectorXd& gradient, Eigen::MatrixXd& hessian,
                            bool second_order) {
  Impl& I = *impl_;
  if (o.rows() != static_cast<int>(I.obs.size()))
    throw std::invalid_argument("MarkerIk::localModel: expected " + std::to_string(I.obs.size()) +
                                " observation rows, got " + std::to_string(o.rows()));
  int nu = 0;
  I.c0.setZero();
  for (size_t i = 0; i < I.obs.size(); ++i) {
    I.used[i] = I.obs[i].marker >= 0 && I.obs[i].weight > 0 && o.row(i).allFinite();
    if (I.used[i]) {
      I.c0 += o.row(i).transpose();
      ++nu;
    }
  }
  if (nu) I.c0 /= nu;
  I.readPoses(state, I.cur);
  I.readFrameConstants(state);
  const double F = I.cost(I.cur, o, options_.regularization);
  I.buildModel(I.cur, options_.regularization);
  gradient = 2 * I.g;
  hessian = Eigen::MatrixXd::Zero(I.n, I.n);
  for (int b = 0; b < I.n; ++b)
    for (int q = I.row_start[b]; q < I.row_start[b + 1]; ++q)
      hessian(b, I.anc[q]) = hessian(I.anc[q], b) = 2 * (I.H[q] + (second_order ? I.H2[q] : 0.0));
  return F;
}

void MarkerIk::stepState(const Eigen::VectorXd& dx, SimTK::State& state) {
  Impl& I = *impl_;
  if (dx.size() != I.n)
    throw std::invalid_argument("MarkerIk::stepState: expected " + std::to_string(I.n) +
                                " variables, got " + std::to_string(dx.size()));
  system_.system().realize(state, SimTK::Stage::Position);
  I.readPoses(state, I.cur);
  Eigen::VectorXd step = dx;
  bool clipped = false;
  I.applyStep(step, false, clipped);
  for (size_t k = 0; k < I.joints.size(); ++k) I.writePose(static_cast<int>(k), I.trial[k], state);
  system_.system().realize(state, SimTK::Stage::Position);
}

IkFrameResult MarkerIk::solveFrame(const Eigen::MatrixX3d& o, SimTK::State& state) {
  Impl& I = *impl_;
  if (o.rows() != static_cast<int>(I.obs.size()))
    throw std::invalid_argument("MarkerIk::solveFrame: expected " + std::to_string(I.obs.size()) +
                                " observation rows, got " + std::to_string(o.rows()));
  IkFrameResult res;
  const SimTK::MultibodySystem& mbs = system_.system();
  mbs.realize(state, SimTK::Stage::Position);
  res.marker_errors_m = Eigen::VectorXd::Constant(I.obs.size(), kNaN);
  // Usable markers; a marker exactly at the origin is missing when others are elsewhere.
  int at_origin = 0, elsewhere = 0;
  for (size_t i = 0; i < I.obs.size(); ++i) {
    const Impl::Obs& m = I.obs[i];
    I.used[i] = m.marker >= 0 && m.weight > 0 && o.row(i).allFinite();
    if (I.used[i]) (o.row(i).isZero(0) ? at_origin : elsewhere)++;
  }
  if (at_origin > 0 && elsewhere > 0) {
    res.markers_at_origin = at_origin;
    for (size_t i = 0; i < I.obs.size(); ++i)
      if (I.used[i] && o.row(i).isZero(0)) I.used[i] = 0;
  }
  double wsum = 0;
  Vec3 centre = Vec3::Zero();
  for (size_t i = 0; i < I.obs.size(); ++i)
    if (I.used[i]) {
      ++res.markers_used;
      wsum += I.obs[i].weight;
      centre += o.row(i).transpose();
    }
  auto finishStats = [&](const SimTK::State& s) {
    double ss = 0, mx = 0;
    for (size_t i = 0; i < I.obs.size(); ++i) {
      if (!I.used[i]) continue;
      const Vec3 p =
          toEigen(system_.mobilizedBody(I.obs[i].link).getBodyTransform(s) * toSimTK(I.obs[i].p_L));
      const double e = (p - o.row(i).transpose()).norm();
      res.marker_errors_m[i] = e;
      ss += e * e;
      mx = std::max(mx, e);
    }
    res.rms_error_m = res.markers_used ? std::sqrt(ss / res.markers_used) : kNaN;
    res.max_error_m = res.markers_used ? mx : kNaN;
  };
  auto noData = [&](std::string message) {
    res.status.code = StatusCode::NoData;
    res.rms_error_m = res.max_error_m = kNaN;
    res.status.message = std::move(message);
    return res;
  };
  if (res.markers_used == 0)
    return noData("no usable marker in this frame (all missing/NaN or weight 0): pose not solved");
  const int needed = std::max(1, std::min(options_.min_markers, (I.n + 2) / 3));
  if (res.markers_used < needed)
    return noData("only " + std::to_string(res.markers_used) + " usable marker" +
                  (res.markers_used == 1 ? "" : "s") + " (at least " + std::to_string(needed) +
                  " needed for the " + std::to_string(I.n) + " solved DOF): pose not solved");
  if (res.markers_used > 1) {
    centre /= res.markers_used;
    double spread = 0;
    for (size_t i = 0; i < I.obs.size(); ++i)
      if (I.used[i]) spread = std::max(spread, (o.row(i).transpose() - centre).norm());
    if (spread < options_.min_marker_spread_m) {
      res.degenerate = true;
      char buf[200];
      std::snprintf(buf, sizeof buf, "all %d markers within %.1f mm of (%.4g, %.4g, %.4g) m",
                    res.markers_used, 1e3 * spread, centre[0] + 0.0, centre[1] + 0.0,
                    centre[2] + 0.0);
      return noData(std::string(buf) +
                    ": no usable data (degenerate frame, nothing fitted; pose not solved)");
    }
  }
  const double lambda = options_.regularization;

  if (options_.solver == IkSolver::GaussNewton) {
    try {
      I.gaussNewton(o, state, options_, res);
      I.warm = res.status.code == StatusCode::Ok;
    } catch (const std::exception& e) {
      res.status.code = StatusCode::NumericalFailure;
      res.status.message = std::string("Gauss-Newton failed: ") + e.what();
    }
  } else {
    try {
      if (!I.assembler) {
        I.assembler = std::make_unique<SimTK::Assembler>(mbs);
        I.asm_markers = new SimTK::Markers();
        SimTK::Array_<SimTK::Markers::MarkerIx> order;
        for (size_t i = 0; i < I.obs.size(); ++i) {
          const Impl::Obs& m = I.obs[i];
          if (m.marker < 0) {
            order.push_back(SimTK::Markers::MarkerIx());
            continue;
          }
          order.push_back(I.asm_markers->addMarker(
              system_.mobilizedBody(m.link).getMobilizedBodyIndex(), toSimTK(m.p_L), m.weight));
        }
        I.asm_markers->defineObservationOrder(order);
        I.assembler->adoptAssemblyGoal(I.asm_markers);
        if (lambda > 0) {
          I.asm_reg = new IkRegularizationGoal(system_, I.joints, lambda);
          I.assembler->adoptAssemblyGoal(I.asm_reg);
        }
        std::vector<char> solved(system_.topology().links.size(), 0);
        for (const FreeJoint& j : I.joints) solved[j.link] = 1;
        for (size_t l = 0; l < solved.size(); ++l)
          if (!solved[l] && system_.topology().links[l].dof_count > 0)
            I.assembler->lockMobilizer(
                system_.mobilizedBody(static_cast<int>(l)).getMobilizedBodyIndex());
        // Custom joints' clamped coordinates are q's: the Assembler keeps them in range.
        for (const FreeJoint& j : I.joints)
          if (j.type == JointType::Custom && options_.respect_ranges)
            for (int a = 0; a < j.ncoord; ++a)
              if (j.lo[a] > -kInf || j.hi[a] < kInf)
                I.assembler->restrictQ(system_.mobilizedBody(j.link).getMobilizedBodyIndex(),
                                       SimTK::MobilizerQIndex(a), j.lo[a], j.hi[a]);
        I.assembler->setAccuracy(options_.assembler_accuracy);
        I.asm_obs.resize(I.obs.size());
      }
      for (size_t i = 0; i < I.obs.size(); ++i)
        I.asm_obs[i] = I.used[i] ? SimTK::Vec3(o(i, 0), o(i, 1), o(i, 2)) : SimTK::Vec3(kNaN);
      I.asm_markers->moveAllObservations(I.asm_obs);
      if (I.asm_reg) I.asm_reg->scale = wsum;
      const int evals0 = I.assembler->getNumGoalEvals();
      // Warm start: track() from the Assembler's own last solution when the state still
      // holds it, else start from the state.
      Eigen::VectorXd q(state.getNQ());
      for (int k = 0; k < q.size(); ++k) q[k] = state.getQ()[k];
      double cost;
      if (I.asm_last_q.size() == q.size() && I.asm_last_q == q) {
        cost = I.assembler->track(state.getTime());
      } else {
        I.assembler->initialize(state);
        cost = I.assembler->assemble();
      }
      (void)cost;
      I.assembler->updateFromInternalState(state);
      mbs.realize(state, SimTK::Stage::Position);
      I.asm_last_q = Eigen::VectorXd(state.getNQ());
      for (int k = 0; k < q.size(); ++k) I.asm_last_q[k] = state.getQ()[k];
      res.iterations = I.assembler->getNumGoalEvals() - evals0;
      res.status.code = StatusCode::Ok;
      I.readPoses(state, I.cur);
      res.cost = I.markerCost(state, o) + I.regularizationCost(I.cur, lambda);
    } catch (const std::exception& e) {
      res.status.code = StatusCode::NumericalFailure;
      res.status.message = std::string("Simbody Assembler failed: ") + e.what();
      // Its internal state may be anywhere: start from the caller's next state.
      I.asm_last_q.resize(0);
    }
  }
  finishStats(state);
  if (res.status.code == StatusCode::Ok) {
    // Determinacy: do the markers present determine the solved DOF as well as all of them?
    if (I.last_mask != I.used) {
      I.last_mask = I.used;
      const std::vector<char> present = I.used;
      std::vector<char> all(I.obs.size(), 0);
      for (size_t i = 0; i < I.obs.size(); ++i)
        all[i] = I.obs[i].marker >= 0 && I.obs[i].weight > 0;
      I.used = all;
      I.markerChainJacobians(state);
      const int r_all = I.markerRank(all);
      const int r_used = I.markerRank(present);
      I.used = present;
      I.last_mask_status = StatusCode::Ok;
      I.last_mask_message.clear();
      if (r_used < r_all) {
        std::string missing;
        int nm = 0;
        for (size_t i = 0; i < I.obs.size(); ++i)
          if (all[i] && !present[i]) {
            if (nm < 10)
              missing += (nm ? ", " : "") + system_.model().markers[I.obs[i].marker].name;
            ++nm;
          }
        if (nm > 10) missing += ", ...";
        I.last_mask_status = StatusCode::Underdetermined;
        I.last_mask_message = std::to_string(res.markers_used) +
                              " markers do not determine the pose (rank " + std::to_string(r_used) +
                              " of " + std::to_string(r_all) +
                              " with every marker); missing: " + missing +
                              "; undetermined DOF kept at the previous frame";
      }
    }
    res.status.code = I.last_mask_status;
    res.status.message = I.last_mask_message;
  }
  return res;
}

std::vector<std::string> determinedJoints(const SomatoSystem& system, double min_singular) {
  const Model& model = system.model();
  const Topology& topo = system.topology();
  std::vector<std::string> names;
  for (const Marker& m : model.markers) names.push_back(m.name);
  MarkerIk ik(system, names);  // every marked joint
  const SimTK::State state = system.makeDefaultState();
  const Eigen::MatrixXd J = ik.markerJacobian(state);
  Eigen::VectorXd sw(J.rows());
  for (size_t m = 0; m < model.markers.size(); ++m)
    sw.segment<3>(3 * m).setConstant(std::sqrt(model.markers[m].weight));
  std::vector<int> kept_cols;
  std::vector<std::string> out;
  for (const std::string& jn : ik.solvedJoints()) {
    int link = -1;
    for (size_t l = 0; l < topo.links.size(); ++l)
      if (topo.links[l].joint_name == jn) link = static_cast<int>(l);
    const Link& L = topo.links[link];
    std::vector<int> cols = kept_cols;
    for (int a = 0; a < L.dof_count; ++a) cols.push_back(L.dof_offset + a);
    if (static_cast<int>(cols.size()) > J.rows()) continue;
    Eigen::MatrixXd A(J.rows(), cols.size());
    for (size_t c = 0; c < cols.size(); ++c) {
      A.col(c) = sw.cwiseProduct(J.col(cols[c]));
      if (A.col(c).norm() > 0) A.col(c).normalize();  // geometry, not lever length or units
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
    const Eigen::VectorXd s = svd.singularValues();
    if (s.size() && s[s.size() - 1] > min_singular * s[0]) {
      kept_cols = cols;
      out.push_back(jn);
    }
  }
  return out;
}

}  // namespace somato
