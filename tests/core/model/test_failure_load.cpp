// Tests of core/model/failure_load.cpp: element value, then kind default, then the built-in
// literature default; J's row order (wires, then cartilages).
#include <somato/core/model/failure_load.h>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace somato {
namespace failure_load_test {

Wire wireOf(const std::string& name, WireKind kind) {
  Wire w;
  w.name = name;
  w.kind = kind;
  w.points = {{"a", Vec3::Zero()}, {"b", Vec3::UnitY()}};
  return w;
}

Model fourKinds() {
  Model m;
  m.name = "m";
  Wire muscle = wireOf("m", WireKind::Muscle);
  muscle.max_isometric_force_N = 500;
  Wire tendon = wireOf("t", WireKind::Tendon);
  tendon.muscle = "m";
  m.wires = {muscle, tendon, wireOf("t_free", WireKind::Tendon),
             wireOf("l", WireKind::Ligament), wireOf("m_nofmax", WireKind::Muscle)};
  Cartilage c;
  c.name = "c";
  c.contact_area_m2 = 16e-4;
  m.cartilages = {c};
  return m;
}

TEST(FailureLoad, BuiltInDefaultsPerKind) {
  const Model m = fourKinds();
  EXPECT_DOUBLE_EQ(failureLoadN(m, 0), kFailureMuscleRatio * 500);
  EXPECT_DOUBLE_EQ(failureLoadN(m, 1), kFailureTendonRatio * 500);  // coupled muscle's F_max
  EXPECT_DOUBLE_EQ(failureLoadN(m, 2), kFailureTendonN);
  EXPECT_DOUBLE_EQ(failureLoadN(m, 3), kFailureLigamentN);
  EXPECT_TRUE(std::isinf(failureLoadN(m, 4)));
  EXPECT_DOUBLE_EQ(failureLoadN(m, 5), kFailureCartilageStressPa * 16e-4);  // 5.6 kN
  EXPECT_THROW(failureLoadN(m, 6), std::out_of_range);
  EXPECT_THROW(failureLoadN(m, -1), std::out_of_range);
}

TEST(FailureLoad, TendonOutOfAVirtualLinkCarriesTheMusclesThatMeetThere) {
  Model m;
  m.name = "m";
  m.virtual_links.push_back(VirtualLink{"vl", "a", {}, {}});
  Wire m1 = wireOf("m1", WireKind::Muscle), m2 = wireOf("m2", WireKind::Muscle);
  m1.points[1].body = m2.points[1].body = "vl";
  m1.max_isometric_force_N = 300;
  m2.max_isometric_force_N = 200;
  Wire t = wireOf("t", WireKind::Tendon);
  t.points[0].body = "vl";
  t.muscle = "m1";
  Wire elsewhere = wireOf("t2", WireKind::Tendon);  // coupled, on no link
  elsewhere.muscle = "m2";
  m.wires = {m1, m2, t, elsewhere};
  EXPECT_DOUBLE_EQ(failureLoadN(m, 2), kFailureTendonRatio * 500);  // both muscles, not m1 only
  EXPECT_DOUBLE_EQ(failureLoadN(m, 3), kFailureTendonRatio * 200);
}

TEST(FailureLoad, ElementBeatsKindDefaultBeatsBuiltIn) {
  Model m = fourKinds();
  m.muscle_defaults.failure_load_N = 900;
  m.tendon_defaults.failure_load_N = 3000;
  m.ligament_defaults.failure_load_N = 700;
  m.cartilage_defaults.failure_load_N = 8000;
  EXPECT_EQ(failureLoadN(m, 0), 900);
  EXPECT_EQ(failureLoadN(m, 1), 3000);
  EXPECT_EQ(failureLoadN(m, 2), 3000);
  EXPECT_EQ(failureLoadN(m, 3), 700);
  EXPECT_EQ(failureLoadN(m, 4), 900);
  EXPECT_EQ(failureLoadN(m, 5), 8000);
  m.wires[3].failure_load_N = 2160;  // e.g. the ACL, Woo et al. 1991
  m.wires[0].failure_load_N = 1234;
  m.cartilages[0].failure_load_N = 5700;
  EXPECT_EQ(failureLoadN(m, 0), 1234);
  EXPECT_EQ(failureLoadN(m, 3), 2160);
  EXPECT_EQ(failureLoadN(m, 5), 5700);
  EXPECT_EQ(failureLoadN(m, 2), 3000);  // others keep their kind default
}

}  // namespace failure_load_test
}  // namespace somato
