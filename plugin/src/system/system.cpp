#include <somato/plugin/system/system.h>

#include <somato/core/model/custom_joint.h>
#include <somato/core/model/model_xml.h>
#include <somato/plugin/system/convert.h>

#include <stdexcept>

namespace somato {

namespace {

Vec3 column(const SimTK::Rotation& R, int j) {
  const SimTK::Mat33& M = R.asMat33();
  return Vec3(M(0, j), M(1, j), M(2, j));
}

/// A rotation taking Z onto `axis` (unit), used to put Simbody's pin axis on the model's.
SimTK::Rotation zOnto(const Vec3& axis) {
  return SimTK::Rotation(SimTK::UnitVec3(toSimTK(axis)), SimTK::ZAxis);
}

SimTK::MassProperties massProperties(const Body& b) {
  SimTK::Mat33 I;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      I(i, j) = 0.5 * (b.inertia_com_B_kgm2(i, j) + b.inertia_com_B_kgm2(j, i));
  const SimTK::Inertia I_com(I);
  const SimTK::Vec3 com = toSimTK(b.com_B_m);
  return SimTK::MassProperties(b.mass_kg, com, I_com.shiftFromMassCenter(com, b.mass_kg));
}

/// A ScalarFunction as the SimTK::Function of one FunctionBased axis: one argument (the
/// axis's coordinate) or none (a fixed axis: the function at 0). Simbody asks for the value,
/// first derivatives (H) and second derivatives (H-dot); getMaxDerivativeOrder() must be >= 2.
class AxisFunction : public SimTK::Function {
 public:
  AxisFunction(ScalarFunction f, bool has_argument) : f_(std::move(f)), has_argument_(has_argument) {}
  SimTK::Real calcValue(const SimTK::Vector& x) const override {
    return f_.value(has_argument_ ? x[0] : 0.0);
  }
  SimTK::Real calcDerivative(const SimTK::Array_<int>& components,
                             const SimTK::Vector& x) const override {
    const int order = static_cast<int>(components.size());
    if (!has_argument_ || order > 2) return 0;  // order > 2: Simbody never asks
    return order == 0 ? f_.value(x[0]) : f_.derivative(x[0], order);
  }
  using SimTK::Function::calcDerivative;
  int getArgumentSize() const override { return has_argument_ ? 1 : 0; }
  int getMaxDerivativeOrder() const override { return 2; }

 private:
  ScalarFunction f_;
  bool has_argument_;
};

/// The FunctionBased mobilizer of a custom joint with >= 1 coordinate; one without
/// coordinates is a weld at its fixed transform.
SimTK::MobilizedBodyIndex addCustomMobilizer(SimTK::MobilizedBody& parent,
                                             const SimTK::Transform& X_PF,
                                             const SimTK::Body::Rigid& body,
                                             const SimTK::Transform& X_BM, const Joint& joint) {
  const CustomJointMap map = resolveCustomJoint(joint);
  if (map.ncoord == 0) {
    Mat3 R_FM;
    Vec3 p_FM;
    customJointTransform(map, nullptr, R_FM, p_FM);
    const SimTK::Transform X_FM(toSimTK(R_FM), toSimTK(p_FM));
    return SimTK::MobilizedBody::Weld(parent, X_PF * X_FM, body, X_BM);
  }
  std::vector<const SimTK::Function*> functions;
  std::vector<std::vector<int>> coordinates;
  std::vector<SimTK::Vec3> axes;
  for (int a = 0; a < 6; ++a) {
    const bool has = map.coordinate[a] >= 0;
    functions.push_back(new AxisFunction(map.function[a], has));  // the mobilizer owns them
    coordinates.push_back(has ? std::vector<int>{map.coordinate[a]} : std::vector<int>{});
    axes.push_back(toSimTK(map.axis[a]));
  }
  return SimTK::MobilizedBody::FunctionBased(parent, X_PF, body, X_BM, map.ncoord, functions,
                                             coordinates, axes);
}

}  // namespace

SomatoSystem::SomatoSystem(Model model, SystemOptions options)
    : model_(std::move(model)), options_(options) {
  std::vector<Diagnostic> problems = validate(model_);
  if (!problems.empty()) throw InputError(std::move(problems));
  topology_ = buildTopology(model_);

  system_ = std::make_unique<SimTK::MultibodySystem>();
  // The system adopts the subsystems; matter_ and forces_ are handles to them.
  matter_ = std::make_unique<SimTK::SimbodyMatterSubsystem>(*system_);
  forces_ = std::make_unique<SimTK::GeneralForceSubsystem>(*system_);
  SimTK::Force::UniformGravity(*forces_, *matter_, toSimTK(model_.gravity_m_per_s2));

  mobod_.clear();
  for (const Link& L : topology_.links) {
    SimTK::MobilizedBody& parent =
        L.parent < 0 ? matter_->updGround() : matter_->updMobilizedBody(mobod_[L.parent]);
    SimTK::Transform X_PF = toSimTK(L.X_PF), X_BM = toSimTK(L.X_LM);
    SimTK::Body::Rigid body;
    if (L.is_virtual) {
      const double m = options_.virtual_link_mass_kg;
      const double r = options_.virtual_link_radius_m;
      body =
          SimTK::Body::Rigid(SimTK::MassProperties(m, SimTK::Vec3(0), SimTK::Inertia(m * r * r)));
    } else {
      body = SimTK::Body::Rigid(massProperties(model_.bodies[L.element]));
    }
    if (L.type == JointType::Pin) {  // Simbody's pin turns about Z: put Z on the axis
      const SimTK::Rotation R_axis = zOnto(L.pin_axis_F);
      X_PF = SimTK::Transform(X_PF.R() * R_axis, X_PF.p());
      X_BM = SimTK::Transform(X_BM.R() * R_axis, X_BM.p());
    }
    SimTK::MobilizedBodyIndex index;
    switch (L.type) {
      case JointType::Free:
        index = SimTK::MobilizedBody::Free(parent, X_PF, body, X_BM);
        break;
      case JointType::Ball:
        index = SimTK::MobilizedBody::Ball(parent, X_PF, body, X_BM);
        break;
      case JointType::Pin:
        index = SimTK::MobilizedBody::Pin(parent, X_PF, body, X_BM);
        break;
      case JointType::Weld:
        index = SimTK::MobilizedBody::Weld(parent, X_PF, body, X_BM);
        break;
      case JointType::Custom:
        index = addCustomMobilizer(parent, X_PF, body, X_BM, model_.joints[L.joint]);
        break;
    }
    mobod_.push_back(index);
  }
  system_->realizeTopology();
  // Our DOF order must be Simbody's u order (mobilized bodies were added in link order).
  const SimTK::State& s = system_->getDefaultState();
  if (s.getNU() != topology_.ndof)
    throw std::logic_error("somato: Simbody has a different number of speeds than the model");
  for (size_t k = 0; k < topology_.links.size(); ++k)
    if (topology_.links[k].dof_count > 0 && int(matter_->getMobilizedBody(mobod_[k]).getFirstUIndex(
                                                s)) != topology_.links[k].dof_offset)
      throw std::logic_error("somato: Simbody's u order differs from the topology's DOF order");
}

SomatoSystem::~SomatoSystem() = default;

const SimTK::MobilizedBody& SomatoSystem::mobilizedBody(int link) const {
  return link < 0 ? matter_->getGround() : matter_->getMobilizedBody(mobod_.at(link));
}

SimTK::State SomatoSystem::makeDefaultState() const {
  SimTK::State state = system_->getDefaultState();
  setCoordinates(state, defaultCoordinates(model_, topology_));
  system_->realize(state, SimTK::Stage::Position);
  return state;
}

void SomatoSystem::setCoordinates(SimTK::State& state, const Eigen::VectorXd& c) const {
  if (c.size() != topology_.ncoord)
    throw std::invalid_argument("setCoordinates: expected " + std::to_string(topology_.ncoord) +
                                " pose coordinates, got " + std::to_string(c.size()));
  for (size_t k = 0; k < topology_.links.size(); ++k) {
    const Link& L = topology_.links[k];
    const SimTK::MobilizedBody& mb = mobilizedBody(static_cast<int>(k));
    const int o = L.coord_offset;
    switch (L.type) {
      case JointType::Free:
        mb.setQToFitTransform(state, SimTK::Transform(toSimTK(rotationFromVector(c.segment<3>(o))),
                                                      toSimTK(Vec3(c.segment<3>(o + 3)))));
        break;
      case JointType::Ball:
        mb.setQToFitRotation(state, toSimTK(rotationFromVector(c.segment<3>(o))));
        break;
      case JointType::Pin:
        mb.setOneQ(state, 0, c[o]);
        break;
      case JointType::Weld:
        break;
      case JointType::Custom:  // q = the coordinates
        for (int i = 0; i < L.coord_count; ++i) mb.setOneQ(state, i, c[o + i]);
        break;
    }
  }
}

Eigen::VectorXd SomatoSystem::getCoordinates(const SimTK::State& state) const {
  Eigen::VectorXd c(topology_.ncoord);
  for (size_t k = 0; k < topology_.links.size(); ++k) {
    const Link& L = topology_.links[k];
    const SimTK::MobilizedBody& mb = mobilizedBody(static_cast<int>(k));
    const int o = L.coord_offset;
    switch (L.type) {
      case JointType::Free: {
        const SimTK::Transform X = mb.getMobilizerTransform(state);
        c.segment<3>(o) = vectorFromRotation(toEigen(X.R()));
        c.segment<3>(o + 3) = toEigen(X.p());
        break;
      }
      case JointType::Ball:
        c.segment<3>(o) = vectorFromRotation(toEigen(mb.getMobilizerTransform(state).R()));
        break;
      case JointType::Pin:
        c[o] = mb.getOneQ(state, 0);
        break;
      case JointType::Weld:
        break;
      case JointType::Custom:
        for (int i = 0; i < L.coord_count; ++i) c[o + i] = mb.getOneQ(state, i);
        break;
    }
  }
  return c;
}

void SomatoSystem::setSpeeds(SimTK::State& state, const Eigen::VectorXd& u) const {
  if (u.size() != topology_.ndof)
    throw std::invalid_argument("setSpeeds: expected " + std::to_string(topology_.ndof) +
                                " speeds, got " + std::to_string(u.size()));
  SimTK::Vector& U = state.updU();
  for (int i = 0; i < topology_.ndof; ++i) U[i] = u[i];
}

Eigen::VectorXd SomatoSystem::getSpeeds(const SimTK::State& state) const {
  const SimTK::Vector& U = state.getU();
  Eigen::VectorXd u(topology_.ndof);
  for (int i = 0; i < topology_.ndof; ++i) u[i] = U[i];
  return u;
}

void SomatoSystem::fillPoseGeometry(const SimTK::State& state, PoseGeometry& pose) const {
  if (pose.R_GL.size() != topology_.links.size()) pose.resize(topology_);
  for (size_t k = 0; k < topology_.links.size(); ++k) {
    const Link& L = topology_.links[k];
    const SimTK::MobilizedBody& mb = mobilizedBody(static_cast<int>(k));
    const SimTK::Transform& X_GB = mb.getBodyTransform(state);
    pose.R_GL[k] = toEigen(X_GB.R());
    pose.p_GL_m[k] = toEigen(X_GB.p());
    if (L.dof_count == 0) continue;
    const SimTK::Transform X_GF =
        mobilizedBody(L.parent).getBodyTransform(state) * mb.getInboardFrame(state);
    const SimTK::Vec3 p_GM = X_GB * mb.getOutboardFrame(state).p();
    pose.joint_origin_G_m[k] = toEigen(p_GM);
    const int o = L.dof_offset;
    if (L.type == JointType::Custom) {  // H_FM's columns (in F), turned into G
      for (int i = 0; i < L.dof_count; ++i) {
        const SimTK::SpatialVec H = mb.getH_FMCol(state, SimTK::MobilizerUIndex(i));
        pose.dof_axis_G[o + i] = toEigen(X_GF.R() * H[0]);
        pose.dof_linear_G[o + i] = toEigen(X_GF.R() * H[1]);
      }
      continue;
    }
    if (L.type == JointType::Pin) {
      pose.dof_axis_G[o] = column(X_GF.R(), 2);
      continue;
    }
    for (int a = 0; a < 3; ++a) {
      pose.dof_axis_G[o + a] = column(X_GF.R(), a);
      if (L.type == JointType::Free) pose.dof_axis_G[o + 3 + a] = pose.dof_axis_G[o + a];
    }
  }
  // The 1-DOF pose coordinates (pins, custom joints: q itself), which conditional and moving
  // path points read; ball and free joints' rotation vectors stay 0 (getCoordinates has them).
  if (pose.coordinate_values.size() != topology_.ncoord)
    pose.coordinate_values = Eigen::VectorXd::Zero(topology_.ncoord);
  for (size_t k = 0; k < topology_.links.size(); ++k) {
    const Link& L = topology_.links[k];
    if (L.type == JointType::Free || L.type == JointType::Ball) continue;
    const SimTK::MobilizedBody& mb = mobilizedBody(static_cast<int>(k));
    for (int c = 0; c < L.coord_count; ++c)
      pose.coordinate_values[L.coord_offset + c] = mb.getOneQ(state, c);
  }
}

}  // namespace somato
