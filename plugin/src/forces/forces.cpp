#include <somato/plugin/forces/forces.h>

#include <somato/plugin/system/convert.h>

#include "number_text.h"

#include <Eigen/Dense>
#include <algorithm>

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
    p.kind = w.kind;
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
    p.is_cartilage = true;
    p.where = k.where;
    p.stiffness_N_per_m = k.stiffness_N_per_m;
    p.damping_Ns_per_m = k.damping_Ns_per_m;
    p.slack_length_m = k.rest_length_m ? *k.rest_length_m : default_lengths_m[nw + c];
  }
  return out;
}

namespace {
/// Solves A x = b in place (x overwrites b) for a small symmetric positive definite n x n A
/// (column-major; only the lower triangle is read, and overwritten by its Cholesky factor).
void choleskySolve(double* A, int n, double* b) {
  for (int j = 0; j < n; ++j) {
    double d = A[j + j * n];
    for (int k = 0; k < j; ++k) d -= A[j + k * n] * A[j + k * n];
    d = std::sqrt(d);
    A[j + j * n] = d;
    for (int i = j + 1; i < n; ++i) {
      double v = A[i + j * n];
      for (int k = 0; k < j; ++k) v -= A[i + k * n] * A[j + k * n];
      A[i + j * n] = v / d;
    }
  }
  for (int i = 0; i < n; ++i) {  // L y = b
    double v = b[i];
    for (int k = 0; k < i; ++k) v -= A[i + k * n] * b[k];
    b[i] = v / A[i + i * n];
  }
  for (int i = n - 1; i >= 0; --i) {  // L^T x = y
    double v = b[i];
    for (int k = i + 1; k < n; ++k) v -= A[k + i * n] * b[k];
    b[i] = v / A[i + i * n];
  }
}
}  // namespace

void applyToeRegion(std::vector<PathForceParameters>& params, double toe_stretch_m) {
  for (PathForceParameters& p : params) applyToeRegion(static_cast<PathLaw&>(p), toe_stretch_m);
}

// ---------------------------------------------------------------------------------------
class WireForceElement::Impl : public SimTK::Force::Custom::Implementation {
 public:
  /// A path point: on a Simbody body (mobod valid; ground = invalid and vl < 0) or on a
  /// quasi-static virtual link vl.
  struct Pt {
    SimTK::MobilizedBodyIndex mobod;
    int vl = -1;
    SimTK::Vec3 p_L;
  };
  struct VL {
    std::string name;
    SimTK::MobilizedBodyIndex parent;  ///< invalid = ground
    SimTK::Transform X_FM0;            ///< default pose
  };
  /// A group of quasi-static links coupled by shared paths.
  struct Group {
    std::vector<int> vls;
    std::vector<int> paths;
  };

  Impl(const SomatoSystem& sys, const Model& paths_model, std::vector<PathForceParameters> params,
       ForceElementOptions opt)
      : sys_(sys), params_(std::move(params)), options_(opt) {
    const Topology ftopo = buildTopology(paths_model);
    const WirePaths paths(paths_model, ftopo);
    np_ = paths.size();
    if (static_cast<int>(params_.size()) != np_)
      throw std::invalid_argument("WireForceElement: expected " + std::to_string(np_) +
                                  " path parameters, got " + std::to_string(params_.size()));
    const Topology& st = sys.topology();
    std::vector<int> vl_of_link(ftopo.links.size(), -1);
    auto mobodOf = [&](int flink) -> SimTK::MobilizedBodyIndex {
      if (flink < 0) return SimTK::MobilizedBodyIndex();
      const int sl = st.findLink(ftopo.links[flink].name);
      if (sl < 0) return SimTK::MobilizedBodyIndex();
      return sys.mobilizedBody(sl).getMobilizedBodyIndex();
    };
    for (size_t k = 0; k < ftopo.links.size(); ++k) {
      const Link& L = ftopo.links[k];
      if (st.findLink(L.name) >= 0) continue;
      if (!L.is_virtual)
        throw std::invalid_argument("WireForceElement: body '" + L.name +
                                    "' of the paths model is not in the Simbody system");
      if (L.parent >= 0 && st.findLink(ftopo.links[L.parent].name) < 0)
        throw std::invalid_argument(
            "WireForceElement: virtual link '" + L.name +
            "' has a virtual link as parent (not supported quasi-statically)");
      vl_of_link[k] = static_cast<int>(vls_.size());
      VL v;
      v.name = L.name;
      v.parent = mobodOf(L.parent);
      v.X_FM0 = toSimTK(paths_model.virtual_links[L.element].default_pose);
      vls_.push_back(v);
    }
    path_offset_.push_back(0);
    for (int i = 0; i < np_; ++i) {
      for (const WirePaths::Point& q : paths.points(i)) {
        Pt pt;
        pt.p_L = toSimTK(q.p_L_m);
        if (q.link >= 0 && vl_of_link[q.link] >= 0)
          pt.vl = vl_of_link[q.link];
        else
          pt.mobod = mobodOf(q.link);
        pts_.push_back(pt);
      }
      path_offset_.push_back(static_cast<int>(pts_.size()));
    }
    // Links touched per path (jx slots) and groups (union-find over shared paths).
    const int nv = static_cast<int>(vls_.size());
    std::vector<int> uf(nv);
    for (int v = 0; v < nv; ++v) uf[v] = v;
    auto find = [&](int v) {
      while (uf[v] != v) v = uf[v] = uf[uf[v]];
      return v;
    };
    jx_offset_.push_back(0);
    for (int i = 0; i < np_; ++i) {
      std::vector<int> touched;
      for (int j = path_offset_[i]; j < path_offset_[i + 1]; ++j)
        if (pts_[j].vl >= 0 &&
            std::find(touched.begin(), touched.end(), pts_[j].vl) == touched.end())
          touched.push_back(pts_[j].vl);
      for (size_t t = 1; t < touched.size(); ++t) uf[find(touched[t])] = find(touched[0]);
      jx_vl_.insert(jx_vl_.end(), touched.begin(), touched.end());
      jx_offset_.push_back(static_cast<int>(jx_vl_.size()));
    }
    std::vector<int> group_of_root(nv, -1);
    vl_group_.assign(nv, -1);
    vl_slot_.assign(nv, -1);
    for (int v = 0; v < nv; ++v) {
      const int r = find(v);
      if (group_of_root[r] < 0) {
        group_of_root[r] = static_cast<int>(groups_.size());
        groups_.emplace_back();
      }
      Group& g = groups_[group_of_root[r]];
      vl_group_[v] = group_of_root[r];
      vl_slot_[v] = static_cast<int>(g.vls.size());
      g.vls.push_back(v);
    }
    for (int i = 0; i < np_; ++i)
      if (jx_offset_[i + 1] > jx_offset_[i])
        groups_[vl_group_[jx_vl_[jx_offset_[i]]]].paths.push_back(i);
    jx_.assign(jx_vl_.size(), SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
    scratch_.resize(groups_.size());
    for (size_t gi = 0; gi < groups_.size(); ++gi) {
      const int n = 6 * static_cast<int>(groups_[gi].vls.size());
      scratch_[gi].A.resize(n * n);
      scratch_[gi].rhs.resize(n);
      scratch_[gi].xd.resize(n);
      const int m = static_cast<int>(groups_[gi].paths.size());
      scratch_[gi].R.resize(m * n);
      scratch_[gi].spring.resize(m);
      scratch_[gi].damping.resize(m);
      scratch_[gi].taut.resize(m);
    }
    pos_.resize(pts_.size());
    vel_.resize(pts_.size());
    arm_.resize(pts_.size());
    dir_.resize(pts_.size());
    seg_.resize(pts_.size());
    X_GL_.resize(nv);
    X_FM_.resize(nv);
    R_GF_.resize(nv);
    V_FM_.assign(nv, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
    length_ = Eigen::VectorXd::Zero(np_);
    ldot_ = passive_ = total_ = ldot0_ = length_;
    active_.assign(np_, 0);
    if (!options_.dampers)
      for (auto& p : params_) p.damping_Ns_per_m = 0;
    applyToeRegion(params_, options_.toe_stretch_m);
  }

  void realizeTopology(SimTK::State& state) const override {
    dv_ = state.allocateDiscreteVariable(sub_, SimTK::Stage::Dynamics,
                                         new SimTK::Value<SimTK::Vector>(SimTK::Vector(np_, 0.0)));
    SimTK::Vector z0(2 + 7 * static_cast<int>(vls_.size()), 0.0);
    for (size_t v = 0; v < vls_.size(); ++v) {
      const SimTK::Quaternion q = vls_[v].X_FM0.R().convertRotationToQuaternion();
      for (int a = 0; a < 4; ++a) z0[2 + 7 * v + a] = q[a];
      for (int a = 0; a < 3; ++a) z0[2 + 7 * v + 4 + a] = vls_[v].X_FM0.p()[a];
    }
    z_ = state.allocateZ(sub_, z0);
  }

  bool dependsOnlyOnPositions() const override { return false; }

  /// Poses of the quasi-static links (from z) and of every point; with velocities: the
  /// points' velocities with the links held to their parents (xdot = 0).
  void computePositions(const SimTK::State& state, bool velocities) const {
    const SimTK::SimbodyMatterSubsystem& matter = sys_.matter();
    // Every body's pose and velocity once (each Simbody accessor is a checked cache lookup).
    const int nb = matter.getNumBodies();
    body_X_.resize(nb);
    body_V_.resize(nb);
    for (SimTK::MobilizedBodyIndex b(0); b < nb; ++b) {
      const SimTK::MobilizedBody& mb = matter.getMobilizedBody(b);
      body_X_[b] = mb.getBodyTransform(state);
      if (velocities) body_V_[b] = mb.getBodyVelocity(state);
    }
    const double* z = state.getZ(sub_).getContiguousScalarData();
    for (size_t v = 0; v < vls_.size(); ++v) {
      const int o = z_ + 2 + 7 * static_cast<int>(v);
      SimTK::Quaternion q(SimTK::Vec4(z[o], z[o + 1], z[o + 2], z[o + 3]));  // normalises
      X_FM_[v] = SimTK::Transform(SimTK::Rotation(q), SimTK::Vec3(z[o + 4], z[o + 5], z[o + 6]));
      const SimTK::MobilizedBodyIndex p =
          vls_[v].parent.isValid() ? vls_[v].parent : SimTK::GroundIndex;
      R_GF_[v] = body_X_[p].R();
      X_GL_[v] = body_X_[p] * X_FM_[v];
    }
    for (size_t j = 0; j < pts_.size(); ++j) {
      const Pt& pt = pts_[j];
      SimTK::MobilizedBodyIndex body = pt.mobod;
      SimTK::Vec3 p;
      if (pt.vl >= 0) {
        const SimTK::Transform& X = X_GL_[pt.vl];
        arm_[j] = X.R() * pt.p_L;  // from the link origin
        p = X.p() + arm_[j];
        body = vls_[pt.vl].parent;
      } else if (body.isValid()) {
        const SimTK::Transform& X = body_X_[body];
        arm_[j] = X.R() * pt.p_L;
        p = X.p() + arm_[j];
      } else {
        arm_[j] = SimTK::Vec3(0);
        p = pt.p_L;
      }
      pos_[j] = toEigen(p);
      if (!velocities) continue;
      if (!body.isValid()) {
        vel_[j].setZero();
        continue;
      }
      const SimTK::SpatialVec& V = body_V_[body];
      vel_[j] = toEigen(V[1] + V[0] % (p - body_X_[body].p()));
    }
  }

  /// Lengths of all paths, unit segment directions and segment lengths from pos_ (the core
  /// segment rule, exact lengths).
  void computeLengths() const {
    for (int i = 0; i < np_; ++i) {
      const int b = path_offset_[i], e = path_offset_[i + 1];
      length_[i] = computePathSegments(&pos_[b], e - b, 0.0, &dir_[b], &seg_[b]);
    }
  }

  /// Velocities of the quasi-static links from the balance J_x^T T = 0 (see forces.h).
  /// a: the active tensions (N), one per path.
  void solveLinks(const double* a) const {
    // J_x rows (rotation part, translation part; in F = the parent's body frame).
    for (int i = 0; i < np_; ++i) {
      for (int t = jx_offset_[i]; t < jx_offset_[i + 1]; ++t) {
        const int v = jx_vl_[t];
        SimTK::Vec3 m(0), f(0);
        const int b = path_offset_[i], e = path_offset_[i + 1];
        for (int j = b; j < e; ++j) {
          if (pts_[j].vl != v) continue;
          const SimTK::Vec3 g = toSimTK(lengthGradientAt(&dir_[b], e - b, j - b));  // dl/dp_j
          m += arm_[j] % g;
          f += g;
        }
        jx_[t] = SimTK::SpatialVec(~R_GF_[v] * m, ~R_GF_[v] * f);
      }
    }
    link_dissipation_ = 0;
    for (size_t gi = 0; gi < groups_.size(); ++gi) {
      const Group& g = groups_[gi];
      const int n = 6 * static_cast<int>(g.vls.size());
      const int m = static_cast<int>(g.paths.size());
      GroupScratch& gs = scratch_[gi];
      double* A = gs.A.data();
      double* R = gs.R.data();
      double* rhs = gs.rhs.data();
      double* xd = gs.xd.data();
      double cmax = 0, rate = 0;
      for (int r = 0; r < m; ++r) {
        const int i = g.paths[r];
        const PathForceParameters& p = params_[i];
        cmax = std::max(cmax, p.damping_Ns_per_m);
        if (p.damping_Ns_per_m > 0) rate = std::max(rate, p.stiffness_N_per_m / p.damping_Ns_per_m);
        double* row = R + r * n;
        std::fill(row, row + n, 0.0);
        for (int t = jx_offset_[i]; t < jx_offset_[i + 1]; ++t) {
          const int o = 6 * vl_slot_[jx_vl_[t]];
          for (int k = 0; k < 3; ++k) {
            row[o + k] = jx_[t][0][k];
            row[o + 3 + k] = jx_[t][1][k];
          }
        }
        // Per path: the spring tension, the damping in effect, whether it can pull.
        const PathLawAtLength at = pathLawAt(p, length_[i]);
        gs.spring[r] = at.spring_N;
        gs.damping[r] = at.damping_Ns_per_m;
        gs.taut[r] = at.engaged;
      }
      double eps = options_.link_drag_fraction * std::max(cmax, 1e-3);
      if (options_.link_drag_limits_rates && rate > 0) {
        // Lateral (geometric) stiffness of the group's points: a point of a path under
        // tension T between segments of lengths a and b resists a sideways move with
        // T (1/a + 1/b); no damper acts sideways, so with the drag alone that mode relaxes
        // at G / eps. The drag is raised to G / rate: no faster than the paths' own k/c.
        double G = 0;
        for (int r = 0; r < m; ++r) {
          const int i = g.paths[r];
          const double T = gs.spring[r] + a[i];
          if (!(T > 0)) continue;
          const int b = path_offset_[i], e = path_offset_[i + 1];
          for (int j = b; j < e; ++j) {
            if (pts_[j].vl < 0) continue;
            if (j > b) G += T / std::max(seg_[j - 1], kSegmentContactRadius_m);
            if (j + 1 < e) G += T / std::max(seg_[j], kSegmentContactRadius_m);
          }
        }
        eps = std::max(eps, G / rate);
      }
      // Initial active set: taut paths pulling at xdot = 0 (cartilages always).
      for (int r = 0; r < m; ++r) {
        const int i = g.paths[r];
        active_[i] =
            params_[i].is_cartilage || (gs.taut[r] && gs.spring[r] + gs.damping[r] * ldot0_[i] > 0);
      }
      for (int iter = 0; iter < 20; ++iter) {
        std::fill(A, A + n * n, 0.0);
        for (int k = 0; k < n; ++k) A[k + k * n] = eps * (k % 6 < 3 ? 0.05 * 0.05 : 1.0);
        std::fill(rhs, rhs + n, 0.0);
        for (int r = 0; r < m; ++r) {
          const int i = g.paths[r];
          const double* row = R + r * n;
          double t0 = a[i];
          if (active_[i]) {
            t0 += gs.spring[r] + gs.damping[r] * ldot0_[i];
            const double c = gs.damping[r];
            for (int col = 0; col < n; ++col) {  // lower triangle of A += c row row^T
              const double cv = c * row[col];
              if (cv == 0) continue;
              for (int k = col; k < n; ++k) A[k + col * n] += cv * row[k];
            }
          }
          for (int k = 0; k < n; ++k) rhs[k] -= t0 * row[k];
        }
        std::copy(rhs, rhs + n, xd);
        choleskySolve(A, n, xd);  // A is SPD (drag > 0); reads the lower part
        bool changed = false;
        for (int r = 0; r < m; ++r) {
          const int i = g.paths[r];
          if (params_[i].is_cartilage || !gs.taut[r]) continue;
          const double* row = R + r * n;
          double jv = 0;
          for (int k = 0; k < n; ++k) jv += row[k] * xd[k];
          const double trial = gs.spring[r] + gs.damping[r] * (ldot0_[i] + jv);
          const char want = trial > 0;
          if (want != active_[i]) {
            active_[i] = want;
            changed = true;
          }
        }
        if (!changed) break;
      }
      // The regularisation's drag eps xdot^2 is dissipated too (it closes the energy budget).
      for (int k = 0; k < n; ++k)
        link_dissipation_ += eps * (k % 6 < 3 ? 0.05 * 0.05 : 1.0) * xd[k] * xd[k];
      for (int v : g.vls) {
        const int o = 6 * vl_slot_[v];
        V_FM_[v] = SimTK::SpatialVec(SimTK::Vec3(xd[o], xd[o + 1], xd[o + 2]),
                                     SimTK::Vec3(xd[o + 3], xd[o + 4], xd[o + 5]));
      }
    }
    for (int i = 0; i < np_; ++i) {
      double ld = ldot0_[i];
      for (int t = jx_offset_[i]; t < jx_offset_[i + 1]; ++t)
        ld += ~jx_[t][0] * V_FM_[jx_vl_[t]][0] + ~jx_[t][1] * V_FM_[jx_vl_[t]][1];
      ldot_[i] = ld;
    }
  }

  /// Kinematics and tensions of a state (Velocity) into length_, ldot_, passive_, total_;
  /// returns (dissipation power, active power on the body).
  std::pair<double, double> compute(const SimTK::State& state) const {
    computePositions(state, true);
    computeLengths();
    for (int i = 0; i < np_; ++i) {
      const int b = path_offset_[i];
      ldot0_[i] = pathLengtheningSpeed(&dir_[b], &vel_[b], path_offset_[i + 1] - b);
    }
    const SimTK::Vector& av = active(state);
    const double* a = av.getContiguousScalarData();  // one Vector(np_): contiguous
    double dissipation = 0, active_power = 0;
    if (!vls_.empty()) {
      solveLinks(a);
      dissipation = link_dissipation_;
    } else {
      ldot_ = ldot0_;
    }
    for (int i = 0; i < np_; ++i) {
      const PathForceParameters& p = params_[i];
      const double l = length_[i], ldot = ldot_[i];
      const PathLawAtLength at = pathLawAt(p, l);
      const double spring = at.spring_N;
      const double tp = at.tension(ldot);
      const double t = tp + a[i];
      if (!std::isfinite(l) || !std::isfinite(ldot) || !std::isfinite(t)) {
        last_problem_ = std::string(p.is_cartilage ? "cartilage" : "wire") + " '" + p.name +
                        "' at time " + timeText(state.getTime()) +
                        " s: non-finite length, speed or tension (l=" + std::to_string(l) +
                        " m, ldot=" + std::to_string(ldot) + " m/s, T=" + std::to_string(t) + " N)";
        throw std::runtime_error(last_problem_);
      }
      passive_[i] = tp;
      total_[i] = t;
      dissipation += (tp - spring) * ldot;
      active_power -= a[i] * ldot;
    }
    return {dissipation, active_power};
  }

  /// Point forces of the tensions total_ as body spatial forces (about body origins, in G);
  /// points on quasi-static links act on the link's parent (their sum is ~0).
  void addBodyForces(SimTK::Vector_<SimTK::SpatialVec>& Fv) const {
    // Simbody's body-force Vector_ is contiguous; indexing it element by element goes through
    // a virtual helper per access.
    if (!Fv.hasContiguousData())
      throw std::logic_error("WireForceElement: Simbody's body forces are not contiguous");
    addBodyForcesTo(reinterpret_cast<SimTK::SpatialVec*>(Fv.updContiguousScalarData()));
  }
  void addBodyForcesTo(SimTK::SpatialVec* F) const {
    for (int i = 0; i < np_; ++i) {
      const double t = total_[i];
      if (t == 0) continue;
      const int b = path_offset_[i], e = path_offset_[i + 1];
      for (int j = b; j < e; ++j) {
        const Pt& pt = pts_[j];
        const SimTK::Vec3 f = toSimTK(Vec3(-t * lengthGradientAt(&dir_[b], e - b, j - b)));
        if (pt.vl >= 0) {
          // Onto the link's parent: the balanced link's wrench is only the regularising drag's
          // reaction (-E xdot), which belongs to the parent (it keeps the energy budget exact).
          const SimTK::MobilizedBodyIndex p = vls_[pt.vl].parent;
          if (!p.isValid()) continue;
          F[p][0] += (toSimTK(pos_[j]) - body_X_[p].p()) % f;
          F[p][1] += f;
          continue;
        }
        if (!pt.mobod.isValid()) continue;
        F[pt.mobod][0] += arm_[j] % f;
        F[pt.mobod][1] += f;
      }
    }
  }

  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& bodyForces,
                 SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector&) const override {
    const auto powers = compute(state);
    addBodyForces(bodyForces);
    SimTK::Vector& zdot_v = state.updZDot(sub_);
    const SimTK::Vector& z_v = state.getZ(sub_);
    double* zdot = zdot_v.updContiguousScalarData();  // the State's z: contiguous
    const double* z = z_v.getContiguousScalarData();
    zdot[z_] = powers.first;
    zdot[z_ + 1] = powers.second;
    for (size_t v = 0; v < vls_.size(); ++v) {
      const int o = z_ + 2 + 7 * static_cast<int>(v);
      // qdot = 1/2 (0, w) * q  (w in F: dR_FM/dt = [w] R_FM), pdot = v (in F).
      const SimTK::Vec3& w = V_FM_[v][0];
      const double q0 = z[o], q1 = z[o + 1], q2 = z[o + 2], q3 = z[o + 3];
      zdot[o] = 0.5 * (-w[0] * q1 - w[1] * q2 - w[2] * q3);
      zdot[o + 1] = 0.5 * (w[0] * q0 + w[1] * q3 - w[2] * q2);
      zdot[o + 2] = 0.5 * (-w[0] * q3 + w[1] * q0 + w[2] * q1);
      zdot[o + 3] = 0.5 * (w[0] * q2 - w[1] * q1 + w[2] * q0);
      for (int k = 0; k < 3; ++k) zdot[o + 4 + k] = V_FM_[v][1][k];
    }
  }

  /// The mobilized body a point's force acts on (a quasi-static link's point: its parent;
  /// invalid = ground) and the point's station from that body's origin, in G.
  SimTK::MobilizedBodyIndex forceBody(int j, SimTK::Vec3& r_G) const {
    const Pt& pt = pts_[j];
    if (pt.vl >= 0) {
      const SimTK::MobilizedBodyIndex p = vls_[pt.vl].parent;
      if (p.isValid()) r_G = toSimTK(pos_[j]) - body_X_[p].p();
      return p;
    }
    r_G = arm_[j];
    return pt.mobod;
  }

  /// Per path, the u indices of the mobilizers between its bodies (the union of their paths
  /// to the root, less the common part: a path's unit-tension wrench sums to zero, so the
  /// mobilizers above the common ancestor get nothing). Topology only; built once.
  void buildPathDofs(const SimTK::State& state) const {
    const SimTK::SimbodyMatterSubsystem& matter = sys_.matter();
    auto parentOf = [&](SimTK::MobilizedBodyIndex b) {
      return matter.getMobilizedBody(b).getParentMobilizedBody().getMobilizedBodyIndex();
    };
    dof_offset_.assign(1, 0);
    dofs_.clear();
    for (int i = 0; i < np_; ++i) {
      std::vector<std::vector<int>> chains;  // body indices from the body up to ground (0)
      for (int j = path_offset_[i]; j < path_offset_[i + 1]; ++j) {
        SimTK::Vec3 r;
        SimTK::MobilizedBodyIndex b = forceBody(j, r);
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
        for (int k = 0; k < n; ++k) dofs_.push_back(u0 + k);
      }
      dof_offset_.push_back(static_cast<int>(dofs_.size()));
    }
  }

  void linearize(const SimTK::State& state, Eigen::MatrixXd& K, Eigen::MatrixXd& C) const {
    compute(state);
    if (static_cast<int>(dof_offset_.size()) != np_ + 1) buildPathDofs(state);
    const SimTK::SimbodyMatterSubsystem& matter = sys_.matter();
    const int nu = state.getNU();
    matter.calcSystemJacobian(state, phi_);  // nb x nu spatial velocities per unit u
    K.setZero(nu, nu);
    C.setZero(nu, nu);
    std::vector<SimTK::MobilizedBodyIndex>& wb = lin_bodies_;
    std::vector<SimTK::SpatialVec>& wf = lin_wrenches_;
    for (int i = 0; i < np_; ++i) {
      const PathForceParameters& p = params_[i];
      // Slopes of the force law where it is active (passive_ > 0: spring || damper engaged):
      // the spring's stiffness (2 k s / delta in a toe region) and the damping in effect.
      if (!p.is_cartilage && !(passive_[i] > 0)) continue;
      const double kc = springStiffness(p, length_[i]);
      const double cc = dampingCoefficient(p, length_[i]);
      if (kc == 0 && cc == 0) continue;
      // Body wrenches (about body origins, in G) of a unit tension.
      wb.clear();
      wf.clear();
      const int b = path_offset_[i], e = path_offset_[i + 1];
      for (int j = b; j < e; ++j) {
        SimTK::Vec3 r;
        const SimTK::MobilizedBodyIndex body = forceBody(j, r);
        if (!body.isValid()) continue;
        const SimTK::Vec3 f = toSimTK(Vec3(-lengthGradientAt(&dir_[b], e - b, j - b)));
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
      const int d0 = dof_offset_[i], nd = dof_offset_[i + 1] - d0;
      lin_row_.resize(nd);
      for (int t = 0; t < nd; ++t) {
        const int k = dofs_[d0 + t];
        double v = 0;
        for (size_t q = 0; q < wb.size(); ++q) {
          const SimTK::SpatialVec& H = phi_(wb[q], k);
          v -= ~wf[q][0] * H[0] + ~wf[q][1] * H[1];
        }
        lin_row_[t] = v;
      }
      for (int r = 0; r < nd; ++r)
        for (int t = 0; t < nd; ++t) {
          const double jj = lin_row_[r] * lin_row_[t];
          K(dofs_[d0 + r], dofs_[d0 + t]) += kc * jj;
          C(dofs_[d0 + r], dofs_[d0 + t]) += cc * jj;
        }
    }
  }

  SimTK::Real calcPotentialEnergy(const SimTK::State& state) const override {
    computePositions(state, false);
    computeLengths();
    double e = 0;
    for (int i = 0; i < np_; ++i) e += elasticEnergy(params_[i], length_[i]);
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
  int np_ = 0;
  std::vector<Pt> pts_;
  std::vector<int> path_offset_;
  std::vector<VL> vls_;
  std::vector<Group> groups_;
  std::vector<int> vl_group_, vl_slot_;
  std::vector<int> jx_offset_, jx_vl_;
  SimTK::SubsystemIndex sub_;
  mutable SimTK::DiscreteVariableIndex dv_;
  mutable SimTK::ZIndex z_;
  mutable std::vector<SimTK::SpatialVec> jx_;
  mutable std::vector<SimTK::Vec3> arm_;  ///< per point: from its body's origin, in G (m)
  /// Per point (in G): position (m), velocity with the links held (m/s), and of the segment
  /// to the next point its unit direction and length (m; both 0 at a path's last point).
  mutable std::vector<Vec3> pos_, vel_, dir_;
  mutable std::vector<double> seg_;
  mutable std::vector<SimTK::Transform> X_GL_, X_FM_, body_X_;
  mutable std::vector<SimTK::SpatialVec> body_V_;
  mutable std::vector<SimTK::Rotation> R_GF_;
  mutable std::vector<SimTK::SpatialVec> V_FM_;
  mutable std::vector<char> active_;
  mutable double link_dissipation_ = 0;
  struct GroupScratch {                            // per group of n = 6 x links dofs and m paths
    std::vector<double> A;                         ///< n x n, column-major (lower triangle used)
    std::vector<double> R;                         ///< m x n, row-major: the paths' rows of J_x
    std::vector<double> rhs, xd, spring, damping;  ///< n, n, m, m
    std::vector<char> taut;                        ///< m
  };
  mutable std::vector<GroupScratch> scratch_;
  mutable Eigen::VectorXd length_, ldot_, ldot0_, passive_, total_;
  mutable std::string last_problem_;
  // linearize(): per-path DOF lists (dofs_[dof_offset_[i] .. dof_offset_[i+1]]), scratch.
  mutable std::vector<int> dof_offset_, dofs_;
  mutable SimTK::Matrix_<SimTK::SpatialVec> phi_;
  mutable std::vector<SimTK::MobilizedBodyIndex> lin_bodies_;
  mutable std::vector<SimTK::SpatialVec> lin_wrenches_;
  mutable std::vector<double> lin_row_;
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

int WireForceElement::quasiStaticLinkCount() const { return static_cast<int>(impl_->vls_.size()); }
const std::string& WireForceElement::quasiStaticLinkName(int k) const {
  return impl_->vls_.at(k).name;
}

void WireForceElement::quasiStaticLinkMotion(const SimTK::State& state, int k,
                                             SimTK::Transform& X_FM,
                                             SimTK::SpatialVec& V_FM) const {
  impl_->compute(state);
  X_FM = impl_->X_FM_.at(k);
  V_FM = impl_->V_FM_.at(k);
}

void WireForceElement::quasiStaticLinkMotions(const SimTK::State& state,
                                              std::vector<SimTK::Transform>& X_FM,
                                              std::vector<SimTK::SpatialVec>& V_FM) const {
  impl_->compute(state);
  X_FM = impl_->X_FM_;
  V_FM = impl_->V_FM_;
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
  impl_->compute(state);
  length_m = impl_->length_;
  speed_m_per_s = impl_->ldot_;
  passive_N = impl_->passive_;
  total_N = impl_->total_;
}

Eigen::VectorXd WireForceElement::generalizedForces(const SimTK::State& state) const {
  impl_->compute(state);
  const SimTK::SimbodyMatterSubsystem& matter = impl_->sys_.matter();
  SimTK::Vector_<SimTK::SpatialVec> F(matter.getNumBodies());
  F.setToZero();
  impl_->addBodyForces(F);
  SimTK::Vector f;
  matter.multiplyBySystemJacobianTranspose(state, F, f);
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

const std::string& WireForceElement::lastProblem() const { return impl_->last_problem_; }

}  // namespace somato
