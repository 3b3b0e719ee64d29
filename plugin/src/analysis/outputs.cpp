// The somatosensory outputs of one frame (outputs.h; docs/outputs.md).
#include <somato/core/io/json.h>
#include <somato/core/io/text.h>
#include <somato/core/model/musculotendon.h>
#include <somato/core/paths/path_law.h>
#include <somato/plugin/analysis/outputs.h>
#include <somato/plugin/system/convert.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace somato {

namespace {

constexpr double kOutputsPi = 3.14159265358979323846;
constexpr double kOutputsNaN = std::numeric_limits<double>::quiet_NaN();

/// Stretch (m) of a wire's spring law at tension T (N): the inverse of e k s with the toe
/// region e = min(1, s / delta); 0 for T <= 0.
double springStretch(const PathLaw& law, double tension_N) {
  if (!(tension_N > 0) || !(law.stiffness_N_per_m > 0)) return 0;
  const double k = law.stiffness_N_per_m, d = law.toe_stretch_m;
  if (d > 0 && tension_N < k * d) return std::sqrt(tension_N * d / k);
  return tension_N / k;
}

/// Cross-section sizes of the default long-bone sections: outer semi-axes (antero-posterior a,
/// medio-lateral b) and cortical thickness, m. docs/outputs.md, "Bone sections", cites them.
struct BoneSize {
  const char* prefix;
  double a_m, b_m, t_m;
  const char* source;
};
const BoneSize kBoneSizes[] = {
    {"femur", 0.0145, 0.0140, 0.0060, "order of Ruff & Hayes 1983 (femur mid-shaft)"},
    {"tibia", 0.0150, 0.0105, 0.0050, "order of Ruff & Hayes 1983 (tibia mid-shaft)"},
    {"fibula", 0.0070, 0.0060, 0.0030, "typical adult mid-shaft (estimate)"},
    {"humerus", 0.0110, 0.0095, 0.0045, "typical adult mid-shaft (estimate)"},
    {"radius", 0.0070, 0.0055, 0.0025, "typical adult mid-shaft (estimate)"},
    {"ulna", 0.0070, 0.0065, 0.0030, "typical adult mid-shaft (estimate)"},
};

}  // namespace

double thelenTendonStrain(double f, double eps0) {
  if (!(f > 0)) return 0;
  const double eps_toe = 0.609 * eps0, k_toe = 3, f_toe = 0.33, k_lin = 1.712 / eps0;
  if (f <= f_toe) return eps_toe / k_toe * std::log(1 + f * (std::exp(k_toe) - 1) / f_toe);
  return eps_toe + (f - f_toe) / k_lin;
}

SectionProperties hollowEllipse(double a, double b, double t) {
  if (!(t > 0) || !(t < std::min(a, b)))
    throw std::invalid_argument("hollow ellipse: need 0 < thickness < min(a, b)");
  SectionProperties p;
  p.a_m = a;
  p.b_m = b;
  p.thickness_m = t;
  const double ai = a - t, bi = b - t;
  p.area_m2 = kOutputsPi * (a * b - ai * bi);
  p.I1_m4 = kOutputsPi / 4 * (a * b * b * b - ai * bi * bi * bi);
  p.I2_m4 = kOutputsPi / 4 * (a * a * a * b - ai * ai * ai * bi);
  p.enclosed_m2 = kOutputsPi * (a - t / 2) * (b - t / 2);
  return p;
}

SectionStress sectionStress(const SectionProperties& p, const Vec3& F, const Vec3& M) {
  SectionStress s;
  s.axial_Pa = F.z() / p.area_m2;
  s.bending_Pa = std::hypot(M.x() * p.b_m / p.I1_m4, M.y() * p.a_m / p.I2_m4);
  s.shear_Pa = 2 * std::hypot(F.x(), F.y()) / p.area_m2;
  s.torsion_Pa = std::abs(M.z()) / (2 * p.enclosed_m2 * p.thickness_m);
  const double sigma = std::abs(s.axial_Pa) + s.bending_Pa, tau = s.shear_Pa + s.torsion_Pa;
  s.von_mises_Pa = std::sqrt(sigma * sigma + 3 * tau * tau);
  return s;
}

std::vector<BoneSectionSpec> defaultBoneSections(const Model& model, const Topology& topo) {
  const WirePaths paths(model, topo);
  std::vector<BoneSectionSpec> out;
  for (int L = 0; L < static_cast<int>(topo.links.size()); ++L) {
    const Link& link = topo.links[L];
    if (link.is_virtual) continue;
    const std::string name = text::lower(link.name);
    const BoneSize* size = nullptr;
    for (const BoneSize& s : kBoneSizes)
      if (name.rfind(s.prefix, 0) == 0) size = &s;
    if (!size) continue;
    const Vec3 proximal = link.X_LM.position_m;
    Vec3 distal = proximal;
    auto consider = [&](const Vec3& p) {
      if ((p - proximal).norm() > (distal - proximal).norm()) distal = p;
    };
    for (const Link& c : topo.links)
      if (c.parent == L) consider(c.X_PF.position_m);
    for (int i = 0; i < paths.size(); ++i)
      for (const WirePaths::Point& p : paths.points(i))
        if (p.link == L) consider(p.p_L_m);
    if ((distal - proximal).norm() < 1e-3) continue;  // nothing to span a shaft
    BoneSectionSpec s;
    s.name = link.name + "_mid";
    s.body = link.name;
    s.center_B_m = 0.5 * (proximal + distal);
    s.normal_B = (distal - proximal).normalized();
    Vec3 e1 = Vec3::UnitX() - s.normal_B.x() * s.normal_B;
    if (e1.norm() < 1e-6) e1 = Vec3::UnitZ() - s.normal_B.z() * s.normal_B;
    s.axis1_B = e1.normalized();
    s.outer_a_m = size->a_m;
    s.outer_b_m = size->b_m;
    s.cortical_m = size->t_m;
    s.source = size->source;
    out.push_back(s);
  }
  return out;
}

const char* SomatosensoryOutputs::fileStem(OutputGroup g) {
  switch (g) {
    case OutputGroup::MuscleLengths:
      return "muscle_lengths";
    case OutputGroup::MuscleSpeeds:
      return "muscle_speeds";
    case OutputGroup::FiberLengths:
      return "fiber_lengths";
    case OutputGroup::FiberLengthsNormalized:
      return "fiber_lengths_normalized";
    case OutputGroup::FiberSpeeds:
      return "fiber_speeds";
    case OutputGroup::MuscleForceFraction:
      return "muscle_force_fraction";
    case OutputGroup::Strain:
      return "strain";
    case OutputGroup::FailureFraction:
      return "failure_fraction";
    case OutputGroup::Cartilage:
      return "cartilage";
    case OutputGroup::JointReactions:
      return "joint_reactions";
    case OutputGroup::JointContact:
      return "joint_contact";
    case OutputGroup::BoneStress:
      return "bone_stress";
    case OutputGroup::Count:
      break;
  }
  return "";
}

const char* SomatosensoryOutputs::title(OutputGroup g) {
  switch (g) {
    case OutputGroup::MuscleLengths:
      return "musculotendon unit lengths l_MT (m)";
    case OutputGroup::MuscleSpeeds:
      return "musculotendon unit lengthening speeds (m/s)";
    case OutputGroup::FiberLengths:
      return "fibre lengths with elastic tendons (m)";
    case OutputGroup::FiberLengthsNormalized:
      return "fibre lengths / optimal fibre length";
    case OutputGroup::FiberSpeeds:
      return "fibre lengthening speeds with elastic tendons (m/s)";
    case OutputGroup::MuscleForceFraction:
      return "muscle tension / max isometric force";
    case OutputGroup::Strain:
      return "tendon and ligament strain l / l_slack - 1";
    case OutputGroup::FailureFraction:
      return "tendon and ligament tension / failure load";
    case OutputGroup::Cartilage:
      return "cartilage compressive force (N) and mean pressure force / contact area (Pa)";
    case OutputGroup::JointReactions:
      return "joint reactions, parent on child at the child joint frame origin (N, N m), "
             "in the child's and the parent's body frames";
    case OutputGroup::JointContact:
      return "force across each joint on the child, reaction plus the cartilages between parent "
             "and child, in the child's body frame, and its magnitude (N)";
    case OutputGroup::BoneStress:
      return "bone sections: internal load, distal on proximal part, section frame (N, N m); "
             "stresses (Pa)";
    case OutputGroup::Count:
      break;
  }
  return "";
}

SomatosensoryOutputs::SomatosensoryOutputs(const Analysis& analysis,
                                           std::vector<BoneSectionSpec> sections)
    : analysis_(analysis), labels_(kOutputGroupCount) {
  const SomatoSystem& system = analysis.system();
  const Model& model = system.model();
  const Topology& topo = system.topology();
  const int nw = static_cast<int>(model.wires.size());
  StateWireKinematics kin(system);
  {
    const SimTK::State s0 = system.makeDefaultState();
    system.system().realize(s0, SimTK::Stage::Position);
    kin.computeLengths(s0);
  }
  const Eigen::VectorXd& l0 = kin.data().length_m;
  laws_ = resolveForceParameters(model, l0);
  auto label = [&](OutputGroup g) -> std::vector<std::string>& {
    return labels_[static_cast<int>(g)];
  };
  // Musculotendon units and their fibres (the analysis's rule for estimated lengths).
  for (const MusculotendonUnit& u : musculotendonUnits(model)) {
    const Wire& w = model.wires[u.muscle];
    Unit unit;
    unit.muscle = u.muscle;
    unit.wires = u.wires;
    unit.tendons.assign(u.wires.begin() + 1, u.wires.end());
    unit.max_force_N = analysis.problem().max_force_N[u.muscle];
    double unit0 = 0;
    for (int p : u.wires) unit0 += l0[p];
    MuscleCurveParams p = analysis.options().distribution.physiological.curves;
    bool estimated = false;
    if (w.optimal_fiber_length_m) {
      p.optimal_fiber_length_m = *w.optimal_fiber_length_m;
      p.tendon_slack_length_m =
          w.tendon_slack_length_m.value_or(std::max(0.0, unit0 - *w.optimal_fiber_length_m));
    } else {
      estimated = true;
      p.optimal_fiber_length_m = l0[u.muscle];
      p.tendon_slack_length_m = w.tendon_slack_length_m.value_or(unit0 - l0[u.muscle]);
    }
    p.pennation_angle_rad = w.pennation_angle_rad.value_or(0);
    p.max_contraction_velocity_per_s = w.max_contraction_velocity_per_s.value_or(10);
    unit.thelen = w.tendon_slack_length_m.has_value() && w.max_isometric_force_N.has_value();
    units_.push_back(unit);
    unit_params_.push_back(p);
    unit_estimated_.push_back(estimated);
    for (OutputGroup g : {OutputGroup::MuscleLengths, OutputGroup::MuscleSpeeds,
                          OutputGroup::FiberLengths, OutputGroup::FiberLengthsNormalized,
                          OutputGroup::FiberSpeeds, OutputGroup::MuscleForceFraction})
      label(g).push_back(w.name);
  }
  for (int i = 0; i < nw; ++i)
    if (model.wires[i].kind != WireKind::Muscle) {
      passive_wires_.push_back(i);
      label(OutputGroup::Strain).push_back(model.wires[i].name);
      label(OutputGroup::FailureFraction).push_back(model.wires[i].name);
    }
  for (std::size_t c = 0; c < model.cartilages.size(); ++c) {
    label(OutputGroup::Cartilage).push_back(model.cartilages[c].name + "_force_N");
    if (model.cartilages[c].contact_area_m2 > 0)  // the model reader requires it
      cartilage_area_.push_back(static_cast<int>(c));
  }
  for (int c : cartilage_area_)
    label(OutputGroup::Cartilage).push_back(model.cartilages[c].name + "_pressure_Pa");
  // Joints.
  for (std::size_t j = 0; j < model.joints.size(); ++j) {
    const int L = topo.findLink(model.joints[j].child);
    if (L < 0) continue;
    joints_.push_back(static_cast<int>(j));
    joint_link_.push_back(L);
    for (const char* frame : {"_child", "_parent"})
      for (const char* q : {"_fx", "_fy", "_fz", "_mx", "_my", "_mz"})
        label(OutputGroup::JointReactions).push_back(model.joints[j].name + q + frame);
  }
  // Path points' links; the cartilages across each joint.
  const WirePaths& paths = kin.paths();
  for (std::size_t k = 0; k < joints_.size(); ++k) {
    const int C = joint_link_[k], P = topo.links[C].parent;
    const std::string& joint = model.joints[joints_[k]].name;
    std::vector<int> points;
    for (int c = 0; c < static_cast<int>(model.cartilages.size()); ++c) {
      const int first = paths.pointOffset(nw + c);
      const int la = paths.points(nw + c)[0].link, lb = paths.points(nw + c)[1].link;
      if (la == C && lb == P) points.push_back(first);
      if (lb == C && la == P) points.push_back(first + 1);
    }
    joint_cartilage_points_.push_back(points);
    for (const char* q : {"_contact_fx_child", "_contact_fy_child", "_contact_fz_child"})
      label(OutputGroup::JointContact).push_back(joint + q);
    label(OutputGroup::JointContact).push_back(joint + "_contact_N");
  }
  for (int i = 0; i <= paths.size(); ++i) path_offset_.push_back(paths.pointOffset(i));
  for (int i = 0; i < paths.size(); ++i)
    for (const WirePaths::Point& p : paths.points(i)) point_link_.push_back(p.link);
  if (const GroundContact* gc = analysis.groundContact())
    for (const std::string& name : gc->pointNames()) {
      const ContactPoint& cp = model.contact_points[model.findContactPoint(name)];
      contact_link_.push_back(topo.findLink(cp.body));
      contact_p_L_m_.push_back(cp.position_m);
    }
  // Bone sections.
  sections_ = sections.empty() ? defaultBoneSections(model, topo) : std::move(sections);
  for (const BoneSectionSpec& s : sections_) {
    const int L = topo.findLink(s.body);
    if (L < 0 || topo.links[L].is_virtual)
      throw std::invalid_argument("bone section '" + s.name + "': '" + s.body +
                                  "' is not a body of the model");
    if (std::abs(s.normal_B.norm() - 1) > 1e-9 || std::abs(s.axis1_B.norm() - 1) > 1e-9 ||
        std::abs(s.normal_B.dot(s.axis1_B)) > 1e-9)
      throw std::invalid_argument("bone section '" + s.name +
                                  "': normal and axis 1 must be orthonormal");
    try {
      props_.push_back(hollowEllipse(s.outer_a_m, s.outer_b_m, s.cortical_m));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("bone section '" + s.name + "': " + e.what());
    }
    SectionData d;
    d.link = L;
    auto distal = [&](const Vec3& p_B) { return (p_B - s.center_B_m).dot(s.normal_B) > 0; };
    int flat = 0;
    for (int i = 0; i < paths.size(); ++i)
      for (const WirePaths::Point& p : paths.points(i)) {
        if (p.link == L && distal(p.p_L_m)) d.points.push_back(flat);
        ++flat;
      }
    for (int c = 0; c < static_cast<int>(topo.links.size()); ++c) {
      if (topo.links[c].parent != L) continue;
      if (topo.links[c].is_virtual)
        d.links.push_back(c);  // its side is where it is, frame by frame
      else if (distal(topo.links[c].X_PF.position_m))
        d.children.push_back(c);
    }
    d.com_distal = distal(model.bodies[topo.links[L].element].com_B_m);
    section_data_.push_back(d);
    for (const char* q : {"_axial_N", "_shear1_N", "_shear2_N", "_bending1_Nm", "_bending2_Nm",
                          "_torsion_Nm", "_axial_stress_Pa", "_bending_stress_Pa",
                          "_shear_stress_Pa", "_torsion_stress_Pa", "_von_mises_Pa"})
      label(OutputGroup::BoneStress).push_back(s.name + q);
  }
}

OutputsFrame::OutputsFrame(const SomatosensoryOutputs& outputs) : values(kOutputGroupCount) {
  for (int g = 0; g < kOutputGroupCount; ++g)
    values[g] = Eigen::VectorXd::Constant(
        static_cast<Eigen::Index>(outputs.labels(static_cast<OutputGroup>(g)).size()), kOutputsNaN);
}

OutputsWorkspace::OutputsWorkspace(const SomatosensoryOutputs& outputs) {
  const SomatoSystem& system = outputs.analysis().system();
  udot_ = Eigen::VectorXd::Zero(system.ndof());
  const std::size_t nlinks = system.topology().links.size();
  omega_.assign(nlinks, Vec3::Zero());
  alpha_.assign(nlinks, Vec3::Zero());
  a_origin_.assign(nlinks, Vec3::Zero());
  alpha_total_.assign(nlinks, Vec3::Zero());
  a_total_.assign(nlinks, Vec3::Zero());
  force_.assign(nlinks, Vec3::Zero());
  moment_.assign(nlinks, Vec3::Zero());
  inertial_force_.assign(nlinks, Vec3::Zero());
  inertial_moment_.assign(nlinks, Vec3::Zero());
  point_force_.assign(outputs.point_link_.size(), Vec3::Zero());
  loads_.reserve(64 + outputs.contact_link_.size());
  tendon_prev_m_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(outputs.units_.size()));
}

void OutputsWorkspace::reset() { has_prev_ = false; }

void SomatosensoryOutputs::bodyLoads(const SimTK::State& state, const WireKinematicsData& kin,
                                     const Eigen::Ref<const Eigen::VectorXd>& T,
                                     const std::vector<ExternalLoad>& loads,
                                     OutputsWorkspace& ws) const {
  const SomatoSystem& system = analysis_.system();
  const Model& model = system.model();
  const Topology& topo = system.topology();
  const int nlinks = static_cast<int>(topo.links.size());
  // Link accelerations A = J udot + Jdot u, parents first: the J udot part carried from the
  // parent's origin rigidly and each mobility's hinge column H (Simbody's, in G) times its
  // udot added; Jdot u is Simbody's total Coriolis acceleration of the state. Any mobilizer.
  const SimTK::SimbodyMatterSubsystem& matter = system.matter();
  for (int L = 0; L < nlinks; ++L) {
    const Link& link = topo.links[L];
    const SimTK::MobilizedBody& mb = system.mobilizedBody(L);
    const Vec3 p_L = toEigen(mb.getBodyTransform(state).p());
    Vec3 al = Vec3::Zero(), a = Vec3::Zero();  // J udot
    if (link.parent >= 0) {
      const Vec3 p_P = toEigen(system.mobilizedBody(link.parent).getBodyTransform(state).p());
      al = ws.alpha_[link.parent];
      a = ws.a_origin_[link.parent] + al.cross(p_L - p_P);
    }
    for (int k = 0; k < link.dof_count; ++k) {
      const SimTK::SpatialVec H = mb.getHCol(state, SimTK::MobilizerUIndex(k));
      const double ud = ws.udot_[link.dof_offset + k];
      al += toEigen(H[0]) * ud;
      a += toEigen(H[1]) * ud;
    }
    ws.alpha_[L] = al;
    ws.a_origin_[L] = a;
  }
  for (int L = 0; L < nlinks; ++L) {  // the totals: + Jdot u
    const SimTK::MobilizedBody& mb = system.mobilizedBody(L);
    const SimTK::SpatialVec& C =
        matter.getTotalCoriolisAcceleration(state, mb.getMobilizedBodyIndex());
    ws.omega_[L] = toEigen(mb.getBodyAngularVelocity(state));
    ws.alpha_total_[L] = ws.alpha_[L] + toEigen(C[0]);
    ws.a_total_[L] = ws.a_origin_[L] + toEigen(C[1]);
  }
  const Vec3 g = model.gravity_m_per_s2;
  for (int L = 0; L < nlinks; ++L) {
    ws.inertial_force_[L].setZero();
    ws.inertial_moment_[L].setZero();
    if (topo.links[L].is_virtual) continue;  // massless
    const Body& b = model.bodies[topo.links[L].element];
    const SimTK::Transform& X = system.mobilizedBody(L).getBodyTransform(state);
    const Mat3 R = toEigen(X.R());
    const Vec3 w = ws.omega_[L], alpha = ws.alpha_total_[L], a_o = ws.a_total_[L];
    const Vec3 r = R * b.com_B_m, p_c = toEigen(X.p()) + r;
    const Vec3 a_c = a_o + alpha.cross(r) + w.cross(w.cross(r));
    const Mat3 I = R * b.inertia_com_B_kgm2 * R.transpose();
    const Vec3 f = b.mass_kg * (a_c - g);  // inertial minus gravity
    ws.inertial_force_[L] = f;
    ws.inertial_moment_[L] = p_c.cross(f) + I * alpha + w.cross(I * w);
  }
  for (int L = 0; L < nlinks; ++L) {
    ws.force_[L] = ws.inertial_force_[L];
    ws.moment_[L] = ws.inertial_moment_[L];
  }
  const int npaths = analysis_.pathCount();
  for (int i = 0; i < npaths; ++i) {
    const int first = path_offset_[i], n = path_offset_[i + 1] - first;
    const Vec3* u = &kin.segment_u_G[first];
    for (int k = 0; k < n; ++k) {
      const int flat = first + k;
      const Vec3 F = -T[i] * lengthGradientAt(u, n, k);  // the path pulls its point
      ws.point_force_[flat] = F;
      const int L = point_link_[flat];
      if (L < 0) continue;
      ws.force_[L] -= F;
      ws.moment_[L] -= kin.point_G_m[flat].cross(F);
    }
  }
  for (const ExternalLoad& e : loads) {
    if (e.link < 0) continue;
    ws.force_[e.link] -= e.force_G_N;
    ws.moment_[e.link] -= e.point_G_m.cross(e.force_G_N) + e.moment_G_Nm;
  }
  for (int L = nlinks - 1; L >= 0; --L) {  // subtree sums (parents before children)
    const int P = topo.links[L].parent;
    if (P < 0) continue;
    ws.force_[P] += ws.force_[L];
    ws.moment_[P] += ws.moment_[L];
  }
}

void SomatosensoryOutputs::compute(const SimTK::State& state, const WireKinematicsData& kin,
                                   const Eigen::Ref<const Eigen::VectorXd>& T,
                                   const Eigen::Ref<const Eigen::VectorXd>& udot,
                                   const std::vector<ExternalLoad>& loads, OutputsWorkspace& ws,
                                   OutputsFrame& out) const {
  const SomatoSystem& system = analysis_.system();
  const Model& model = system.model();
  const Topology& topo = system.topology();
  const int nw = static_cast<int>(model.wires.size());
  if (T.size() < analysis_.pathCount() || udot.size() != topo.ndof ||
      kin.length_m.size() != analysis_.pathCount() ||
      static_cast<int>(out.values.size()) != kOutputGroupCount)
    throw std::invalid_argument("SomatosensoryOutputs::compute: wrong sizes");
  for (int j = 0; j < topo.ndof; ++j)
    ws.udot_[j] = topo.links[topo.dof_link[j]].is_virtual ? 0.0 : udot[j];
  // Muscles and musculotendon units.
  const double time = state.getTime();
  const double dt = ws.has_prev_ ? time - ws.time_prev_s_ : 0.0;
  for (std::size_t k = 0; k < units_.size(); ++k) {
    const Unit& u = units_[k];
    const MuscleCurveParams& p0 = unit_params_[k];
    double l_mt = 0, v_mt = 0;
    for (int w : u.wires) {
      l_mt += kin.length_m[w];
      v_mt += kin.lengthening_speed_m_per_s[w];
    }
    const double t_muscle = T[u.muscle];
    double l_t = 0;
    if (u.thelen) {
      l_t = p0.tendon_slack_length_m * (1 + thelenTendonStrain(t_muscle / u.max_force_N));
    } else if (!u.tendons.empty()) {
      for (int t : u.tendons) l_t += laws_[t].slack_length_m + springStretch(laws_[t], T[t]);
    } else {
      l_t = p0.tendon_slack_length_m;
    }
    const double v_t = dt > 0 ? (l_t - ws.tendon_prev_m_[k]) / dt : 0.0;
    ws.tendon_prev_m_[k] = l_t;
    MuscleCurveParams p = p0;
    p.tendon_slack_length_m = l_t;
    const FiberState fs = muscleFiberState(p, l_mt, v_mt - v_t);
    out.row(OutputGroup::MuscleLengths)[k] = l_mt;
    out.row(OutputGroup::MuscleSpeeds)[k] = v_mt;
    out.row(OutputGroup::FiberLengths)[k] = fs.fiber_length_m;
    out.row(OutputGroup::FiberLengthsNormalized)[k] = fs.fiber_length_m / p.optimal_fiber_length_m;
    out.row(OutputGroup::FiberSpeeds)[k] = fs.fiber_speed_m_per_s;
    out.row(OutputGroup::MuscleForceFraction)[k] = t_muscle / u.max_force_N;
  }
  ws.time_prev_s_ = time;
  ws.has_prev_ = true;
  // Tendons and ligaments.
  const Eigen::VectorXd& fail = analysis_.failureLoads();
  for (std::size_t k = 0; k < passive_wires_.size(); ++k) {
    const int i = passive_wires_[k];
    out.row(OutputGroup::Strain)[k] = kin.length_m[i] / laws_[i].slack_length_m - 1;
    out.row(OutputGroup::FailureFraction)[k] = T[i] / fail[i];
  }
  // Cartilages: compression positive.
  const int nc = static_cast<int>(model.cartilages.size());
  for (int c = 0; c < nc; ++c) out.row(OutputGroup::Cartilage)[c] = -T[nw + c];
  for (std::size_t k = 0; k < cartilage_area_.size(); ++k) {
    const int c = cartilage_area_[k];
    out.row(OutputGroup::Cartilage)[nc + k] = -T[nw + c] / model.cartilages[c].contact_area_m2;
  }
  // Joint reactions: the child's subtree sums at the child joint frame origin.
  bodyLoads(state, kin, T, loads, ws);
  Eigen::VectorXd& jr = out.row(OutputGroup::JointReactions);
  for (std::size_t k = 0; k < joints_.size(); ++k) {
    const int C = joint_link_[k], P = topo.links[C].parent;
    const SimTK::Transform& X_GC = system.mobilizedBody(C).getBodyTransform(state);
    const Mat3 R_GC = toEigen(X_GC.R());
    const Vec3 origin = toEigen(X_GC.p()) + R_GC * topo.links[C].X_LM.position_m;
    const Vec3 F = ws.force_[C], M = ws.moment_[C] - origin.cross(F);
    const Mat3 R_GP =
        P < 0 ? Mat3::Identity() : toEigen(system.mobilizedBody(P).getBodyTransform(state).R());
    jr.segment<3>(12 * k) = R_GC.transpose() * F;
    jr.segment<3>(12 * k + 3) = R_GC.transpose() * M;
    jr.segment<3>(12 * k + 6) = R_GP.transpose() * F;
    jr.segment<3>(12 * k + 9) = R_GP.transpose() * M;
    Vec3 across = F;
    for (int q : joint_cartilage_points_[k]) across += ws.point_force_[q];
    out.row(OutputGroup::JointContact).segment<3>(4 * k) = R_GC.transpose() * across;
    out.row(OutputGroup::JointContact)[4 * k + 3] = across.norm();
  }
  // Bone sections.
  Eigen::VectorXd& bs = out.row(OutputGroup::BoneStress);
  for (std::size_t s = 0; s < sections_.size(); ++s) {
    const BoneSectionSpec& spec = sections_[s];
    const SectionData& d = section_data_[s];
    const SimTK::Transform& X = system.mobilizedBody(d.link).getBodyTransform(state);
    const Mat3 R = toEigen(X.R());
    const Vec3 c = toEigen(X.p()) + R * spec.center_B_m;
    const Vec3 n = R * spec.normal_B, e1 = R * spec.axis1_B, e2 = n.cross(e1);
    // W: inertial minus applied over the distal part (the proximal part's load on it).
    Vec3 Wf = Vec3::Zero(), Wm = Vec3::Zero();
    if (d.com_distal) {
      Wf += ws.inertial_force_[d.link];
      Wm += ws.inertial_moment_[d.link];
    }
    for (int ch : d.children) {
      Wf += ws.force_[ch];
      Wm += ws.moment_[ch];
    }
    for (int vl : d.links)  // a virtual link on the body: on the side of its origin
      if ((toEigen(system.mobilizedBody(vl).getBodyTransform(state).p()) - c).dot(n) > 0) {
        Wf += ws.force_[vl];
        Wm += ws.moment_[vl];
      }
    for (int q : d.points) {
      Wf -= ws.point_force_[q];
      Wm -= kin.point_G_m[q].cross(ws.point_force_[q]);
    }
    for (const ExternalLoad& e : loads)
      if (e.link == d.link && (e.point_G_m - c).dot(n) > 0) {
        Wf -= e.force_G_N;
        Wm -= e.point_G_m.cross(e.force_G_N) + e.moment_G_Nm;
      }
    // R: the distal part's load on the proximal part, at c, in (e1, e2, n).
    const Vec3 Rf = -Wf, Rm = -Wm - c.cross(Rf);
    const Vec3 F_S(Rf.dot(e1), Rf.dot(e2), Rf.dot(n)), M_S(Rm.dot(e1), Rm.dot(e2), Rm.dot(n));
    const SectionStress st = sectionStress(props_[s], F_S, M_S);
    bs.segment<6>(11 * s) << F_S.z(), F_S.x(), F_S.y(), M_S.x(), M_S.y(), M_S.z();
    bs.segment<5>(11 * s + 6) << st.axial_Pa, st.bending_Pa, st.shear_Pa, st.torsion_Pa,
        st.von_mises_Pa;
  }
}

void SomatosensoryOutputs::compute(const AnalysisWorkspace& analysis_ws, const FrameResult& frame,
                                   int method, const Eigen::Ref<const Eigen::VectorXd>& udot,
                                   OutputsWorkspace& ws, OutputsFrame& out) const {
  if (method < 0 || method >= static_cast<int>(frame.distribution.size()) ||
      method >= static_cast<int>(frame.distribution_status.size()))
    throw std::invalid_argument("SomatosensoryOutputs::compute: no distribution method " +
                                std::to_string(method) + " in the frame");
  const DistributionResult& d = frame.distribution[method];
  const bool usable = frame.distribution_status[method].code != StatusCode::InverseDynamicsFailed &&
                      d.tension_N.size() >= analysis_.pathCount() &&
                      d.tension_N.head(analysis_.pathCount()).allFinite() && udot.allFinite();
  if (!usable) {
    for (Eigen::VectorXd& v : out.values) v.setConstant(kOutputsNaN);
    ws.reset();
    return;
  }
  ws.loads_.clear();
  for (const ExternalLoad& e : frame.applied_loads) ws.loads_.push_back(e);
  if (!contact_link_.empty() && method < static_cast<int>(frame.ground.size())) {
    const GroundReaction& g = frame.ground[method];
    const SimTK::State& state = analysis_ws.state();
    for (std::size_t p = 0; p < contact_link_.size() && p < g.point_force_G_N.size(); ++p) {
      const SimTK::Transform& X =
          analysis_.system().mobilizedBody(contact_link_[p]).getBodyTransform(state);
      ExternalLoad e;
      e.link = contact_link_[p];
      e.force_G_N = g.point_force_G_N[p];
      e.point_G_m = toEigen(X.p()) + toEigen(X.R()) * contact_p_L_m_[p];
      ws.loads_.push_back(e);
    }
  }
  compute(analysis_ws.state(), analysis_ws.wireKinematics().data(), d.tension_N, udot, ws.loads_,
          ws, out);
}

namespace {

/// The peak |value| of one column over the frames `ok` (NaN-free cells only).
struct ColumnPeak {
  int column = -1, frame = -1;
  double value = kOutputsNaN;  ///< signed, at the peak
  double abs() const { return std::isfinite(value) ? std::abs(value) : -1.0; }
};

ColumnPeak columnPeak(const Eigen::MatrixXd& m, int c, const std::vector<int>& ok) {
  ColumnPeak p;
  p.column = c;
  for (int f : ok)
    if (std::isfinite(m(f, c)) && std::abs(m(f, c)) > p.abs()) {
      p.value = m(f, c);
      p.frame = f;
    }
  return p;
}

void writePeak(JsonWriter& w, const ColumnPeak& p, const std::vector<std::string>& labels,
               const Eigen::VectorXd& time, double scale, const char* scaled_name) {
  w.beginObject().key("column").value(p.column >= 0 ? labels[p.column] : std::string());
  w.key("value").value(p.value);
  if (scaled_name) w.key(scaled_name).value(p.value / scale);
  if (p.frame >= 0)
    w.key("frame").value(p.frame).key("time_s").value(time[p.frame]);
  else
    w.key("frame").null().key("time_s").null();
  w.endObject();
}

/// One quantity: the columns `cols` of `m`.
void writeQuantity(JsonWriter& w, const char* name, const char* unit, const Eigen::MatrixXd& m,
                   const std::vector<std::string>& labels, const std::vector<int>& cols,
                   const std::vector<int>& ok, const Eigen::VectorXd& time, double scale = 1,
                   const char* scaled_name = nullptr) {
  std::vector<ColumnPeak> peaks;
  double sum = 0;
  long count = 0;
  for (int c : cols) {
    peaks.push_back(columnPeak(m, c, ok));
    for (int f : ok)
      if (std::isfinite(m(f, c))) {
        sum += std::abs(m(f, c));
        ++count;
      }
  }
  std::sort(peaks.begin(), peaks.end(),
            [](const ColumnPeak& a, const ColumnPeak& b) { return a.abs() > b.abs(); });
  w.key(name).beginObject().key("unit").value(unit);
  w.key("columns").value(static_cast<int>(cols.size()));
  w.key("mean_abs").value(count ? sum / count : kOutputsNaN);
  w.key("peak");
  writePeak(w, peaks.empty() ? ColumnPeak{} : peaks.front(), labels, time, scale, scaled_name);
  w.key("largest").beginArray();
  for (std::size_t k = 0; k < std::min<std::size_t>(5, peaks.size()); ++k)
    writePeak(w, peaks[k], labels, time, scale, scaled_name);
  w.endArray().endObject();
}

std::vector<int> columnsEndingWith(const std::vector<std::string>& labels, const std::string& end) {
  std::vector<int> cols;
  for (int c = 0; c < static_cast<int>(labels.size()); ++c)
    if (end.empty() || (labels[c].size() >= end.size() &&
                        labels[c].compare(labels[c].size() - end.size(), end.size(), end) == 0))
      cols.push_back(c);
  return cols;
}

/// Generalized forces r of some DOFs: per DOF its RMS and peak over the frames, largest RMS
/// first (at most `top`).
void writeDofs(JsonWriter& w, const Eigen::MatrixXd& r, const std::vector<int>& dofs,
               const std::vector<std::string>& names, const std::vector<int>& ok,
               const Eigen::VectorXd& time, std::size_t top) {
  std::vector<std::pair<double, int>> rms;
  for (int j : dofs) {
    double sq = 0;
    int n = 0;
    for (int f : ok)
      if (std::isfinite(r(f, j))) {
        sq += r(f, j) * r(f, j);
        ++n;
      }
    rms.emplace_back(n ? std::sqrt(sq / n) : kOutputsNaN, j);
  }
  std::stable_sort(rms.begin(), rms.end(), [](const auto& a, const auto& b) {
    return (std::isfinite(a.first) ? a.first : -1) > (std::isfinite(b.first) ? b.first : -1);
  });
  w.beginArray();
  for (std::size_t k = 0; k < std::min(top, rms.size()); ++k) {
    const int j = rms[k].second;
    const ColumnPeak p = columnPeak(r, j, ok);
    w.beginObject().key("dof").value(names[j]).key("rms").value(rms[k].first);
    w.key("peak").value(p.value);
    if (p.frame >= 0)
      w.key("frame").value(p.frame).key("time_s").value(time[p.frame]);
    else
      w.key("frame").null().key("time_s").null();
    w.endObject();
  }
  w.endArray();
}

}  // namespace

void writeOutputsSummary(JsonWriter& w, const SomatosensoryOutputs& outputs,
                         const AnalysisResult& result, int method,
                         const std::vector<Eigen::MatrixXd>& groups) {
  const Analysis& analysis = outputs.analysis();
  const Model& model = analysis.system().model();
  const Topology& topo = analysis.system().topology();
  const DistributionRun& run = result.distributions.at(method);
  const Eigen::VectorXd& time = result.motion.time_s;
  const int n = static_cast<int>(time.size());
  if (static_cast<int>(groups.size()) != kOutputGroupCount)
    throw std::invalid_argument("writeOutputsSummary: one matrix per output group expected");
  std::vector<int> ok;
  for (int f = 0; f < n; ++f)
    if (run.status[f].ok()) ok.push_back(f);
  double mass = 0;
  for (const Body& b : model.bodies) mass += b.mass_kg;
  const double weight = mass * model.gravity_m_per_s2.norm();
  w.beginObject().key("method").value(run.method.tag);
  w.key("formulation").value(toString(run.method.formulation));
  w.key("solver").value(toString(run.method.solver));
  w.key("frames").value(n).key("frames_solved").value(static_cast<int>(ok.size()));
  w.key("body_weight_N").value(weight);
  w.key("quantities").beginObject();
  {
    std::vector<int> muscles;
    for (int i = 0; i < static_cast<int>(model.wires.size()); ++i)
      if (model.wires[i].kind == WireKind::Muscle) muscles.push_back(i);
    const std::vector<std::string>& names = analysis.problem().names;
    writeQuantity(w, "muscle_tension", "N", run.tension_N, names, muscles, ok, time);
  }
  auto group = [&](OutputGroup g) -> const Eigen::MatrixXd& { return groups[static_cast<int>(g)]; };
  auto quantity = [&](const char* name, const char* unit, OutputGroup g, const std::string& end,
                      double scale = 1, const char* scaled = nullptr) {
    const std::vector<std::string>& labels = outputs.labels(g);
    writeQuantity(w, name, unit, group(g), labels, columnsEndingWith(labels, end), ok, time, scale,
                  scaled);
  };
  quantity("muscle_force_fraction", "1", OutputGroup::MuscleForceFraction, "");
  quantity("musculotendon_length", "m", OutputGroup::MuscleLengths, "");
  quantity("musculotendon_speed", "m/s", OutputGroup::MuscleSpeeds, "");
  quantity("fiber_length", "m", OutputGroup::FiberLengths, "");
  quantity("fiber_length_normalized", "1", OutputGroup::FiberLengthsNormalized, "");
  quantity("fiber_speed", "m/s", OutputGroup::FiberSpeeds, "");
  quantity("strain", "1", OutputGroup::Strain, "");
  quantity("failure_fraction", "1", OutputGroup::FailureFraction, "");
  quantity("cartilage_force", "N", OutputGroup::Cartilage, "_force_N");
  quantity("cartilage_pressure", "Pa", OutputGroup::Cartilage, "_pressure_Pa");
  quantity("joint_contact_force", "N", OutputGroup::JointContact, "_contact_N", weight,
           "body_weights");
  quantity("bone_axial_force", "N", OutputGroup::BoneStress, "_axial_N");
  quantity("bone_von_mises_stress", "Pa", OutputGroup::BoneStress, "_von_mises_Pa");
  w.endObject();
  w.key("reserves");
  writeDofs(w, run.residual, analysis.reserveDofs(), topo.dof_names, ok, time, 5);
  w.key("residuals");
  writeDofs(w, run.residual, analysis.residualDofs(), topo.dof_names, ok, time,
            analysis.residualDofs().size());
  w.endObject();
}

}  // namespace somato
