#include <somato/plugin/kinematics/moment_arms.h>

#include <stdexcept>

namespace somato {

namespace {

// The link owning pose coordinate c.
const Link& linkOfCoordinate(const Topology& t, int c) {
  if (c < 0 || c >= t.ncoord)
    throw std::out_of_range("pose coordinate index " + std::to_string(c) + " outside 0.." +
                            std::to_string(t.ncoord - 1));
  for (const Link& L : t.links)
    if (c >= L.coord_offset && c < L.coord_offset + L.coord_count) return L;
  throw std::out_of_range("pose coordinate " + std::to_string(c) + " belongs to no link");
}

}  // namespace

int findSweepCoordinate(const Topology& t, const std::string& name) {
  const int c = t.findCoordinate(name);
  if (c >= 0) return c;
  if (t.findDof(name) < 0) return -1;
  const size_t dot = name.rfind('.');
  if (dot == std::string::npos) return -1;
  const std::string joint = name.substr(0, dot), suffix = name.substr(dot + 1);
  if (suffix.size() == 2 && (suffix[0] == 'w' || suffix[0] == 'v'))
    return t.findCoordinate(joint + "." + std::string(1, suffix[0] == 'w' ? 'r' : 'p') + suffix[1]);
  return -1;
}

bool isRotationalCoordinate(const Topology& t, int c) {
  linkOfCoordinate(t, c);  // checks c
  return !t.coordinate_translation[c];
}

void speedsPerCoordinateRate(const Topology& t, const Eigen::VectorXd& q, int c,
                             Eigen::VectorXd& du_dq) {
  const Link& L = linkOfCoordinate(t, c);
  if (q.size() != t.ncoord)
    throw std::invalid_argument("speedsPerCoordinateRate: " + std::to_string(q.size()) +
                                " coordinates given, the model has " + std::to_string(t.ncoord));
  if (du_dq.size() != t.ndof) du_dq.resize(t.ndof);
  du_dq.setZero();
  const int k = c - L.coord_offset;
  if (L.type == JointType::Pin || L.type == JointType::Custom) {  // u = dq/dt
    du_dq[L.dof_offset + k] = 1;
  } else if (k >= 3) {  // free joint position: v_FM = d/dt p_FM
    du_dq[L.dof_offset + k] = 1;
  } else {  // rotation vector component k: w_FM = J_l(r) e_k
    const Vec3 r = q.segment<3>(L.coord_offset);
    du_dq.segment<3>(L.dof_offset) = angularVelocityFromRotationVectorRate(r, Vec3::Unit(k));
  }
}

MomentArms::MomentArms(const SomatoSystem& system, MomentArmOptions options)
    : system_(system), paths_(system.model(), system.topology()) {
  if (options.virtual_links == VirtualLinkMode::Balanced && !system.model().virtual_links.empty())
    balance_ = std::make_unique<VirtualLinkBalance>(system, options.balance);
}

MomentArmsWorkspace::MomentArmsWorkspace(const MomentArms& arms)
    : system_(arms.system_), kin_(arms.system_), state_(arms.system_.makeDefaultState()) {
  if (arms.balance_) balance_ = std::make_unique<VirtualLinkWorkspace>(*arms.balance_);
  du_dq_ = Eigen::VectorXd::Zero(system_.ndof());
  u_ = Eigen::VectorXd::Zero(system_.ndof());
  length_m_ = Eigen::VectorXd::Zero(kin_.paths().size());
  moment_arm_m_ = Eigen::VectorXd::Zero(kin_.paths().size());
}

Eigen::VectorXd MomentArmsWorkspace::coordinates() const { return system_.getCoordinates(state_); }

void MomentArms::compute(const Eigen::VectorXd& q, int coordinate, MomentArmsWorkspace& ws) const {
  const Topology& t = system_.topology();
  speedsPerCoordinateRate(t, q, coordinate, ws.du_dq_);
  if (!balance_) {
    system_.setCoordinates(ws.state_, q);
    system_.system().realize(ws.state_, SimTK::Stage::Position);
    ws.kin_.compute(ws.state_, false);
    ws.length_m_ = ws.kin_.data().length_m;
    ws.moment_arm_m_.noalias() = ws.kin_.data().J * ws.du_dq_;
    ws.moment_arm_m_ = -ws.moment_arm_m_;
    return;
  }
  // Skeletal coordinates from q; the links' from the previous balance (warm start).
  ws.q_ = q;
  if (ws.warm_) {
    const Eigen::VectorXd previous = system_.getCoordinates(ws.state_);
    for (const Link& L : t.links)
      if (L.is_virtual)
        ws.q_.segment(L.coord_offset, L.coord_count) =
            previous.segment(L.coord_offset, L.coord_count);
  }
  system_.setCoordinates(ws.state_, ws.q_);
  ws.status_ = balance_->solvePoses(ws.state_, *ws.balance_);
  // du_VL/dq_c: the balanced links' speeds for the skeletal speeds du/dq_c.
  ws.u_ = ws.du_dq_;
  system_.setSpeeds(ws.state_, ws.u_);
  const VirtualLinkReport speeds = balance_->solveSpeeds(ws.state_, *ws.balance_);
  if (ws.status_.ok() && !speeds.ok()) ws.status_ = speeds;
  ws.warm_ = true;
  ws.u_ = system_.getSpeeds(ws.state_);
  ws.kin_.compute(ws.state_, false);
  ws.length_m_ = ws.kin_.data().length_m;
  ws.moment_arm_m_.noalias() = ws.kin_.data().J * ws.u_;
  ws.moment_arm_m_ = -ws.moment_arm_m_;
}

MomentArmSweep MomentArms::sweep(int path, int coordinate, const Eigen::VectorXd& base, double from,
                                 double to, int n, MomentArmsWorkspace& ws) const {
  if (path < 0 || path >= paths_.size())
    throw std::out_of_range("path index " + std::to_string(path) + " outside 0.." +
                            std::to_string(paths_.size() - 1));
  if (n < 1) throw std::invalid_argument("sweep: need at least 1 sample, got " + std::to_string(n));
  linkOfCoordinate(system_.topology(), coordinate);  // validates the index
  MomentArmSweep out(n);
  Eigen::VectorXd q = base;
  for (int s = 0; s < n; ++s) {
    const double v = n == 1 ? from : from + (to - from) * s / (n - 1);
    q[coordinate] = v;
    compute(q, coordinate, ws);
    out[s] = {v, ws.length_m_[path], ws.moment_arm_m_[path]};
  }
  return out;
}

MomentArmSweep MomentArms::sweep(int path, int coordinate, const Eigen::VectorXd& base, double from,
                                 double to, int n) const {
  MomentArmsWorkspace ws(*this);
  return sweep(path, coordinate, base, from, to, n, ws);
}

void computeBodyPoses(const SomatoSystem& system, const SimTK::State& state,
                      std::vector<Mat3>& R_GB, std::vector<Vec3>& p_GB_m) {
  const Model& m = system.model();
  const Topology& t = system.topology();
  R_GB.resize(m.bodies.size());
  p_GB_m.resize(m.bodies.size());
  for (size_t k = 0; k < t.links.size(); ++k) {
    const Link& L = t.links[k];
    if (L.is_virtual) continue;
    const SimTK::Transform& X = system.mobilizedBody(static_cast<int>(k)).getBodyTransform(state);
    for (int i = 0; i < 3; ++i) {
      p_GB_m[L.element][i] = X.p()[i];
      for (int j = 0; j < 3; ++j) R_GB[L.element](i, j) = X.R()[i][j];
    }
  }
}

std::vector<std::string> bodyPoseLabels(const Model& model) {
  std::vector<std::string> labels;
  labels.reserve(6 * model.bodies.size());
  for (const Body& b : model.bodies)
    for (const char* s : {".px", ".py", ".pz", ".rx", ".ry", ".rz"}) labels.push_back(b.name + s);
  return labels;
}

void bodyPoseRow(const std::vector<Mat3>& R_GB, const std::vector<Vec3>& p_GB_m,
                 Eigen::Ref<Eigen::VectorXd> row) {
  if (R_GB.size() != p_GB_m.size() || row.size() != static_cast<Eigen::Index>(6 * R_GB.size()))
    throw std::invalid_argument("bodyPoseRow: sizes do not match");
  for (size_t b = 0; b < R_GB.size(); ++b) {
    row.segment<3>(6 * b) = p_GB_m[b];
    row.segment<3>(6 * b + 3) = vectorFromRotation(R_GB[b]);
  }
}

}  // namespace somato
