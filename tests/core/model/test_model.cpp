// Tests of core/src/model/model.cpp: lookups, names of enums (rotation vectors: tests/core/math).
#include <somato/core/model/model.h>

#include "test_support.h"

namespace somato {
namespace model_test {

TEST(Model, FindByName) {
  Model m;
  m.bodies.resize(2);
  m.bodies[0].name = "humerus";
  m.bodies[1].name = "ulna";
  m.wires.resize(1);
  m.wires[0].name = "biceps";
  EXPECT_EQ(m.findBody("ulna"), 1);
  EXPECT_EQ(m.findBody("radius"), -1);
  EXPECT_EQ(m.findWire("biceps"), 0);
  EXPECT_EQ(m.findJoint("biceps"), -1);
}

TEST(Model, DofCountsAndNames) {
  EXPECT_EQ(dofCount(JointType::Free), 6);
  EXPECT_EQ(dofCount(JointType::Ball), 3);
  EXPECT_EQ(dofCount(JointType::Pin), 1);
  EXPECT_EQ(dofCount(JointType::Weld), 0);
  EXPECT_STREQ(toString(JointType::Ball), "ball");
  EXPECT_STREQ(toString(WireKind::Ligament), "ligament");
  EXPECT_STREQ(toString(Geometry::Shape::Capsule), "capsule");
}

}  // namespace model_test
}  // namespace somato
