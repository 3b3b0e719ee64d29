#include "hanging_model.h"

#include <string>

namespace somato::test {

Model hangingModel() {
  Model m;
  m.name = "hanging";
  Body head, trunk;
  head.name = "head";
  head.mass_kg = 4;
  head.inertia_com_B_kgm2 = Mat3::Identity() * 0.02;
  trunk.name = "trunk";
  trunk.mass_kg = 10;
  trunk.com_B_m = Vec3(0, -0.1, 0);
  trunk.inertia_com_B_kgm2 = Vec3(0.2, 0.1, 0.2).asDiagonal();
  m.bodies = {head, trunk};
  Joint j1, j2;
  j1.name = "head_free";
  j1.type = JointType::Free;
  j1.parent = "ground";
  j1.child = "head";
  j1.default_position_m = Vec3(0, 1.6, 0);
  j1.default_rotation_rad = Vec3(0.1, 0, 0.2);
  j2.name = "neck";
  j2.type = JointType::Free;
  j2.parent = "head";
  j2.child = "trunk";
  j2.default_position_m = Vec3(0.01, -0.3, 0.02);
  m.joints = {j1, j2};
  // Splayed and crossed, so that swinging and twisting stretch them (and the dampers act).
  // head x, z -> trunk x, y, z: four splayed, four crossed to lower trunk points.
  const double pts[8][5] = {{0.1, 0.1, 0.25, 0.02, 0.2},   {-0.1, 0.1, -0.25, 0.02, 0.2},
                            {0.1, -0.1, 0.25, 0.02, -0.2}, {-0.1, -0.12, -0.25, 0.02, -0.2},
                            {0.1, 0.0, -0.2, -0.15, 0.0},  {-0.1, 0.0, 0.2, -0.15, 0.0},
                            {0.0, 0.1, 0.0, -0.15, -0.2},  {0.0, -0.1, 0.0, -0.15, 0.2}};
  for (int i = 0; i < 8; ++i) {
    Wire w;
    w.name = "lig" + std::to_string(i);
    w.kind = WireKind::Ligament;
    w.points = {{"head", Vec3(pts[i][0], -0.05, pts[i][1])},
                {"trunk", Vec3(pts[i][2], pts[i][3], pts[i][4])}};
    w.stiffness_N_per_m = 2e4;
    w.damping_Ns_per_m = 1500;
    m.wires.push_back(w);
  }
  Cartilage c;
  c.name = "disc";
  c.a = {"head", Vec3(0, -0.05, 0)};
  c.b = {"trunk", Vec3(0, 0.02, 0)};
  c.stiffness_N_per_m = 5e3;
  c.damping_Ns_per_m = 100;
  c.contact_area_m2 = 1e-3;
  m.cartilages.push_back(c);
  m.fixed_bodies.push_back({"head", {}});
  return m;
}

}  // namespace somato::test
