#include <somato/plugin/marker_ik.h>

#include <somato/core/diagnostics.h>
#include <somato/plugin/convert.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace somato {

const char* toString(IkSolver s) {
  return s == IkSolver::GaussNewton ? "gn" : "assembler";
}

const char* toString(IkStatus s) {
  switch (s) {
    case IkStatus::Converged: return "converged";
    case IkStatus::Underdetermined: return "underdetermined";
    case IkStatus::MaxIterations: return "max-iterations";
    case IkStatus::NoMarkers: return "no-markers";
    case IkStatus::Failed: return "failed";
  }
  return "?";
}

int statusCode(IkStatus s) { return static_cast<int>(s); }

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

/// Inverse of the left Jacobian of SO(3): rdot = Jl^-1(r) w (w in the frame R maps to).
Mat3 leftJacobianInverse(const Vec3& r) {
  const double t = r.norm();
  const Mat3 S = skew(r);
  double c;  // coefficient of S^2: 1/t^2 - (1 + cos t) / (2 t sin t)
  if (t < 1e-4) c = 1.0 / 12 + t * t / 720;
  else c = 1 / (t * t) - (1 + std::cos(t)) / (2 * t * std::sin(t));
  return Mat3::Identity() - 0.5 * S + c * S * S;
}

/// A solved joint: its link, DOF block in the reduced vector, coordinate layout, ranges.
struct FreeJoint {
  int link = -1;
  JointType type = JointType::Ball;
  int dof = 0;        ///< first reduced DOF
  int ndof = 0;
  int coord = 0;      ///< first pose coordinate (full vector)
  int ncoord = 0;
  bool regularized = false;
  bool has_range = false;
  double lo[6], hi[6];
  double ref[6];      ///< reference pose coordinates
};

/// The per-joint pose: rotation R_FM, position p_FM (free), angle (pin).
struct JointPose {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  double angle = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------
// The Assembler's regularisation goal: lambda sum |c - c_ref|^2 / scale (scale = the
// Markers goal's normaliser, the sum of the used weights).
class IkRegularizationGoal : public SimTK::AssemblyCondition {
 public:
  IkRegularizationGoal(const SomatoSystem& sys, const std::vector<FreeJoint>& joints,
                       double lambda)
      : SimTK::AssemblyCondition("somato regularization"), sys_(sys), joints_(joints),
        lambda_(lambda) {}
  double scale = 1;
  int calcGoal(const SimTK::State& s, SimTK::Real& goal) const override {
    goal = 0;
    for (const FreeJoint& j : joints_) {
      if (!j.regularized) continue;
      const SimTK::Transform X = sys_.mobilizedBody(j.link).getMobilizerTransform(s);
      double c[6] = {0};
      int n = 0;
      if (j.type == JointType::Pin) {
        c[n++] = sys_.mobilizedBody(j.link).getOneQ(s, 0);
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
      if (j.type == JointType::Pin) {
        dGdu[u0] = 2 * lambda_ / scale * (mb.getOneQ(s, 0) - j.ref[0]);
        continue;
      }
      const SimTK::Transform X = mb.getMobilizerTransform(s);
      const Vec3 r = vectorFromRotation(toEigen(X.R()));
      const Vec3 d = r - Vec3(j.ref[0], j.ref[1], j.ref[2]);
      const Vec3 gw = 2 * lambda_ / scale * (leftJacobianInverse(r).transpose() * d);
      for (int a = 0; a < 3; ++a) dGdu[u0 + a] = gw[a];
      if (j.type == JointType::Free)
        for (int a = 0; a < 3; ++a) dGdu[u0 + 3 + a] = 2 * lambda_ / scale * (X.p()[a] - j.ref[3 + a]);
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
    int top = -1;     ///< deepest reduced DOF on its chain (-1: no solved DOF moves it)
  };
  std::vector<Obs> obs;
  std::vector<FreeJoint> joints;
  std::vector<int> reduced_of_full;  ///< full DOF -> reduced (-1)
  std::vector<int> full_of_reduced;
  std::vector<int> parent;           ///< reduced DOF -> previous reduced DOF on the chain
  std::vector<int> joint_of_reduced;
  int n = 0;
  int max_chain = 0;

  // Scratch (no allocation per frame).
  PoseGeometry pose;
  Eigen::MatrixXd H;             ///< normal matrix, lower triangle on ancestor pairs
  Eigen::MatrixXd L;             ///< its LTL factor (same pattern)
  Eigen::VectorXd g, delta, work;
  Eigen::MatrixXd Jm;            ///< 3 x max_chain per observation, stacked: 3*nobs x max_chain
  Eigen::MatrixX3d err;          ///< per observation
  std::vector<char> used;
  std::vector<char> last_mask;
  IkStatus last_mask_status = IkStatus::Converged;
  std::string last_mask_message;
  std::vector<JointPose> cur, trial;
  // Active range limits: per joint, kappa * sum over active coordinates a of A_a^T A_a
  // (A = d(coordinates)/du), added to the normal matrix so the step keeps them still.
  std::vector<char> bound_active;
  std::vector<int> bound_coord;  ///< per joint: bit a set if coordinate a is held
  std::vector<std::array<double, 6>> bound_value;
  std::vector<Eigen::Matrix<double, 6, 6>> bound_penalty;

  /// Marks the coordinates at a range limit that the step `step` would push outwards and
  /// fills their penalty blocks; returns true if any.
  bool activateBounds(const Eigen::VectorXd& step, double kappa) {
    bool any = false;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      bound_active[k] = 0;
      bound_coord[k] = 0;
      if (!j.has_range) continue;
      double c[6] = {0};
      coordinates(static_cast<int>(k), cur[k], c);
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      if (j.type == JointType::Pin) {
        A(0, 0) = 1;
      } else {
        A.topLeftCorner<3, 3>() = leftJacobianInverse(Vec3(c[0], c[1], c[2]));
        if (j.type == JointType::Free) A.bottomRightCorner<3, 3>().setIdentity();
      }
      bound_penalty[k].setZero();
      for (int a = 0; a < j.ncoord; ++a) {
        const double rate = A.row(a).head(j.ndof).dot(step.segment(j.dof, j.ndof));
        const double eps = 1e-7;
        if ((c[a] <= j.lo[a] + eps && rate < 0) || (c[a] >= j.hi[a] - eps && rate > 0)) {
          bound_coord[k] |= 1 << a;
          bound_value[k][a] = rate < 0 ? j.lo[a] : j.hi[a];
          bound_penalty[k].topLeftCorner(j.ndof, j.ndof) +=
              kappa * A.row(a).head(j.ndof).transpose() * A.row(a).head(j.ndof);
          bound_active[k] = 1;
          any = true;
        }
      }
    }
    return any;
  }

  // Assembler (made on first use).
  std::unique_ptr<SimTK::Assembler> assembler;
  SimTK::Markers* asm_markers = nullptr;
  IkRegularizationGoal* asm_reg = nullptr;
  SimTK::Array_<SimTK::Vec3> asm_obs;
  Eigen::VectorXd asm_last_q;

  Impl(const SomatoSystem& s) : sys(s), topo(s.topology()) {}

  const SimTK::MobilizedBody& mb(int link) const { return sys.mobilizedBody(link); }

  void readPoses(const SimTK::State& s, std::vector<JointPose>& out) const {
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (j.type == JointType::Pin) {
        out[k].angle = mb(j.link).getOneQ(s, 0);
      } else {
        const SimTK::Transform X = mb(j.link).getMobilizerTransform(s);
        out[k].R = toEigen(X.R());
        out[k].p = toEigen(X.p());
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
    const Vec3 r = vectorFromRotation(P.R);
    for (int a = 0; a < 3; ++a) c[a] = r[a];
    if (j.type == JointType::Free)
      for (int a = 0; a < 3; ++a) c[3 + a] = P.p[a];
  }

  void writePose(int k, const JointPose& P, SimTK::State& s) const {
    const FreeJoint& j = joints[k];
    const SimTK::MobilizedBody& m = mb(j.link);
    switch (j.type) {
      case JointType::Pin: m.setOneQ(s, 0, P.angle); break;
      case JointType::Ball: m.setQToFitRotation(s, toSimTK(P.R)); break;
      case JointType::Free:
        m.setQToFitTransform(s, SimTK::Transform(toSimTK(P.R), toSimTK(P.p)));
        break;
      case JointType::Weld: break;
    }
  }

  /// trial = cur + step (in u), clamped into ranges; returns the number of clamped
  /// coordinates and the largest coordinate change.
  bool root_only = false;  ///< cold start: only joints whose parent is ground move
  bool warm = false;       ///< the state holds a previous solution
  int snap_joint = -1, snap_coord = -1;  ///< coordinate put exactly on its limit by applyStep
  double snap_value = 0;
  int applyStep(const Eigen::VectorXd& step, bool ranges, double& max_change) {
    int clamped = 0;
    max_change = 0;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      JointPose& T = trial[k];
      const JointPose& C = cur[k];
      double c_old[6] = {0}, c_new[6] = {0};
      coordinates(static_cast<int>(k), C, c_old);
      if (j.type == JointType::Pin) {
        T.angle = C.angle + step[j.dof];
      } else {
        const Vec3 w(step[j.dof], step[j.dof + 1], step[j.dof + 2]);
        T.R = rotationFromVector(w) * C.R;
        if (j.type == JointType::Free)
          T.p = C.p + Vec3(step[j.dof + 3], step[j.dof + 4], step[j.dof + 5]);
      }
      coordinates(static_cast<int>(k), T, c_new);
      if (ranges && j.has_range) {
        bool any = false;
        if (static_cast<int>(k) == snap_joint) {
          c_new[snap_coord] = snap_value;
          any = true;
        }
        if (bound_active[k])
          for (int a = 0; a < j.ncoord; ++a)
            if (bound_coord[k] & (1 << a)) { c_new[a] = bound_value[k][a]; any = true; }
        for (int a = 0; a < j.ncoord; ++a) {
          if (c_new[a] < j.lo[a]) { c_new[a] = j.lo[a]; any = true; ++clamped; }
          if (c_new[a] > j.hi[a]) { c_new[a] = j.hi[a]; any = true; ++clamped; }
        }
        if (any) {
          if (j.type == JointType::Pin) {
            T.angle = c_new[0];
          } else {
            T.R = rotationFromVector(Vec3(c_new[0], c_new[1], c_new[2]));
            if (j.type == JointType::Free) T.p = Vec3(c_new[3], c_new[4], c_new[5]);
          }
        }
      }
      for (int a = 0; a < j.ncoord; ++a)
        max_change = std::max(max_change, std::abs(c_new[a] - c_old[a]));
    }
    return clamped;
  }

  /// Marker errors and weighted cost at a realized state (used markers only).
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
        const int D = full_of_reduced[d];
        const int link = topo.dof_link[D];
        Vec3 c;
        if (pose.dof_prismatic[D]) c = pose.dof_axis_G[D];
        else c = pose.dof_axis_G[D].cross(p - pose.joint_origin_G_m[link]);
        Jm.block<3, 1>(3 * i, col) = c;
      }
    }
  }

  /// Normal equations H (lower, ancestor pairs) and g = J^T r of F at the current pose.
  void normalEquations(double lambda) {
    for (int a = 0; a < n; ++a)
      for (int b = a; b >= 0; b = parent[b]) H(a, b) = 0;
    g.setZero();
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!used[i]) continue;
      const double w = obs[i].weight;
      const Vec3 e = err.row(i).transpose();
      int ca = 0;
      for (int a = obs[i].top; a >= 0; a = parent[a], ++ca) {
        const Vec3 Ja = Jm.block<3, 1>(3 * i, ca);
        g[a] += w * Ja.dot(e);
        int cb = ca;
        for (int b = a; b >= 0; b = parent[b], ++cb)
          H(a, b) += w * Ja.dot(Jm.block<3, 1>(3 * i, cb));
      }
    }
    if (lambda <= 0) return;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (!j.regularized) continue;
      double c[6] = {0};
      coordinates(static_cast<int>(k), cur[k], c);
      if (j.type == JointType::Pin) {
        H(j.dof, j.dof) += lambda;
        g[j.dof] += lambda * (c[0] - j.ref[0]);
        continue;
      }
      const Mat3 A = leftJacobianInverse(Vec3(c[0], c[1], c[2]));
      const Mat3 AtA = A.transpose() * A;
      const Vec3 d(c[0] - j.ref[0], c[1] - j.ref[1], c[2] - j.ref[2]);
      const Vec3 Atd = A.transpose() * d;
      for (int a = 0; a < 3; ++a) {
        g[j.dof + a] += lambda * Atd[a];
        for (int b = 0; b <= a; ++b) H(j.dof + a, j.dof + b) += lambda * AtA(a, b);
      }
      if (j.type == JointType::Free)
        for (int a = 3; a < 6; ++a) {
          H(j.dof + a, j.dof + a) += lambda;
          g[j.dof + a] += lambda * (c[a] - j.ref[a]);
        }
    }
  }

  /// Solves (H + mu I) x = rhs by Featherstone's LTL factorisation on the tree sparsity
  /// (in `work` storage: L overwrites a copy of H). Returns false if not positive definite.
  bool solveDamped(double mu, const Eigen::VectorXd& rhs, Eigen::VectorXd& x,
                   Eigen::MatrixXd& L, bool with_bounds = false) {
    for (int a = 0; a < n; ++a)
      for (int b = a; b >= 0; b = parent[b]) L(a, b) = H(a, b);
    for (int a = 0; a < n; ++a) L(a, a) += mu;
    if (root_only)
      for (size_t k = 0; k < joints.size(); ++k)
        if (topo.links[joints[k].link].parent >= 0)
          for (int a = 0; a < joints[k].ndof; ++a) L(joints[k].dof + a, joints[k].dof + a) += 1e12 * (1 + mu);
    if (with_bounds)
      for (size_t k = 0; k < joints.size(); ++k) {
        if (!bound_active[k]) continue;
        const FreeJoint& j = joints[k];
        for (int a = 0; a < j.ndof; ++a)
          for (int b = 0; b <= a; ++b) L(j.dof + a, j.dof + b) += bound_penalty[k](a, b);
      }
    for (int k = n - 1; k >= 0; --k) {
      if (!(L(k, k) > 0)) return false;
      L(k, k) = std::sqrt(L(k, k));
      for (int i = parent[k]; i >= 0; i = parent[i]) L(k, i) /= L(k, k);
      for (int i = parent[k]; i >= 0; i = parent[i])
        for (int j = i; j >= 0; j = parent[j]) L(i, j) -= L(k, i) * L(k, j);
    }
    // H = L^T L: solve L^T z = rhs (from the leaves), then L x = z (from the root).
    x = rhs;
    for (int k = n - 1; k >= 0; --k) {
      x[k] /= L(k, k);
      for (int i = parent[k]; i >= 0; i = parent[i]) x[i] -= L(k, i) * x[k];
    }
    for (int k = 0; k < n; ++k) {
      for (int i = parent[k]; i >= 0; i = parent[i]) x[k] -= L(k, i) * x[i];
      x[k] /= L(k, k);
    }
    return true;
  }

  /// Levenberg-Marquardt from the state's pose. Phase 1 ignores the ranges; if its solution
  /// violates one, phase 2 restarts from the clamped pose with the ranges as an active set
  /// (steps truncated at the first limit they cross, limits pushed against held).
  void gaussNewton(const Eigen::MatrixX3d& o, SimTK::State& state, const IkOptions& opt,
                   IkFrameResult& res) {
    const SimTK::MultibodySystem& mbs = sys.system();
    const double lambda = opt.regularization;
    readPoses(state, cur);
    res.iterations = 0;
    std::fill(bound_active.begin(), bound_active.end(), 0);
    if (!warm) {  // cold start: place the root first, with the rest of the body rigid
      root_only = true;
      runLM(o, state, opt, false, res);
      root_only = false;
    }
    IkStatus st = runLM(o, state, opt, false, res);
    if (opt.respect_ranges) {
      double change = 0;
      Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
      const int violated = applyStep(zero, true, change);  // trial = clamped cur
      if (violated) {
        cur.swap(trial);
        for (size_t k = 0; k < joints.size(); ++k) writePose(static_cast<int>(k), cur[k], state);
        mbs.realize(state, SimTK::Stage::Position);
        st = runLM(o, state, opt, true, res);
      }
    }
    for (size_t k = 0; k < joints.size(); ++k) writePose(static_cast<int>(k), cur[k], state);
    mbs.realize(state, SimTK::Stage::Position);
    res.cost = markerCost(state, o) + regularizationCost(cur, lambda);
    res.status = st;
    if (st == IkStatus::MaxIterations)
      res.message = "no convergence in " + std::to_string(opt.max_iterations) +
                    " iterations (pose = last iterate)";
  }

  /// One LM run from `cur` (the state holds it, realized); leaves the best pose in `cur`.
  IkStatus runLM(const Eigen::MatrixX3d& o, SimTK::State& state, const IkOptions& opt,
                 bool bounds, IkFrameResult& res) {
    const SimTK::MultibodySystem& mbs = sys.system();
    const double lambda = opt.regularization;
    double F = markerCost(state, o) + regularizationCost(cur, lambda);
    markerChainJacobians(state);
    normalEquations(lambda);
    double maxdiag = 0;
    for (int a = 0; a < n; ++a) maxdiag = std::max(maxdiag, H(a, a));
    const double mu_floor = 1e-14 * std::max(maxdiag, 1e-30);
    double mu = std::max(1e-9 * maxdiag, mu_floor), nu = 2;
    int rejected = 0, stalled = 0;
    res.ranges_active = 0;
    for (int it = 0; it < opt.max_iterations; ++it) {
      ++res.iterations;
      work = -g;
      if (!solveDamped(mu, work, delta, L)) {
        mu = std::max(mu * 10, 1e-9 * maxdiag + mu_floor);
        continue;
      }
      double alpha = 1;
      int active = 0;
      if (bounds) {
        if (activateBounds(delta, 1e8 * (maxdiag + mu))) {
          if (!solveDamped(mu, work, delta, L, true)) {
            mu = std::max(mu * 10, 1e-9 * maxdiag + mu_floor);
            continue;
          }
          for (char c : bound_active) active += c;
        }
        alpha = stepToFirstLimit(delta);
      }
      // Trust limit: no coordinate moves more than 1 rad (or m) in one step, so that a
      // cold start far from the markers does not jump into a flipped pose.
      const double big = delta.cwiseAbs().maxCoeff();
      if (big * alpha > 1.0) { alpha = 1.0 / big; snap_joint = -1; }
      const double q1 = -g.dot(delta);
      const double q2 = q1 - mu * delta.squaredNorm();  // ~ delta^T H delta
      const double pred = 2 * alpha * q1 - alpha * alpha * q2;
      // Relative stopping test (a noisy fit never reaches zero cost): the Gauss-Newton model
      // promises less than cost_tolerance * F from a (nearly undamped) full step.
      // Not in phase 2: there the active set may still have to change (tests: stopping it
      // by this test left the cost up to 10 % high).
      const bool small_model = !bounds && alpha == 1 && mu <= 1e-6 * maxdiag &&
                               pred <= opt.cost_tolerance * F + 1e-300;
      if (alpha < 1) delta *= alpha;
      double change = 0;
      const int clamped = applyStep(delta, bounds, change);
      for (size_t k = 0; k < joints.size(); ++k) writePose(static_cast<int>(k), trial[k], state);
      mbs.realize(state, SimTK::Stage::Position);
      const double F_new = markerCost(state, o) + regularizationCost(trial, lambda);
      snap_joint = -1;
      if ((change <= opt.step_tolerance && alpha == 1) || (small_model && F_new <= F)) {
        if (F_new <= F) { cur.swap(trial); F = F_new; }
        res.ranges_active = active + clamped;
        return IkStatus::Converged;
      }
      if (F_new < F) {
        const double rho = pred > 0 ? (F - F_new) / pred : 1;
        // F no longer decreasing (relative 1e-13 over 3 accepted steps): converged. This ends
        // the slow creep along active range limits.
        stalled = F - F_new <= 1e-13 * F ? stalled + 1 : 0;
        cur.swap(trial);
        F = F_new;
        res.ranges_active = active + clamped;
        // Curved valley (a weakly determined DOF, F decreasing faster than the Gauss-Newton
        // model predicts): the model's curvature is too high there, so extend the step
        // (doubling along it while F keeps decreasing) instead of crawling.
        if (rho > 1.25 && alpha == 1) {
          for (int e = 0; e < 8; ++e) {
            delta *= 2;
            double ch = 0;
            applyStep(delta, bounds, ch);
            for (size_t k = 0; k < joints.size(); ++k) writePose(static_cast<int>(k), trial[k], state);
            mbs.realize(state, SimTK::Stage::Position);
            const double F2 = markerCost(state, o) + regularizationCost(trial, lambda);
            if (!(F2 < F)) {
              for (size_t k = 0; k < joints.size(); ++k) writePose(static_cast<int>(k), cur[k], state);
              mbs.realize(state, SimTK::Stage::Position);
              break;
            }
            cur.swap(trial);
            F = F2;
          }
        }
        mu *= std::max(1.0 / 3, 1 - std::pow(2 * rho - 1, 3));
        mu = std::max(mu, mu_floor);
        nu = 2;
        rejected = 0;
        if (stalled >= 3) {
          res.ranges_active = active + clamped;
          return IkStatus::Converged;
        }
        markerCost(state, o);
        markerChainJacobians(state);
        normalEquations(lambda);
      } else {
        for (size_t k = 0; k < joints.size(); ++k) writePose(static_cast<int>(k), cur[k], state);
        mbs.realize(state, SimTK::Stage::Position);
        mu *= nu;
        nu *= 2;
        if (++rejected > 40) return IkStatus::Converged;  // no damped step decreases F
      }
    }
    return IkStatus::MaxIterations;
  }

  /// Largest alpha in (0, 1] such that cur + alpha*step keeps the (linearised) coordinates
  /// of ranged joints inside their limits (limits already held are skipped).
  double stepToFirstLimit(const Eigen::VectorXd& step) {
    double alpha = 1;
    snap_joint = -1;
    for (size_t k = 0; k < joints.size(); ++k) {
      const FreeJoint& j = joints[k];
      if (!j.has_range) continue;
      double c[6] = {0};
      coordinates(static_cast<int>(k), cur[k], c);
      Eigen::Matrix<double, 6, 1> rate = Eigen::Matrix<double, 6, 1>::Zero();
      if (j.type == JointType::Pin) {
        rate[0] = step[j.dof];
      } else {
        rate.head<3>() = leftJacobianInverse(Vec3(c[0], c[1], c[2])) * step.segment<3>(j.dof);
        if (j.type == JointType::Free) rate.tail<3>() = step.segment<3>(j.dof + 3);
      }
      for (int a = 0; a < j.ncoord; ++a) {
        const double eps = 1e-7;
        if (rate[a] > 0 && c[a] < j.hi[a] - eps && c[a] + rate[a] > j.hi[a] &&
            (j.hi[a] - c[a]) / rate[a] < alpha) {
          alpha = (j.hi[a] - c[a]) / rate[a];
          snap_joint = static_cast<int>(k); snap_coord = a; snap_value = j.hi[a];
        }
        if (rate[a] < 0 && c[a] > j.lo[a] + eps && c[a] + rate[a] < j.lo[a] &&
            (j.lo[a] - c[a]) / rate[a] < alpha) {
          alpha = (j.lo[a] - c[a]) / rate[a];
          snap_joint = static_cast<int>(k); snap_coord = a; snap_value = j.lo[a];
        }
      }
    }
    return alpha;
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
    if (m < 0) problems.push_back({file, 0, "weight", name, "no marker of that name in the model"});
    else if (!std::isfinite(w) || w < 0)
      problems.push_back({file, 0, "weight", name, "weight must be finite and >= 0, got " +
                                                       std::to_string(w)});
    else weight[m] = w;
  }

  // Observations.
  std::vector<char> seen(model.markers.size(), 0);
  int matched = 0;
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
  if (matched == 0) {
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
      if (found < 0) problems.push_back({file, 0, "joint", jn, "no joint of that name in the model"});
      else if (topo.links[found].is_virtual)
        problems.push_back({file, 0, "joint", jn, "is a virtual link; markers do not observe it"});
      else if (topo.links[found].dof_count == 0)
        problems.push_back({file, 0, "joint", jn, "has no degree of freedom"});
      else links.push_back(found);
    }
    std::sort(links.begin(), links.end());
    links.erase(std::unique(links.begin(), links.end()), links.end());
  }
  if (!problems.empty()) throw InputError(std::move(problems));

  const Eigen::VectorXd ref = defaultCoordinates(model, topo);
  I.reduced_of_full.assign(topo.ndof, -1);
  std::vector<int> link_joint(topo.links.size(), -1);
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
    for (int a = 0; a < 6; ++a) { j.lo[a] = -kInf; j.hi[a] = kInf; j.ref[a] = 0; }
    for (int a = 0; a < j.ncoord; ++a) j.ref[a] = ref[j.coord + a];
    static const char* kFree[6] = {"rx", "ry", "rz", "px", "py", "pz"};
    const Joint& J = model.joints[L.joint];
    for (const CoordinateRange& r : J.ranges)
      for (int a = 0; a < j.ncoord; ++a)
        if ((L.type == JointType::Pin && r.coordinate == "angle") ||
            (L.type != JointType::Pin && r.coordinate == kFree[a])) {
          j.lo[a] = r.min;
          j.hi[a] = r.max;
          j.has_range = true;
        }
    for (int a = 0; a < L.dof_count; ++a) {
      I.reduced_of_full[L.dof_offset + a] = I.n + a;
      I.full_of_reduced.push_back(L.dof_offset + a);
      I.joint_of_reduced.push_back(static_cast<int>(I.joints.size()));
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
  I.H = Eigen::MatrixXd::Zero(I.n, I.n);
  I.L = Eigen::MatrixXd::Zero(I.n, I.n);
  I.g.resize(I.n);
  I.delta.resize(I.n);
  I.work.resize(I.n);
  I.Jm = Eigen::MatrixXd::Zero(3 * I.obs.size(), std::max(1, I.max_chain));
  I.err = Eigen::MatrixX3d::Zero(I.obs.size(), 3);
  I.used.assign(I.obs.size(), 0);
  I.cur.resize(I.joints.size());
  I.bound_active.assign(I.joints.size(), 0);
  I.bound_coord.assign(I.joints.size(), 0);
  I.bound_value.resize(I.joints.size());
  I.bound_penalty.assign(I.joints.size(), Eigen::Matrix<double, 6, 6>::Zero());
  I.trial.resize(I.joints.size());
}

MarkerIk::~MarkerIk() = default;

Eigen::MatrixX3d MarkerIk::markerPositions(const SimTK::State& state) const {
  Eigen::MatrixX3d P(impl_->obs.size(), 3);
  for (size_t i = 0; i < impl_->obs.size(); ++i) {
    const Impl::Obs& o = impl_->obs[i];
    if (o.marker < 0) { P.row(i).setConstant(kNaN); continue; }
    P.row(i) = toEigen(system_.mobilizedBody(o.link).getBodyTransform(state) *
                       toSimTK(o.p_L)).transpose();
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
        J.block<3, 1>(3 * i, D) = pose.dof_prismatic[D]
                                      ? pose.dof_axis_G[D]
                                      : Vec3(pose.dof_axis_G[D].cross(p - pose.joint_origin_G_m[l]));
    }
  }
  return J;
}

IkFrameResult MarkerIk::solveFrame(const Eigen::MatrixX3d& o, SimTK::State& state) {
  Impl& I = *impl_;
  if (o.rows() != static_cast<int>(I.obs.size()))
    throw std::invalid_argument("MarkerIk::solveFrame: expected " +
                                std::to_string(I.obs.size()) + " observation rows, got " +
                                std::to_string(o.rows()));
  IkFrameResult res;
  const SimTK::MultibodySystem& mbs = system_.system();
  mbs.realize(state, SimTK::Stage::Position);
  double wsum = 0;
  for (size_t i = 0; i < I.obs.size(); ++i) {
    const Impl::Obs& m = I.obs[i];
    I.used[i] = m.marker >= 0 && m.weight > 0 && o.row(i).allFinite();
    if (I.used[i]) { ++res.markers_used; wsum += m.weight; }
  }
  auto finishStats = [&](const SimTK::State& s) {
    double ss = 0, mx = 0;
    for (size_t i = 0; i < I.obs.size(); ++i) {
      if (!I.used[i]) continue;
      const Vec3 p = toEigen(system_.mobilizedBody(I.obs[i].link).getBodyTransform(s) *
                             toSimTK(I.obs[i].p_L));
      const double e = (p - o.row(i).transpose()).norm();
      ss += e * e;
      mx = std::max(mx, e);
    }
    res.rms_error_m = res.markers_used ? std::sqrt(ss / res.markers_used) : kNaN;
    res.max_error_m = res.markers_used ? mx : kNaN;
  };
  if (res.markers_used == 0) {
    res.status = IkStatus::NoMarkers;
    res.rms_error_m = res.max_error_m = kNaN;
    res.message = "no usable marker in this frame (all missing/NaN or weight 0): pose not solved";
    return res;
  }
  const double lambda = options_.regularization;

  if (options_.solver == IkSolver::GaussNewton) {
    try {
      I.gaussNewton(o, state, options_, res);
      I.warm = res.status == IkStatus::Converged;
    } catch (const std::exception& e) {
      res.status = IkStatus::Failed;
      res.message = std::string("Gauss-Newton failed: ") + e.what();
    }
  } else {
    try {
      if (!I.assembler) {
        I.assembler = std::make_unique<SimTK::Assembler>(mbs);
        I.asm_markers = new SimTK::Markers();
        SimTK::Array_<SimTK::Markers::MarkerIx> order;
        for (size_t i = 0; i < I.obs.size(); ++i) {
          const Impl::Obs& m = I.obs[i];
          if (m.marker < 0) { order.push_back(SimTK::Markers::MarkerIx()); continue; }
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
      res.status = IkStatus::Converged;
      I.readPoses(state, I.cur);
      res.cost = I.markerCost(state, o) + I.regularizationCost(I.cur, lambda);
    } catch (const std::exception& e) {
      res.status = IkStatus::Failed;
      res.message = std::string("Simbody Assembler failed: ") + e.what();
      // Its internal state may be anywhere: start from the caller's next state.
      I.asm_last_q.resize(0);
    }
  }
  finishStats(state);
  if (res.status == IkStatus::Converged) {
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
      I.last_mask_status = IkStatus::Converged;
      I.last_mask_message.clear();
      if (r_used < r_all) {
        std::string missing;
        int nm = 0;
        for (size_t i = 0; i < I.obs.size(); ++i)
          if (all[i] && !present[i]) {
            if (nm < 10) missing += (nm ? ", " : "") + system_.model().markers[I.obs[i].marker].name;
            ++nm;
          }
        if (nm > 10) missing += ", ...";
        I.last_mask_status = IkStatus::Underdetermined;
        I.last_mask_message = std::to_string(res.markers_used) + " markers do not determine the pose (rank " +
                              std::to_string(r_used) + " of " + std::to_string(r_all) +
                              " with every marker); missing: " + missing +
                              "; undetermined DOF kept at the previous frame";
      }
    }
    res.status = I.last_mask_status;
    res.message = I.last_mask_message;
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
