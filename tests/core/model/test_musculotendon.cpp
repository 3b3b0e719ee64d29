// Tests of core/model/musculotendon.cpp: the musculotendon units of arm_biceps.xml (two coupled
// tendons, one, none) and of human53 (a proximal tendon before its muscle), and a model in code
// (a tendon listed before its muscle, an uncoupled tendon, a ligament).
#include <somato/core/model/model_xml.h>
#include <somato/core/model/musculotendon.h>

#include <gtest/gtest.h>

#include "test_support.h"

namespace somato {
namespace musculotendon_test {

std::vector<std::string> names(const Model& m, const MusculotendonUnit& u) {
  std::vector<std::string> out;
  for (int w : u.wires) out.push_back(m.wires[w].name);
  return out;
}

TEST(MusculotendonUnits, ArmBiceps) {
  const Model m = loadModel(test::modelPath("arm_biceps.xml"));
  const std::vector<MusculotendonUnit> units = musculotendonUnits(m);
  int muscles = 0;
  for (const Wire& w : m.wires) muscles += w.kind == WireKind::Muscle;
  ASSERT_EQ(static_cast<int>(units.size()), muscles);
  ASSERT_GE(units.size(), 3u);
  EXPECT_EQ(m.wires[units[0].muscle].name, "biceps_long_head");
  EXPECT_EQ(names(m, units[0]), (std::vector<std::string>{"biceps_long_head", "biceps_tendon",
                                                          "biceps_tendon_radius"}));
  EXPECT_EQ(names(m, units[1]),
            (std::vector<std::string>{"biceps_short_head", "bicipital_aponeurosis"}));
  EXPECT_EQ(names(m, units[2]), (std::vector<std::string>{"brachialis"}));
  for (const MusculotendonUnit& u : units) EXPECT_EQ(u.wires.front(), u.muscle);
}

TEST(MusculotendonUnits, Human53ProximalAndDistalTendons) {
  const Model m = loadModel(test::modelPath("human53.xml"));
  const std::vector<MusculotendonUnit> units = musculotendonUnits(m);
  const int ed = m.findWire("m_extensor_digitorum_r"), tp = m.findWire("m_tibialis_posterior_r");
  bool seen_ed = false, seen_tp = false;
  for (const MusculotendonUnit& u : units) {
    if (u.muscle == ed) {
      seen_ed = true;
      EXPECT_EQ(names(m, u),
                (std::vector<std::string>{"m_extensor_digitorum_r", "t_origo_extensorum_r",
                                          "t_extensor_digitorum_r"}));
    }
    if (u.muscle == tp) {
      seen_tp = true;
      EXPECT_EQ(names(m, u),
                (std::vector<std::string>{"m_tibialis_posterior_r", "t_tibialis_posterior_r"}));
    }
  }
  EXPECT_TRUE(seen_ed);
  EXPECT_TRUE(seen_tp);
  // Every coupled tendon belongs to exactly one unit.
  std::vector<int> owner(m.wires.size(), 0);
  for (const MusculotendonUnit& u : units)
    for (int w : u.wires) ++owner[w];
  for (size_t i = 0; i < m.wires.size(); ++i) {
    const Wire& w = m.wires[i];
    const bool coupled =
        w.kind == WireKind::Muscle || (w.kind == WireKind::Tendon && m.findWire(w.muscle) >= 0 &&
                                       m.wires[m.findWire(w.muscle)].kind == WireKind::Muscle);
    EXPECT_EQ(owner[i], coupled ? 1 : 0) << w.name;
  }
}

TEST(MusculotendonUnits, OrderAndKinds) {
  Model m;
  auto add = [&](const std::string& name, WireKind kind, const std::string& muscle) {
    Wire w;
    w.name = name;
    w.kind = kind;
    w.muscle = muscle;
    m.wires.push_back(w);
  };
  add("t_before", WireKind::Tendon, "m_a");
  add("lig", WireKind::Ligament, "m_a");
  add("m_a", WireKind::Muscle, "");
  add("t_free", WireKind::Tendon, "");
  add("m_b", WireKind::Muscle, "");
  add("t_after", WireKind::Tendon, "m_a");
  const std::vector<MusculotendonUnit> units = musculotendonUnits(m);
  ASSERT_EQ(units.size(), 2u);
  EXPECT_EQ(units[0].muscle, 2);
  EXPECT_EQ(units[0].wires, (std::vector<int>{2, 0, 5}));
  EXPECT_EQ(units[1].muscle, 4);
  EXPECT_EQ(units[1].wires, (std::vector<int>{4}));
}

}  // namespace musculotendon_test
}  // namespace somato
