#include "wrap_leg_model.h"

namespace somato::test {

Model wrapLegModel() {
  Model m;
  m.name = "wrap_leg";
  for (const char* n : {"shank", "foot"}) {
    Body b;
    b.name = n;
    b.mass_kg = 2;
    b.com_B_m = Vec3(0, -0.1, 0);
    b.inertia_com_B_kgm2 = Vec3(0.02, 0.01, 0.02).asDiagonal();
    m.bodies.push_back(b);
  }
  Joint knee;
  knee.name = "knee";
  knee.type = JointType::Pin;
  knee.parent = "ground";
  knee.child = "shank";
  m.joints.push_back(knee);
  Joint ankle = knee;
  ankle.name = "ankle";
  ankle.parent = "shank";
  ankle.child = "foot";
  ankle.axis = Vec3::UnitX();
  ankle.parent_frame.position_m = Vec3(0, -0.4, 0);
  m.joints.push_back(ankle);
  return m;
}

WrapSurface wrapSurface(const std::string& name, const std::string& body, WrapSurface::Shape shape,
                        const Vec3& dimensions_m, const Vec3& pos_m, const Vec3& rot_rad,
                        const std::string& quadrant) {
  WrapSurface w;
  w.name = name;
  w.body = body;
  w.shape = shape;
  w.dimensions_m = dimensions_m;
  w.pose.position_m = pos_m;
  w.pose.rotation_rad = rot_rad;
  w.quadrant = quadrant;
  return w;
}

}  // namespace somato::test
