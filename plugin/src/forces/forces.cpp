#include <somato/plugin/forces/forces.h>

#include <somato/plugin/system/convert.h>
#include <somato/plugin/virtual_links/link_rates.h>

#include "number_text.h"

#include <Eigen/Dense>
#include <algorithm>
#include <memory>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace somato {

std::vector<PathForceParameters> resolveForceParameters(const Model& model,
                                                        const Eigen::VectorXd& default_lengths_m) {
  const int nw = static_cast<int>(model.wires.size());
  const int nl = nw + static_cast<int>(model.cartilages.size());
  if (default_lengths_m.size() != nl)
    throw std::invalid_argument("resolveForceParameters: expected " + std::to_string(nl) +
                                " default lengths, got " +
                                std::to_string(default_lengths_m.size()));
  std::vector<PathForceParameters> out(nl);
  for (int i = 0; i < nw; ++i) {
    const Wire& w = model.wires[i];
    PathForceParameters& p = out[i];
    p.name = w.name;
    p.wire_kind = w.kind;
    p.is_muscle = w.kind == WireKind::Muscle;
    p.where = w.where;
    p.slack_length_m = w.slack_length_m ? *w.slack_length_m : default_lengths_m[i];
    const KindDefaults& kd = w.kind == WireKind::Muscle   ? model.muscle_defaults
                             : w.kind == WireKind::Tendon ? model.tendon_defaults
                                                          : model.ligament_defaults;
    if (w.stiffness_N_per_m) {
      p.stiffness_N_per_m = *w.stiffness_N_per_m;
    } else if (kd.stiffness_N_per_m) {
      p.stiffness_N_per_m = *kd.stiffness_N_per_m;
    } else {
      double f0 = 0;
      if (w.kind == WireKind::Muscle && w.max_isometric_force_N) f0 = *w.max_isometric_force_N;
      if (w.kind == WireKind::Tendon && !w.muscle.empty()) {
        const int m = model.findWire(w.muscle);
        if (m >= 0 && model.wires[m].max_isometric_force_N)
          f0 = *model.wires[m].max_isometric_force_N;
      }
      const double l = std::max(p.slack_length_m, 1e-3);
      if (f0 > 0 && w.kind == WireKind::Muscle)
        p.stiffness_N_per_m = f0 / (ForceDefaults::kMusclePassiveStrainAtF0 * l);
      else if (f0 > 0)
        p.stiffness_N_per_m = f0 / (ForceDefaults::kTendonStrainAtF0 * l);
      else
        p.stiffness_N_per_m = w.kind == WireKind::Muscle ? ForceDefaults::kMuscleStiffness_N_per_m
                              : w.kind == WireKind::Tendon
                                  ? ForceDefaults::kTendonStiffness_N_per_m
                                  : ForceDefaults::kLigamentStiffness_N_per_m;
    }
    if (w.damping_Ns_per_m)
      p.damping_Ns_per_m = *w.damping_Ns_per_m;
    else if (kd.damping_Ns_per_m)
      p.damping_Ns_per_m = *kd.damping_Ns_per_m;
    else
      p.damping_Ns_per_m = p.stiffness_N_per_m * ForceDefaults::kDampingTimeConstant_s;
  }
  for (size_t c = 0; c < model.cartilages.size(); ++c) {
    const Cartilage& k = model.cartilages[c];
    PathForceParameters& p = out[nw + c];
    p.name = k.name;
    p.kind = PathKind::FreeSign;
    p.where = k.where;
    p.stiffness_N_per_m = k.stiffness_N_per_m;
    p.damping_Ns_per_m = k.damping_Ns_per_m;
    p.slack_length_m = k.rest_length_m ? *k.rest_length_m : default_lengths_m[nw + c];
  }
  return out;
}

void applyToeRegion(std::vector<PathForceParameters>& params, double toe_stretch_m) {
  for (PathForceParameters& p : params) applyToeRegion(static_cast<PathLaw&>(p), toe_stretch_m);
}

// ---------------------------------------------------------------------------------------
class WireForceElement::Impl : public SimTK::Force::Custom::Implementation {
 public:
  /// Everything one evaluation writes (one per State: a cache entry, so that one system can be
  /// evaluated on several States at once). Sized when the State's topology is realized.
  struct Workspace {
    explicit Workspace(const Impl& impl) : rates(impl.rates_) {
      const int np = impl.set_.pointCount(), nv = impl.set_.linkCount();
      frames.resize(nv);
      X_FM.resize(nv);
      bodies.X_GB.resize(impl.set_.bodyCount());
      bodies.V_GB.resize(impl.set_.bodyCount());
      for (std::vector<Vec3>* v : {&pos, &vel, &arm, &dir}) v->assign(np, Vec3::Zero());
      seg.assign(np, 0.0);
      length = Eigen::VectorXd::Zero(impl.np_);
      ldot = ldot0 = passive = total = length;
      if (impl.pose_paths_) current.emplace_back(*impl.pose_paths_);
    }
    BodyMotion bodies;
    VirtualLinkFrames frames;            ///< ground frames of the quasi-static links
    std::vector<SimTK::Transform> X_FM;  ///< per quasi-static link, from z
    /// Per point (in G): position (m), velocity with the links held (m/s), arm from its link's
    /// or body's origin (m), and of the segment to the next point its unit direction and
    /// length (m; both 0 at a path's last point).
    std::vector<Vec3> pos, vel, arm, dir;
    std::vector<double> seg;
    Eigen::VectorXd length, ldot, ldot0, passive, total;  ///< per path (m, m/s, N)
    VirtualLinkRateWorkspace rates;
    /// Pose-dependent paths (Impl::pose_paths_): the pose and, in current[0], their current
    /// points, lengths and J from the core (empty without such paths).
    PoseGeometry pose;
    std::vector<WireKinematicsData> current;
    Status problem;  ///< the last non-finite length, speed or tension met on this State
    // linearize(): per-path DOF lists (dofs[dof_offset[i] .. dof_offset[i+1]]), scratch.
    std::vector<int> dof_offset, dofs;
    SimTK::Matrix_<SimTK::SpatialVec> phi;
    std::vector<SimTK::MobilizedBodyIndex> lin_bodies;
    std::vector<SimTK::SpatialVec> lin_wrenches;
    std::vector<double> lin_row;
  };

  static std::vector<PathForceParameters> adjusted(std::vector<PathForceParameters> params,
                                                   const ForceElementOptions& opt) {
    if (!opt.dampers)
      for (auto& p : params) p.damping_Ns_per_m = 0;
    applyToeRegion(params, opt.toe_stretch_m);
    return params;
  }
  static std::vector<PathLaw> lawsOf(const std::vector<PathForceParameters>& params,
                                     const VirtualLinkSet& set) {
    if (static_cast<int>(params.size()) != set.pathCount())
      throw std::invalid_argument("WireForceElement: expected " + std::to_string(set.pathCount()) +
                                  " path parameters, got " + std::to_string(params.size()));
    return std::vector<PathLaw>(params.begin(), params.end());
  }

  Impl(const SomatoSystem& sys, const Model& paths_model, std::vector<PathForceParameters> params,
       ForceElementOptions opt)
      : sys_(sys),
        params_(adjusted(std::move(params), opt)),
        options_(opt),
        set_(sys, paths_model, LinkPoseSource::External),
        rates_(set_, lawsOf(params_, set_), {opt.link_drag_fraction, opt.link_drag_limits_rates}),
        np_(set_.pathCount()) {
    auto paths = std::make_shared<const WirePaths>(paths_model, buildTopology(paths_model));
    if (paths->anyPoseDependent()) {
      if (set_.linkCount() > 0)
        throw std::invalid_argument(
            "WireForceElement: conditional or moving path points and wrapping surfaces are not "
            "supported with virtual links");
      pose_paths_ = std::make_shared<const WirePaths>(paths_model, sys.topology());
    }
  }

  bool poseDependent(int i) const { return pose_paths_ && pose_paths_->poseDependent(i); }

  /// Pose-dependent paths: their points, lengths (and with `speeds` the lengthening speeds
  /// J u) by the core's path law on the state, into ws.current[0], ws.length and ws.ldot0.
  void computePoseDependent(const SimTK::State& state, bool speeds, Workspace& ws) const {
    if (!pose_paths_) return;
    WireKinematicsData& d = ws.current[0];
    sys_.fillPoseGeometry(state, ws.pose);
    computeWireKinematics(*pose_paths_, ws.pose, d);
    const SimTK::Vector& U = state.getU();
    for (int i = 0; i < np_; ++i) {
      if (!pose_paths_->poseDependent(i)) continue;
      ws.length[i] = d.length_m[i];
      if (!speeds) continue;
      double ldot = 0;
      for (SparseMatrixRM::InnerIterator it(d.J, i); it; ++it) ldot += it.value() * U[it.col()];
      ws.ldot0[i] = ldot;
    }
  }

  void realizeTopology(SimTK::State& state) const override {
    dv_ = state.allocateDiscreteVariable(sub_, SimTK::Stage::Dynamics,
                                         new SimTK::Value<SimTK::Vector>(SimTK::Vector(np_, 0.0)));
    const int nv = set_.linkCount();
    SimTK::Vector z0(2 + 7 * nv, 0.0);
    for (int v = 0; v < nv; ++v) {
      const SimTK::Transform X_FM0 = toSimTK(set_.link(v).default_pose);
      const SimTK::Quaternion q = X_FM0.R().convertRotationToQuaternion();
      for (int a = 0; a < 4; ++a) z0[2 + 7 * v + a] = q[a];
      for (int a = 0; a < 3; ++a) z0[2 + 7 * v + 4 + a] = X_FM0.p()[a];
    }
    z_ = state.allocateZ(sub_, z0);
    // Scratch only: written through updCacheEntry, never read as a realized value.
    ws_ = state.allocateLazyCacheEntry(sub_, SimTK::Stage::Topology,
                                       new SimTK::Value<Workspace>(Workspace(*this)));
  }

  bool dependsOnlyOnPositions() const override { return false; }

  /// The State's workspace (cache entries are writable through a const State).
  Workspace& workspace(const SimTK::State& state) const {
    return SimTK::Value<Workspace>::updDowncast(state.updCacheEntry(sub_, ws_)).upd();
  }

  /// Poses of the quasi-static links (from z) and of every point; with velocities: the
  /// points' velocities with the links held to their parents (xdot = 0).
  void computePositions(const SimTK::State& state, bool velocities, Workspace& ws) const {
    set_.readBodies(state, velocities, ws.bodies);
    set_.readFrames(ws.bodies, ws.frames);
    const double* z = state.getZ(sub_).getContiguousScalarData();
    for (int v = 0; v < set_.linkCount(); ++v) {
      const int o = z_ + 2 + 7 * v;
      SimTK::Quaternion q(SimTK::Vec4(z[o], z[o + 1], z[o + 2], z[o + 3]));  // normalises
      ws.X_FM[v] = SimTK::Transform(SimTK::Rotation(q), SimTK::Vec3(z[o + 4], z[o + 5], z[o + 6]));
      const SimTK::MobilizedBodyIndex p = set_.link(v).parent;
      const SimTK::Transform X_GL =
          ws.bodies.X_GB[p.isValid() ? p : SimTK::GroundIndex] * ws.X_FM[v];
      ws.frames.R_G[v] = toEigen(X_GL.R());
      ws.frames.o_G[v] = toEigen(X_GL.p());
    }
    for (int j = 0; j < set_.pointCount(); ++j) {
      set_.pointPosition(j, ws.bodies, ws.frames, ws.pos[j], ws.arm[j]);
      if (velocities) ws.vel[j] = set_.pointVelocity(j, ws.pos[j], ws.bodies);
    }
  }

  /// Lengths of all paths, unit segment directions and segment lengths from ws.pos (the core
  /// segment rule, exact lengths).
  void computeLengths(Workspace& ws) const {
    for (int i = 0; i < np_; ++i) {
      const int b = set_.pathBegin(i), e = set_.pathEnd(i);
      ws.length[i] = computePathSegments(&ws.pos[b], e - b, 0.0, &ws.dir[b], &ws.seg[b]);
    }
  }

  /// Kinematics and tensions of a state (Velocity) into the State's workspace: length, ldot,
  /// passive, total; returns (dissipation power, active power on the body).
  std::pair<double, double> compute(const SimTK::State& state, Workspace& ws) const {
    computePositions(state, true, ws);
    computeLengths(ws);
    for (int i = 0; i < np_; ++i) {
      const int b = set_.pathBegin(i);
      ws.ldot0[i] = pathLengtheningSpeed(&ws.dir[b], &ws.vel[b], set_.pathEnd(i) - b);
    }
    computePoseDependent(state, true, ws);
    const SimTK::Vector& av = active(state);
    const double* a = av.getContiguousScalarData();  // one Vector(np_): contiguous
    double dissipation = 0, active_power = 0;
    if (set_.linkCount() > 0) {
      rates_.solve(ws.frames, ws.arm, ws.dir, ws.seg, ws.length, ws.ldot0, a, ws.rates);
      ws.ldot = ws.rates.ldot;
      dissipation = ws.rates.dissipation_W;
    } else {
      ws.ldot = ws.ldot0;
    }
    for (int i = 0; i < np_; ++i) {
      const PathForceParameters& p = params_[i];
      const double l = ws.length[i], ldot = ws.ldot[i];
      const PathLawAtLength at = pathLawAt(p, l);
      const double spring = at.spring_N;
      const double tp = at.tension(ldot);
      const double t = tp + a[i];
      if (!std::isfinite(l) || !std::isfinite(ldot) || !std::isfinite(t)) {
        ws.problem.code = StatusCode::NumericalFailure;
        ws.problem.message = std::string(p.freeSign() ? "cartilage" : "wire") + " '" + p.name +
                             "' at time " + timeText(state.getTime()) +
                             " s: non-finite length, speed or tension (l=" + std::to_string(l) +
                             " m, ldot=" + std::to_string(ldot) + " m/s, T=" + std::to_string(t) +
                             " N)";
        throw std::runtime_error(ws.problem.message);
      }
      ws.passive[i] = tp;
      ws.total[i] = t;
      dissipation += (tp - spring) * ldot;
      active_power -= a[i] * ldot;
    }
    return {dissipation, active_power};
  }
  Workspace& compute(const SimTK::State& state) const {
    Workspace& ws = workspace(state);
    compute(state, ws);
    return ws;
  }

  /// The mobilized body a point's force acts on (a quasi-static link's point: its parent;
  /// invalid = ground) and the point's station from that body's origin, in G.
  SimTK::MobilizedBodyIndex forceBody(int j, const Workspace& ws, SimTK::Vec3& r_G) const {
    const VirtualLinkSet::Point& pt = set_.point(j);
    if (pt.link >= 0) {
      if (pt.body.isValid()) r_G = toSimTK(ws.pos[j]) - ws.bodies.X_GB[pt.body].p();
    } else {
      r_G = toSimTK(ws.arm[j]);
    }
    return pt.body;
  }

  /// Point forces of the tensions ws.total as body spatial forces (about body origins, in G);
  /// points on quasi-static links act on the link's parent (their sum is ~0).
  void addBodyForces(const Workspace& ws, SimTK::Vector_<SimTK::SpatialVec>& Fv) const {
    // Simbody's body-force Vector_ is contiguous; indexing it element by element goes through
    // a virtual helper per access.
    if (!Fv.hasContiguousData())
      throw std::logic_error("WireForceElement: Simbody's body forces are not contiguous");
    SimTK::SpatialVec* F = reinterpret_cast<SimTK::SpatialVec*>(Fv.updContiguousScalarData());
    for (int i = 0; i < np_; ++i) {
      const double t = ws.total[i];
      if (t == 0) continue;
      if (poseDependent(i)) {
        addPoseDependentWrenches(ws, i, t, [&](SimTK::MobilizedBodyIndex body,
                                               const SimTK::Vec3& r, const SimTK::Vec3& f) {
          F[body][0] += r % f;
          F[body][1] += f;
        });
        continue;
      }
      const int b = set_.pathBegin(i), e = set_.pathEnd(i);
      for (int j = b; j < e; ++j) {
        // Onto a link point's parent: the balanced link's wrench is only the regularising
        // drag's reaction (-E xdot), which belongs to the parent (it keeps the energy budget
        // exact).
        SimTK::Vec3 r;
        const SimTK::MobilizedBodyIndex body = forceBody(j, ws, r);
        if (!body.isValid()) continue;
        const SimTK::Vec3 f = toSimTK(Vec3(-t * lengthGradientAt(&ws.dir[b], e - b, j - b)));
        F[body][0] += r % f;
        F[body][1] += f;
      }
    }
  }

  /// Point forces -t dl/dp of pose-dependent path i at its current points (tangent points
  /// included, on their surfaces' bodies): add(body, station from its origin in G, force in G).
  template <class Add>
  void addPoseDependentWrenches(const Workspace& ws, int i, double t, Add add) const {
    const WireKinematicsData& d = ws.current[0];
    const int o = pose_paths_->pointOffset(i), n = d.point_count[i];
    for (int a = 0; a < n; ++a) {
      const int link = d.point_link[o + a];
      if (link < 0) continue;
      const SimTK::MobilizedBodyIndex body = sys_.mobilizedBody(link).getMobilizedBodyIndex();
      const SimTK::Vec3 r = toSimTK(d.point_G_m[o + a]) - ws.bodies.X_GB[body].p();
      add(body, r, toSimTK(Vec3(-t * lengthGradientAt(&d.segment_u_G[o], n, a))));
    }
  }

  /// Moving path points: -T dl/dq_c on their coordinates' DOFs (generalized forces).
  void addMobilityForces(const Workspace& ws, SimTK::Vector& mobility) const {
    if (!pose_paths_) return;
    for (int i = 0; i < np_; ++i)
      for (int t = pose_paths_->coordinateTermOffset(i); t < pose_paths_->coordinateTermOffset(i + 1);
           ++t)
        mobility[pose_paths_->coordinateTermDof(t)] -=
            ws.total[i] * ws.current[0].coordinate_term_dl_m[t];
  }

  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& bodyForces,
                 SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector& mobilityForces) const override {
    Workspace& ws = workspace(state);
    const auto powers = compute(state, ws);
    addBodyForces(ws, bodyForces);
    addMobilityForces(ws, mobilityForces);
    SimTK::Vector& zdot_v = state.updZDot(sub_);
    const SimTK::Vector& z_v = state.getZ(sub_);
    double* zdot = zdot_v.updContiguousScalarData();  // the State's z: contiguous
    const double* z = z_v.getContiguousScalarData();
    zdot[z_] = powers.first;
    zdot[z_ + 1] = powers.second;
    for (int v = 0; v < set_.linkCount(); ++v) {
      const int o = z_ + 2 + 7 * v;
      // qdot = 1/2 (0, w) * q  (w in F: dR_FM/dt = [w] R_FM), pdot = v (in F).
      const SimTK::SpatialVec& V = ws.rates.V_FM[v];
      const SimTK::Vec3& w = V[0];
      const double q0 = z[o], q1 = z[o + 1], q2 = z[o + 2], q3 = z[o + 3];
      zdot[o] = 0.5 * (-w[0] * q1 - w[1] * q2 - w[2] * q3);
      zdot[o + 1] = 0.5 * (w[0] * q0 + w[1] * q3 - w[2] * q2);
      zdot[o + 2] = 0.5 * (-w[0] * q3 + w[1] * q0 + w[2] * q1);
      zdot[o + 3] = 0.5 * (w[0] * q2 - w[1] * q1 + w[2] * q0);
      for (int k = 0; k < 3; ++k) zdot[o + 4 + k] = V[1][k];
    }
  }

  /// Per path, the u indices of the mobilizers between its bodies (the union of their paths
  /// to the root, less the common part: a path's unit-tension wrench sums to zero, so the
  /// mobilizers above the common ancestor get nothing). Topology only; built once per State.
  void buildPathDofs(const SimTK::State& state, Workspace& ws) const {
    const SimTK::SimbodyMatterSubsystem& matter = sys_.matter();
    auto parentOf = [&](SimTK::MobilizedBodyIndex b) {
      return matter.getMobilizedBody(b).getParentMobilizedBody().getMobilizedBodyIndex();
    };
    ws.dof_offset.assign(1, 0);
    ws.dofs.clear();
    for (int i = 0; i < np_; ++i) {
      std::vector<std::vector<int>> chains;  // body indices from the body up to ground (0)
      for (int j = set_.pathBegin(i); j < set_.pathEnd(i); ++j) {
        const SimTK::MobilizedBodyIndex b = set_.point(j).body;
        std::vector<int> chain;
        for (SimTK::MobilizedBodyIndex x = b.isValid() ? b : SimTK::GroundIndex;
             x != SimTK::GroundIndex; x = parentOf(x))
          chain.push_back(x);
        chain.push_back(0);
        chains.push_back(std::move(chain));
      }
      // Common ancestors: bodies present in every chain.
      std::vector<int> bodies;
      for (const auto& c : chains)
        for (int x : c) {
          bool everywhere = true;
          for (const auto& d : chains)
            everywhere = everywhere && std::find(d.begin(), d.end(), x) != d.end();
          if (!everywhere && std::find(bodies.begin(), bodies.end(), x) == bodies.end())
            bodies.push_back(x);
        }
      for (int x : bodies) {
        const SimTK::MobilizedBody& mb = matter.getMobilizedBody(SimTK::MobilizedBodyIndex(x));
        const int u0 = mb.getFirstUIndex(state), n = mb.getNumU(state);
        for (int k = 0; k < n; ++k) ws.dofs.push_back(u0 + k);
      }
      ws.dof_offset.push_back(static_cast<int>(ws.dofs.size()));
    }
  }

  void linearize(const SimTK::State& state, Eigen::MatrixXd& K, Eigen::MatrixXd& C) const {
    Workspace& ws = compute(state);
    if (static_cast<int>(ws.dof_offset.size()) != np_ + 1) buildPathDofs(state, ws);
    const SimTK::SimbodyMatterSubsystem& matter = sys_.matter();
    const int nu = state.getNU();
    matter.calcSystemJacobian(state, ws.phi);  // nb x nu spatial velocities per unit u
    K.setZero(nu, nu);
    C.setZero(nu, nu);
    std::vector<SimTK::MobilizedBodyIndex>& wb = ws.lin_bodies;
    std::vector<SimTK::SpatialVec>& wf = ws.lin_wrenches;
    for (int i = 0; i < np_; ++i) {
      const PathForceParameters& p = params_[i];
      // Slopes of the force law where it is active (passive > 0: spring || damper engaged):
      // the spring's stiffness (2 k s / delta in a toe region) and the damping in effect.
      if (!p.freeSign() && !(ws.passive[i] > 0)) continue;
      const double kc = springStiffness(p, ws.length[i]);
      const double cc = dampingCoefficient(p, ws.length[i]);
      if (kc == 0 && cc == 0) continue;
      if (poseDependent(i)) {  // the core's J row
        const SparseMatrixRM& J = ws.current[0].J;
        for (SparseMatrixRM::InnerIterator r(J, i); r; ++r)
          for (SparseMatrixRM::InnerIterator c(J, i); c; ++c) {
            K(r.col(), c.col()) += kc * r.value() * c.value();
            C(r.col(), c.col()) += cc * r.value() * c.value();
          }
        continue;
      }
      // Body wrenches (about body origins, in G) of a unit tension.
      wb.clear();
      wf.clear();
      const int b = set_.pathBegin(i), e = set_.pathEnd(i);
      for (int j = b; j < e; ++j) {
        SimTK::Vec3 r;
        const SimTK::MobilizedBodyIndex body = forceBody(j, ws, r);
        if (!body.isValid()) continue;
        const SimTK::Vec3 f = toSimTK(Vec3(-lengthGradientAt(&ws.dir[b], e - b, j - b)));
        size_t k = 0;
        while (k < wb.size() && wb[k] != body) ++k;
        if (k == wb.size()) {
          wb.push_back(body);
          wf.emplace_back(SimTK::Vec3(0), SimTK::Vec3(0));
        }
        wf[k][0] += r % f;
        wf[k][1] += f;
      }
      // J row on the path's DOFs: J_i = -sum_b Phi_b^T G_b (tau = Phi^T F = -J^T T).
      const int d0 = ws.dof_offset[i], nd = ws.dof_offset[i + 1] - d0;
      ws.lin_row.resize(nd);
      for (int t = 0; t < nd; ++t) {
        const int k = ws.dofs[d0 + t];
        double v = 0;
        for (size_t q = 0; q < wb.size(); ++q) {
          const SimTK::SpatialVec& H = ws.phi(wb[q], k);
          v -= ~wf[q][0] * H[0] + ~wf[q][1] * H[1];
        }
        ws.lin_row[t] = v;
      }
      for (int r = 0; r < nd; ++r)
        for (int t = 0; t < nd; ++t) {
          const double jj = ws.lin_row[r] * ws.lin_row[t];
          K(ws.dofs[d0 + r], ws.dofs[d0 + t]) += kc * jj;
          C(ws.dofs[d0 + r], ws.dofs[d0 + t]) += cc * jj;
        }
    }
  }

  SimTK::Real calcPotentialEnergy(const SimTK::State& state) const override {
    Workspace& ws = workspace(state);
    computePositions(state, false, ws);
    computeLengths(ws);
    computePoseDependent(state, false, ws);
    double e = 0;
    for (int i = 0; i < np_; ++i) e += elasticEnergy(params_[i], ws.length[i]);
    return e;
  }

  const SimTK::Vector& active(const SimTK::State& state) const {
    return SimTK::Value<SimTK::Vector>::downcast(state.getDiscreteVariable(sub_, dv_)).get();
  }
  SimTK::Vector& updActive(SimTK::State& state) const {
    return SimTK::Value<SimTK::Vector>::updDowncast(state.updDiscreteVariable(sub_, dv_)).upd();
  }

  const SomatoSystem& sys_;
  std::vector<PathForceParameters> params_;
  ForceElementOptions options_;
  VirtualLinkSet set_;  ///< the quasi-static links and every path's points
  VirtualLinkRateBalance rates_;
  int np_ = 0;
  /// The paths by the core's path law when some are pose-dependent (conditional or moving
  /// points, wraps): those rows' lengths, speeds and forces come from it; null otherwise.
  std::shared_ptr<const WirePaths> pose_paths_;
  SimTK::SubsystemIndex sub_;
  // Indices into the State, set by realizeTopology (const in Simbody's interface): the Simbody
  // idiom for a force element's state variables and cache entries, hence mutable. Everything
  // an evaluation writes lives in the State's Workspace.
  mutable SimTK::DiscreteVariableIndex dv_;
  mutable SimTK::ZIndex z_;
  mutable SimTK::CacheEntryIndex ws_;
};

namespace {
std::vector<PathForceParameters> checked(const SomatoSystem& system,
                                         std::vector<PathForceParameters> params) {
  const int nl = static_cast<int>(system.model().wires.size() + system.model().cartilages.size());
  if (static_cast<int>(params.size()) != nl)
    throw std::invalid_argument("WireForceElement: expected " + std::to_string(nl) +
                                " path parameters, got " + std::to_string(params.size()));
  return params;
}
}  // namespace

WireForceElement::WireForceElement(SomatoSystem& system, std::vector<PathForceParameters> params,
                                   ForceElementOptions options)
    : WireForceElement(system, system.model(), checked(system, std::move(params)), options) {}

WireForceElement::WireForceElement(SomatoSystem& system, const Model& paths_model,
                                   std::vector<PathForceParameters> params,
                                   ForceElementOptions options) {
  impl_ = new Impl(system, paths_model, std::move(params), options);
  impl_->sub_ = system.updForces().getMySubsystemIndex();
  SimTK::Force::Custom force(system.updForces(), impl_);  // the subsystem owns impl_
  index_ = force.getForceIndex();
  subsystem_ = &system.updForces();
}

int WireForceElement::quasiStaticLinkCount() const { return impl_->set_.linkCount(); }
const std::string& WireForceElement::quasiStaticLinkName(int k) const {
  if (k < 0 || k >= quasiStaticLinkCount())
    throw std::out_of_range("WireForceElement: no quasi-static link " + std::to_string(k));
  return impl_->set_.link(k).name;
}

void WireForceElement::quasiStaticLinkMotion(const SimTK::State& state, int k,
                                             SimTK::Transform& X_FM,
                                             SimTK::SpatialVec& V_FM) const {
  const Impl::Workspace& ws = impl_->compute(state);
  X_FM = ws.X_FM.at(k);
  V_FM = ws.rates.V_FM.at(k);
}

void WireForceElement::quasiStaticLinkMotions(const SimTK::State& state,
                                              std::vector<SimTK::Transform>& X_FM,
                                              std::vector<SimTK::SpatialVec>& V_FM) const {
  const Impl::Workspace& ws = impl_->compute(state);
  X_FM = ws.X_FM;
  V_FM = ws.rates.V_FM;
}

void WireForceElement::tensionLinearization(const SimTK::State& state, Eigen::MatrixXd& K_gen,
                                            Eigen::MatrixXd& C_gen) const {
  impl_->linearize(state, K_gen, C_gen);
}

void WireForceElement::setQuasiStaticLinkPose(SimTK::State& state, int k,
                                              const SimTK::Transform& X_FM) const {
  SimTK::Vector& z = state.updZ(impl_->sub_);
  const int o = impl_->z_ + 2 + 7 * k;
  const SimTK::Quaternion q = X_FM.R().convertRotationToQuaternion();
  for (int a = 0; a < 4; ++a) z[o + a] = q[a];
  for (int a = 0; a < 3; ++a) z[o + 4 + a] = X_FM.p()[a];
}

void WireForceElement::setDisabled(SimTK::State& state, bool disabled) const {
  subsystem_->setForceIsDisabled(state, index_, disabled);
}

WireForceElement::~WireForceElement() = default;

const std::vector<PathForceParameters>& WireForceElement::parameters() const {
  return impl_->params_;
}
int WireForceElement::size() const { return impl_->np_; }

void WireForceElement::setActiveTension(SimTK::State& state, int path, double tension_N) const {
  if (path < 0 || path >= size())
    throw std::invalid_argument("setActiveTension: no path " + std::to_string(path));
  const PathForceParameters& p = impl_->params_[path];
  if (!std::isfinite(tension_N) || tension_N < 0) {
    Diagnostic d;
    d.file = p.where.file;
    d.line = p.where.line;
    d.element = "wire";
    d.name = p.name;
    d.message = "active tension at time " + timeText(state.getTime()) + " s is " +
                std::to_string(tension_N) + " N (must be finite and >= 0)";
    throw InputError({d});
  }
  if (!p.is_muscle) {
    if (tension_N == 0) return;
    throw std::invalid_argument("setActiveTension: '" + p.name + "' is not a muscle");
  }
  impl_->updActive(state)[path] = tension_N;
}

void WireForceElement::setActiveTensions(SimTK::State& state, const Eigen::VectorXd& t) const {
  if (t.size() != size())
    throw std::invalid_argument("setActiveTensions: expected " + std::to_string(size()) +
                                " tensions");
  for (int i = 0; i < size(); ++i) setActiveTension(state, i, t[i]);
}

const SimTK::Vector& WireForceElement::activeTensions(const SimTK::State& state) const {
  return impl_->active(state);
}

void WireForceElement::evaluate(const SimTK::State& state, Eigen::VectorXd& length_m,
                                Eigen::VectorXd& speed_m_per_s, Eigen::VectorXd& passive_N,
                                Eigen::VectorXd& total_N) const {
  const Impl::Workspace& ws = impl_->compute(state);
  length_m = ws.length;
  speed_m_per_s = ws.ldot;
  passive_N = ws.passive;
  total_N = ws.total;
}

Eigen::VectorXd WireForceElement::generalizedForces(const SimTK::State& state) const {
  const Impl::Workspace& ws = impl_->compute(state);
  const SimTK::SimbodyMatterSubsystem& matter = impl_->sys_.matter();
  SimTK::Vector_<SimTK::SpatialVec> F(matter.getNumBodies());
  F.setToZero();
  impl_->addBodyForces(ws, F);
  SimTK::Vector f;
  matter.multiplyBySystemJacobianTranspose(state, F, f);
  impl_->addMobilityForces(ws, f);
  Eigen::VectorXd out(f.size());
  for (int i = 0; i < f.size(); ++i) out[i] = f[i];
  return out;
}

double WireForceElement::potentialEnergy(const SimTK::State& state) const {
  return impl_->calcPotentialEnergy(state);
}

double WireForceElement::dissipatedEnergy(const SimTK::State& state) const {
  return state.getZ(impl_->sub_)[impl_->z_];
}

int WireForceElement::energyIntegralZIndex(const SimTK::State& state) const {
  return static_cast<int>(state.getZStart(impl_->sub_)) + impl_->z_;
}

double WireForceElement::activeWork(const SimTK::State& state) const {
  return state.getZ(impl_->sub_)[SimTK::ZIndex(impl_->z_ + 1)];
}

void WireForceElement::resetEnergyIntegrals(SimTK::State& state) const {
  state.updZ(impl_->sub_)[impl_->z_] = 0;
  state.updZ(impl_->sub_)[SimTK::ZIndex(impl_->z_ + 1)] = 0;
}

const Status& WireForceElement::problem(const SimTK::State& state) const {
  return impl_->workspace(state).problem;
}

}  // namespace somato
