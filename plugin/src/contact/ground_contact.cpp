// Ground reactions predicted from contact points (see ground_contact.h).
#include <somato/plugin/contact/ground_contact.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace somato {
namespace {

constexpr double kContactPi = 3.14159265358979323846;

/// C1 ramp: 1 for x <= full, 0 for x >= zero, 1 - (3t^2 - 2t^3) in between (t = (x-full)/(zero-full)).
double contactRamp(double x, double full, double zero) {
  if (x <= full) return 1;
  if (x >= zero) return 0;
  const double t = (x - full) / (zero - full);
  return 1 - t * t * (3 - 2 * t);
}

void contactRequireRamp(double full, double zero, const char* what) {
  if (!(std::isfinite(full) && std::isfinite(zero) && full >= 0 && full < zero))
    throw std::invalid_argument(std::string("GroundContactOptions: ") + what +
                                " needs 0 <= full < zero (finite), got full = " +
                                std::to_string(full) + ", zero = " + std::to_string(zero));
}


}  // namespace

GroundContact::GroundContact(const SomatoSystem& system, GroundContactOptions options)
    : system_(system), options_(std::move(options)), ndof_(system.ndof()) {
  const Model& model = system.model();
  const Topology& topology = system.topology();
  GroundContactOptions& o = options_;
  const double normal_norm = o.floor_normal_G.norm();
  if (!(normal_norm > 0) || !o.floor_normal_G.allFinite())
    throw std::invalid_argument("GroundContactOptions: floor_normal_G must be finite and non-zero");
  o.floor_normal_G /= normal_norm;
  if (!o.floor_velocity_G_m_per_s.allFinite() ||
      std::abs(o.floor_normal_G.dot(o.floor_velocity_G_m_per_s)) >
          1e-9 * (1 + o.floor_velocity_G_m_per_s.norm()))
    throw std::invalid_argument(
        "GroundContactOptions: floor_velocity_G_m_per_s must be finite and tangential to the "
        "floor (a belt moves in the floor's plane)");
  if (!std::isfinite(o.floor_height_m))
    throw std::invalid_argument("GroundContactOptions: floor_height_m is not finite");
  if (!(o.friction_coefficient >= 0) || !std::isfinite(o.friction_coefficient))
    throw std::invalid_argument("GroundContactOptions: friction_coefficient must be >= 0");
  if (o.pyramid_edges < 3)
    throw std::invalid_argument("GroundContactOptions: pyramid_edges must be >= 3, got " +
                                std::to_string(o.pyramid_edges));
  contactRequireRamp(o.height_full_m, o.height_zero_m, "the height ramp (height_full_m, height_zero_m)");
  contactRequireRamp(o.depth_full_m, o.depth_zero_m, "the depth ramp (depth_full_m, depth_zero_m)");
  contactRequireRamp(o.speed_full_m_per_s, o.speed_zero_m_per_s,
              "the speed ramp (speed_full_m_per_s, speed_zero_m_per_s)");
  if (!(o.strength_body_weight > 0) || !std::isfinite(o.strength_body_weight))
    throw std::invalid_argument("GroundContactOptions: strength_body_weight must be > 0");
  if (model.contact_points.empty())
    throw std::invalid_argument("GroundContact: model '" + model.name +
                                "' has no <contact_point> elements");

  // The points used.
  std::vector<int> used;
  if (o.points.empty()) {
    for (size_t i = 0; i < model.contact_points.size(); ++i) used.push_back(static_cast<int>(i));
  } else {
    for (const std::string& name : o.points) {
      const int i = model.findContactPoint(name);
      if (i < 0)
        throw std::invalid_argument("GroundContactOptions: unknown contact point '" + name + "'");
      if (std::find(used.begin(), used.end(), i) != used.end())
        throw std::invalid_argument("GroundContactOptions: contact point '" + name +
                                    "' listed twice");
      used.push_back(i);
    }
  }

  double mass_kg = 0;
  for (const Body& b : model.bodies) mass_kg += b.mass_kg;
  body_weight_N_ = mass_kg * model.gravity_m_per_s2.norm();
  if (!(body_weight_N_ > 0))
    throw std::invalid_argument("GroundContact: the model's weight is zero (no gravity?)");

  // Friction pyramid.
  const Vec3& n = o.floor_normal_G;
  Vec3 t1 = Vec3::UnitX() - n.x() * n;
  if (t1.norm() < 1e-6) t1 = Vec3::UnitZ() - n.z() * n;
  t1.normalize();
  const Vec3 t2 = t1.cross(n);
  const int K = o.pyramid_edges;
  for (int k = 0; k < K; ++k) {
    const double phi = 2 * kContactPi * k / K;
    edge_dir_G_.push_back(n + o.friction_coefficient * (std::cos(phi) * t1 + std::sin(phi) * t2));
  }

  // Points, their DOFs, names, feet.
  std::map<std::string, int> foot_of_group;
  std::vector<int> foot_depth;
  for (int i : used) {
    const ContactPoint& cp = model.contact_points[i];
    const int link = topology.findLink(cp.body);
    if (link < 0)
      throw std::invalid_argument("GroundContact: contact point '" + cp.name +
                                  "' is not on a moving body ('" + cp.body + "')");
    const int c = static_cast<int>(point_names_.size());
    point_names_.push_back(cp.name);
    point_link_.push_back(link);
    p_LP_m_.push_back(cp.position_m);
    std::vector<int> dofs;
    for (int l = link; l >= 0; l = topology.links[l].parent)
      for (int d = 0; d < topology.links[l].dof_count; ++d)
        dofs.push_back(topology.links[l].dof_offset + d);
    std::sort(dofs.begin(), dofs.end());
    point_dofs_.push_back(dofs);
    for (int k = 0; k < K; ++k) unknown_names_.push_back("grf_" + cp.name + "_e" + std::to_string(k + 1));

    const Body& body = model.bodies[topology.links[link].element];
    const std::string group = body.region.empty() ? body.name : body.region;
    auto it = foot_of_group.find(group);
    if (it == foot_of_group.end()) {
      it = foot_of_group.emplace(group, static_cast<int>(feet_.size())).first;
      feet_.push_back(ContactFoot{body.name, {}});
      foot_depth.push_back(topology.links[link].depth);
    }
    ContactFoot& foot = feet_[it->second];
    foot.points.push_back(c);
    if (topology.links[link].depth < foot_depth[it->second]) {
      foot_depth[it->second] = topology.links[link].depth;
      foot.name = body.name;
    }
  }
  for (int c = 0; c < pointCount(); ++c) all_points_.push_back(c);
  capacity_N_ = Eigen::VectorXd::Constant(edgeCount(), o.strength_body_weight * body_weight_N_);

  std::vector<Eigen::Triplet<double>> triplets;
  for (int c = 0; c < pointCount(); ++c)
    for (int k = 0; k < K; ++k)
      for (int d : point_dofs_[c]) triplets.emplace_back(c * K + k, d, 1.0);
  pattern_.resize(edgeCount(), ndof_);
  pattern_.setFromTriplets(triplets.begin(), triplets.end());
  pattern_.makeCompressed();
  std::fill(pattern_.valuePtr(), pattern_.valuePtr() + pattern_.nonZeros(), 0.0);
}

double GroundContact::strength(double height_m, double speed_m_per_s) const {
  const GroundContactOptions& o = options_;
  return contactRamp(height_m, o.height_full_m, o.height_zero_m) *
         contactRamp(-height_m, o.depth_full_m, o.depth_zero_m) *
         contactRamp(speed_m_per_s, o.speed_full_m_per_s, o.speed_zero_m_per_s);
}

Eigen::MatrixXd GroundContact::stationJacobian(const PoseGeometry& pose, int point) const {
  if (point < 0 || point >= pointCount())
    throw std::invalid_argument("GroundContact::stationJacobian: no point " + std::to_string(point));
  const Vec3 p = pose.pointInGround(point_link_[point], p_LP_m_[point]);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, ndof_);
  for (int d : point_dofs_[point])
    J.col(d) = pose.dofPointVelocity(d, p);
  return J;
}

void GroundContact::evaluate(const PoseGeometry& pose, const Eigen::VectorXd& u,
                             GroundContactFrame& frame, double floor_height_m) const {
  frame.floor_height_m = std::isnan(floor_height_m) ? options_.floor_height_m : floor_height_m;
  if (u.size() != ndof_ || static_cast<int>(pose.dof_axis_G.size()) != ndof_)
    throw std::invalid_argument("GroundContact::evaluate: speeds / pose have " +
                                std::to_string(u.size()) + " / " +
                                std::to_string(pose.dof_axis_G.size()) + " DOFs, the system " +
                                std::to_string(ndof_));
  const int np = pointCount(), K = options_.pyramid_edges;
  if (frame.rows.rows() != edgeCount() || frame.rows.nonZeros() != pattern_.nonZeros()) {
    frame.rows = pattern_;
    frame.edge_strength.resize(edgeCount());
    frame.point_strength.resize(np);
    frame.height_m.resize(np);
    frame.speed_m_per_s.resize(np);
    frame.p_GP_m.resize(np);
    frame.v_GP_m_per_s.resize(np);
  }
  const Vec3& n = options_.floor_normal_G;
  const int* outer = frame.rows.outerIndexPtr();
  double* values = frame.rows.valuePtr();
  for (int c = 0; c < np; ++c) {
    const Vec3 p = pose.pointInGround(point_link_[c], p_LP_m_[c]);
    // Velocity v = J_P u from the same columns the rows use.
    Vec3 v = Vec3::Zero();
    const std::vector<int>& dofs = point_dofs_[c];
    for (int d : dofs) {
      const Vec3 col = pose.dofPointVelocity(d, p);
      v += col * u[d];
    }
    const double h = n.dot(p) - frame.floor_height_m;
    const double speed = (v - options_.floor_velocity_G_m_per_s).norm();  // relative to the floor
    const double s = strength(h, speed);
    frame.p_GP_m[c] = p;
    frame.v_GP_m_per_s[c] = v;
    frame.height_m[c] = h;
    frame.speed_m_per_s[c] = speed;
    frame.point_strength[c] = s;
    for (size_t i = 0; i < dofs.size(); ++i) {
      const int d = dofs[i];
      const Vec3 col = pose.dofPointVelocity(d, p);
      for (int k = 0; k < K; ++k) values[outer[c * K + k] + i] = -s * edge_dir_G_[k].dot(col);
    }
    for (int k = 0; k < K; ++k) frame.edge_strength[c * K + k] = s;
  }
}

void GroundContact::evaluate(const SimTK::State& state, GroundContactFrame& frame,
                             double floor_height_m) const {
  system_.fillPoseGeometry(state, frame.pose);
  const SimTK::Vector& u = state.getU();
  frame.u.resize(ndof_);
  for (int d = 0; d < ndof_; ++d) frame.u[d] = u[d];
  evaluate(frame.pose, frame.u, frame, floor_height_m);
}

void GroundContact::reduce(const GroundContactFrame& frame, const GroundReaction& r,
                           const std::vector<int>& points, FootReaction& out) const {
  const Vec3& n = options_.floor_normal_G;
  const Vec3 O = frame.floor_height_m * n;  // the floor point nearest G's origin
  Vec3 F = Vec3::Zero(), M = Vec3::Zero(), centroid = Vec3::Zero();
  for (int c : points) {
    F += r.point_force_G_N[c];
    M += (frame.p_GP_m[c] - O).cross(r.point_force_G_N[c]);
    centroid += frame.p_GP_m[c];
  }
  out.force_G_N = F;
  const double Fn = n.dot(F);
  out.loaded = Fn > 1e-9 * body_weight_N_;
  if (out.loaded) {
    const Vec3 r_OC = n.cross(M) / Fn;  // in the floor plane: n x M = r (n . F)
    out.cop_G_m = O + r_OC;
    out.free_moment_Nm = n.dot(M - r_OC.cross(F));
  } else {
    centroid /= std::max<size_t>(points.size(), 1);
    out.cop_G_m = centroid - (n.dot(centroid) - frame.floor_height_m) * n;
    out.free_moment_Nm = 0;
  }
}

void GroundContact::resolve(const GroundContactFrame& frame, const Eigen::VectorXd& x,
                            GroundReaction& out) const {
  const int np = pointCount(), K = options_.pyramid_edges;
  if (x.size() != edgeCount() || frame.edge_strength.size() != edgeCount())
    throw std::invalid_argument("GroundContact::resolve: " + std::to_string(x.size()) +
                                " unknowns (frame: " + std::to_string(frame.edge_strength.size()) +
                                "), expected " + std::to_string(edgeCount()));
  out.edge_force_N = frame.edge_strength.cwiseProduct(x);
  out.point_force_G_N.assign(np, Vec3::Zero());
  for (int c = 0; c < np; ++c)
    for (int k = 0; k < K; ++k) out.point_force_G_N[c] += out.edge_force_N[c * K + k] * edge_dir_G_[k];
  out.feet.resize(feet_.size());
  for (size_t f = 0; f < feet_.size(); ++f) reduce(frame, out, feet_[f].points, out.feet[f]);
  reduce(frame, out, all_points_, out.total);
}

double estimateFloorHeight(std::vector<double> lowest_m, double quantile) {
  if (lowest_m.empty()) throw std::invalid_argument("estimateFloorHeight: no heights");
  if (!(quantile >= 0 && quantile <= 1))
    throw std::invalid_argument("estimateFloorHeight: quantile must be in [0, 1], got " +
                                std::to_string(quantile));
  for (double h : lowest_m)
    if (!std::isfinite(h)) throw std::invalid_argument("estimateFloorHeight: a height is not finite");
  std::sort(lowest_m.begin(), lowest_m.end());
  const double at = quantile * static_cast<double>(lowest_m.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(at));
  if (i + 1 >= lowest_m.size()) return lowest_m.back();
  return lowest_m[i] + (at - static_cast<double>(i)) * (lowest_m[i + 1] - lowest_m[i]);
}

}  // namespace somato
