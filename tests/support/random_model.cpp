#include "random_model.h"

#include <Eigen/Geometry>

namespace somato::test {

namespace {
double uniform(std::mt19937& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}
Vec3 uniformVec(std::mt19937& rng, double a, double b) {
  return Vec3(uniform(rng, a, b), uniform(rng, a, b), uniform(rng, a, b));
}
}  // namespace

Vec3 randomRotationVector(std::mt19937& rng, double max_angle_rad) {
  Vec3 axis = uniformVec(rng, -1, 1);
  while (axis.norm() < 1e-3) axis = uniformVec(rng, -1, 1);
  return axis.normalized() * uniform(rng, 0, max_angle_rad);
}

RandomModelSpec humanSizedSpec() {
  RandomModelSpec s;
  s.bodies = 53;
  s.virtual_links = 28;
  s.wires = 513;
  s.cartilages = 34;
  s.max_points = 4;
  s.chain_bias = 0.6;
  // Table 1: two 6-DOF links, 47 ball joints, two 1-DOF and two 0-DOF links = 155 DOF.
  s.joint_types = {JointType::Free, JointType::Free};
  s.joint_types.insert(s.joint_types.end(), 47, JointType::Ball);
  s.joint_types.insert(s.joint_types.end(),
                       {JointType::Pin, JointType::Pin, JointType::Weld, JointType::Weld});
  return s;
}

Model makeRandomModel(const RandomModelSpec& spec, unsigned seed) {
  std::mt19937 rng(seed);
  Model m;
  m.name = "random_" + std::to_string(seed);
  std::vector<std::string> links;  // bodies and virtual links, for wire points
  for (int i = 0; i < spec.bodies; ++i) {
    Body b;
    b.name = "b" + std::to_string(i);
    b.mass_kg = uniform(rng, 0.5, 5);
    b.com_B_m = uniformVec(rng, -0.05, 0.05);
    const Vec3 principal = uniformVec(rng, 0.01, 0.02);  // satisfies the triangle inequality
    const Mat3 R = rotationFromVector(randomRotationVector(rng, 3.0));
    b.inertia_com_B_kgm2 = R * principal.asDiagonal() * R.transpose();
    b.inertia_com_B_kgm2 = 0.5 * (b.inertia_com_B_kgm2 + b.inertia_com_B_kgm2.transpose()).eval();
    b.bones = {"bone_" + std::to_string(i)};
    m.bodies.push_back(b);

    Joint j;
    j.name = "j" + std::to_string(i);
    j.child = b.name;
    const bool chain = i > 0 && uniform(rng, 0, 1) < spec.chain_bias;
    j.parent = i == 0  ? "ground"
               : chain ? "b" + std::to_string(i - 1)
                       : "b" + std::to_string(std::uniform_int_distribution<int>(0, i - 1)(rng));
    const int t = spec.all_joint_types ? std::uniform_int_distribution<int>(0, 9)(rng) : 5;
    j.type = t == 0   ? JointType::Free
             : t <= 5 ? JointType::Ball
             : t <= 8 ? JointType::Pin
                      : JointType::Weld;
    if (i == 0 && spec.all_joint_types) j.type = JointType::Free;
    if (!spec.joint_types.empty()) j.type = spec.joint_types.at(i);
    j.parent_frame.position_m = uniformVec(rng, -0.2, 0.2);
    j.parent_frame.rotation_rad = randomRotationVector(rng, 1.0);
    j.child_frame.position_m = uniformVec(rng, -0.1, 0.1);
    j.child_frame.rotation_rad = randomRotationVector(rng, 1.0);
    const Vec3 axis = uniformVec(rng, -1, 1).normalized();
    const Vec3 rot = randomRotationVector(rng, 0.5), pos = uniformVec(rng, -0.1, 0.1);
    const double angle = uniform(rng, -0.5, 0.5);
    // Only the fields that apply to the joint type (the validator rejects the others).
    if (j.type == JointType::Pin) {
      j.axis = axis;
      j.default_angle_rad = angle;
    }
    if (j.type == JointType::Free || j.type == JointType::Ball) j.default_rotation_rad = rot;
    if (j.type == JointType::Free) j.default_position_m = pos;
    m.joints.push_back(j);
    links.push_back(b.name);
  }
  for (int v = 0; v < spec.virtual_links; ++v) {
    VirtualLink vl;
    vl.name = "vl" + std::to_string(v);
    const int p = std::uniform_int_distribution<int>(-1, spec.bodies - 1)(rng);
    vl.parent = p < 0 ? "ground" : "b" + std::to_string(p);
    vl.default_pose.position_m = uniformVec(rng, -0.1, 0.1);
    vl.default_pose.rotation_rad = randomRotationVector(rng, 1.0);
    m.virtual_links.push_back(vl);
    links.push_back(vl.name);
  }
  std::uniform_int_distribution<int> pick(-1, static_cast<int>(links.size()) - 1);
  auto point = [&] {
    const int k = pick(rng);
    return AttachmentPoint{k < 0 ? "ground" : links[k], uniformVec(rng, -0.1, 0.1)};
  };
  for (int w = 0; w < spec.wires; ++w) {
    Wire wire;
    wire.name = "w" + std::to_string(w);
    const int kind = w % 3;
    wire.kind = kind == 0 ? WireKind::Muscle : kind == 1 ? WireKind::Tendon : WireKind::Ligament;
    if (wire.kind == WireKind::Tendon) wire.muscle = "w" + std::to_string(w - 1);
    if (wire.kind == WireKind::Muscle) wire.max_isometric_force_N = uniform(rng, 100, 1000);
    const int n = std::uniform_int_distribution<int>(2, std::max(2, spec.max_points))(rng);
    do {
      wire.points.clear();
      for (int k = 0; k < n; ++k) wire.points.push_back(point());
      bool distinct = false;
      for (const auto& p : wire.points) distinct |= p.body != wire.points[0].body;
      if (distinct) break;
    } while (true);
    m.wires.push_back(wire);
  }
  for (int c = 0; c < spec.cartilages; ++c) {
    Cartilage cart;
    cart.name = "c" + std::to_string(c);
    do {
      cart.a = point();
      cart.b = point();
    } while (cart.a.body == cart.b.body);
    cart.stiffness_N_per_m = 1e5;
    cart.damping_Ns_per_m = 10;
    cart.contact_area_m2 = 4e-4;
    m.cartilages.push_back(cart);
  }
  return m;
}

}  // namespace somato::test
